"""Navigation core: truth + configurable seeded sensor errors -> the NavState solution (Fig. 1).

Per channel (position m, velocity m/s, attitude rad, angular velocity rad/s), per axis:
    error_k = bias + white_k + markov_k,   white_k ~ N(0, white_sigma^2)
    markov_{k+1} = phi markov_k + gauss_markov_sigma sqrt(1 - phi^2) n_k,  phi = exp(-dt/tau)
(first-order Gauss-Markov drift, started from its stationary distribution, dt = the actual time
step between calls). Position/velocity/rate errors add in ECI / ECI / body axes; the attitude error
is a small body-axis rotation, q_nav = q_true ⊗ exp(error) (exact for any size). The derived
quantities (geodetic latitude/longitude/altitude, geocentric latitude, speed relative to the rotating
atmosphere, flight-path angle, heading) are computed with ``acrv_gnc.frames`` (its compiled scalar
kernels, one pass over the batch) from the *erroneous* position and velocity, as a real navigation
system would report them.

Randomness: one numpy Generator(PCG64(seed)). Every step draws one standard-normal block of shape
(*batch, 12) for the white noise (position, velocity, attitude, rate, 3 each) and one of (*batch, 12)
for the Gauss-Markov drive, whatever channels are enabled, so enabling one channel does not change
another's sequence; same seed -> same output. With all errors zero (the default) nothing is drawn
and the output equals the truth exactly.

Delay: the solution is released ``delay_steps`` calls late; until the delay line is full the first
solution is repeated with ``valid = False``.
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass, field, fields, replace
from typing import Any

import numpy as np
from numba import njit
from numpy.typing import ArrayLike, NDArray

from acrv_gnc.constants import EARTH_ROTATION_RATE_RAD_S
from acrv_gnc.frames import flight_path_scalar, geodetic_scalar
from acrv_gnc.nav_filter import NavFilterConfig
from acrv_gnc.quaternion import normalize, quaternion_from_rotation_vector, quaternion_multiply

FloatArray = NDArray[np.float64]

__all__ = [
    "NAVIGATION_MODES",
    "ChannelErrorConfig",
    "NavigationConfig",
    "NavigationCore",
    "NavigationOutput",
    "navigation_output_fields",
]

_CHANNELS = ("position", "velocity", "attitude", "angular_velocity")
_OMEGA = EARTH_ROTATION_RATE_RAD_S


@njit(cache=True, error_model="numpy")
def _derived_kernel(r, v, q, w, t, lat, lon, alt, geoc, speed, gamma, psi, valid):  # type: ignore[no-untyped-def]
    """Per vehicle: the acrv_gnc.frames quantities of (r, v) at t (ecef_to_geodetic of
    eci_to_ecef, geocentric_latitude, flight_path_state) and the finite/non-zero validity."""
    for n in range(r.shape[0]):
        rx, ry, rz = r[n, 0], r[n, 1], r[n, 2]
        theta = _OMEGA * t[n]
        c, s = math.cos(theta), math.sin(theta)
        lat[n], lon[n], alt[n] = geodetic_scalar(c * rx + s * ry, -s * rx + c * ry, rz)
        geoc[n] = math.atan2(rz, math.hypot(rx, ry))
        speed[n], gamma[n], psi[n] = flight_path_scalar(rx, ry, rz, v[n, 0], v[n, 1], v[n, 2])
        ok = True
        for i in range(3):
            ok = ok and math.isfinite(r[n, i]) and math.isfinite(v[n, i])
            ok = ok and math.isfinite(w[n, i]) and math.isfinite(q[n, i])
        ok = ok and math.isfinite(q[n, 3]) and math.sqrt(rx * rx + ry * ry + rz * rz) > 0.0
        valid[n] = ok


def _batched(a: np.ndarray, batch: tuple[int, ...]) -> Any:
    """Kernel output (M,) as shape batch, or a numpy scalar for batch ()."""
    return a.reshape(batch) if batch else a[0]


def _owned(a: FloatArray, shape: tuple[int, ...]) -> FloatArray:
    """A fresh C-contiguous copy of a, broadcast to shape."""
    if a.shape == shape:
        return a.copy()
    return np.broadcast_to(a, shape).copy()


def _vector3(value: object, where: str, non_negative: bool = False) -> FloatArray:
    arr = np.asarray(value, dtype=np.float64)
    if arr.shape == ():
        arr = np.full(3, float(arr))
    if arr.shape != (3,) or not np.all(np.isfinite(arr)) or (non_negative and np.any(arr < 0.0)):
        allowed = "a scalar or 3 finite values" + (" >= 0" if non_negative else "")
        raise ValueError(f"{where} = {value!r}: expected {allowed}")
    return arr


@dataclass(frozen=True)
class ChannelErrorConfig:
    """Error model of one channel, per axis, in the channel's unit (m, m/s, rad or rad/s).

    bias: constant offset. white_sigma: white-noise standard deviation per sample.
    gauss_markov_sigma: stationary standard deviation of the drift. gauss_markov_tau_s: its
    correlation time (s, > 0).
    """

    bias: float | tuple[float, float, float] = 0.0
    white_sigma: float | tuple[float, float, float] = 0.0
    gauss_markov_sigma: float | tuple[float, float, float] = 0.0
    gauss_markov_tau_s: float | tuple[float, float, float] = 100.0

    def arrays(self, name: str) -> dict[str, FloatArray]:
        where = f"NavigationConfig.{name}"
        out = {
            "bias": _vector3(self.bias, f"{where}.bias"),
            "white_sigma": _vector3(self.white_sigma, f"{where}.white_sigma", True),
            "gm_sigma": _vector3(self.gauss_markov_sigma, f"{where}.gauss_markov_sigma", True),
            "gm_tau": _vector3(self.gauss_markov_tau_s, f"{where}.gauss_markov_tau_s", True),
        }
        if np.any(out["gm_tau"] <= 0.0):
            raise ValueError(
                f"{where}.gauss_markov_tau_s = {self.gauss_markov_tau_s!r}: must be > 0 s"
            )
        return out

    @property
    def enabled(self) -> bool:
        return bool(
            np.any(np.asarray(self.bias) != 0.0)
            or np.any(np.asarray(self.white_sigma) != 0.0)
            or np.any(np.asarray(self.gauss_markov_sigma) != 0.0)
        )


#: navigation modes: "truth" (truth plus the error models above) and "ins_gnss" (the strapdown
#: INS and error-state EKF of acrv_gnc.nav_filter on the plant's IMU and GNSS outputs)
NAVIGATION_MODES = ("truth", "ins_gnss")
#: the largest output_smoothing_time_s accepted [s] (a lag longer than this hides the GNSS aiding)
MAX_OUTPUT_SMOOTHING_TIME_S = 100.0


@dataclass(frozen=True)
class NavigationConfig:
    """Navigation mode, error models (zero by default; truth mode), output delay (steps), seed
    (PCG64) and the filter's assumptions (ins_gnss mode)."""

    position: ChannelErrorConfig = field(default_factory=ChannelErrorConfig)
    velocity: ChannelErrorConfig = field(default_factory=ChannelErrorConfig)
    attitude: ChannelErrorConfig = field(default_factory=ChannelErrorConfig)
    angular_velocity: ChannelErrorConfig = field(default_factory=ChannelErrorConfig)
    delay_steps: int = 0
    seed: int = 0
    mode: str = "truth"
    ins_gnss: NavFilterConfig = field(default_factory=NavFilterConfig)
    #: ins_gnss mode: time constant [s] of the output's offset that takes up each GNSS
    #: correction (acrv_gnc.nav_filter.OutputSmoother); 0: the output is the filter's state
    output_smoothing_time_s: float = 0.0

    def __post_init__(self) -> None:
        if self.mode not in NAVIGATION_MODES:
            msg = f"NavigationConfig.mode = {self.mode!r}: expected one of {NAVIGATION_MODES}"
            raise ValueError(msg)
        for name in _CHANNELS:
            value = getattr(self, name)
            if not isinstance(value, ChannelErrorConfig):
                raise ValueError(
                    f"NavigationConfig.{name} must be a ChannelErrorConfig, got {type(value).__name__}"
                )
            value.arrays(name)
        if isinstance(self.delay_steps, bool) or not isinstance(self.delay_steps, int | np.integer):
            raise ValueError(f"NavigationConfig.delay_steps = {self.delay_steps!r}: must be an int")
        if self.delay_steps < 0:
            raise ValueError(f"NavigationConfig.delay_steps = {self.delay_steps}: must be >= 0")
        if not isinstance(self.seed, int | np.integer) or self.seed < 0:
            raise ValueError(f"NavigationConfig.seed = {self.seed!r}: must be an int >= 0")
        tau = self.output_smoothing_time_s
        if (
            isinstance(tau, bool)
            or not isinstance(tau, int | float | np.integer | np.floating)
            or not 0.0 <= tau <= MAX_OUTPUT_SMOOTHING_TIME_S
        ):
            raise ValueError(
                f"NavigationConfig.output_smoothing_time_s = {tau!r}: must be a number in "
                f"[0, {MAX_OUTPUT_SMOOTHING_TIME_S:g}] s (0: no smoothing)"
            )


@dataclass(frozen=True)
class NavigationOutput:
    """Everything acrv_msgs/NavState carries; leading batch shape (...).

    position_eci (m), velocity_eci (m/s, inertial), orientation (body -> ECI, x y z w),
    angular_velocity (rad/s, body axes), latitude_rad (geodetic WGS-84), longitude_rad,
    altitude_m (above WGS-84), geocentric_latitude_rad, speed_relative_m_s,
    flight_path_angle_rad, heading_rad (relative to the rotating atmosphere), valid (bool),
    time_s (time of the truth sample the solution was computed from).
    """

    position_eci: FloatArray
    velocity_eci: FloatArray
    orientation: FloatArray
    angular_velocity: FloatArray
    latitude_rad: FloatArray
    longitude_rad: FloatArray
    altitude_m: FloatArray
    geocentric_latitude_rad: FloatArray
    speed_relative_m_s: FloatArray
    flight_path_angle_rad: FloatArray
    heading_rad: FloatArray
    valid: NDArray[np.bool_]
    time_s: FloatArray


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
        batch = r.shape[:-1]
        if not (v.shape[:-1] == q.shape[:-1] == w.shape[:-1] == batch):
            batch = np.broadcast_shapes(r.shape[:-1], v.shape[:-1], q.shape[:-1], w.shape[:-1])
        t = _owned(np.asarray(time_s, dtype=np.float64), batch)
        if self._enabled:
            err = self._errors(batch, t)
            r = r + err[..., 0:3]
            v = v + err[..., 3:6]
            q = normalize(quaternion_multiply(q, quaternion_from_rotation_vector(err[..., 6:9])))
            w = w + err[..., 9:12]
        r = _owned(r, (*batch, 3))
        v = _owned(v, (*batch, 3))
        q = _owned(q, (*batch, 4))
        w = _owned(w, (*batch, 3))

        solution = navigation_solution(r, v, q, w, t)
        if self._buffer and self._buffer[0].position_eci.shape != solution.position_eci.shape:
            raise ValueError("batch shape changed between steps; call reset()")
        self._buffer.append(solution)
        released = self._buffer[0]
        if len(self._buffer) < (self._buffer.maxlen or 1):
            return replace(released, valid=np.zeros_like(released.valid))
        return released


def navigation_solution(
    position_eci: FloatArray,
    velocity_eci: FloatArray,
    orientation: FloatArray,
    angular_velocity: FloatArray,
    time_s: FloatArray,
) -> NavigationOutput:
    """The NavState fields of a navigation state (m, m/s, body -> ECI, rad/s; shapes (..., k))
    at time_s (shape (...)): the derived quantities computed from it (module docstring)."""
    r, v, q, w = position_eci, velocity_eci, orientation, angular_velocity
    batch = r.shape[:-1]
    t = _owned(np.asarray(time_s, dtype=np.float64), batch)
    m = math.prod(batch)
    lat, lon, alt, geoc, speed, gamma, psi = (np.empty(m) for _ in range(7))
    valid = np.empty(m, dtype=np.bool_)
    _derived_kernel(
        r.reshape(m, 3), v.reshape(m, 3), q.reshape(m, 4), w.reshape(m, 3), t.reshape(m),
        lat, lon, alt, geoc, speed, gamma, psi, valid,
    )  # fmt: skip
    return NavigationOutput(
        position_eci=r,
        velocity_eci=v,
        orientation=q,
        angular_velocity=w,
        latitude_rad=_batched(lat, batch),
        longitude_rad=_batched(lon, batch),
        altitude_m=_batched(alt, batch),
        geocentric_latitude_rad=_batched(geoc, batch),
        speed_relative_m_s=_batched(speed, batch),
        flight_path_angle_rad=_batched(gamma, batch),
        heading_rad=_batched(psi, batch),
        valid=_batched(valid, batch),
        time_s=t,
    )


def navigation_output_fields() -> tuple[str, ...]:
    """Names of the NavigationOutput fields (for the node's message conversion)."""
    return tuple(f.name for f in fields(NavigationOutput))


def biased_truth(truth: dict[str, Any], bias: ArrayLike) -> dict[str, Any]:
    """Truth as a navigation system with constant errors sees it (a Monte Carlo case's biases).

    bias (..., 12): position (m) and velocity (m/s) in ECI, attitude (rad, small body-axis
    rotation: q (x) exp(bias)) and body rate (rad/s). Works on (N, k) arrays and on one vehicle's
    (k,); an all-zero bias returns `truth` unchanged.
    """
    b = np.asarray(bias, dtype=np.float64)
    r = np.asarray(truth["position_eci"], dtype=float)
    b = b if r.ndim == 2 else b.reshape(-1, 12)[0]
    if not np.any(b):
        return truth
    out = dict(truth)
    out["position_eci"] = r + b[..., 0:3]
    out["velocity_eci"] = np.asarray(truth["velocity_eci"], dtype=float) + b[..., 3:6]
    out["orientation"] = normalize(
        quaternion_multiply(
            np.asarray(truth["orientation"], dtype=float),
            quaternion_from_rotation_vector(b[..., 6:9]),
        )
    )
    out["angular_velocity"] = np.asarray(truth["angular_velocity"], dtype=float) + b[..., 9:12]
    return out
