"""/acrv/navigation: truth (VehicleState) -> navigation solution (NavState) on control ticks."""

from __future__ import annotations

import sys
from typing import Any, ClassVar

import numpy as np
from acrv_msgs.msg import NavState, VehicleState

from acrv_gnc.flight_software import NavigationTask
from acrv_gnc.navigation import NavigationConfig, biased_truth
from acrv_gnc.nodes.lockstep import LockstepNode, run_node
from acrv_gnc.params import ParamValue
from acrv_gnc.topics import NAV_STATE, PLANT_STATE


class NavigationNode(LockstepNode):
    SECTIONS: ClassVar[dict[str, type]] = {"navigation": NavigationConfig}
    # A Monte Carlo case (./acrv run --case): its constant navigation biases, 12 values
    # (position m, velocity m/s, attitude rad, rate rad/s), exactly as the campaign applied them.
    PARAMETERS: ClassVar[dict[str, ParamValue]] = {"truth_bias": [0.0] * 12}

    def __init__(self) -> None:
        super().__init__("navigation")
        self.task = NavigationTask(self.sections["navigation"])
        bias = self.parameters["truth_bias"]
        self.truth_bias = np.asarray(bias, dtype=np.float64)
        if self.truth_bias.shape != (12,):
            msg = f"/acrv/navigation: truth_bias needs 12 values, got {len(bias)}"
            raise ValueError(msg)
        self.add_input(PLANT_STATE, VehicleState)
        self.publisher = self.add_output(NavState, NAV_STATE)

    def compute(self, step: int, inputs: dict[str, Any]) -> None:
        nav = self.task.tick(biased_truth(inputs[PLANT_STATE], self.truth_bias))
        self.publish(self.publisher, step, nav, stamp_time_s=nav["time_s"])


def main(argv: list[str] | None = None) -> int:
    return run_node(NavigationNode, argv)


if __name__ == "__main__":
    sys.exit(main())
