"""Onboard geometry and models of the guidance: target relations, energy, J2 gravity (numpy, batch).

All functions take ECI position r [m] and inertial velocity v [m/s] of shape (3,) or (N, 3) and the
time t [s] (ECEF = Rz(omega t) ECI, docs/conventions.md). The target is a fixed point on the
rotating Earth given by geodetic latitude/longitude; only its geocentric direction matters here.

Spherical-Earth relations on the unit vectors (ECEF): with the vehicle's geocentric unit vector
r_hat, the target's t_hat, the local north n and east e at the vehicle,

    central angle  theta = atan2(|r_hat x t_hat|, r_hat . t_hat),
    range to go    s = R_t theta                         (R_t = geocentric radius of the target),
    bearing        beta = atan2(e . t_hat, n . t_hat)    (from north toward east),
    heading error  dpsi = wrap(beta - psi)               (positive: target to the right),
    cross-range    c = -R_t asin(t_hat . h_hat),  h_hat = unit(r x v_rel)  (positive: target right
                   of the current ground-track plane).
"""

from __future__ import annotations

from typing import cast

import numpy as np
from numpy.typing import ArrayLike, NDArray

from acrv_gnc.constants import EARTH_EQUATORIAL_RADIUS_M, EARTH_GM_M3_S2, EARTH_J2
from acrv_gnc.frames import (
    ecef_to_geodetic,
    eci_to_ecef,
    geodetic_to_ecef,
    local_from_eci_matrix,
    relative_velocity_eci,
)

FloatArray = NDArray[np.float64]


def _dot(a: FloatArray, b: FloatArray) -> FloatArray:
    return cast(FloatArray, np.einsum("...i,...i->...", a, b))


def _unit(a: FloatArray) -> FloatArray:
    return a / np.sqrt(_dot(a, a))[..., None]


def wrap_angle(angle_rad: ArrayLike) -> FloatArray:
    """Wrap to (-pi, pi] [rad]."""
    a = np.asarray(angle_rad, dtype=float)
    return np.pi - np.mod(np.pi - a, 2.0 * np.pi)


def target_ecef(latitude_rad: float, longitude_rad: float) -> FloatArray:
    """Target position [m] on the WGS-84 ellipsoid (height 0), ECEF."""
    return geodetic_to_ecef(latitude_rad, longitude_rad, 0.0)


def specific_energy(r_eci: ArrayLike, v_eci: ArrayLike) -> FloatArray:
    """Scheduling energy E = |v_rel|^2 / 2 - mu / |r| [J/kg] (decreasing along the entry).

    Relative (Earth-fixed) speed, point-mass potential: monotonic wherever drag acts, independent
    of time, so density or L/D dispersions that stretch the timeline do not shift the schedule.
    """
    r = np.asarray(r_eci, dtype=float)
    v_rel = relative_velocity_eci(r, v_eci)
    return 0.5 * _dot(v_rel, v_rel) - EARTH_GM_M3_S2 / np.sqrt(_dot(r, r))


def gravity_j2_eci(r_eci: ArrayLike) -> FloatArray:
    """Onboard gravity model [m/s^2]: point mass + J2 (same formula as the plant, own code)."""
    r = np.asarray(r_eci, dtype=float)
    r2 = _dot(r, r)
    rad = np.sqrt(r2)
    zz = r[..., 2] ** 2 / r2
    k = 1.5 * EARTH_J2 * EARTH_EQUATORIAL_RADIUS_M**2 / r2
    base = -EARTH_GM_M3_S2 / (r2 * rad)
    scale = np.stack(
        [base * (1.0 + k * (1.0 - 5.0 * zz))] * 2 + [base * (1.0 + k * (3.0 - 5.0 * zz))], axis=-1
    )
    return cast(FloatArray, scale * r)


def target_relations(
    time_s: ArrayLike, r_eci: ArrayLike, v_eci: ArrayLike, target_position_ecef: ArrayLike
) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
    """(range_to_go [m], crossrange [m], heading_error [rad], heading [rad]) to the target.

    Formulas in the module docstring. Heading is psi of the relative velocity in the local
    geocentric frame (as acrv_gnc.frames.flight_path_state).
    """
    r = np.asarray(r_eci, dtype=float)
    t_ecef = np.asarray(target_position_ecef, dtype=float)
    r_ecef = eci_to_ecef(r, time_s)
    v_rel_ecef = eci_to_ecef(relative_velocity_eci(r, v_eci), time_s)
    r_hat = _unit(r_ecef)
    t_radius = np.sqrt(_dot(t_ecef, t_ecef))
    t_hat = t_ecef / t_radius
    cross = np.cross(r_hat, t_hat)
    theta = np.arctan2(np.sqrt(_dot(cross, cross)), _dot(r_hat, t_hat))
    range_to_go = t_radius * theta
    # local_from_eci_matrix depends only on the position, so it is local-from-ECEF here.
    local = local_from_eci_matrix(r_ecef)
    north, east = local[..., 0, :], local[..., 1, :]
    bearing = np.arctan2(_dot(east, t_hat), _dot(north, t_hat))
    heading = np.arctan2(_dot(east, v_rel_ecef), _dot(north, v_rel_ecef))
    heading_error = wrap_angle(bearing - heading)
    h_hat = _unit(np.cross(r_ecef, v_rel_ecef))
    crossrange = -t_radius * np.arcsin(np.clip(_dot(t_hat, h_hat), -1.0, 1.0))
    return range_to_go, crossrange, heading_error, heading


def altitude_geodetic(r_eci: ArrayLike) -> FloatArray:
    """Height above WGS-84 [m] (rotation about Z does not change it, so ECI works directly)."""
    return ecef_to_geodetic(np.asarray(r_eci, dtype=float))[2]


def horizontal_relations(
    time_s: ArrayLike, r_eci: ArrayLike, v_eci: ArrayLike, target_position_ecef: ArrayLike
) -> tuple[FloatArray, FloatArray]:
    """(target offset [m], relative velocity [m/s]) in the local horizontal plane, each (N, 2).

    Components (forward along the ground track, right of it); the offset is the chord to the
    target (flat-Earth over the last tens of km) projected on the vehicle's local horizontal.
    """
    r = np.asarray(r_eci, dtype=float)
    r_ecef = eci_to_ecef(r, time_s)
    v_rel_ecef = eci_to_ecef(relative_velocity_eci(r, v_eci), time_s)
    local = local_from_eci_matrix(r_ecef)
    north, east = local[..., 0, :], local[..., 1, :]
    d = np.asarray(target_position_ecef, dtype=float) - r_ecef
    vn, ve = _dot(north, v_rel_ecef), _dot(east, v_rel_ecef)
    heading = np.arctan2(ve, vn)
    fwd_n, fwd_e = np.cos(heading), np.sin(heading)
    dn, de = _dot(north, d), _dot(east, d)
    offset = np.stack([fwd_n * dn + fwd_e * de, -fwd_e * dn + fwd_n * de], axis=-1)
    velocity = np.stack([fwd_n * vn + fwd_e * ve, -fwd_e * vn + fwd_n * ve], axis=-1)
    return offset, velocity
