"""Quaternion algebra for the ACRV attitude software (paper Eq. 6-12, 40-43, A1-A4).

Convention (docs/conventions.md): q = (q1, q2, q3, q4) = (x, y, z, w), q4 scalar, is the Hamilton
body-to-inertial quaternion. Arrays are ``(..., 4)``; every function takes any leading batch shape.

* Kinematics (Eq. 11-12): dq/dt = 1/2 Omega(q) w = 1/2 q ⊗ (w, 0), w = body rate in body axes.
* ``dcm_from_quaternion(q)`` = R(q) takes body components to inertial components.
* ``inertial_to_body_dcm(q)`` = E = R(q)^T, the paper's E of Eq. 40-43 (inertial -> body).
* ``skew(w)`` = S(w) with S(w) v = w x v (Eq. 6 with its third row corrected to (-wy, wx, 0)).
"""

from __future__ import annotations

import math
from typing import cast

import numpy as np
from numba import njit
from numpy.typing import ArrayLike, NDArray

FloatArray = NDArray[np.float64]

__all__ = [
    "Omega",
    "cross",
    "dcm_from_quaternion",
    "inertial_to_body_dcm",
    "normalize",
    "omega_times",
    "omega_transpose_times",
    "quaternion_conjugate",
    "quaternion_derivative",
    "quaternion_error_vector",
    "quaternion_from_E",
    "quaternion_from_dcm",
    "quaternion_from_rotation_vector",
    "quaternion_multiply",
    "rotate_vector",
    "same_hemisphere",
    "skew",
]


def _as_quaternion(q: ArrayLike) -> FloatArray:
    arr = np.asarray(q, dtype=np.float64)
    if arr.shape[-1:] != (4,):
        raise ValueError(
            f"quaternion array must have shape (..., 4) in (x, y, z, w) order, got {arr.shape}"
        )
    return arr


def _as_vector3(v: ArrayLike, name: str) -> FloatArray:
    arr = np.asarray(v, dtype=np.float64)
    if arr.shape[-1:] != (3,):
        raise ValueError(f"{name} must have shape (..., 3), got {arr.shape}")
    return arr


def _as_matrix3(m: ArrayLike, name: str) -> FloatArray:
    arr = np.asarray(m, dtype=np.float64)
    if arr.shape[-2:] != (3, 3):
        raise ValueError(f"{name} must have shape (..., 3, 3), got {arr.shape}")
    return arr


def Omega(q: ArrayLike) -> FloatArray:
    """Omega(q), the 4x3 matrix of paper Eq. 12, shape (..., 4, 3).

    dq/dt = 1/2 Omega(q) w (Eq. 11). For unit q: Omega^T Omega = I3 (A3), Omega^T(q) q = 0 (A2).
    """
    q = _as_quaternion(q)
    q1, q2, q3, q4 = q[..., 0], q[..., 1], q[..., 2], q[..., 3]
    out = np.empty((*q.shape[:-1], 4, 3))
    out[..., 0, 0], out[..., 0, 1], out[..., 0, 2] = q4, -q3, q2
    out[..., 1, 0], out[..., 1, 1], out[..., 1, 2] = q3, q4, -q1
    out[..., 2, 0], out[..., 2, 1], out[..., 2, 2] = -q2, q1, q4
    out[..., 3, 0], out[..., 3, 1], out[..., 3, 2] = -q1, -q2, -q3
    return out


def cross(a: ArrayLike, b: ArrayLike) -> FloatArray:
    """a x b along the last axis (broadcasting); cheaper than np.cross for small arrays."""
    a = np.asarray(a, dtype=np.float64)
    b = np.asarray(b, dtype=np.float64)
    a1, a2, a3 = a[..., 0], a[..., 1], a[..., 2]
    b1, b2, b3 = b[..., 0], b[..., 1], b[..., 2]
    out = np.empty(np.broadcast_shapes(a.shape, b.shape))
    out[..., 0] = a2 * b3 - a3 * b2
    out[..., 1] = a3 * b1 - a1 * b3
    out[..., 2] = a1 * b2 - a2 * b1
    return out


def omega_transpose_times(q: ArrayLike, p: ArrayLike) -> FloatArray:
    """Omega^T(q) p without forming Omega: q4 p_v - p4 q_v - q_v x p_v, shape (..., 3).

    Linear in both arguments (p need not be unit). Equals the error vector of Eq. A4/A13.
    """
    q = _as_quaternion(q)
    p = _as_quaternion(p)
    return q[..., 3:] * p[..., :3] - p[..., 3:] * q[..., :3] - cross(q[..., :3], p[..., :3])


def omega_times(q: ArrayLike, w: ArrayLike) -> FloatArray:
    """Omega(q) w without forming Omega: (q4 w + q_v x w, -q_v . w), shape (..., 4)."""
    q = _as_quaternion(q)
    w = _as_vector3(w, "w")
    vec = q[..., 3:] * w + cross(q[..., :3], w)
    scalar = -np.sum(q[..., :3] * w, axis=-1, keepdims=True)
    return np.concatenate([vec, scalar], axis=-1)


def skew(w: ArrayLike) -> FloatArray:
    """S(w), shape (..., 3, 3), with S(w) v = w x v (paper Eq. 6, third row corrected)."""
    w = _as_vector3(w, "w")
    wx, wy, wz = w[..., 0], w[..., 1], w[..., 2]
    zero = np.zeros_like(wx)
    return np.stack(
        [
            np.stack([zero, -wz, wy], axis=-1),
            np.stack([wz, zero, -wx], axis=-1),
            np.stack([-wy, wx, zero], axis=-1),
        ],
        axis=-2,
    )


def normalize(q: ArrayLike) -> FloatArray:
    """q / ||q|| along the last axis (works for any vector length). Raises on a zero-norm entry."""
    arr = np.asarray(q, dtype=np.float64)
    norm = np.linalg.norm(arr, axis=-1, keepdims=True)
    if np.any(norm == 0.0):
        raise ValueError("cannot normalise a zero-norm quaternion/vector")
    return cast(FloatArray, arr / norm)


def quaternion_conjugate(q: ArrayLike) -> FloatArray:
    """q* = (-q1, -q2, -q3, q4); for unit q this is the inverse rotation."""
    q = _as_quaternion(q)
    return np.concatenate([-q[..., :3], q[..., 3:]], axis=-1)


def quaternion_multiply(p: ArrayLike, q: ArrayLike) -> FloatArray:
    """Hamilton product p ⊗ q in (x, y, z, w) order, broadcasting over leading axes.

    With body-to-inertial quaternions, R(p ⊗ q) = R(p) R(q).
    """
    p = _as_quaternion(p)
    q = _as_quaternion(q)
    pv, pw = p[..., :3], p[..., 3:]
    qv, qw = q[..., :3], q[..., 3:]
    vec = pw * qv + qw * pv + cross(pv, qv)
    scalar = pw * qw - np.sum(pv * qv, axis=-1, keepdims=True)
    return np.concatenate([vec, scalar], axis=-1)


def quaternion_derivative(q: ArrayLike, w: ArrayLike) -> FloatArray:
    """dq/dt = 1/2 Omega(q) w (paper Eq. 11), w = body rate in body axes (rad/s); shape (..., 4)."""
    q = _as_quaternion(q)
    w = _as_vector3(w, "angular velocity")
    return 0.5 * omega_times(q, w)


def dcm_from_quaternion(q: ArrayLike) -> FloatArray:
    """R(q), body -> inertial direction cosine matrix, shape (..., 3, 3). q need not be unit (it is
    normalised first)."""
    q = normalize(_as_quaternion(q))
    x, y, z, w = q[..., 0], q[..., 1], q[..., 2], q[..., 3]
    xx, yy, zz = x * x, y * y, z * z
    xy, xz, yz = x * y, x * z, y * z
    wx, wy, wz = w * x, w * y, w * z
    return np.stack(
        [
            np.stack([1.0 - 2.0 * (yy + zz), 2.0 * (xy - wz), 2.0 * (xz + wy)], axis=-1),
            np.stack([2.0 * (xy + wz), 1.0 - 2.0 * (xx + zz), 2.0 * (yz - wx)], axis=-1),
            np.stack([2.0 * (xz - wy), 2.0 * (yz + wx), 1.0 - 2.0 * (xx + yy)], axis=-1),
        ],
        axis=-2,
    )


def inertial_to_body_dcm(q: ArrayLike) -> FloatArray:
    """E = R(q)^T, inertial -> body (the paper's E of Eq. 40-43), shape (..., 3, 3)."""
    return np.swapaxes(dcm_from_quaternion(q), -1, -2)


def same_hemisphere(q: ArrayLike, reference: ArrayLike) -> FloatArray:
    """Return q or -q, whichever has a non-negative dot product with ``reference`` (per row).

    q and -q are the same attitude; this picks the representative continuous with ``reference``.
    """
    q = _as_quaternion(q)
    reference = _as_quaternion(reference)
    dot = np.sum(q * reference, axis=-1, keepdims=True)
    return np.where(dot < 0.0, -q, q)


def quaternion_from_dcm(R: ArrayLike, previous_q: ArrayLike | None = None) -> FloatArray:
    """Unit quaternion of a body -> inertial DCM R (Shepperd's largest-pivot method).

    Of the four candidate pivots (4 q4^2 = 1 + tr R, 4 qi^2 = 1 + 2 Rii - tr R) the largest is used,
    so no division by a small number ever happens. This is Eq. 40-43 (on E = R^T) whenever q4 is the
    largest component. Sign: q4 >= 0 by default, or continuous with ``previous_q`` (dot >= 0).
    """
    R = _as_matrix3(R, "R")
    r11, r22, r33 = R[..., 0, 0], R[..., 1, 1], R[..., 2, 2]
    trace = r11 + r22 + r33
    # Candidate k: quaternion scaled by 4*q_k (always well conditioned for the largest pivot).
    cand_w = np.stack(
        [
            R[..., 2, 1] - R[..., 1, 2],
            R[..., 0, 2] - R[..., 2, 0],
            R[..., 1, 0] - R[..., 0, 1],
            1.0 + trace,
        ],
        axis=-1,
    )
    cand_x = np.stack(
        [
            1.0 + 2.0 * r11 - trace,
            R[..., 0, 1] + R[..., 1, 0],
            R[..., 0, 2] + R[..., 2, 0],
            R[..., 2, 1] - R[..., 1, 2],
        ],
        axis=-1,
    )
    cand_y = np.stack(
        [
            R[..., 0, 1] + R[..., 1, 0],
            1.0 + 2.0 * r22 - trace,
            R[..., 1, 2] + R[..., 2, 1],
            R[..., 0, 2] - R[..., 2, 0],
        ],
        axis=-1,
    )
    cand_z = np.stack(
        [
            R[..., 0, 2] + R[..., 2, 0],
            R[..., 1, 2] + R[..., 2, 1],
            1.0 + 2.0 * r33 - trace,
            R[..., 1, 0] - R[..., 0, 1],
        ],
        axis=-1,
    )
    pivots = np.stack([r11, r22, r33, trace], axis=-1)
    choice = np.argmax(pivots, axis=-1)[..., None]
    q = np.where(
        choice == 3, cand_w, np.where(choice == 0, cand_x, np.where(choice == 1, cand_y, cand_z))
    )
    q = normalize(q)
    if previous_q is None:
        return np.where(q[..., 3:] < 0.0, -q, q)
    return same_hemisphere(q, previous_q)


def quaternion_from_E(E: ArrayLike, previous_q: ArrayLike | None = None) -> FloatArray:
    """Quaternion from the paper's inertial -> body matrix E (Eq. 40-43), robust for small |q4|.

    Eq. 40-43: q4 = ±1/2 sqrt(1 + e11 + e22 + e33), q1 = (e23 - e32)/(4 q4),
    q2 = (e31 - e13)/(4 q4),
    q3 = (e12 - e21)/(4 q4). Those formulas are used when q4 is the largest pivot; otherwise the
    equivalent Shepperd branch is taken. The ± of Eq. 40 is chosen continuous with ``previous_q``
    (dot product >= 0), or q4 >= 0 when no previous quaternion is given.
    """
    E = _as_matrix3(E, "E")
    return quaternion_from_dcm(np.swapaxes(E, -1, -2), previous_q)


def rotate_vector(q: ArrayLike, v_body: ArrayLike) -> FloatArray:
    """R(q) v: body components -> inertial components, shape (..., 3)."""
    return cast(
        FloatArray,
        np.einsum("...ij,...j->...i", dcm_from_quaternion(q), _as_vector3(v_body, "v_body")),
    )


@njit(cache=True)
def _rotate_rows(q, v, out):  # type: ignore[no-untyped-def]
    """out[n] = R(q[n] / |q[n]|) v[n], the entries of dcm_from_quaternion, row by row."""
    for n in range(q.shape[0]):
        norm = math.sqrt(q[n, 0] ** 2 + q[n, 1] ** 2 + q[n, 2] ** 2 + q[n, 3] ** 2)
        x, y, z, w = q[n, 0] / norm, q[n, 1] / norm, q[n, 2] / norm, q[n, 3] / norm
        xx, yy, zz = x * x, y * y, z * z
        xy, xz, yz = x * y, x * z, y * z
        wx, wy, wz = w * x, w * y, w * z
        a, b, c = v[n, 0], v[n, 1], v[n, 2]
        out[n, 0] = (1.0 - 2.0 * (yy + zz)) * a + 2.0 * (xy - wz) * b + 2.0 * (xz + wy) * c
        out[n, 1] = 2.0 * (xy + wz) * a + (1.0 - 2.0 * (xx + zz)) * b + 2.0 * (yz - wx) * c
        out[n, 2] = 2.0 * (xz - wy) * a + 2.0 * (yz + wx) * b + (1.0 - 2.0 * (xx + yy)) * c


def rotate_rows(q: ArrayLike, v_body: ArrayLike) -> FloatArray:
    """R(q) v for (N, 4) quaternions and (N, 3) body vectors (or one (4,), (3,)): the values of
    rotate_vector, compiled (the per-tick path of the sensed specific force)."""
    qq = np.ascontiguousarray(q, dtype=np.float64)
    vv = np.ascontiguousarray(v_body, dtype=np.float64)
    out = np.empty((*np.broadcast_shapes(qq.shape[:-1], vv.shape[:-1]), 3))
    _rotate_rows(qq.reshape(-1, 4), vv.reshape(-1, 3), out.reshape(-1, 3))
    return out


def quaternion_from_rotation_vector(rotation_vector: ArrayLike) -> FloatArray:
    """exp of a rotation vector phi (rad): (sin(|phi|/2) phi/|phi|, cos(|phi|/2)), series near 0.

    q ⊗ quaternion_from_rotation_vector(w dt) propagates dq/dt = 1/2 q ⊗ (w, 0) exactly for a
    constant body rate w over dt.
    """
    phi = _as_vector3(rotation_vector, "rotation_vector")
    angle = np.linalg.norm(phi, axis=-1, keepdims=True)
    half = 0.5 * angle
    small = angle < 1e-8
    safe = np.where(small, 1.0, angle)
    sinc_half = np.where(small, 0.5 - angle**2 / 48.0, np.sin(half) / safe)
    return np.concatenate([sinc_half * phi, np.cos(half)], axis=-1)


def rotation_vector_from_quaternion(q: ArrayLike) -> FloatArray:
    """log of a unit quaternion (x, y, z, w): the rotation vector phi (rad, |phi| <= pi) with
    quaternion_from_rotation_vector(phi) = +-q; the inverse of that function."""
    qq = same_hemisphere(_as_quaternion(q), np.array([0.0, 0.0, 0.0, 1.0]))
    vector = qq[..., 0:3]
    sin_half = np.linalg.norm(vector, axis=-1, keepdims=True)
    angle = 2.0 * np.arctan2(sin_half, qq[..., 3:4])
    small = sin_half < 1e-8
    scale = np.where(
        small, 2.0 / np.maximum(qq[..., 3:4], 1e-300), angle / np.where(small, 1.0, sin_half)
    )
    return np.asarray(scale * vector)


def quaternion_error_vector(p: ArrayLike, q: ArrayLike) -> FloatArray:
    """delta q = q4 p - p4 q - S(q) p (vector parts; paper Eq. A4) = Omega^T(q) p (Eq. A13).

    Zero iff the frames of p and q coincide; shape (..., 3).
    """
    return omega_transpose_times(q, p)
