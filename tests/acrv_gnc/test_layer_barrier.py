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
from acrv_gnc.guidance.load_limiter import (
    DensitySlopeEstimate,
    LoadRateErrorEstimate,
    SensedState,
)
from acrv_gnc.guidance.predictor_corrector import ShapedBank, load_barrier_cos_bank, load_log_rate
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


def _fly(use_slope: bool, layer: bool = True, know_shaping: bool = False) -> float:
    """Peak load factor [g] of 120 s flown from a 3.3 g plateau at 52 km, the command
    max(plan, barrier) at 1 Hz; know_shaping: the barrier also gets the filter's bank and rate
    and the sensed load-rate error (as GuidanceCore flies it)."""
    h, v, gamma = 52e3, 5000.0, math.radians(-1.6)
    ballistic = 3.3 * STANDARD_GRAVITY_M_S2 / math.sqrt(1 + _LIFT_TO_DRAG**2)
    ballistic /= _density(h, layer) * v * v  # drag = ballistic * rho * V^2
    shaping = ItaeFilter(ItaeFilterConfig(rate_hz=10.0))
    estimate = DensitySlopeEstimate.start(1)
    rate_error = LoadRateErrorEstimate.start(1)
    u_command = _PLAN_COS_BANK
    flown = None  # the filter's last output: bank [rad] and rate [rad/s]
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
            shaped, error = None, None
            if know_shaping and flown is not None:
                shaped = ShapedBank(
                    flown.bank_angle, flown.bank_angle_rate, np.array([math.acos(u_command)])
                )
                rate_error.update(
                    np.array([drag * math.sqrt(1 + _LIFT_TO_DRAG**2) / STANDARD_GRAVITY_M_S2]),
                    load_log_rate(sensed, np.minimum(estimate.slope_per_m, 0.0)),
                    np.array([True]), 1.0, 1.0 - math.exp(-1.0 / 4.0),
                )  # fmt: skip
                error = np.minimum(rate_error.error_per_s, 0.0)
            floor = load_barrier_cos_bank(
                sensed, np.array([u_command]), load_limit_g=_LIMIT_G, omega_rad_s=0.07,
                lead_time_s=6.0, density_slope_per_m=slope, shaped_bank=shaped,
                shaping=shaping.config, load_rate_error_per_s=error,
            )  # fmt: skip
            u_command = float(np.clip(max(_PLAN_COS_BANK, floor[0]), -0.866, 0.966))
        flown = shaping.step(np.array([math.acos(u_command)]))
        u_flown = math.cos(float(flown.bank_angle[0]))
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


def test_the_shaping_state_and_the_load_rate_error_keep_more_margin() -> None:
    # F(s) lags the command more than the held command assumes: knowing the filter's bank and
    # rate (and the model's load-rate error) the barrier lifts up earlier in the same layer
    # (measured 3.90 g against 3.97 g); a sign error in the F(s) propagation (the bank moving away
    # from its command) or in the error would make it later, and the peak higher.
    knowing = _fly(use_slope=True, know_shaping=True)
    assert knowing < 4.0
    assert knowing < _fly(use_slope=True)
    # Without a layer it flies as before (the estimates stay near 0).
    assert _fly(use_slope=True, layer=False, know_shaping=True) == pytest.approx(
        _fly(use_slope=False, layer=False), abs=0.02
    )


def _plateau_state() -> SensedState:
    h, v, gamma = 50e3, 4500.0, math.radians(-1.8)
    drag = 3.6 * STANDARD_GRAVITY_M_S2 / math.sqrt(1 + _LIFT_TO_DRAG**2)
    return SensedState(
        np.array([_RADIUS_M + h]), np.array([h]), np.array([v]), np.array([gamma]),
        np.array([drag]), np.array([_LIFT_TO_DRAG]), np.array([0.5 * math.pi]), np.array([0.0]),
    )  # fmt: skip


def _barrier_with(shaped: ShapedBank | None, cos_bank: float) -> float:
    return float(
        load_barrier_cos_bank(
            _plateau_state(), np.array([cos_bank]), load_limit_g=_LIMIT_G, omega_rad_s=0.07,
            lead_time_s=6.0, shaped_bank=shaped, shaping=ItaeFilterConfig(),
        )[0]
    )  # fmt: skip


def test_a_shaping_at_rest_on_its_command_is_the_command_held() -> None:
    # F(s) has unit DC gain: at rest on the command it stays there, so the look-ahead is the one
    # with the command held (a wrong gain or sign in the propagation would move the bank).
    command = math.radians(60.0)
    at_rest = ShapedBank(np.array([command]), np.array([0.0]), np.array([command]))
    assert _barrier_with(at_rest, math.cos(command)) == pytest.approx(
        _barrier_with(None, math.cos(command)), abs=1e-9
    )


def test_a_bank_lagging_lift_down_of_its_command_raises_the_barrier() -> None:
    # The flown bank at 70 deg on its way to a 35 deg command: the vehicle has less lift up over
    # the look-ahead than with the command held and more than with 70 deg held, so the barrier
    # lies between the two.
    lagging = ShapedBank(np.array([math.radians(70.0)]), np.array([0.0]),
                         np.array([math.radians(35.0)]))  # fmt: skip
    shaped = _barrier_with(lagging, math.cos(math.radians(35.0)))
    assert _barrier_with(None, math.cos(math.radians(35.0))) < shaped
    assert shaped < _barrier_with(None, math.cos(math.radians(70.0)))


def test_the_load_rate_error_is_observed_minus_modelled() -> None:
    # A load growing 1 %/s (dy/dt = -0.01 1/s) where the model says -0.004 1/s: the error
    # converges to -0.006 1/s; an error beyond the bound is clipped; nothing sensed, no change.
    estimate = LoadRateErrorEstimate.start(2)
    model = np.array([-0.004, 0.0])
    for k in range(200):
        load = np.array([3.0 * math.exp(0.01 * k), 3.0 * math.exp(0.5 * k)])
        estimate.update(load, model, np.array([True, True]), 1.0, 0.2)
    assert estimate.error_per_s[0] == pytest.approx(-0.006, abs=1e-9)
    assert estimate.error_per_s[1] == pytest.approx(-0.02, abs=1e-9)
    before = estimate.error_per_s.copy()
    estimate.update(np.array([9.0, 9.0]), model, np.array([False, False]), 1.0, 0.2)
    assert np.array_equal(estimate.error_per_s, before)
