"""Numerical predictor-corrector for the vertical plane: the bank that flies the range to go, in g.

Each guidance call flies the vertical plane ahead to the terminal altitude with the onboard model
of :mod:`acrv_gnc.guidance.load_limiter` (point mass over a spherical Earth, relative speed V,
flight-path angle gamma, altitude h, the Coriolis turn held; drag from the sensed drag and the
U.S. Standard Atmosphere 1976 density shape, lift from the sensed L/D), and adds the ground range

    ds/dt = V cos(gamma) R_t / r          (R_t: the target's geocentric radius)

so the predicted range flown compares with the great-circle range to go of the navigation.

Bank plan. One unknown per vehicle, the offset c of cos(sigma) from the reference schedule:

    u_plan(E) = clip(cos|sigma_ref|(E) + c, u_min, u_max)      (E the predicted energy),

so c = 0 is the reference's own bank (the nominal needs no correction) and the shape of the
designed entry (heat load, where the lift goes) is kept; the corrector solves
s_pred(c) = range to go by a secant iteration warm-started from the previous call's c and slope
ds/dc (the predicted range grows with c: more lift-up, a longer glide), clipped to the offsets
that put every future command on u_min or u_max (then the range is out of reach and the bound is
flown). In the manner of the fully numerical predictor-correctors of Lu (JGCD 2008, low
lift-to-drag entry; 2014, the unified method), with the reference schedule in place of their
linear-in-energy profile.

Load constraint inside the prediction. The plan alone would shed a range surplus by lift-down
before the peak, where it costs the most g (n ~ rho V^2 with the path steepening into denser air).
So the predicted flight obeys the same load limit the vehicle does: with y = ln(n_max / n) >= 0
(n the load factor, rho ~ exp(-beta h), beta = -d ln(rho)/dh from the density shape),

    dy/dt = beta V sin(gamma) + 2 (D + g sin(gamma)) / V,
    d2y/dt2 ~ A dgamma/dt + B,   A = (beta V + 2 g / V) cos(gamma),
    B = beta (dV/dt) sin(gamma) + 2 ((D + g sin(gamma))^2 / V^2 - D (dy/dt) / V),

and the second-order barrier d2y/dt2 + 2 zeta omega dy/dt + omega^2 y >= 0 (the load factor
approaches the limit like a critically damped response, never through it) is a lower bound on
u = cos(sigma) through dgamma/dt = (L/D) D u / V + (V / r - g / V) cos(gamma) + Coriolis:
:func:`load_barrier_cos_bank`. The plan's command is raised to that bound and the flown cos(sigma)
follows with the first-order lag of the command shaping. The corrector then sees the range the
g-limited flight really leaves, and asks for the range shedding after the peak, where it costs less.
In flight the same barrier bounds the command (:func:`load_barrier_cos_bank`), evaluated on the
state a shaping lag ahead.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit
from numpy.typing import NDArray

from acrv_gnc.constants import EARTH_GM_M3_S2, STANDARD_GRAVITY_M_S2
from acrv_gnc.guidance.load_limiter import (
    standard_log_density,
    standard_log_density_and_slope,
    vertical_plane_step,
)

FloatArray = NDArray[np.float64]

__all__ = ["load_barrier_cos_bank", "solve_bank_offset"]

_MAX_ITERATIONS = 6


@njit(cache=True, error_model="numpy")
def _schedule_at(
    x: float, xs: NDArray[np.float64], us: NDArray[np.float64], j: int
) -> tuple[float, int]:
    """Linear interpolation of us(xs) at x (clamped), searching forward from index j: the
    predicted energy only decreases, so -E only grows and the search is O(1) per step."""
    last = xs.shape[0] - 1
    if x <= xs[0]:
        return us[0], 0
    if x >= xs[last]:
        return us[last], last - 1
    while j < last - 1 and xs[j + 1] < x:
        j += 1
    while j > 0 and xs[j] > x:
        j -= 1
    f = (x - xs[j]) / (xs[j + 1] - xs[j])
    return us[j] + f * (us[j + 1] - us[j]), j


@njit(cache=True, error_model="numpy")
def _barrier(
    r: float, v: float, gamma: float, drag: float, beta: float, lift_to_drag: float,
    coriolis: float, load_limit_g: float, omega: float, zeta: float,
) -> float:  # fmt: skip
    """Least cos(sigma) of the second-order load barrier (module docstring); -inf without drag.
    beta = -d ln(rho)/dh [1/m] at the vehicle's altitude."""
    if drag <= 0.0 or lift_to_drag <= 0.0 or v <= 0.0:
        return -math.inf
    g = EARTH_GM_M3_S2 / (r * r)
    n = drag * math.sqrt(1.0 + lift_to_drag * lift_to_drag) / STANDARD_GRAVITY_M_S2
    y = math.log(load_limit_g / n)
    sin_g, cos_g = math.sin(gamma), math.cos(gamma)
    deceleration = drag + g * sin_g  # -dV/dt
    y_dot = beta * v * sin_g + 2.0 * deceleration / v
    a = (beta * v + 2.0 * g / v) * cos_g
    b = -beta * deceleration * sin_g + 2.0 * (deceleration**2 / v**2 - drag * y_dot / v)
    wanted_gamma_dot = -(b + 2.0 * zeta * omega * y_dot + omega * omega * y) / a
    free = (v / r - g / v) * cos_g + coriolis
    return (wanted_gamma_dot - free) * v / (lift_to_drag * drag)


@njit(cache=True, error_model="numpy")
def _barrier_ahead(
    r0: float, h0: float, v0: float, gamma0: float, drag0: float, lift_to_drag: float,
    coriolis: float, u_now: float, load_limit_g: float, omega: float, zeta: float, lead: float,
) -> float:  # fmt: skip
    """The barrier's cos(sigma) at the state ``lead`` seconds ahead, flown with u_now held (the
    command needs about the shaping lag to reach the vehicle, so the bound is the one that will
    hold when it arrives); 1 s semi-implicit Euler steps of the prediction model."""
    if drag0 <= 0.0 or v0 <= 0.0:
        return -math.inf
    log_density0, slope = standard_log_density_and_slope(h0)
    k = drag0 / (v0 * v0 * math.exp(log_density0))
    h, v, gamma, drag = h0, v0, gamma0, drag0
    steps = math.ceil(lead)
    dt = lead / steps if steps > 0 else 0.0
    for _ in range(steps):
        r = r0 + (h - h0)
        g = EARTH_GM_M3_S2 / (r * r)
        h, v, gamma = vertical_plane_step(
            h, v, gamma, r, g, drag, lift_to_drag, u_now, coriolis, dt
        )
        log_density, slope = standard_log_density_and_slope(h)
        drag = k * math.exp(log_density) * v * v
    r = r0 + (h - h0)
    return _barrier(r, v, gamma, drag, -slope, lift_to_drag, coriolis, load_limit_g, omega, zeta)


def load_barrier_cos_bank(
    radius_m: FloatArray,
    altitude_m: FloatArray,
    speed_m_s: FloatArray,
    flight_path_angle_rad: FloatArray,
    drag_m_s2: FloatArray,
    lift_to_drag: FloatArray,
    coriolis_rad_s: FloatArray,
    cos_bank_now: FloatArray,
    *,
    load_limit_g: float,
    omega_rad_s: float,
    lead_time_s: float,
    zeta: float = 1.0,
) -> FloatArray:
    """Per vehicle (N,): the least cos(sigma) of the load barrier (module docstring) at the state
    lead_time_s ahead (cos_bank_now held until then), -inf where no drag is sensed. Inputs as
    :func:`solve_bank_offset`."""
    out = np.empty(np.asarray(altitude_m).shape[0])
    for i in range(out.shape[0]):
        out[i] = _barrier_ahead(
            float(radius_m[i]), float(altitude_m[i]), float(speed_m_s[i]),
            float(flight_path_angle_rad[i]), float(drag_m_s2[i]), float(lift_to_drag[i]),
            float(coriolis_rad_s[i]), float(cos_bank_now[i]), load_limit_g, omega_rad_s, zeta,
            lead_time_s,
        )  # fmt: skip
    return out


@njit(cache=True, error_model="numpy")
def _predicted_range(
    r0: float, h0: float, v0: float, gamma0: float, drag0: float, lift_to_drag: float,
    coriolis: float, u_now: float, offset: float, schedule_x: NDArray[np.float64],
    schedule_u: NDArray[np.float64], u_min: float, u_max: float, tau: float,
    target_radius: float, final_altitude: float, final_speed: float, load_limit_g: float,
    omega: float, dt: float, horizon: float,
) -> float:  # fmt: skip
    """Ground range [m] to the final altitude: flown under the plan with ``offset`` down to the
    final-phase speed (semi-implicit Euler; the barrier is applied when load_limit_g > 0), then
    the final phase's own coast estimate (module docstring)."""
    h, v, gamma, u = h0, v0, gamma0, u_now
    follow = 1.0 - math.exp(-dt / tau)
    k = drag0 / (v0 * v0 * math.exp(standard_log_density(h0)))  # D / (rho_s V^2)
    s = 0.0
    t = 0.0
    j = 0
    while t < horizon and h > final_altitude and v > final_speed:
        r = r0 + (h - h0)
        g = EARTH_GM_M3_S2 / (r * r)
        energy = 0.5 * v * v - EARTH_GM_M3_S2 / r
        log_density, density_slope = standard_log_density_and_slope(h)
        drag = k * math.exp(log_density) * v * v
        u_schedule, j = _schedule_at(-energy, schedule_x, schedule_u, j)
        command = min(max(u_schedule + offset, u_min), u_max)
        if load_limit_g > 0.0:
            floor = _barrier(
                r, v, gamma, drag, -density_slope, lift_to_drag, coriolis, load_limit_g, omega, 1.0
            )
            command = min(max(command, floor), u_max)
        u += (command - u) * follow
        h, v, gamma = vertical_plane_step(h, v, gamma, r, g, drag, lift_to_drag, u, coriolis, dt)
        s += v * math.cos(gamma) * target_radius / r * dt
        t += dt
    if h > final_altitude and v <= final_speed:
        r = r0 + (h - h0)
        drag = k * math.exp(standard_log_density(h)) * v * v
        sink = max(-v * math.sin(gamma), 1.0)
        time_to_go = (h - final_altitude) / sink
        tau_drag = v / max(drag, 0.5)
        s += v * math.cos(gamma) * tau_drag * (1.0 - math.exp(-time_to_go / tau_drag))
    return s


@njit(cache=True, error_model="numpy")
def _solve(
    radius, altitude, speed, gamma, drag, lift_to_drag, coriolis, u_now, range_to_go, active,
    offset, slope, schedule_x, schedule_u, u_min, u_max, tau, target_radius, final_altitude,
    final_speed, load_limit_g, omega, tolerance, dt, horizon, out_range,
):  # fmt: skip
    lo = u_min - schedule_u.max()
    hi = u_max - schedule_u.min()
    for i in range(altitude.shape[0]):
        out_range[i] = math.nan
        if not active[i] or drag[i] <= 0.0 or speed[i] <= 0.0:
            continue
        state = (
            radius[i], altitude[i], speed[i], gamma[i], drag[i], lift_to_drag[i], coriolis[i],
            u_now[i],
        )  # fmt: skip
        rest = (
            schedule_x, schedule_u, u_min, u_max, tau, target_radius, final_altitude,
            final_speed, load_limit_g, omega, dt, horizon,
        )  # fmt: skip
        x0 = min(max(offset[i], lo), hi)
        f0 = _predicted_range(*state, x0, *rest) - range_to_go[i]
        best_x, best_f = x0, f0
        s = slope[i]
        for _ in range(_MAX_ITERATIONS):
            if abs(f0) <= tolerance:
                break
            x1 = min(max(x0 - f0 / s, lo), hi)
            if x1 == x0:
                break  # out of reach: the bound is flown
            f1 = _predicted_range(*state, x1, *rest) - range_to_go[i]
            if abs(f1) < abs(best_f):
                best_x, best_f = x1, f1
            secant = (f1 - f0) / (x1 - x0)
            if secant > 0.01 * slope[i]:  # keep a positive, not vanishing, slope
                s = secant
            x0, f0 = x1, f1
        offset[i] = best_x
        slope[i] = s
        out_range[i] = best_f + range_to_go[i]


def solve_bank_offset(
    radius_m: FloatArray,
    altitude_m: FloatArray,
    speed_m_s: FloatArray,
    flight_path_angle_rad: FloatArray,
    drag_m_s2: FloatArray,
    lift_to_drag: FloatArray,
    coriolis_rad_s: FloatArray,
    cos_bank_now: FloatArray,
    range_to_go_m: FloatArray,
    active: NDArray[np.bool_],
    offset: FloatArray,
    slope_m: FloatArray,
    schedule: tuple[FloatArray, FloatArray],
    *,
    cos_bank_limits: tuple[float, float],
    response_time_s: float,
    target_radius_m: float,
    final_altitude_m: float,
    final_phase_speed_m_s: float,
    load_limit_g: float,
    barrier_omega_rad_s: float,
    tolerance_m: float = 100.0,
    step_s: float = 1.0,
    horizon_s: float = 1500.0,
) -> FloatArray:
    """Solve the plan offset c per vehicle in place; return the predicted range flown [m] (NaN
    where inactive).

    radius_m |r|, altitude_m h, speed_m_s relative V, flight_path_angle_rad gamma, drag_m_s2 the
    sensed drag acceleration, lift_to_drag the sensed L/D, coriolis_rad_s 2 Omega cos(lat)
    sin(heading), cos_bank_now the cos(sigma) commanded on the previous call (the lag's start),
    range_to_go_m the navigation's great-circle range to go; offset (c, updated in place) and
    slope_m (ds/dc [m], updated in place) carry the iteration from call to call; schedule = (-E
    ascending (J/kg), cos of the reference bank there). load_limit_g 0 = no barrier."""
    n = np.asarray(altitude_m).shape[0]
    out = np.empty(n)
    arrays = (
        radius_m, altitude_m, speed_m_s, flight_path_angle_rad, drag_m_s2, lift_to_drag,
        coriolis_rad_s, cos_bank_now, range_to_go_m,
    )  # fmt: skip
    if offset.dtype != np.float64 or slope_m.dtype != np.float64:
        raise TypeError("solve_bank_offset: offset and slope_m must be float64 arrays")
    # numba's Dispatcher stub does not accept *args, hence the ignore.
    _solve(  # type: ignore[call-arg]
        *(np.ascontiguousarray(a, dtype=np.float64) for a in arrays),
        np.ascontiguousarray(active, dtype=np.bool_),
        offset, slope_m,
        np.ascontiguousarray(schedule[0], dtype=np.float64),
        np.ascontiguousarray(schedule[1], dtype=np.float64),
        float(cos_bank_limits[0]), float(cos_bank_limits[1]), float(response_time_s),
        float(target_radius_m), float(final_altitude_m), float(final_phase_speed_m_s),
        float(load_limit_g),
        float(barrier_omega_rad_s), float(tolerance_m), float(step_s), float(horizon_s), out,
    )  # fmt: skip
    return out
