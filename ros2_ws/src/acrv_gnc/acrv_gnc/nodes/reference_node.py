"""/acrv/reference: guidance command + navigation -> reference quaternion and rate (Eq. 40-47)."""

from __future__ import annotations

import sys
from typing import Any, ClassVar

from acrv_msgs.msg import AttitudeReference, GuidanceCommand, NavState

from acrv_gnc.flight_software import ReferenceTask
from acrv_gnc.graph import REFERENCE
from acrv_gnc.nodes.lockstep import LockstepNode, run_node
from acrv_gnc.schedule import guidance_input_step
from acrv_gnc.topics import ATTITUDE_REFERENCE, GUIDANCE_COMMAND, NAV_STATE


class ReferenceNode(LockstepNode):
    SECTIONS: ClassVar[dict[str, type]] = REFERENCE.sections

    def __init__(self) -> None:
        super().__init__(REFERENCE.name)
        self.task = ReferenceTask(self.sections["reference"])
        period = self.period_steps
        self.add_input(NAV_STATE, NavState)
        # One-cycle pipelining: the command of the previous control tick (acrv_gnc.schedule).
        self.add_input(GUIDANCE_COMMAND, GuidanceCommand, lambda k: guidance_input_step(k, period))
        self.publisher = self.add_output(AttitudeReference, ATTITUDE_REFERENCE)

    def compute(self, step: int, inputs: dict[str, Any]) -> None:
        reference = self.task.tick(inputs[NAV_STATE], inputs[GUIDANCE_COMMAND])
        self.publish(self.publisher, step, reference)


def main(argv: list[str] | None = None) -> int:
    return run_node(ReferenceNode, argv)


if __name__ == "__main__":
    sys.exit(main())
