"""The Mach-alpha aerodynamic database (vehicle.aero.model: apollo) against its sources.

Truth: the Apollo command module trim table of NASA MSC Internal Note 69-FM-137, Table I(d),
typed here from the report (not read from the data file); hand computations of the kernel's force
and moment from the checked-in CSV files with numpy's interp (not the kernel's code); the
published sign change of the pitch damping (dynamically unstable below Mach 2, NTRS 20110015371).
"""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest

from acrv_gnc.constants import EARTH_EQUATORIAL_RADIUS_M, EARTH_ROTATION_RATE_RAD_S
from acrv_sim.campaigns.dispersions import (
    AERO_DATABASE_NAMES,
    SCALAR_NAMES,
    BatchDispersion,
    aero_database_draws,
    dispersion_config,
    draw_case,
)
from acrv_sim.config.scenario import load_scenario
from acrv_sim.models import kernel
from acrv_sim.models.aero_database import (
    APOLLO_CG_FROM_VERTEX_M,
    DATABASE_PATH,
    MACH_TABLE_PATH,
    TRIM_PATH,
)
from acrv_sim.models.plant import PlantCore

# MSC Internal Note 69-FM-137, Table I(d): Mach, trim alpha [deg], CL, CD, CL/CD (as printed)
SOURCE = (
    (0.20, 170.95, 0.23170, 0.82584, 0.28057),
    (0.40, 167.63, 0.23412, 0.85478, 0.27390),
    (0.70, 165.01, 0.25619, 0.98912, 0.25901),
    (0.90, 160.33, 0.31180, 1.07015, 0.29136),
    (1.10, 155.72, 0.48050, 1.17974, 0.40729),
    (1.20, 155.37, 0.46690, 1.16513, 0.40074),
    (1.35, 154.73, 0.54953, 1.28744, 0.42684),
    (1.65, 153.92, 0.54084, 1.27440, 0.42439),
    (2.00, 153.98, 0.52572, 1.28613, 0.40876),
    (2.40, 154.42, 0.49986, 1.25612, 0.39794),
    (3.00, 154.87, 0.47174, 1.23227, 0.38282),
    (4.00, 156.77, 0.43414, 1.22682, 0.35387),
    (10.00, 157.40, 0.42155, 1.23698, 0.34079),
    (20.50, 160.70, 0.37900, 1.30136, 0.29124),
)  # fmt: skip
# The source's centre of mass: X = 1040.90 in, Z = 5.80 in, vertex at X = 1000 in, D = 154 in
SOURCE_CG_D = (40.90 / 154.0, 0.0, 5.80 / 154.0)
DIAMETER_M = 4.5
ALTITUDE_M = 40e3


def _csv(path: object) -> np.ndarray:
    """A numeric CSV with '#' header lines and (for the source table) a plain column-name row."""
    lines = [line for line in open(str(path)) if not line.startswith("#")]
    if lines[0][0].isalpha():
        lines = lines[1:]
    return np.loadtxt(lines, delimiter=",", ndmin=2)


def test_trim_file_is_the_source_table() -> None:
    """The data file holds the report's numbers, and each printed CL/CD matches its L/D column
    (a check of the typed CL and CD digits: the ratio of two 5-digit numbers to 1.5e-5)."""
    data = _csv(TRIM_PATH)
    np.testing.assert_array_equal(data, np.array(SOURCE))
    for _, _, cl, cd, ld in SOURCE:
        assert cl / cd == pytest.approx(ld, abs=1.5e-5)


def _plant(model: str = "apollo", cg: tuple[float, ...] = APOLLO_CG_FROM_VERTEX_M) -> PlantCore:
    scenario = load_scenario(
        overrides={
            "vehicle.aero.model": model,
            "vehicle.aero.cg_from_vertex_m": str(list(cg)),
            "vehicle.propellant.model": "fixed",  # the centre of mass where the source's is
            "environment.atmosphere": "us76",  # the speed of sound _set_air assumes
            "environment.wind.model": "constant",  # still air: air velocity = body velocity
        }
    )
    scenario = replace(scenario, vehicle=replace(scenario.vehicle, reference_length_m=DIAMETER_M))
    return PlantCore(scenario, batch_size=1)


def _set_air(
    plant: PlantCore, speed: float, alpha_deg: float, roll_deg: float = 0.0, rates=(0.0, 0.0, 0.0)
) -> None:
    """Body = ECI (q = identity) over the equator at ALTITUDE_M; body air velocity of `speed`
    at total angle of attack alpha, its transverse part rolled by roll_deg from body z."""
    r = EARTH_EQUATORIAL_RADIUS_M + ALTITUDE_M
    a, phi = math.radians(alpha_deg), math.radians(roll_deg)
    v_air = speed * np.array(
        [math.cos(a), math.sin(a) * math.sin(phi), math.sin(a) * math.cos(phi)]
    )
    plant.state[0, 0:3] = (r, 0.0, 0.0)
    plant.state[0, 3:6] = v_air + np.array([0.0, EARTH_ROTATION_RATE_RAD_S * r, 0.0])
    plant.state[0, 6:10] = (0.0, 0.0, 0.0, 1.0)
    plant.state[0, 10:13] = rates


def _speed_for_mach(plant: PlantCore, mach: float) -> float:
    _set_air(plant, 1000.0, 160.0)
    _, aux = plant.derivatives()
    return mach * float(aux[0, kernel.A_SOUND])


def _aero(plant: PlantCore) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    _, aux = plant.derivatives()
    return (
        aux[0, kernel.A_FORCE : kernel.A_FORCE + 3],
        aux[0, kernel.A_TORQUE : kernel.A_TORQUE + 3],
        aux[0],
    )


@pytest.mark.parametrize("row", SOURCE, ids=[f"M{r[0]:g}" for r in SOURCE])
def test_kernel_trims_where_the_source_does(row: tuple[float, ...]) -> None:
    """At the source's centre of mass (scaled to D = 4.5 m), the kernel's pitching moment
    vanishes at the published trim angle and the force there has the published L/D, at all 14
    Mach numbers. Tolerances: half the report's last printed digit, 0.005 deg, and 5e-5 in L/D
    (its 5-digit rounding, 1.5e-5, plus the linear interpolation of the 0.25 deg table). The trim
    is statically stable (a nose-up perturbation gives a nose-down moment)."""
    mach, alpha_src, _, _, ld_src = row
    plant = _plant()
    speed = _speed_for_mach(plant, mach)

    def pitching(alpha_deg: float) -> float:
        _set_air(plant, speed, alpha_deg)
        return float(_aero(plant)[1][1])

    lo, hi = alpha_src - 3.0, min(alpha_src + 3.0, 179.9)
    assert pitching(lo) * pitching(hi) < 0.0
    for _ in range(50):
        mid = 0.5 * (lo + hi)
        if pitching(lo) * pitching(mid) <= 0.0:
            hi = mid
        else:
            lo = mid
    trim = 0.5 * (lo + hi)
    assert trim == pytest.approx(alpha_src, abs=0.005)
    _set_air(plant, speed, trim)
    force, _, aux = _aero(plant)
    assert float(aux[kernel.A_MACH]) == pytest.approx(mach, rel=1e-12)
    a = math.radians(trim)
    lift = force @ np.array([math.sin(a), 0.0, -math.cos(a)])
    drag = -force @ np.array([math.cos(a), 0.0, math.sin(a)])
    assert lift / drag == pytest.approx(ld_src, abs=5e-5)
    # static stability: dM_y/dalpha < 0 about the trim (the capsule returns to it)
    assert pitching(trim + 1.0) < 0.0 < pitching(trim - 1.0)


def test_database_file_reproduces_the_source_at_the_trim_points() -> None:
    """CL and CD from the database's (ca, cn) row of each source Mach, at the source's trim
    angle, equal the source's within 1e-4 (linear interpolation of the 0.25 deg grid)."""
    rows = _csv(DATABASE_PATH)
    for j, (_, alpha_deg, cl, cd, _) in enumerate(SOURCE):
        block = rows[rows[:, 0] == SOURCE[j][0]]
        ca = np.interp(alpha_deg, block[:, 1], block[:, 2])
        cn = np.interp(alpha_deg, block[:, 1], block[:, 3])
        a = math.radians(alpha_deg)
        assert ca * math.sin(a) - cn * math.cos(a) == pytest.approx(cl, abs=1e-4)
        assert -(ca * math.cos(a) + cn * math.sin(a)) == pytest.approx(cd, abs=1e-4)
        # axisymmetry: no normal force or moment at 180 deg
        assert block[-1, 1] == 180.0 and abs(block[-1, 3]) < 1e-12 and abs(block[-1, 4]) < 1e-12


def _hand(mach: float, alpha_deg: float, draws: np.ndarray) -> tuple[float, ...]:
    """(cx, ct, cm_vertex, damping) from the CSV files with np.interp (alpha then Mach)."""
    rows, table = _csv(DATABASE_PATH), _csv(MACH_TABLE_PATH)
    breaks = table[:, 0]
    m = min(max(mach, breaks[0]), breaks[-1])
    j = min(int(np.searchsorted(breaks, m, side="right")) - 1, breaks.size - 2)
    f = (m - breaks[j]) / (breaks[j + 1] - breaks[j])
    out = []
    for col in (2, 3, 4):
        values = [
            np.interp(
                alpha_deg,
                rows[rows[:, 0] == breaks[i]][:, 1],
                rows[rows[:, 0] == breaks[i]][:, col],
            )
            for i in (j, j + 1)
        ]
        out.append((1 - f) * values[0] + f * values[1])
    per_mach = [(1 - f) * table[j, c] + f * table[j + 1, c] for c in range(1, 6)]
    damping, s_ca, s_cn, s_cm, s_damp = per_mach
    return (
        out[0] * (1 + draws[0] * s_ca),
        out[1] + draws[1] * s_cn,
        out[2] + draws[2] * s_cm,
        damping + draws[3] * s_damp,
    )


@pytest.mark.parametrize(
    ("mach", "alpha_deg", "roll_deg", "draws"),
    [
        (1.5, 150.3, 0.0, (0.0, 0.0, 0.0, 0.0)),
        (6.2, 158.7, 35.0, (1.0, -2.0, 0.5, 1.5)),
        (0.55, 172.1, -120.0, (-1.0, 1.0, -1.0, -1.0)),
        (25.0, 145.0, 90.0, (0.0, 0.0, 0.0, 0.0)),  # beyond the last breakpoint: held
    ],
)
def test_kernel_force_and_moment_equal_a_hand_computation(
    mach: float, alpha_deg: float, roll_deg: float, draws: tuple[float, ...]
) -> None:
    """Force, moment about the centre of mass (with damping at nonzero body rates) and the
    group draws, against the CSVs interpolated by hand; any roll of the transverse flow gives
    the same coefficients (axisymmetry, side force and yaw moment from the total alpha)."""
    cg = (1.19, 0.01, 0.17)
    rates = (0.02, -0.03, 0.05)
    plant = _plant(cg=cg)
    plant.params[0, kernel.P_AERO_DB_DRAW : kernel.P_AERO_DB_DRAW + 4] = draws
    speed = _speed_for_mach(plant, mach)
    _set_air(plant, speed, alpha_deg, roll_deg, rates)
    force, moment, aux = _aero(plant)
    cx, ct, cm, damping = _hand(mach, alpha_deg, np.asarray(draws))
    rho, v = float(aux[kernel.A_DENSITY]), float(aux[kernel.A_AIRSPEED])
    qs = 0.5 * rho * v * v * plant.scenario.vehicle.reference_area_m2
    phi = math.radians(roll_deg)
    t = np.array([0.0, math.sin(phi), math.cos(phi)])
    expected_force = qs * (cx * np.array([1.0, 0.0, 0.0]) + ct * t)
    m_vertex = qs * DIAMETER_M * cm * np.array([0.0, t[2], -t[1]])
    damp = 0.25 * rho * v * plant.scenario.vehicle.reference_area_m2 * DIAMETER_M**2
    c_roll = plant.scenario.vehicle.aero.damping_derivatives[0]
    expected_moment = (
        m_vertex
        - np.cross(cg, expected_force)
        + damp * np.array([c_roll, damping, damping]) * np.array(rates)
    )
    np.testing.assert_allclose(force, expected_force, rtol=1e-9, atol=1e-9 * np.abs(qs))
    np.testing.assert_allclose(moment, expected_moment, rtol=1e-9, atol=1e-9 * np.abs(qs))


@pytest.mark.parametrize("mach", [0.3, 0.9, 1.2, 1.8, 2.0, 2.2, 3.0, 6.0, 20.0])
def test_damping_is_unstable_below_mach_2_and_damped_above(mach: float) -> None:
    """The kernel's pitch and yaw damping moment per body rate has the sign the source gives:
    positive Cmq + Cm_alpha_dot (dynamic instability) below Mach 2, negative above, zero at 2."""
    plant = _plant()
    speed = _speed_for_mach(plant, mach)
    _set_air(plant, speed, 160.0)
    base = _aero(plant)[1]
    _set_air(plant, speed, 160.0, rates=(0.0, 0.01, 0.01))
    delta = _aero(plant)[1] - base
    if mach < 2.0:
        assert delta[1] > 0.0 and delta[2] > 0.0
    elif mach > 2.0:
        assert delta[1] < 0.0 and delta[2] < 0.0
    else:
        assert abs(delta[1]) < 1e-9 * abs(base[1]) and abs(delta[2]) < 1e-9 * abs(base[1])


def test_newtonian_model_ignores_the_database_rows() -> None:
    """The database draws change nothing for the Newtonian model; they do change the database
    model (so the rows reach the kernel)."""
    for model, changes in (("newtonian", False), ("apollo", True)):
        plant = _plant(model)
        speed = _speed_for_mach(plant, 1.5)
        _set_air(plant, speed, 157.0, 20.0, (0.01, 0.02, 0.03))
        before = plant.derivatives()[0].copy()
        plant.params[0, kernel.P_AERO_DB_DRAW : kernel.P_AERO_DB_DRAW + 4] = (1.0, 1.0, 1.0, 1.0)
        after = plant.derivatives()[0]
        assert np.array_equal(before, after) is not changes


def test_aero_database_draws_come_from_their_own_stream() -> None:
    """Case i of seed s: the four group draws are the standard normals of
    SeedSequence([s, i, 26001]) times the configured multiplier; the other draws are the same
    with or without them; the plant row gets them."""
    on = dispersion_config(
        {"aero_database": {"ca_sigmas": 1.0, "cn_sigmas": 2.0, "cm_sigmas": 0.5}}
    )
    off = dispersion_config({})
    for seed, index in ((1, 0), (7, 123)):
        normals = np.random.default_rng(
            np.random.SeedSequence([seed, index, 26001])
        ).standard_normal(4)
        got = aero_database_draws(on, seed, index)
        assert [got[n] for n in AERO_DATABASE_NAMES] == list(normals * [1.0, 2.0, 0.5, 0.0])
        a, b = draw_case(on, seed, index), draw_case(off, seed, index)
        assert all(a.values[n] == b.values[n] for n in SCALAR_NAMES)
        assert a.density_factors == b.density_factors
    draws = [draw_case(on, 3, i) for i in (5, 2)]
    plant = _plant()
    plant = PlantCore(plant.scenario, batch_size=2)
    BatchDispersion(draws).plant_setup(plant)
    for i, draw in enumerate(draws):
        row = plant.params[i, kernel.P_AERO_DB_DRAW : kernel.P_AERO_DB_DRAW + 4]
        assert list(row) == [draw.values[n] for n in AERO_DATABASE_NAMES]


def test_hypersonic_trim_agrees_with_the_apollo_7_flight_within_the_stated_uncertainty() -> None:
    """An independent flight source: Apollo 7's hypersonic trim CL = 0.392, CD = 1.281 (L/D
    0.306; NASA MSC Internal Note 69-FM-89, Table IIb, as docs/design.md cites it). At Mach 25
    (held beyond the last breakpoint) and its trim, the database's L/D is within the stated 3-sigma
    L/D uncertainty (0.03) and its CD within the 3-sigma CA uncertainty (3 x 2 %)."""
    plant = _plant()
    speed = _speed_for_mach(plant, 25.0)

    def pitching(alpha_deg: float) -> float:
        _set_air(plant, speed, alpha_deg)
        return float(_aero(plant)[1][1])

    lo, hi = 150.0, 170.0
    for _ in range(50):
        mid = 0.5 * (lo + hi)
        lo, hi = (lo, mid) if pitching(lo) * pitching(mid) <= 0.0 else (mid, hi)
    _set_air(plant, speed, lo)
    force, _, aux = _aero(plant)
    a = math.radians(lo)
    area = plant.scenario.vehicle.reference_area_m2
    qs = 0.5 * aux[kernel.A_DENSITY] * aux[kernel.A_AIRSPEED] ** 2 * area
    lift = force @ np.array([math.sin(a), 0.0, -math.cos(a)]) / qs
    drag = -force @ np.array([math.cos(a), 0.0, math.sin(a)]) / qs
    assert abs(lift / drag - 0.392 / 1.281) <= 0.03
    assert abs(drag / 1.281 - 1.0) <= 3 * 0.02
