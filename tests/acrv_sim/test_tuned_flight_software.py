"""Each tuned value of the default flight software tied to the nominal requirement it protects.

The default nominal entry (tests/acrv_sim/test_gnc_requirements.py) meets its goals; each test
here flies it with one tuned value moved back to where it was before it was tuned (off) and
asserts that the requirement it was tuned for then breaks. A test passing here means the value
still protects something; a retune that makes a value unnecessary fails its test, which then
goes with the value. Moved values and their effect (in-process, seed 0; docs/nominal_entry.md, "The nominal entry"):

* `reference.trim_offset_time_constant_s` 10 s -> 0 (no flow-direction offset): the attitude
  error after 60 s 2.34 -> 3.20 deg (goal <= 3 deg);
* `navigation.output_smoothing_time_s` 0.5 s -> 0 (each GNSS correction taken in one tick):
  max abs(u)/E 0.95 -> 1.40 (yaw; goal <= 1);
* `guidance.trim_*_schedule` -> none (the final phase's glide with the hypersonic L/D): miss
  0.36 -> 1.28 km (goal <= 0.5 km);
* `modulator.hysteresis_shift_n_m_s` (400, 40, 80) -> the paper's (400, 100, 200) N m s: max
  abs(u)/E 0.95 -> 1.03 on roll, 0.43 -> 1.01 on pitch (goal <= 1).
"""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest

from acrv_sim.config.run_config import load_run_config
from support.nominal_flight import fly_with_commands

E_N_M = np.array([800.0, 200.0, 400.0])  # paper Eq. 53-55
FSW = "flight_software"


def fly(*overrides: str) -> dict[str, Any]:
    return fly_with_commands(load_run_config(None, list(overrides)))


@pytest.mark.slow
def test_without_the_flow_direction_offset_the_attitude_error_exceeds_3_deg() -> None:
    summary = fly(f"{FSW}.reference.trim_offset_time_constant_s=0")["summary"]
    assert summary["max_attitude_error_deg"] > 3.0


@pytest.mark.slow
def test_without_the_output_smoothing_the_command_exceeds_e() -> None:
    commands = fly(f"{FSW}.navigation.output_smoothing_time_s=0")["commands"]
    assert np.max(np.abs(commands) / E_N_M) > 1.0


@pytest.mark.slow
def test_without_the_onboard_trim_aerodynamics_the_miss_exceeds_half_a_kilometre() -> None:
    summary = fly(
        f"{FSW}.guidance.trim_aero_schedule_mach=[]",
        f"{FSW}.guidance.trim_lift_to_drag_schedule=[]",
        f"{FSW}.guidance.trim_drag_coefficient_schedule=[]",
    )["summary"]
    assert summary["max_attitude_error_deg"] <= 3.0  # the flight itself is sound
    assert summary["miss_distance_km"] > 0.5


@pytest.mark.slow
def test_with_the_papers_pitch_and_yaw_hysteresis_the_command_exceeds_e() -> None:
    commands = fly(f"{FSW}.modulator.hysteresis_shift_n_m_s=[400,100,200]")["commands"]
    assert np.max(np.abs(commands) / E_N_M) > 1.0
