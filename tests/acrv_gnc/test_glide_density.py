"""The final-phase glide's onboard density shape (load_limiter.glide_log_density): the US76 shape
plus a correction ln(rho_onboard / rho_US76) in altitude.

Truth: the glide takes the sensed drag at its start and scales it with the density ratio, so only
the shape counts (a correction constant in altitude changes nothing); the correction
interpolates linearly in altitude and is held beyond its ends.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from acrv_gnc.guidance.load_limiter import (
    NO_DENSITY_CORRECTION,
    check_glide_density_correction,
    earth_rotation_terms,
    glide_density_correction_arrays,
    glide_log_density,
    glide_range,
    standard_log_density,
)
from acrv_gnc.guidance.trim_schedule import NO_TRIM_AERO_SCHEDULE

R_EARTH_M = 6378137.0
# A final-phase start like the nominal's (29.4 km, 690 m/s, -15 deg, 17 m/s^2 of drag, L/D 0.40).
H0_M, V0_M_S, GAMMA0_RAD, DRAG0_M_S2, LD0 = 29400.0, 690.0, math.radians(-15.0), 17.0, 0.40


def _glide(correction: tuple[np.ndarray, np.ndarray]) -> float:
    r0 = R_EARTH_M + H0_M
    rotation = earth_rotation_terms(r0, 0.1, 1.0)
    distance = glide_range(
        r0, H0_M, V0_M_S, GAMMA0_RAD, DRAG0_M_S2, LD0, rotation, math.radians(3.0), 7000.0,
        0.5, NO_TRIM_AERO_SCHEDULE, 2.3, correction,
    )  # fmt: skip
    return float(distance)


def test_no_correction_is_the_us76_shape() -> None:
    for h in (0.0, 7000.0, 16000.0, 29400.0, 60000.0):
        assert glide_log_density(h, NO_DENSITY_CORRECTION) == standard_log_density(h)


def test_the_correction_is_linear_in_altitude_and_held_beyond_its_ends() -> None:
    correction = glide_density_correction_arrays((10000.0, 20000.0), (0.1, -0.1))
    for h, c in ((5000.0, 0.1), (10000.0, 0.1), (15000.0, 0.0), (17500.0, -0.05), (40000.0, -0.1)):
        expected = standard_log_density(h) + c
        assert glide_log_density(h, correction) == pytest.approx(expected, abs=1e-12)


def test_a_uniform_correction_leaves_the_glide_unchanged() -> None:
    """Only ratios of density enter: a factor e^0.3 at every altitude flies the same range."""
    uniform = glide_density_correction_arrays((0.0, 40000.0), (0.3, 0.3))
    assert _glide(uniform) == pytest.approx(_glide(NO_DENSITY_CORRECTION), rel=1e-12)


@pytest.mark.parametrize(
    ("altitudes", "ratios", "fragment"),
    [
        ((0.0,), (0.0,), "same number (>= 2)"),
        ((0.0, 1000.0), (0.0,), "same number (>= 2)"),
        ((1000.0, 1000.0), (0.0, 0.0), "increasing"),
        ((-1.0, 1000.0), (0.0, 0.0), ">= 0"),
        ((0.0, 1000.0), (0.0, math.nan), "finite"),
        ((0.0, 1000.0), (0.0, 1.5), "[-1, 1]"),
    ],
)
def test_bad_corrections_are_refused(
    altitudes: tuple[float, ...], ratios: tuple[float, ...], fragment: str
) -> None:
    with pytest.raises(ValueError, match=None) as error:
        check_glide_density_correction(altitudes, ratios)
    assert fragment in str(error.value)


def test_empty_correction_is_accepted() -> None:
    check_glide_density_correction((), ())
