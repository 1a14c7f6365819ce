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

:class:`BankManoeuvreLimiter` follows a smooth bank command (the ITAE filter output, Eq. 46) with
those two bounds: a second-order follower whose acceleration never exceeds the limit and whose
rate never exceeds the rate limit, and which brakes in time (time-optimal switching curve with a
margin), so a command the vehicle can fly passes with a 20 ms delay and one it cannot is slowed
to the fastest manoeuvre it can.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from acrv_gnc.attitude_control import NOMINAL_INERTIA_DIAG_KG_M2
from acrv_gnc.modulator import ModulatorConfig

FloatArray = NDArray[np.float64]

__all__ = [
    "NOMINAL_BANK_ACCELERATION_LIMIT_RAD_S2",
    "NOMINAL_BANK_RATE_LIMIT_RAD_S",
    "BankLimiterOutput",
    "BankManoeuvreLimiter",
    "bank_manoeuvre_limits",
]

#: Share of each axis' torque amplitude a nominal bank manoeuvre may use.
DEFAULT_AUTHORITY_FRACTION = 0.5
#: Share of the acceleration limit the braking curve plans with (the rest absorbs the 50 Hz step).
_BRAKING_MARGIN = 0.8
#: Time constant of the follower on small errors (s).
_SMALL_ERROR_TIME_S = 0.5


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
    E = np.asarray(torque_amplitude_n_m, dtype=np.float64)
    J = np.asarray(inertia_kg_m2, dtype=np.float64)
    if J.shape == (3,):
        J = np.diag(J)
    axis = np.array(
        [
            math.cos(angle_of_attack_rad) * math.cos(sideslip_rad),
            math.sin(sideslip_rad),
            math.sin(angle_of_attack_rad) * math.cos(sideslip_rad),
        ]
    )
    inertial = J @ axis
    coupling = np.cross(axis, inertial)
    with np.errstate(divide="ignore"):
        acceleration = float(np.min(np.where(inertial != 0.0, E / np.abs(inertial), np.inf)))
        rate_squared = float(np.min(np.where(coupling != 0.0, E / np.abs(coupling), np.inf)))
    return math.sqrt(authority_fraction * rate_squared), authority_fraction * acceleration


NOMINAL_BANK_RATE_LIMIT_RAD_S, NOMINAL_BANK_ACCELERATION_LIMIT_RAD_S2 = bank_manoeuvre_limits(
    ModulatorConfig().torque_amplitude_n_m, NOMINAL_INERTIA_DIAG_KG_M2, math.radians(160.0)
)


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
        self.rate_limit = float(rate_limit_rad_s)
        self.acceleration_limit = float(acceleration_limit_rad_s2)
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
