"""./acrv sets itself up once; re-running with nothing changed is a no-op."""

from __future__ import annotations

import os
import subprocess
from pathlib import Path

REPO_ROOT = Path(__file__).resolve().parents[1]


def test_second_setup_reinstalls_and_rebuilds_nothing() -> None:
    stamps = [
        REPO_ROOT / ".venv" / ".acrv-setup-stamp",
        REPO_ROOT / "ros2_ws/install/.acrv-build-stamp",
    ]
    if os.environ.get("ROS_DISTRO") == "jazzy":
        stamps = stamps[1:]
    before = [p.stat().st_mtime_ns for p in stamps]
    result = subprocess.run(
        [str(REPO_ROOT / "acrv"), "setup"], capture_output=True, text=True, timeout=120
    )
    assert result.returncode == 0, result.stderr
    assert "setting up" not in result.stderr
    assert "building ros2_ws" not in result.stderr
    assert [p.stat().st_mtime_ns for p in stamps] == before


def test_env_runs_commands_inside_the_environment() -> None:
    result = subprocess.run(
        [
            str(REPO_ROOT / "acrv"),
            "env",
            "--",
            "python",
            "-c",
            "import acrv_msgs.msg, rclpy; print('ok')",
        ],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert result.returncode == 0, result.stderr
    assert result.stdout.strip() == "ok"


def test_unknown_command_is_refused_with_a_clear_message() -> None:
    result = subprocess.run(
        [str(REPO_ROOT / "acrv"), "no-such-command"], capture_output=True, text=True, timeout=120
    )
    assert result.returncode != 0
    assert "no-such-command" in result.stderr
