"""The simulated vehicle's RCS thrusters: the nominal layout of ``acrv_gnc.thrusters`` (what
the flight software assumes), dispersed per vehicle.

A dispersed vehicle's thrusters (Monte Carlo) come from :func:`thruster_tables`: per-vehicle, per-thruster
thrust scale factors s (thrust s F, mass flow s F / (Isp g0): Isp unchanged), thrust-direction
misalignments (two small rotations per thruster about the body axes ``MISALIGNMENT_AXES[k]``
perpendicular to its nominal direction) and the centre-of-mass offset from the nominal one (the
nozzles are fixed to the structure). A misaligned or unevenly scaled couple has a small net
force, so its torque about the centre of mass includes cross-axis terms and depends on where
the centre of mass is.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numpy.typing import ArrayLike, NDArray

from acrv_gnc.constants import RCS_ISP_S, STANDARD_GRAVITY_M_S2
from acrv_gnc.thrusters import (
    NUMBER_OF_THRUSTERS,
    THRUSTER_DIRECTION_BODY,
    THRUSTER_POSITION_BODY_M,
    THRUSTER_THRUST_N,
)

FloatArray = NDArray[np.float64]

#: (12, 2) body axes (0 x, 1 y, 2 z) of the two misalignment rotations of each thruster: the two
#: axes perpendicular to its nominal force direction, in increasing order (roll thrusters fire
#: along z -> rotations about x and y; pitch/yaw thrusters fire along x -> about y and z).
MISALIGNMENT_AXES: NDArray[np.int64] = np.array(
    [[a for a in range(3) if a != int(np.argmax(np.abs(d)))] for d in THRUSTER_DIRECTION_BODY],
    dtype=np.int64,
)
MISALIGNMENT_AXES.setflags(write=False)


class ThrusterTables(NamedTuple):
    """Per-vehicle thruster tables (body axes): force (N, 12, 3) [N], torque about the centre of
    mass (N, 12, 3) [N m], mass flow (N, 12) [kg/s] of each thruster when on."""

    force_body_n: FloatArray
    torque_body_n_m: FloatArray
    mass_flow_kg_s: FloatArray


def misaligned_directions(misalignment_rad: ArrayLike) -> FloatArray:
    """Unit force directions (..., 12, 3) of thrusters misaligned by angles (..., 12, 2) [rad].

    Thruster k's nominal direction d is rotated by the rotation vector
    w = a0 e[MISALIGNMENT_AXES[k, 0]] + a1 e[MISALIGNMENT_AXES[k, 1]] (w is perpendicular to d):
    d' = cos|w| d + sin|w| / |w| (w x d). Zero angles give the nominal directions exactly.
    """
    angles = np.asarray(misalignment_rad, dtype=float)
    if angles.shape[-2:] != (NUMBER_OF_THRUSTERS, 2):
        raise ValueError(f"misalignment_rad must have shape (..., 12, 2), got {angles.shape}")
    rotation = np.zeros((*angles.shape[:-1], 3))
    rows = np.arange(NUMBER_OF_THRUSTERS)
    rotation[..., rows, MISALIGNMENT_AXES[:, 0]] = angles[..., 0]
    rotation[..., rows, MISALIGNMENT_AXES[:, 1]] = angles[..., 1]
    theta = np.linalg.norm(rotation, axis=-1, keepdims=True)
    d = THRUSTER_DIRECTION_BODY
    return np.cos(theta) * d + np.sinc(theta / np.pi) * np.cross(rotation, d)


def thruster_tables(
    thrust_scale: ArrayLike | None = None,
    misalignment_rad: ArrayLike | None = None,
    cg_offset_m: ArrayLike | None = None,
    isp_s: float = RCS_ISP_S,
    batch_size: int = 1,
) -> ThrusterTables:
    """Force, torque and mass-flow tables of N dispersed vehicles (:class:`ThrusterTables`).

    thrust_scale (N, 12): thrust multiplier per thruster (default 1); misalignment_rad
    (N, 12, 2): see :func:`misaligned_directions` (default 0); cg_offset_m (N, 3): centre of mass
    minus the nominal one, body axes [m] (default 0; torques are taken about the actual centre of
    mass, the nozzles stay put). N from the arrays given, else batch_size. With every default the
    rows equal acrv_gnc.thrusters' THRUSTER_FORCE_BODY_N, THRUSTER_TORQUE_BODY_N_M and THRUSTER_THRUST_N /
    (isp_s g0) bit for bit.
    """
    given = [
        np.shape(a)[:1] for a in (thrust_scale, misalignment_rad, cg_offset_m) if a is not None
    ]
    n = int(given[0][0]) if given and given[0] else batch_size
    scale = np.ones((n, NUMBER_OF_THRUSTERS)) if thrust_scale is None else thrust_scale
    scale = np.asarray(scale, dtype=float)
    if scale.shape != (n, NUMBER_OF_THRUSTERS):
        raise ValueError(f"thrust_scale must have shape ({n}, 12), got {scale.shape}")
    if not np.all(np.isfinite(scale)) or np.any(scale < 0.0):
        raise ValueError("thrust_scale entries must be finite and >= 0")
    angles = np.zeros((n, NUMBER_OF_THRUSTERS, 2)) if misalignment_rad is None else misalignment_rad
    angles = np.asarray(angles, dtype=float)
    if angles.shape != (n, NUMBER_OF_THRUSTERS, 2) or not np.all(np.isfinite(angles)):
        raise ValueError(f"misalignment_rad must be finite, shape ({n}, 12, 2), got {angles.shape}")
    offset = np.zeros((n, 3)) if cg_offset_m is None else cg_offset_m
    offset = np.asarray(offset, dtype=float)
    if offset.shape != (n, 3) or not np.all(np.isfinite(offset)):
        raise ValueError(f"cg_offset_m must be finite, shape ({n}, 3), got {offset.shape}")
    thrust = THRUSTER_THRUST_N * scale
    force = misaligned_directions(angles) * thrust[..., None]
    lever = THRUSTER_POSITION_BODY_M - offset[:, None, :]
    torque = np.cross(lever, force)
    mass_flow = thrust / (isp_s * STANDARD_GRAVITY_M_S2)
    return ThrusterTables(
        np.ascontiguousarray(force), np.ascontiguousarray(torque), np.ascontiguousarray(mass_flow)
    )
