"""Frames, geodesy and the paper's direction-cosine chain (Eq. 1-4), batch-capable.

Conventions (docs/conventions.md): ECI has Z toward the north pole and coincides with ECEF at
t = 0; ECEF = Rz(omega t) ECI. The local geocentric frame (paper's Xg, Yg, Zg) is
north-east-down about the geocentric radius. The wind frame follows paper Eq. 1 (gamma, psi,
sigma), the body frame paper Eq. 4 (alpha, beta). All angles in radians, lengths in metres.

Shapes: vectors (3,) or (N, 3), angles () or (N,), matrices (3, 3) or (N, 3, 3). A matrix named
``a_from_b`` maps components in frame b to components in frame a: ``v_a = a_from_b @ v_b``.
"""

from __future__ import annotations

import math
from typing import cast

import numpy as np
from numba import njit
from numpy.typing import ArrayLike, NDArray

from acrv_gnc.constants import (
    EARTH_ECCENTRICITY_SQ,
    EARTH_EQUATORIAL_RADIUS_M,
    EARTH_POLAR_RADIUS_M,
    EARTH_ROTATION_RATE_RAD_S,
    EARTH_SECOND_ECCENTRICITY_SQ,
)

FloatArray = NDArray[np.float64]

EARTH_RATE_VECTOR_ECI = np.array([0.0, 0.0, EARTH_ROTATION_RATE_RAD_S])

# --- Compiled scalar kernels --------------------------------------------------------------------
# One vehicle per call, plain floats: the public functions below loop them over the batch (the same
# code for N = 1 and N = 1000, so identical vehicles give bit-identical results), and the plant,
# navigation and reference cores call them from their own fused kernels. numba's own cache would
# not see an edit here from those modules; the compile cache is keyed on every source file
# (acrv_gnc.compile_cache), so it does.

_A = EARTH_EQUATORIAL_RADIUS_M
_B = EARTH_POLAR_RADIUS_M
_E2 = EARTH_ECCENTRICITY_SQ
_EP2 = EARTH_SECOND_ECCENTRICITY_SQ
_SQRT_1_E2 = (1.0 - EARTH_ECCENTRICITY_SQ) ** 0.5
_OMEGA = EARTH_ROTATION_RATE_RAD_S


@njit(cache=True, error_model="numpy")
def geodetic_scalar(x: float, y: float, z: float) -> tuple[float, float, float]:
    """ECEF [m] -> (geodetic latitude [rad], longitude [rad], WGS-84 height [m]), one point.

    The algorithm of :func:`ecef_to_geodetic`: Bowring's iteration, three fixed passes."""
    p = math.hypot(x, y)
    lon = math.atan2(y, x)
    beta = math.atan2(_A * z, _B * p)
    lat = beta
    for k in range(3):
        sb = math.sin(beta)
        cb = math.cos(beta)
        lat = math.atan2(z + _EP2 * _B * (sb * sb * sb), p - _E2 * _A * (cb * cb * cb))
        if k < 2:
            beta = math.atan2(_SQRT_1_E2 * math.sin(lat), math.cos(lat))
    sin_lat = math.sin(lat)
    cos_lat = math.cos(lat)
    prime_vertical = _A / math.sqrt(1.0 - _E2 * sin_lat * sin_lat)
    alt = p * cos_lat + z * sin_lat - _A * _A / prime_vertical
    return lat, lon, alt


@njit(cache=True, error_model="numpy")
def local_basis_scalar(rx: float, ry: float, rz: float) -> tuple[float, float, float, float]:
    """(sin phi, cos phi, cos lam, sin lam) of the local geocentric frame at an ECI position [m]."""
    p = math.hypot(rx, ry)
    radius = math.sqrt(p * p + rz * rz)
    if p > 0.0:
        return rz / radius, p / radius, rx / p, ry / p
    return rz / radius, p / radius, 1.0, 0.0


@njit(cache=True, error_model="numpy")
def flight_path_scalar(
    rx: float, ry: float, rz: float, vx: float, vy: float, vz: float
) -> tuple[float, float, float]:
    """(air-relative speed [m/s], gamma [rad], psi [rad]) of one ECI state, as
    :func:`flight_path_state`."""
    sphi, cphi, clam, slam = local_basis_scalar(rx, ry, rz)
    ux = vx + _OMEGA * ry
    uy = vy - _OMEGA * rx
    uz = vz
    north = (-sphi * clam) * ux + (-sphi * slam) * uy + cphi * uz
    east = -slam * ux + clam * uy
    down = (-cphi * clam) * ux + (-cphi * slam) * uy + (-sphi) * uz
    horizontal = math.hypot(north, east)
    speed = math.sqrt(horizontal * horizontal + down * down)
    return speed, math.atan2(-down, horizontal), math.atan2(east, north)


@njit(cache=True, error_model="numpy")
def aerodynamic_angles_scalar(
    e00: float, e01: float, e02: float, e10: float, e11: float, e12: float,
    e20: float, e21: float, e22: float,
    rx: float, ry: float, rz: float, vx: float, vy: float, vz: float,
) -> tuple[float, float, float]:  # fmt: skip
    """(alpha, beta, sigma) [rad] of one body-from-ECI matrix E (row-major) and ECI state, as
    :func:`aerodynamic_angles`."""
    ux = vx + _OMEGA * ry
    uy = vy - _OMEGA * rx
    uz = vz
    bx = e00 * ux + e01 * uy + e02 * uz
    by = e10 * ux + e11 * uy + e12 * uz
    bz = e20 * ux + e21 * uy + e22 * uz
    speed = math.sqrt(bx * bx + by * by + bz * bz)
    alpha = math.atan2(bz, bx)
    ratio = by / (speed if speed > 0.0 else 1.0)
    beta = math.asin(min(max(ratio, -1.0), 1.0))
    sphi, cphi, clam, slam = local_basis_scalar(rx, ry, rz)
    dx, dy, dz = -cphi * clam, -cphi * slam, -sphi
    # Third column of M = W_b E L^T: W_b E (down row of L).
    gx = e00 * dx + e01 * dy + e02 * dz
    gy = e10 * dx + e11 * dy + e12 * dz
    gz = e20 * dx + e21 * dy + e22 * dz
    ca, sa, cb, sb = math.cos(alpha), math.sin(alpha), math.cos(beta), math.sin(beta)
    m1 = (-sb * ca) * gx + cb * gy + (-sb * sa) * gz
    m2 = -sa * gx + ca * gz
    return alpha, beta, math.atan2(m1, m2)


@njit(cache=True, error_model="numpy")
def body_from_eci_scalar(
    alpha: float, beta: float, sigma: float, gamma: float, psi: float,
    rx: float, ry: float, rz: float, out: NDArray[np.float64],
) -> None:  # fmt: skip
    """E = (Eq. 4)^T (Eq. 1) (Eq. 2/3) of one vehicle into out (9,), row-major."""
    ca, sa, cb, sb = math.cos(alpha), math.sin(alpha), math.cos(beta), math.sin(beta)
    cg, sg, cp, sp = math.cos(gamma), math.sin(gamma), math.cos(psi), math.sin(psi)
    cs, ss = math.cos(sigma), math.sin(sigma)
    sphi, cphi, clam, slam = local_basis_scalar(rx, ry, rz)
    # wind_from_body (Eq. 4), wind_from_local (Eq. 1), local_from_eci (Eq. 2/3).
    wb = ((ca * cb, sb, sa * cb), (-sb * ca, cb, -sb * sa), (-sa, 0.0, ca))
    wl = (
        (cg * cp, cg * sp, -sg),
        (-sp * cs + sg * cp * ss, cp * cs + sg * sp * ss, cg * ss),
        (sp * ss + sg * cp * cs, -cp * ss + sg * sp * cs, cg * cs),
    )
    lo = (
        (-sphi * clam, -sphi * slam, cphi),
        (-slam, clam, 0.0),
        (-cphi * clam, -cphi * slam, -sphi),
    )
    for i in range(3):
        # row i of W_b^T W_l
        t0 = wb[0][i] * wl[0][0] + wb[1][i] * wl[1][0] + wb[2][i] * wl[2][0]
        t1 = wb[0][i] * wl[0][1] + wb[1][i] * wl[1][1] + wb[2][i] * wl[2][1]
        t2 = wb[0][i] * wl[0][2] + wb[1][i] * wl[1][2] + wb[2][i] * wl[2][2]
        for j in range(3):
            out[3 * i + j] = t0 * lo[0][j] + t1 * lo[1][j] + t2 * lo[2][j]


@njit(cache=True, error_model="numpy")
def _geodetic_kernel(r, lat, lon, alt):  # type: ignore[no-untyped-def]
    for n in range(r.shape[0]):
        lat[n], lon[n], alt[n] = geodetic_scalar(r[n, 0], r[n, 1], r[n, 2])


@njit(cache=True, error_model="numpy")
def _eci_geodetic_kernel(r, t, lat, lon, alt):  # type: ignore[no-untyped-def]
    nr, nt = r.shape[0], t.shape[0]
    for n in range(lat.shape[0]):
        i = n if nr > 1 else 0
        theta = _OMEGA * t[n if nt > 1 else 0]
        c, s = math.cos(theta), math.sin(theta)
        x, y = r[i, 0], r[i, 1]
        lat[n], lon[n], alt[n] = geodetic_scalar(c * x + s * y, -s * x + c * y, r[i, 2])


@njit(cache=True, error_model="numpy")
def _local_kernel(r, out):  # type: ignore[no-untyped-def]
    for n in range(r.shape[0]):
        sphi, cphi, clam, slam = local_basis_scalar(r[n, 0], r[n, 1], r[n, 2])
        out[n, 0, 0], out[n, 0, 1], out[n, 0, 2] = -sphi * clam, -sphi * slam, cphi
        out[n, 1, 0], out[n, 1, 1], out[n, 1, 2] = -slam, clam, 0.0
        out[n, 2, 0], out[n, 2, 1], out[n, 2, 2] = -cphi * clam, -cphi * slam, -sphi


@njit(cache=True, error_model="numpy")
def _flight_path_kernel(r, v, speed, gamma, psi):  # type: ignore[no-untyped-def]
    nr, nv = r.shape[0], v.shape[0]
    for n in range(speed.shape[0]):
        i, j = (n if nr > 1 else 0), (n if nv > 1 else 0)
        speed[n], gamma[n], psi[n] = flight_path_scalar(
            r[i, 0], r[i, 1], r[i, 2], v[j, 0], v[j, 1], v[j, 2]
        )


@njit(cache=True, error_model="numpy")
def _aero_angles_kernel(e, r, v, alpha, beta, sigma):  # type: ignore[no-untyped-def]
    ne, nr, nv = e.shape[0], r.shape[0], v.shape[0]
    for n in range(alpha.shape[0]):
        k, i, j = (n if ne > 1 else 0), (n if nr > 1 else 0), (n if nv > 1 else 0)
        alpha[n], beta[n], sigma[n] = aerodynamic_angles_scalar(
            e[k, 0, 0], e[k, 0, 1], e[k, 0, 2], e[k, 1, 0], e[k, 1, 1], e[k, 1, 2],
            e[k, 2, 0], e[k, 2, 1], e[k, 2, 2],
            r[i, 0], r[i, 1], r[i, 2], v[j, 0], v[j, 1], v[j, 2],
        )  # fmt: skip


@njit(cache=True, error_model="numpy")
def _body_from_eci_kernel(angles, r, out):  # type: ignore[no-untyped-def]
    na, nr = angles.shape[0], r.shape[0]
    for n in range(out.shape[0]):
        k, i = (n if na > 1 else 0), (n if nr > 1 else 0)
        body_from_eci_scalar(
            angles[k, 0], angles[k, 1], angles[k, 2], angles[k, 3], angles[k, 4],
            r[i, 0], r[i, 1], r[i, 2], out[n].reshape(9),
        )  # fmt: skip


def _rows(a: FloatArray, width: tuple[int, ...]) -> FloatArray:
    """(..., *width) -> C-contiguous (M, *width) (a view when possible)."""
    return np.ascontiguousarray(a.reshape((-1, *width)))


def _batch(*shapes: tuple[int, ...]) -> tuple[int, ...]:
    """Common batch shape; the cheap common case (all equal) without np.broadcast_shapes."""
    first = shapes[0]
    for s in shapes[1:]:
        if s != first:
            return np.broadcast_shapes(*shapes)
    return first


def _fit(a: FloatArray, batch: tuple[int, ...], width: tuple[int, ...]) -> FloatArray:
    """a as (M, *width) rows for a kernel: one row (broadcast in the kernel) or M rows."""
    own = a.shape[: a.ndim - len(width)]
    if own != batch and math.prod(own) != 1:
        a = np.broadcast_to(a, (*batch, *width))
    return _rows(a, width)


def _shaped(out: FloatArray, batch: tuple[int, ...]) -> FloatArray:
    """Kernel output (M, ...) back to (*batch, ...); a numpy scalar for batch () of scalars."""
    if batch:
        return out.reshape((*batch, *out.shape[1:]))
    return cast(FloatArray, out[0])


def _stack_matrix(rows: list[list[FloatArray | float]], shape: tuple[int, ...]) -> FloatArray:
    """Assemble a (..., 3, 3) matrix from nine broadcastable element arrays."""
    out = np.empty((*shape, 3, 3))
    for i in range(3):
        for j in range(3):
            out[..., i, j] = rows[i][j]
    return out


def _matvec(matrix: FloatArray, vector: FloatArray) -> FloatArray:
    return cast(FloatArray, np.einsum("...ij,...j->...i", matrix, vector))


# --- ECI <-> ECEF -------------------------------------------------------------------------------


def earth_rotation_angle(time_s: ArrayLike) -> FloatArray:
    """Earth rotation angle omega * t [rad] since the epoch where ECEF = ECI (t in seconds)."""
    return EARTH_ROTATION_RATE_RAD_S * np.asarray(time_s, dtype=float)


def eci_to_ecef_matrix(time_s: ArrayLike) -> FloatArray:
    """ECEF-from-ECI rotation Rz(omega t), shape (3, 3) or (N, 3, 3) for time_s of shape (N,)."""
    theta = earth_rotation_angle(time_s)
    c, s = np.cos(theta), np.sin(theta)
    zero, one = np.zeros_like(c), np.ones_like(c)
    return _stack_matrix([[c, s, zero], [-s, c, zero], [zero, zero, one]], np.shape(c))


def eci_to_ecef(r_eci: ArrayLike, time_s: ArrayLike) -> FloatArray:
    """Rotate ECI position components [m] into ECEF at time_s [s]."""
    return _matvec(eci_to_ecef_matrix(time_s), np.asarray(r_eci, dtype=float))


def ecef_to_eci(r_ecef: ArrayLike, time_s: ArrayLike) -> FloatArray:
    """Rotate ECEF position components [m] into ECI at time_s [s] (inverse of eci_to_ecef)."""
    return cast(
        FloatArray,
        np.einsum("...ji,...j->...i", eci_to_ecef_matrix(time_s), np.asarray(r_ecef, dtype=float)),
    )


def relative_velocity_eci(r_eci: ArrayLike, v_eci: ArrayLike) -> FloatArray:
    """Velocity relative to the rotating Earth/atmosphere, v - omega x r, ECI components [m/s]."""
    r = np.asarray(r_eci, dtype=float)
    v = np.asarray(v_eci, dtype=float)
    w = EARTH_ROTATION_RATE_RAD_S
    out = v.copy()
    out[..., 0] += w * r[..., 1]
    out[..., 1] -= w * r[..., 0]
    return out


def ecef_velocity_from_eci(r_eci: ArrayLike, v_eci: ArrayLike, time_s: ArrayLike) -> FloatArray:
    """Earth-relative velocity [m/s] in ECEF components."""
    return eci_to_ecef(relative_velocity_eci(r_eci, v_eci), time_s)


def eci_velocity_from_ecef(
    r_ecef: ArrayLike, v_ecef: ArrayLike, time_s: ArrayLike
) -> tuple[FloatArray, FloatArray]:
    """ECEF position and Earth-relative velocity to ECI: (r_eci, v_eci = v_rel + omega x r)."""
    r_eci = ecef_to_eci(r_ecef, time_s)
    v_rel_eci = ecef_to_eci(v_ecef, time_s)
    w = EARTH_ROTATION_RATE_RAD_S
    v_eci = v_rel_eci.copy()
    v_eci[..., 0] -= w * r_eci[..., 1]
    v_eci[..., 1] += w * r_eci[..., 0]
    return r_eci, v_eci


# --- Geodesy (WGS-84) ---------------------------------------------------------------------------


def geodetic_to_ecef(lat_rad: ArrayLike, lon_rad: ArrayLike, alt_m: ArrayLike) -> FloatArray:
    """WGS-84 geodetic latitude/longitude [rad] and ellipsoidal height [m] to ECEF position [m]."""
    lat = np.asarray(lat_rad, dtype=float)
    lon = np.asarray(lon_rad, dtype=float)
    alt = np.asarray(alt_m, dtype=float)
    sin_lat = np.sin(lat)
    prime_vertical = EARTH_EQUATORIAL_RADIUS_M / np.sqrt(1.0 - EARTH_ECCENTRICITY_SQ * sin_lat**2)
    horizontal = (prime_vertical + alt) * np.cos(lat)
    return np.stack(
        [
            horizontal * np.cos(lon),
            horizontal * np.sin(lon),
            (prime_vertical * (1.0 - EARTH_ECCENTRICITY_SQ) + alt) * sin_lat,
        ],
        axis=-1,
    )


def ecef_to_geodetic(r_ecef: ArrayLike) -> tuple[FloatArray, FloatArray, FloatArray]:
    """ECEF position [m] to WGS-84 (geodetic latitude [rad], longitude [rad], height [m]).

    Bowring's parametric-latitude iteration, three fixed passes (no data-dependent loop): the
    result converges to well below 1 mm from the centre of the Earth out beyond GEO (tested).
    Valid at the poles; longitude is 0 on the polar axis.
    """
    r = np.asarray(r_ecef, dtype=np.float64)
    batch = r.shape[:-1]
    m = math.prod(batch)
    lat, lon, alt = np.empty(m), np.empty(m), np.empty(m)
    _geodetic_kernel(_rows(r, (3,)), lat, lon, alt)
    return _shaped(lat, batch), _shaped(lon, batch), _shaped(alt, batch)


def geodetic_from_eci(
    r_eci: ArrayLike, time_s: ArrayLike
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """WGS-84 (geodetic latitude [rad], longitude [rad], height [m]) of an ECI position [m] at
    time_s [s]: ``ecef_to_geodetic(eci_to_ecef(r_eci, time_s))`` in one compiled pass."""
    r = np.asarray(r_eci, dtype=np.float64)
    t = np.asarray(time_s, dtype=np.float64)
    batch = _batch(r.shape[:-1], t.shape)
    m = math.prod(batch)
    lat, lon, alt = np.empty(m), np.empty(m), np.empty(m)
    _eci_geodetic_kernel(_fit(r, batch, (3,)), _fit(t, batch, ()), lat, lon, alt)
    return _shaped(lat, batch), _shaped(lon, batch), _shaped(alt, batch)


def geocentric_latitude(r: ArrayLike) -> FloatArray:
    """Geocentric latitude [rad] of a position in ECI or ECEF (Z north): atan2(z, hypot(x, y))."""
    r = np.asarray(r, dtype=float)
    return cast(FloatArray, np.arctan2(r[..., 2], np.hypot(r[..., 0], r[..., 1])))


def great_circle_arrival_azimuth_rad(
    from_latitude_rad: float,
    from_longitude_rad: float,
    to_latitude_rad: float,
    to_longitude_rad: float,
) -> float:
    """Azimuth [rad, from north toward east, (-pi, pi]] with which the great circle from the
    first point arrives at the second, on a sphere (the latitudes taken as given): the bearing
    from the second point back to the first, plus pi."""
    dlon = from_longitude_rad - to_longitude_rad
    back = math.atan2(
        math.sin(dlon) * math.cos(from_latitude_rad),
        math.cos(to_latitude_rad) * math.sin(from_latitude_rad)
        - math.sin(to_latitude_rad) * math.cos(from_latitude_rad) * math.cos(dlon),
    )
    return math.atan2(-math.sin(back), -math.cos(back))


def ned_from_ecef_matrix(lat_rad: ArrayLike, lon_rad: ArrayLike) -> FloatArray:
    """Geodetic north-east-down from ECEF rotation at geodetic latitude/longitude [rad]."""
    lat = np.asarray(lat_rad, dtype=float)
    lon = np.asarray(lon_rad, dtype=float)
    sl, cl = np.sin(lat), np.cos(lat)
    so, co = np.sin(lon), np.cos(lon)
    return _stack_matrix(
        [[-sl * co, -sl * so, cl], [-so, co, np.zeros_like(sl)], [-cl * co, -cl * so, -sl]],
        np.broadcast_shapes(np.shape(sl), np.shape(so)),
    )


def velocity_ned(r_eci: ArrayLike, v_eci: ArrayLike, time_s: ArrayLike) -> FloatArray:
    """Earth-relative velocity [m/s] in the geodetic NED frame (NESC ``feVelocity`` outputs)."""
    r_ecef = eci_to_ecef(r_eci, time_s)
    lat, lon, _ = ecef_to_geodetic(r_ecef)
    return _matvec(ned_from_ecef_matrix(lat, lon), ecef_velocity_from_eci(r_eci, v_eci, time_s))


def eci_velocity_from_ned(
    lat_rad: ArrayLike, lon_rad: ArrayLike, alt_m: ArrayLike, v_ned: ArrayLike, time_s: ArrayLike
) -> tuple[FloatArray, FloatArray]:
    """Geodetic position and Earth-relative NED velocity to ECI (position [m], velocity [m/s])."""
    r_ecef = geodetic_to_ecef(lat_rad, lon_rad, alt_m)
    v_ecef = np.einsum(
        "...ji,...j->...i", ned_from_ecef_matrix(lat_rad, lon_rad), np.asarray(v_ned, dtype=float)
    )
    return eci_velocity_from_ecef(r_ecef, v_ecef, time_s)


# --- Paper Eq. 1-4 chain ------------------------------------------------------------------------


def local_from_eci_matrix(r_eci: ArrayLike, time_s: ArrayLike | None = None) -> FloatArray:
    """Local geocentric north-east-down from ECI matrix (paper Eq. 2/3 re-derived for Z north).

    With geocentric latitude phi and inertial longitude lam = longitude + omega t (= atan2(y, x) of
    the ECI position), the rows are north = (-sin phi cos lam, -sin phi sin lam, cos phi),
    east = (-sin lam, cos lam, 0), down = (-cos phi cos lam, -cos phi sin lam, -sin phi).
    The frame depends on the ECI position only; ``time_s`` is accepted for call symmetry with
    the paper's Eq. 3 (B = theta_L0 - theta_L - omega t) and does not change the result.
    """
    del time_s
    r = np.asarray(r_eci, dtype=np.float64)
    batch = r.shape[:-1]
    out = np.empty((math.prod(batch), 3, 3))
    _local_kernel(_rows(r, (3,)), out)
    return out.reshape((*batch, 3, 3))


def wind_from_local_matrix(gamma: ArrayLike, psi: ArrayLike, sigma: ArrayLike) -> FloatArray:
    """Wind-from-local-geocentric matrix, paper Eq. 1 (gamma flight path, psi heading, sigma bank).

    Element (3, 2) is printed in the paper as cos(psi) sin(sigma) + ...; the orthonormal matrix
    (and the standard yaw-pitch-roll sequence psi, gamma, sigma the equation is) needs
    -cos(psi) sin(sigma) + sin(gamma) sin(psi) cos(sigma), which is used here.
    """
    g = np.asarray(gamma, dtype=float)
    p = np.asarray(psi, dtype=float)
    s = np.asarray(sigma, dtype=float)
    shape = np.broadcast_shapes(g.shape, p.shape, s.shape)
    cg, sg, cp, sp, cs, ss = np.cos(g), np.sin(g), np.cos(p), np.sin(p), np.cos(s), np.sin(s)
    return _stack_matrix(
        [
            [cg * cp, cg * sp, -sg],
            [-sp * cs + sg * cp * ss, cp * cs + sg * sp * ss, cg * ss],
            [sp * ss + sg * cp * cs, -cp * ss + sg * sp * cs, cg * cs],
        ],
        shape,
    )


def wind_from_body_matrix(alpha: ArrayLike, beta: ArrayLike) -> FloatArray:
    """Wind-from-body matrix of paper Eq. 4 (alpha angle of attack, beta sideslip), exactly."""
    a = np.asarray(alpha, dtype=float)
    b = np.asarray(beta, dtype=float)
    shape = np.broadcast_shapes(a.shape, b.shape)
    ca, sa, cb, sb = np.cos(a), np.sin(a), np.cos(b), np.sin(b)
    return _stack_matrix(
        [
            [ca * cb, sb, sa * cb],
            [-sb * ca, cb, -sb * sa],
            [-sa, np.zeros_like(ca * cb), ca],
        ],
        shape,
    )


def body_from_eci_matrix(
    alpha: ArrayLike,
    beta: ArrayLike,
    sigma: ArrayLike,
    gamma: ArrayLike,
    psi: ArrayLike,
    r_eci: ArrayLike,
    time_s: ArrayLike | None = None,
) -> FloatArray:
    """The paper's E (Eq. 40-43 input): body-from-ECI = (Eq. 4)^T (Eq. 1) (Eq. 2/3)."""
    del time_s
    angles = [np.asarray(x, dtype=np.float64) for x in (alpha, beta, sigma, gamma, psi)]
    r = np.asarray(r_eci, dtype=np.float64)
    batch = _batch(*(a.shape for a in angles), r.shape[:-1])
    packed = np.stack(np.broadcast_arrays(*angles), axis=-1) if batch else np.array(angles)
    out = np.empty((math.prod(batch), 3, 3))
    _body_from_eci_kernel(_fit(packed, batch, (5,)), _fit(r, batch, (3,)), out)
    return out.reshape((*batch, 3, 3))


def flight_path_state(
    r_eci: ArrayLike, v_eci: ArrayLike, time_s: ArrayLike | None = None
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """(speed relative to the atmosphere [m/s], flight-path angle gamma [rad], heading psi [rad]).

    gamma is positive up and psi measured from geocentric north toward east, both in the local
    geocentric frame of :func:`local_from_eci_matrix`, with the velocity relative to the rotating
    atmosphere (v - omega x r). psi lies in (-pi, pi].
    """
    del time_s
    r = np.asarray(r_eci, dtype=np.float64)
    v = np.asarray(v_eci, dtype=np.float64)
    batch = _batch(r.shape[:-1], v.shape[:-1])
    m = math.prod(batch)
    speed, gamma, psi = np.empty(m), np.empty(m), np.empty(m)
    _flight_path_kernel(_fit(r, batch, (3,)), _fit(v, batch, (3,)), speed, gamma, psi)
    return _shaped(speed, batch), _shaped(gamma, batch), _shaped(psi, batch)


def aerodynamic_angles(
    body_from_eci: ArrayLike, r_eci: ArrayLike, v_eci: ArrayLike, time_s: ArrayLike | None = None
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """(alpha, beta, sigma) [rad] from an attitude, inverting the chain of Eq. 1-4.

    The relative velocity in body axes is V (cos a cos b, sin b, sin a cos b) by Eq. 4, so
    alpha = atan2(v_z, v_x) in (-pi, pi] and beta = asin(v_y / V) in [-pi/2, pi/2]. The bank angle
    follows from the wind-from-local matrix M = (Eq. 4) E (Eq. 2)^T, whose third column is
    (-sin g, cos g sin s, cos g cos s) by Eq. 1: sigma = atan2(M[1, 2], M[2, 2]) (undefined only
    for vertical flight, cos gamma = 0).
    """
    del time_s
    E = np.asarray(body_from_eci, dtype=np.float64)
    r = np.asarray(r_eci, dtype=np.float64)
    v = np.asarray(v_eci, dtype=np.float64)
    batch = _batch(E.shape[:-2], r.shape[:-1], v.shape[:-1])
    m = math.prod(batch)
    alpha, beta, sigma = np.empty(m), np.empty(m), np.empty(m)
    _aero_angles_kernel(
        _fit(E, batch, (3, 3)), _fit(r, batch, (3,)), _fit(v, batch, (3,)), alpha, beta, sigma
    )
    return _shaped(alpha, batch), _shaped(beta, batch), _shaped(sigma, batch)
