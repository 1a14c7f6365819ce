"""/acrv/attitude_controller: sliding-manifold law of Theorem 2 -> continuous torque command."""

from __future__ import annotations

import sys
from typing import Any, ClassVar

from acrv_msgs.msg import AttitudeReference, NavState, TorqueCommand

from acrv_gnc.flight_software import AttitudeTask
from acrv_gnc.graph import ATTITUDE_CONTROLLER
from acrv_gnc.nodes.lockstep import LockstepNode, run_node
from acrv_gnc.topics import ATTITUDE_REFERENCE, NAV_STATE, TORQUE_COMMAND


class AttitudeControllerNode(LockstepNode):
    SECTIONS: ClassVar[dict[str, type]] = ATTITUDE_CONTROLLER.sections

    def __init__(self) -> None:
        super().__init__(ATTITUDE_CONTROLLER.name)
        self.task = AttitudeTask(self.sections["attitude_controller"])
        check = self.task.core.theorem2
        self.get_logger().info(f"Theorem 2 conditions: {check}")  # type: ignore[no-untyped-call]
        self.add_input(NAV_STATE, NavState)
        self.add_input(ATTITUDE_REFERENCE, AttitudeReference)
        self.publisher = self.add_output(TorqueCommand, TORQUE_COMMAND)

    def compute(self, step: int, inputs: dict[str, Any]) -> None:
        torque = self.task.tick(inputs[NAV_STATE], inputs[ATTITUDE_REFERENCE])
        self.publish(self.publisher, step, torque)


def main(argv: list[str] | None = None) -> int:
    return run_node(AttitudeControllerNode, argv)


if __name__ == "__main__":
    sys.exit(main())
