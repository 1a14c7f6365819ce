"""Every node executable answers -h/--help with its usage and exits 0 without starting.

A node that started instead would wait for its lockstep inputs (or, the recorder, need its bag
parameters) and not return within the timeout; `ros2 run PKG EXE --help` runs the same script.
"""

from __future__ import annotations

import subprocess
import sys

import pytest

from acrv_sim.runner import executable_path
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
    assert result.stderr == ""


def test_help_after_ros_args_is_not_ours() -> None:
    # After --ros-args the arguments are rclpy's: `--ros-args --help` is not this usage.
    from acrv_gnc.nodes.lockstep import usage_requested

    assert not usage_requested(["navigation_node", "--ros-args", "--help"], "doc")
    assert usage_requested(["navigation_node", "--help", "--ros-args", "-p", "a:=1"], "doc")
