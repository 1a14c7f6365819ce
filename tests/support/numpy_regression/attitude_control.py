"""Sliding-manifold attitude controller of Theorem 2 (paper Eq. 26-39, 48-50).

Sliding surface (Eq. 26, 31, 33, 34), x = (q, w), x_hat = (q_hat, w_hat):
    s(x, t) = [H1' Omega^T(q)   H2] (x_hat - x - e^{Ct} (x_hat0 - x0))
Control (Eq. 38). Because s(x0, 0) = 0, integrating eps du/dt = ds/dt (Eq. 18/30) gives exactly
    u(t) = u0 + s(x(t), t) / eps
so the law is algebraic: no integrator state, only the latched x0, x_hat0 and start time t0.

Quaternion sign (q and -q are the same attitude): the measured q is replaced at every step by the
sign that puts it on the same hemisphere as q_hat (q . q_hat >= 0), before both the latching of x0
and the evaluation of s. Then q_hat - q is the short-way error, Omega^T(q)(q_hat - q) =
Omega^T(q) q_hat (A2, A13) is the attitude error vector with the sign the proof assumes, and the law
can only be discontinuous at a 180 deg attitude error. The reference generator keeps q_hat itself
continuous in time. Input quaternions are normalised (the paper's printed Eq. 51 values are not
exactly unit).

C is taken diagonal (as in Eq. 49-50), so e^{Ct} is an element-wise exponential (no per-step expm).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from support.numpy_regression.quaternion import (
    cross,
    normalize,
    omega_transpose_times,
    quaternion_derivative,
    same_hemisphere,
)

FloatArray = NDArray[np.float64]

__all__ = [
    "AttitudeControlConfig",
    "AttitudeControlOutput",
    "SlidingManifoldController",
    "Theorem2Check",
    "check_theorem2_conditions",
    "nominal_inertia_matrix",
]

# The configuration, the Theorem 2 check and the output record were not rewritten for speed:
# the regression copy shares them with the product; only the control law below is the old numpy code.
from acrv_gnc.attitude_control import (  # noqa: E402
    AttitudeControlConfig,
    AttitudeControlOutput,
    Theorem2Check,
    check_theorem2_conditions,
    nominal_inertia_matrix,
)


class SlidingManifoldController:
    """Theorem 2 attitude law u = u0 + s(x, t)/eps (Eq. 38), batch over a leading vehicle axis.

    State: x0 = (q0, w0), x_hat0 = (q_hat0, w_hat0) and t0, latched on the first ``step`` (or the
    first step after ``reset``) per vehicle.
    """

    def __init__(self, config: AttitudeControlConfig | None = None) -> None:
        self.config = config if config is not None else AttitudeControlConfig()
        c = self.config
        self.theorem2 = check_theorem2_conditions(c)
        self._H2_inv = np.linalg.inv(c.H2)
        self._u0 = np.asarray(c.u0, dtype=np.float64)
        self._limit = (
            None if c.torque_limit_n_m is None else np.asarray(c.torque_limit_n_m, dtype=np.float64)
        )
        self._x_mismatch0: FloatArray | None = None  # (..., 7): x_hat0 - x0
        self._t0: FloatArray | None = None
        self._pending: NDArray[np.bool_] | None = None

    def reset(self, mask: ArrayLike | None = None) -> None:
        """Re-latch x0, x_hat0 and t0 at the next step: all vehicles, or those where ``mask``."""
        if mask is None or self._x_mismatch0 is None:
            self._x_mismatch0 = None
            self._t0 = None
            self._pending = None
            return
        assert self._pending is not None
        self._pending = self._pending | np.broadcast_to(
            np.asarray(mask, dtype=bool), self._pending.shape
        )

    def step(
        self,
        time_s: ArrayLike,
        orientation: ArrayLike,
        angular_velocity: ArrayLike,
        reference_orientation: ArrayLike,
        reference_angular_velocity: ArrayLike,
        reference_orientation_rate: ArrayLike | None = None,
        reference_angular_acceleration: ArrayLike | None = None,
        aerodynamic_torque_estimate: ArrayLike | None = None,
    ) -> AttitudeControlOutput:
        """Evaluate Eq. 38 at ``time_s`` (s).

        orientation q, reference_orientation q_hat: (..., 4) body->inertial (x, y, z, w).
        angular_velocity w, reference_angular_velocity w_hat: body rates in body axes (rad/s).
        reference_orientation_rate dq_hat/dt (1/s): only for u*; default 1/2 Omega(q_hat) w_hat.
        reference_angular_acceleration dw_hat/dt (rad/s^2): used only for u*; default 0.
        aerodynamic_torque_estimate M_a (N m): used only for u*; default 0.
        """
        c = self.config
        q_hat = normalize(np.asarray(reference_orientation, dtype=np.float64))
        q = same_hemisphere(normalize(np.asarray(orientation, dtype=np.float64)), q_hat)
        w = np.asarray(angular_velocity, dtype=np.float64)
        w_hat = np.asarray(reference_angular_velocity, dtype=np.float64)
        batch = np.broadcast_shapes(q.shape[:-1], q_hat.shape[:-1], w.shape[:-1], w_hat.shape[:-1])
        t = np.broadcast_to(np.asarray(time_s, dtype=np.float64), batch)
        mismatch = np.concatenate(
            [np.broadcast_to(q_hat - q, (*batch, 4)), np.broadcast_to(w_hat - w, (*batch, 3))],
            axis=-1,
        )

        if self._x_mismatch0 is None or self._t0 is None or self._pending is None:
            self._x_mismatch0 = mismatch.copy()
            self._t0 = t.copy()
            self._pending = np.zeros(batch, dtype=bool)
        elif self._pending.any():
            self._x_mismatch0 = np.where(self._pending[..., None], mismatch, self._x_mismatch0)
            self._t0 = np.where(self._pending, t, self._t0)
            self._pending = np.zeros(batch, dtype=bool)
        if self._x_mismatch0.shape[:-1] != batch:
            raise ValueError(
                f"batch shape changed from {self._x_mismatch0.shape[:-1]} to {batch}; call reset()"
            )

        elapsed = t - self._t0
        decay_q = np.exp(c.Cq * elapsed[..., None])
        decay_w = np.exp(c.Cw * elapsed[..., None])
        f_q = decay_q * self._x_mismatch0[..., :4]  # Eq. 34, quaternion part
        f_w = decay_w * self._x_mismatch0[..., 4:]
        e_q = mismatch[..., :4]
        e_w = mismatch[..., 4:]
        quat_term = omega_transpose_times(q, e_q - f_q)
        s = quat_term @ c.H1p.T + (e_w - f_w) @ c.H2.T  # Eq. 26, 31, 33
        u_raw = self._u0 + s / c.epsilon  # Eq. 38
        if self._limit is None:
            u = u_raw
            saturated = np.zeros(u.shape, dtype=bool)
        else:
            u = np.clip(u_raw, -self._limit, self._limit)
            saturated = np.abs(u_raw) > self._limit

        # Equivalent control (Eq. 21) for this s, with the controller's nominal J0:
        # H2 J^-1 (u* + M_a - w x J w) = H1'[Omega^T(dq/dt)(e_q - f_q)
        #        + Omega^T(q)(dq_hat/dt - C_q f_q) - w/2] + H2 (dw_hat/dt - C_w f_w)
        q_hat_dot = (
            quaternion_derivative(q_hat, w_hat)
            if reference_orientation_rate is None
            else np.asarray(reference_orientation_rate, dtype=np.float64)
        )
        w_hat_dot = (
            np.zeros(3)
            if reference_angular_acceleration is None
            else np.asarray(reference_angular_acceleration, dtype=np.float64)
        )
        m_a = (
            np.zeros(3)
            if aerodynamic_torque_estimate is None
            else np.asarray(aerodynamic_torque_estimate, dtype=np.float64)
        )
        q_dot = quaternion_derivative(q, w)
        bracket = (
            omega_transpose_times(q_dot, e_q - f_q)
            + omega_transpose_times(q, q_hat_dot - c.Cq * f_q)
            - 0.5 * w
        )
        rhs = bracket @ c.H1p.T + (w_hat_dot - c.Cw * f_w) @ c.H2.T
        w_dot_star = rhs @ self._H2_inv.T
        gyro = cross(w, w @ c.J0.T)
        u_star = w_dot_star @ c.J0.T + gyro - m_a

        # Eq. 39 (reduced system, quaternion term dropped): w = w_hat - f_w on the manifold.
        w_red = w_hat - f_w
        u_star39 = (w_hat_dot - c.Cw * f_w) @ c.J0.T + cross(w_red, w_red @ c.J0.T) - m_a

        return AttitudeControlOutput(
            torque=u,
            torque_unsaturated=u_raw,
            saturated=saturated,
            sliding_surface=s,
            quaternion_error=e_q,
            angular_velocity_error=e_w,
            equivalent_torque=u_star,
            equivalent_torque_eq39=u_star39,
            elapsed_s=elapsed,
        )
