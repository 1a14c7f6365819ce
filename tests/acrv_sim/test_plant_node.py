"""The plant node's side of the step protocol, against a scripted command responder.

The plant runs as its own OS process; this test process plays the modulator: it answers each
VehicleState k with a ThrusterCommand k. The plant must advance exactly one step per command
(the command of step k acting at k, or with the default one-frame delay at k + 2), stop at its
time limit, and fail with a clear timeout when the commands stop coming.
"""

from __future__ import annotations

import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
import yaml

from acrv_gnc.topics import PLANT_STATE, RCS_COMMAND
from acrv_sim.config.scenario import load_scenario, to_yaml
from acrv_sim.engines.runner import executable_path
from support.ros import fresh_domain_id, ros_env


def start_plant(
    tmp_path: Path, domain: int, max_time_s: float, timeout_s: float, actuation_delay_ticks: int = 1
) -> subprocess.Popen[str]:
    overrides = {
        "termination.max_time_s": str(max_time_s),
        "rates.actuation_delay_ticks": str(actuation_delay_ticks),
    }
    scenario = load_scenario(overrides=overrides)
    scenario_file = tmp_path / "scenario.yaml"
    scenario_file.write_text(to_yaml(scenario))
    params = {
        "/acrv/plant": {
            "ros__parameters": {
                "scenario_file": str(scenario_file),
                "wait_for_nodes": ["test_responder"],
                "input_timeout_s": timeout_s,
                "startup_timeout_s": 60.0,  # discovery and first command, generous under load
            }
        }
    }
    params_file = tmp_path / "params.yaml"
    params_file.write_text(yaml.safe_dump(params))
    cmd = [
        sys.executable,
        str(executable_path("acrv_sim", "plant_node")),
        "--ros-args",
        "--params-file",
        str(params_file),
    ]
    return subprocess.Popen(
        cmd, env=ros_env(domain), stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True
    )


def respond(
    domain: int,
    plant: subprocess.Popen[str],
    answer_until_step: int,
    monkeypatch: pytest.MonkeyPatch,
) -> list[int]:
    """Play the modulator: a zero ThrusterCommand for every state up to `answer_until_step`."""
    import rclpy
    from acrv_msgs.msg import ThrusterCommand, VehicleState

    from acrv_gnc.nodes.lockstep import STEP_QOS

    for key, value in ros_env(domain).items():
        monkeypatch.setenv(key, value)
    context = rclpy.Context()
    rclpy.init(context=context)
    steps: list[int] = []
    try:
        node = rclpy.create_node("test_responder", namespace="/acrv", context=context)
        publisher = node.create_publisher(ThrusterCommand, RCS_COMMAND, STEP_QOS)

        def on_state(state: VehicleState) -> None:
            steps.append(int(state.step))
            if state.step <= answer_until_step:
                command = ThrusterCommand(step=state.step, thruster_on=[False] * 12)
                command.header.stamp = state.header.stamp
                publisher.publish(command)

        node.create_subscription(VehicleState, PLANT_STATE, on_state, STEP_QOS)
        executor = rclpy.executors.SingleThreadedExecutor(context=context)
        executor.add_node(node)
        deadline = time.monotonic() + 120
        while plant.poll() is None and time.monotonic() < deadline:
            executor.spin_once(timeout_sec=0.1)
    finally:
        rclpy.shutdown(context=context)
    return steps


def test_plant_advances_one_step_per_command_and_stops_at_its_end(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    domain = fresh_domain_id()
    plant = start_plant(tmp_path, domain, max_time_s=1.0, timeout_s=60.0)
    steps = respond(domain, plant, answer_until_step=10**9, monkeypatch=monkeypatch)
    _, stderr = plant.communicate(timeout=60)
    assert plant.returncode == 0, stderr
    assert steps == list(range(101))  # 0 .. 100: t = 0 .. 1 s at 100 Hz, each state once, in order
    assert "end condition at step 100" in stderr


@pytest.mark.parametrize(
    ("actuation_delay_ticks", "last_state"),
    [(0, 5), (1, 7)],  # the paper's chain; the frame: command k acts from step k + 2
)
def test_plant_times_out_naming_the_missing_command(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, actuation_delay_ticks: int, last_state: int
) -> None:
    """Commands answered for states 0..4 only: the plant integrates every step whose command
    came, publishes the next state and times out naming command 5."""
    domain = fresh_domain_id()
    plant = start_plant(
        tmp_path,
        domain,
        max_time_s=100.0,
        timeout_s=2.0,
        actuation_delay_ticks=actuation_delay_ticks,
    )
    steps = respond(domain, plant, answer_until_step=4, monkeypatch=monkeypatch)
    _, stderr = plant.communicate(timeout=60)
    assert plant.returncode == 3
    assert "timed out" in stderr and "/acrv/rcs/command" in stderr and "(step 5)" in stderr
    assert steps == list(range(last_state + 1))  # it never advanced past the unanswered step
    assert np.all(np.diff(steps) == 1)
