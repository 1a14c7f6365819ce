"""Every node executable answers -h/--help with its usage and exits 0 without starting.

A node that started instead would wait for its lockstep inputs (or, the recorder, need its bag
parameters) and not return within the timeout; `ros2 run PKG EXE --help` runs the same script.
"""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path
from typing import Any

import pytest

from acrv_sim.engines.runner import executable_path
from support.ros import fresh_domain_id, ros_env

EXECUTABLES = [
    ("acrv_gnc", "navigation_node"),
    ("acrv_gnc", "guidance_node"),
    ("acrv_gnc", "reference_node"),
    ("acrv_gnc", "attitude_controller_node"),
    ("acrv_gnc", "modulator_node"),
    ("acrv_sim", "plant_node"),
    ("acrv_sim", "recorder_node"),
    ("acrv_sim", "replay_plant_node"),
    ("acrv_sim", "foxglove_bridge_node"),
]


@pytest.mark.parametrize(
    ("package", "executable", "flag"),
    [(*EXECUTABLES[0], "-h")] + [(*e, "--help") for e in EXECUTABLES],
)
def test_node_executable_prints_its_usage(package: str, executable: str, flag: str) -> None:
    result = subprocess.run(
        [sys.executable, str(executable_path(package, executable)), flag],
        env=ros_env(fresh_domain_id()), capture_output=True, text=True, timeout=60,
    )  # fmt: skip
    assert result.returncode == 0, result.stderr
    assert result.stdout.startswith(f"usage: {executable} [-h] [--ros-args")
    assert "/acrv/" in result.stdout  # the node's own description (its module docstring)
    assert "use_sim_time = " in result.stdout  # its parameters with their defaults
    assert result.stderr == ""


def test_help_after_ros_args_is_not_ours() -> None:
    # After --ros-args the arguments are rclpy's: `--ros-args --help` is not this usage.
    from acrv_gnc.nodes.lockstep import usage_requested

    assert not usage_requested(["navigation_node", "--ros-args", "--help"], "doc")
    assert usage_requested(["navigation_node", "--help", "--ros-args", "-p", "a:=1"], "doc")


def _same_value(value: Any, default: Any) -> bool:
    """A declared parameter value equals a table default (arrays element by element; an
    optional parameter declared unset is None, its table default [])."""
    if value is None:
        value = []
    if hasattr(value, "tolist"):
        value = value.tolist()
    if isinstance(value, (list, tuple)) or isinstance(default, list):
        return list(value) == list(default)
    return bool(value == default)


def test_help_lists_exactly_the_parameters_each_node_declares(tmp_path: Path) -> None:
    """The parameter table a node's --help prints is the one it declares, with the same defaults
    (besides what rclpy declares on every node): a parameter added to a node and not to its
    table, or a default changed in one place only, fails here."""
    import rclpy

    from acrv_gnc.nodes.attitude_controller_node import AttitudeControllerNode
    from acrv_gnc.nodes.guidance_node import GuidanceNode
    from acrv_gnc.nodes.modulator_node import ModulatorNode
    from acrv_gnc.nodes.navigation_node import NavigationNode
    from acrv_gnc.nodes.reference_node import ReferenceNode
    from acrv_sim.nodes.plant_node import PlantNode
    from acrv_sim.nodes.recorder_node import Recorder

    bag = tmp_path / "bag"
    params = tmp_path / "params.yaml"
    params.write_text(f"/acrv/recorder:\n  ros__parameters:\n    bag_path: {bag}\n")
    rclpy.init(args=["node", "--ros-args", "--params-file", str(params)])
    try:
        bare = rclpy.create_node("bare")
        builtin = {name: p.value for name, p in bare._parameters.items()}
        bare.destroy_node()
        classes = (NavigationNode, GuidanceNode, ReferenceNode, AttitudeControllerNode)
        for cls in (*classes, ModulatorNode, PlantNode, Recorder):
            node = cls()
            try:
                declared = {name: p.value for name, p in node._parameters.items()}
                expected = {**builtin, **cls.parameter_defaults()}
                assert set(declared) == set(expected), cls.__name__
                for name, default in expected.items():
                    value = declared[name]
                    if name == "bag_path":
                        assert value == str(bag)
                        continue
                    assert _same_value(value, default), (cls.__name__, name, value, default)
            finally:
                if isinstance(node, Recorder):
                    node.close()
                node.destroy_node()
    finally:
        rclpy.try_shutdown()


@pytest.mark.parametrize(
    ("parameter", "fragment"),
    [
        ("rates.actuation_delay_ticks:=2", "rates.actuation_delay_ticks = 2: must be 0"),
        ("rates.modulator_hz:=30.0", "rates.modulator_hz = 30.0: must divide rates.plant_hz"),
    ],
)
def test_a_node_refuses_rates_the_step_protocol_cannot_run(parameter: str, fragment: str) -> None:
    """A node started by hand with impossible rates stops at start-up with one line naming the
    key and the node's configuration exit status (acrv_gnc.nodes.lockstep.EXIT_CONFIG = 4),
    before it joins any graph."""
    from acrv_gnc.nodes.lockstep import EXIT_CONFIG

    result = subprocess.run(
        [sys.executable, str(executable_path("acrv_gnc", "modulator_node")),
         "--ros-args", "-p", parameter],
        env=ros_env(fresh_domain_id()), capture_output=True, text=True, timeout=120,
    )  # fmt: skip
    assert result.returncode == EXIT_CONFIG, result.stderr
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and fragment in lines[0], lines
    assert "Traceback" not in result.stdout + result.stderr
