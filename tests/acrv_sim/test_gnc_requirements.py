"""The nominal entry flown in-process against the GNC requirements (not against today's numbers).

The default run: the harder world (Apollo aerodynamics over Mach, NRLMSIS, HWM14 winds, tanks)
with the INS/GNSS navigator. Bounds (issue "GNC qualified in that world", nominal goals): miss
<= 0.5 km, peak load factor <= 3.7 g (0.3 g below the 4 g mission limit), max attitude error
after 60 s <= 3 deg, RCS propellant <= 45 kg, and the attitude law's continuous torque command
(before the modulator) within the thruster amplitude E on every axis at every control tick,
bank reversals included (the paper: E must exceed the commanded torque for the modulator to
work). The engines agree to the last digit (tests/acrv_sim/test_run_e2e.py), so the ROS graph
meets them when this does. Propellant here is the plant's truth (mass lost), not the
modulator's own count.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest

from acrv_sim.config.run_config import load_run_config
from support.nominal_flight import fly_with_commands

E_N_M = np.array([800.0, 200.0, 400.0])  # paper Eq. 53-55


@pytest.fixture(scope="module")
def nominal() -> dict[str, Any]:
    config = load_run_config()
    return fly_with_commands(config)


def test_nominal_lands_within_half_a_kilometre(nominal: dict[str, Any]) -> None:
    assert nominal["summary"]["end_condition"] == "altitude"
    assert nominal["summary"]["miss_distance_km"] <= 0.5


def test_nominal_peak_load_factor_keeps_the_margin(nominal: dict[str, Any]) -> None:
    assert nominal["summary"]["peak_load_factor_g"] <= 3.7


def test_nominal_attitude_error_after_60_s(nominal: dict[str, Any]) -> None:
    assert nominal["summary"]["max_attitude_error_deg"] <= 3.0


def test_nominal_propellant_from_the_plant(nominal: dict[str, Any]) -> None:
    assert 0.0 < nominal["propellant"] <= 45.0
    # The modulator's own count agrees with the mass the plant lost (same thrusters, same Isp).
    assert nominal["summary"]["propellant_kg"] == pytest.approx(nominal["propellant"], rel=1e-6)


def test_nominal_command_within_thruster_authority(nominal: dict[str, Any]) -> None:
    worst = np.abs(nominal["commands"]).max(axis=0) / E_N_M
    assert np.all(worst <= 1.0), worst


def test_published_navigation_within_the_filter_3_sigma_at_the_end(nominal: dict[str, Any]) -> None:
    # the output smoothing's lag (docs/navigation.md) does not take the published navigation
    # outside what the filter claims
    truth, nav, sigma = nominal["truth"], nominal["nav"], nominal["sigma"]
    for key, block in (("position_eci", slice(0, 3)), ("velocity_eci", slice(3, 6))):
        error = np.asarray(truth[key], float).reshape(3) - np.asarray(nav[key], float).reshape(3)
        assert np.linalg.norm(error) <= 3.0 * np.linalg.norm(sigma[block]), key
