"""`ros2 launch acrv_sim entry.launch.py` as processes: the parameter file `./acrv params`
writes flies its whole configuration, and the launch's end (the plant exits, launch's Shutdown
sends SIGINT to every other node at once) leaves every node finished cleanly.

ros2launch is not on PyPI, so each planned node (`acrv_sim.engines.launch_plan`) is started here
the way launch_ros starts a Node action: `<install>/lib/<pkg>/<exe> --ros-args -r __node:=NAME
-r __ns:=/acrv --params-file FILE --params-file OVERRIDES`, the overrides under `/**`.
"""

from __future__ import annotations

import signal
import subprocess
import sys
from pathlib import Path

import pytest
import yaml

from acrv_gnc.topics import TOPIC_TYPES
from acrv_sim.config.run_config import load_run_config
from acrv_sim.config.scenario import load_scenario, scenario_hash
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
        files = [overrides] if planned.name == "recorder" else [params, overrides]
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
