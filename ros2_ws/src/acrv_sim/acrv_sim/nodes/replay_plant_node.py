"""/acrv/replay_plant: the plant's step protocol driven by a recorded truth (`./acrv replay --fsw`).

Stands in for /acrv/plant in a flight-software regression replay: for each recorded step k it
publishes the recorded /clock sample of k (if the bag has one) and the recorded VehicleState k,
as the recorded CDR bytes, then waits for the new ThrusterCommand of k (on the steps the plant
waits at, every `command_period_steps`) before publishing k + 1. The commands are not
integrated: the truth is the recorded one, so the loop is open and the flight software must
reproduce its recorded outputs exactly when nothing changed. In the sensor mode (`sensors`: the
navigation mode ins_gnss) it publishes, before the state of step k as the plant does, the
recorded Imu of k and the NavSatFix / TwistWithCovarianceStamped released at k (stamped with
their epoch, `gnss_latency_steps` earlier), so the navigation flies from the recorded sensors.
Exits 0 after the last recorded
step's command arrived (logging `FLIGHT_COMPLETE`) and when stopped by a signal, 3 on a timeout,
4 on a bad parameter, 5 on a foreign writer.
"""

from __future__ import annotations

import sys
from pathlib import Path
from typing import Any, ClassVar

from acrv_msgs.msg import ThrusterCommand, VehicleState
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.serialization import deserialize_message
from rosgraph_msgs.msg import Clock as ClockMsg

from acrv_gnc.graph import REPLAY
from acrv_gnc.message_types import message_class_for
from acrv_gnc.nodes.integrity import WriterGuard
from acrv_gnc.nodes.lockstep import (
    CLOCK_PUBLISH_QOS,
    EXIT_TIMEOUT,
    STEP_QOS,
    declare_parameter_table,
    driver_waits_for,
    run_driver_node,
    spin_until,
)
from acrv_gnc.params import ParamValue
from acrv_gnc.schedule import FLIGHT_COMPLETE
from acrv_gnc.topics import (
    CLOCK,
    IMU,
    PLANT_STATE,
    RCS_COMMAND,
    SENSOR_TOPIC_TYPES,
    USE_SIM_TIME,
)
from acrv_sim.nodes.recorder_node import sim_time_ns
from acrv_sim.recording.bag import find_bag_dir, read_raw

EXIT_STOPPED = 0  # an orderly stop (what launch expects)


def recorded_steps(
    bag_dir: Path,
) -> tuple[list[tuple[int, bytes]], dict[int, bytes]]:
    """([(step, VehicleState CDR)] in step order, {clock ns: /clock CDR}) of a bag."""
    raw = read_raw(bag_dir, [PLANT_STATE, CLOCK])
    states = [
        (int(deserialize_message(data, VehicleState).step), data) for _, data in raw[PLANT_STATE]
    ]
    states.sort(key=lambda item: item[0])
    if not states:
        msg = f"{bag_dir}: no {PLANT_STATE} messages to replay"
        raise ValueError(msg)
    steps = [s for s, _ in states]
    if len(set(steps)) != len(steps):
        msg = f"{bag_dir}: {PLANT_STATE} holds repeated steps; one message per step is needed"
        raise ValueError(msg)
    clocks = {timestamp: data for timestamp, data in raw[CLOCK]}
    return states, clocks


def recorded_sensor_steps(
    bag_dir: Path, states: list[tuple[int, bytes]], gnss_latency_steps: int
) -> dict[int, list[tuple[str, bytes]]]:
    """{plant step: [(sensor topic, CDR), ...]} of a bag's sensor topics, in the plant's publishing
    order: the Imu stamped at the step, the fix and velocity released at it (stamped with their
    epoch, `gnss_latency_steps` before). Raises ValueError if the bag has no sensor topics or a
    sample's stamp is no recorded state's."""
    raw = read_raw(bag_dir, list(SENSOR_TOPIC_TYPES))
    empty = [topic for topic in SENSOR_TOPIC_TYPES if not raw[topic]]
    if empty:
        msg = (
            f"{bag_dir}: no {', '.join(empty)} messages: the run's navigation flies from the "
            f"sensors (ins_gnss), and a regression replay needs them recorded"
        )
        raise ValueError(msg)
    step_at = {sim_time_ns(data): step for step, data in states}
    out: dict[int, list[tuple[str, bytes]]] = {}
    for topic in SENSOR_TOPIC_TYPES:  # the plant's order: Imu, NavSatFix, Twist
        delay = 0 if topic == IMU else gnss_latency_steps
        for timestamp, data in raw[topic]:
            step = step_at.get(timestamp)
            if step is None:
                msg = f"{bag_dir}: {topic} sample at {timestamp} ns matches no recorded state"
                raise ValueError(msg)
            out.setdefault(step + delay, []).append((topic, data))
    return out


class ReplayPlantNode(Node):
    """Publishes recorded truth in lockstep with the flight software's ThrusterCommands."""

    PARAMETERS: ClassVar[dict[str, ParamValue]] = {
        "source_bag": "",  # the recorded run (or its bag directory) whose truth is replayed
        "command_period_steps": 1,  # plant steps per ThrusterCommand tick
        "input_timeout_s": 10.0,
        "startup_timeout_s": 120.0,
        # the run's graph: what must be up before step 0
        "wait_for_nodes": list(REPLAY.names),
        # replay the recorded sensor topics (navigation mode ins_gnss) and the receiver's latency
        "sensors": False,
        "gnss_latency_steps": 0,
    }

    @classmethod
    def parameter_defaults(cls) -> dict[str, ParamValue]:
        return {"use_sim_time": USE_SIM_TIME, **cls.PARAMETERS}

    def __init__(self) -> None:
        super().__init__(
            "replay_plant",
            namespace="/acrv",
            parameter_overrides=[Parameter("use_sim_time", Parameter.Type.BOOL, USE_SIM_TIME)],
        )
        values = declare_parameter_table(self, self.PARAMETERS)
        source = str(values["source_bag"])
        self.command_period_steps = int(values["command_period_steps"])
        self.input_timeout_s = float(values["input_timeout_s"])
        self.startup_timeout_s = float(values["startup_timeout_s"])
        self.wait_for_nodes = list(values["wait_for_nodes"])
        if not source:
            msg = "/acrv/replay_plant: parameter source_bag is empty; give the recorded run or bag"
            raise ValueError(msg)
        if self.command_period_steps < 1:
            msg = f"/acrv/replay_plant: command_period_steps = {self.command_period_steps}: must be >= 1"
            raise ValueError(msg)
        bag_dir = find_bag_dir(Path(source))
        self.states, self.clocks = recorded_steps(bag_dir)
        self.sensor_samples: dict[int, list[tuple[str, bytes]]] = {}
        self.sensor_pubs: dict[str, Any] = {}
        if bool(values["sensors"]):
            latency = int(values["gnss_latency_steps"])
            self.sensor_samples = recorded_sensor_steps(bag_dir, self.states, latency)
            self.sensor_pubs = {
                topic: self.create_publisher(message_class_for(msgtype), topic, STEP_QOS)
                for topic, msgtype in SENSOR_TOPIC_TYPES.items()
            }
        self.state_pub = self.create_publisher(VehicleState, PLANT_STATE, STEP_QOS)
        self.clock_pub = self.create_publisher(ClockMsg, CLOCK, CLOCK_PUBLISH_QOS)
        self.commands: set[int] = set()
        self.command_sub = self.create_subscription(
            ThrusterCommand, RCS_COMMAND, self._on_command, STEP_QOS
        )
        self.writers = WriterGuard(self, [RCS_COMMAND], [PLANT_STATE, CLOCK, *self.sensor_pubs])

    def _on_command(self, message: Any) -> None:
        step = int(message.step)
        if self.writers.sample_problem(RCS_COMMAND, self.command_sub, step) is None:
            self.commands.add(step)

    def graph_waits_for(self) -> list[str]:
        """What step 0 still waits for (empty: go): `lockstep.driver_waits_for`."""
        outputs = (
            (PLANT_STATE, self.state_pub),
            (CLOCK, self.clock_pub),
            *self.sensor_pubs.items(),
        )
        return driver_waits_for(self, outputs, self.wait_for_nodes, RCS_COMMAND)

    def publish_step(self, index: int) -> int:
        """Publish the recorded sensor samples of the step (if any), /clock (if any) and state of
        row `index`; return its step."""
        step, data = self.states[index]
        for topic, sample in self.sensor_samples.get(step, ()):
            self.sensor_pubs[topic].publish(sample)
        clock = self.clocks.get(sim_time_ns(data))
        if clock is not None:
            self.clock_pub.publish(clock)
        self.state_pub.publish(data)
        return step


def drive(node: ReplayPlantNode, executor: Any, stop: dict[str, Any]) -> int:
    """The step loop over the recorded states; returns the exit status."""
    log = node.get_logger()
    if not spin_until(executor, lambda: not node.graph_waits_for(), node.startup_timeout_s, stop):
        if stop["requested"]:
            return EXIT_STOPPED
        log.error(
            f"graph incomplete after {node.startup_timeout_s:.0f} s: waiting for "
            + ", ".join(node.graph_waits_for())
        )
        return EXIT_TIMEOUT
    log.info(f"graph complete; replaying {len(node.states)} recorded states")
    for index in range(len(node.states)):
        k = node.publish_step(index)
        if k % node.command_period_steps == 0:
            timeout = node.startup_timeout_s if index == 0 else node.input_timeout_s
            if not spin_until(
                executor,
                lambda k=k: k in node.commands,  # type: ignore[misc]
                timeout,
                stop,
            ):
                if stop["requested"]:
                    return EXIT_STOPPED
                log.error(
                    f"/acrv/replay_plant: timed out after {timeout:.1f} s waiting for {RCS_COMMAND} (step {k})"
                )
                return EXIT_TIMEOUT
            node.commands.discard(k)
        if stop["requested"]:
            return EXIT_STOPPED
        executor.spin_once(timeout_sec=0.0)
    log.info(f"{FLIGHT_COMPLETE}: replayed the last recorded state (step {node.states[-1][0]})")
    return 0


def main(argv: list[str] | None = None) -> int:
    return run_driver_node("/acrv/replay_plant", ReplayPlantNode, drive, argv=argv)


if __name__ == "__main__":
    sys.exit(main())
