"""The nominal entry of the default (harder) world with truth navigation flown in-process against the
GNC requirement on the thrusters' authority (issue "GNC qualified"), not against today's numbers.

Requirement: the attitude law's continuous torque command u (before the modulator) within the
thruster amplitude E = 800/200/400 N m (paper Eq. 53-55) on every axis at every control tick of
the flight, the first ticks included (the paper: E must exceed the commanded torque for the
modulator to work), the attitude error after 60 s <= 3 deg, and, from the same flight, the miss
<= 0.5 km and the peak load factor <= 3.7 g; RCS propellant <= 45 kg (the plant's truth).

In the subsonic last minute the capsule (dynamically unstable below Mach 1.2) weathercocks into
the air-relative velocity, ~2 deg from the Earth-relative one the reference was built on, and its
2.5-3 s aerodynamic oscillation is what the thrusters must damp. Without the reference's
flow-direction offset and the pitch/yaw modulator shift of the defaults (config/flight_software.yaml) this flight
asks 1.56 E of yaw and leaves a 4.25 deg attitude error (docs/nominal_entry.md, "The world the entry flies").
"""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest

from acrv_sim.config.run_config import load_run_config
from support.nominal_flight import fly_with_commands

E_N_M = np.array([800.0, 200.0, 400.0])  # paper Eq. 53-55


@pytest.fixture(scope="module")
def real_world() -> dict[str, Any]:
    config = load_run_config(None, ["flight_software.navigation.mode=truth"])
    return fly_with_commands(config)


def test_command_within_e_at_every_tick_of_the_flight(real_world: dict[str, Any]) -> None:
    assert real_world["summary"]["end_condition"] == "altitude"
    u = np.abs(real_world["commands"])
    assert u.shape[0] > 25000  # every 50 Hz tick of a 9-minute flight, the first included
    assert np.all(u.max(axis=0) <= E_N_M), u.max(axis=0) / E_N_M
    # the summary's peaks are the same commands
    peaks = [real_world["summary"][f"max_torque_command_{a}_n_m"] for a in "xyz"]
    assert np.allclose(peaks, u.max(axis=0))


def test_propellant_within_budget(real_world: dict[str, Any]) -> None:
    assert 0.0 < real_world["propellant"] <= 45.0


def test_attitude_error_after_60_s(real_world: dict[str, Any]) -> None:
    assert real_world["summary"]["max_attitude_error_deg"] <= 3.0


def test_miss_and_peak_load_factor(real_world: dict[str, Any]) -> None:
    assert real_world["summary"]["miss_distance_km"] <= 0.5
    assert real_world["summary"]["peak_load_factor_g"] <= 3.7
