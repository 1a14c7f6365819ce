"""Sliding-manifold attitude controller of Theorem 2 (paper Eq. 26-39, 48-50).

With ``reference_feedforward`` (default) the torque that flies the reference itself,
J0 dw_hat/dt + w_hat x J0 w_hat, is added to Eq. 38; without it the law is the paper's.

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

import math
from dataclasses import dataclass, field

import numpy as np
from numba import njit
from numpy.typing import ArrayLike, NDArray

FloatArray = NDArray[np.float64]

__all__ = [
    "AttitudeControlConfig",
    "AttitudeControlOutput",
    "SlidingManifoldController",
    "Theorem2Check",
    "check_theorem2_conditions",
    "nominal_inertia_matrix",
]

# --- Compiled per-vehicle law ----------------------------------------------------------------


# Packed configuration (cfg) and output blocks (out) of _controller_kernel.
_CFG_H1P, _CFG_H2, _CFG_H2INV, _CFG_J0 = 0, 9, 18, 27
_CFG_CQ, _CFG_CW, _CFG_U0, _CFG_EPS, _CFG_HAS_LIMIT, _CFG_LIMIT = 36, 40, 43, 46, 47, 48
_CFG_FEEDFORWARD = 51
_CFG_SIZE = 52
_OUT_U_RAW, _OUT_U, _OUT_S, _OUT_EQ, _OUT_EW, _OUT_USTAR, _OUT_U39, _OUT_ELAPSED = (
    0, 3, 6, 9, 13, 16, 19, 22,
)  # fmt: skip
_OUT_SIZE = 23


@njit(cache=True, error_model="numpy")
def _mv(m, x0, y0, z0):  # type: ignore[no-untyped-def]
    """m @ (x0, y0, z0) for a 3x3 array m."""
    return (
        m[0, 0] * x0 + m[0, 1] * y0 + m[0, 2] * z0,
        m[1, 0] * x0 + m[1, 1] * y0 + m[1, 2] * z0,
        m[2, 0] * x0 + m[2, 1] * y0 + m[2, 2] * z0,
    )


@njit(cache=True, error_model="numpy")
def _omega_t(q0, q1, q2, q3, p0, p1, p2, p3):  # type: ignore[no-untyped-def]
    """Omega^T(q) p = q4 p_v - p4 q_v - q_v x p_v (acrv_gnc.quaternion.omega_transpose_times)."""
    return (
        q3 * p0 - p3 * q0 - (q1 * p2 - q2 * p1),
        q3 * p1 - p3 * q1 - (q2 * p0 - q0 * p2),
        q3 * p2 - p3 * q2 - (q0 * p1 - q1 * p0),
    )


@njit(cache=True, error_model="numpy")
def _half_omega(q0, q1, q2, q3, w0, w1, w2):  # type: ignore[no-untyped-def]
    """dq/dt = 1/2 Omega(q) w = 1/2 (q4 w + q_v x w, -q_v . w) (quaternion_derivative)."""
    return (
        0.5 * (q3 * w0 + (q1 * w2 - q2 * w1)),
        0.5 * (q3 * w1 + (q2 * w0 - q0 * w2)),
        0.5 * (q3 * w2 + (q0 * w1 - q1 * w0)),
        0.5 * -(q0 * w0 + q1 * w1 + q2 * w2),
    )


@njit(cache=True, error_model="numpy")
def _unit4(a, i):  # type: ignore[no-untyped-def]
    """Row i of a (..., 4) normalised (acrv_gnc.quaternion.normalize); raises on zero norm."""
    x0, x1, x2, x3 = a[i, 0], a[i, 1], a[i, 2], a[i, 3]
    norm = math.sqrt(x0 * x0 + x1 * x1 + x2 * x2 + x3 * x3)
    if norm == 0.0:
        raise ValueError("cannot normalise a zero-norm quaternion/vector")
    return x0 / norm, x1 / norm, x2 / norm, x3 / norm


@njit(cache=True, error_model="numpy")
def _controller_kernel(  # type: ignore[no-untyped-def]
    t, q_in, w_in, qh_in, wh_in, qhd_in, whd_in, ma_in, latch, x0, t0, cfg, out, sat_o
):  # fmt: skip
    """Eq. 26-39 for every vehicle; rows of length-1 inputs are broadcast, qhd_in with no rows
    means dq_hat/dt = 1/2 Omega(q_hat) w_hat. Latches x0, t0 in place where latch. cfg: the
    _CFG_* layout; out: flat field-major buffer of the _OUT_* blocks (M rows each)."""
    nt, nq, nw, nqh, nwh = t.shape[0], q_in.shape[0], w_in.shape[0], qh_in.shape[0], wh_in.shape[0]
    nqd, nwd, nma, nl = qhd_in.shape[0], whd_in.shape[0], ma_in.shape[0], latch.shape[0]
    m = x0.shape[0]
    H1p = cfg[_CFG_H1P : _CFG_H1P + 9].reshape(3, 3)
    H2 = cfg[_CFG_H2 : _CFG_H2 + 9].reshape(3, 3)
    H2inv = cfg[_CFG_H2INV : _CFG_H2INV + 9].reshape(3, 3)
    J0 = cfg[_CFG_J0 : _CFG_J0 + 9].reshape(3, 3)
    Cq = cfg[_CFG_CQ : _CFG_CQ + 4]
    Cw = cfg[_CFG_CW : _CFG_CW + 3]
    u0 = cfg[_CFG_U0 : _CFG_U0 + 3]
    eps = cfg[_CFG_EPS]
    has_limit = cfg[_CFG_HAS_LIMIT] > 0.5
    limit = cfg[_CFG_LIMIT : _CFG_LIMIT + 3]
    feedforward = cfg[_CFG_FEEDFORWARD] > 0.5
    u_raw_o = out[_OUT_U_RAW * m : (_OUT_U_RAW + 3) * m].reshape(m, 3)
    u_o = out[_OUT_U * m : (_OUT_U + 3) * m].reshape(m, 3)
    s_o = out[_OUT_S * m : (_OUT_S + 3) * m].reshape(m, 3)
    eq_o = out[_OUT_EQ * m : (_OUT_EQ + 4) * m].reshape(m, 4)
    ew_o = out[_OUT_EW * m : (_OUT_EW + 3) * m].reshape(m, 3)
    ustar_o = out[_OUT_USTAR * m : (_OUT_USTAR + 3) * m].reshape(m, 3)
    u39_o = out[_OUT_U39 * m : (_OUT_U39 + 3) * m].reshape(m, 3)
    elapsed_o = out[_OUT_ELAPSED * m : (_OUT_ELAPSED + 1) * m]
    for n in range(x0.shape[0]):
        # Normalise every quaternion first (the numpy form raises before computing anything).
        _unit4(q_in, n if nq > 1 else 0)
        _unit4(qh_in, n if nqh > 1 else 0)
    for n in range(x0.shape[0]):
        h0, h1, h2, h3 = _unit4(qh_in, n if nqh > 1 else 0)
        a0, a1, a2, a3 = _unit4(q_in, n if nq > 1 else 0)
        if a0 * h0 + a1 * h1 + a2 * h2 + a3 * h3 < 0.0:
            a0, a1, a2, a3 = -a0, -a1, -a2, -a3
        i = n if nw > 1 else 0
        w0, w1, w2 = w_in[i, 0], w_in[i, 1], w_in[i, 2]
        i = n if nwh > 1 else 0
        v0, v1, v2 = wh_in[i, 0], wh_in[i, 1], wh_in[i, 2]
        tn = t[n if nt > 1 else 0]
        e = (h0 - a0, h1 - a1, h2 - a2, h3 - a3, v0 - w0, v1 - w1, v2 - w2)
        if latch[n if nl > 1 else 0]:
            for k in range(7):
                x0[n, k] = e[k]
            t0[n] = tn
        elapsed = tn - t0[n]
        fq0 = math.exp(Cq[0] * elapsed) * x0[n, 0]
        fq1 = math.exp(Cq[1] * elapsed) * x0[n, 1]
        fq2 = math.exp(Cq[2] * elapsed) * x0[n, 2]
        fq3 = math.exp(Cq[3] * elapsed) * x0[n, 3]
        fw0 = math.exp(Cw[0] * elapsed) * x0[n, 4]
        fw1 = math.exp(Cw[1] * elapsed) * x0[n, 5]
        fw2 = math.exp(Cw[2] * elapsed) * x0[n, 6]
        d0, d1, d2, d3 = e[0] - fq0, e[1] - fq1, e[2] - fq2, e[3] - fq3
        g0, g1, g2 = _omega_t(a0, a1, a2, a3, d0, d1, d2, d3)
        k0, k1, k2 = _mv(H1p, g0, g1, g2)
        m0, m1, m2 = _mv(H2, e[4] - fw0, e[5] - fw1, e[6] - fw2)
        s0, s1, s2 = k0 + m0, k1 + m1, k2 + m2
        ur = (u0[0] + s0 / eps, u0[1] + s1 / eps, u0[2] + s2 / eps)
        if feedforward:
            # Reference feedforward J0 dw_hat/dt + w_hat x J0 w_hat (Eq. 5 along the reference).
            i = n if nwd > 1 else 0
            a0_, a1_, a2_ = _mv(J0, whd_in[i, 0], whd_in[i, 1], whd_in[i, 2])
            h0_, h1_, h2_ = _mv(J0, v0, v1, v2)
            ur = (
                ur[0] + a0_ + (v1 * h2_ - v2 * h1_),
                ur[1] + a1_ + (v2 * h0_ - v0 * h2_),
                ur[2] + a2_ + (v0 * h1_ - v1 * h0_),
            )
        for k in range(3):
            u_raw_o[n, k] = ur[k]
            if has_limit:
                u_o[n, k] = min(max(ur[k], -limit[k]), limit[k])
                sat_o[n, k] = abs(ur[k]) > limit[k]
            else:
                u_o[n, k] = ur[k]
                sat_o[n, k] = False
        s_o[n, 0], s_o[n, 1], s_o[n, 2] = s0, s1, s2
        eq_o[n, 0], eq_o[n, 1], eq_o[n, 2], eq_o[n, 3] = e[0], e[1], e[2], e[3]
        ew_o[n, 0], ew_o[n, 1], ew_o[n, 2] = e[4], e[5], e[6]
        elapsed_o[n] = elapsed

        # Equivalent control u* (Eq. 21) and the Eq. 39 closed form.
        if nqd > 0:
            i = n if nqd > 1 else 0
            c0, c1, c2, c3 = qhd_in[i, 0], qhd_in[i, 1], qhd_in[i, 2], qhd_in[i, 3]
        else:
            c0, c1, c2, c3 = _half_omega(h0, h1, h2, h3, v0, v1, v2)
        i = n if nwd > 1 else 0
        wd0, wd1, wd2 = whd_in[i, 0], whd_in[i, 1], whd_in[i, 2]
        i = n if nma > 1 else 0
        ma0, ma1, ma2 = ma_in[i, 0], ma_in[i, 1], ma_in[i, 2]
        b0, b1, b2, b3 = _half_omega(a0, a1, a2, a3, w0, w1, w2)
        o0, o1, o2 = _omega_t(b0, b1, b2, b3, d0, d1, d2, d3)
        p0, p1, p2 = _omega_t(
            a0, a1, a2, a3, c0 - Cq[0] * fq0, c1 - Cq[1] * fq1, c2 - Cq[2] * fq2, c3 - Cq[3] * fq3
        )
        br0, br1, br2 = o0 + p0 - 0.5 * w0, o1 + p1 - 0.5 * w1, o2 + p2 - 0.5 * w2
        k0, k1, k2 = _mv(H1p, br0, br1, br2)
        y0, y1, y2 = wd0 - Cw[0] * fw0, wd1 - Cw[1] * fw1, wd2 - Cw[2] * fw2
        m0, m1, m2 = _mv(H2, y0, y1, y2)
        z0, z1, z2 = _mv(H2inv, k0 + m0, k1 + m1, k2 + m2)
        j0, j1, j2 = _mv(J0, w0, w1, w2)
        x_0, x_1, x_2 = _mv(J0, z0, z1, z2)
        ustar_o[n, 0] = x_0 + (w1 * j2 - w2 * j1) - ma0
        ustar_o[n, 1] = x_1 + (w2 * j0 - w0 * j2) - ma1
        ustar_o[n, 2] = x_2 + (w0 * j1 - w1 * j0) - ma2
        r0, r1, r2 = v0 - fw0, v1 - fw1, v2 - fw2
        j0, j1, j2 = _mv(J0, r0, r1, r2)
        x_0, x_1, x_2 = _mv(J0, y0, y1, y2)
        u39_o[n, 0] = x_0 + (r1 * j2 - r2 * j1) - ma0
        u39_o[n, 1] = x_1 + (r2 * j0 - r0 * j2) - ma1
        u39_o[n, 2] = x_2 + (r0 * j1 - r1 * j0) - ma2


def _kernel_rows(
    value: ArrayLike | None, batch: tuple[int, ...], width: int, default_rows: int = 1
) -> FloatArray:
    """Input (..., width) as C-contiguous kernel rows: one (broadcast) or one per vehicle;
    None -> default_rows rows of zeros."""
    if value is None:
        return np.zeros((default_rows, width))
    a = np.asarray(value, dtype=np.float64)
    own = a.shape[:-1]
    if own != batch and math.prod(own) != 1:
        a = np.broadcast_to(a, (*batch, width))
    return np.ascontiguousarray(a.reshape(-1, width))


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
    reference_feedforward: add J0 dw_hat/dt + w_hat x J0 w_hat (the torque that flies the
        reference itself, Eq. 5 with M_a = 0 at trim) to Eq. 38, so s/eps only corrects errors;
        false = the paper's u0 + s/eps (the rate error then has to grow to eps u/H2 to produce
        the manoeuvre torque: 0.02 rad/s on roll during a bank reversal).
    reference_acceleration_start_s: for this long from the first control tick (s) the attitude
        task gives the feedforward no reference acceleration: H(s) (Eq. 47) starts from zero
        output and reaches w_hat in a few steps (its transient decays as exp(-a t)), and the
        backward difference of that start is no acceleration of the reference (at 50 Hz its
        first step alone asks J0 dw_hat/dt = 1.4 E on yaw for a 0.001 rad/s w_hat). 0 = from
        the second tick on (the difference needs two).
    reference_acceleration_torque_limit_n_m: optional per-axis bound (N m) on the feedforward's
        J0 dw_hat/dt (the attitude task clips it there): q_hat is built from the navigation's
        velocity and position (Eq. 1-4), so a navigation correction (a GNSS update) steps q_hat,
        and H(s) with the backward difference turns a 1e-4 rad step into 0.15 rad/s^2, some
        1800 N m; the shaped command's own acceleration stays below half of E by design
        (acrv_gnc.bank_manoeuvre). None = no bound.
    reference_acceleration_time_constant_s: per-axis time constants (s) of a first-order
        low-pass on the feedforward's J0 dw_hat/dt (before its bound), 0 = none on that axis.
        dw_hat/dt is the second difference of q_hat, which is built from the navigated velocity:
        the INS/GNSS output's tick-to-tick noise (the velocity random walk, 2e-4 rad/s in w_hat
        below Mach 1 where the speed is low) becomes +-70 N m of J0 dw_hat/dt on pitch each
        tick. Roll carries the bank manoeuvre, whose acceleration steps at the braking switch,
        and is better left unfiltered.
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
    reference_feedforward: bool = True
    reference_acceleration_start_s: float = 0.0
    reference_acceleration_torque_limit_n_m: tuple[float, float, float] | None = None
    reference_acceleration_time_constant_s: tuple[float, float, float] = (0.0, 0.0, 0.0)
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
        if self.reference_acceleration_torque_limit_n_m is not None:
            bound = np.asarray(self.reference_acceleration_torque_limit_n_m, dtype=np.float64)
            if bound.shape != (3,) or np.any(~(bound > 0.0)) or not np.all(np.isfinite(bound)):
                raise ValueError(
                    "AttitudeControlConfig.reference_acceleration_torque_limit_n_m: expected None "
                    f"or 3 finite values > 0 (N m), got {self.reference_acceleration_torque_limit_n_m!r}"
                )
        start = self.reference_acceleration_start_s
        if not np.isfinite(start) or start < 0.0:
            raise ValueError(
                f"AttitudeControlConfig.reference_acceleration_start_s = {start!r}: must be >= 0"
            )
        tau = np.asarray(self.reference_acceleration_time_constant_s, dtype=np.float64)
        if tau.shape != (3,) or not np.all(np.isfinite(tau)) or np.any(tau < 0.0):
            raise ValueError(
                "AttitudeControlConfig.reference_acceleration_time_constant_s: expected 3 finite "
                f"values >= 0 (s), got {self.reference_acceleration_time_constant_s!r}"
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
        cfg = np.zeros(_CFG_SIZE)  # everything the compiled kernel needs, one array
        cfg[_CFG_H1P : _CFG_H1P + 9] = c.H1p.ravel()
        cfg[_CFG_H2 : _CFG_H2 + 9] = c.H2.ravel()
        cfg[_CFG_H2INV : _CFG_H2INV + 9] = self._H2_inv.ravel()
        cfg[_CFG_J0 : _CFG_J0 + 9] = c.J0.ravel()
        cfg[_CFG_CQ : _CFG_CQ + 4] = c.Cq
        cfg[_CFG_CW : _CFG_CW + 3] = c.Cw
        cfg[_CFG_U0 : _CFG_U0 + 3] = self._u0
        cfg[_CFG_EPS] = c.epsilon
        cfg[_CFG_FEEDFORWARD] = 1.0 if c.reference_feedforward else 0.0
        if self._limit is not None:
            cfg[_CFG_HAS_LIMIT] = 1.0
            cfg[_CFG_LIMIT : _CFG_LIMIT + 3] = self._limit
        self._cfg = cfg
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
        reference_angular_acceleration dw_hat/dt (rad/s^2): for u* and the reference
            feedforward; default 0.
        aerodynamic_torque_estimate M_a (N m): used only for u*; default 0.
        """
        q_hat = np.asarray(reference_orientation, dtype=np.float64)
        q = np.asarray(orientation, dtype=np.float64)
        w = np.asarray(angular_velocity, dtype=np.float64)
        w_hat = np.asarray(reference_angular_velocity, dtype=np.float64)
        t = np.asarray(time_s, dtype=np.float64)
        batch = q.shape[:-1]
        if not (q_hat.shape[:-1] == w.shape[:-1] == w_hat.shape[:-1] == batch):
            batch = np.broadcast_shapes(
                q.shape[:-1], q_hat.shape[:-1], w.shape[:-1], w_hat.shape[:-1]
            )
        if t.shape != batch:
            t = np.broadcast_to(t, batch)
        m = math.prod(batch)

        if self._x_mismatch0 is None or self._t0 is None or self._pending is None:
            self._x_mismatch0 = np.empty((*batch, 7))
            self._t0 = np.empty(batch)
            self._pending = np.zeros(batch, dtype=bool)
            latch = np.ones(1, dtype=bool)
        elif self._x_mismatch0.shape[:-1] != batch:
            raise ValueError(
                f"batch shape changed from {self._x_mismatch0.shape[:-1]} to {batch}; call reset()"
            )
        elif self._pending.any():
            latch = self._pending.reshape(m)
            self._pending = np.zeros(batch, dtype=bool)
        else:
            latch = np.zeros(1, dtype=bool)

        out = np.empty(_OUT_SIZE * m)
        saturated = np.empty((m, 3), dtype=np.bool_)
        _controller_kernel(
            np.ascontiguousarray(t.reshape(m)),
            _kernel_rows(q, batch, 4),
            _kernel_rows(w, batch, 3),
            _kernel_rows(q_hat, batch, 4),
            _kernel_rows(w_hat, batch, 3),
            _kernel_rows(reference_orientation_rate, batch, 4, default_rows=0),
            _kernel_rows(reference_angular_acceleration, batch, 3),
            _kernel_rows(aerodynamic_torque_estimate, batch, 3),
            latch,
            self._x_mismatch0.reshape(m, 7),
            self._t0.reshape(m),
            self._cfg,
            out,
            saturated,
        )
        vec3, vec4 = (*batch, 3), (*batch, 4)

        def block(start: int, width: int, shape: tuple[int, ...]) -> FloatArray:
            return out[start * m : (start + width) * m].reshape(shape)

        u_raw = block(_OUT_U_RAW, 3, vec3)
        u = u_raw if self._limit is None else block(_OUT_U, 3, vec3)
        elapsed = block(_OUT_ELAPSED, 1, batch) if batch else out[_OUT_ELAPSED * m]
        return AttitudeControlOutput(
            torque=u,
            torque_unsaturated=u_raw,
            saturated=saturated.reshape(vec3),
            sliding_surface=block(_OUT_S, 3, vec3),
            quaternion_error=block(_OUT_EQ, 4, vec4),
            angular_velocity_error=block(_OUT_EW, 3, vec3),
            equivalent_torque=block(_OUT_USTAR, 3, vec3),
            equivalent_torque_eq39=block(_OUT_U39, 3, vec3),
            elapsed_s=elapsed,
        )
