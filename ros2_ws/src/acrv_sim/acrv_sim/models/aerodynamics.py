"""Aerodynamics of the Apollo-shaped ACRV capsule (modified Newtonian) and a constant-coefficient model.

Geometry (meridian profile, x from the heat-shield vertex toward the apex, r radial; sources in
docs/design.md, Vehicle and aerodynamics): spherical heat shield of radius 1.2 D = 5.4 m, toroidal
shoulder of radius 0.05 D = 0.225 m reaching the maximum radius D/2 = 2.25 m, aft cone of 33 deg
half angle tangent to the shoulder, closed by a flat apex disc of radius 0.15 D (the aft body is
shadowed at entry attitudes; it only matters for total angles of attack below about 60 deg).

Modified Newtonian flow: Cp = Cp_max (v_hat . n)^2 on surface elements whose outward normal n
faces the oncoming air (v_hat . n > 0, v_hat the vehicle velocity relative to the air), Cp = 0 in
the shadow. The pressure force and its moment about the vertex are integrated numerically over
the surface once (:func:`build_newtonian_table`; the default geometry's table is checked in as
``data/newtonian_capsule_table.csv``, written by ``python -m acrv_sim.models.aerodynamics``) versus the total angle of attack
alpha_T = angle between body +x and v_hat, 0..180 deg every 0.25 deg. Mach independent
(hypersonic limit). At run time the coefficients are interpolated and the moment is transferred
to the actual centre of mass.

Body axes (paper): x along the symmetry axis toward the apex, the pitch plane of paper Eq. 4 is
x-z (v_hat = (cos a cos b, sin b, sin a cos b)), so the trim-producing centre-of-mass offset lies
on the z axis. With z_cg > 0 the capsule trims at alpha = +160 deg with the lift along -Z_A
(positive L/D) as the wind frame of Eq. 1/4 requires.

Lift scale (Monte Carlo L/D dispersion independent of trim): the force component normal to the
airflow (lift, and side force at sideslip) is multiplied by k, the component along it (drag) is
not, so L/D scales by k at any attitude; the static moment is computed from the unscaled force,
so the trim angle of attack does not move (trim is dispersed separately, via the centre of mass).
:func:`scale_lift`, ``lift_scale`` of :func:`capsule_aero`, kernel parameter ``P_LIFT_SCALE``.

Damping moments (per body axis i): M_i = q S l_i C_i (w_i l_i / 2V) = 1/4 rho V S l_i^2 C_i w_i,
the NESC convention (roll/yaw with span b, pitch with chord c). ACRV default: l = D for all axes,
Cmq = Cnr = -0.1 per rad (order of magnitude of hypersonic capsule pitch damping, our choice;
not fitted to a particular data set), Clp = 0 (axisymmetric body).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path
from typing import NamedTuple

import numpy as np
from numpy.typing import ArrayLike, NDArray

from acrv_gnc.constants import (
    AFT_CONE_HALF_ANGLE_RAD,
    HEAT_SHIELD_RADIUS_M,
    NEWTONIAN_CP_MAX,
    SHOULDER_RADIUS_M,
    VEHICLE_DIAMETER_M,
    VEHICLE_REFERENCE_AREA_M2,
)

FloatArray = NDArray[np.float64]

DEFAULT_X_CG_FROM_VERTEX_M = 0.265 * VEHICLE_DIAMETER_M
TRIM_ALPHA_RAD = math.radians(160.0)
TABLE_STEP_RAD = math.radians(0.25)
TABLE_PATH = Path(__file__).with_name("data") / "newtonian_capsule_table.csv"


@dataclass(frozen=True)
class CapsuleGeometry:
    """Axisymmetric Apollo-type capsule (metres, radians)."""

    diameter_m: float = VEHICLE_DIAMETER_M
    heat_shield_radius_m: float = HEAT_SHIELD_RADIUS_M
    shoulder_radius_m: float = SHOULDER_RADIUS_M
    cone_half_angle_rad: float = AFT_CONE_HALF_ANGLE_RAD
    apex_radius_m: float = 0.15 * VEHICLE_DIAMETER_M
    cp_max: float = NEWTONIAN_CP_MAX

    @property
    def reference_area_m2(self) -> float:
        return math.pi * (0.5 * self.diameter_m) ** 2


class NewtonianTable(NamedTuple):
    """Coefficients per unit q S (forces) and q S D (moment about the heat-shield vertex).

    Sampled at alpha_T = k * step_rad, flow in the body x-z plane (v_hat = (cos aT, 0, sin aT)):
    cx = F_x / (q S), cz = F_z / (q S), cm_vertex = M_y(vertex) / (q S D).
    """

    step_rad: float
    cx: FloatArray
    cz: FloatArray
    cm_vertex: FloatArray


def _surface_elements(
    geometry: CapsuleGeometry, n_meridian: int = 600, n_azimuth: int = 360
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Midpoint surface panels: positions (M, 3), outward normals (M, 3), areas (M,)."""
    rn, rs = geometry.heat_shield_radius_m, geometry.shoulder_radius_m
    r_max = 0.5 * geometry.diameter_m
    theta_c = 0.5 * math.pi + geometry.cone_half_angle_rad  # normal angle on the cone
    theta_1 = math.asin((r_max - rs) / (rn - rs))  # sphere/toroid tangency
    x_t = rn - (rn - rs) * math.cos(theta_1)
    r_t = r_max - rs
    x_c0 = x_t - rs * math.cos(theta_c)
    r_c0 = r_t + rs * math.sin(theta_c)
    cone_length = (r_c0 - geometry.apex_radius_m) / math.sin(geometry.cone_half_angle_rad)
    x_apex = x_c0 + cone_length * math.cos(geometry.cone_half_angle_rad)

    # (x, r, n_x, n_r, ds) along the meridian, split by arc length.
    lengths = [rn * theta_1, rs * (theta_c - theta_1), cone_length, geometry.apex_radius_m]
    counts = [max(8, round(n_meridian * length / sum(lengths))) for length in lengths]
    parts = []
    u = (np.arange(counts[0]) + 0.5) / counts[0]
    th = theta_1 * u
    parts.append(
        (rn * (1 - np.cos(th)), rn * np.sin(th), -np.cos(th), np.sin(th), lengths[0] / counts[0])
    )
    th = theta_1 + (theta_c - theta_1) * (np.arange(counts[1]) + 0.5) / counts[1]
    parts.append(
        (
            x_t - rs * np.cos(th),
            r_t + rs * np.sin(th),
            -np.cos(th),
            np.sin(th),
            lengths[1] / counts[1],
        )
    )
    s = cone_length * (np.arange(counts[2]) + 0.5) / counts[2]
    ca, sa = math.cos(geometry.cone_half_angle_rad), math.sin(geometry.cone_half_angle_rad)
    parts.append(
        (
            x_c0 + s * ca,
            r_c0 - s * sa,
            np.full_like(s, sa),
            np.full_like(s, ca),
            lengths[2] / counts[2],
        )
    )
    r = geometry.apex_radius_m * (np.arange(counts[3]) + 0.5) / counts[3]
    parts.append(
        (np.full_like(r, x_apex), r, np.ones_like(r), np.zeros_like(r), lengths[3] / counts[3])
    )

    x = np.concatenate([p[0] for p in parts])
    rad = np.concatenate([p[1] for p in parts])
    nx = np.concatenate([p[2] for p in parts])
    nr = np.concatenate([p[3] for p in parts])
    ds = np.concatenate([np.full(p[0].size, p[4]) for p in parts])
    phi = 2 * math.pi * (np.arange(n_azimuth) + 0.5) / n_azimuth
    cphi, sphi = np.cos(phi)[None, :], np.sin(phi)[None, :]
    pos = np.stack(
        np.broadcast_arrays(x[:, None], rad[:, None] * cphi, rad[:, None] * sphi), axis=-1
    ).reshape(-1, 3)
    nrm = np.stack(
        np.broadcast_arrays(nx[:, None], nr[:, None] * cphi, nr[:, None] * sphi), axis=-1
    ).reshape(-1, 3)
    area = np.broadcast_to((rad * ds)[:, None] * (2 * math.pi / n_azimuth), (x.size, n_azimuth))
    return pos, nrm, area.reshape(-1)


def newtonian_coefficients(
    alpha_total_rad: ArrayLike, geometry: CapsuleGeometry = CapsuleGeometry()
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Direct surface integration: (cx, cz, cm_vertex) at total angles of attack [rad]."""
    pos, nrm, area = _surface_elements(geometry)
    a = np.atleast_1d(np.asarray(alpha_total_rad, dtype=float))
    v_hat = np.stack([np.cos(a), np.zeros_like(a), np.sin(a)], axis=-1)
    cos_incidence = nrm @ v_hat.T  # (M, A)
    cp = geometry.cp_max * np.where(cos_incidence > 0.0, cos_incidence, 0.0) ** 2
    weights = cp * area[:, None] / geometry.reference_area_m2
    force = -np.einsum("ma,mi->ai", weights, nrm)  # per q S
    moment = -np.einsum("ma,mi->ai", weights, np.cross(pos, nrm)) / geometry.diameter_m
    return force[:, 0], force[:, 2], moment[:, 1]


def build_newtonian_table(geometry: CapsuleGeometry = CapsuleGeometry()) -> NewtonianTable:
    """Integrate the Newtonian pressure for alpha_T = 0..180 deg every 0.25 deg (about 6 s)."""
    alpha = np.arange(0.0, 720.5) * TABLE_STEP_RAD
    cx, cz, cm = [], [], []
    for chunk in np.array_split(alpha, 16):
        fx, fz, my = newtonian_coefficients(chunk, geometry)
        cx.append(fx)
        cz.append(fz)
        cm.append(my)
    return NewtonianTable(
        TABLE_STEP_RAD, np.concatenate(cx), np.concatenate(cz), np.concatenate(cm)
    )


def write_newtonian_table(path: Path = TABLE_PATH) -> None:
    """Build the default-geometry table and write it as CSV (``python -m ...aerodynamics``)."""
    table = build_newtonian_table()
    alpha_deg = np.degrees(np.arange(table.cx.size) * table.step_rad)
    header = (
        "Modified-Newtonian ACRV capsule, default CapsuleGeometry, made by "
        "acrv_sim.models.aerodynamics.write_newtonian_table\n"
        "alpha_total_deg,cx,cz,cm_vertex"
    )
    data = np.column_stack([alpha_deg, table.cx, table.cz, table.cm_vertex])
    np.savetxt(path, data, delimiter=",", header=header, fmt="%.12g")


@lru_cache(maxsize=1)
def newtonian_table() -> NewtonianTable:
    """The checked-in table of the default geometry (data/newtonian_capsule_table.csv), cached."""
    data = np.loadtxt(TABLE_PATH, delimiter=",", comments="#")
    step = math.radians(float(data[1, 0] - data[0, 0]))
    return NewtonianTable(step, data[:, 1].copy(), data[:, 2].copy(), data[:, 3].copy())


def _interp(table: NewtonianTable, alpha_total: FloatArray) -> tuple[FloatArray, ...]:
    position = np.clip(alpha_total / table.step_rad, 0.0, table.cx.size - 1.0)
    i = np.minimum(np.floor(position).astype(np.intp), table.cx.size - 2)
    f = position - i
    return tuple(c[i] + f * (c[i + 1] - c[i]) for c in (table.cx, table.cz, table.cm_vertex))


def trim_cg_z(
    x_cg_from_vertex_m: float = DEFAULT_X_CG_FROM_VERTEX_M,
    trim_alpha_rad: float = TRIM_ALPHA_RAD,
    geometry: CapsuleGeometry = CapsuleGeometry(),
) -> float:
    """Centre-of-mass z offset [m] that makes Cm = 0 at trim_alpha_rad for the given x_cg."""
    fx, fz, my = (float(c[0]) for c in newtonian_coefficients(trim_alpha_rad, geometry))
    # M_y(cg) = M_y(vertex) - (z_cg F_x - x_cg F_z) = 0.
    return (my * geometry.diameter_m + x_cg_from_vertex_m * fz) / fx


DEFAULT_Z_CG_M = trim_cg_z()


class AeroResult(NamedTuple):
    """Aerodynamic force [N] and moment about the centre of mass [N m], body axes (N, 3)."""

    force_body: FloatArray
    moment_body: FloatArray


def _transverse_unit(v_hat: FloatArray) -> tuple[FloatArray, FloatArray]:
    """sin(alpha_T) and the unit transverse direction (0, v_y, v_z)/sin(alpha_T) (z if none)."""
    sin_total = np.hypot(v_hat[..., 1], v_hat[..., 2])
    safe = np.where(sin_total > 1e-12, sin_total, 1.0)
    t = np.zeros_like(v_hat)
    t[..., 1] = np.where(sin_total > 1e-12, v_hat[..., 1] / safe, 0.0)
    t[..., 2] = np.where(sin_total > 1e-12, v_hat[..., 2] / safe, 1.0)
    return sin_total, t


def damping_moment(
    density_kg_m3: ArrayLike,
    airspeed_m_s: ArrayLike,
    angular_velocity_body: ArrayLike,
    reference_area_m2: ArrayLike,
    damping_lengths_m: ArrayLike,
    damping_derivatives: ArrayLike,
) -> FloatArray:
    """M_i = 1/4 rho V S l_i^2 C_i w_i [N m] (C = (Clp, Cmq, Cnr), rates w.r.t. inertial)."""
    rho = np.asarray(density_kg_m3, dtype=float)[..., None]
    v = np.asarray(airspeed_m_s, dtype=float)[..., None]
    s = np.asarray(reference_area_m2, dtype=float)[..., None]
    lengths = np.asarray(damping_lengths_m, dtype=float)
    return (
        0.25
        * rho
        * v
        * s
        * lengths**2
        * np.asarray(damping_derivatives)
        * np.asarray(angular_velocity_body)
    )


def scale_lift(force_body: ArrayLike, v_hat_body: ArrayLike, lift_scale: ArrayLike) -> FloatArray:
    """Force (..., 3) with its component normal to the unit airflow v_hat multiplied by lift_scale
    (lift and side force; the drag component along v_hat unchanged)."""
    f = np.asarray(force_body, dtype=float)
    v_hat = np.asarray(v_hat_body, dtype=float)
    k = np.asarray(lift_scale, dtype=float)[..., None]
    along = np.einsum("...i,...i->...", f, v_hat)[..., None] * v_hat
    return along + k * (f - along)


def capsule_aero(
    v_air_body: ArrayLike,
    density_kg_m3: ArrayLike,
    angular_velocity_body: ArrayLike,
    cg_from_vertex_m: ArrayLike = (DEFAULT_X_CG_FROM_VERTEX_M, 0.0, DEFAULT_Z_CG_M),
    reference_area_m2: float = VEHICLE_REFERENCE_AREA_M2,
    reference_length_m: float = VEHICLE_DIAMETER_M,
    damping_derivatives: ArrayLike = (0.0, -0.1, -0.1),
    table: NewtonianTable | None = None,
    lift_scale: ArrayLike = 1.0,
) -> AeroResult:
    """Newtonian capsule force and moment about the centre of mass (paper M_a), body axes.

    v_air_body: vehicle velocity relative to the air in body axes [m/s], (3,) or (N, 3).
    cg_from_vertex_m: centre of mass in geometry axes (origin at the heat-shield vertex, axes
    parallel to the body axes) [m]. lift_scale: :func:`scale_lift` on the force (not on the
    moment, which stays that of the unscaled force: trim unchanged).
    """
    tab = newtonian_table() if table is None else table
    v = np.asarray(v_air_body, dtype=float)
    rho = np.asarray(density_kg_m3, dtype=float)
    speed = np.linalg.norm(v, axis=-1)
    v_hat = v / np.where(speed > 0.0, speed, 1.0)[..., None]
    alpha_total = np.arccos(np.clip(v_hat[..., 0], -1.0, 1.0))
    _, t = _transverse_unit(v_hat)
    cx, ct, cm = _interp(tab, alpha_total)
    qs = 0.5 * rho * speed**2 * reference_area_m2
    force = qs[..., None] * (cx[..., None] * np.array([1.0, 0.0, 0.0]) + ct[..., None] * t)
    pitch_axis = np.stack([np.zeros_like(cx), t[..., 2], -t[..., 1]], axis=-1)
    moment_vertex = (qs * reference_length_m * cm)[..., None] * pitch_axis
    cg = np.asarray(cg_from_vertex_m, dtype=float)
    moment = moment_vertex - np.cross(np.broadcast_to(cg, force.shape), force)
    moment = moment + damping_moment(
        rho,
        speed,
        angular_velocity_body,
        reference_area_m2,
        np.full(3, reference_length_m),
        damping_derivatives,
    )
    if np.any(np.asarray(lift_scale) != 1.0):
        force = scale_lift(force, v_hat, lift_scale)
    return AeroResult(force, moment)


def constant_coefficient_aero(
    v_air_body: ArrayLike,
    density_kg_m3: ArrayLike,
    angular_velocity_body: ArrayLike,
    drag_coefficient: ArrayLike,
    lift_coefficient: ArrayLike,
    reference_area_m2: ArrayLike,
    damping_lengths_m: ArrayLike = (0.0, 0.0, 0.0),
    damping_derivatives: ArrayLike = (0.0, 0.0, 0.0),
) -> AeroResult:
    """Constant CD, CL (lift along -Z_A of Eq. 4, i.e. (sin a, 0, -cos a) in body), no static moment.

    Damping moments as in :func:`damping_moment` (the NESC tumbling-brick case uses them).
    """
    v = np.asarray(v_air_body, dtype=float)
    rho = np.asarray(density_kg_m3, dtype=float)
    speed = np.linalg.norm(v, axis=-1)
    v_hat = v / np.where(speed > 0.0, speed, 1.0)[..., None]
    alpha = np.arctan2(v_hat[..., 2], v_hat[..., 0])
    lift_dir = np.stack([np.sin(alpha), np.zeros_like(alpha), -np.cos(alpha)], axis=-1)
    # Lift is perpendicular to v only for beta = 0; remove the along-velocity part in general.
    lift_dir = lift_dir - np.einsum("...i,...i->...", lift_dir, v_hat)[..., None] * v_hat
    lift_norm = np.linalg.norm(lift_dir, axis=-1)
    lift_dir = lift_dir / np.where(lift_norm > 0.0, lift_norm, 1.0)[..., None]
    qs = 0.5 * rho * speed**2 * np.asarray(reference_area_m2, dtype=float)
    force = qs[..., None] * (
        -np.asarray(drag_coefficient, dtype=float)[..., None] * v_hat
        + np.asarray(lift_coefficient, dtype=float)[..., None] * lift_dir
    )
    moment = damping_moment(
        rho, speed, angular_velocity_body, reference_area_m2, damping_lengths_m, damping_derivatives
    )
    return AeroResult(force, moment)


def lift_drag(force_body: ArrayLike, v_air_body: ArrayLike) -> tuple[FloatArray, FloatArray]:
    """(lift, drag) [N] of a body-axis force: drag opposite v, lift along -Z_A (Eq. 4, any beta)."""
    f = np.asarray(force_body, dtype=float)
    v = np.asarray(v_air_body, dtype=float)
    v_hat = v / np.linalg.norm(v, axis=-1)[..., None]
    alpha = np.arctan2(v_hat[..., 2], v_hat[..., 0])
    minus_z_a = np.stack([np.sin(alpha), np.zeros_like(alpha), -np.cos(alpha)], axis=-1)
    return np.einsum("...i,...i->...", f, minus_z_a), -np.einsum("...i,...i->...", f, v_hat)


if __name__ == "__main__":
    write_newtonian_table()
