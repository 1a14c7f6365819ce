"""The nominal entry flown in-process against the GNC requirements (not against today's numbers).

Bounds (issue "GNC that keeps its limits", nominal goals): miss <= 0.5 km, peak load factor
<= 3.7 g (0.3 g below the 4 g mission limit), max attitude error after 60 s <= 3 deg, RCS
propellant <= 45 kg, and the continuous torque command of the attitude law (before the
modulator) within the thruster amplitude E on every axis in >= 99 % of the control ticks (the
paper: E must exceed the commanded torque for the modulator to work). Propellant here is the
plant's truth (mass lost), not the modulator's own count.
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
    u = np.abs(nominal["commands"])
    share_over = (u > E_N_M).mean(axis=0)
    assert np.all(share_over <= 0.01), share_over
