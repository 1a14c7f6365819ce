"""Reference attitude generator (paper Eq. 1-4, 40-44, 47), batch over a leading vehicle axis.

Commanded (alpha, beta, sigma) + navigation state -> E = body-from-ECI through the local, wind and
body frames (``acrv_gnc.frames``: Eq. 2/3 re-derived for Z-north ECI, Eq. 1, Eq. 4) -> q_hat by
Eq. 40-43 (Shepperd's robust form, so nothing breaks where |q4| is small) with the sign of Eq. 40
chosen continuous with the previous q_hat at every step (no jump through a 180 deg roll reversal
or when q4 crosses zero). The first sign is put on the hemisphere of a measured attitude if one is
given, else q4 >= 0.

dq_hat/dt comes from the high-pass filter H(s) = a s/(s + a), a = 100 rad/s (Eq. 47), applied to
each sign-continuous component of q_hat, and w_hat = 2 Omega(q_hat)^T dq_hat/dt (Eq. 44 with the
dot that the printed equation lost).

Discretisation of H(s) at the node rate (a T = 2 at 50 Hz, so a naive forward-Euler form would be
at its stability limit and the matched-pole-zero one badly biased):
* ``"ramp_invariant"`` (default): first-order-hold equivalent, exact for piecewise-linear input,
      y_k = p y_{k-1} + ((1 - p)/T) (x_k - x_{k-1}),  p = exp(-a T).
  Stable and non-oscillating at every rate (0 < p < 1), exact derivative of a ramp (unit DC gain
  of the derivative). Effective lag on a smooth signal L = T/2 + p T/(1 - p): 13.1 ms at 50 Hz
  (continuous H: 1/a = 10 ms). At 50 Hz the transient decays by e^-2 per step.
* ``"tustin"``: bilinear, p = (2 - a T)/(2 + a T), gain 2a/(2 + a T). At exactly a T = 2 (50 Hz)
  p = 0 and it degenerates to the backward difference (x_k - x_{k-1})/T (lag T/2 = 10 ms); for
  a T > 2 (rates below 50 Hz) its pole turns negative and the estimate rings, hence not default.
The filter starts on the first sample with x_{-1} = x_0 and zero output (no start-up spike).

Heading follower (not in the paper; ``heading_rate_limit_rad_s`` > 0). The bank of Eq. 1 is
measured about the velocity from the vertical plane through it, i.e. from the heading psi. Near
the vertical (subsonic, the trimmed capsule's L/D small, the path at -85 to -88 deg) the
horizontal velocity is a few m/s, a wind change or the lift swings psi by 200 deg in 10 s, and a
frame built from the navigated psi at a fixed bank spins about the vertical at psi_dot: up to
35 deg/s of reference roll rate, far beyond the RCS (800 N m / 8889 kg m^2 = 5 deg/s^2), where
the lift's direction in the world has not changed at all. A rotation of the frame about the local
vertical by dpsi is, about the velocity, a bank of -sin(gamma) dpsi, and across it a turn of the
velocity by cos(gamma) dpsi (which is real and stays). So the frame is built with

    sigma_ref = sigma + (-sin gamma) wrap(psi_f - psi),

psi_f a rate- and acceleration-limited follower of the navigated psi (the follower of
acrv_gnc.bank_manoeuvre, feed-forward of the navigated rate): the twist about the velocity that
the vehicle cannot fly is worked off at the follower's pace, the velocity direction of the frame
stays exact, and at gamma = 0 the frame is the paper's. At gamma = -90 deg the frame equals the
paper's built with the heading psi_f.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numba import njit
from numpy.typing import ArrayLike, NDArray

from acrv_gnc.bank_manoeuvre import follow_scalar
from acrv_gnc.frames import body_from_eci_scalar, flight_path_scalar

FloatArray = NDArray[np.float64]

__all__ = ["ReferenceConfig", "ReferenceGenerator", "ReferenceOutput"]

_DISCRETISATIONS = ("ramp_invariant", "tustin")

# Sign rule of the Shepperd quaternion in _reference_kernel.
_SIGN_Q4 = 0  # q4 >= 0 (quaternion_from_E without a previous quaternion)
_SIGN_REF = 1  # same hemisphere as ref (quaternion_from_E(E, ref))
_SIGN_Q4_THEN_REF = 2  # same_hemisphere(quaternion_from_E(E), ref)


@njit(cache=True, error_model="numpy")
def _wrap(angle: float) -> float:
    """angle (rad) into [-pi, pi)."""
    return (angle + math.pi) % (2.0 * math.pi) - math.pi


@njit(cache=True, error_model="numpy")
def _reference_kernel(  # type: ignore[no-untyped-def]
    angles, r, v, sign_mode, ref, rate_prev, pole, gain, speed, gamma, psi, E, q_out, rate_out,
    w_out, heading, heading_rate_limit, heading_acceleration_limit, dt,
):  # fmt: skip
    """Per vehicle: flight_path_state, body_from_eci_matrix (acrv_gnc.frames scalar kernels),
    Shepperd q_hat of E with the sign rule (acrv_gnc.quaternion.quaternion_from_E /
    same_hemisphere), the Eq. 47 filter update (first sample: zero) and w_hat (Eq. 44).
    With heading_rate_limit > 0 the bank is corrected by the twist of the followed heading
    (module docstring; heading (N, 3): followed heading, its rate, the last navigated heading,
    updated in place). Inputs of one row are broadcast over the batch."""
    na, nr, nv, nref = angles.shape[0], r.shape[0], v.shape[0], ref.shape[0]
    cand = np.empty(4)
    for n in range(E.shape[0]):
        k, i, j = (n if na > 1 else 0), (n if nr > 1 else 0), (n if nv > 1 else 0)
        rx, ry, rz = r[i, 0], r[i, 1], r[i, 2]
        sp, g, h = flight_path_scalar(rx, ry, rz, v[j, 0], v[j, 1], v[j, 2])
        speed[n], gamma[n], psi[n] = sp, g, h
        bank = angles[k, 2]
        if heading_rate_limit > 0.0:
            if sign_mode == _SIGN_Q4_THEN_REF:
                moved = _wrap(h - heading[n, 2])
                followed, followed_rate = follow_scalar(
                    heading[n, 0], heading[n, 1], _wrap(h - heading[n, 0]),
                    moved / dt, heading_rate_limit, heading_acceleration_limit, dt,
                )  # fmt: skip
                followed = h + _wrap(followed - h)
            else:
                followed, followed_rate = h, 0.0
            heading[n, 0], heading[n, 1], heading[n, 2] = followed, followed_rate, h
            bank += -math.sin(g) * (followed - h)
        e = E[n].reshape(9)
        body_from_eci_scalar(angles[k, 0], angles[k, 1], bank, g, h, rx, ry, rz, e)
        # Shepperd on R = E^T: R[a, b] = e[3 b + a].
        r11, r22, r33 = e[0], e[4], e[8]
        trace = r11 + r22 + r33
        choice = 0
        best = r11
        if r22 > best:
            choice, best = 1, r22
        if r33 > best:
            choice, best = 2, r33
        if trace > best:
            choice = 3
        if choice == 3:
            cand[0], cand[1], cand[2], cand[3] = e[5] - e[7], e[6] - e[2], e[1] - e[3], 1.0 + trace
        elif choice == 0:
            cand[0], cand[1], cand[2], cand[3] = (
                1.0 + 2.0 * r11 - trace,
                e[3] + e[1],
                e[6] + e[2],
                e[5] - e[7],
            )
        elif choice == 1:
            cand[0], cand[1], cand[2], cand[3] = (
                e[3] + e[1],
                1.0 + 2.0 * r22 - trace,
                e[7] + e[5],
                e[6] - e[2],
            )
        else:
            cand[0], cand[1], cand[2], cand[3] = (
                e[6] + e[2],
                e[7] + e[5],
                1.0 + 2.0 * r33 - trace,
                e[1] - e[3],
            )
        norm = math.sqrt(
            cand[0] * cand[0] + cand[1] * cand[1] + cand[2] * cand[2] + cand[3] * cand[3]
        )
        if norm == 0.0:
            raise ValueError("cannot normalise a zero-norm quaternion/vector")
        q0, q1, q2, q3 = cand[0] / norm, cand[1] / norm, cand[2] / norm, cand[3] / norm
        if sign_mode != _SIGN_REF and q3 < 0.0:
            q0, q1, q2, q3 = -q0, -q1, -q2, -q3
        m = n if nref > 1 else 0
        if sign_mode != _SIGN_Q4:
            dot = q0 * ref[m, 0] + q1 * ref[m, 1] + q2 * ref[m, 2] + q3 * ref[m, 3]
            if dot < 0.0:
                q0, q1, q2, q3 = -q0, -q1, -q2, -q3
        q_out[n, 0], q_out[n, 1], q_out[n, 2], q_out[n, 3] = q0, q1, q2, q3
        if sign_mode == _SIGN_Q4_THEN_REF:
            p0 = pole * rate_prev[m, 0] + gain * (q0 - ref[m, 0])
            p1 = pole * rate_prev[m, 1] + gain * (q1 - ref[m, 1])
            p2 = pole * rate_prev[m, 2] + gain * (q2 - ref[m, 2])
            p3 = pole * rate_prev[m, 3] + gain * (q3 - ref[m, 3])
        else:
            p0 = p1 = p2 = p3 = 0.0
        rate_out[n, 0], rate_out[n, 1], rate_out[n, 2], rate_out[n, 3] = p0, p1, p2, p3
        # w_hat = 2 Omega^T(q_hat) rate = 2 (q4 p_v - p4 q_v - q_v x p_v).
        w_out[n, 0] = 2.0 * (q3 * p0 - p3 * q0 - (q1 * p2 - q2 * p1))
        w_out[n, 1] = 2.0 * (q3 * p1 - p3 * q1 - (q2 * p0 - q0 * p2))
        w_out[n, 2] = 2.0 * (q3 * p2 - p3 * q2 - (q0 * p1 - q1 * p0))


def _rows(a: FloatArray, batch: tuple[int, ...], width: int) -> FloatArray:
    """(..., width) as C-contiguous kernel rows: one (broadcast in the kernel) or one per vehicle."""
    own = a.shape[:-1]
    if own != batch and math.prod(own) != 1:
        a = np.broadcast_to(a, (*batch, width))
    return np.ascontiguousarray(a.reshape(-1, width))


@dataclass(frozen=True)
class ReferenceConfig:
    """high_pass_corner_rad_s: a of H(s) = a s/(s + a) (Eq. 47), rad/s. rate_hz: node rate (Hz).
    discretisation: "ramp_invariant" (default) or "tustin" (see module docstring).
    trim_offset_time_constant_s, trim_offset_activation_speed_m_s: the onboard flow-direction
    offset of the trimmed capsule added to the commanded alpha and beta (acrv_gnc.trim_offset;
    low-pass time constant in s and the relative speed in m/s below which it runs; 0 = off).
    heading_rate_limit_rad_s, heading_acceleration_limit_rad_s2: the heading follower of the
    module docstring (rad/s, rad/s^2; both > 0, or both 0 = the paper's frame)."""

    high_pass_corner_rad_s: float = 100.0
    rate_hz: float = 50.0
    discretisation: str = "ramp_invariant"
    trim_offset_time_constant_s: float = 0.0
    trim_offset_activation_speed_m_s: float = 0.0
    heading_rate_limit_rad_s: float = 0.0
    heading_acceleration_limit_rad_s2: float = 0.0

    def __post_init__(self) -> None:
        for key in (
            "trim_offset_time_constant_s",
            "trim_offset_activation_speed_m_s",
            "heading_rate_limit_rad_s",
            "heading_acceleration_limit_rad_s2",
        ):
            value = getattr(self, key)
            if not np.isfinite(value) or value < 0.0:
                raise ValueError(f"ReferenceConfig.{key} = {value!r}: must be finite and >= 0")
        for key in ("high_pass_corner_rad_s", "rate_hz"):
            value = getattr(self, key)
            if not np.isfinite(value) or value <= 0.0:
                raise ValueError(f"ReferenceConfig.{key} = {value!r}: must be finite and > 0")
        if (self.heading_rate_limit_rad_s > 0.0) != (self.heading_acceleration_limit_rad_s2 > 0.0):
            raise ValueError(
                "ReferenceConfig.heading_rate_limit_rad_s and heading_acceleration_limit_rad_s2 = "
                f"{self.heading_rate_limit_rad_s!r}, {self.heading_acceleration_limit_rad_s2!r}: "
                "both > 0 (the heading follower) or both 0 (the paper's frame)"
            )
        if self.discretisation not in _DISCRETISATIONS:
            raise ValueError(
                f"ReferenceConfig.discretisation = {self.discretisation!r}: "
                f"allowed values are {_DISCRETISATIONS}"
            )

    @property
    def dt(self) -> float:
        return 1.0 / self.rate_hz

    def filter_coefficients(self) -> tuple[float, float]:
        """(pole p, gain g) of y_k = p y_{k-1} + g (x_k - x_{k-1})."""
        aT = self.high_pass_corner_rad_s * self.dt
        if self.discretisation == "ramp_invariant":
            pole = float(np.exp(-aT))
            return pole, (1.0 - pole) / self.dt
        return (2.0 - aT) / (2.0 + aT), 2.0 * self.high_pass_corner_rad_s / (2.0 + aT)

    @property
    def effective_lag_s(self) -> float:
        """Steady lag of the derivative estimate on a constant-acceleration signal (s).

        Both forms have gain (1 - p)/T, so L = T/2 + p T/(1 - p) for either."""
        pole, _ = self.filter_coefficients()
        return self.dt / 2.0 + pole * self.dt / (1.0 - pole)


@dataclass(frozen=True)
class ReferenceOutput:
    """orientation: q_hat (..., 4), body -> ECI, sign-continuous.
    angular_velocity: w_hat (..., 3), rad/s, body axes (Eq. 44).
    orientation_rate: filtered dq_hat/dt (..., 4), 1/s.
    body_from_eci: E (..., 3, 3), the matrix of Eq. 40-43.
    speed_relative_m_s, flight_path_angle_rad, heading_rad: navigation-derived (...), used in E."""

    orientation: FloatArray
    angular_velocity: FloatArray
    orientation_rate: FloatArray
    body_from_eci: FloatArray
    speed_relative_m_s: FloatArray
    flight_path_angle_rad: FloatArray
    heading_rad: FloatArray


class ReferenceGenerator:
    """Eq. 40-44 reference generator with the Eq. 47 high-pass rate estimate."""

    def __init__(self, config: ReferenceConfig | None = None) -> None:
        self.config = config if config is not None else ReferenceConfig()
        self._pole, self._gain = self.config.filter_coefficients()
        self._previous_q: FloatArray | None = None
        self._rate: FloatArray | None = None
        self._heading = np.zeros((1, 3))

    def reset(self) -> None:
        """Forget the sign history and the filter state (next step is a first sample)."""
        self._previous_q = None
        self._rate = None

    def step(
        self,
        angle_of_attack_rad: ArrayLike,
        sideslip_rad: ArrayLike,
        bank_angle_rad: ArrayLike,
        position_eci: ArrayLike,
        velocity_eci: ArrayLike,
        time_s: ArrayLike,
        measured_orientation: ArrayLike | None = None,
    ) -> ReferenceOutput:
        """One node tick. Angles (rad), position (m), inertial velocity (m/s) in ECI, time (s).

        measured_orientation (..., 4): used only on the first sample, to put q_hat on the same
        hemisphere as the vehicle's attitude.
        """
        del time_s  # the local frame of Eq. 2/3 depends on the ECI position only
        a = np.asarray(angle_of_attack_rad, dtype=np.float64)
        b = np.asarray(sideslip_rad, dtype=np.float64)
        c = np.asarray(bank_angle_rad, dtype=np.float64)
        r = np.asarray(position_eci, dtype=np.float64)
        v = np.asarray(velocity_eci, dtype=np.float64)
        shapes = [a.shape, b.shape, c.shape, r.shape[:-1], v.shape[:-1]]
        first = self._previous_q is None
        if first:
            if measured_orientation is None:
                mode, ref = _SIGN_Q4, np.zeros((1, 4))
            else:
                mode, ref = _SIGN_REF, np.asarray(measured_orientation, dtype=np.float64)
                shapes.append(ref.shape[:-1])
            rate_prev = np.zeros((1, 4))
        else:
            assert self._previous_q is not None and self._rate is not None
            mode, ref, rate_prev = _SIGN_Q4_THEN_REF, self._previous_q, self._rate
            shapes.append(ref.shape[:-1])
        batch = shapes[0]
        if any(shape != batch for shape in shapes[1:]):
            batch = np.broadcast_shapes(*shapes)
        if not first and self._previous_q is not None and self._previous_q.shape[:-1] != batch:
            raise ValueError(
                f"batch shape changed from {self._previous_q.shape[:-1]} to {batch}; call reset()"
            )
        if a.shape == b.shape == c.shape:
            angles = np.stack([a, b, c], axis=-1) if a.ndim else np.array([a, b, c])
        else:
            angles = np.stack(np.broadcast_arrays(a, b, c), axis=-1)
        m = math.prod(batch)
        speed, gamma, psi = np.empty(m), np.empty(m), np.empty(m)
        E = np.empty((m, 3, 3))
        q_hat, rate, w_hat = np.empty((m, 4)), np.empty((m, 4)), np.empty((m, 3))
        if self._heading.shape[0] != m:
            self._heading = np.zeros((m, 3))
        config = self.config
        _reference_kernel(
            _rows(angles, batch, 3), _rows(r, batch, 3), _rows(v, batch, 3), mode,
            _rows(ref, batch, 4), _rows(rate_prev, batch, 4), self._pole, self._gain,
            speed, gamma, psi, E, q_hat, rate, w_hat, self._heading,
            config.heading_rate_limit_rad_s, config.heading_acceleration_limit_rad_s2, config.dt,
        )  # fmt: skip
        q_hat = q_hat.reshape((*batch, 4))
        self._previous_q = q_hat
        self._rate = rate.reshape((*batch, 4))
        w_hat = w_hat.reshape((*batch, 3))
        E = E.reshape((*batch, 3, 3))
        if batch:
            speed, gamma, psi = speed.reshape(batch), gamma.reshape(batch), psi.reshape(batch)
        else:
            speed, gamma, psi = speed[0], gamma[0], psi[0]
        return ReferenceOutput(
            orientation=q_hat,
            angular_velocity=w_hat,
            orientation_rate=self._rate,
            body_from_eci=E,
            speed_relative_m_s=speed,
            flight_path_angle_rad=gamma,
            heading_rad=psi,
        )
