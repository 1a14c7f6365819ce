"""/acrv/recorder: records every ACRV topic and /clock to a rosbag2 (v9 + MCAP) bag, and in the
sensor mode (`sensors`: navigation mode ins_gnss) the plant's Imu, NavSatFix and
TwistWithCovarianceStamped topics (`acrv_gnc.topics.recorded_topic_types`).

Messages are taken serialized (CDR) from DDS and written unchanged, stamped with their sim time
(the header stamp, or the clock value for /clock). The recorder does not wake for each message:
every `intake_period_s` it takes what has arrived on each topic (the readers' reliable histories
hold it meanwhile, `STEP_QOS`'s depth) and writes, in (sim time, chain order), what can no
longer be preceded by a sample still to come (`acrv_sim.recording.write_order`), so the same
flight gives the same file byte for byte, whatever the order of arrival. It writes only samples of
the one writer each topic has (`acrv_gnc.nodes.integrity`): once a second writer is on a topic,
nothing more of that topic is written, and the recorder exits with status 5 naming it after
closing the bag. On the critical path of the lockstep a wake-up per message costs more than
the write; batching keeps the recorder off it. The node starts no parameter services (it is
never spun; its parameters come from the run's params file). On SIGINT/SIGTERM/SIGHUP (the
runner's stop, or its death: PR_SET_PDEATHSIG) it keeps receiving until the graph has been quiet
for `drain_s` or every writer has left the graph, then closes the bag, so a stopped, interrupted
or crashed run still leaves a complete, readable bag of everything that was published. The bag file is flushed chunk by chunk (`BagWriter`): if the
recorder itself is SIGKILLed, `./acrv bag repair` (run by the runner) recovers what was written. Progress (sim time,
altitude, speed) goes to stdout as JSON lines every `progress_period_steps` plant states when
that is above 0 (`./acrv run` asks for one per simulated second, to show it; off by default, so a
`ros2 launch` console stays quiet).
"""

from __future__ import annotations

import json
import signal
import struct
import sys
import time
from pathlib import Path
from typing import Any, ClassVar

import rclpy
from acrv_msgs.msg import VehicleState
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rclpy.serialization import deserialize_message

from acrv_gnc.message_types import message_class_for
from acrv_gnc.nodes.integrity import CHECK_PERIOD_S, EXIT_FOREIGN_WRITER, WriterGuard
from acrv_gnc.nodes.lockstep import (
    STEP_QOS,
    STOP_SIGNALS,
    declare_parameter_table,
    exit_process,
    init_without_signal_handlers,
    usage_requested,
)
from acrv_gnc.params import ParamValue
from acrv_gnc.topics import CLOCK, PLANT_STATE, recorded_topic_types
from acrv_sim.recording.bag import BagWriter, TopicSpec, bag_qos
from acrv_sim.recording.write_order import StampOrder

_CLOCK_RECORD_QOS = QoSProfile(
    history=HistoryPolicy.KEEP_LAST,
    depth=5000,
    reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.VOLATILE,
)
_STAMP = struct.Struct("<iI")  # builtin_interfaces/Time right after the 4-byte CDR header


def sim_time_ns(raw: bytes) -> int:
    """Sim-time stamp (ns) of a serialized message whose first field is a Time or a Header."""
    if raw[1] != 0x01:  # encapsulation kind: CDR little endian
        sec, nanosec = struct.unpack_from(">iI", raw, 4)
    else:
        sec, nanosec = _STAMP.unpack_from(raw, 4)
    return sec * 1_000_000_000 + nanosec


class Recorder(Node):
    """Subscribes to every topic of the run and appends what arrives to the bag."""

    PARAMETERS: ClassVar[dict[str, ParamValue]] = {
        "bag_path": "",  # the bag directory to write (must not exist)
        "drain_s": 0.5,  # after a stop, close once nothing arrived for this long, s
        "progress_period_steps": 0,  # a progress line every n plant states (0: none)
        "intake_period_s": 0.005,  # take what has arrived every this long, s (wall)
        "sensors": False,  # record the sensor topics too (navigation mode ins_gnss)
    }

    @classmethod
    def parameter_defaults(cls) -> dict[str, ParamValue]:
        return {"use_sim_time": False, **cls.PARAMETERS}

    def __init__(self) -> None:
        super().__init__("recorder", namespace="/acrv", start_parameter_services=False)
        values = declare_parameter_table(self, self.PARAMETERS)
        bag_path = str(values["bag_path"])
        self.drain_s = float(values["drain_s"])
        self.progress_period_steps = int(values["progress_period_steps"])
        self.intake_period_s = float(values["intake_period_s"])
        topic_types = recorded_topic_types(bool(values["sensors"]))
        if not bag_path:
            msg = "/acrv/recorder: parameter bag_path is empty; give the bag directory to write"
            raise ValueError(msg)
        specs = [
            TopicSpec(
                topic,
                msgtype,
                # what the publishers offer (replayed as such): STEP_QOS, /clock volatile
                bag_qos(
                    reliable=True,
                    transient_local=topic != CLOCK
                    and STEP_QOS.durability == DurabilityPolicy.TRANSIENT_LOCAL,
                    depth=STEP_QOS.depth,
                ),
            )
            for topic, msgtype in topic_types.items()
        ]
        self.writer = BagWriter(Path(bag_path), specs)
        self.last_message_time = time.monotonic()
        self.messages = 0
        self._wall_start: float | None = None
        # taken by `take_arrived`, never by an executor (the callback is not called)
        self._intake = [
            (
                rank,
                topic,
                self.create_subscription(
                    message_class_for(msgtype),
                    topic,
                    lambda _raw: None,
                    _CLOCK_RECORD_QOS if topic == CLOCK else STEP_QOS,
                    raw=True,
                ),
            )
            for rank, (topic, msgtype) in enumerate(topic_types.items())
        ]
        self.order = StampOrder(list(topic_types))
        self.writers = WriterGuard(self, list(topic_types), [])
        self._had_writer: set[str] = set()
        self._refused: set[str] = set()  # topics with a foreign writer: no longer written
        self._last_writer_check = 0.0

    def take_arrived(self) -> int:
        """Take every message that has arrived, write those that nothing still to come can
        precede, in (sim time, chain order); the number taken."""
        live: list[str] = []
        taken_count = 0
        self._check_writers()
        for _rank, topic, subscription in self._intake:
            writers = subscription.get_publisher_count()
            taken = self._take_all(subscription)
            taken_count += len(taken)
            if topic in self.writers.foreign_topics:
                self._refuse(topic, self.writers.problem or "")
            if topic in self._refused:
                continue
            if writers or taken:
                self._had_writer.add(topic)
            # a topic never written yet may still start; one whose writer has gone, with
            # everything of it taken, holds nothing back
            if writers or taken or topic not in self._had_writer:
                live.append(topic)
            for raw in taken:
                stamp_ns = sim_time_ns(raw)
                problem = self.writers.sample_problem(topic, subscription, stamp_ns)
                if problem is not None:
                    self._refuse(topic, problem)
                    break
                self.order.push(topic, stamp_ns, raw)
        for topic, stamp_ns, raw in self.order.release(live):
            self._write(topic, stamp_ns, raw)
        if taken_count:
            self.last_message_time = time.monotonic()
        return taken_count

    def writers_gone(self) -> bool:
        """True when no topic has a writer left (after a stop: everything of theirs is taken)."""
        return all(sub.get_publisher_count() == 0 for _, _, sub in self._intake)

    @staticmethod
    def _take_all(subscription: Any) -> list[bytes]:
        taken: list[bytes] = []
        while True:
            with subscription.handle:
                message = subscription.handle.take_message(subscription.msg_type, True)
            if message is None:
                return taken
            taken.append(message[0])

    def _check_writers(self) -> None:
        now = time.monotonic()
        if now - self._last_writer_check < CHECK_PERIOD_S:
            return
        self._last_writer_check = now
        if self.writers.check() is not None:
            for topic in sorted(self.writers.foreign_topics):
                self._refuse(topic, self.writers.problem or "")

    def _refuse(self, topic: str, problem: str) -> None:
        """Write nothing more of `topic` (a foreign writer is on it): what is held of it goes too."""
        if topic in self._refused:
            return
        self._refused.add(topic)
        self.order.discard(topic)
        self.get_logger().error(
            f"/acrv/recorder: foreign writer: {problem}; {topic} no longer recorded"
        )

    @property
    def failure(self) -> str | None:
        return f"/acrv/recorder: foreign writer: {self.writers.problem}" if self._refused else None

    def _write(self, topic: str, stamp_ns: int, raw: bytes) -> None:
        self.writer.write(topic, stamp_ns, raw)
        self.messages += 1
        if topic == PLANT_STATE:
            count = self.writer.counts[topic]
            if self._wall_start is None:
                self._wall_start = time.monotonic()
            if self.progress_period_steps > 0 and (count - 1) % self.progress_period_steps == 0:
                self._print_progress(deserialize_message(raw, VehicleState))

    def _print_progress(self, state: Any) -> None:
        sim_time_s = state.header.stamp.sec + 1e-9 * state.header.stamp.nanosec
        wall = time.monotonic() - (self._wall_start or time.monotonic())
        line = {
            "sim_time_s": round(sim_time_s, 3),
            "altitude_km": round(state.altitude_m / 1000.0, 3),
            "speed_km_s": round(state.speed_relative_m_s / 1000.0, 4),
            "load_factor_g": round(state.load_factor_g, 3),
            "real_time_factor": round(sim_time_s / wall, 2) if wall > 0 else None,
        }
        print(json.dumps({"progress": line}), flush=True)

    def close(self) -> None:
        for topic, stamp_ns, raw in self.order.drain():
            self._write(topic, stamp_ns, raw)
        self.writer.close()
        print(json.dumps({"recorded": self.writer.counts}), flush=True)


def main(argv: list[str] | None = None) -> int:
    if usage_requested(argv, __doc__, Recorder.parameter_defaults()):
        return 0
    init_without_signal_handlers(argv)
    stop_requested = {"at": None}

    def request_stop(signum: int, _frame: object) -> None:
        if stop_requested["at"] is None:
            stop_requested["at"] = time.monotonic()  # type: ignore[assignment]

    for signum in STOP_SIGNALS:
        signal.signal(signum, request_stop)
    recorder: Recorder | None = None
    code = 0
    try:
        try:
            recorder = Recorder()
        except (ValueError, FileExistsError) as error:
            print(f"error: {error}", file=sys.stderr, flush=True)
            return 4
        print(json.dumps({"ready": True}), flush=True)
        while True:
            taken = recorder.take_arrived()
            if stop_requested["at"] is not None:
                quiet = time.monotonic() - max(recorder.last_message_time, stop_requested["at"])
                if quiet >= recorder.drain_s or (taken == 0 and recorder.writers_gone()):
                    break
            time.sleep(recorder.intake_period_s)
    finally:
        if recorder is not None:
            recorder.close()
            if recorder.failure:
                print(f"error: {recorder.failure}", file=sys.stderr, flush=True)
                code = EXIT_FOREIGN_WRITER
            recorder.destroy_node()
        rclpy.try_shutdown()
    exit_process(code)


if __name__ == "__main__":
    sys.exit(main())
