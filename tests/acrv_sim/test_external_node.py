"""`./acrv run --external NODE`: the run starts every other part and waits for the named
flight-software node, started by hand with what the runner prints (issue "Bring your own
flight-software node", item 2).

The awaited node here is the product's own attitude controller, started as a third party
would start theirs: its executable, the printed environment and the printed ROS arguments. The
bag must equal, message for message, the bag of the same flight run normally.
"""

from __future__ import annotations

import os
import shlex
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from acrv_gnc.graph import NODES
from acrv_gnc.topics import TOPIC_TYPES, TORQUE_COMMAND
from acrv_sim.engines.runner import executable_path
from acrv_sim.recording.bag import read_messages, read_raw
from support.ros import Lines

SHORT_FLIGHT = ["--set", "termination.max_time_s=5", "--seed", "7"]
CLI = [sys.executable, "-m", "acrv_sim.cli"]

pytestmark = [pytest.mark.slow, pytest.mark.ros]


def _start_external_run(out: Path, *args: str) -> tuple[subprocess.Popen[str], Lines]:
    runner = subprocess.Popen(
        [*CLI, "run", "--out", str(out), "--quiet", "--external", "attitude_controller", *args],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
    )  # fmt: skip
    return runner, Lines(runner)


def _printed_start(lines: Lines) -> tuple[dict[str, str], list[str]]:
    """The environment and the ROS arguments the runner printed for attitude_controller."""
    lines.wait_for(lambda ln: ln.strip().startswith("attitude_controller: YOUR_EXECUTABLE"), 120)
    environment = next(ln for ln in lines.lines if ln.strip().startswith("environment: "))
    variables = dict(w.split("=", 1) for w in shlex.split(environment.split(": ", 1)[1]))
    start = next(ln for ln in lines.lines if "attitude_controller: YOUR_EXECUTABLE" in ln)
    return variables, shlex.split(start.split("YOUR_EXECUTABLE", 1)[1])


def test_an_external_node_started_by_hand_gives_the_bag_of_a_normal_run(tmp_path: Path) -> None:
    normal = tmp_path / "normal"
    result = subprocess.run(
        [*CLI, "run", "--out", str(normal), "--quiet", *SHORT_FLIGHT],
        capture_output=True, text=True, timeout=900,
    )  # fmt: skip
    assert result.returncode == 0, result.stderr[-3000:]

    external = tmp_path / "external"
    runner, lines = _start_external_run(external, *SHORT_FLIGHT)
    variables, ros_args = _printed_start(lines)
    assert ros_args[0] == "--ros-args" and str(external / "params.yaml") in ros_args
    node = subprocess.run(
        [sys.executable, str(executable_path(*NODES["attitude_controller"])), *ros_args],
        env={**os.environ, **variables}, capture_output=True, text=True, timeout=900,
    )  # fmt: skip
    runner.wait(timeout=900)
    stderr = lines.text()
    assert runner.returncode == 0, stderr[-3000:]
    assert node.returncode == 0, node.stderr[-2000:]
    a = read_raw(normal / "bag", list(TOPIC_TYPES))
    b = read_raw(external / "bag", list(TOPIC_TYPES))
    for topic in TOPIC_TYPES:
        assert len(a[topic]) > 0, topic
        assert sorted(a[topic]) == sorted(b[topic]), topic


def test_an_external_node_that_never_comes_is_named(tmp_path: Path) -> None:
    runner, lines = _start_external_run(tmp_path / "never", *SHORT_FLIGHT, "--join-timeout", "5")
    runner.wait(timeout=300)
    stderr = lines.text()
    assert runner.returncode == 1, stderr[-3000:]
    failure = next(ln for ln in stderr.splitlines() if "failed:" in ln)
    assert "attitude_controller" in failure, failure


@pytest.mark.parametrize(
    ("args", "fragment"),
    [
        (["--external", "plant"], "--external: plant: not a flight-software node"),
        (["--external", "pilot"], "--external: pilot: not a flight-software node"),
        (["--external", ","], "--external: ',': expected some of navigation"),
        (["--external", "guidance", "--only", "plant,recorder"], "give --only or --external"),
        (["--external", "guidance", "--engine", "inprocess"], "needs --engine ros"),
    ],
)
def test_bad_external_is_one_line_and_nothing_starts(
    args: list[str], fragment: str, tmp_path: Path
) -> None:
    out = tmp_path / "bad"
    result = subprocess.run(
        [*CLI, "run", "--out", str(out), *args], capture_output=True, text=True, timeout=120
    )
    lines = result.stderr.strip().splitlines()
    assert result.returncode == 2 and len(lines) == 1, result.stderr
    assert lines[0].startswith("acrv: error: ") and fragment in lines[0], lines[0]
    assert not out.exists()


REPO_ROOT = Path(__file__).resolve().parents[2]


def _colcon() -> str:
    return shutil.which("colcon") or str(Path(sys.executable).parent / "colcon")


def test_the_example_package_flies_from_its_own_overlay(tmp_path: Path) -> None:
    """docs/own_node.md step by step: the example package built in an overlay on the product's
    install, its pd_attitude_node started with what the runner printed, the flight recorded and
    reported."""
    overlay = tmp_path / "overlay"
    build = subprocess.run(
        [
            _colcon(), "--log-base", str(overlay / "log"), "build",
            "--base-paths", str(REPO_ROOT / "examples"),
            "--build-base", str(overlay / "build"), "--install-base", str(overlay / "install"),
        ],
        capture_output=True, text=True, timeout=600,
    )  # fmt: skip
    assert build.returncode == 0, build.stdout[-3000:] + build.stderr[-3000:]
    executable = overlay / "install" / "acrv_example_pd" / "lib" / "acrv_example_pd"
    executable = executable / "pd_attitude_node"
    assert executable.exists()

    run_dir = tmp_path / "pd"
    runner, lines = _start_external_run(run_dir, *SHORT_FLIGHT)
    variables, ros_args = _printed_start(lines)
    start = f"source {overlay / 'install' / 'setup.bash'} && exec {executable} " + shlex.join(
        ros_args
    )
    node = subprocess.run(
        ["bash", "-c", start], env={**os.environ, **variables},
        capture_output=True, text=True, timeout=900,
    )  # fmt: skip
    runner.wait(timeout=900)
    assert runner.returncode == 0, lines.text()[-3000:]
    assert node.returncode == 0, node.stderr[-2000:]
    commands = [m for _, _, m in read_messages(run_dir / "bag", [TORQUE_COMMAND])]
    assert len(commands) > 200  # 5 s at the 50 Hz control rate
    E = np.array([800.0, 200.0, 400.0])
    for message in commands:
        # the PD law's: clipped at E, and no sliding surface (the product's law has one)
        torque = np.array([message.torque.x, message.torque.y, message.torque.z])
        surface = (message.sliding_surface.x, message.sliding_surface.y, message.sliding_surface.z)
        assert np.all(np.abs(torque) <= E) and not any(surface)

    report = subprocess.run(
        [*CLI, "report", str(run_dir)], capture_output=True, text=True, timeout=600
    )
    assert report.returncode == 0, report.stderr[-2000:]
    assert (run_dir / "report" / "report.md").exists()
