"""The layer barrier (the load barrier flown with the sensed density slope) in a steepening layer.

Independent truth: a planar point mass over a non-rotating spherical Earth written here (RK4,
0.1 s), its density the US76 table of acrv_sim times a layer factor exp(s (h - 51 km)) from 51
down to 48 km, held below (s = -5e-5 1/m: the density grows 16 % more than the standard shape over
those 3 km, as a dispersed profile's 0.80 -> 0.94); the bank through the ITAE filter of Eq. 46. The guidance side sees
only what it would sense: drag, speed, altitude, flight-path angle, L/D.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from acrv_gnc.constants import EARTH_GM_M3_S2, STANDARD_GRAVITY_M_S2
from acrv_gnc.guidance.load_limiter import DensitySlopeEstimate, SensedState
from acrv_gnc.guidance.predictor_corrector import load_barrier_cos_bank
from acrv_gnc.itae_filter import ItaeFilter, ItaeFilterConfig
from acrv_sim.models.atmosphere import us76

_RADIUS_M = 6378137.0
_LIFT_TO_DRAG = 0.3
_LAYER_TOP_M = 51e3
_LAYER_BOTTOM_M = 48e3
_LAYER_SLOPE_PER_M = -5e-5
_LIMIT_G = 3.85
_PLAN_COS_BANK = 0.2  # a range-shedding plan that keeps diving


def _density(altitude_m: float, layer: bool) -> float:
    rho = float(us76(np.array([altitude_m])).density_kg_m3[0])
    if layer and altitude_m < _LAYER_TOP_M:
        depth = max(altitude_m, _LAYER_BOTTOM_M) - _LAYER_TOP_M
        rho *= math.exp(_LAYER_SLOPE_PER_M * depth)
    return rho


def _fly(use_slope: bool, layer: bool = True) -> float:
    """Peak load factor [g] of 120 s flown from a 3.3 g plateau at 52 km, the command
    max(plan, barrier) at 1 Hz."""
    h, v, gamma = 52e3, 5000.0, math.radians(-1.6)
    ballistic = 3.3 * STANDARD_GRAVITY_M_S2 / math.sqrt(1 + _LIFT_TO_DRAG**2)
    ballistic /= _density(h, layer) * v * v  # drag = ballistic * rho * V^2
    shaping = ItaeFilter(ItaeFilterConfig(rate_hz=10.0))
    estimate = DensitySlopeEstimate.start(1)
    u_command = _PLAN_COS_BANK
    peak = 0.0

    def rates(state: np.ndarray, u: float) -> np.ndarray:
        h_, v_, g_ = state
        r = _RADIUS_M + h_
        grav = EARTH_GM_M3_S2 / r**2
        drag = ballistic * _density(h_, layer) * v_ * v_
        return np.array([
            v_ * math.sin(g_),
            -drag - grav * math.sin(g_),
            _LIFT_TO_DRAG * drag * u / v_ + (v_ / r - grav / v_) * math.cos(g_),
        ])  # fmt: skip

    state = np.array([h, v, gamma])
    for k in range(1200):
        h, v, gamma = state
        drag = ballistic * _density(h, layer) * v * v
        peak = max(peak, drag * math.sqrt(1 + _LIFT_TO_DRAG**2) / STANDARD_GRAVITY_M_S2)
        if k % 10 == 0:  # the guidance call, 1 Hz
            estimate.update(
                np.array([h]), np.array([v]), np.array([drag]), np.array([True]),
                math.exp(-1.0 / 4.0),
            )  # fmt: skip
            sensed = SensedState(
                np.array([_RADIUS_M + h]), np.array([h]), np.array([v]), np.array([gamma]),
                np.array([drag]), np.array([_LIFT_TO_DRAG]), np.array([0.5 * math.pi]),
                np.array([0.0]),
            )  # fmt: skip
            slope = np.minimum(estimate.slope_per_m, 0.0) if use_slope else None
            floor = load_barrier_cos_bank(
                sensed, np.array([u_command]), load_limit_g=_LIMIT_G, omega_rad_s=0.07,
                lead_time_s=6.0, density_slope_per_m=slope,
            )  # fmt: skip
            u_command = float(np.clip(max(_PLAN_COS_BANK, floor[0]), -0.866, 0.966))
        u_flown = math.cos(float(shaping.step(np.array([math.acos(u_command)])).bank_angle[0]))
        dt = 0.1
        k1 = rates(state, u_flown)
        k2 = rates(state + 0.5 * dt * k1, u_flown)
        k3 = rates(state + 0.5 * dt * k2, u_flown)
        k4 = rates(state + dt * k3, u_flown)
        state = state + dt / 6.0 * (k1 + 2 * k2 + 2 * k3 + k4)
    return peak


def test_layer_barrier_keeps_the_load_under_the_mission_limit_in_a_steepening_layer() -> None:
    with_slope = _fly(use_slope=True)
    without_slope = _fly(use_slope=False)
    # Requirement: under the 4 g mission limit (measured 3.97 g). The same barrier blind to the
    # layer (the standard shape's scale height) breaks it here (measured 4.06 g): the scenario
    # needs the estimate, and a sign error in it or no estimate fails the first assertion.
    assert with_slope < 4.0
    assert without_slope > 4.0


def test_no_layer_no_change() -> None:
    # In the standard atmosphere the estimate stays near 0 and the barrier flies as without it.
    assert _fly(use_slope=True, layer=False) == pytest.approx(
        _fly(use_slope=False, layer=False), abs=0.02
    )
