"""Frames, geodesy and the paper's direction-cosine chain (Eq. 1-4), batch-capable.

Conventions (docs/conventions.md): ECI has Z toward the north pole and coincides with ECEF at
t = 0; ECEF = Rz(omega t) ECI. The local geocentric frame (paper's Xg, Yg, Zg) is
north-east-down about the geocentric radius. The wind frame follows paper Eq. 1 (gamma, psi,
sigma), the body frame paper Eq. 4 (alpha, beta). All angles in radians, lengths in metres.

Shapes: vectors (3,) or (N, 3), angles () or (N,), matrices (3, 3) or (N, 3, 3). A matrix named
``a_from_b`` maps components in frame b to components in frame a: ``v_a = a_from_b @ v_b``.
"""

from __future__ import annotations

import numpy as np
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


def _stack_matrix(rows: list[list[FloatArray | float]], shape: tuple[int, ...]) -> FloatArray:
    """Assemble a (..., 3, 3) matrix from nine broadcastable element arrays."""
    out = np.empty((*shape, 3, 3))
    for i in range(3):
        for j in range(3):
            out[..., i, j] = rows[i][j]
    return out


def _matvec(matrix: FloatArray, vector: FloatArray) -> FloatArray:
    return np.einsum("...ij,...j->...i", matrix, vector)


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
    return np.einsum(
        "...ji,...j->...i", eci_to_ecef_matrix(time_s), np.asarray(r_ecef, dtype=float)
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
    r = np.asarray(r_ecef, dtype=float)
    x, y, z = r[..., 0], r[..., 1], r[..., 2]
    a, b = EARTH_EQUATORIAL_RADIUS_M, EARTH_POLAR_RADIUS_M
    e2, ep2 = EARTH_ECCENTRICITY_SQ, EARTH_SECOND_ECCENTRICITY_SQ
    p = np.hypot(x, y)
    lon = np.arctan2(y, x)
    # Reduced (parametric) latitude start value, then Bowring updates.
    beta = np.arctan2(a * z, b * p)
    lat = beta
    for _ in range(3):
        lat = np.arctan2(z + ep2 * b * np.sin(beta) ** 3, p - e2 * a * np.cos(beta) ** 3)
        beta = np.arctan2((1.0 - EARTH_ECCENTRICITY_SQ) ** 0.5 * np.sin(lat), np.cos(lat))
    sin_lat, cos_lat = np.sin(lat), np.cos(lat)
    prime_vertical = a / np.sqrt(1.0 - e2 * sin_lat**2)
    # Height formula well conditioned at every latitude (pole included).
    alt = p * cos_lat + z * sin_lat - a * a / prime_vertical
    return lat, lon, alt


def geocentric_latitude(r: ArrayLike) -> FloatArray:
    """Geocentric latitude [rad] of a position in ECI or ECEF (Z north): atan2(z, hypot(x, y))."""
    r = np.asarray(r, dtype=float)
    return np.arctan2(r[..., 2], np.hypot(r[..., 0], r[..., 1]))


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
    r = np.asarray(r_eci, dtype=float)
    p = np.hypot(r[..., 0], r[..., 1])
    radius = np.sqrt(p**2 + r[..., 2] ** 2)
    sin_phi, cos_phi = r[..., 2] / radius, p / radius
    safe_p = np.where(p > 0.0, p, 1.0)
    cos_lam = np.where(p > 0.0, r[..., 0] / safe_p, 1.0)
    sin_lam = np.where(p > 0.0, r[..., 1] / safe_p, 0.0)
    return _stack_matrix(
        [
            [-sin_phi * cos_lam, -sin_phi * sin_lam, cos_phi],
            [-sin_lam, cos_lam, np.zeros_like(p)],
            [-cos_phi * cos_lam, -cos_phi * sin_lam, -sin_phi],
        ],
        np.shape(p),
    )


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
    wind_from_body = wind_from_body_matrix(alpha, beta)
    return np.einsum(
        "...ji,...jk,...kl->...il",
        wind_from_body,
        wind_from_local_matrix(gamma, psi, sigma),
        local_from_eci_matrix(r_eci, time_s),
    )


def flight_path_state(
    r_eci: ArrayLike, v_eci: ArrayLike, time_s: ArrayLike | None = None
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """(speed relative to the atmosphere [m/s], flight-path angle gamma [rad], heading psi [rad]).

    gamma is positive up and psi measured from geocentric north toward east, both in the local
    geocentric frame of :func:`local_from_eci_matrix`, with the velocity relative to the rotating
    atmosphere (v - omega x r). psi lies in (-pi, pi].
    """
    v_rel = relative_velocity_eci(r_eci, v_eci)
    v_local = _matvec(local_from_eci_matrix(r_eci, time_s), v_rel)
    horizontal = np.hypot(v_local[..., 0], v_local[..., 1])
    speed = np.sqrt(horizontal**2 + v_local[..., 2] ** 2)
    gamma = np.arctan2(-v_local[..., 2], horizontal)
    psi = np.arctan2(v_local[..., 1], v_local[..., 0])
    return speed, gamma, psi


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
    E = np.asarray(body_from_eci, dtype=float)
    v_rel = relative_velocity_eci(r_eci, v_eci)
    v_body = _matvec(E, v_rel)
    speed = np.linalg.norm(v_body, axis=-1)
    alpha = np.arctan2(v_body[..., 2], v_body[..., 0])
    beta = np.arcsin(np.clip(v_body[..., 1] / np.where(speed > 0.0, speed, 1.0), -1.0, 1.0))
    wind_from_body = wind_from_body_matrix(alpha, beta)
    local_from_eci = local_from_eci_matrix(r_eci, time_s)
    # Only the third column of M = W_b E L^T is needed: M[:, 2] = W_b E (down row of L).
    m_col = _matvec(wind_from_body, _matvec(E, local_from_eci[..., 2, :]))
    sigma = np.arctan2(m_col[..., 1], m_col[..., 2])
    return alpha, beta, sigma
