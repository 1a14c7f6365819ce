"""docs/node_contract.md against the code it describes.

The doc's generated blocks (the graph tables, the protocol constants) must be what
`acrv_gnc.graph`, `acrv_gnc.topics`, `acrv_gnc.schedule` and `acrv_gnc.nodes.lockstep` say
today: a node, topic, type, section, QoS profile, default or exit status changed in the code and
not in the doc fails here. Regenerate the blocks with

    ./acrv env -- python tests/acrv_gnc/test_node_contract_doc.py --write

The example node of the doc (examples/acrv_example_pd, its pd_attitude_node.py) is checked against the PD law it
states: a small rotation about one body axis gives a torque toward the reference of Kp times half
the angle, a rate error one of Kd times it, clipped at E.
"""

from __future__ import annotations

import importlib.util
import re
import sys
from dataclasses import fields
from pathlib import Path
from types import ModuleType
from typing import Any

import numpy as np
import pytest

REPO_ROOT = Path(__file__).resolve().parents[2]
DOC = REPO_ROOT / "docs" / "node_contract.md"
EXAMPLE = REPO_ROOT / "examples" / "acrv_example_pd" / "acrv_example_pd" / "pd_attitude_node.py"
BLOCKS = ("graph", "protocol")


def _begin(name: str) -> str:
    return f"<!-- generated:{name} (tests/acrv_gnc/test_node_contract_doc.py --write) -->"


def _end(name: str) -> str:
    return f"<!-- end generated:{name} -->"


def _short(msgtype: str) -> str:
    """'acrv_msgs/msg/NavState' -> 'acrv_msgs/NavState' (the spelling of the .msg comments)."""
    package, _, name = msgtype.split("/")
    return f"{package}/{name}"


def render_graph() -> str:
    """The flight-software nodes' table and the topics' table, from acrv_gnc.graph."""
    from acrv_gnc.graph import ENTRY, FLIGHT_SOFTWARE, SECTIONS
    from acrv_gnc.topics import ALL_TOPIC_TYPES, SENSOR_TOPIC_TYPES

    def topic(name: str) -> str:
        mark = " (ins_gnss only)" if name in SENSOR_TOPIC_TYPES else ""
        return f"`{name}`{mark}"

    def section(name: str) -> str:
        key = SECTIONS[name].rate_key
        return f"`{name}` (`rates.{key}`)" if key else f"`{name}`"

    lines = [
        "| node `/acrv/NAME` | started as | reads | publishes | parameter sections |",
        "|---|---|---|---|---|",
    ]
    for node in FLIGHT_SOFTWARE:
        lines.append(
            f"| `{node.name}` | `{node.package} {node.executable}` "
            f"| {', '.join(map(topic, node.inputs))} | {', '.join(map(topic, node.outputs))} "
            f"| {', '.join(map(section, node.section_names))} |"
        )
    publishers = ENTRY.publisher_of()
    readers = ENTRY.readers()
    lines += [
        "",
        "| topic | type | publisher | readers (`./acrv run`'s graph) |",
        "|---|---|---|---|",
    ]
    for name, msgtype in ALL_TOPIC_TYPES.items():
        reading = ", ".join(f"`{r}`" for r in readers.get(name, ())) or "(tools only)"
        lines.append(f"| {topic(name)} | `{_short(msgtype)}` | `{publishers[name]}` | {reading} |")
    return "\n".join(lines)


def _qos(profile: Any) -> str:
    return (
        f"{profile.reliability.name.lower()}, {profile.durability.name.lower()}, "
        f"{profile.history.name.lower().replace('_', ' ')} {profile.depth}"
    )


def render_protocol() -> str:
    """QoS profiles, the lockstep parameters, the rates, the exit statuses and the protocol's
    constants, from the modules that define them."""
    from acrv_gnc.nodes import integrity, lockstep
    from acrv_gnc.schedule import FLIGHT_COMPLETE, Rates
    from acrv_gnc.topics import USE_SIM_TIME

    rates = Rates()
    lines = [
        "| what | value | where |",
        "|---|---|---|",
        f"| `STEP_QOS` | {_qos(lockstep.STEP_QOS)} | `acrv_gnc/nodes/lockstep.py` |",
        f"| `CLOCK_PUBLISH_QOS` | {_qos(lockstep.CLOCK_PUBLISH_QOS)} "
        "| `acrv_gnc/nodes/lockstep.py` |",
    ]
    for name, default in lockstep.LOCKSTEP_PARAMETERS.items():
        lines.append(f"| parameter `{name}` | `{default!r}` | `lockstep.LOCKSTEP_PARAMETERS` |")
    lines.append(f"| parameter `use_sim_time` | `{USE_SIM_TIME!r}` | `topics.USE_SIM_TIME` |")
    for f in fields(Rates):
        lines.append(
            f"| parameter `rates.{f.name}` | `{getattr(rates, f.name)!r}` | `schedule.Rates` |"
        )
    lines += [
        f"| control period | {rates.control_period_steps} plant steps "
        "| `Rates.control_period_steps` |",
        f"| modulator substep | {rates.command_period_steps} plant step(s) "
        "| `Rates.command_period_steps` |",
        f"| extra wait of a lockstep node over the plant | {lockstep.DOWNSTREAM_TIMEOUT_MARGIN_S} s "
        "| `lockstep.DOWNSTREAM_TIMEOUT_MARGIN_S` |",
        "| no plant state publisher this long after the node's last tick = flight over (exit 0) "
        f"| {lockstep.DRIVER_ENDED_WINDOW_S[0]} to {lockstep.DRIVER_ENDED_WINDOW_S[1]} s "
        "| `lockstep.DRIVER_ENDED_WINDOW_S` |",
        f"| writer check period | {integrity.CHECK_PERIOD_S} s | `integrity.CHECK_PERIOD_S` |",
        f"| the plant's last log line of a complete flight | `{FLIGHT_COMPLETE}` "
        "| `schedule.FLIGHT_COMPLETE` |",
        "| exit: done (flight over, or stopped by SIGINT/SIGTERM/SIGHUP) | 0 | `lockstep.run_node` |",
        f"| exit: an input timed out | {lockstep.EXIT_TIMEOUT} | `lockstep.EXIT_TIMEOUT` |",
        f"| exit: bad parameters (ValueError at start-up) | {lockstep.EXIT_CONFIG} "
        "| `lockstep.EXIT_CONFIG` |",
        f"| exit: a foreign writer on the node's topics | {integrity.EXIT_FOREIGN_WRITER} "
        "| `integrity.EXIT_FOREIGN_WRITER` |",
    ]
    return "\n".join(lines)


RENDER = {"graph": render_graph, "protocol": render_protocol}


def doc_block(text: str, name: str) -> str:
    """The doc's generated block `name` (between its markers, stripped)."""
    pattern = re.escape(_begin(name)) + r"\n(.*?)\n" + re.escape(_end(name))
    match = re.search(pattern, text, re.DOTALL)
    if match is None:
        msg = f"{DOC}: no generated block {name!r}"
        raise ValueError(msg)
    return match.group(1).strip()


def write_blocks(text: str) -> str:
    """The doc with every generated block replaced by today's rendering."""
    for name in BLOCKS:
        old = f"{_begin(name)}\n{doc_block(text, name)}\n{_end(name)}"
        new = f"{_begin(name)}\n{RENDER[name]()}\n{_end(name)}"
        text = text.replace(old, new)
    return text


@pytest.mark.parametrize("name", BLOCKS)
def test_generated_block_is_what_the_code_says(name: str) -> None:
    assert doc_block(DOC.read_text(), name) == RENDER[name](), (
        f"docs/node_contract.md block {name!r} disagrees with the code; regenerate with "
        "./acrv env -- python tests/acrv_gnc/test_node_contract_doc.py --write"
    )


def test_every_flight_software_node_has_its_section_in_the_doc() -> None:
    from acrv_gnc.graph import FLIGHT_SOFTWARE

    headings = re.findall(r"^### `(\w+)`", DOC.read_text(), re.MULTILINE)
    assert headings == [node.name for node in FLIGHT_SOFTWARE]


def test_the_doc_is_linked_from_readme_and_design() -> None:
    for page in ("README.md", "docs/design.md"):
        assert "node_contract.md" in (REPO_ROOT / page).read_text(), page


def _example() -> ModuleType:
    spec = importlib.util.spec_from_file_location("pd_attitude_node", EXAMPLE)
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def _about(axis: int, angle_rad: float) -> np.ndarray:
    q = np.zeros(4)
    q[axis] = np.sin(angle_rad / 2)
    q[3] = np.cos(angle_rad / 2)
    return q


@pytest.mark.parametrize("axis", [0, 1, 2])
def test_example_pd_law_pushes_toward_the_reference_and_saturates_at_e(axis: int) -> None:
    example = _example()
    kp, kd = np.array([1000.0, 2000.0, 3000.0]), np.array([10.0, 20.0, 30.0])
    limit = np.array([800.0, 200.0, 400.0])
    zero, angle = np.zeros(3), 1e-3
    # a body at identity, the reference rotated by +angle about `axis`: torque +Kp angle / 2
    q_body = np.array([0.0, 0.0, 0.0, 1.0])
    torque, _ = example.pd_torque(q_body, zero, _about(axis, angle), zero, kp, kd, limit)
    expected = np.zeros(3)
    expected[axis] = kp[axis] * np.sin(angle / 2)
    np.testing.assert_allclose(torque, expected, rtol=1e-12, atol=1e-12)
    # the same from a body already turned about another axis (the error is in body axes)
    turn = _about((axis + 1) % 3, 0.7)
    q_hat = example.quaternion_product(turn, _about(axis, angle))
    torque, _ = example.pd_torque(turn, zero, q_hat, zero, kp, kd, limit)
    np.testing.assert_allclose(torque, expected, rtol=1e-9, atol=1e-12)
    # -q is the same attitude: the same torque (the shorter way round)
    torque, _ = example.pd_torque(-turn, zero, q_hat, zero, kp, kd, limit)
    np.testing.assert_allclose(torque, expected, rtol=1e-9, atol=1e-12)
    # a rate error of 1 rad/s: Kd per rad/s, clipped at E
    w_hat = np.zeros(3)
    w_hat[axis] = 1.0
    torque, _ = example.pd_torque(q_body, zero, q_body, w_hat, kp, kd, limit)
    assert torque[axis] == pytest.approx(kd[axis])
    torque, _ = example.pd_torque(q_body, zero, q_body, 1e3 * w_hat, kp, kd, limit)
    assert torque[axis] == pytest.approx(limit[axis])
    torque, _ = example.pd_torque(q_body, zero, q_body, -1e3 * w_hat, kp, kd, limit)
    assert torque[axis] == pytest.approx(-limit[axis])


def test_example_takes_the_attitude_controllers_place() -> None:
    from acrv_gnc.graph import ATTITUDE_CONTROLLER

    source = EXAMPLE.read_text()
    names = {"NAV_STATE": "/acrv/nav/state", "ATTITUDE_REFERENCE": "/acrv/attitude/reference"}
    names["TORQUE_COMMAND"] = "/acrv/attitude/torque_command"
    inputs = tuple(names[n] for n in re.findall(r"self\.add_input\((\w+),", source))
    outputs = tuple(names[n] for n in re.findall(r"self\.add_output\(\w+, (\w+)\)", source))
    assert (inputs, outputs) == (ATTITUDE_CONTROLLER.inputs, ATTITUDE_CONTROLLER.outputs)
    assert f'super().__init__("{ATTITUDE_CONTROLLER.name}")' in source
    default_limit = _example().PdAttitudeNode.PARAMETERS["pd.torque_limit_n_m"]
    assert default_limit == [800.0, 200.0, 400.0]  # E of the paper, Eq. 53-55


if __name__ == "__main__":
    if sys.argv[1:] == ["--write"]:
        for package in ("acrv_gnc", "acrv_sim"):
            sys.path.insert(0, str(REPO_ROOT / "ros2_ws" / "src" / package))
        DOC.write_text(write_blocks(DOC.read_text()))
    else:
        print("\n\n".join(RENDER[name]() for name in BLOCKS))
