"""/acrv/plant: the 6-DOF vehicle; owns sim time and drives the step protocol.

For each step k: publish /clock and VehicleState k, wait for the ThrusterCommand that acts at k
(by default that of the previous control tick, or with `rates.actuation_delay_ticks` = 0 that of
k itself: `acrv_gnc.schedule.applied_command_step`; the modulator sends the commands of a whole
control period at once, so most steps need no wait), integrate one RK4 step with those
thrusters, k += 1. Stops after the first control tick at or below the termination altitude (that
tick's commands are awaited too, so every topic is complete), or at the time limit. The physics
is `acrv_sim.models.plant.PlantCore`.
"""

from __future__ import annotations

import sys
import time
from typing import Any, ClassVar

import numpy as np
from acrv_msgs.msg import ThrusterCommand, VehicleState
from builtin_interfaces.msg import Time
from geometry_msgs.msg import TwistWithCovarianceStamped
from rclpy.node import Node
from rclpy.parameter import Parameter
from rosgraph_msgs.msg import Clock as ClockMsg
from sensor_msgs.msg import Imu, NavSatFix

from acrv_gnc.cdr import codec_for
from acrv_gnc.graph import RUN_GRAPH
from acrv_gnc.message_types import stamp_from_step
from acrv_gnc.nodes.integrity import WriterGuard
from acrv_gnc.nodes.lockstep import (
    CLOCK_PUBLISH_QOS,
    EXIT_TIMEOUT,
    STEP_QOS,
    declare_parameter_table,
    driver_waits_for,
    gone_from_graph,
    run_driver_node,
    spin_until,
    step_timeout_s,
)
from acrv_gnc.params import ParamValue
from acrv_gnc.schedule import FLIGHT_COMPLETE, EndCondition, applied_command_step
from acrv_gnc.sensor_messages import (
    COVARIANCE_TYPE_DIAGONAL_KNOWN,
    gnss_message_values,
    imu_message_values,
)
from acrv_gnc.topics import (
    CLOCK,
    GNSS_FIX,
    GNSS_VELOCITY,
    IMU,
    PLANT_STATE,
    RCS_COMMAND,
    USE_SIM_TIME,
)
from acrv_sim.campaigns.dispersions import DispersionError, load_case_file
from acrv_sim.config.scenario import ScenarioError, load_scenario
from acrv_sim.models.plant import PlantCore
from acrv_sim.models.sensors import SensorSuite, plant_specific_force_body


class PlantNode(Node):
    """Publishes truth, consumes RCS commands, integrates."""

    PARAMETERS: ClassVar[dict[str, ParamValue]] = {
        "scenario_file": "",  # scenario YAML (default: the nominal entry)
        "dispersion_file": "",  # a Monte Carlo case draw (./acrv run --case)
        "input_timeout_s": 10.0,
        "startup_timeout_s": 120.0,
        "realtime_factor": 0.0,  # pace against the wall clock (0 = as fast as possible)
        # /clock every n plant steps (default: every control tick, 50 Hz): tools need sim time,
        # not every integration step, and each sample goes to every use_sim_time reader.
        "clock_period_steps": 2,
        # the nodes (namespace /acrv) that must be in the graph, their readers matched, before
        # step 0
        "wait_for_nodes": list(RUN_GRAPH),
        # publish the IMU and GNSS topics (navigation mode ins_gnss), with the sensor errors of
        # this Monte Carlo case index (acrv_sim.models.sensors: from (seed, case index))
        "sensors": False,
        "case_index": 0,
    }

    @classmethod
    def parameter_defaults(cls) -> dict[str, ParamValue]:
        return {"use_sim_time": USE_SIM_TIME, **cls.PARAMETERS}

    def __init__(self) -> None:
        super().__init__(
            "plant",
            namespace="/acrv",
            parameter_overrides=[Parameter("use_sim_time", Parameter.Type.BOOL, USE_SIM_TIME)],
        )
        values = declare_parameter_table(self, self.PARAMETERS)
        scenario_file = str(values["scenario_file"])
        self.input_timeout_s = float(values["input_timeout_s"])
        self.startup_timeout_s = float(values["startup_timeout_s"])
        self.realtime_factor = float(values["realtime_factor"])
        self.clock_period_steps = int(values["clock_period_steps"])
        if self.clock_period_steps < 1:
            msg = f"/acrv/plant: clock_period_steps = {self.clock_period_steps}: must be >= 1"
            raise ValueError(msg)
        self.wait_for_nodes = list(values["wait_for_nodes"])
        self.scenario = load_scenario(scenario_file or None)
        self.core = PlantCore(self.scenario, batch_size=1)
        # A Monte Carlo case (./acrv run --case): applied exactly as the campaign engine does.
        dispersion_file = str(values["dispersion_file"])
        if dispersion_file:
            load_case_file(dispersion_file).plant_setup(self.core)
        rates = self.rates = self.scenario.rates
        self.plant_rate_hz = rates.plant_hz
        self.initial_time_s = self.scenario.initial.time_s
        self.command_period_steps = rates.command_period_steps
        termination = self.scenario.termination
        self.end = EndCondition.of(termination.altitude_m, termination.max_time_s, rates)
        self.state_pub = self.create_publisher(VehicleState, PLANT_STATE, STEP_QOS)
        self.clock_pub = self.create_publisher(ClockMsg, CLOCK, CLOCK_PUBLISH_QOS)
        self.commands: dict[int, Any] = {}
        self.state_codec = codec_for(VehicleState)
        self.command_codec = codec_for(ThrusterCommand)
        self.command_sub = self.create_subscription(
            ThrusterCommand, RCS_COMMAND, self._on_command, STEP_QOS, raw=True
        )
        self.writers = WriterGuard(self, [RCS_COMMAND], [PLANT_STATE, CLOCK])
        self.thruster_on = np.zeros(12, dtype=bool)
        self.torque_n_m = np.zeros(3)
        self.failure: str | None = None
        self.sensors: SensorSuite | None = None
        self.sensor_pubs: list[tuple[str, Any]] = []
        if bool(values["sensors"]):
            self.sensors = SensorSuite(
                self.scenario.sensors,
                self.scenario.seed,
                np.array([int(values["case_index"])], dtype=np.int64),
                self.plant_rate_hz,
            )
            self.imu_pub = self.create_publisher(Imu, IMU, STEP_QOS)
            self.fix_pub = self.create_publisher(NavSatFix, GNSS_FIX, STEP_QOS)
            self.velocity_pub = self.create_publisher(
                TwistWithCovarianceStamped, GNSS_VELOCITY, STEP_QOS
            )
            self.sensor_pubs = [
                (IMU, self.imu_pub), (GNSS_FIX, self.fix_pub), (GNSS_VELOCITY, self.velocity_pub),
            ]  # fmt: skip
            self.writers.outputs.extend(topic for topic, _ in self.sensor_pubs)

    def _on_command(self, raw: bytes) -> None:
        command = self.command_codec.decode(raw)
        step = int(command["step"])
        if self.writers.sample_problem(RCS_COMMAND, self.command_sub, step) is None:
            self.commands[step] = command

    def graph_waits_for(self) -> list[str]:
        """What step 0 still waits for (empty: fly): `lockstep.driver_waits_for`."""
        outputs = ((PLANT_STATE, self.state_pub), (CLOCK, self.clock_pub), *self.sensor_pubs)
        return driver_waits_for(self, outputs, self.wait_for_nodes, RCS_COMMAND)

    def publish_state(self) -> float:
        k = self.core.step_index
        stamp = stamp_from_step(k, self.plant_rate_hz, self.initial_time_s)
        batch = self.core.outputs()
        outputs = {name: value[0] for name, value in batch.items()}
        if self.sensors is not None:
            self.publish_sensors(k, stamp, batch)
        self.state_pub.publish(
            self.state_codec.encode(outputs, step=k, sec=stamp.sec, nanosec=stamp.nanosec)
        )
        # After the state: the flight software starts on it while /clock goes out to every node.
        if k % self.clock_period_steps == 0:
            self.clock_pub.publish(ClockMsg(clock=stamp))
        return float(outputs["altitude_m"])

    def publish_sensors(self, k: int, stamp: Any, batch: dict[str, Any]) -> None:
        """The IMU sample of step k and the GNSS fix released at k (acrv_gnc.sensor_messages)."""
        assert self.sensors is not None
        self.sensors.observe(k, self.core.time_s, batch, plant_specific_force_body(self.core))
        self.sensors.take()  # the in-process hand-over; here the messages carry the data
        sample = self.sensors.last_imu
        assert sample is not None
        rates = imu_message_values(sample.delta_theta_rad, sample.delta_v_m_s, sample.dt_s)
        imu = Imu()
        imu.header.stamp = stamp
        imu.header.frame_id = "body"
        imu.orientation_covariance[0] = -1.0  # no orientation estimate
        w, a = rates["angular_velocity"][0], rates["linear_acceleration"][0]
        imu.angular_velocity.x, imu.angular_velocity.y, imu.angular_velocity.z = map(float, w)
        a_msg = imu.linear_acceleration
        a_msg.x, a_msg.y, a_msg.z = map(float, a)
        self.imu_pub.publish(imu)
        fix = self.sensors.last_fix
        if fix is None:
            return
        values = gnss_message_values(fix)
        ns = round(values["epoch_s"] * 1e9)
        epoch = Time(sec=ns // 1_000_000_000, nanosec=ns % 1_000_000_000)
        nav = NavSatFix()
        nav.header.stamp = epoch
        nav.header.frame_id = "wgs84"
        nav.status.status = int(values["status"][0])
        nav.status.service = 1  # GPS
        nav.latitude = float(values["latitude_deg"][0])
        nav.longitude = float(values["longitude_deg"][0])
        nav.altitude = float(values["altitude_m"][0])
        variance = float(values["position_variance_m2"])
        nav.position_covariance = [variance, 0.0, 0.0, 0.0, variance, 0.0, 0.0, 0.0, variance]
        nav.position_covariance_type = COVARIANCE_TYPE_DIAGONAL_KNOWN
        self.fix_pub.publish(nav)
        twist = TwistWithCovarianceStamped()
        twist.header.stamp = epoch
        twist.header.frame_id = "ecef"
        v = values["velocity_ecef_m_s"][0]
        lin = twist.twist.twist.linear
        lin.x, lin.y, lin.z = map(float, v)
        covariance = [0.0] * 36
        for i in range(3):
            covariance[7 * i] = float(values["velocity_variance_m2_s2"])
        twist.twist.covariance = covariance
        self.velocity_pub.publish(twist)


#: exit status of a flight stopped by a signal: an orderly stop (what launch expects on Ctrl-C)
EXIT_STOPPED = 0


def fly(node: PlantNode, executor: Any, stop: dict[str, Any]) -> int:
    """The step loop; returns the exit status (0: reached the end condition, logging
    `FLIGHT_COMPLETE`, or stopped by a signal; 3: timed out)."""
    log = node.get_logger()
    if not spin_until(executor, lambda: not node.graph_waits_for(), node.startup_timeout_s, stop):
        if stop["requested"]:
            return EXIT_STOPPED
        log.error(
            f"graph incomplete after {node.startup_timeout_s:.0f} s: waiting for "
            + ", ".join(node.graph_waits_for())
        )
        return EXIT_TIMEOUT
    log.info("graph complete; flying")
    wall_start = time.monotonic()
    while True:
        k = node.core.step_index
        altitude_m = node.publish_state()
        finished = node.end.reached(k, altitude_m)
        if k % node.command_period_steps == 0:
            applied = applied_command_step(k, node.rates)
            # The last tick's own commands are awaited too, so every topic of the flight is complete.
            awaited = k if finished else applied
            timeout = step_timeout_s(k, node.rates, node.startup_timeout_s, node.input_timeout_s)
            if awaited is not None and not spin_until(
                executor,
                lambda s=awaited: s in node.commands,  # type: ignore[misc]
                timeout,
                stop,
            ):
                if stop["requested"]:
                    return EXIT_STOPPED
                gone = gone_from_graph(node, node.wait_for_nodes)
                log.error(
                    f"/acrv/plant: timed out after {timeout:.1f} s waiting for {RCS_COMMAND} "
                    f"(step {awaited}){gone}"
                )
                return EXIT_TIMEOUT
            if applied is not None:  # None: the first frame of a delayed actuation, thrusters off
                command = node.commands.pop(applied)
                node.thruster_on = np.asarray(command["thruster_on"], dtype=bool)
                node.torque_n_m = np.asarray(command["torque"], dtype=np.float64)
        if finished:
            log.info(
                f"{FLIGHT_COMPLETE}: end condition at step {k} (t = {node.core.time_s:.2f} s, "
                f"h = {altitude_m:.1f} m)"
            )
            return 0
        if stop["requested"]:
            return EXIT_STOPPED
        node.core.step(node.thruster_on[np.newaxis, :], node.torque_n_m[np.newaxis, :])
        if node.realtime_factor > 0.0:
            ahead = node.core.time_s / node.realtime_factor - (time.monotonic() - wall_start)
            if ahead > 0:
                time.sleep(ahead)
        executor.spin_once(timeout_sec=0.0)


def main(argv: list[str] | None = None) -> int:
    return run_driver_node(
        "/acrv/plant",
        PlantNode,
        fly,
        (ScenarioError, DispersionError, ValueError, FileNotFoundError),
        argv,
    )


if __name__ == "__main__":
    sys.exit(main())
