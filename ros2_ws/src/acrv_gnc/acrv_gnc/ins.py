"""Strapdown inertial navigation in ECI from IMU increments (numpy, leading vehicle axis).

State per vehicle: position r (ECI, m), inertial velocity v (ECI, m/s), attitude q (x, y, z, w,
body -> ECI, docs/conventions.md). One update per IMU sample k (increments delta_theta_k,
delta_v_k over [t_k-1, t_k], body axes; the previous sample's increments for the two-sample
corrections), after Savage, "Strapdown Inertial Navigation Integration Algorithm Design",
J. Guidance 21 (1998), parts 1 and 2:

    phi_k   = delta_theta_k + 1/12 delta_theta_k-1 x delta_theta_k               (coning)
    dv_rot  = 1/2 delta_theta_k x delta_v_k                                       (rotation)
    dv_scul = 1/12 (delta_theta_k-1 x delta_v_k + delta_v_k-1 x delta_theta_k)    (sculling)
    v_k     = v_k-1 + R(q_k-1) (delta_v_k + dv_rot + dv_scul) + g(r_mid) dt
    r_k     = r_k-1 + (v_k-1 + v_k) dt / 2
    q_k     = q_k-1 (x) exp(phi_k)

g is the onboard point-mass + J2 gravity (the formula of acrv_gnc.guidance.geometry.gravity_j2_eci,
compiled scalar here) at the mid-step position r_mid = r_k-1 + v_k-1 dt / 2 (second order in dt, like the trapezoids above).
Earth rotation does not enter: the mechanisation is inertial.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numba import njit
from numpy.typing import NDArray

from acrv_gnc.constants import EARTH_EQUATORIAL_RADIUS_M, EARTH_GM_M3_S2, EARTH_J2

FloatArray = NDArray[np.float64]
_GM = EARTH_GM_M3_S2
_J2R2 = 1.5 * EARTH_J2 * EARTH_EQUATORIAL_RADIUS_M**2


@njit(cache=True, inline="always")
def gravity_j2_scalar(x: float, y: float, z: float) -> tuple[float, float, float]:
    """Point mass + J2 gravity [m/s^2] at ECI (x, y, z) [m] (the formula of
    acrv_gnc.guidance.geometry.gravity_j2_eci, scalar)."""
    r2 = x * x + y * y + z * z
    rad = math.sqrt(r2)
    zz = z * z / r2
    k = _J2R2 / r2
    base = -_GM / (r2 * rad)
    horizontal = base * (1.0 + k * (1.0 - 5.0 * zz))
    return horizontal * x, horizontal * y, base * (1.0 + k * (3.0 - 5.0 * zz)) * z


@njit(cache=True, inline="always")
def _cross(ax, ay, az, bx, by, bz):  # type: ignore[no-untyped-def]
    return ay * bz - az * by, az * bx - ax * bz, ax * by - ay * bx


@njit(cache=True, inline="always")
def strapdown_step(r, v, q, n, theta, dv, previous_theta, previous_dv, dt, compensation):  # type: ignore[no-untyped-def]
    """One strapdown update (module docstring) of vehicle n, in place: r, v (N, 3), q (N, 4);
    theta, dv (3,) this sample's increments; previous_theta, previous_dv (3,) the previous
    sample's (equal to this one's on the first sample); dt [s]; compensation: coning/sculling.
    Returns the ECI velocity increment applied (without gravity)."""
    tx, ty, tz = theta[0], theta[1], theta[2]
    ux, uy, uz = dv[0], dv[1], dv[2]
    px, py, pz = tx, ty, tz
    if compensation:
        ptx, pty, ptz = previous_theta[0], previous_theta[1], previous_theta[2]
        pvx, pvy, pvz = previous_dv[0], previous_dv[1], previous_dv[2]
        cx, cy, cz = _cross(ptx, pty, ptz, tx, ty, tz)
        px, py, pz = tx + cx / 12.0, ty + cy / 12.0, tz + cz / 12.0
        rx_, ry_, rz_ = _cross(tx, ty, tz, ux, uy, uz)
        s1x, s1y, s1z = _cross(ptx, pty, ptz, ux, uy, uz)
        s2x, s2y, s2z = _cross(pvx, pvy, pvz, tx, ty, tz)
        ux = ux + 0.5 * rx_ + (s1x + s2x) / 12.0
        uy = uy + 0.5 * ry_ + (s1y + s2y) / 12.0
        uz = uz + 0.5 * rz_ + (s1z + s2z) / 12.0
    qx, qy, qz, qw = q[n, 0], q[n, 1], q[n, 2], q[n, 3]
    # R(q) body -> ECI applied to the body increment
    wx = (
        (1.0 - 2.0 * (qy * qy + qz * qz)) * ux
        + 2.0 * (qx * qy - qz * qw) * uy
        + 2.0 * (qx * qz + qy * qw) * uz
    )
    wy = (
        2.0 * (qx * qy + qz * qw) * ux
        + (1.0 - 2.0 * (qx * qx + qz * qz)) * uy
        + 2.0 * (qy * qz - qx * qw) * uz
    )
    wz = (
        2.0 * (qx * qz - qy * qw) * ux
        + 2.0 * (qy * qz + qx * qw) * uy
        + (1.0 - 2.0 * (qx * qx + qy * qy)) * uz
    )
    gx, gy, gz = gravity_j2_scalar(
        r[n, 0] + 0.5 * dt * v[n, 0], r[n, 1] + 0.5 * dt * v[n, 1], r[n, 2] + 0.5 * dt * v[n, 2]
    )
    nvx = v[n, 0] + wx + gx * dt
    nvy = v[n, 1] + wy + gy * dt
    nvz = v[n, 2] + wz + gz * dt
    r[n, 0] += 0.5 * dt * (v[n, 0] + nvx)
    r[n, 1] += 0.5 * dt * (v[n, 1] + nvy)
    r[n, 2] += 0.5 * dt * (v[n, 2] + nvz)
    v[n, 0], v[n, 1], v[n, 2] = nvx, nvy, nvz
    # q <- q (x) exp(phi), exp(phi) = (sin(|phi|/2) phi/|phi|, cos(|phi|/2))
    angle = math.sqrt(px * px + py * py + pz * pz)
    half = 0.5 * angle
    k = 0.5 - angle * angle / 48.0 if angle < 1e-6 else math.sin(half) / angle
    ex, ey, ez, ew = k * px, k * py, k * pz, math.cos(half)
    nx = qw * ex + qx * ew + qy * ez - qz * ey
    ny = qw * ey - qx * ez + qy * ew + qz * ex
    nz = qw * ez + qx * ey - qy * ex + qz * ew
    nw = qw * ew - qx * ex - qy * ey - qz * ez
    norm = math.sqrt(nx * nx + ny * ny + nz * nz + nw * nw)
    q[n, 0], q[n, 1], q[n, 2], q[n, 3] = nx / norm, ny / norm, nz / norm, nw / norm
    return wx, wy, wz


@njit(cache=True)
def strapdown_kernel(r, v, q, theta, dv, previous_theta, previous_dv, dt, compensation, dv_eci_sum):  # type: ignore[no-untyped-def]
    """strapdown_step of every vehicle: theta, dv, previous_theta, previous_dv (N, 3);
    dv_eci_sum (N, 3): the ECI velocity increment applied (without gravity) is added to it."""
    for n in range(r.shape[0]):
        wx, wy, wz = strapdown_step(
            r, v, q, n, theta[n], dv[n], previous_theta[n], previous_dv[n], dt, compensation
        )
        dv_eci_sum[n, 0] += wx
        dv_eci_sum[n, 1] += wy
        dv_eci_sum[n, 2] += wz


@dataclass
class InsState:
    """Strapdown state of N vehicles: position (N, 3) m, velocity (N, 3) m/s, attitude (N, 4)."""

    position_eci: FloatArray
    velocity_eci: FloatArray
    orientation: FloatArray

    def copy(self) -> InsState:
        """Contiguous float copies (the kernel updates them in place)."""
        return InsState(
            np.array(self.position_eci, dtype=np.float64, order="C"),
            np.array(self.velocity_eci, dtype=np.float64, order="C"),
            np.array(self.orientation, dtype=np.float64, order="C"),
        )


class StrapdownIns:
    """ECI strapdown mechanisation (module docstring); coning/sculling may be switched off
    (`compensation=False`: the first-order update, for comparisons)."""

    def __init__(self, state: InsState, compensation: bool = True) -> None:
        self.state = state.copy()
        self.compensation = compensation
        n = state.position_eci.shape[0]
        #: the last sample's increments (N, 3), for the two-sample corrections
        self.previous_theta = np.zeros((n, 3))
        self.previous_dv = np.zeros((n, 3))
        #: no sample yet (the first one is its own previous sample)
        self.first = True

    def update(
        self,
        delta_theta: FloatArray,
        delta_v: FloatArray,
        dt_s: float,
        dv_eci_sum: FloatArray | None = None,
    ) -> None:
        """One IMU sample: body increments (N, 3) rad and m/s over dt_s seconds; the ECI velocity
        increment it applies (no gravity) is added to dv_eci_sum (N, 3) if given."""
        theta = np.ascontiguousarray(delta_theta, dtype=np.float64).reshape(-1, 3)
        dv = np.ascontiguousarray(delta_v, dtype=np.float64).reshape(-1, 3)
        previous_theta = theta if self.first else self.previous_theta
        previous_dv = dv if self.first else self.previous_dv
        s = self.state
        strapdown_kernel(
            s.position_eci, s.velocity_eci, s.orientation, theta, dv, previous_theta,
            previous_dv, float(dt_s), self.compensation,
            np.zeros_like(theta) if dv_eci_sum is None else dv_eci_sum,
        )  # fmt: skip
        self.previous_theta = theta.copy()
        self.previous_dv = dv.copy()
        self.first = False
