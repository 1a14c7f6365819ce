"""The onboard trim-aerodynamics schedule of the final phase's glide prediction: the scalar US76
speed of sound against the standard's table, the L/D and CD ratios against Table I(d) of the
source, and the glide prediction's invariants (a flat schedule is no schedule; only ratios count;
the subsonic L/D drop shortens the glide)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from acrv_gnc.guidance import GuidanceConfig
from acrv_gnc.guidance.load_limiter import NO_DENSITY_CORRECTION, earth_rotation_terms, glide_range
from acrv_gnc.guidance.trim_schedule import (
    NO_TRIM_AERO_SCHEDULE,
    standard_speed_of_sound_at,
    trim_aero_ratios,
    trim_aero_schedule_arrays,
)

# U.S. Standard Atmosphere 1976 (NOAA-S/T 76-1562), Table I: geometric altitude [m], speed of
# sound [m/s] (the same points tests/acrv_gnc/test_trim_schedule.py checks the numpy version at).
US76_SPEED_OF_SOUND = (
    (0.0, 340.294), (10000.0, 299.532), (20000.0, 295.069), (30000.0, 301.709),
    (40000.0, 317.189), (50000.0, 329.799),
)  # fmt: skip

# MSC Internal Note 69-FM-137, Table I(d) "Aerodynamics": Mach, trim CL, CD, L/D as printed.
TABLE_I_D = (
    (0.20, 0.23170, 0.82584, 0.28057), (0.40, 0.23412, 0.85478, 0.27390),
    (0.70, 0.25619, 0.98912, 0.25901), (0.90, 0.31180, 1.07015, 0.29136),
    (1.10, 0.48050, 1.17974, 0.40729), (1.20, 0.46690, 1.16513, 0.40074),
    (1.35, 0.54953, 1.28744, 0.42684), (1.65, 0.54084, 1.27440, 0.42439),
    (2.00, 0.52572, 1.28613, 0.40876), (2.40, 0.49986, 1.25612, 0.39794),
    (3.00, 0.47174, 1.23227, 0.38282), (4.00, 0.43414, 1.22682, 0.35387),
    (10.00, 0.42155, 1.23698, 0.34079), (20.50, 0.37900, 1.30136, 0.29124),
)  # fmt: skip
MACH = tuple(row[0] for row in TABLE_I_D)
LD = tuple(row[3] for row in TABLE_I_D)
CD = tuple(row[2] for row in TABLE_I_D)
SCHEDULE = trim_aero_schedule_arrays(MACH, LD, CD)

# A final-phase start like the nominal's in the harder world (29.4 km, 690 m/s, Mach 2.3, -15 deg).
R_EARTH_M = 6378137.0
H0_M, V0_M_S, GAMMA0_RAD, DRAG0_M_S2, LD0 = 29400.0, 690.0, math.radians(-15.0), 17.0, 0.40


@pytest.mark.parametrize(("altitude_m", "speed_m_s"), US76_SPEED_OF_SOUND)
def test_scalar_speed_of_sound_matches_the_us76_table(altitude_m: float, speed_m_s: float) -> None:
    assert standard_speed_of_sound_at(altitude_m) == pytest.approx(speed_m_s, abs=2e-3)


def test_ratios_at_the_table_breakpoints_and_between() -> None:
    for m, _, cd, ld in TABLE_I_D:
        ld_ratio, cd_ratio = trim_aero_ratios(m, 2.0, SCHEDULE)
        assert ld_ratio == pytest.approx(ld / 0.40876, rel=1e-12)
        assert cd_ratio == pytest.approx(cd / 1.28613, rel=1e-12)
    # the transonic drop: L/D 0.407 at Mach 1.1 -> 0.291 at 0.9, halfway linear in Mach
    ld_ratio, _ = trim_aero_ratios(1.0, 1.1, SCHEDULE)
    assert ld_ratio == pytest.approx(0.5 * (0.29136 + 0.40729) / 0.40729, rel=1e-12)
    # held beyond the ends; an empty schedule is (1, 1)
    assert trim_aero_ratios(0.05, 0.2, SCHEDULE) == pytest.approx((1.0, 1.0), rel=1e-12)
    assert trim_aero_ratios(0.5, 2.0, NO_TRIM_AERO_SCHEDULE) == (1.0, 1.0)


def test_the_table_is_self_consistent_as_typed() -> None:
    """CL / CD equals the printed L/D (docs/aerodynamics.md, Reading of the source table)."""
    for _, cl, cd, ld in TABLE_I_D:
        assert cl / cd == pytest.approx(ld, abs=1.5e-5)


def _glide(schedule: tuple[np.ndarray, np.ndarray, np.ndarray]) -> float:
    r0 = R_EARTH_M + H0_M
    rotation = earth_rotation_terms(r0, 0.1, 1.0)
    mach0 = V0_M_S / standard_speed_of_sound_at(H0_M)
    distance = glide_range(
        r0, H0_M, V0_M_S, GAMMA0_RAD, DRAG0_M_S2, LD0, rotation, math.radians(3.0), 7000.0,
        0.5, schedule, mach0, NO_DENSITY_CORRECTION,
    )  # fmt: skip
    return float(distance)


def test_a_flat_schedule_flies_exactly_as_none() -> None:
    held = _glide(NO_TRIM_AERO_SCHEDULE)
    flat = trim_aero_schedule_arrays((0.2, 20.5), (0.3, 0.3), (1.2, 1.2))
    assert _glide(flat) == held
    assert 5000.0 < held < 60000.0  # a final-phase glide: kilometres, not zero or orbit


def test_only_the_ratios_of_the_schedule_count() -> None:
    scaled = trim_aero_schedule_arrays(MACH, tuple(2.0 * x for x in LD), tuple(0.5 * x for x in CD))
    assert _glide(scaled) == pytest.approx(_glide(SCHEDULE), rel=1e-12)


def test_the_transonic_lift_to_drag_drop_shortens_the_glide() -> None:
    """Table I(d)'s L/D falls from 0.40 at Mach 2.3 to 0.27 subsonic: the glide flown with it
    (the terminal glide steepens to -atan(D/L)) is shorter than with the L/D sensed at Mach 2.3
    held, with the CD schedule and without it."""
    held = _glide(NO_TRIM_AERO_SCHEDULE)
    assert _glide(SCHEDULE) < 0.97 * held
    flat_cd = trim_aero_schedule_arrays(MACH, LD, (1.0,) * len(MACH))
    assert _glide(flat_cd) < 0.97 * held


@pytest.mark.parametrize(
    ("mach", "ld", "cd", "match"),
    [
        ((1.0,), (0.3,), (1.0,), "same number"),
        ((1.0, 2.0), (0.3, 0.3), (1.0,), "same number"),
        ((2.0, 1.0), (0.3, 0.3), (1.0, 1.0), "trim_aero_schedule_mach"),
        ((1.0, 2.0), (0.3, -0.1), (1.0, 1.0), "trim_lift_to_drag_schedule"),
        ((1.0, 2.0), (0.3, 0.3), (1.0, math.nan), "trim_drag_coefficient_schedule"),
    ],
)
def test_bad_trim_aero_schedules_are_refused(
    mach: tuple[float, ...], ld: tuple[float, ...], cd: tuple[float, ...], match: str
) -> None:
    with pytest.raises(ValueError, match=match):
        GuidanceConfig(
            trim_aero_schedule_mach=mach,
            trim_lift_to_drag_schedule=ld,
            trim_drag_coefficient_schedule=cd,
        )
