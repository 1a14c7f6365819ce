"""Bank manoeuvres the thrusters can fly: rate and acceleration limits from E and J.

A bank manoeuvre turns the capsule about its relative velocity. At angle of attack alpha and
sideslip beta that axis is, in body axes (Eq. 4),

    a = (cos alpha cos beta, sin beta, sin alpha cos beta)      (-0.940, 0, 0.342) at 160 deg,

so a bank acceleration d2sigma/dt2 asks the thrusters for J a d2sigma/dt2 and a bank rate for the
gyroscopic torque w x J w with w = a dsigma/dt (Eq. 5). With a share f of each axis' torque
amplitude E_i reserved for the manoeuvre (the rest for damping and disturbances):

    d2sigma/dt2 <= f min_i E_i / |(J a)_i|,      (dsigma/dt)^2 <= f min_i E_i / |(a x J a)_i|.

The nominal numbers (E of Eq. 53-55, J0 of Eq. 45, alpha = 160 deg, f = 0.5): 0.0479 rad/s^2
(2.74 deg/s^2, set by roll) and 0.316 rad/s (18.1 deg/s, set by the pitch coupling).

**The modulator's onset (optional, :func:`onset_acceleration_limit`).** Those bounds hold the
*mean* torque within E, but the modulator (Fig. 7) delivers nothing on axis i until its
integrator I_i of the command has crossed from one switch-off level to the opposite switch-on
level: from c_i - Delta_i to -(c_i + Delta_i) when the manoeuvre torque changes sign (a bank
manoeuvre's acceleration turning into its braking), an impulse of 2 c_i. Meanwhile the vehicle
keeps its rate and the reference accelerates away at a_i sigma'' = a_i alpha, so the rate error
grows as a_i alpha t, and Eq. 38 (with the reference feedforward; the attitude-error term, second
order in t, and M_a neglected) asks

    u_i(t) = alpha ((J0 a)_i + k_i t),    k_i = H2_ii |a_i| / eps      (H2 diagonal, Eq. 48),
    I_i(t) = alpha ((J0 a)_i t + k_i t^2 / 2),   so   u_i^2 = (alpha (J0 a)_i)^2 + 2 k_i alpha I_i.

The command stays within the share f_o of E_i until the first opposite pulse (I_i = 2 c_i) if

    (alpha (J0 a)_i)^2 + 4 k_i c_i alpha <= (f_o E_i)^2, i.e.
    alpha <= (sqrt((2 k_i c_i)^2 + ((J0 a)_i f_o E_i)^2) - 2 k_i c_i) / (J0 a)_i^2,

minimum over the axes with a_i != 0. With E, c = 400/100/200 N m s (Eq. 53-55), H2 = diag(100,
50, 50), eps = 0.005, J0 (Eq. 45), alpha = 160 deg: roll 0.0203 rad/s^2 at f_o = 1 (yaw 0.0456);
f_o = 0.9 (the rest for the limit-cycle rate error and the aerodynamic moment at the switch)
gives 0.0166 rad/s^2 (0.95 deg/s^2), a third of the mean-torque bound: a 90 deg reversal then
takes about 19 s instead of F(s)'s 12.

**About the commanded axis (optional, :func:`axis_manoeuvre_limits`).** The numbers above are
for alpha = 160 deg; a trim schedule moves alpha from 171 deg (subsonic) to 154 deg (Mach 2), and
the axis with it: at 154.5 deg a = (-0.903, 0, 0.430), so yaw, not roll, sets the mean-torque
acceleration (0.0387 rad/s^2) and the pitch coupling allows 0.287 rad/s (16.4 deg/s) where 160
deg allowed 18.1. The same three bounds evaluated at each guidance tick's commanded alpha and
beta keep the manoeuvre within the torque that exists about the axis actually flown.

:class:`BankManoeuvreLimiter` follows a smooth bank command (the ITAE filter output, Eq. 46) with
those two bounds: a second-order follower whose acceleration never exceeds the limit and whose
rate never exceeds the rate limit, and which brakes in time (time-optimal switching curve with a
margin), so a command the vehicle can fly passes with a 20 ms delay and one it cannot is slowed
to the fastest manoeuvre it can.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import cast

import numpy as np
from numba import njit
from numpy.typing import ArrayLike, NDArray

from acrv_gnc.attitude_control import NOMINAL_INERTIA_DIAG_KG_M2, AttitudeControlConfig
from acrv_gnc.modulator import ModulatorConfig

FloatArray = NDArray[np.float64]

__all__ = [
    "NOMINAL_BANK_ACCELERATION_LIMIT_RAD_S2",
    "NOMINAL_BANK_RATE_LIMIT_RAD_S",
    "NOMINAL_ONSET_ACCELERATION_LIMIT_RAD_S2",
    "AxisLimits",
    "BankLimiterOutput",
    "BankManoeuvreLimiter",
    "axis_manoeuvre_limits",
    "bank_manoeuvre_limits",
    "onset_acceleration_limit",
]

#: Share of each axis' torque amplitude a nominal bank manoeuvre may use.
DEFAULT_AUTHORITY_FRACTION = 0.5
#: Share of each axis' torque amplitude the command may reach at the modulator's onset.
DEFAULT_ONSET_FRACTION = 0.9
#: Eq. 38's eps with the modulator (paper, Figs. 8-9; the nominal flight software).
MODULATED_EPSILON = 0.005
#: Share of the acceleration limit the braking curve plans with (the rest absorbs the 50 Hz step).
_BRAKING_MARGIN = 0.8
#: Time constant of the follower on small errors (s).
_SMALL_ERROR_TIME_S = 0.5


def _rotation_axis(angle_of_attack_rad: ArrayLike, sideslip_rad: ArrayLike) -> FloatArray:
    """The relative velocity's direction in body axes (Eq. 4), (..., 3): the bank rotation axis."""
    alpha = np.asarray(angle_of_attack_rad, dtype=np.float64)
    beta = np.asarray(sideslip_rad, dtype=np.float64)
    return np.stack(
        np.broadcast_arrays(
            np.cos(alpha) * np.cos(beta), np.sin(beta), np.sin(alpha) * np.cos(beta)
        ),
        axis=-1,
    )


def _inertia(inertia_kg_m2: ArrayLike) -> FloatArray:
    J = np.asarray(inertia_kg_m2, dtype=np.float64)
    return np.diag(J) if J.shape == (3,) else J


def _mean_torque_limits(
    E: FloatArray, J: FloatArray, axis: FloatArray, authority_fraction: float
) -> tuple[FloatArray, FloatArray]:
    """(rate limit rad/s, acceleration limit rad/s^2), shape (...), about axis (..., 3)."""
    inertial = axis @ J.T
    coupling = np.cross(axis, inertial)
    with np.errstate(divide="ignore"):
        acceleration = np.min(np.where(inertial != 0.0, E / np.abs(inertial), np.inf), axis=-1)
        rate_squared = np.min(np.where(coupling != 0.0, E / np.abs(coupling), np.inf), axis=-1)
    return np.sqrt(authority_fraction * rate_squared), authority_fraction * acceleration


def _onset_limit(
    E: FloatArray,
    c: FloatArray,
    gains: FloatArray,
    epsilon: float,
    J: FloatArray,
    axis: FloatArray,
    onset_fraction: float,
) -> FloatArray:
    """The modulator-onset acceleration limit (rad/s^2), shape (...), about axis (..., 3)."""
    inertial = np.abs(axis @ J.T)
    two_kc = 2.0 * (gains * np.abs(axis) / epsilon) * c
    reach = inertial * onset_fraction * E
    with np.errstate(divide="ignore", invalid="ignore"):
        root = (np.hypot(two_kc, reach) - two_kc) / inertial**2
    return cast(FloatArray, np.min(np.where(inertial != 0.0, root, np.inf), axis=-1))


def bank_manoeuvre_limits(
    torque_amplitude_n_m: ArrayLike,
    inertia_kg_m2: ArrayLike,
    angle_of_attack_rad: float,
    sideslip_rad: float = 0.0,
    authority_fraction: float = DEFAULT_AUTHORITY_FRACTION,
) -> tuple[float, float]:
    """(rate limit rad/s, acceleration limit rad/s^2) of a bank manoeuvre (module docstring).

    torque_amplitude_n_m: E per body axis (N m); inertia_kg_m2: J (3x3 or 3 diagonal entries).
    """
    rate, acceleration = _mean_torque_limits(
        np.asarray(torque_amplitude_n_m, dtype=np.float64),
        _inertia(inertia_kg_m2),
        _rotation_axis(angle_of_attack_rad, sideslip_rad),
        authority_fraction,
    )
    return float(rate), float(acceleration)


NOMINAL_BANK_RATE_LIMIT_RAD_S, NOMINAL_BANK_ACCELERATION_LIMIT_RAD_S2 = bank_manoeuvre_limits(
    ModulatorConfig().torque_amplitude_n_m, NOMINAL_INERTIA_DIAG_KG_M2, math.radians(160.0)
)


def _h2_diagonal(h2: ArrayLike) -> FloatArray:
    gains = np.asarray(h2, dtype=np.float64)
    return np.diag(gains) if gains.ndim == 2 else gains


def onset_acceleration_limit(
    torque_amplitude_n_m: ArrayLike,
    hysteresis_shift_n_m_s: ArrayLike,
    h2: ArrayLike,
    epsilon: float,
    inertia_kg_m2: ArrayLike,
    angle_of_attack_rad: float,
    sideslip_rad: float = 0.0,
    onset_fraction: float = DEFAULT_ONSET_FRACTION,
) -> float:
    """Bank acceleration limit (rad/s^2) that keeps Eq. 38's command within onset_fraction x E
    through the modulator's switching latency (module docstring, "The modulator's onset").

    torque_amplitude_n_m: E per axis (N m); hysteresis_shift_n_m_s: c per axis (N m s);
    h2: the diagonal of H2 (s per rad/s); epsilon: eps of Eq. 38; inertia_kg_m2: J0 (3x3 or 3
    diagonal entries).
    """
    return float(
        _onset_limit(
            np.asarray(torque_amplitude_n_m, dtype=np.float64),
            np.asarray(hysteresis_shift_n_m_s, dtype=np.float64),
            _h2_diagonal(h2),
            epsilon,
            _inertia(inertia_kg_m2),
            _rotation_axis(angle_of_attack_rad, sideslip_rad),
            onset_fraction,
        )
    )


@dataclass(frozen=True)
class AxisLimits:
    """Bank manoeuvre limits about the commanded rotation axis, shape (...) of alpha and beta.

    rate_rad_s: the mean-torque rate limit; acceleration_rad_s2: the mean-torque acceleration
    limit; onset_acceleration_rad_s2: that and the modulator-onset limit, the lower of the two.
    """

    rate_rad_s: FloatArray
    acceleration_rad_s2: FloatArray
    onset_acceleration_rad_s2: FloatArray


def axis_manoeuvre_limits(
    angle_of_attack_rad: ArrayLike,
    sideslip_rad: ArrayLike,
    torque_amplitude_n_m: ArrayLike,
    hysteresis_shift_n_m_s: ArrayLike,
    h2: ArrayLike,
    epsilon: float,
    inertia_kg_m2: ArrayLike,
    authority_fraction: float = DEFAULT_AUTHORITY_FRACTION,
    onset_fraction: float = DEFAULT_ONSET_FRACTION,
) -> AxisLimits:
    """The module docstring's three limits at the commanded alpha and beta (rad, any shape):
    the axis a of Eq. 4 the bank actually turns about, E (N m) and c (N m s) per axis, the
    diagonal of H2 (s per rad/s), eps of Eq. 38 and J0 (3x3 or 3 diagonal entries, kg m^2)."""
    E = np.asarray(torque_amplitude_n_m, dtype=np.float64)
    J = _inertia(inertia_kg_m2)
    axis = _rotation_axis(angle_of_attack_rad, sideslip_rad)
    rate, acceleration = _mean_torque_limits(E, J, axis, authority_fraction)
    onset = _onset_limit(
        E, np.asarray(hysteresis_shift_n_m_s, dtype=np.float64), _h2_diagonal(h2), epsilon, J,
        axis, onset_fraction,
    )  # fmt: skip
    return AxisLimits(
        rate_rad_s=rate,
        acceleration_rad_s2=acceleration,
        onset_acceleration_rad_s2=np.minimum(onset, acceleration),
    )


NOMINAL_ONSET_ACCELERATION_LIMIT_RAD_S2 = onset_acceleration_limit(
    ModulatorConfig().torque_amplitude_n_m,
    ModulatorConfig().hysteresis_shift_n_m_s,
    AttitudeControlConfig().h2,
    MODULATED_EPSILON,
    NOMINAL_INERTIA_DIAG_KG_M2,
    math.radians(160.0),
)


@njit(cache=True, error_model="numpy")
def follow_scalar(
    angle: float, rate: float, error: float, target_rate: float, rate_limit: float,
    acceleration_limit: float, dt: float,
) -> tuple[float, float]:  # fmt: skip
    """One step of :class:`BankManoeuvreLimiter`'s follower for one angle (rad, rad/s, s):
    ``error`` is target - angle (wrapped by the caller where the angle is periodic). Returns the
    advanced (angle, rate)."""
    a_plan = _BRAKING_MARGIN * acceleration_limit
    closing = math.sqrt((a_plan * _SMALL_ERROR_TIME_S) ** 2 + 2.0 * a_plan * abs(error))
    closing = math.copysign(closing - a_plan * _SMALL_ERROR_TIME_S, error)
    desired = min(max(target_rate + closing, -rate_limit), rate_limit)
    accel = min(max((desired - rate) / dt, -acceleration_limit), acceleration_limit)
    new_rate = rate + accel * dt
    return angle + 0.5 * (rate + new_rate) * dt, new_rate


@dataclass(frozen=True)
class BankLimiterOutput:
    """Limited bank angle (rad) and its rate (rad/s), shape (...)."""

    bank_angle: FloatArray
    bank_angle_rate: FloatArray


class BankManoeuvreLimiter:
    """Rate- and acceleration-limited follower of a bank command, batch over any shape."""

    def __init__(self, rate_limit_rad_s: float, acceleration_limit_rad_s2: float, dt: float):
        if not (rate_limit_rad_s > 0.0 and acceleration_limit_rad_s2 > 0.0 and dt > 0.0):
            msg = (
                "BankManoeuvreLimiter: rate and acceleration limits and dt must be > 0, got "
                f"{rate_limit_rad_s}, {acceleration_limit_rad_s2}, {dt}"
            )
            raise ValueError(msg)
        self.rate_limit: float | FloatArray = float(rate_limit_rad_s)
        self.acceleration_limit: float | FloatArray = float(acceleration_limit_rad_s2)
        self.dt = float(dt)
        self._angle: FloatArray | None = None
        self._rate: FloatArray | None = None

    def reset(self) -> None:
        self._angle = None
        self._rate = None

    def step(self, bank_angle: ArrayLike, bank_angle_rate: ArrayLike) -> BankLimiterOutput:
        """Output at this tick, then advance toward the command (angle rad, rate rad/s)."""
        target = np.asarray(bank_angle, dtype=np.float64)
        target_rate = np.asarray(bank_angle_rate, dtype=np.float64)
        if self._angle is None or self._rate is None:
            self._angle = target.copy()
            self._rate = np.clip(target_rate, -self.rate_limit, self.rate_limit)
        angle, rate = self._angle, self._rate
        out = BankLimiterOutput(bank_angle=angle.copy(), bank_angle_rate=rate.copy())
        a_plan = _BRAKING_MARGIN * self.acceleration_limit
        error = target - angle
        # Closing rate on the braking curve, linear (time constant T) for small errors.
        closing = np.sqrt((a_plan * _SMALL_ERROR_TIME_S) ** 2 + 2.0 * a_plan * np.abs(error))
        closing = np.sign(error) * (closing - a_plan * _SMALL_ERROR_TIME_S)
        # np.minimum/np.maximum: np.clip's values at a fraction of its cost on one vehicle
        desired = np.minimum(np.maximum(target_rate + closing, -self.rate_limit), self.rate_limit)
        accel = np.minimum(
            np.maximum((desired - rate) / self.dt, -self.acceleration_limit),
            self.acceleration_limit,
        )
        new_rate = rate + accel * self.dt
        self._angle = angle + 0.5 * (rate + new_rate) * self.dt
        self._rate = new_rate
        return out
