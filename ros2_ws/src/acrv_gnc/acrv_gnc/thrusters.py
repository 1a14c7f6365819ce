"""The ACRV's RCS as the flight software knows it: 12 hydrazine thrusters as pure couples.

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

This is the NOMINAL layout: what the flight software assumes (the modulator's thruster
selection and propellant estimate). The simulated vehicle's dispersed thrusters are
``acrv_sim.models.rcs``.
"""

from __future__ import annotations

from typing import cast

import numpy as np
from numpy.typing import ArrayLike, NDArray

from acrv_gnc.constants import RCS_AXIS_TORQUE_N_M, RCS_ISP_S, STANDARD_GRAVITY_M_S2

FloatArray = NDArray[np.float64]

NUMBER_OF_THRUSTERS = 12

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
    return cast("NDArray[np.bool_]", state[..., THRUSTER_AXIS] == THRUSTER_SIGN)


def thrust_force_body(on: ArrayLike) -> FloatArray:
    """Net thrust force [N] in body axes of an on-mask (..., 12) (zero for the couples)."""
    return np.asarray(on, dtype=float) @ THRUSTER_FORCE_BODY_N


def thrust_torque_body(on: ArrayLike) -> FloatArray:
    """Thrust torque M_t [N m] in body axes of an on-mask (..., 12)."""
    return np.asarray(on, dtype=float) @ THRUSTER_TORQUE_BODY_N_M


def mass_flow_kg_s(on: ArrayLike) -> FloatArray:
    """Propellant mass flow [kg/s] of an on-mask (..., 12): sum of F / (Isp g0)."""
    return np.asarray(on, dtype=float) @ THRUSTER_MASS_FLOW_KG_S
