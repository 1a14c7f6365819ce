"""/acrv/guidance: trajectory guidance (1 Hz law) + ITAE bank filter (control rate) -> command."""

from __future__ import annotations

import sys
from typing import Any, ClassVar

from acrv_msgs.msg import GuidanceCommand, NavState

from acrv_gnc.flight_software import GuidanceTask, node_flight_software_config
from acrv_gnc.graph import GUIDANCE
from acrv_gnc.nodes.lockstep import LockstepNode, run_node
from acrv_gnc.topics import GUIDANCE_COMMAND, NAV_STATE


class GuidanceNode(LockstepNode):
    #: its sections (acrv_gnc.graph.GUIDANCE): guidance and itae, and the modulator's E and c and
    #: the attitude law's H2, eps and J0, which bound the bank manoeuvre about the commanded axis
    #: (itae.axis_limits; GuidanceTask)
    SECTIONS: ClassVar[dict[str, type]] = GUIDANCE.sections

    def __init__(self) -> None:
        super().__init__(GUIDANCE.name)
        config = node_flight_software_config(GUIDANCE.name, self.rates, self.sections)
        self.task = GuidanceTask(config)
        self.add_input(NAV_STATE, NavState)
        self.publisher = self.add_output(GuidanceCommand, GUIDANCE_COMMAND)

    def compute(self, step: int, inputs: dict[str, Any]) -> None:
        command = self.task.tick(step, inputs[NAV_STATE])
        self.publish(self.publisher, step, command)


def main(argv: list[str] | None = None) -> int:
    return run_node(GuidanceNode, argv)


if __name__ == "__main__":
    sys.exit(main())
