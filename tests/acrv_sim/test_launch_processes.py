"""`ros2 launch acrv_sim entry.launch.py` as processes: the parameter file `./acrv params`
writes flies its whole configuration, and the launch's end (the plant exits, launch's Shutdown
sends SIGINT to every other node at once) leaves every node finished cleanly.

ros2launch is not on PyPI, so each planned node (`acrv_sim.engines.launch_plan`) is started here
the way launch_ros starts a Node action: `<install>/lib/<pkg>/<exe> --ros-args -r __node:=NAME
-r __ns:=/acrv --params-file FILE --params-file OVERRIDES`, the overrides under `/**`.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
import yaml

from acrv_gnc.topics import TOPIC_TYPES
from acrv_sim.config.run_config import load_run_config
from acrv_sim.config.scenario import load_scenario, scenario_hash
from acrv_sim.engines.domain_lock import try_lock
from acrv_sim.engines.launch_plan import entry_launch_plan
from acrv_sim.engines.runner import executable_path
from acrv_sim.recording.bag import read_raw
from support.ros import REPO_ROOT, fresh_domain_id, ros_env

#: the paper's chain (zero actuation delay) and its own vehicle settings: a scenario that is not
#: the plant's default, as a launch user would fly it
PAPER_GNC = REPO_ROOT / "ros2_ws/src/acrv_sim/config/paper_gnc.yaml"
SHORT_FLIGHT = ["--config", str(PAPER_GNC), "--set", "termination.max_time_s=5"]


def _acrv(*args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, "-m", "acrv_sim.cli", *args], capture_output=True, text=True, timeout=600
    )


def test_params_of_a_changed_scenario_name_a_scenario_file_written_beside_them(
    tmp_path: Path,
) -> None:
    out = tmp_path / "paper.yaml"
    result = _acrv("params", *SHORT_FLIGHT, "--out", str(out))
    assert result.returncode == 0, result.stderr
    plant = yaml.safe_load(out.read_text())["/acrv/plant"]["ros__parameters"]
    scenario_file = Path(plant["scenario_file"])
    assert scenario_file == (tmp_path / "paper.scenario.yaml").resolve()
    flown = load_scenario(scenario_file)
    assert flown.termination.max_time_s == 5.0
    assert flown.rates.actuation_delay_ticks == 0  # the paper's chain, as the config says
    run = load_run_config(PAPER_GNC, ["termination.max_time_s=5"])
    assert scenario_hash(flown) == scenario_hash(run.scenario)  # what `./acrv run` flies
    assert scenario_hash(flown) != scenario_hash(load_scenario())


def test_params_of_a_changed_scenario_without_a_file_are_refused_in_one_line() -> None:
    result = _acrv("params", *SHORT_FLIGHT)
    assert result.returncode == 2
    assert result.stdout == ""
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("acrv: error: --out: (none): "), lines


def _start_as_launch_ros_does(
    tmp_path: Path, params: Path, domain: int
) -> dict[str, subprocess.Popen[str]]:
    plan = entry_launch_plan(realtime_factor="0", bag_path=str(tmp_path / "launch_bag"))
    processes = {}
    for planned in plan.nodes:
        overrides = tmp_path / f"launch_params_{planned.name}.yaml"
        overrides.write_text(yaml.safe_dump({"/**": {"ros__parameters": planned.overrides}}))
        files = [params, overrides]
        cmd = [
            sys.executable, str(executable_path(planned.package, planned.executable)),
            "--ros-args", "-r", f"__node:={planned.name}", "-r", "__ns:=/acrv",
            *(word for file in files for word in ("--params-file", str(file))),
        ]  # fmt: skip
        processes[planned.name] = subprocess.Popen(
            cmd, env=ros_env(domain), stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True
        )
    return processes


@pytest.mark.ros
@pytest.mark.slow
def test_the_launch_flies_the_params_file_and_its_shutdown_ends_every_node_cleanly(
    tmp_path: Path,
) -> None:
    params = tmp_path / "paper.yaml"
    assert _acrv("params", *SHORT_FLIGHT, "--out", str(params)).returncode == 0
    processes = _start_as_launch_ros_does(tmp_path, params, fresh_domain_id())
    try:
        plant = processes.pop("plant")
        plant_log, _ = plant.communicate(timeout=300)
        assert plant.returncode == 0, plant_log[-3000:]
        for process in processes.values():  # OnProcessExit(plant) -> Shutdown: SIGINT to the rest
            process.send_signal(signal.SIGINT)
        logs = {name: p.communicate(timeout=10)[0] for name, p in processes.items()}
    finally:
        for process in [plant, *processes.values()]:
            if process.poll() is None:
                process.kill()
                process.wait()
    codes = {name: p.returncode for name, p in processes.items()}
    assert codes == dict.fromkeys(processes, 0), {n: logs[n][-1500:] for n in processes}
    for name, log in logs.items():
        assert "Traceback" not in log and "FATAL" not in log, (name, log[-1500:])
    run_dir = tmp_path / "run"
    result = _acrv("run", *SHORT_FLIGHT, "--out", str(run_dir), "--quiet")
    assert result.returncode == 0, result.stderr[-3000:]
    launched, run = (
        read_raw(tmp_path / "launch_bag", list(TOPIC_TYPES)),
        read_raw(run_dir / "bag", list(TOPIC_TYPES)),
    )
    for topic in TOPIC_TYPES:
        assert len(run[topic]) > 0, topic
        assert sorted(launched[topic]) == sorted(run[topic]), topic


def _busy_loop() -> subprocess.Popen[bytes]:
    return subprocess.Popen([sys.executable, "-c", "while True: pass"])


@pytest.mark.ros
@pytest.mark.slow
@pytest.mark.alone(first=True)
def test_ctrl_c_of_the_launch_ends_every_node_cleanly_within_2_s_on_a_busy_machine(
    tmp_path: Path,
) -> None:
    """Ctrl-C reaches every process of the launch at once (SIGINT; launch sends its SIGTERM 5 s
    later, its SIGKILL after that): each node, the plant in mid-flight included, is out with
    exit 0 within 2 s, while two busy loops take the machine's cores (on a machine that is not
    already busier than that: skipped otherwise). Marked `alone`: `./acrv test` runs it by
    itself before the parallel part and first of the `alone` tests, so that the suite's own other
    tests are not what makes it skip (or what makes a node late)."""
    cores = os.cpu_count() or 1
    load = os.getloadavg()[0]
    if load > cores + 1:
        pytest.skip(f"load average {load:.1f} on {cores} cores before the test's two busy loops")
    params = tmp_path / "long.yaml"
    flight = ["--set", "termination.max_time_s=300"]
    assert _acrv("params", *flight, "--out", str(params)).returncode == 0
    domain = fresh_domain_id()
    lock = try_lock(domain)
    if lock is None:
        pytest.skip(f"ROS_DOMAIN_ID {domain} is held by a run")
    busy = [_busy_loop(), _busy_loop()]
    processes = {}
    try:
        plan = entry_launch_plan(realtime_factor="1.0", bag_path=str(tmp_path / "launch_bag"))
        for planned in plan.nodes:
            overrides = tmp_path / f"launch_params_{planned.name}.yaml"
            overrides.write_text(yaml.safe_dump({"/**": {"ros__parameters": planned.overrides}}))
            files = [params, overrides]
            cmd = [
                sys.executable, str(executable_path(planned.package, planned.executable)),
                "--ros-args", "-r", f"__node:={planned.name}", "-r", "__ns:=/acrv",
                *(word for file in files for word in ("--params-file", str(file))),
            ]  # fmt: skip
            log = (tmp_path / f"{planned.name}.log").open("w")
            processes[planned.name] = subprocess.Popen(
                cmd, env=ros_env(domain), stdout=log, stderr=subprocess.STDOUT
            )
        # mid-flight: past the first round trip, where each process loads (or compiles) its
        # numba kernels and cannot stop; the bag has its schemas, then a chunk per 0.5 s of sim
        # time
        bag_file = tmp_path / "launch_bag" / "launch_bag.mcap"
        deadline = time.monotonic() + 240
        while not bag_file.exists() or bag_file.stat().st_size < 100_000:
            plant_log = (tmp_path / "plant.log").read_text()
            assert time.monotonic() < deadline, plant_log[-2000:]
            assert processes["plant"].poll() is None, plant_log[-2000:]
            time.sleep(0.2)
        time.sleep(1.0)
        sent = time.monotonic()
        for process in processes.values():
            process.send_signal(signal.SIGINT)
        exited: dict[str, float] = {}
        while len(exited) < len(processes) and time.monotonic() - sent < 10.0:
            for name, process in processes.items():
                if name not in exited and process.poll() is not None:
                    exited[name] = time.monotonic() - sent
            time.sleep(0.02)
    finally:
        for process in [*busy, *processes.values()]:
            if process.poll() is None:
                process.kill()
                process.wait()
        lock.release()
    logs = {name: (tmp_path / f"{name}.log").read_text()[-1500:] for name in processes}
    codes = {name: p.returncode for name, p in processes.items()}
    assert codes == dict.fromkeys(processes, 0), (codes, logs)
    times = ", ".join(f"{name} {t:.2f} s" for name, t in sorted(exited.items(), key=lambda i: i[1]))
    assert len(exited) == len(processes) and max(exited.values()) <= 2.0, times
    for name, log in logs.items():
        assert "Traceback" not in log, (name, log)
    # the launch console stays quiet: no progress lines from the recorder
    assert '"progress"' not in logs["recorder"], logs["recorder"]
