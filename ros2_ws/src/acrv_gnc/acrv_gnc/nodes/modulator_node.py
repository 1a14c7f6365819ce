"""/acrv/modulator: continuous torque -> thruster pulses (Fig. 7), a control period at a time.

On each control tick it runs the modulator's substeps (100 Hz) with the torque held and publishes
one ThrusterCommand per substep at once, so the plant integrates the whole period without another
round trip (the pulse schedule of the period, at the modulator's resolution).
"""

from __future__ import annotations

import sys
from typing import Any, ClassVar

from acrv_msgs.msg import ThrusterCommand, TorqueCommand

from acrv_gnc.flight_software import ModulatorTask, node_flight_software_config
from acrv_gnc.graph import MODULATOR
from acrv_gnc.nodes.lockstep import LockstepNode, run_node
from acrv_gnc.topics import RCS_COMMAND, TORQUE_COMMAND


class ModulatorNode(LockstepNode):
    SECTIONS: ClassVar[dict[str, type]] = MODULATOR.sections

    def __init__(self) -> None:
        super().__init__(MODULATOR.name)
        config = node_flight_software_config(MODULATOR.name, self.rates, self.sections)
        self.task = ModulatorTask(config)
        self.add_input(TORQUE_COMMAND, TorqueCommand)
        self.publisher = self.add_output(ThrusterCommand, RCS_COMMAND)

    def compute(self, step: int, inputs: dict[str, Any]) -> None:
        for substep, command in self.task.tick(step, inputs[TORQUE_COMMAND]):
            self.publish(self.publisher, substep, command)


def main(argv: list[str] | None = None) -> int:
    return run_node(ModulatorNode, argv)


if __name__ == "__main__":
    sys.exit(main())
