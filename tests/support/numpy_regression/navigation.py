"""Navigation core: truth + configurable seeded sensor errors -> the NavState solution (Fig. 1).

Per channel (position m, velocity m/s, attitude rad, angular velocity rad/s), per axis:
    error_k = bias + white_k + markov_k,   white_k ~ N(0, white_sigma^2)
    markov_{k+1} = phi markov_k + gauss_markov_sigma sqrt(1 - phi^2) n_k,  phi = exp(-dt/tau)
(first-order Gauss-Markov drift, started from its stationary distribution, dt = the actual time
step between calls). Position/velocity/rate errors add in ECI / ECI / body axes; the attitude error
is a small body-axis rotation, q_nav = q_true ⊗ exp(error) (exact for any size). The derived
quantities (geodetic latitude/longitude/altitude, geocentric latitude, speed relative to the rotating
atmosphere, flight-path angle, heading) are computed with ``acrv_gnc.frames`` from the *erroneous*
position and velocity, as a real navigation system would report them.

Randomness: one numpy Generator(PCG64(seed)). Every step draws one standard-normal block of shape
(*batch, 12) for the white noise (position, velocity, attitude, rate, 3 each) and one of (*batch, 12)
for the Gauss-Markov drive, whatever channels are enabled, so enabling one channel does not change
another's sequence; same seed -> same output. With all errors zero (the default) nothing is drawn
and the output equals the truth exactly.

Delay: the solution is released ``delay_steps`` calls late; until the delay line is full the first
solution is repeated with ``valid = False``.
"""

from __future__ import annotations

from collections import deque
from dataclasses import fields, replace

import numpy as np
from numpy.typing import ArrayLike, NDArray

from support.numpy_regression.frames import (
    ecef_to_geodetic,
    eci_to_ecef,
    flight_path_state,
    geocentric_latitude,
)
from support.numpy_regression.quaternion import (
    normalize,
    quaternion_from_rotation_vector,
    quaternion_multiply,
)

FloatArray = NDArray[np.float64]

__all__ = [
    "ChannelErrorConfig",
    "NavigationConfig",
    "NavigationCore",
    "NavigationOutput",
    "navigation_output_fields",
]

_CHANNELS = ("position", "velocity", "attitude", "angular_velocity")


# Configuration and output records were not rewritten for speed: shared with the
# product; only the algorithm below is the old numpy code.
from acrv_gnc.navigation import (  # noqa: E402
    ChannelErrorConfig,
    NavigationConfig,
    NavigationOutput,
)


class NavigationCore:
    """Truth -> navigation solution with seeded bias / white / Gauss-Markov errors and delay."""

    def __init__(self, config: NavigationConfig | None = None) -> None:
        self.config = config if config is not None else NavigationConfig()
        self._models = {name: getattr(self.config, name).arrays(name) for name in _CHANNELS}
        self._enabled = any(getattr(self.config, name).enabled for name in _CHANNELS)

        # (4 channels, 3 axes) parameter blocks matching the (..., 12) random draws.
        def stack(key: str) -> FloatArray:
            return np.concatenate([self._models[n][key] for n in _CHANNELS])

        self._bias, self._white = stack("bias"), stack("white_sigma")
        self._gm_sigma, self._gm_tau = stack("gm_sigma"), stack("gm_tau")
        self.reset()

    def reset(self) -> None:
        """Restart the random stream from the seed, clear the drift states and the delay line."""
        self._rng = np.random.Generator(np.random.PCG64(self.config.seed))
        self._markov: FloatArray | None = None
        self._last_time: FloatArray | None = None
        self._buffer: deque[NavigationOutput] = deque(maxlen=self.config.delay_steps + 1)

    def _errors(self, batch: tuple[int, ...], time_s: FloatArray) -> FloatArray:
        """(..., 12) error sample: position, velocity, attitude, rate (3 each)."""
        white = self._rng.standard_normal((*batch, 12)) * self._white
        drive = self._rng.standard_normal((*batch, 12))
        if self._markov is None or self._last_time is None:
            self._markov = drive * self._gm_sigma  # stationary start
        else:
            dt = np.maximum(time_s - self._last_time, 0.0)[..., None]
            phi = np.exp(-dt / self._gm_tau)
            self._markov = phi * self._markov + self._gm_sigma * np.sqrt(1.0 - phi**2) * drive
        self._last_time = time_s.copy()
        return self._bias + white + self._markov

    def step(
        self,
        position_eci: ArrayLike,
        velocity_eci: ArrayLike,
        orientation: ArrayLike,
        angular_velocity: ArrayLike,
        time_s: ArrayLike,
    ) -> NavigationOutput:
        """One navigation tick from the truth state (m, m/s, quaternion body -> ECI, rad/s, s)."""
        r = np.asarray(position_eci, dtype=np.float64)
        v = np.asarray(velocity_eci, dtype=np.float64)
        q = np.asarray(orientation, dtype=np.float64)
        w = np.asarray(angular_velocity, dtype=np.float64)
        batch = np.broadcast_shapes(r.shape[:-1], v.shape[:-1], q.shape[:-1], w.shape[:-1])
        t = np.broadcast_to(np.asarray(time_s, dtype=np.float64), batch)
        if self._enabled:
            err = self._errors(batch, t)
            r = r + err[..., 0:3]
            v = v + err[..., 3:6]
            q = normalize(quaternion_multiply(q, quaternion_from_rotation_vector(err[..., 6:9])))
            w = w + err[..., 9:12]
        r = np.broadcast_to(r, (*batch, 3)).copy()
        v = np.broadcast_to(v, (*batch, 3)).copy()
        q = np.broadcast_to(q, (*batch, 4)).copy()
        w = np.broadcast_to(w, (*batch, 3)).copy()

        lat, lon, alt = ecef_to_geodetic(eci_to_ecef(r, t))
        speed, gamma, psi = flight_path_state(r, v, t)
        finite = (
            np.all(np.isfinite(r), axis=-1)
            & np.all(np.isfinite(v), axis=-1)
            & np.all(np.isfinite(q), axis=-1)
            & np.all(np.isfinite(w), axis=-1)
            & (np.linalg.norm(r, axis=-1) > 0.0)
        )
        solution = NavigationOutput(
            position_eci=r,
            velocity_eci=v,
            orientation=q,
            angular_velocity=w,
            latitude_rad=lat,
            longitude_rad=lon,
            altitude_m=alt,
            geocentric_latitude_rad=geocentric_latitude(r),
            speed_relative_m_s=speed,
            flight_path_angle_rad=gamma,
            heading_rad=psi,
            valid=finite,
            time_s=t.copy(),
        )
        if self._buffer and self._buffer[0].position_eci.shape != solution.position_eci.shape:
            raise ValueError("batch shape changed between steps; call reset()")
        self._buffer.append(solution)
        released = self._buffer[0]
        if len(self._buffer) < (self._buffer.maxlen or 1):
            return replace(released, valid=np.zeros_like(released.valid))
        return released


def navigation_output_fields() -> tuple[str, ...]:
    """Names of the NavigationOutput fields (for the node's message conversion)."""
    return tuple(f.name for f in fields(NavigationOutput))
