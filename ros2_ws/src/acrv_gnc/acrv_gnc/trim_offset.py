"""Onboard estimate of the flow direction of the trimmed capsule (a departure from the paper).

The reference of Eq. 1-4 puts the body at the commanded (alpha, beta) from the navigated velocity,
which is Earth-relative (the rotating atmosphere without wind). The capsule trims about the
air-relative velocity instead, and its aerodynamic stiffness (~1e5 N m/rad) is two orders of
magnitude above the thrusters' E: the body sits at the commanded trim angles from the
air-relative flow, and the wind angle (the angle between the two velocities) is an attitude
error the thrusters cannot remove, only fight with one-signed pulses.

For a trimmed capsule the body's own aerodynamic angles with respect to the navigated velocity,
alpha_m and beta_m (Eq. 1-4 inverted, `frames.aerodynamic_angles`), depart from the commanded
trim angles by the wind angle (plus any trim error of the onboard schedule, equally beyond the
thrusters' authority). Low-passed with a time constant well above the aerodynamic pitch/yaw
period (2-3 s subsonic), the departure

    d_k = d_{k-1} + (1 - exp(-T / tau)) ((alpha_m - alpha_c, beta_m - beta_c) - d_{k-1})

is that slow flow-direction offset without the weathercock oscillation, which the controller
keeps damping; the reference then flies (alpha_c + d_alpha, beta_c + d_beta). The estimate
starts from zero (no step of q_hat) when the navigated relative speed first falls below the
activation speed, and is zero above it. The bank angle (the lift direction) is not changed.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from acrv_gnc.frames import aerodynamic_angles
from acrv_gnc.quaternion import inertial_to_body_dcm

FloatArray = NDArray[np.float64]

__all__ = ["TrimOffsetConfig", "TrimOffsetEstimator"]


@dataclass(frozen=True)
class TrimOffsetConfig:
    """time_constant_s: tau of the low pass (s), 0 = off (the commanded angles pass unchanged).
    activation_speed_m_s: the estimate runs where the navigated relative speed is below it (m/s).
    rate_hz: tick rate (Hz)."""

    time_constant_s: float = 0.0
    activation_speed_m_s: float = 0.0
    rate_hz: float = 50.0

    def __post_init__(self) -> None:
        for key in ("time_constant_s", "activation_speed_m_s"):
            value = getattr(self, key)
            if not math.isfinite(value) or value < 0.0:
                msg = f"{key} = {value!r}: must be finite and >= 0"
                raise ValueError(msg)
        if not math.isfinite(self.rate_hz) or self.rate_hz <= 0.0:
            msg = f"rate_hz = {self.rate_hz!r}: must be finite and > 0"
            raise ValueError(msg)

    @property
    def enabled(self) -> bool:
        return self.time_constant_s > 0.0 and self.activation_speed_m_s > 0.0


class TrimOffsetEstimator:
    """Low-passed departure of the body's aerodynamic angles from the commanded ones (module
    docstring), batch over a leading vehicle axis."""

    def __init__(self, config: TrimOffsetConfig) -> None:
        self.config = config
        self._gain = (
            1.0 - math.exp(-1.0 / (config.rate_hz * config.time_constant_s))
            if config.enabled
            else 0.0
        )
        self._offset: FloatArray | None = None  # (..., 2): alpha, beta offsets [rad]

    @property
    def offset_rad(self) -> FloatArray | None:
        """The current (alpha, beta) offsets [rad], (..., 2); None before the first tick."""
        return self._offset

    def step(
        self,
        angle_of_attack_rad: ArrayLike,
        sideslip_rad: ArrayLike,
        orientation: ArrayLike,
        position_eci: ArrayLike,
        velocity_eci: ArrayLike,
        speed_relative_m_s: ArrayLike,
    ) -> tuple[FloatArray, FloatArray]:
        """(alpha, beta) [rad] for the reference: the commanded ones plus the offsets.

        orientation: navigated body -> ECI quaternion (..., 4); position (m) and inertial
        velocity (m/s) in ECI; speed_relative_m_s: navigated relative speed (m/s)."""
        alpha_c = np.asarray(angle_of_attack_rad, dtype=np.float64)
        beta_c = np.asarray(sideslip_rad, dtype=np.float64)
        if not self.config.enabled:
            return alpha_c, beta_c
        alpha_m, beta_m, _ = aerodynamic_angles(
            inertial_to_body_dcm(orientation), position_eci, velocity_eci
        )
        d_alpha = np.mod(alpha_m - alpha_c + math.pi, 2.0 * math.pi) - math.pi
        departure = np.stack(np.broadcast_arrays(d_alpha, beta_m - beta_c), axis=-1)
        active = np.asarray(speed_relative_m_s, dtype=np.float64) < (
            self.config.activation_speed_m_s
        )
        previous = np.zeros_like(departure) if self._offset is None else self._offset
        updated = previous + self._gain * (departure - previous)
        self._offset = np.where(active[..., None], updated, 0.0)
        return alpha_c + self._offset[..., 0], beta_c + self._offset[..., 1]
