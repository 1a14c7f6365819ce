"""/acrv/attitude_controller, a third party's: a PD law on the quaternion error, in place of the
sliding-manifold law (docs/node_contract.md, section 6).

Inputs: /acrv/nav/state (NavState: q body -> ECI, w rad/s body axes) and
/acrv/attitude/reference (AttitudeReference: q-hat body -> ECI, w-hat rad/s body axes), both of
the control tick's own step. Output: /acrv/attitude/torque_command (TorqueCommand, u in N m,
body axes) of that step,

    q_e = conj(q) * q-hat             (the reference attitude seen from the body, Hamilton)
    u   = Kp sign(q_e4) q_e(1:3) + Kd (w-hat - w), clipped per axis to +-E,

E = 800 / 200 / 400 N m (the paper's RCS torque levels, Eq. 53-55, which the modulator pulses).
The default gains put each axis at a natural frequency of 1 rad/s, damping 1, with the vehicle's
principal inertia J = (8889, 12015, 12015) kg m^2 (paper Eq. 45): Kp = 2 J wn^2 (the vector part
of q_e is half the error angle), Kd = 2 zeta wn J.

Fly it in place of the attitude controller (docs/own_node.md, step by step): build this package
in an overlay on the product's install, start `./acrv run --external attitude_controller`, which
starts the rest and prints the environment and the ROS arguments this node needs
(docs/node_contract.md, section 5), and start the overlay's `pd_attitude_node` with them.
"""

from __future__ import annotations

import sys
from typing import Any, ClassVar

import numpy as np
from acrv_msgs.msg import AttitudeReference, NavState, TorqueCommand

from acrv_gnc.nodes.lockstep import LockstepNode, run_node
from acrv_gnc.params import ParamValue
from acrv_gnc.topics import ATTITUDE_REFERENCE, NAV_STATE, TORQUE_COMMAND

_J_KG_M2 = (8889.0, 12015.0, 12015.0)
_WN_RAD_S, _ZETA = 1.0, 1.0


def quaternion_product(p: np.ndarray, q: np.ndarray) -> np.ndarray:
    """Hamilton product p * q of (x, y, z, w) quaternions."""
    pv, pw, qv, qw = p[:3], p[3], q[:3], q[3]
    vector = pw * qv + qw * pv + np.cross(pv, qv)
    return np.array([*vector, pw * qw - pv @ qv])


def pd_torque(
    q: np.ndarray,
    w_rad_s: np.ndarray,
    q_hat: np.ndarray,
    w_hat_rad_s: np.ndarray,
    kp: np.ndarray,
    kd: np.ndarray,
    limit_n_m: np.ndarray,
) -> tuple[np.ndarray, np.ndarray]:
    """(u N m body axes, q_e) of the PD law above."""
    q_e = quaternion_product(q * np.array([-1.0, -1.0, -1.0, 1.0]), q_hat)
    sign = 1.0 if q_e[3] >= 0.0 else -1.0  # the shorter way round
    u = kp * sign * q_e[:3] + kd * (w_hat_rad_s - w_rad_s)
    return np.clip(u, -limit_n_m, limit_n_m), q_e


class PdAttitudeNode(LockstepNode):
    """The attitude controller's place in the graph with a PD law (no core config section)."""

    PARAMETERS: ClassVar[dict[str, ParamValue]] = {
        "pd.kp_n_m": [2.0 * j * _WN_RAD_S**2 for j in _J_KG_M2],  # per unit of q_e(1:3)
        "pd.kd_n_m_s": [2.0 * _ZETA * _WN_RAD_S * j for j in _J_KG_M2],  # per rad/s
        "pd.torque_limit_n_m": [800.0, 200.0, 400.0],  # E per axis
    }

    def __init__(self) -> None:
        super().__init__("attitude_controller")
        self.kp = np.asarray(self.parameters["pd.kp_n_m"], dtype=np.float64)
        self.kd = np.asarray(self.parameters["pd.kd_n_m_s"], dtype=np.float64)
        self.limit = np.asarray(self.parameters["pd.torque_limit_n_m"], dtype=np.float64)
        self.add_input(NAV_STATE, NavState)
        self.add_input(ATTITUDE_REFERENCE, AttitudeReference)
        self.publisher = self.add_output(TorqueCommand, TORQUE_COMMAND)

    def compute(self, step: int, inputs: dict[str, Any]) -> None:
        nav, reference = inputs[NAV_STATE], inputs[ATTITUDE_REFERENCE]
        w_error = reference["angular_velocity"] - nav["angular_velocity"]
        torque, _ = pd_torque(
            nav["orientation"],
            nav["angular_velocity"],
            reference["orientation"],
            reference["angular_velocity"],
            self.kp,
            self.kd,
            self.limit,
        )
        values = {
            "torque": torque,
            "quaternion_error": reference["orientation"] - nav["orientation"],
            "angular_velocity_error": w_error,
            "sliding_surface": np.zeros(3),  # a PD law has none
            "equivalent_torque": np.zeros(3),
        }
        self.publish(self.publisher, step, values)


def main(argv: list[str] | None = None) -> int:
    return run_node(PdAttitudeNode, argv)


if __name__ == "__main__":
    sys.exit(main())
