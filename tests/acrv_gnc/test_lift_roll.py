"""The lift-roll compensation against a vehicle whose lift flies 6 deg beyond its bank (either way).

Independent truth: the 3-DOF closed loop (guidance 1 Hz, ITAE filter 50 Hz, point mass) with the
flown bank rotated by a known 6 deg, as a sideslip trim rolls a capsule's lift. The guidance must
find that offset from the sensed accelerations alone and land inside the nominal goal.
"""

from __future__ import annotations

import math
from types import SimpleNamespace
from typing import Any

import pytest

from acrv_gnc.guidance import GuidanceConfig, GuidanceCore, ReferenceTrajectory
from acrv_gnc.itae_filter import ItaeFilter
from acrv_sim.models.point_mass import DispersionCase, fly_guidance_cases


class _RolledLift:
    """The ITAE filter, with the flown bank lift_roll_rad beyond its output."""

    def __init__(self, lift_roll_rad: float) -> None:
        self._filter = ItaeFilter()
        self._roll = lift_roll_rad

    def step(self, raw: Any) -> SimpleNamespace:
        return SimpleNamespace(bank_angle=self._filter.step(raw).bank_angle + self._roll)


def _fly(config: GuidanceConfig, lift_roll_rad: float) -> tuple[GuidanceCore, float]:
    ref = ReferenceTrajectory.load()
    entry = {
        k: float(ref.settings[f"entry_{k}"])
        for k in (
            "latitude_deg", "longitude_deg", "altitude_m", "speed_m_s", "flight_path_angle_deg",
            "heading_deg",
        )
    }  # fmt: skip
    cores: list[GuidanceCore] = []

    def factory(n: int) -> GuidanceCore:
        cores.append(GuidanceCore(config, ref, n))
        return cores[-1]

    flight = fly_guidance_cases(
        entry, factory, lambda: _RolledLift(lift_roll_rad), cases=(DispersionCase("nominal"),)
    )
    return cores[0], float(flight.terminal_range_to_go_m[0])


@pytest.mark.parametrize("lift_roll_deg", [6.0, -6.0])
def test_guidance_finds_the_lift_roll_and_lands(lift_roll_deg: float) -> None:
    core, miss_m = _fly(GuidanceConfig(), math.radians(lift_roll_deg))
    offset_deg = math.degrees(float(core.lift_roll_offset_rad[0]))
    # Band 2 deg: 3 % of the vertical lift at a 60 deg bank, a third of the 9 % the 6 deg cost
    # uncompensated. Measured: 5.0 and -7.9 deg (0 deg injected: -0.8 deg); the flown-bank
    # estimate is a first-order model of F(s) and the manoeuvre limits, and drifts after the
    # reversals. With the estimate off the offset stays 0 and both cases fail.
    assert offset_deg == pytest.approx(lift_roll_deg, abs=2.0)
    assert miss_m < 1.0e3  # the closed-loop nominal goal (test_guidance_closed_loop)
