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

from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike, NDArray

from support.oracle.quaternion import (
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

# Paper Eq. 45, kg m^2.
NOMINAL_INERTIA_DIAG_KG_M2 = (8889.0, 12015.0, 12015.0)


def nominal_inertia_matrix() -> FloatArray:
    """J0 of paper Eq. 45 (kg m^2): Jxx = 8889, Jyy = Jzz = 12015, products of inertia 0."""
    return np.diag(NOMINAL_INERTIA_DIAG_KG_M2)


def _matrix3(value: ArrayLike, key: str) -> FloatArray:
    arr = np.asarray(value, dtype=np.float64)
    if arr.shape == (3,):
        arr = np.diag(arr)
    if arr.shape != (3, 3) or not np.all(np.isfinite(arr)):
        raise ValueError(
            f"AttitudeControlConfig.{key}: expected 3 diagonal entries or a finite 3x3 matrix, "
            f"got shape {np.shape(value)}"
        )
    return arr


def _diagonal(value: ArrayLike, key: str, n: int) -> FloatArray:
    arr = np.asarray(value, dtype=np.float64)
    if arr.shape == ():
        arr = np.full(n, float(arr))
    if arr.shape != (n,) or not np.all(np.isfinite(arr)):
        raise ValueError(
            f"AttitudeControlConfig.{key}: expected a scalar or {n} finite diagonal entries of C "
            f"(C is diagonal, Eq. 49-50), got shape {np.shape(value)}"
        )
    return arr


@dataclass(frozen=True)
class AttitudeControlConfig:
    """Parameters of Theorem 2; defaults = the paper (Eq. 45, 48-50, eps = 0.001).

    h1_prime: H1' (3 diagonal entries or 3x3), rad^-1 scaling of the quaternion error, Eq. 48.
    h2: H2 (3 diagonal entries or 3x3), s per rad/s, Eq. 48.
    c_quaternion: diagonal of C_q (4 entries or scalar), 1/s, Eq. 50.
    c_angular_velocity: diagonal of C_w (3 entries or scalar), 1/s, Eq. 50.
    epsilon: singular-perturbation parameter eps (> 0); 0.005 is used with the modulator.
    u0: initial torque u0 (N m), Eq. 38.
    inertia_kg_m2: nominal J0 (3x3 or 3 diagonal entries), used for u* and the Theorem 2 check.
    torque_limit_n_m: optional per-axis saturation |u_i| <= limit_i (N m); None = no saturation.
    rate_hz: nominal step rate (Hz), informational (the law is evaluated at the given time_s).
    """

    h1_prime: tuple[float, ...] | FloatArray = (10.0, 10.0, 10.0)
    h2: tuple[float, ...] | FloatArray = (100.0, 50.0, 50.0)
    c_quaternion: float | tuple[float, ...] = -0.1
    c_angular_velocity: float | tuple[float, ...] = -0.1
    epsilon: float = 0.001
    u0: tuple[float, float, float] = (0.0, 0.0, 0.0)
    inertia_kg_m2: tuple[float, ...] | FloatArray = NOMINAL_INERTIA_DIAG_KG_M2
    torque_limit_n_m: tuple[float, float, float] | None = None
    rate_hz: float = 50.0
    # Derived matrices (filled in __post_init__).
    H1p: FloatArray = field(init=False, repr=False, compare=False)
    H2: FloatArray = field(init=False, repr=False, compare=False)
    Cq: FloatArray = field(init=False, repr=False, compare=False)
    Cw: FloatArray = field(init=False, repr=False, compare=False)
    J0: FloatArray = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        set_ = object.__setattr__
        set_(self, "H1p", _matrix3(self.h1_prime, "h1_prime"))
        set_(self, "H2", _matrix3(self.h2, "h2"))
        set_(self, "Cq", _diagonal(self.c_quaternion, "c_quaternion", 4))
        set_(self, "Cw", _diagonal(self.c_angular_velocity, "c_angular_velocity", 3))
        set_(self, "J0", _matrix3(self.inertia_kg_m2, "inertia_kg_m2"))
        if not np.isfinite(self.epsilon) or self.epsilon <= 0.0:
            raise ValueError(f"AttitudeControlConfig.epsilon = {self.epsilon!r}: must be > 0")
        if abs(np.linalg.det(self.H2)) < 1e-12:
            raise ValueError("AttitudeControlConfig.h2: H2 must be full rank (Eq. 31)")
        if np.any(self.Cq >= 0.0) or np.any(self.Cw >= 0.0):
            raise ValueError(
                "AttitudeControlConfig.c_quaternion/c_angular_velocity: C must be a stability "
                f"matrix (all entries < 0), got C_q = {self.Cq}, C_w = {self.Cw}"
            )
        if np.asarray(self.u0).shape != (3,):
            raise ValueError(f"AttitudeControlConfig.u0: expected 3 values (N m), got {self.u0!r}")
        if self.torque_limit_n_m is not None:
            lim = np.asarray(self.torque_limit_n_m, dtype=np.float64)
            if lim.shape != (3,) or np.any(~(lim > 0.0)):
                raise ValueError(
                    "AttitudeControlConfig.torque_limit_n_m: expected None or 3 values > 0 (N m), "
                    f"got {self.torque_limit_n_m!r}"
                )
        if not np.isfinite(self.rate_hz) or self.rate_hz <= 0.0:
            raise ValueError(f"AttitudeControlConfig.rate_hz = {self.rate_hz!r}: must be > 0")


@dataclass(frozen=True)
class Theorem2Check:
    """Start-up report on the hypotheses of Theorem 2 (Eq. 35, 36).

    margin_35 = Re lambda_min(H2 J^-1) (> 0 required).
    ratio_eigenvalues = eigenvalues of H2^-1 H1' (symmetric positive definite required).
    margin_36 = -lambda_min(H2^-1 H1') - Re lambda_max(C) (> 0 required by the strict inequality).
    strict: every hypothesis holds strictly. equality_36: (36) holds only with equality
    (|margin_36| <= tolerance), which is the case for the paper's gains (-0.1 vs -0.1).
    """

    gamma_eigenvalues: NDArray[np.complex128]
    margin_35: float
    ratio_symmetric: bool
    ratio_eigenvalues: FloatArray
    margin_36: float
    condition_35: bool
    condition_ratio_spd: bool
    condition_36_strict: bool
    equality_36: bool
    strict: bool
    messages: tuple[str, ...]

    @property
    def holds_up_to_equality(self) -> bool:
        """All hypotheses hold, allowing equality in (36)."""
        return (
            self.condition_35
            and self.condition_ratio_spd
            and (self.condition_36_strict or self.equality_36)
        )


def check_theorem2_conditions(
    config: AttitudeControlConfig, inertia_kg_m2: ArrayLike | None = None, tolerance: float = 1e-12
) -> Theorem2Check:
    """Evaluate the hypotheses of Theorem 2 for ``config`` (J = J0 unless ``inertia_kg_m2``).

    Never raises for a violated hypothesis: the result says which held, by how much, and why.
    """
    J = config.J0 if inertia_kg_m2 is None else _matrix3(inertia_kg_m2, "inertia_kg_m2")
    gamma = config.H2 @ np.linalg.inv(J)
    gamma_eig = np.linalg.eigvals(gamma).astype(np.complex128)
    margin_35 = float(np.min(gamma_eig.real))
    ratio = np.linalg.solve(config.H2, config.H1p)
    symmetric = bool(np.allclose(ratio, ratio.T, atol=tolerance * max(1.0, np.abs(ratio).max())))
    ratio_eig = np.linalg.eigvalsh(0.5 * (ratio + ratio.T)).astype(np.float64)
    spd = symmetric and bool(np.min(ratio_eig) > 0.0)
    c_max = float(max(config.Cq.max(), config.Cw.max()))
    margin_36 = float(-np.min(ratio_eig) - c_max)
    cond35 = margin_35 > 0.0
    cond36 = margin_36 > tolerance
    equality = abs(margin_36) <= tolerance
    messages = [
        f"(35) Re lambda_min(H2 J^-1) = {margin_35:.6g} 1/(kg m^2) -> "
        + ("holds" if cond35 else "VIOLATED"),
        "H2^-1 H1' symmetric positive definite: "
        + ("yes" if spd else "NO")
        + f" (eigenvalues {np.array2string(ratio_eig, precision=6)})",
        f"(36) Re lambda_max(C) = {c_max:.6g} vs "
        f"-lambda_min(H2^-1 H1') = {-np.min(ratio_eig):.6g}: "
        + (
            "holds strictly"
            if cond36
            else (
                "holds only WITH EQUALITY (margin 0), the strict inequality of Theorem 2 is not met"
                if equality
                else f"VIOLATED by {-margin_36:.6g} 1/s"
            )
        ),
    ]
    return Theorem2Check(
        gamma_eigenvalues=gamma_eig,
        margin_35=margin_35,
        ratio_symmetric=symmetric,
        ratio_eigenvalues=ratio_eig,
        margin_36=margin_36,
        condition_35=cond35,
        condition_ratio_spd=spd,
        condition_36_strict=cond36,
        equality_36=equality,
        strict=cond35 and spd and cond36,
        messages=tuple(messages),
    )


@dataclass(frozen=True)
class AttitudeControlOutput:
    """One controller step; leading batch shape (...) as the inputs.

    torque: commanded (optionally saturated) thrust torque u, body axes (N m), (..., 3).
    torque_unsaturated: u before saturation (N m), (..., 3).
    saturated: per-axis saturation flag, bool (..., 3).
    sliding_surface: s(x, t) of Eq. 26 (units of H2 x rad/s), (..., 3).
    quaternion_error: q_hat - q with q on the q_hat hemisphere, (..., 4).
    angular_velocity_error: w_hat - w (rad/s), (..., 3).
    equivalent_torque: u* solving ds/dt = 0 (Eq. 21 for this s; uses J0, the given M_a estimate,
        dq_hat/dt and dw_hat/dt), (N m), (..., 3).
    equivalent_torque_eq39: the paper's closed form Eq. 39 (reduced system with the quaternion term
        of s neglected; signs of the f-terms and the dot on w_hat restored), (N m), (..., 3).
    elapsed_s: t - t0 (s), (...).
    """

    torque: FloatArray
    torque_unsaturated: FloatArray
    saturated: NDArray[np.bool_]
    sliding_surface: FloatArray
    quaternion_error: FloatArray
    angular_velocity_error: FloatArray
    equivalent_torque: FloatArray
    equivalent_torque_eq39: FloatArray
    elapsed_s: FloatArray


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
