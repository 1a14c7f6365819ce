"""RCS thruster layout of the ACRV: 12 hydrazine thrusters as pure couples about the body axes.

Thruster k belongs to body axis ``THRUSTER_AXIS[k]`` (0 = x roll, 1 = y, 2 = z) and torque sign
``THRUSTER_SIGN[k]`` (+1 / -1). Indices: axis a, sign + -> thrusters 4a, 4a+1; sign - -> 4a+2, 4a+3.
Each pair is a couple (equal and opposite forces, zero net force) whose torque equals the paper's
per-axis amplitude E_x, E_y, E_z = 800, 200, 400 N m (Eq. 53-55), so a per-axis modulator state
-1 / 0 / +1 maps to real thrusters with :func:`thrusters_for_axis_states`.

Arrays (body axes, metres, relative to the nominal centre of mass; the forces are couples, so the
nominal torque does not depend on the reference point):
  THRUSTER_POSITION_BODY_M  (12, 3)   nozzle location
  THRUSTER_DIRECTION_BODY   (12, 3)   unit direction of the force ON THE VEHICLE
  THRUSTER_THRUST_N         (12,)     thrust when on
  THRUSTER_AXIS, THRUSTER_SIGN (12,)  which axis/sign the thruster serves
Isp = 225 s (hydrazine monopropellant, 220-230 s: docs/design.md, RCS).

These module constants are the NOMINAL layout (what the flight software assumes). A dispersed
vehicle's thrusters (Monte Carlo) come from :func:`thruster_tables`: per-vehicle, per-thruster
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

from acrv_gnc.constants import RCS_AXIS_TORQUE_N_M, RCS_ISP_S, STANDARD_GRAVITY_M_S2

FloatArray = NDArray[np.float64]

NUMBER_OF_THRUSTERS = 12
RCS_ISP = RCS_ISP_S

# Couple geometry per axis: lever half-separation [m] and thrust per thruster [N].
# roll: thrusters at y = +-2.0 m firing along +-z; y/z: axial thrusters at +-1.0 m off the axis.
_ROLL_ARM_M = 2.0
_TRANSVERSE_ARM_M = 1.0
_X_STATION_M = 0.8  # longitudinal station of the thruster ring (body axes, from the CG)


def _build_layout() -> tuple[FloatArray, FloatArray, FloatArray, NDArray[np.int64], FloatArray]:
    positions = np.zeros((12, 3))
    directions = np.zeros((12, 3))
    thrust = np.zeros(12)
    axis = np.repeat(np.arange(3), 4)
    sign = np.tile([1.0, 1.0, -1.0, -1.0], 3)
    ex, ey, ez = RCS_AXIS_TORQUE_N_M
    x0, arm, t_arm = _X_STATION_M, _ROLL_ARM_M, _TRANSVERSE_ARM_M
    # Each block: (position, direction) of the two thrusters giving +torque; -torque reverses
    # the force directions of the same two stations (separate nozzles pointing the other way).
    # roll (+x): (x0, +arm, 0) firing +z and (x0, -arm, 0) firing -z -> torque 2 arm F x_hat.
    roll = [((x0, arm, 0.0), (0.0, 0.0, 1.0)), ((x0, -arm, 0.0), (0.0, 0.0, -1.0))]
    # pitch (+y): (x0, 0, +t) firing +x and (x0, 0, -t) firing -x -> torque 2 t F y_hat.
    pitch = [((x0, 0.0, t_arm), (1.0, 0.0, 0.0)), ((x0, 0.0, -t_arm), (-1.0, 0.0, 0.0))]
    # yaw (+z): (x0, +t, 0) firing -x and (x0, -t, 0) firing +x -> torque 2 t F z_hat.
    yaw = [((x0, t_arm, 0.0), (-1.0, 0.0, 0.0)), ((x0, -t_arm, 0.0), (1.0, 0.0, 0.0))]
    for a, (block, torque, lever) in enumerate(
        ((roll, ex, arm), (pitch, ey, t_arm), (yaw, ez, t_arm))
    ):
        force = torque / (2.0 * lever)
        for j, (pos, direction) in enumerate(block):
            positions[4 * a + j] = pos
            directions[4 * a + j] = direction
            positions[4 * a + 2 + j] = pos
            directions[4 * a + 2 + j] = -np.asarray(direction)
        thrust[4 * a : 4 * a + 4] = force
    return positions, directions, thrust, axis, sign


(
    THRUSTER_POSITION_BODY_M,
    THRUSTER_DIRECTION_BODY,
    THRUSTER_THRUST_N,
    THRUSTER_AXIS,
    THRUSTER_SIGN,
) = _build_layout()
for _array in (THRUSTER_POSITION_BODY_M, THRUSTER_DIRECTION_BODY, THRUSTER_THRUST_N):
    _array.setflags(write=False)

# Force vector and torque of each thruster when on (body axes).
THRUSTER_FORCE_BODY_N: FloatArray = THRUSTER_DIRECTION_BODY * THRUSTER_THRUST_N[:, None]
THRUSTER_TORQUE_BODY_N_M: FloatArray = np.cross(THRUSTER_POSITION_BODY_M, THRUSTER_FORCE_BODY_N)
THRUSTER_MASS_FLOW_KG_S: FloatArray = THRUSTER_THRUST_N / (RCS_ISP_S * STANDARD_GRAVITY_M_S2)
AXIS_TORQUE_N_M: FloatArray = np.asarray(RCS_AXIS_TORQUE_N_M, dtype=float)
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
    rows equal THRUSTER_FORCE_BODY_N, THRUSTER_TORQUE_BODY_N_M and THRUSTER_THRUST_N /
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


def thrusters_for_axis_states(axis_state: ArrayLike) -> NDArray[np.bool_]:
    """Per-axis states (..., 3) in {-1, 0, +1} -> thruster on-mask (..., 12).

    +1 on axis a fires the two thrusters giving +E_a torque about body axis a, -1 the two giving
    -E_a, 0 none. Any other value is refused.
    """
    state = np.asarray(axis_state)
    if state.shape[-1:] != (3,):
        raise ValueError(f"axis_state must have shape (..., 3), got {state.shape}")
    if not np.all(np.isin(state, (-1, 0, 1))):
        raise ValueError(f"axis_state entries must be -1, 0 or +1, got {np.unique(state)}")
    return state[..., THRUSTER_AXIS] == THRUSTER_SIGN


def thrust_force_body(on: ArrayLike) -> FloatArray:
    """Net thrust force [N] in body axes of an on-mask (..., 12) (zero for the couples)."""
    return np.asarray(on, dtype=float) @ THRUSTER_FORCE_BODY_N


def thrust_torque_body(on: ArrayLike) -> FloatArray:
    """Thrust torque M_t [N m] in body axes of an on-mask (..., 12)."""
    return np.asarray(on, dtype=float) @ THRUSTER_TORQUE_BODY_N_M


def mass_flow_kg_s(on: ArrayLike) -> FloatArray:
    """Propellant mass flow [kg/s] of an on-mask (..., 12): sum of F / (Isp g0)."""
    return np.asarray(on, dtype=float) @ THRUSTER_MASS_FLOW_KG_S
