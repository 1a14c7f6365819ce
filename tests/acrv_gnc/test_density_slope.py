"""The guidance's sensed density slope and the bank shaping's step time.

Independent truths: drag generated from the US76 table of acrv_sim (ussa1976-generated) times a
density factor of known log-slope, flown down a constant flight-path angle; and the ITAE filter
of acrv_gnc.itae_filter (the discrete zero-order-hold form of Eq. 46, a separate implementation
from the guidance's closed-form step response).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from acrv_gnc.guidance.core import shaping_step_response, shaping_step_time_s
from acrv_gnc.guidance.load_limiter import DensitySlopeEstimate
from acrv_gnc.itae_filter import ItaeFilter, ItaeFilterConfig
from acrv_sim.models.atmosphere import us76

_BALLISTIC = 0.004  # C_D A / (2 m) [m^2/kg], any constant: the estimate must not depend on it


def _descend(slope_per_m: float, sink_rate_m_s: float, seconds: int = 20) -> DensitySlopeEstimate:
    """1 Hz guidance calls down from 52 km at sink_rate_m_s, speed falling 40 m/s each second,
    density = US76 x exp(slope (h - 52 km)); the estimate after ``seconds`` calls (4 s memory)."""
    estimate = DensitySlopeEstimate.start(1)
    forgetting = math.exp(-1.0 / 4.0)
    for k in range(seconds):
        altitude = 52e3 - sink_rate_m_s * k
        speed = 5000.0 - 40.0 * k
        density = float(us76(np.array([altitude])).density_kg_m3[0])
        density *= math.exp(slope_per_m * (altitude - 52e3))
        drag = _BALLISTIC * density * speed**2
        estimate.update(
            np.array([altitude]), np.array([speed]), np.array([drag]), np.array([True]), forgetting
        )
    return estimate


@pytest.mark.parametrize("slope_per_m", [-5e-5, -2e-5, 3e-5])
def test_density_slope_is_found_from_the_sensed_drag(slope_per_m: float) -> None:
    # A density factor 0.80 -> 0.94 over 3 km is -5e-5 1/m. Band 15 %: the prior (100 m)^2
    # against ~4.5 x (130 m)^2 of forgotten descent shrinks the fit by 12 %; the onboard
    # shape's deviation from the table (2e-3 in log) adds < 1e-6 1/m. A sign error, or no
    # subtraction of the standard shape (its own slope is -1.2e-4 1/m), fails.
    found = float(_descend(slope_per_m, 130.0).slope_per_m[0])
    assert found == pytest.approx(slope_per_m, rel=0.15)


def test_no_descent_no_slope() -> None:
    # Level flight: the altitude does not change, so the drag's change (the deceleration,
    # removed with V^2) says nothing about the density's slope; the prior keeps it at 0.
    found = float(_descend(-5e-5, 0.0).slope_per_m[0])
    assert found == pytest.approx(0.0, abs=1e-9)


def test_no_sample_no_slope() -> None:
    estimate = DensitySlopeEstimate.start(3)
    estimate.update(
        np.full(3, 50e3), np.full(3, 5e3), np.full(3, 30.0), np.array([False, True, False]), 0.8
    )
    assert np.all(estimate.slope_per_m == 0.0)


@pytest.mark.parametrize("fraction", [0.1, 0.3, 0.44, 0.63, 0.9])
def test_shaping_step_time_is_the_itae_filters(fraction: float) -> None:
    # The ITAE filter (Eq. 46, 50 Hz) at rest at 0 (its first input), then stepped to 1: the
    # first sample at or above fraction.
    itae = ItaeFilter()
    itae.step(np.array([0.0]))
    t_cross = math.nan
    for k in range(50 * 60):
        if float(itae.step(np.array([1.0])).bank_angle[0]) >= fraction:
            t_cross = k / 50.0  # the step acts from the second call on
            break
    table = shaping_step_response(ItaeFilterConfig())
    assert float(shaping_step_time_s(np.array(fraction), table)) == pytest.approx(t_cross, abs=0.05)
