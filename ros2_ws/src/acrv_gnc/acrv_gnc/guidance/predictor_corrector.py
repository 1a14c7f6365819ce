"""Numerical predictor-corrector for the vertical plane: the bank that flies the range to go, in g.

Each guidance call flies the vertical plane ahead to the terminal altitude with the onboard model
of :mod:`acrv_gnc.guidance.load_limiter` (point mass over a spherical Earth, relative speed V,
flight-path angle gamma, altitude h, the Coriolis and centrifugal terms held; drag from the
sensed drag and the U.S. Standard Atmosphere 1976 density shape, lift from the sensed L/D), and
adds the ground range

    ds/dt = V cos(gamma) R_t / r          (R_t: the target's geocentric radius)

so the predicted range flown compares with the great-circle range to go of the navigation. Below
the final-phase speed the final phase's own glide prediction (:func:`glide_range`) ends it.

Bank reversals. The prediction flies the guidance's lateral logic too: the heading error dpsi
(bearing to target - heading) evolves as the line of sight turns and the lateral lift turns the
heading,

    d(dpsi)/dt = V cos(gamma) sin(dpsi) / s_to_go - (L/D) D sin(sigma) / (V cos(gamma)),

the bank sign reverses where |dpsi| leaves the corridor (the guidance's inhibits included), and
the flown bank follows the raw command with the shaping lag in bank angle, so a reversal rolls
through lift-up (or lift-down, the short way) as the vehicle does. Each roll through lift-up
adds range: held to its present sign, the prediction of an entry with six reversals is 9 %
short, and the corrector, finding the surplus only as each reversal is flown, ended on its
lift-down bound. The first prediction of a call decides the reversal times; the secant's further
predictions fly those same times, so the range stays continuous in the offset. The prediction
starts from the guidance's estimate of the flown bank (the raw commands through the same lag).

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
u = cos(sigma) through dgamma/dt = (L/D) D u / V + (V / r - g / V) cos(gamma) + rotation terms:
:func:`load_barrier_cos_bank`. The plan's command is raised to that bound and the flown cos(sigma)
follows with the first-order lag of the command shaping. The corrector then sees the range the
g-limited flight really leaves, and asks for the range shedding after the peak, where it costs less.
In flight the same barrier bounds the command (:func:`load_barrier_cos_bank`), evaluated on the
state a shaping lag ahead; a second one, closer to the mission limit, flies that look-ahead with
the density slope the guidance senses (layers of the real or dispersed atmosphere in which the
density grows faster with depth than the standard shape; GuidanceConfig.layer_barrier_*), with
the bank the shaping actually gives the vehicle (F(s) from its present angle and rate toward the
command: :class:`ShapedBank`) and with dy/dt corrected by the sensed model error (the barrier
holds y where 2 zeta omega (dy/dt error) + omega^2 y = 0, so an unmodelled dy/dt error e leaves
the load 2 zeta e / omega over the limit in log: 0.002 1/s at omega = 0.07 rad/s is 6 %).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np
from numba import njit
from numpy.typing import NDArray

from acrv_gnc.constants import EARTH_GM_M3_S2, STANDARD_GRAVITY_M_S2
from acrv_gnc.guidance.load_limiter import (
    NO_DENSITY_CORRECTION,
    SensedState,
    earth_rotation_terms,
    glide_range,
    standard_log_density,
    standard_log_density_and_slope,
    vertical_plane_rates,
    vertical_plane_step,
)
from acrv_gnc.guidance.trim_schedule import (
    NO_TRIM_AERO_SCHEDULE,
    standard_speed_of_sound_at,
    trim_aero_ratios,
)
from acrv_gnc.itae_filter import ItaeFilterConfig

FloatArray = NDArray[np.float64]

__all__ = [
    "BankState",
    "ReversalLogic",
    "ShapedBank",
    "load_barrier_cos_bank",
    "load_log_rate",
    "solve_bank_offset",
]

_MAX_ITERATIONS = 6
_MAX_PREDICTED_REVERSALS = 32
# Upper bound of d(range)/d(offset) [m]: an offset of 1 held from the first 0.1 g moves the
# landing by ~2000 km (GuidanceCore's first guess), near the final phase by a few km; the lower
# bound is solve_bank_offset's min_range_slope_m.
_MAX_RANGE_SLOPE_M = 1.0e7
# Thickness [m] over which the sensed density slope is extrapolated: the dispersed profiles (and
# the layering of a real atmosphere) change their slope from one kilometre to the next.
_DENSITY_LAYER_M = 1000.0
# Sub-steps of the shaping's second-order response per look-ahead step (<= 1 s): F(s)'s natural
# frequency is sqrt(a0 / a2) = 0.17 rad/s, so 0.1 s steps follow it to well under 1 %.
_SHAPING_SUBSTEPS = 10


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


class ShapedBank(NamedTuple):
    """Per vehicle (N,): the bank the command shaping gives the vehicle now, bank_angle_rad [rad]
    and bank_angle_rate_rad_s [rad/s] (F(s) of Eq. 46 and the manoeuvre limits), and the raw
    command bank_command_rad [rad] it follows (held over a look-ahead)."""

    bank_angle_rad: FloatArray
    bank_angle_rate_rad_s: FloatArray
    bank_command_rad: FloatArray


@njit(cache=True, error_model="numpy")
def _load_log_rate(
    r: float, v: float, gamma: float, drag: float, beta: float,
    rotation: tuple[float, float, float],
) -> tuple[float, float, float]:  # fmt: skip
    """(dy/dt [1/s], -dV/dt [m/s^2], the lift-free dgamma/dt [rad/s]) of the module docstring's
    y = ln(n_max / n); beta = -d ln(rho)/dh [1/m]."""
    g = EARTH_GM_M3_S2 / (r * r)
    v_dot_free, free = vertical_plane_rates(v, gamma, r, g, rotation)
    deceleration = drag - v_dot_free
    return beta * v * math.sin(gamma) + 2.0 * deceleration / v, deceleration, free


@njit(cache=True, error_model="numpy")
def _barrier(
    r: float, v: float, gamma: float, drag: float, beta: float, lift_to_drag: float,
    rotation: tuple[float, float, float], load_limit_g: float, omega: float, zeta: float,
    y_rate_error: float = 0.0,
) -> float:  # fmt: skip
    """Least cos(sigma) of the second-order load barrier (module docstring); -inf without drag.
    beta = -d ln(rho)/dh [1/m] at the vehicle's altitude; y_rate_error [1/s] is added to the
    model's dy/dt."""
    if drag <= 0.0 or lift_to_drag <= 0.0 or v <= 0.0:
        return -math.inf
    g = EARTH_GM_M3_S2 / (r * r)
    n = drag * math.sqrt(1.0 + lift_to_drag * lift_to_drag) / STANDARD_GRAVITY_M_S2
    y = math.log(load_limit_g / n)
    sin_g, cos_g = math.sin(gamma), math.cos(gamma)
    y_dot, deceleration, free = _load_log_rate(r, v, gamma, drag, beta, rotation)
    y_dot += y_rate_error
    a = (beta * v + 2.0 * g / v) * cos_g
    b = -beta * deceleration * sin_g + 2.0 * (deceleration**2 / v**2 - drag * y_dot / v)
    wanted_gamma_dot = -(b + 2.0 * zeta * omega * y_dot + omega * omega * y) / a
    return (wanted_gamma_dot - free) * v / (lift_to_drag * drag)


@njit(cache=True, error_model="numpy")
def _barrier_ahead(
    r0: float, h0: float, v0: float, gamma0: float, drag0: float, lift_to_drag: float,
    rotation: tuple[float, float, float], u_now: float, load_limit_g: float, omega: float,
    zeta: float, lead: float, density_slope: float,
    shaped: tuple[float, float, float], shaping: tuple[float, float, float, float],
    y_rate_error: float,
) -> float:  # fmt: skip
    """The barrier's cos(sigma) at the state ``lead`` seconds ahead (the command needs about the
    shaping lag to reach the vehicle, so the bound is the one that will hold when it arrives),
    flown with u_now held, or where shaping = (a2, a1, a0, b0) has a2 > 0 with the bank of
    F(s) = b0 / (a2 s^2 + a1 s + a0) from shaped = (bank [rad], rate [rad/s], raw command [rad])
    toward that command held; 1 s semi-implicit Euler steps of the prediction model, the density
    the standard shape times exp(density_slope (h - h0)) (density_slope [1/m], the sensed
    log-slope against the standard shape) within the layer of _DENSITY_LAYER_M about h0, the
    standard shape beyond; y_rate_error [1/s] added to the model's dy/dt there."""
    if drag0 <= 0.0 or v0 <= 0.0:
        return -math.inf
    log_density0, slope = standard_log_density_and_slope(h0)
    k = drag0 / (v0 * v0 * math.exp(log_density0))
    h, v, gamma, drag = h0, v0, gamma0, drag0
    bank, bank_rate, bank_command = shaped
    a2, a1, a0, b0 = shaping
    steps = math.ceil(lead)
    dt = lead / steps if steps > 0 else 0.0
    sub_dt = dt / _SHAPING_SUBSTEPS
    u = u_now
    for _ in range(steps):
        r = r0 + (h - h0)
        g = EARTH_GM_M3_S2 / (r * r)
        if a2 > 0.0:
            for _sub in range(_SHAPING_SUBSTEPS):
                bank_rate += (b0 * bank_command - a0 * bank - a1 * bank_rate) / a2 * sub_dt
                bank += bank_rate * sub_dt
            u = math.cos(bank)
        h, v, gamma = vertical_plane_step(h, v, gamma, r, g, drag, lift_to_drag, u, rotation, dt)
        log_density, slope = standard_log_density_and_slope(h)
        layer = min(max(h - h0, -_DENSITY_LAYER_M), _DENSITY_LAYER_M)
        drag = k * math.exp(log_density + density_slope * layer) * v * v
    r = r0 + (h - h0)
    beta = -slope - (density_slope if abs(h - h0) < _DENSITY_LAYER_M else 0.0)
    return _barrier(
        r, v, gamma, drag, beta, lift_to_drag, rotation, load_limit_g, omega, zeta, y_rate_error
    )


@njit(cache=True, error_model="numpy")
def _load_log_rates(  # type: ignore[no-untyped-def]
    radius, altitude, speed, gamma, drag, latitude, heading, density_slope,
):  # fmt: skip
    out = np.zeros(altitude.shape[0])
    for i in range(altitude.shape[0]):
        if drag[i] > 0.0 and speed[i] > 0.0:
            _, slope = standard_log_density_and_slope(altitude[i])
            rotation = earth_rotation_terms(radius[i], latitude[i], heading[i])
            out[i] = _load_log_rate(
                radius[i], speed[i], gamma[i], drag[i], -slope - density_slope[i], rotation
            )[0]
    return out


def load_log_rate(state: SensedState, density_slope_per_m: FloatArray) -> FloatArray:
    """Per vehicle (N,): the model's dy/dt = -d ln(n)/dt [1/s] now (module docstring; 0 where no
    drag is sensed), with the density slope density_slope_per_m [1/m] against the standard
    shape."""
    radius, altitude, speed, gamma, drag, _, latitude, heading = state.kernel_arrays()
    return np.asarray(
        _load_log_rates(
            radius, altitude, speed, gamma, drag, latitude, heading,
            np.ascontiguousarray(density_slope_per_m, dtype=np.float64),
        )
    )  # fmt: skip


def load_barrier_cos_bank(
    state: SensedState,
    cos_bank_now: FloatArray,
    *,
    load_limit_g: float | FloatArray,
    omega_rad_s: float,
    lead_time_s: float | FloatArray,
    zeta: float = 1.0,
    density_slope_per_m: FloatArray | None = None,
    shaped_bank: ShapedBank | None = None,
    shaping: ItaeFilterConfig | None = None,
    load_rate_error_per_s: FloatArray | None = None,
) -> FloatArray:
    """Per vehicle (N,): the least cos(sigma) of the load barrier (module docstring) at the state
    lead_time_s [s] (scalar or per vehicle) ahead, -inf where no drag is sensed; load_limit_g [g]
    scalar or per vehicle. Until then the
    vehicle flies cos_bank_now, or with shaped_bank the bank of F(s) (``shaping``, the paper's
    Eq. 46 by default) from the shaping's present state toward its command.
    density_slope_per_m: the sensed d ln(rho / rho_std) / dh [1/m] (DensitySlopeEstimate);
    None = the standard shape. load_rate_error_per_s: the sensed error of the model's dy/dt
    [1/s] (LoadRateErrorEstimate), added to it; None = 0."""
    radius, altitude, speed, gamma, drag, lift_to_drag, latitude, heading = state.kernel_arrays()
    out = np.empty(altitude.shape[0])
    zero = np.zeros(out.shape[0])
    density_slope = zero if density_slope_per_m is None else np.asarray(density_slope_per_m)
    rate_error = zero if load_rate_error_per_s is None else np.asarray(load_rate_error_per_s)
    lead = np.broadcast_to(np.asarray(lead_time_s, dtype=np.float64), out.shape)
    limit = np.broadcast_to(np.asarray(load_limit_g, dtype=np.float64), out.shape)
    if shaped_bank is None:
        bank, bank_rate, command = zero, zero, zero
        coefficients = (0.0, 0.0, 0.0, 0.0)
    else:
        bank, bank_rate, command = (np.asarray(x, dtype=np.float64) for x in shaped_bank)
        f = shaping if shaping is not None else ItaeFilterConfig()
        coefficients = (f.a2, f.a1, f.a0, f.b0)
    for i in range(out.shape[0]):
        out[i] = _barrier_ahead(
            float(radius[i]), float(altitude[i]), float(speed[i]), float(gamma[i]),
            float(drag[i]), float(lift_to_drag[i]),
            earth_rotation_terms(float(radius[i]), float(latitude[i]), float(heading[i])),
            float(cos_bank_now[i]), float(limit[i]), omega_rad_s, zeta, float(lead[i]),
            float(density_slope[i]), (float(bank[i]), float(bank_rate[i]), float(command[i])),
            coefficients, float(rate_error[i]),
        )  # fmt: skip
    return out


@njit(cache=True, error_model="numpy")
def _predicted_range(
    r0: float, h0: float, v0: float, gamma0: float, drag0: float, lift_to_drag: float,
    rotation: tuple[float, float, float],
    bank: tuple[float, float, float, float, float, float], offset: float,
    schedule_x: NDArray[np.float64], schedule_u: NDArray[np.float64], u_min: float,
    u_max: float, tau: float, target_radius: float, final_altitude: float, final_speed: float,
    max_turn_rate: float, load_limit_g: float, omega: float, reversals: NDArray[np.float64],
    dt: float,
    horizon: float, aero: tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]],
    scheduled_flight: bool,
    density_correction: tuple[NDArray[np.float64], NDArray[np.float64]],
    reversal_times: NDArray[np.float64], record: bool,
) -> float:  # fmt: skip
    """Ground range [m] toward the target down to the final altitude: flown under the plan with
    ``offset`` down to the final-phase speed (semi-implicit Euler; the barrier is applied when
    load_limit_g > 0), then the final phase's own coast estimate (module docstring). The step
    that crosses the final altitude or speed is cut at the crossing (linear), so the range is
    continuous in ``offset`` (the secant iteration needs that; uncut, it moves in steps of V dt).

    bank = (flown bank [rad], previous raw command [rad], bank sign, heading error [rad], range
    to go [m], time since the last reversal [s]); reversals = the lateral logic of the guidance
    (module docstring; reversals[0] = 0: none flown). record: the lateral logic decides the
    reversals and their times [s from now] are written to reversal_times (inf after the last);
    else the reversals are flown at those times: the corrector's iterations keep the first
    prediction's reversals, so the range stays continuous in the offset (a reversal decided
    one step earlier or later would make it jump by the range of that step's lift).
    scheduled_flight (with a non-empty aero schedule): L/D and the drag coefficient follow the
    schedule at the onboard Mach V / a_std(h) from the start, in ratio to their values at the
    Mach now (where the sensed lift_to_drag and drag0 hold); else they are held down to the
    final-phase speed and only the glide flies the schedule. density_correction: the glide's
    density-shape correction (load_limiter.glide_log_density; empty: US76)."""
    h, v, gamma = h0, v0, gamma0
    reference_mach = v0 / standard_speed_of_sound_at(h0)
    scheduled = scheduled_flight and aero[0].shape[0] > 0
    ld = lift_to_drag
    sigma, raw, sign, heading_error, to_go, since = bank
    follow = 1.0 - math.exp(-dt / tau)
    k = drag0 / (v0 * v0 * math.exp(standard_log_density(h0)))  # D / (rho_s V^2)
    lateral = reversals[0] > 0.0
    corridor_bias, corridor_gain, corridor_speed = reversals[1], reversals[2], reversals[3]
    max_load, min_speed, min_interval = reversals[4], reversals[5], reversals[6]
    shortest_roll, lift_down_max_load = reversals[7] > 0.0, reversals[8]
    count = 0
    if record:
        reversal_times[:] = math.inf
    s = 0.0
    t = 0.0
    j = 0
    h_prev, v_prev, gamma_prev, s_prev = h, v, gamma, s
    while t < horizon and h > final_altitude and v > final_speed:
        h_prev, v_prev, gamma_prev, s_prev = h, v, gamma, s
        r = r0 + (h - h0)
        g = EARTH_GM_M3_S2 / (r * r)
        energy = 0.5 * v * v - EARTH_GM_M3_S2 / r
        log_density, density_slope = standard_log_density_and_slope(h)
        drag = k * math.exp(log_density) * v * v
        if scheduled:
            ld_ratio, cd_ratio = trim_aero_ratios(
                v / standard_speed_of_sound_at(h), reference_mach, aero
            )
            ld = lift_to_drag * ld_ratio
            drag *= cd_ratio
        u_schedule, j = _schedule_at(-energy, schedule_x, schedule_u, j)
        command = min(max(u_schedule + offset, u_min), u_max)
        if load_limit_g > 0.0:
            floor = _barrier(
                r, v, gamma, drag, -density_slope, ld, rotation, load_limit_g, omega, 1.0
            )
            command = min(max(command, floor), u_max)
        # The bank sign of the guidance's heading-error corridor, and the raw command as the
        # guidance forms it (an unwrapped angle; the reversal rolls the short way if enabled).
        reverse = False
        load = drag * math.sqrt(1.0 + ld * ld) / STANDARD_GRAVITY_M_S2
        if lateral and not record:
            # the reversals of the recorded prediction, at the same times
            if count < reversal_times.shape[0] and t >= reversal_times[count]:
                sign = -sign
                count += 1
                reverse = True
        elif lateral:
            corridor = corridor_bias + corridor_gain * (v / corridor_speed) ** 2
            wanted = sign
            if heading_error > corridor:
                wanted = 1.0
            elif heading_error < -corridor:
                wanted = -1.0
            if wanted != sign and load <= max_load and v >= min_speed and since >= min_interval:
                sign = wanted
                since = 0.0
                reverse = True
                if count < reversal_times.shape[0]:
                    reversal_times[count] = t
                count += 1
        target = sign * math.acos(command)
        if shortest_roll:
            step = target - raw
            step = step - 2.0 * math.pi * math.floor((step + math.pi) / (2.0 * math.pi))
            wrapped = raw - 2.0 * math.pi * math.floor((raw + math.pi) / (2.0 * math.pi))
            if reverse and abs(wrapped + step) > math.pi and load >= lift_down_max_load:
                step -= 2.0 * math.pi * (1.0 if step > 0.0 else -1.0)
            raw += step
        else:
            raw = target
        # The flown bank follows the raw command with the shaping lag (a reversal rolls through
        # lift-up or lift-down, as the vehicle does).
        sigma += (raw - sigma) * follow
        u = math.cos(sigma)
        h, v, gamma = vertical_plane_step(h, v, gamma, r, g, drag, ld, u, rotation, dt)
        ground_speed = v * math.cos(gamma) * target_radius / r
        if lateral and record:
            # heading error: the line of sight turns as the vehicle flies off it (the range to go
            # floored at 10 km: the final phase takes over before the sight line swings), the
            # lateral lift turns the heading (bank > 0: lift to the right, heading grows)
            turn = ld * drag * math.sin(sigma) / max(v * math.cos(gamma), 1.0)
            sight = ground_speed * math.sin(heading_error) / max(to_go, 10000.0)
            heading_error += (sight - turn) * dt
            to_go -= ground_speed * math.cos(heading_error) * dt
            since += dt
        s += ground_speed * dt  # along the ground track, as without the lateral logic
        t += dt
    to_altitude = (h_prev - final_altitude) / (h_prev - h) if h < final_altitude else 1.0
    to_speed = (v_prev - final_speed) / (v_prev - v) if v < final_speed else 1.0
    coast = to_speed < to_altitude or (v <= final_speed and h > final_altitude)
    cut = min(to_altitude, to_speed)
    if cut < 1.0:
        h = h_prev + cut * (h - h_prev)
        v = v_prev + cut * (v - v_prev)
        gamma = gamma_prev + cut * (gamma - gamma_prev)
        s = s_prev + cut * (s - s_prev)
    if coast:
        r = r0 + (h - h0)
        drag = k * math.exp(standard_log_density(h)) * v * v
        s += glide_range(
            r, h, v, gamma, drag, lift_to_drag, rotation, max_turn_rate, final_altitude, 0.5,
            aero, reference_mach, density_correction,
        )  # fmt: skip
    return s


@njit(cache=True, error_model="numpy")
def _solve(  # type: ignore[no-untyped-def]  # numba kernel, typed by numba
    radius, altitude, speed, gamma, drag, lift_to_drag, latitude, heading, bank_flown,
    bank_previous, bank_sign, heading_error, since_reversal, range_to_go, active, offset, slope,
    schedule_x, schedule_u, u_min, u_max, tau, target_radius, final_altitude, final_speed,
    max_turn_rate, load_limit_g, omega, reversals, tolerance, dt, horizon, aero,
    scheduled_flight, density_correction, min_slope, out_range,
):  # fmt: skip
    lo = u_min - schedule_u.max()
    hi = u_max - schedule_u.min()
    reversal_times = np.empty(_MAX_PREDICTED_REVERSALS)
    for i in range(altitude.shape[0]):
        out_range[i] = math.nan
        if not active[i] or drag[i] <= 0.0 or speed[i] <= 0.0:
            continue
        state = (
            radius[i], altitude[i], speed[i], gamma[i], drag[i], lift_to_drag[i],
            earth_rotation_terms(radius[i], latitude[i], heading[i]),
            (
                bank_flown[i], bank_previous[i], bank_sign[i], heading_error[i], range_to_go[i],
                since_reversal[i],
            ),
        )  # fmt: skip
        rest = (
            schedule_x, schedule_u, u_min, u_max, tau, target_radius, final_altitude,
            final_speed, max_turn_rate, load_limit_g, omega, reversals, dt, horizon, aero,
            scheduled_flight, density_correction,
        )  # fmt: skip
        x0 = min(max(offset[i], lo), hi)
        f0 = _predicted_range(*state, x0, *rest, reversal_times, True) - range_to_go[i]
        best_x, best_f = x0, f0
        s = min(max(slope[i], min_slope), _MAX_RANGE_SLOPE_M)
        for _ in range(_MAX_ITERATIONS):
            if abs(f0) <= tolerance:
                break
            x1 = min(max(x0 - f0 / s, lo), hi)
            if x1 == x0:
                break  # out of reach: the bound is flown
            f1 = _predicted_range(*state, x1, *rest, reversal_times, False) - range_to_go[i]
            if abs(f1) < abs(best_f):
                best_x, best_f = x1, f1
            secant = (f1 - f0) / (x1 - x0)
            # keep a positive slope within what the vehicle can do (a jump of the range between
            # two offsets, a reversal decided differently, must not freeze the iteration)
            if secant > min_slope:
                s = min(secant, _MAX_RANGE_SLOPE_M)
            x0, f0 = x1, f1
        offset[i] = best_x
        slope[i] = s
        out_range[i] = best_f + range_to_go[i]


class BankState(NamedTuple):
    """Per vehicle (N,): the bank a prediction starts from, and the state of the lateral logic.

    flown_rad: the guidance's estimate of the flown bank (unwrapped; the raw commands through the
    shaping lag), command_rad: the previous raw command (unwrapped), sign: the bank sign (+1 lift
    to the right), heading_error_rad: bearing to target - heading, time_since_reversal_s."""

    flown_rad: FloatArray
    command_rad: FloatArray
    sign: FloatArray
    heading_error_rad: FloatArray
    time_since_reversal_s: FloatArray

    @classmethod
    def level(cls, cos_bank: FloatArray) -> BankState:
        """A bank held at arccos(cos_bank), lift to the right, on the target's bearing."""
        bank = np.arccos(np.clip(np.asarray(cos_bank, dtype=np.float64), -1.0, 1.0))
        n = bank.shape[0]
        return cls(bank, bank.copy(), np.ones(n), np.zeros(n), np.full(n, np.inf))


@dataclass(frozen=True)
class ReversalLogic:
    """The guidance's bank-reversal logic as the prediction flies it (GuidanceConfig holds the
    values and their reasons): heading-error corridor bias + gain (V / reference speed)^2 [rad],
    reversals inhibited above max_load_factor [g], below min_speed_m_s and within min_interval_s
    of the last; shortest_roll through lift-down unless the load factor exceeds
    lift_down_max_load_factor [g]."""

    corridor_bias_rad: float
    corridor_gain_rad: float
    corridor_reference_speed_m_s: float
    max_load_factor: float
    min_speed_m_s: float
    min_interval_s: float
    shortest_roll: bool
    lift_down_max_load_factor: float

    def as_array(self) -> FloatArray:
        """The kernel's layout: [1 (on), the fields in order, shortest_roll as 1.0 / 0.0]."""
        return np.array(
            [
                1.0, self.corridor_bias_rad, self.corridor_gain_rad,
                self.corridor_reference_speed_m_s, self.max_load_factor, self.min_speed_m_s,
                self.min_interval_s, 1.0 if self.shortest_roll else 0.0,
                self.lift_down_max_load_factor,
            ],
            dtype=np.float64,
        )  # fmt: skip


_NO_REVERSALS = np.zeros(9)


def solve_bank_offset(
    state: SensedState,
    bank: BankState,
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
    reversals: ReversalLogic | None = None,
    final_phase_max_turn_rate_rad_s: float = 0.0,
    tolerance_m: float = 100.0,
    step_s: float = 1.0,
    horizon_s: float = 1500.0,
    trim_aero: tuple[FloatArray, FloatArray, FloatArray] = NO_TRIM_AERO_SCHEDULE,
    trim_aero_in_flight: bool = True,
    density_correction: tuple[FloatArray, FloatArray] = NO_DENSITY_CORRECTION,
    min_range_slope_m: float = 100.0,
) -> FloatArray:
    """Solve the plan offset c per vehicle in place; return the predicted range flown [m] (NaN
    where inactive).

    state the sensed state (SensedState), bank the bank and lateral-logic state the prediction
    starts from, range_to_go_m the navigation's
    great-circle range to go; offset (c, updated in place) and slope_m (ds/dc [m], updated in
    place) carry the iteration from call to call; schedule = (-E ascending (J/kg), cos of the
    reference bank there). load_limit_g 0 = no barrier; reversals None = the bank sign held;
    final_phase_max_turn_rate_rad_s: the final phase's steep-path bound (glide_range; 0 none);
    trim_aero: the onboard trim-aerodynamics schedule (Mach, L/D, CD) of the final phase's glide
    (glide_range; the sensed drag and L/D taken at the onboard Mach now; empty: held);
    trim_aero_in_flight: the prediction flies the schedule from now, not only in the glide;
    density_correction: the glide's density-shape correction (load_limiter.glide_log_density;
    empty: US76); min_range_slope_m: the floor of ds/dc [m] the secant steps with (a measured
    slope below it is not taken: the step stays at most range error / floor)."""
    out = np.empty(np.asarray(state.altitude_m).shape[0])
    arrays = (*state, *bank, range_to_go_m)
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
        float(final_phase_max_turn_rate_rad_s), float(load_limit_g), float(barrier_omega_rad_s),
        _NO_REVERSALS if reversals is None else reversals.as_array(),
        float(tolerance_m), float(step_s), float(horizon_s), trim_aero,
        bool(trim_aero_in_flight), density_correction, float(min_range_slope_m), out,
    )  # fmt: skip
    return out
