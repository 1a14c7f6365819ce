"""The guidance's range predictor and corrector against the 3-DOF simulator.

Independent truth: acrv_sim.models.point_mass (J2 gravity, rotating US76 atmosphere, trim aerodynamics,
RK4 at 0.5 s) flies a constant bank from the state where the load factor first reaches 1 g,
down to 30 km. Its ground range (the arc between the Earth-fixed start and end points) is what
the onboard prediction must reproduce, and the corrector, asked for that range from another
bank, must find the bank that flew it. Band: 1 % of the range flown, i.e. 5-8 km over these
500-800 km; the final phase can take out a few km of range from 700 m/s, and the corrector runs
again every second, so a 1 % prediction error is recovered long before the end. Measured:
-0.8 % (50 deg) and -0.4 % (70 deg); without the Coriolis turn the prediction is 8-11 % short,
with it reversed 15-19 % short, and either fails.
"""

from __future__ import annotations

import itertools
import math
from typing import Any

import numpy as np
import pytest

from acrv_gnc.constants import STANDARD_GRAVITY_M_S2
from acrv_gnc.frames import eci_to_ecef, flight_path_state
from acrv_gnc.guidance.geometry import target_relations
from acrv_gnc.guidance.load_limiter import SensedState, coast_range_m
from acrv_gnc.guidance.predictor_corrector import (
    BankState,
    ReversalLogic,
    load_barrier_cos_bank,
    solve_bank_offset,
)
from acrv_gnc.guidance.trim_schedule import (
    NO_TRIM_AERO_SCHEDULE,
    standard_speed_of_sound_m_s,
    trim_aero_schedule_arrays,
)
from acrv_sim.models.point_mass import PointMassModel, simulate
from support.entry import fly_constant_bank

LIFT_TO_DRAG = 0.4154 / 1.3697  # the trim CL / CD of the point-mass vehicle
EARTH_RADIUS_M = 6378137.0
FINAL_ALTITUDE_M = 30e3


def _earth_fixed(r_eci: np.ndarray, time_s: float) -> np.ndarray:
    return np.asarray(eci_to_ecef(r_eci, time_s))


def _fly(bank_deg: float) -> tuple[dict[str, Any], float]:
    """The state at the first 1 g of the nominal entry flown at a constant bank, and the true
    ground range from there to 30 km altitude."""
    flight = fly_constant_bank(bank_deg, terminal_altitude_m=FINAL_ALTITUDE_M)
    load = flight.load_factor[:, 0]
    i = int(np.argmax(load >= 1.0))
    last = int(np.flatnonzero(np.isfinite(flight.altitude_m[:, 0]))[-1])
    r, v = flight.position_eci[i, 0], flight.velocity_eci[i, 0]
    a = _earth_fixed(r, float(flight.time_s[i]))
    b = _earth_fixed(flight.position_eci[last, 0], float(flight.time_s[last]))
    arc = math.atan2(np.linalg.norm(np.cross(a, b)), float(np.dot(a, b)))
    speed, gamma, heading = (float(x) for x in flight_path_state(r, v))
    radius = float(np.linalg.norm(r))
    state = {
        "position_eci": r,
        "velocity_eci": v,
        "time_s": float(flight.time_s[i]),
        "radius": radius,
        "altitude": float(flight.altitude_m[i, 0]),
        "speed": speed,
        "gamma": gamma,
        "drag": float(load[i]) * STANDARD_GRAVITY_M_S2 / math.sqrt(1.0 + LIFT_TO_DRAG**2),
        "latitude": math.asin(r[2] / radius),
        "heading": heading,
    }  # fmt: skip
    return state, EARTH_RADIUS_M * arc


def _sensed(state: dict[str, Any]) -> SensedState:
    """The one-vehicle SensedState of a _fly state."""
    keys = ("radius", "altitude", "speed", "gamma", "drag")
    one = lambda x: np.array([x], dtype=float)  # noqa: E731
    return SensedState(
        *(one(state[k]) for k in keys), one(LIFT_TO_DRAG), one(state["latitude"]),
        one(state["heading"]),
    )  # fmt: skip


def _solve(
    state: dict[str, Any], schedule_bank_deg: float, range_m: float, tolerance_m: float = 10.0
) -> tuple[float, float]:
    """(offset, predicted range) the corrector finds for range_m, the schedule flat at a bank
    (with a tolerance beyond any error: the prediction at the schedule's own bank)."""
    one = lambda x: np.array([x], dtype=float)  # noqa: E731
    u = math.cos(math.radians(schedule_bank_deg))
    offset, slope = one(0.0), one(2.0e6)
    schedule = (np.array([0.0, 1.0e9]), np.array([u, u]))
    predicted = solve_bank_offset(
        _sensed(state), BankState.level(one(u)), one(range_m),
        np.array([True]), offset, slope, schedule, cos_bank_limits=(-0.87, 0.97),
        response_time_s=1e-3, target_radius_m=EARTH_RADIUS_M, final_altitude_m=FINAL_ALTITUDE_M,
        final_phase_speed_m_s=0.0, load_limit_g=0.0, barrier_omega_rad_s=0.07, tolerance_m=tolerance_m,
    )  # fmt: skip
    return float(offset[0]), float(predicted[0])


@pytest.mark.parametrize("bank_deg", [50.0, 70.0])
def test_prediction_flies_the_simulators_range(bank_deg: float) -> None:
    state, true_range = _fly(bank_deg)
    offset, predicted = _solve(state, bank_deg, true_range, tolerance_m=1e12)
    assert offset == 0.0  # no iteration: the prediction of the bank flown
    assert predicted == pytest.approx(true_range, rel=0.01)


def test_corrector_finds_the_bank_that_flew_a_range() -> None:
    state, true_range = _fly(60.0)
    # from a schedule at 45 deg the corrector must come to about cos 60 - cos 45
    offset, predicted = _solve(state, 45.0, true_range)
    assert predicted == pytest.approx(true_range, abs=100.0)
    found = math.degrees(math.acos(math.cos(math.radians(45.0)) + offset))
    assert found == pytest.approx(60.0, abs=2.0)


def test_out_of_reach_ranges_fly_the_bounds() -> None:
    state, true_range = _fly(60.0)
    offset, _ = _solve(state, 60.0, 10.0 * true_range)
    assert math.cos(math.radians(60.0)) + offset == pytest.approx(0.97)
    offset, _ = _solve(state, 60.0, 0.1 * true_range)
    assert math.cos(math.radians(60.0)) + offset == pytest.approx(-0.87)


def test_barrier_needs_sensed_drag_and_lifts_up_near_the_limit() -> None:
    one = lambda x: np.array([x], dtype=float)  # noqa: E731

    def barrier(drag_m_s2: float) -> float:
        state = SensedState(
            one(6.43e6), one(55e3), one(6000.0), one(math.radians(-1.5)), one(drag_m_s2),
            one(LIFT_TO_DRAG), one(0.0), one(0.0),
        )  # fmt: skip
        return float(
            load_barrier_cos_bank(
                state, one(0.3), load_limit_g=4.0, omega_rad_s=0.07, lead_time_s=6.0
            )[0]
        )

    assert barrier(0.0) == -math.inf
    far = barrier(1.0 * STANDARD_GRAVITY_M_S2)
    near = barrier(3.6 * STANDARD_GRAVITY_M_S2)
    # far from the limit no bound (below full lift-down); near it, lift-up is required
    assert far < -1.0
    assert near > far


def _predict_scheduled(
    state: dict[str, Any], lift_to_drag: float, drag_m_s2: float,
    trim_aero: tuple[np.ndarray, np.ndarray, np.ndarray], *, in_flight: bool,
) -> float:  # fmt: skip
    """The prediction at a flat 60 deg plan from the _fly state, with the given sensed L/D and
    drag and the onboard trim-aerodynamics schedule."""
    one = lambda x: np.array([x], dtype=float)  # noqa: E731
    sensed = {**state, "drag": drag_m_s2}
    keys = ("radius", "altitude", "speed", "gamma", "drag")
    u = math.cos(math.radians(60.0))
    predicted = solve_bank_offset(
        SensedState(
            *(one(sensed[k]) for k in keys), one(lift_to_drag), one(state["latitude"]),
            one(state["heading"]),
        ),
        BankState.level(one(u)), one(1.0), np.array([True]), one(0.0), one(2.0e6),
        (np.array([0.0, 1.0e9]), np.array([u, u])), cos_bank_limits=(-0.87, 0.97),
        response_time_s=1e-3, target_radius_m=EARTH_RADIUS_M, final_altitude_m=FINAL_ALTITUDE_M,
        final_phase_speed_m_s=0.0, load_limit_g=0.0, barrier_omega_rad_s=0.07, tolerance_m=1e12,
        trim_aero=trim_aero, trim_aero_in_flight=in_flight,
    )  # fmt: skip
    return float(predicted[0])


def test_the_prediction_flies_the_trim_schedule_from_the_mach_now() -> None:
    """A schedule whose L/D is 1.25 and CD 0.8 times its value at the Mach now, from 0.01 below
    that Mach on (about 3 s of flight), must predict what the held model predicts from 1.25 times
    the sensed L/D and 0.8 times the sensed drag: the ratios to the Mach now are flown from the
    start, not only in the closing glide. Band 0.3 % (the first 3 s are flown at the sensed
    values; measured -0.08 % of 1227 km); both are 17 % longer than the plain held prediction.
    With the schedule off in flight (the earlier behaviour) the prediction is the held one."""
    state, _ = _fly(60.0)
    mach_now = state["speed"] / float(standard_speed_of_sound_m_s(state["altitude"]))
    step = trim_aero_schedule_arrays(
        (0.2, mach_now - 0.01, mach_now, 40.0), (1.25, 1.25, 1.0, 1.0), (0.8, 0.8, 1.0, 1.0)
    )
    drag = state["drag"]
    flown = _predict_scheduled(state, LIFT_TO_DRAG, drag, step, in_flight=True)
    scaled = _predict_scheduled(
        state, 1.25 * LIFT_TO_DRAG, 0.8 * drag, NO_TRIM_AERO_SCHEDULE, in_flight=True
    )
    held = _predict_scheduled(state, LIFT_TO_DRAG, drag, NO_TRIM_AERO_SCHEDULE, in_flight=True)
    assert flown == pytest.approx(scaled, rel=3e-3), (flown, scaled)
    assert abs(scaled / held - 1.0) > 0.1, (scaled, held)
    assert _predict_scheduled(state, LIFT_TO_DRAG, drag, step, in_flight=False) == held


# --- reversals flown in the prediction ----------------------------------------------------------

CORRIDOR_BIAS_RAD, CORRIDOR_GAIN_RAD, CORRIDOR_SPEED_M_S = (
    math.radians(1.0),
    math.radians(5.0),
    7500.0,
)
LAG_S = 6.0  # the shaping lag both the test's vehicle and the prediction fly
REVERSALS = ReversalLogic(
    CORRIDOR_BIAS_RAD, CORRIDOR_GAIN_RAD, CORRIDOR_SPEED_M_S, max_load_factor=10.0,
    min_speed_m_s=300.0, min_interval_s=15.0, shortest_roll=True, lift_down_max_load_factor=3.0,
)  # fmt: skip


def _surface_point(a_ecef: np.ndarray, azimuth_rad: float, distance_m: float) -> np.ndarray:
    """The point distance_m along the great circle leaving a_ecef at azimuth_rad (from north),
    on the sphere of radius EARTH_RADIUS_M."""
    up = a_ecef / np.linalg.norm(a_ecef)
    east = np.cross([0.0, 0.0, 1.0], up)
    east /= np.linalg.norm(east)
    north = np.cross(up, east)
    direction = math.cos(azimuth_rad) * north + math.sin(azimuth_rad) * east
    angle = distance_m / EARTH_RADIUS_M
    return EARTH_RADIUS_M * (math.cos(angle) * up + math.sin(angle) * direction)


def _fly_with_reversals(bank_deg: float) -> tuple[dict[str, Any], float, int, np.ndarray]:
    """From the first 1 g of the constant-bank flight, the 3-DOF simulator flies |sigma| =
    bank_deg with the corridor reversal logic toward a target 1000 km out, 2 deg right of the
    heading, the lift starting to the left (so the heading error grows and reversals follow),
    the flown bank lagging the raw command by LAG_S (first order, in angle, so a reversal rolls
    through lift-up). Returns the start state, the true ground range to 30 km, the number of
    reversals flown and the target (ECEF)."""
    state, _ = _fly(bank_deg)
    r0, v0, t0 = state["position_eci"], state["velocity_eci"], state["time_s"]
    a = _earth_fixed(r0, t0)
    target = _surface_point(a, state["heading"] + math.radians(2.0), 1.0e6)
    bank = math.radians(bank_deg)
    law = {"sign": -1.0, "raw": -bank, "flown": -bank, "tick": t0, "last": -math.inf, "count": 0}

    def bank_law(t: float, r: np.ndarray, v: np.ndarray, _out: object) -> np.ndarray:
        if t >= law["tick"] - 1e-9:  # the guidance's 1 Hz corridor logic
            law["tick"] += 1.0
            _, _, heading_error, _ = target_relations(t, r, v, target)
            speed = float(flight_path_state(r, v)[0][0])
            corridor = CORRIDOR_BIAS_RAD + CORRIDOR_GAIN_RAD * (speed / CORRIDOR_SPEED_M_S) ** 2
            error = float(heading_error[0])
            wanted = 1.0 if error > corridor else -1.0 if error < -corridor else law["sign"]
            if wanted != law["sign"] and t - law["last"] >= 15.0 and speed >= 300.0:
                law.update(sign=wanted, last=t, count=law["count"] + 1)
            law["raw"] = law["sign"] * bank
        law["flown"] += (law["raw"] - law["flown"]) * (1.0 - math.exp(-0.5 / LAG_S))
        return np.array([law["flown"]])

    flight = simulate(PointMassModel(), r0, v0, bank_law, dt_s=0.5, t0_s=t0,
                      terminal_altitude_m=FINAL_ALTITUDE_M, max_time_s=t0 + 1500.0)  # fmt: skip
    last = int(np.flatnonzero(np.isfinite(flight.altitude_m[:, 0]))[-1])
    b = _earth_fixed(flight.position_eci[last, 0], float(flight.time_s[last]))
    arc = math.atan2(np.linalg.norm(np.cross(a, b)), float(np.dot(a, b)))
    _, _, heading_error, _ = target_relations(t0, r0, v0, target)
    state["heading_error"] = float(heading_error)
    return state, EARTH_RADIUS_M * arc, int(law["count"]), target


def _predict(state: dict[str, Any], bank_deg: float, reversals: ReversalLogic | None) -> float:
    one = lambda x: np.array([x], dtype=float)  # noqa: E731
    u = math.cos(math.radians(bank_deg))
    bank = BankState(
        one(-math.radians(bank_deg)), one(-math.radians(bank_deg)), one(-1.0),
        one(state["heading_error"]), one(math.inf),
    )  # fmt: skip
    predicted = solve_bank_offset(
        _sensed(state), bank, one(1.0e6), np.array([True]), one(0.0), one(2.0e6),
        (np.array([0.0, 1.0e9]), np.array([u, u])), cos_bank_limits=(-0.87, 0.97),
        response_time_s=LAG_S, target_radius_m=EARTH_RADIUS_M,
        final_altitude_m=FINAL_ALTITUDE_M, final_phase_speed_m_s=0.0, load_limit_g=0.0,
        barrier_omega_rad_s=0.07, reversals=reversals, tolerance_m=1e12,
    )  # fmt: skip
    return float(predicted[0])


def test_prediction_flies_the_reversals_of_the_corridor_logic() -> None:
    """Band: 1 %, as the constant-bank prediction. Measured: -0.3 % with the reversals (six at
    70 deg); holding the bank sign instead, the prediction is 9 % short (each reversal rolls
    through lift-up) and fails."""
    state, true_range, count, _ = _fly_with_reversals(70.0)
    assert count >= 3  # the case exercises the logic
    with_reversals = _predict(state, 70.0, REVERSALS)
    assert with_reversals == pytest.approx(true_range, rel=0.01)
    assert _predict(state, 70.0, None) < 0.97 * true_range


def test_glide_range_flies_the_simulators_terminal_descent() -> None:
    """The final phase's glide prediction (lift horizontal) against the 3-DOF simulator flying
    sigma = 90 deg from 700 m/s down to 7 km: the ground distance along its track. Band: 2 % of
    the 15-20 km flown (0.3 km, a tenth of the 3 km worst-miss goal). Measured: -1.5 % (16.49
    against 16.73 km)."""
    entry = fly_constant_bank(60.0, terminal_altitude_m=7000.0)
    i = int(np.argmax(entry.speed_relative_m_s[:, 0] < 700.0))
    r, v, t0 = entry.position_eci[i, 0], entry.velocity_eci[i, 0], float(entry.time_s[i])
    glide = simulate(PointMassModel(), r, v, lambda *_: np.array([0.5 * math.pi]), dt_s=0.1,
                     t0_s=t0, terminal_altitude_m=7000.0, max_time_s=t0 + 600.0)  # fmt: skip
    active = np.flatnonzero(glide.active[:, 0])
    points = [_earth_fixed(glide.position_eci[k, 0], float(glide.time_s[k])) for k in active]
    points.append(_earth_fixed(glide.terminal_position_eci[0], float(glide.terminal_time_s[0])))
    track = sum(
        EARTH_RADIUS_M * math.atan2(np.linalg.norm(np.cross(p, q)), float(np.dot(p, q)))
        for p, q in itertools.pairwise(points)
    )
    speed, gamma, heading = (float(x) for x in flight_path_state(r, v))
    radius = float(np.linalg.norm(r))
    load = float(entry.load_factor[i, 0])
    one = lambda x: np.array([x], dtype=float)  # noqa: E731
    state = SensedState(
        one(radius), one(float(entry.altitude_m[i, 0])), one(speed), one(gamma),
        one(load * STANDARD_GRAVITY_M_S2 / math.sqrt(1.0 + LIFT_TO_DRAG**2)), one(LIFT_TO_DRAG),
        one(math.asin(r[2] / radius)), one(heading),
    )  # fmt: skip
    predicted = coast_range_m(state, max_turn_rate_rad_s=0.0, final_altitude_m=7000.0)[0]
    assert predicted == pytest.approx(track, rel=0.02), (predicted, track)
