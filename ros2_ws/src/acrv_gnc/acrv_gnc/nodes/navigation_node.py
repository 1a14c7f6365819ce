"""/acrv/navigation: truth (VehicleState) -> navigation solution (NavState) on control ticks."""

from __future__ import annotations

import sys
from collections.abc import Callable
from typing import Any

from acrv_msgs.msg import NavState, VehicleState

from acrv_gnc.flight_software import NavigationTask
from acrv_gnc.navigation import NavigationConfig
from acrv_gnc.nodes.lockstep import STEP_QOS, LockstepNode, run_node
from acrv_gnc.topics import NAV_STATE, PLANT_STATE


class NavigationNode(LockstepNode):
    def __init__(self) -> None:
        super().__init__("navigation")
        self.task = NavigationTask(self.section_config("navigation", NavigationConfig))
        # A Monte Carlo case (./acrv run --case): its navigation biases, as in the campaign.
        dispersion_file = str(self.declare_parameter("dispersion_file", "").value)
        self.navigation_input: Callable[[dict[str, Any]], dict[str, Any]] | None = None
        if dispersion_file:
            from acrv_sim.dispersions import load_case_file

            self.navigation_input = load_case_file(dispersion_file).navigation_input
        self.add_input(PLANT_STATE, VehicleState)
        self.publisher = self.create_publisher(NavState, NAV_STATE, STEP_QOS)

    def compute(self, step: int, inputs: dict[str, Any]) -> None:
        truth = inputs[PLANT_STATE]
        if self.navigation_input is not None:
            truth = self.navigation_input(truth)
        nav = self.task.tick(truth)
        self.publish(self.publisher, step, nav, stamp_time_s=nav["time_s"])


def main(argv: list[str] | None = None) -> int:
    return run_node(NavigationNode, argv)


if __name__ == "__main__":
    sys.exit(main())
