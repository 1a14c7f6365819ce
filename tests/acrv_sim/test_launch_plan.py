"""`ros2 launch acrv_sim entry.launch.py`: what it starts, from its arguments (acrv_sim.engines.launch_plan).

ros2launch is not on PyPI, so the plan is checked here as data, and the launch file's use of it
(the plant's exit shuts the launch down) by reading the file; `test_launch_processes.py` starts
the plan's processes as launch_ros does and ends them as its Shutdown does. Flown by hand with
launch and launch_ros built from their Jazzy sources (docs/user_guide.md, "ros2 CLI, ros2 launch and the node executables").
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

from acrv_gnc.graph import NODES
from acrv_sim.engines.launch_plan import (
    LaunchArgumentError,
    LaunchPlan,
    PlannedNode,
    entry_launch_plan,
)

LAUNCH_FILE = Path(__file__).resolve().parents[2] / "ros2_ws/src/acrv_sim/launch/entry.launch.py"


def _by_name(plan: LaunchPlan) -> dict[str, PlannedNode]:
    return {node.name: node for node in plan.nodes}


def test_default_records_paces_at_real_time_and_ends_with_the_plant() -> None:
    plan = entry_launch_plan()
    nodes = _by_name(plan)
    assert set(nodes) == {*NODES, "recorder"}
    assert plan.ends_with == "plant"
    plant = nodes["plant"].overrides
    assert plant["realtime_factor"] == 1.0
    assert all(set(nodes[n].overrides["wait_for_nodes"]) == {*NODES, "recorder"} for n in NODES)
    assert nodes["recorder"].overrides["bag_path"] == "acrv_bag"
    assert all(nodes[n].overrides["use_sim_time"] is False for n in NODES)  # none reads /clock
    assert [(n.package, n.executable) for n in plan.nodes if n.name in NODES] == list(
        NODES.values()
    )


def test_record_false_starts_no_recorder_and_the_plant_does_not_wait_for_one() -> None:
    plan = entry_launch_plan(record="false", realtime_factor="0", bag_path="x")
    nodes = _by_name(plan)
    assert "recorder" not in nodes
    assert all("recorder" not in nodes[n].overrides["wait_for_nodes"] for n in NODES)
    assert nodes["plant"].overrides["realtime_factor"] == 0.0


@pytest.mark.parametrize(
    ("record", "realtime", "fragment"),
    [
        ("maybe", "1.0", "record:=maybe"),
        ("true", "-1", "realtime_factor:=-1"),
        ("true", "nan", "realtime_factor:=nan"),
        ("true", "fast", "realtime_factor:=fast"),
    ],
)
def test_bad_launch_arguments_are_refused(record: str, realtime: str, fragment: str) -> None:
    with pytest.raises(LaunchArgumentError, match=fragment.replace("-", r"\-")):
        entry_launch_plan(record=record, realtime_factor=realtime)


def test_launch_file_shuts_down_when_the_plans_last_node_exits() -> None:
    tree = ast.parse(LAUNCH_FILE.read_text())
    names = {n.id for n in ast.walk(tree) if isinstance(n, ast.Name)}
    assert {"entry_launch_plan", "OnProcessExit", "Shutdown", "EmitEvent"} <= names
    text = LAUNCH_FILE.read_text()
    assert "planned.name == plan.ends_with" in text
    for argument in ("params_file", "record", "bag_path", "realtime_factor"):
        assert f'"{argument}"' in text
