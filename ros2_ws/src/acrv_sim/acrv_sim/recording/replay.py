"""Publish a recorded bag back onto ROS 2 (`./acrv replay`, acrv_sim.commands.replay), with its QoS, timing and /clock.

Every recorded message is published as the CDR bytes stored in the bag (rclpy 7.1's
`Publisher.publish` takes `bytes` and hands them to `rmw_publish_serialized_message`), so a
subscriber sees exactly the recorded contents. Each topic is offered with the QoS profile recorded
in the bag metadata (`offered_qos_profiles`); messages go out in bag-timestamp (sim-time) order,
paced against the wall clock by `--rate` (0 = as fast as possible). /clock carries the recorded sim
time: the bag's own /clock messages when it has them, otherwise one Clock per new message
timestamp. At full speed (`--rate 0`) reliable KEEP_LAST publishers are throttled to what their
subscribers' DDS readers acknowledge (`AckThrottle`), so no sample is overwritten in the
publisher before it was delivered. An acknowledgement means "in the subscriber's queue", not
"processed": a subscriber whose callbacks fall more than its own KEEP_LAST depth behind still
drops samples, as with `ros2 bag play`; for such subscribers use a finite `--rate`. (Measured:
the recorder node re-records a whole nominal entry, 297 k messages, at `--rate 0` in 39 s,
identical message for message.)

The pure part (bag topics, QoS conversion, type resolution, the pacing schedule) is plain
functions; `PlayerNode` only holds the publishers.

A bag is untrusted input: only the message types of `KNOWN_MESSAGE_TYPES` (acrv_msgs and
rosgraph_msgs/msg/Clock, the types an ACRV run records) can be replayed, their classes imported
from a fixed table, never by a name read from the bag; a truncated, empty or garbage bag is one
error line (exit 2), see `acrv_sim.recording.flight_log.BagReadError`.
"""

from __future__ import annotations

import sys
import time
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from rclpy.duration import Duration
from rclpy.node import Node
from rclpy.qos import (
    DurabilityPolicy,
    HistoryPolicy,
    LivelinessPolicy,
    QoSProfile,
    ReliabilityPolicy,
)
from rosbags.interfaces import Qos, QosDurability, QosHistory, QosLiveliness, QosReliability
from rosbags.rosbag2 import Reader

from acrv_gnc.topics import ACRV_MESSAGE_TYPES, ALL_TOPIC_TYPES, CLOCK
from acrv_sim.config.scenario import cut
from acrv_sim.recording.flight_log import bag_read_failure

CLOCK_TYPE = "rosgraph_msgs/msg/Clock"
#: rosbag2 writes "infinite" durations as (2^31 - 1 s, 2^32 - 1 ns); rclpy's default (0) means the same
_INFINITE_SEC, _INFINITE_NSEC = 2147483647, 4294967295
#: /clock when the bag has none: what ./acrv run bags record for /clock (reliable, which serves
#: best-effort TimeSources too; volatile, as clocks are)
SYNTHESIZED_CLOCK_QOS = QoSProfile(
    history=HistoryPolicy.KEEP_LAST,
    depth=5000,
    reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.VOLATILE,
)
#: how long a full-speed replay waits for a subscriber's acknowledgements before going on (and
#: warning that samples may be lost); waited in slices of ACK_POLL_S so Ctrl-C stays responsive
ACK_TIMEOUT_S = 60.0
ACK_POLL_S = 0.25


class ReplayError(RuntimeError):
    """The bag cannot be replayed as asked; the message names the topic, type or option."""


#: the only message types replay publishes: rosbag2 type -> (Python module, class name); the
#: module names are ours, never taken from a bag
KNOWN_MESSAGE_TYPES: dict[str, tuple[str, str]] = {
    **{f"acrv_msgs/msg/{name}": ("acrv_msgs.msg", name) for name in ACRV_MESSAGE_TYPES},
    **{t: (f"{t.split('/')[0]}.msg", t.split("/")[2]) for t in ALL_TOPIC_TYPES.values()},
    CLOCK_TYPE: ("rosgraph_msgs.msg", "Clock"),
}


@dataclass(frozen=True)
class BagTopic:
    """One recorded topic: name, rosbag2 type, offered QoS (rclpy) and message count."""

    name: str
    msgtype: str
    qos: QoSProfile
    count: int
    serialization_format: str = "cdr"


# -- bag metadata -----------------------------------------------------------------------------


def _duration(sec: int, nsec: int) -> Duration:
    if (sec, nsec) == (_INFINITE_SEC, _INFINITE_NSEC) or (sec, nsec) == (0, 0):
        return Duration()
    return Duration(seconds=sec, nanoseconds=nsec)


_HISTORY = {
    QosHistory.KEEP_LAST: HistoryPolicy.KEEP_LAST,
    QosHistory.KEEP_ALL: HistoryPolicy.KEEP_ALL,
    QosHistory.SYSTEM_DEFAULT: HistoryPolicy.SYSTEM_DEFAULT,
}
_RELIABILITY = {
    QosReliability.RELIABLE: ReliabilityPolicy.RELIABLE,
    QosReliability.BEST_EFFORT: ReliabilityPolicy.BEST_EFFORT,
    QosReliability.SYSTEM_DEFAULT: ReliabilityPolicy.SYSTEM_DEFAULT,
}
_DURABILITY = {
    QosDurability.TRANSIENT_LOCAL: DurabilityPolicy.TRANSIENT_LOCAL,
    QosDurability.VOLATILE: DurabilityPolicy.VOLATILE,
    QosDurability.SYSTEM_DEFAULT: DurabilityPolicy.SYSTEM_DEFAULT,
}
_LIVELINESS = {
    QosLiveliness.AUTOMATIC: LivelinessPolicy.AUTOMATIC,
    QosLiveliness.MANUAL_BY_TOPIC: LivelinessPolicy.MANUAL_BY_TOPIC,
    QosLiveliness.SYSTEM_DEFAULT: LivelinessPolicy.SYSTEM_DEFAULT,
}


def rclpy_qos(profiles: Sequence[Qos], topic: str) -> QoSProfile:
    """The rclpy QoS to offer for a topic recorded with `profiles` (rosbag2 offered_qos_profiles).

    One profile (or several equal ones): that profile. Several different publishers: like
    `ros2 bag play`, the most compatible offer: reliable only if every recorded publisher was,
    transient-local only if every one was, the deepest history. No profile: reliable, volatile,
    depth 10 (the rclpy default).
    """
    if not profiles:
        return QoSProfile(depth=10)
    first = profiles[0]
    reliable = all(p.reliability == QosReliability.RELIABLE for p in profiles)
    transient = all(p.durability == QosDurability.TRANSIENT_LOCAL for p in profiles)
    if all(p == first for p in profiles):
        reliability = _RELIABILITY.get(first.reliability, ReliabilityPolicy.RELIABLE)
        durability = _DURABILITY.get(first.durability, DurabilityPolicy.VOLATILE)
    else:
        reliability = ReliabilityPolicy.RELIABLE if reliable else ReliabilityPolicy.BEST_EFFORT
        durability = DurabilityPolicy.TRANSIENT_LOCAL if transient else DurabilityPolicy.VOLATILE
    history = _HISTORY.get(first.history, HistoryPolicy.KEEP_LAST)
    depth = max(int(p.depth) for p in profiles)
    if history == HistoryPolicy.KEEP_LAST and depth < 1:
        msg = f"topic {topic}: recorded QoS has KEEP_LAST history with depth {depth}; need >= 1"
        raise ReplayError(msg)
    return QoSProfile(
        history=history,
        depth=max(depth, 1),
        reliability=reliability,
        durability=durability,
        deadline=_duration(first.deadline.sec, first.deadline.nsec),
        lifespan=_duration(first.lifespan.sec, first.lifespan.nsec),
        liveliness=_LIVELINESS.get(first.liveliness, LivelinessPolicy.AUTOMATIC),
        liveliness_lease_duration=_duration(
            first.liveliness_lease_duration.sec, first.liveliness_lease_duration.nsec
        ),
        avoid_ros_namespace_conventions=bool(first.avoid_ros_namespace_conventions),
    )


def bag_topics(reader: Reader) -> dict[str, BagTopic]:
    """{topic: BagTopic} of an open rosbags Reader, in recorded order."""
    grouped: dict[str, list[Any]] = {}
    for connection in reader.connections:
        grouped.setdefault(connection.topic, []).append(connection)
    topics: dict[str, BagTopic] = {}
    for name, connections in grouped.items():
        types = sorted({c.msgtype for c in connections})
        if len(types) > 1:
            msg = f"topic {name}: recorded with several message types {types}; cannot replay it"
            raise ReplayError(msg)
        profiles = [p for c in connections for p in getattr(c.ext, "offered_qos_profiles", [])]
        formats = {getattr(c.ext, "serialization_format", "cdr") for c in connections}
        topics[name] = BagTopic(
            name=name,
            msgtype=types[0],
            qos=rclpy_qos(profiles, name),
            count=sum(int(c.msgcount) for c in connections),
            serialization_format=formats.pop() if len(formats) == 1 else "mixed",
        )
    return topics


def select_topics(
    available: dict[str, BagTopic], requested: Sequence[str] | None, *, clock: bool
) -> list[BagTopic]:
    """The topics to publish: all of the bag's, or `requested` (each must be in the bag).

    /clock is kept whenever `clock` is true, whatever `requested` says (it is the replay's time).
    """
    if requested:
        unknown = [t for t in requested if t not in available]
        if unknown:
            msg = f"--topics: {unknown} not in the bag; it holds {sorted(available)}"
            raise ReplayError(msg)
        names = set(requested)
    else:
        names = set(available)
    if clock and CLOCK in available:
        names.add(CLOCK)
    elif not clock:
        names.discard(CLOCK)
    chosen = [topic for name, topic in available.items() if name in names]
    for topic in chosen:
        if topic.serialization_format != "cdr":
            msg = f"topic {topic.name}: serialization format {topic.serialization_format!r}; only 'cdr' can be replayed"
            raise ReplayError(msg)
    return chosen


def resolve_message_class(topic: str, msgtype: str) -> type:
    """The rclpy class of a known `msgtype` (`KNOWN_MESSAGE_TYPES`), or a ReplayError.

    Nothing is imported by a name from the bag: a type outside the allow-list is refused.
    """
    import importlib

    known = KNOWN_MESSAGE_TYPES.get(msgtype)
    if known is None:
        parts = msgtype.split("/")
        why = ""
        if parts[0] == "acrv_msgs" and len(parts) == 3:
            why = f" (acrv_msgs has no message {cut(parts[2])})"
        msg = (
            f"topic {cut(topic)}: unknown message type {cut(msgtype)}{why}; ./acrv replay "
            f"publishes only {', '.join(sorted(KNOWN_MESSAGE_TYPES))}: replay the known topics "
            "with --topics, or play this bag with ros2 bag play"
        )
        raise ReplayError(msg)
    module_name, name = known
    try:
        module = importlib.import_module(module_name)
    except ImportError as error:
        msg = f"topic {topic}: message type {msgtype}: {module_name} is not built (./acrv setup)"
        raise ReplayError(msg) from error
    cls = getattr(module, name, None)
    if not isinstance(cls, type):
        msg = f"topic {topic}: message type {msgtype}: {module_name} has no message {name}"
        raise ReplayError(msg)
    return cls


def window_ns(
    start_s: float | None, end_s: float | None, bag_start_ns: int, bag_end_ns: int
) -> tuple[int, int]:
    """The [start, end] sim-time window in ns (seconds of recorded sim time; default the whole bag)."""
    start = bag_start_ns if start_s is None else round(start_s * 1e9)
    end = bag_end_ns if end_s is None else round(end_s * 1e9)
    if end < start:
        msg = f"--start {start_s} s is after --end {end_s} s"
        raise ReplayError(msg)
    if start > bag_end_ns or end < bag_start_ns:
        msg = (
            f"window [{start / 1e9:.3f}, {end / 1e9:.3f}] s holds no message; the bag spans "
            f"[{bag_start_ns / 1e9:.3f}, {bag_end_ns / 1e9:.3f}] s of sim time"
        )
        raise ReplayError(msg)
    return start, end


def clock_cdr(timestamp_ns: int) -> bytes:
    """Serialized rosgraph_msgs/Clock (little-endian CDR) of a sim time in ns."""
    import struct

    sec, nanosec = divmod(int(timestamp_ns), 1_000_000_000)
    return b"\x00\x01\x00\x00" + struct.pack("<iI", sec, nanosec)


class Pacer:
    """Maps recorded sim time to wall time: wall = start + (t - t0) / rate (rate 0: no waiting)."""

    def __init__(self, rate: float, first_ns: int, now: Callable[[], float] = time.monotonic):
        if rate < 0:
            msg = f"--rate {rate}: must be >= 0 (1 = recorded speed, 0 = as fast as possible)"
            raise ReplayError(msg)
        self.rate = rate
        self.first_ns = first_ns
        self._now = now
        self.wall_start = now()

    def delay_s(self, timestamp_ns: int) -> float:
        """Seconds to wait before publishing a message of sim time `timestamp_ns` (<= 0: now)."""
        if self.rate == 0:
            return 0.0
        due = self.wall_start + (timestamp_ns - self.first_ns) / 1e9 / self.rate
        return due - self._now()


# -- the player ---------------------------------------------------------------------------------


class PlayerNode(Node):
    """Holds one publisher per replayed topic (recorded QoS); publishing is `BagPlayer`'s job."""

    def __init__(self, topics: Sequence[BagTopic], classes: dict[str, type], context: Any) -> None:
        super().__init__("bag_player", namespace="/acrv", context=context)
        self.publishers_by_topic = {
            topic.name: self.create_publisher(classes[topic.name], topic.name, topic.qos)
            for topic in topics
        }


@dataclass
class ReplayOptions:
    """What `./acrv replay` was asked to do (sim-time window in seconds)."""

    rate: float = 1.0
    topics: Sequence[str] | None = None
    start_s: float | None = None
    end_s: float | None = None
    loop: bool = False
    clock: bool = True
    wait_subscribers: int = 0
    wait_timeout_s: float = 60.0


@dataclass
class ReplayStats:
    """Counts of one replay (all passes)."""

    published: dict[str, int]
    passes: int
    interrupted: bool = False


class AckThrottle:
    """Keeps a full-speed replay from overwriting samples its subscribers have not received yet.

    A reliable KEEP_LAST writer drops its oldest sample when `depth` newer ones are waiting, even
    unacknowledged. So, when active (`--rate 0`), once any reliable KEEP_LAST topic has published
    `fill` of its depth since the last check, wait until every subscriber acknowledged every
    reliable publisher's samples (at most `timeout_s`, then warn and go on). Acknowledgements ride
    on the writers' heartbeats (Fast DDS: every 3 s), so one wait covers all topics at once.
    `flush(final=True)` (always, at the end) lets the last samples arrive before the publishers
    are destroyed. It cannot see a subscriber's own queue overflowing (see the module docstring).
    """

    def __init__(
        self,
        publishers: dict[str, Any],
        topics: Sequence[BagTopic],
        *,
        active: bool,
        fill: float = 0.8,
        timeout_s: float = ACK_TIMEOUT_S,
        stopped: Callable[[], bool] = lambda: False,
        warn: Callable[[str], None] | None = None,
    ) -> None:
        self.publishers = publishers
        self.active = active
        self.limits = {
            t.name: max(1, int(t.qos.depth * fill))
            for t in topics
            if t.qos.reliability == ReliabilityPolicy.RELIABLE
            and t.qos.history == HistoryPolicy.KEEP_LAST
        }
        self.pending = dict.fromkeys(self.limits, 0)
        self.timeout_s = timeout_s
        self.stopped = stopped
        self.warn = warn
        self.waits = 0
        self.timeouts: list[str] = []

    def published(self, topic: str) -> None:
        """Count one sample of `topic`; wait for acknowledgements when its history is filling."""
        if topic not in self.pending:
            return
        self.pending[topic] += 1
        if self.active and self.pending[topic] >= self.limits[topic]:
            self.flush()

    def _wait(self, topic: str) -> bool:
        deadline = time.monotonic() + self.timeout_s
        poll = Duration(nanoseconds=round(ACK_POLL_S * 1e9))
        while not self.publishers[topic].wait_for_all_acked(poll):
            if self.stopped():
                return True
            if time.monotonic() > deadline:
                return False
        return True

    def flush(self, *, final: bool = False) -> None:
        """Wait until the reliable publishers' samples so far are acknowledged (or time out)."""
        if not (self.active or final):
            return
        waiting = [topic for topic, n in self.pending.items() if n > 0 or final]
        for topic in waiting:
            if not self._wait(topic):
                self.timeouts.append(topic)
                if self.warn is not None:
                    self.warn(
                        f"acrv replay: warning: {topic}: a subscriber acknowledged nothing for "
                        f"{self.timeout_s:.0f} s; going on (it may miss samples)"
                    )
            self.pending[topic] = 0
        self.waits += 1


class BagPlayer:
    """Publishes the selected topics of a bag in sim-time order (see the module docstring)."""

    def __init__(self, bag_dir: Path, options: ReplayOptions) -> None:
        self.bag_dir = bag_dir
        self.options = options
        try:
            with Reader(bag_dir) as reader:
                self.available = bag_topics(reader)
                self.bag_start_ns, self.bag_end_ns = int(reader.start_time), int(reader.end_time)
        except ReplayError:
            raise
        except Exception as error:  # untrusted file: every reader failure is one line
            raise bag_read_failure(bag_dir, error) from error
        self.topics = select_topics(self.available, options.topics, clock=options.clock)
        self.classes = {t.name: resolve_message_class(t.name, t.msgtype) for t in self.topics}
        self.start_ns, self.end_ns = window_ns(
            options.start_s, options.end_s, self.bag_start_ns, self.bag_end_ns
        )
        self.synthesize_clock = options.clock and CLOCK not in self.available
        if self.synthesize_clock:
            self.classes[CLOCK] = resolve_message_class(CLOCK, CLOCK_TYPE)
            self.topics.append(BagTopic(CLOCK, CLOCK_TYPE, SYNTHESIZED_CLOCK_QOS, 0))
        self.stop_requested = False

    def messages(self) -> Iterator[tuple[str, int, bytes]]:
        """(topic, sim time ns, CDR) in time order within the window, /clock synthesized if needed."""
        recorded = [t.name for t in self.topics if t.name in self.available]
        if not recorded:  # (rosbags reads every topic when given no connection)
            return
        last_clock: int | None = None
        try:
            with Reader(self.bag_dir) as reader:
                connections = [c for c in reader.connections if c.topic in recorded]
                for connection, timestamp, raw in reader.messages(
                    connections=connections, start=self.start_ns, stop=self.end_ns + 1
                ):
                    if self.synthesize_clock and timestamp != last_clock:
                        last_clock = timestamp
                        yield CLOCK, timestamp, clock_cdr(timestamp)
                    yield connection.topic, timestamp, bytes(raw)
        except Exception as error:  # a bag damaged past its index: one line, exit 2
            raise bag_read_failure(self.bag_dir, error) from error

    def wait_for_subscribers(self, node: PlayerNode) -> None:
        """Block until every publisher has `wait_subscribers` matched subscriptions (or fail)."""
        wanted = self.options.wait_subscribers
        if wanted <= 0:
            return
        deadline = time.monotonic() + self.options.wait_timeout_s
        while True:
            short = {
                name: pub.get_subscription_count()
                for name, pub in node.publishers_by_topic.items()
                if pub.get_subscription_count() < wanted
            }
            if not short:
                return
            if self.stop_requested:
                return
            if time.monotonic() > deadline:
                msg = (
                    f"--wait-subscribers {wanted}: after {self.options.wait_timeout_s:.0f} s these topics "
                    f"have fewer subscribers: {short}"
                )
                raise ReplayError(msg)
            time.sleep(0.05)

    def play(self, node: PlayerNode, progress: Callable[[str], None] | None = None) -> ReplayStats:
        """Publish every selected message (every pass with --loop) until done or stopped."""
        stats = ReplayStats(published=dict.fromkeys(node.publishers_by_topic, 0), passes=0)
        throttle = AckThrottle(
            node.publishers_by_topic,
            self.topics,
            active=self.options.rate == 0,
            stopped=lambda: self.stop_requested,
            warn=lambda line: print(line, file=sys.stderr, flush=True),
        )
        total = sum(t.count for t in self.topics if t.name in self.available)
        self.wait_for_subscribers(node)
        while not self.stop_requested:
            pacer = Pacer(self.options.rate, self.start_ns)
            last_report = time.monotonic()
            sent = 0
            for topic, timestamp, raw in self.messages():
                delay = pacer.delay_s(timestamp)
                while delay > 0 and not self.stop_requested:
                    time.sleep(min(delay, 0.1))
                    delay = pacer.delay_s(timestamp)
                if self.stop_requested:
                    break
                publisher = node.publishers_by_topic[topic]
                publisher.publish(raw)
                stats.published[topic] += 1
                sent += 1
                throttle.published(topic)
                if progress is not None and time.monotonic() - last_report >= 1.0:
                    last_report = time.monotonic()
                    progress(
                        format_progress(
                            timestamp, self.start_ns, self.end_ns, sent, total, stats.passes
                        )
                    )
            else:
                stats.passes += 1
                if not self.options.loop:
                    break
                continue
            break
        throttle.flush(final=True)
        stats.interrupted = self.stop_requested
        return stats


def format_progress(
    timestamp_ns: int, start_ns: int, end_ns: int, sent: int, total: int, passes: int
) -> str:
    """One progress line: sim time, fraction of the window, messages sent (this pass)."""
    span = max(end_ns - start_ns, 1)
    fraction = min(max((timestamp_ns - start_ns) / span, 0.0), 1.0)
    loop = f"  pass {passes + 1}" if passes else ""
    return (
        f"t = {timestamp_ns / 1e9:9.2f} s of [{start_ns / 1e9:.2f}, {end_ns / 1e9:.2f}]  "
        f"{100.0 * fraction:5.1f} %  {sent} of ~{total} messages{loop}"
    )
