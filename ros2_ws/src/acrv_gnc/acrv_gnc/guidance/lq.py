"""Finite-horizon LQ for the vertical-plane tracking loop (time-varying Riccati, numpy only).

Linear time-varying model about the reference (state x = (h, V, gamma, s): altitude [m], relative
speed [m/s], flight-path angle [rad], range to go [m]; control u = cos(sigma) [-]):

    d(dx)/dt = A(t) dx + B(t) du

Cost J = dx(tf)' Qf dx(tf) + int_t0^tf (dx' Q dx + R du^2) dt. The Riccati equation

    -dP/dt = A' P + P A - P B R^-1 B' P + Q,   P(tf) = Qf

is integrated backward from tf with classical RK4 (A, B linearly interpolated between the
samples, ``substeps`` per sample interval), and the optimal feedback is du = -K(t) dx with
K = R^-1 B' P (one row of four gains per sample).
"""

from __future__ import annotations

from typing import cast

import numpy as np
from numpy.typing import ArrayLike, NDArray

FloatArray = NDArray[np.float64]


def solve_riccati(
    time_s: ArrayLike,
    a_matrices: ArrayLike,
    b_vectors: ArrayLike,
    state_weight: ArrayLike,
    control_weight: float,
    terminal_weight: ArrayLike,
    substeps: int = 4,
) -> tuple[FloatArray, FloatArray]:
    """Backward Riccati sweep: (P (K, n, n), gains (K, n)) at the samples time_s (K,).

    a_matrices (K, n, n), b_vectors (K, n), state_weight Q and terminal_weight Qf (n,) diagonals
    or (n, n) matrices, control_weight R > 0 (scalar control).
    """
    t = np.asarray(time_s, dtype=float)
    a = np.asarray(a_matrices, dtype=float)
    b = np.asarray(b_vectors, dtype=float)
    if t.ndim != 1 or t.size < 2 or np.any(np.diff(t) <= 0.0):
        raise ValueError("solve_riccati: time_s must be 1-D, strictly increasing, >= 2 samples")
    n = a.shape[-1]
    if a.shape != (t.size, n, n) or b.shape != (t.size, n):
        raise ValueError(
            f"solve_riccati: A must be (K, n, n) and B (K, n) with K = {t.size}, "
            f"got {a.shape} and {b.shape}"
        )
    if not control_weight > 0.0:
        raise ValueError(f"solve_riccati: control weight R must be > 0, got {control_weight}")
    q = np.asarray(state_weight, dtype=float)
    q = np.diag(q) if q.ndim == 1 else q
    qf = np.asarray(terminal_weight, dtype=float)
    qf = np.diag(qf) if qf.ndim == 1 else qf
    r_inv = 1.0 / float(control_weight)

    def rhs(p: FloatArray, a_k: FloatArray, b_k: FloatArray) -> FloatArray:
        pb = p @ b_k
        return cast(FloatArray, -(a_k.T @ p + p @ a_k - r_inv * np.outer(pb, pb) + q))

    p_all = np.empty((t.size, n, n))
    p = qf.copy()
    p_all[-1] = p
    for k in range(t.size - 1, 0, -1):
        h = (t[k - 1] - t[k]) / substeps  # negative step: backward in time
        for j in range(substeps):
            f0 = j / substeps
            f_mid = (j + 0.5) / substeps
            f1 = (j + 1) / substeps
            a0, b0 = a[k] + f0 * (a[k - 1] - a[k]), b[k] + f0 * (b[k - 1] - b[k])
            am, bm = a[k] + f_mid * (a[k - 1] - a[k]), b[k] + f_mid * (b[k - 1] - b[k])
            a1, b1 = a[k] + f1 * (a[k - 1] - a[k]), b[k] + f1 * (b[k - 1] - b[k])
            k1 = rhs(p, a0, b0)
            k2 = rhs(p + 0.5 * h * k1, am, bm)
            k3 = rhs(p + 0.5 * h * k2, am, bm)
            k4 = rhs(p + h * k3, a1, b1)
            p = p + h / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
            p = 0.5 * (p + p.T)
        if not np.all(np.isfinite(p)):
            raise FloatingPointError(
                f"solve_riccati: P diverged at t = {t[k - 1]:.1f} s; increase substeps"
            )
        p_all[k - 1] = p
    gains = r_inv * np.einsum("kij,kj->ki", p_all, b)
    return p_all, gains
