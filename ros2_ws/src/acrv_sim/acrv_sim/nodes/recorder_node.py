"""/acrv/recorder: records every ACRV topic and /clock to a rosbag2 (v9 + MCAP) bag.

Messages are taken serialized (CDR) from DDS and written unchanged, stamped with their sim time
(the header stamp, or the clock value for /clock). The recorder does not wake for each message:
every `intake_period_s` it takes what has arrived on each topic (the readers' reliable histories
hold it meanwhile, `STEP_QOS`'s depth) and writes the batch in sim-time order, the step chain's
order within a step. On the critical path of the lockstep a wake-up per message costs more than
the write; batching keeps the recorder off it. The node starts no parameter services (it is never
spun; its parameters come from the run's params file). On SIGINT/SIGTERM/SIGHUP (the runner's stop, or
its death: PR_SET_PDEATHSIG) it keeps receiving until the graph has been quiet for `drain_s`, then
closes the bag, so a stopped, interrupted or crashed run still leaves a complete, readable bag of
everything that was published. The bag file is flushed chunk by chunk (`BagWriter`): if the
recorder itself is SIGKILLed, `./acrv bag repair` (run by the runner) recovers what was written. Progress (sim time,
altitude, speed) goes to stdout as JSON lines once per simulated second for the runner to show.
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
from acrv_gnc.nodes.lockstep import (
    STEP_QOS,
    STOP_SIGNALS,
    declare_parameter_table,
    init_without_signal_handlers,
    usage_requested,
)
from acrv_gnc.params import ParamValue
from acrv_gnc.topics import CLOCK, PLANT_STATE, TOPIC_TYPES
from acrv_sim.recording.bag import BagWriter, TopicSpec, bag_qos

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
        "progress_period_steps": 100,  # a progress line every n plant states
        "intake_period_s": 0.005,  # take what has arrived every this long, s (wall)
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
            for topic, msgtype in TOPIC_TYPES.items()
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
            for rank, (topic, msgtype) in enumerate(TOPIC_TYPES.items())
        ]

    def take_arrived(self) -> int:
        """Take every message that has arrived and write them in (sim time, chain order); the
        number taken."""
        batch: list[tuple[int, int, str, bytes]] = []
        for rank, topic, subscription in self._intake:
            while True:
                with subscription.handle:
                    taken = subscription.handle.take_message(subscription.msg_type, True)
                if taken is None:
                    break
                raw = taken[0]
                batch.append((sim_time_ns(raw), rank, topic, raw))
        batch.sort(key=lambda item: (item[0], item[1]))
        for stamp_ns, _, topic, raw in batch:
            self._write(topic, stamp_ns, raw)
        if batch:
            self.last_message_time = time.monotonic()
        return len(batch)

    def _write(self, topic: str, stamp_ns: int, raw: bytes) -> None:
        self.writer.write(topic, stamp_ns, raw)
        self.messages += 1
        if topic == PLANT_STATE:
            count = self.writer.counts[topic]
            if self._wall_start is None:
                self._wall_start = time.monotonic()
            if (count - 1) % self.progress_period_steps == 0:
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
    try:
        try:
            recorder = Recorder()
        except (ValueError, FileExistsError) as error:
            print(f"error: {error}", file=sys.stderr, flush=True)
            return 4
        print(json.dumps({"ready": True}), flush=True)
        while True:
            recorder.take_arrived()
            if stop_requested["at"] is not None:
                quiet = time.monotonic() - max(recorder.last_message_time, stop_requested["at"])
                if quiet >= recorder.drain_s:
                    break
            time.sleep(recorder.intake_period_s)
    finally:
        if recorder is not None:
            recorder.close()
            recorder.destroy_node()
        rclpy.try_shutdown()
    return 0


if __name__ == "__main__":
    sys.exit(main())
