"""/acrv/navigation: truth (VehicleState) -> navigation solution (NavState) on control ticks;
in the ins_gnss mode from the plant's sensor topics (Imu every plant step, NavSatFix and
TwistWithCovarianceStamped at the receiver's release steps), the truth only for step 0's
uplinked state."""

from __future__ import annotations

import sys
from typing import Any, ClassVar, cast

import numpy as np
from acrv_msgs.msg import NavState, VehicleState
from geometry_msgs.msg import TwistWithCovarianceStamped
from sensor_msgs.msg import Imu, NavSatFix

from acrv_gnc.flight_software import NavigationTask, SensorInputs
from acrv_gnc.graph import NAVIGATION
from acrv_gnc.nav_filter import uplinked_state
from acrv_gnc.navigation import biased_truth
from acrv_gnc.nodes.lockstep import LockstepNode, run_node
from acrv_gnc.params import ParamValue
from acrv_gnc.sensor_messages import (
    fix_values,
    gnss_measurement,
    gnss_release_steps,
    gnss_schedule,
    imu_increments,
    imu_values,
    velocity_values,
)
from acrv_gnc.topics import GNSS_FIX, GNSS_VELOCITY, IMU, NAV_STATE, PLANT_STATE


class NavigationNode(LockstepNode):
    SECTIONS: ClassVar[dict[str, type]] = NAVIGATION.sections
    # A Monte Carlo case (./acrv run --case): its constant navigation biases, 12 values
    # (position m, velocity m/s, attitude rad, rate rad/s), exactly as the campaign applied them.
    # ins_gnss mode: the case's initial navigation error (9: position m, velocity m/s, attitude
    # rad) and the receiver's rate and latency (the scenario's sensors.gnss).
    PARAMETERS: ClassVar[dict[str, ParamValue]] = {
        "truth_bias": [0.0] * 12,
        "initial_error": [0.0] * 9,
        "gnss_rate_hz": 1.0,
        "gnss_latency_s": 0.1,
    }

    def __init__(self) -> None:
        super().__init__(NAVIGATION.name)
        config = self.sections["navigation"]
        self.task = NavigationTask(config)
        bias = self.parameters["truth_bias"]
        self.truth_bias = np.asarray(bias, dtype=np.float64)
        if self.truth_bias.shape != (12,):
            msg = f"/acrv/navigation: truth_bias needs 12 values, got {len(bias)}"
            raise ValueError(msg)
        self.initial_error = np.asarray(self.parameters["initial_error"], dtype=np.float64)
        if self.initial_error.shape != (9,):
            msg = f"/acrv/navigation: initial_error needs 9 values, got {self.initial_error.size}"
            raise ValueError(msg)
        self.add_input(PLANT_STATE, VehicleState)
        self.sensor_mode = config.mode == "ins_gnss"
        if self.sensor_mode:
            self._add_sensor_inputs()
        self.publisher = self.add_output(NavState, NAV_STATE)

    def _step_of(self, values: dict[str, Any]) -> int:
        return cast(int, round((values["time_s"] - self.initial_time_s) * self.plant_rate_hz))

    def _add_sensor_inputs(self) -> None:
        period = self.period_steps
        self.imu_dt_s = 1.0 / self.plant_rate_hz
        gnss_period, latency = gnss_schedule(
            float(self.parameters["gnss_rate_hz"]),
            float(self.parameters["gnss_latency_s"]),
            self.plant_rate_hz,
        )

        def window(k: int) -> list[int]:
            return list(range(max(0, k - period + 1), k + 1))

        def releases(k: int) -> list[int]:
            return gnss_release_steps(max(0, k - period + 1), k, gnss_period, latency)

        def release_step(values: dict[str, Any]) -> int:
            return self._step_of(values) + latency  # stamped with the epoch

        self.add_step_window_input(IMU, Imu, window, self._step_of, imu_values)
        self.add_step_window_input(GNSS_FIX, NavSatFix, releases, release_step, fix_values)
        self.add_step_window_input(
            GNSS_VELOCITY, TwistWithCovarianceStamped, releases, release_step, velocity_values
        )

    def _sensor_inputs(
        self, step: int, truth: dict[str, Any], inputs: dict[str, Any]
    ) -> SensorInputs:
        samples = [
            imu_increments(v["angular_velocity"], v["linear_acceleration"], self.imu_dt_s)
            for v in inputs[IMU]
            if self._step_of(v) > 0  # step 0 closes no interval
        ]
        fix = None
        if inputs[GNSS_FIX]:
            values = {**inputs[GNSS_FIX][-1], **inputs[GNSS_VELOCITY][-1]}
            values["epoch_s"] = inputs[GNSS_FIX][-1]["time_s"]
            fix = gnss_measurement(values)
        uplink = None
        if step == 0:
            uplink = uplinked_state(
                truth["position_eci"], truth["velocity_eci"], truth["orientation"],
                self.initial_error,
            )  # fmt: skip
        return SensorInputs(imu=samples, gnss=fix, uplink=uplink)

    def compute(self, step: int, inputs: dict[str, Any]) -> None:
        truth = inputs[PLANT_STATE]
        if self.sensor_mode:
            nav = self.task.tick(truth, self._sensor_inputs(step, truth, inputs))
        else:
            nav = self.task.tick(biased_truth(truth, self.truth_bias))
        self.publish(self.publisher, step, nav, stamp_time_s=nav["time_s"])


def main(argv: list[str] | None = None) -> int:
    return run_node(NavigationNode, argv)


if __name__ == "__main__":
    sys.exit(main())
