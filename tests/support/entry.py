"""The 3-DOF nominal entry flown at a constant bank: the truth the onboard predictors are tested on."""

from __future__ import annotations

import math

import numpy as np

from acrv_sim.models.point_mass import PointMassModel, Trajectory, entry_state_eci, simulate


def fly_constant_bank(
    bank_deg: float, terminal_altitude_m: float, max_time_s: float = 1500.0
) -> Trajectory:
    """The nominal entry interface (5 deg S, 160 deg W, 120 km, 7870 m/s, -2 deg, heading 60 deg)
    flown by the point-mass simulator (J2, rotating US76, trim aerodynamics, RK4 at 0.5 s) at a
    constant bank down to terminal_altitude_m."""
    r0, v0 = entry_state_eci(
        math.radians(-5.0), math.radians(-160.0), 120e3, 7870.0, math.radians(-2.0),
        math.radians(60.0),
    )  # fmt: skip
    bank = math.radians(bank_deg)
    return simulate(
        PointMassModel(), r0, v0, lambda *_: np.array([bank]), dt_s=0.5,
        terminal_altitude_m=terminal_altitude_m, max_time_s=max_time_s,
    )  # fmt: skip
