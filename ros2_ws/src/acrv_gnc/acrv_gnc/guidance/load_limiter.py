"""Predictive load-factor limiter: the least lift-up that keeps the coming load peak under a limit.

At each guidance call the onboard model flies the vertical plane ahead (point mass over a
spherical Earth rotating at Omega; relative speed V, flight-path angle gamma, altitude h, latitude
lat and heading psi (from north, clockwise) held at their current values; Vinh's equations with
the lateral ones dropped):

    dh/dt = V sin(gamma),
    dV/dt = -D - g sin(gamma) + Omega^2 r cos(lat) (sin(gamma) cos(lat) - cos(gamma) sin(lat) cos(psi)),
    dgamma/dt = L u / V + (V / r - g / V) cos(gamma) + 2 Omega cos(lat) sin(psi)
                + Omega^2 r cos(lat) (cos(gamma) cos(lat) + sin(gamma) sin(lat) cos(psi)) / V,

u = cos(sigma). The Coriolis turn is as large as the gravity-minus-centrifugal term at entry speed;
the centrifugal terms (Omega^2 r = 0.034 m/s^2) lighten gravity by up to 1.7 % of the net
gravity-minus-centrifugal term at 7 km/s, worth about 1 % of the range;
with the aerodynamics taken from what the vehicle senses now rather than from a database: the
drag acceleration D0 at h0 gives D = D0 (V / V0)^2 rho_s(h) / rho_s(h0), with the density shape
rho_s of the U.S. Standard Atmosphere 1976 (its scale height runs from 6 km at 75 km to 8 km near
50 km, where the peaks lie; a constant 7 km over-predicted the nominal peak by 0.5 g),
and the sensed lift-to-drag ratio L/D gives L. The load factor is n = D sqrt(1 + (L/D)^2) / g0.
Ahead, the guidance is assumed to fly the reference's bank at the predicted energy plus the
correction it applies now (the LQ correction held), and the bank reaches the vehicle with the
lag of the command shaping (F(s) of Eq. 46 and the manoeuvre limits), modelled as a first-order
response of time constant tau from the cos(sigma) of the previous call. The prediction runs until the load factor has
passed its peak on a climbing or levelling path, or for the horizon.

``minimum_lift_up`` returns, per vehicle, the smallest extra lift-up of that correction whose
predicted peak stays under the limit (bisection; u_max when even full lift-up cannot): the guidance then flies
max(u_guidance, u_safe), so range keeping is only overridden when, and as much as, the load
limit needs. In the manner of the Apollo/Orion entry g-limiters, which lift up on a predicted
exceedance; this one predicts the whole pull-out instead of extrapolating the load factor.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np
from numba import njit
from numpy.typing import NDArray

from acrv_gnc.constants import EARTH_GM_M3_S2, EARTH_ROTATION_RATE_RAD_S, STANDARD_GRAVITY_M_S2
from acrv_gnc.guidance.trim_schedule import (
    NO_TRIM_AERO_SCHEDULE,
    check_breakpoint_table,
    standard_speed_of_sound_at,
    trim_aero_ratios,
)

FloatArray = NDArray[np.float64]


class SensedState(NamedTuple):
    """Per vehicle (N,): the onboard state every prediction of the guidance starts from.

    radius_m |r|, altitude_m h, speed_m_s relative V, flight_path_angle_rad gamma, drag_m_s2 the
    sensed drag acceleration, lift_to_drag the sensed L/D, latitude_rad the geocentric latitude
    and heading_rad the heading of the relative velocity from north (both held over a
    prediction, for the Earth-rotation terms)."""

    radius_m: FloatArray
    altitude_m: FloatArray
    speed_m_s: FloatArray
    flight_path_angle_rad: FloatArray
    drag_m_s2: FloatArray
    lift_to_drag: FloatArray
    latitude_rad: FloatArray
    heading_rad: FloatArray

    def take(self, mask: NDArray[np.bool_]) -> SensedState:
        """The vehicles where mask is True."""
        return SensedState(*(np.asarray(a)[mask] for a in self))

    def kernel_arrays(self) -> tuple[FloatArray, ...]:
        """The fields as contiguous float64 arrays, in order (the numba kernels' arguments)."""
        return tuple(np.ascontiguousarray(a, dtype=np.float64) for a in self)


__all__ = [
    "NO_DENSITY_CORRECTION",
    "DensitySlopeEstimate",
    "LoadRateErrorEstimate",
    "SensedState",
    "check_glide_density_correction",
    "coast_range_m",
    "earth_rotation_terms",
    "glide_density_correction_arrays",
    "glide_log_density",
    "glide_range",
    "minimum_lift_up",
    "standard_log_density",
    "standard_log_density_and_slope",
    "vertical_plane_rates",
    "vertical_plane_step",
]

_BISECTIONS = 8

# Onboard density shape: the U.S. Standard Atmosphere 1976 temperature profile (its defining
# layers: geopotential base altitude m, base temperature K, lapse rate K/m) up to 84.852 km,
# isothermal above. Density follows hydrostatics with the ideal-gas law:
#   d ln(rho) / dH = -(g0 M / R + dT/dH) / T,
# so within a layer rho ~ (T / Tb)^-(1 + g0 M / (R L)) (L != 0) or exp(-g0 M (H - Hb) / (R Tb)).
_LAYER_BASE_M = np.array([0.0, 11000.0, 20000.0, 32000.0, 47000.0, 51000.0, 71000.0, 84852.0])
_LAYER_T_K = np.array([288.15, 216.65, 216.65, 228.65, 270.65, 270.65, 214.65, 186.946])
_LAYER_LAPSE_K_M = np.array([-0.0065, 0.0, 0.001, 0.0028, 0.0, -0.0028, -0.002, 0.0])
_G0_M_OVER_R = 9.80665 * 0.0289644 / 8.31432  # K/m
_GEOPOTENTIAL_RADIUS_M = 6356766.0  # US76 effective Earth radius for geopotential altitude


@njit(cache=True, error_model="numpy")
def standard_log_density_and_slope(altitude_m: float) -> tuple[float, float]:
    """(ln(rho / rho_sea-level), d ln(rho)/dh [1/m]) of the U.S. Standard Atmosphere 1976 at a
    geometric altitude (m).

    Exact for the defining layers below 84.852 km geopotential; above, an isothermal
    continuation at 186.946 K (scale height 5.5 km; the predictor's peaks lie below 70 km)."""
    h = _GEOPOTENTIAL_RADIUS_M * altitude_m / (_GEOPOTENTIAL_RADIUS_M + altitude_m)
    log_density = 0.0
    slope = 0.0
    for j in range(_LAYER_BASE_M.shape[0]):
        base, t_base, lapse = _LAYER_BASE_M[j], _LAYER_T_K[j], _LAYER_LAPSE_K_M[j]
        top = _LAYER_BASE_M[j + 1] if j + 1 < _LAYER_BASE_M.shape[0] else math.inf
        end = min(h, top)
        t_end = t_base + lapse * (end - base)
        if lapse != 0.0:
            log_density -= (1.0 + _G0_M_OVER_R / lapse) * math.log(t_end / t_base)
        else:
            log_density -= _G0_M_OVER_R * (end - base) / t_base
        if h <= top:
            # d ln(rho)/dH = -(g0 M / R + dT/dH) / T, and dH/dh = (R0 / (R0 + h))^2.
            scale = _GEOPOTENTIAL_RADIUS_M / (_GEOPOTENTIAL_RADIUS_M + altitude_m)
            slope = -(_G0_M_OVER_R + lapse) / t_end * scale * scale
            break
    return log_density, slope


@njit(cache=True, error_model="numpy")
def standard_log_density(altitude_m: float) -> float:
    """ln(rho / rho_sea-level) of the U.S. Standard Atmosphere 1976 at a geometric altitude (m)
    (:func:`standard_log_density_and_slope`)."""
    return standard_log_density_and_slope(altitude_m)[0]


#: No correction of the glide's density shape (the U.S. Standard Atmosphere 1976 alone).
NO_DENSITY_CORRECTION: tuple[FloatArray, FloatArray] = (np.zeros(0), np.zeros(0))


@njit(cache=True, error_model="numpy")
def glide_log_density(
    altitude_m: float, correction: tuple[NDArray[np.float64], NDArray[np.float64]]
) -> float:
    """ln(rho / rho_sea-level) of the final-phase glide's onboard density shape at a geometric
    altitude (m): the U.S. Standard Atmosphere 1976 plus correction = (altitudes [m],
    increasing; ln(rho_onboard / rho_US76) there), linear in altitude between breakpoints, held
    beyond; an empty correction leaves US76."""
    log_density = standard_log_density(altitude_m)
    if correction[0].shape[0] > 0:
        log_density += np.interp(altitude_m, correction[0], correction[1])
    return log_density


def check_glide_density_correction(
    altitude_m: tuple[float, ...], log_density_ratio: tuple[float, ...]
) -> None:
    """Raise ValueError unless the glide's density-shape correction (glide_density_altitude_m,
    glide_log_density_correction) is empty (both) or has >= 2 strictly increasing, finite,
    non-negative altitudes and as many finite ln-ratios within +-1 (a factor e)."""
    check_breakpoint_table(
        "glide_density_altitude_m", altitude_m, "altitudes",
        [(
            "glide_log_density_correction", log_density_ratio, "ln-ratios",
            lambda c: bool(np.all(np.abs(c) <= 1.0)), ", in [-1, 1]",
        )],
    )  # fmt: skip


def glide_density_correction_arrays(
    altitude_m: tuple[float, ...] | None, log_density_ratio: tuple[float, ...] | None
) -> tuple[FloatArray, FloatArray]:
    """The correction as the kernels take it: two contiguous float64 arrays (empty = none)."""
    return (
        np.ascontiguousarray(altitude_m or (), dtype=np.float64),
        np.ascontiguousarray(log_density_ratio or (), dtype=np.float64),
    )


# Density-slope estimate: the prior weight (m^2 of altitude change) that pulls the fit to the
# standard shape when the vehicle hardly descends, and the bound of the estimate (the standard
# log-slope is 1.2-1.8e-4 1/m between 40 and 70 km).
_DENSITY_SLOPE_PRIOR_M2 = 100.0**2
_MAX_DENSITY_SLOPE_PER_M = 1.0e-4


@dataclass
class DensitySlopeEstimate:
    """Per vehicle (N,): the density's local log-slope against the onboard standard shape,
    s = d ln(rho / rho_std) / dh [1/m], from the sensed drag.

    ln(D / (V^2 rho_std(h))) is ln(rho / rho_std) plus a constant (C_D A / 2m): its change
    between guidance calls against the change of altitude, fitted by exponentially forgotten
    least squares with a prior toward s = 0 (:data:`_DENSITY_SLOPE_PRIOR_M2`), bounded by
    :data:`_MAX_DENSITY_SLOPE_PER_M`."""

    log_factor: FloatArray  # last ln(D / (V^2 rho_std(h))), nan before the first sample
    altitude_m: FloatArray  # altitude of that sample [m]
    sum_dh_dlog: FloatArray  # forgotten sum of dh * d ln(factor) [m]
    sum_dh2: FloatArray  # forgotten sum of dh^2 [m^2]

    @classmethod
    def start(cls, batch_size: int) -> DensitySlopeEstimate:
        """No samples yet: s = 0 for every vehicle."""
        return cls(
            np.full(batch_size, np.nan), np.zeros(batch_size), np.zeros(batch_size),
            np.zeros(batch_size),
        )  # fmt: skip

    def update(
        self,
        altitude_m: FloatArray,
        speed_m_s: FloatArray,
        drag_m_s2: FloatArray,
        sensed: NDArray[np.bool_],
        forgetting: float,
    ) -> None:
        """Add the sample of this call where ``sensed`` (drag sensed); ``forgetting`` in (0, 1]
        multiplies the past sums once per call."""
        log_std = np.array([standard_log_density(float(h)) for h in altitude_m])
        log_factor = np.log(np.maximum(drag_m_s2, 1e-12) / speed_m_s**2) - log_std
        use = sensed & np.isfinite(self.log_factor)
        dh = np.where(use, altitude_m - self.altitude_m, 0.0)
        dlog = np.where(use, log_factor - self.log_factor, 0.0)
        self.sum_dh_dlog = np.where(
            use, forgetting * self.sum_dh_dlog + dh * dlog, self.sum_dh_dlog
        )
        self.sum_dh2 = np.where(use, forgetting * self.sum_dh2 + dh * dh, self.sum_dh2)
        self.log_factor = np.where(sensed, log_factor, np.nan)
        self.altitude_m = np.where(sensed, altitude_m, self.altitude_m)

    @property
    def slope_per_m(self) -> FloatArray:
        """s [1/m] per vehicle (0 without samples)."""
        slope = self.sum_dh_dlog / (self.sum_dh2 + _DENSITY_SLOPE_PRIOR_M2)
        return np.clip(slope, -_MAX_DENSITY_SLOPE_PER_M, _MAX_DENSITY_SLOPE_PER_M)


# Bound of the load-rate error estimate [1/s]: the model's d ln(n)/dt is 1e-2 1/s at most on the
# plateaus; an error beyond 2e-2 1/s is a transient of the sensed drag, not of the model.
_MAX_LOAD_RATE_ERROR_PER_S = 2.0e-2


@dataclass
class LoadRateErrorEstimate:
    """Per vehicle (N,): the error of the onboard model's dy/dt = -d ln(n)/dt [1/s] (n the load
    factor), observed minus modelled, low-passed.

    Between two guidance calls the sensed load gives the observed rate, -(ln n_k - ln n_(k-1)) /
    dt; the model's is the mean of its values at both calls (predictor_corrector.load_log_rate).
    Their difference, bounded by :data:`_MAX_LOAD_RATE_ERROR_PER_S`, is filtered to ``error``."""

    error_per_s: FloatArray  # the filtered error [1/s] (0 before the second sample)
    log_load: FloatArray  # ln(n [g]) at the last call, nan where nothing was sensed
    model_rate_per_s: FloatArray  # the model's dy/dt at the last call [1/s]

    @classmethod
    def start(cls, batch_size: int) -> LoadRateErrorEstimate:
        """No samples yet: error 0 for every vehicle."""
        return cls(np.zeros(batch_size), np.full(batch_size, np.nan), np.zeros(batch_size))

    def update(
        self,
        load_factor_g: FloatArray,
        model_rate_per_s: FloatArray,
        sensed: NDArray[np.bool_],
        interval_s: float,
        gain: float,
    ) -> None:
        """Add the sample of this call (load factor [g], the model's dy/dt [1/s] now) where
        ``sensed``, interval_s [s] after the last; ``gain`` in (0, 1] is the low-pass's weight of
        the new error."""
        log_load = np.log(np.maximum(load_factor_g, 1e-12))
        observed = -(log_load - self.log_load) / interval_s
        error = observed - 0.5 * (model_rate_per_s + self.model_rate_per_s)
        use = sensed & np.isfinite(error)
        bounded = np.clip(error, -_MAX_LOAD_RATE_ERROR_PER_S, _MAX_LOAD_RATE_ERROR_PER_S)
        self.error_per_s = np.where(
            use, self.error_per_s + gain * (bounded - self.error_per_s), self.error_per_s
        )
        self.log_load = np.where(sensed, log_load, np.nan)
        self.model_rate_per_s = np.where(sensed, model_rate_per_s, 0.0)


@njit(cache=True, error_model="numpy")
def earth_rotation_terms(
    radius_m: float, latitude_rad: float, heading_rad: float
) -> tuple[float, float, float]:
    """The Earth-rotation terms of the vertical-plane model (module docstring), held constant over a
    prediction: (2 Omega cos(lat) sin(psi) [rad/s], Omega^2 r cos(lat)^2 [m/s^2],
    Omega^2 r cos(lat) sin(lat) cos(psi) [m/s^2]); latitude geocentric, heading from north."""
    cos_lat, sin_lat = math.cos(latitude_rad), math.sin(latitude_rad)
    centrifugal = EARTH_ROTATION_RATE_RAD_S * EARTH_ROTATION_RATE_RAD_S * radius_m * cos_lat
    return (
        2.0 * EARTH_ROTATION_RATE_RAD_S * cos_lat * math.sin(heading_rad),
        centrifugal * cos_lat,
        centrifugal * sin_lat * math.cos(heading_rad),
    )


@njit(cache=True, error_model="numpy")
def vertical_plane_rates(
    v: float, gamma: float, r: float, g: float, rotation: tuple[float, float, float]
) -> tuple[float, float]:
    """(dV/dt + D [m/s^2], dgamma/dt - L u / V [rad/s]): the gravity, curvature and Earth-rotation
    part of the vertical-plane model (module docstring); rotation from earth_rotation_terms."""
    coriolis, level, cross = rotation
    sin_g, cos_g = math.sin(gamma), math.cos(gamma)
    v_dot = -g * sin_g + level * sin_g - cross * cos_g
    gamma_dot = (v / r - g / v) * cos_g + coriolis + (level * cos_g + cross * sin_g) / v
    return v_dot, gamma_dot


@njit(cache=True, error_model="numpy")
def vertical_plane_step(
    h: float, v: float, gamma: float, r: float, g: float, drag: float, lift_to_drag: float,
    u: float, rotation: tuple[float, float, float], dt: float,
) -> tuple[float, float, float]:  # fmt: skip
    """One semi-implicit Euler step [s] of the onboard vertical-plane model (module docstring):
    (h [m], V [m/s], gamma [rad]) after dt, with drag D [m/s^2], lift L = (L/D) D u, gravity g
    [m/s^2] at radius r [m], the Earth-rotation terms of earth_rotation_terms; gamma kept within
    +-90 deg (the model's path never turns over)."""
    v_dot, _ = vertical_plane_rates(v, gamma, r, g, rotation)
    v = max(v + (v_dot - drag) * dt, 1.0)
    _, gamma_dot = vertical_plane_rates(v, gamma, r, g, rotation)
    gamma += (lift_to_drag * drag * u / v + gamma_dot) * dt
    gamma = min(max(gamma, -0.5 * math.pi), 0.5 * math.pi)
    h += v * math.sin(gamma) * dt
    return h, v, gamma


@njit(cache=True, error_model="numpy")
def glide_range(
    r0: float, h0: float, v0: float, gamma0: float, drag0: float, lift_to_drag: float,
    rotation: tuple[float, float, float], max_turn_rate: float, final_altitude: float,
    dt: float, aero: tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]],
    aero_reference_mach: float,
    density_correction: tuple[NDArray[np.float64], NDArray[np.float64]],
) -> float:  # fmt: skip
    """Ground range [m] the onboard model flies from (r0 [m], h0 [m], V0 [m/s], gamma0 [rad]) down
    to final_altitude [m] as the final phase would with the target reached: the lift horizontal
    (cos(sigma) = 0, the middle of its authority, which lifts up or down from there) until the
    steep-path bound |sin(sigma)| <= max_turn_rate V cos(gamma) / L [rad/s] forces lift-up, then
    the least lift-up it allows (the terminal glide the vehicle drifts on). Drag: D0 [m/s^2]
    at h0 scaled with rho_s(h) V^2, rho_s the glide's onboard density shape
    (:func:`glide_log_density` with density_correction); the step that crosses the altitude is
    cut there.

    aero: the onboard trim-aerodynamics schedule (Mach, L/D, CD; trim_schedule.trim_aero_ratios);
    given, L/D and the drag coefficient follow it at the onboard Mach V / a_std(h), in ratio to
    their values at aero_reference_mach, where lift_to_drag and D0 hold; empty = both held."""
    if drag0 <= 0.0 or v0 <= 0.0:
        return 0.0
    k = drag0 / (v0 * v0 * math.exp(glide_log_density(h0, density_correction)))
    scheduled = aero[0].shape[0] > 0
    surface = r0 - h0
    h, v, gamma, s = h0, v0, gamma0, 0.0
    t = 0.0
    ld = lift_to_drag
    while h > final_altitude and t < 3600.0:
        h_prev, s_prev = h, s
        r = r0 + (h - h0)
        g = EARTH_GM_M3_S2 / (r * r)
        drag = k * math.exp(glide_log_density(h, density_correction)) * v * v
        if scheduled:
            ld_ratio, cd_ratio = trim_aero_ratios(
                v / standard_speed_of_sound_at(h), aero_reference_mach, aero
            )
            ld = lift_to_drag * ld_ratio
            drag *= cd_ratio
        ratio = max_turn_rate * v * math.cos(gamma) / max(ld * drag, 1e-9)
        u = math.sqrt(1.0 - ratio * ratio) if max_turn_rate > 0.0 and ratio < 1.0 else 0.0
        h, v, gamma = vertical_plane_step(h, v, gamma, r, g, drag, ld, u, rotation, dt)
        s += v * math.cos(gamma) * surface / r * dt
        t += dt
        if h < final_altitude:
            s = s_prev + (s - s_prev) * (h_prev - final_altitude) / (h_prev - h)
    return s


def coast_range_m(
    state: SensedState,
    *,
    max_turn_rate_rad_s: float,
    final_altitude_m: float,
    step_s: float = 0.5,
    trim_aero: tuple[FloatArray, FloatArray, FloatArray] = NO_TRIM_AERO_SCHEDULE,
    density_correction: tuple[FloatArray, FloatArray] = NO_DENSITY_CORRECTION,
) -> FloatArray:
    """Per vehicle (N,): :func:`glide_range` [m], the final phase's predicted ground range to the
    final altitude (max_turn_rate_rad_s 0 = no steep-path bound); trim_aero the onboard
    trim-aerodynamics schedule (Mach, L/D, CD), the sensed drag and L/D taken at the onboard
    Mach now (empty: held); density_correction the glide's density-shape correction
    (:func:`glide_log_density`; empty: US76)."""
    return _coast_ranges(  # type: ignore[no-any-return, call-arg]
        *state.kernel_arrays(),
        float(max_turn_rate_rad_s), float(final_altitude_m), float(step_s), trim_aero,
        density_correction,
    )  # fmt: skip


@njit(cache=True, error_model="numpy")
def _coast_ranges(  # type: ignore[no-untyped-def]
    radius, altitude, speed, gamma, drag, lift_to_drag, latitude, heading, max_turn_rate,
    final_altitude, dt, aero, density_correction,
):  # fmt: skip
    out = np.empty(altitude.shape[0])
    for i in range(altitude.shape[0]):
        rotation = earth_rotation_terms(radius[i], latitude[i], heading[i])
        mach = speed[i] / standard_speed_of_sound_at(altitude[i])
        out[i] = glide_range(
            radius[i], altitude[i], speed[i], gamma[i], drag[i], lift_to_drag[i], rotation,
            max_turn_rate, final_altitude, dt, aero, mach, density_correction,
        )  # fmt: skip
    return out


@njit(cache=True, error_model="numpy")
def _peak(
    r0: float, h0: float, v0: float, gamma0: float, drag0: float, lift_to_drag: float,
    rotation: tuple[float, float, float], u_now: float, correction: float,
    schedule_x: NDArray[np.float64],
    schedule_u: NDArray[np.float64], u_min: float, u_max: float, tau: float,
    dt: float, horizon: float,
) -> float:  # fmt: skip
    """Predicted peak load factor (g) of one vehicle (module docstring), semi-implicit Euler.

    The commanded cos(sigma) is the reference's at the predicted energy plus ``correction``,
    clipped to [u_min, u_max]; the flown one follows it with time constant tau from u_now."""
    h, v, gamma, u = h0, v0, gamma0, u_now
    follow = 1.0 - math.exp(-dt / tau)  # exact first-order step (stable for any dt / tau)
    k = drag0 / (v0 * v0)  # D / V^2 at h0 (1/m)
    log_density0 = standard_log_density(h0)
    total = math.sqrt(1.0 + lift_to_drag * lift_to_drag) / STANDARD_GRAVITY_M_S2
    peak = drag0 * total
    previous = peak
    t = 0.0
    decreasing = 0
    while t < horizon:
        r = r0 + (h - h0)
        g = EARTH_GM_M3_S2 / (r * r)
        energy = 0.5 * v * v - EARTH_GM_M3_S2 / r
        target = np.interp(-energy, schedule_x, schedule_u) + correction
        u += (min(max(target, u_min), u_max) - u) * follow
        drag = k * math.exp(standard_log_density(h) - log_density0) * v * v
        n = drag * total
        if n > peak:
            peak = n
        if n < previous and gamma >= 0.0:
            decreasing += 1
            if decreasing >= 3:
                break
        previous = n
        h, v, gamma = vertical_plane_step(h, v, gamma, r, g, drag, lift_to_drag, u, rotation, dt)
        t += dt
    return peak


@njit(cache=True, error_model="numpy")
def _minimum_lift_up(  # type: ignore[no-untyped-def]  # numba kernel, typed by numba
    radius, altitude, speed, gamma, drag, lift_to_drag, latitude, heading, u_now, u_guidance,
    u_reference,
    active, schedule_x, schedule_u, u_min, u_max, limit_g, tau, dt, horizon, out,
):  # fmt: skip
    for i in range(altitude.shape[0]):
        out[i] = u_guidance[i]
        if not active[i] or drag[i] <= 0.0 or speed[i] <= 0.0:
            continue
        lo = u_guidance[i] - u_reference[i]
        hi = u_max - u_min  # lifts every future command to u_max
        state = (
            radius[i], altitude[i], speed[i], gamma[i], drag[i], lift_to_drag[i],
            earth_rotation_terms(radius[i], latitude[i], heading[i]), u_now[i],
        )  # fmt: skip
        rest = (schedule_x, schedule_u, u_min, u_max, tau, dt, horizon)
        if _peak(*state, lo, *rest) <= limit_g:
            continue
        if _peak(*state, hi, *rest) > limit_g:
            out[i] = u_max
            continue
        for _ in range(_BISECTIONS):
            mid = 0.5 * (lo + hi)
            if _peak(*state, mid, *rest) > limit_g:
                lo = mid
            else:
                hi = mid
        out[i] = min(max(u_reference[i] + hi, u_guidance[i]), u_max)


def minimum_lift_up(
    state: SensedState,
    cos_bank_now: FloatArray,
    cos_bank_guidance: FloatArray,
    cos_bank_reference: FloatArray,
    active: NDArray[np.bool_],
    schedule: tuple[FloatArray, FloatArray],
    *,
    cos_bank_limits: tuple[float, float],
    load_limit_g: float,
    response_time_s: float,
    step_s: float = 0.5,
    horizon_s: float = 200.0,
) -> FloatArray:
    """Per vehicle (N,): the cos(sigma) to fly, max(guidance, least lift-up under the limit).

    cos_bank_now: the cos(sigma) of the previous call, cos_bank_guidance this call's,
    cos_bank_reference the reference's at the current energy; schedule = (-E ascending (J/kg),
    cos of the reference bank there)."""
    out = np.empty(np.asarray(state.altitude_m).shape[0])
    banks = (cos_bank_now, cos_bank_guidance, cos_bank_reference)
    # numba's Dispatcher stub does not accept *args, hence the ignore.
    _minimum_lift_up(  # type: ignore[call-arg]
        *state.kernel_arrays(),
        *(np.ascontiguousarray(a, dtype=np.float64) for a in banks),
        np.ascontiguousarray(active, dtype=np.bool_),
        np.ascontiguousarray(schedule[0], dtype=np.float64),
        np.ascontiguousarray(schedule[1], dtype=np.float64),
        float(cos_bank_limits[0]), float(cos_bank_limits[1]), float(load_limit_g),
        float(response_time_s), float(step_s), float(horizon_s), out,
    )  # fmt: skip
    return out
