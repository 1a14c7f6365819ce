"""A recorded flight (bag) as numpy time series, and the run summary computed from it.

A bag is untrusted input (it may be truncated by a crashed recorder, foreign, or plain garbage):
every way reading one can fail becomes a :class:`BagReadError` with one line naming the bag and
what is wrong. Only the step-chain topics with exactly their acrv_msgs types (`TOPIC_TYPES`) are
decoded, by our own codec, and the sensor topics with their standard types (`SENSOR_TOPIC_TYPES`)
into the values the navigation reads from them (`acrv_gnc.sensor_messages`); nothing is looked
up or imported by a name the bag holds.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from rosbags.rosbag2 import Reader

from acrv_gnc.cdr import codec_for
from acrv_gnc.message_types import message_class_for
from acrv_gnc.sensor_messages import fix_values, imu_values, velocity_values
from acrv_gnc.topics import (
    ALL_TOPIC_TYPES,
    ATTITUDE_REFERENCE,
    GNSS_FIX,
    GNSS_VELOCITY,
    GUIDANCE_COMMAND,
    IMU,
    NAV_STATE,
    PLANT_STATE,
    RCS_COMMAND,
    SENSOR_TOPIC_TYPES,
    TORQUE_COMMAND,
)
from acrv_sim.analysis.summary import FlightRecord, count_firings
from acrv_sim.config.scenario import cut, one_line
from acrv_sim.recording.bag import find_bag_dir

FLIGHT_TOPICS = (
    PLANT_STATE,
    NAV_STATE,
    GUIDANCE_COMMAND,
    ATTITUDE_REFERENCE,
    TORQUE_COMMAND,
    RCS_COMMAND,
)
#: the plant's sensor topics (recorded in the ins_gnss mode)
SENSOR_TOPICS = tuple(SENSOR_TOPIC_TYPES)
#: every topic of a run's bag with data (`acrv_sim.api`, `./acrv export`, `./acrv report`)
RUN_TOPICS = (*FLIGHT_TOPICS, *SENSOR_TOPICS)
#: sensor topic -> the values a reader takes from one message (as columns: stacked)
_SENSOR_VALUES = {IMU: imu_values, GNSS_FIX: fix_values, GNSS_VELOCITY: velocity_values}


#: what a truncated MCAP file looks like to rosbags (a recorder that did not close its bag)
_TRUNCATION_HINTS = ("end magic", "truncated", "unexpected end", "not enough data", "eof")


class BagReadError(ValueError):
    """A bag cannot be read as an ACRV flight; the message (one line) names the bag and why."""

    def __init__(self, message: str) -> None:
        super().__init__(one_line(message))


def bag_read_failure(bag_dir: Path, error: BaseException) -> BagReadError:
    """A BagReadError for an exception raised while rosbags read `bag_dir`."""
    if isinstance(error, BagReadError):
        return error
    detail = cut(str(error) or type(error).__name__, 160)
    text = f"{type(error).__name__} {detail}".lower()
    if any(hint in text for hint in _TRUNCATION_HINTS):
        return BagReadError(
            f"bag {bag_dir}: truncated or not closed ({detail}); a recorder that crashed leaves "
            f"such a file: try ./acrv bag repair {bag_dir}"
        )
    return BagReadError(f"bag {bag_dir}: not a readable rosbag2 MCAP bag ({detail})")


def recorded_types(reader: Any) -> dict[str, str]:
    """{topic: message type} of an open rosbags Reader ('a | b' if a topic has several)."""
    types: dict[str, set[str]] = {}
    for connection in reader.connections:
        types.setdefault(connection.topic, set()).add(connection.msgtype)
    return {topic: " | ".join(sorted(names)) for topic, names in types.items()}


def describe_topics(types: dict[str, str], limit: int = 6) -> str:
    """'/a (type), /b (type), ...' for error messages (at most `limit` topics)."""
    if not types:
        return "no topics"
    items = [f"{cut(t, 60)} ({cut(m, 60)})" for t, m in sorted(types.items())[:limit]]
    more = f" and {len(types) - limit} more" if len(types) > limit else ""
    return ", ".join(items) + more


def read_flight_raw(
    bag_dir: Path, topics: Sequence[str] = FLIGHT_TOPICS
) -> tuple[dict[str, list[tuple[int, bytes]]], dict[str, str]]:
    """({topic: [(timestamp_ns, CDR bytes), ...]}, {recorded topic: type}) of ACRV topics.

    A topic recorded with another type than `ALL_TOPIC_TYPES` says is refused (BagReadError); so is
    any failure of the reader (truncated, empty or garbage files, bad metadata).
    """
    out: dict[str, list[tuple[int, bytes]]] = {topic: [] for topic in topics}
    try:
        with Reader(bag_dir) as reader:
            recorded = recorded_types(reader)
            connections = []
            for connection in reader.connections:
                if connection.topic not in out:
                    continue
                expected = ALL_TOPIC_TYPES[connection.topic]
                if connection.msgtype != expected:
                    msg = (
                        f"bag {bag_dir}: topic {connection.topic} is recorded as "
                        f"{cut(connection.msgtype)}; an ACRV flight has {expected} there"
                    )
                    raise BagReadError(msg)
                connections.append(connection)
            if connections:  # (rosbags reads every topic when given none)
                for connection, timestamp, raw in reader.messages(connections=connections):
                    out[connection.topic].append((int(timestamp), bytes(raw)))
    except BagReadError:
        raise
    except Exception as error:  # untrusted file: every reader failure is one line
        raise bag_read_failure(bag_dir, error) from error
    return out, recorded


def check_flight_bag(bag_dir: Path, required: Sequence[str] = (PLANT_STATE,)) -> dict[str, str]:
    """Cheap up-front check (no message is read) that `bag_dir` opens and is an ACRV flight.

    The bag must open (not truncated, empty or garbage), every ACRV topic in it must have its
    `ALL_TOPIC_TYPES` type and the `required` topics must be there; returns {topic: type}.
    Raises BagReadError. For commands that start processes on a bag (`replay --fsw`).
    """
    try:
        with Reader(bag_dir) as reader:
            recorded = recorded_types(reader)
            counts: dict[str, int] = {}
            for connection in reader.connections:
                counts[connection.topic] = counts.get(connection.topic, 0) + connection.msgcount
    except Exception as error:  # untrusted file: every reader failure is one line
        raise bag_read_failure(bag_dir, error) from error
    for topic, msgtype in recorded.items():
        expected = ALL_TOPIC_TYPES.get(topic)
        if expected is not None and msgtype != expected:
            msg = (
                f"bag {bag_dir}: topic {topic} is recorded as {cut(msgtype)}; an ACRV flight has "
                f"{expected} there"
            )
            raise BagReadError(msg)
    for topic in required:
        if not counts.get(topic):
            msg = (
                f"bag {bag_dir}: no {topic} ({ALL_TOPIC_TYPES[topic]}) messages; it holds "
                f"{describe_topics(recorded)} (not an ACRV run bag?)"
            )
            raise BagReadError(msg)
    return recorded


@dataclass
class FlightLog:
    """Every field of every step-chain topic as arrays (one row per message, in step order)."""

    topics: dict[str, dict[str, np.ndarray]]
    counts: dict[str, int]
    recorded: dict[str, str] = field(default_factory=dict)  # every topic of the bag: its type
    bag_dir: Path | None = None

    def __getitem__(self, topic: str) -> dict[str, np.ndarray]:
        return self.topics[topic]

    def require(self, topic: str, why: str = "") -> dict[str, np.ndarray]:
        """The columns of `topic`, or a BagReadError saying what the bag holds instead."""
        columns = self.topics.get(topic) or {}
        if not columns:
            where = f"bag {self.bag_dir}" if self.bag_dir is not None else "the bag"
            msg = (
                f"{where}: no {topic} ({ALL_TOPIC_TYPES.get(topic, '?')}) messages{why}; it holds "
                f"{describe_topics(self.recorded)} (not an ACRV run bag?)"
            )
            raise BagReadError(msg)
        return columns


def _decode_columns(
    bag_dir: Path, topic: str, messages: list[tuple[int, bytes]]
) -> dict[str, np.ndarray]:
    """The messages of `topic` as columns in step order, a sensor topic's in bag (stamp) order
    (BagReadError naming a corrupt one)."""
    if not messages:
        return {}
    if topic in _SENSOR_VALUES:
        return _sensor_columns(bag_dir, topic, messages)
    codec = codec_for(message_class_for(ALL_TOPIC_TYPES[topic]))
    try:
        columns = codec.decode_columns([data for _, data in messages])
    except Exception:  # a corrupt message: find and name it
        _decode_rows(bag_dir, topic, messages)
        raise
    order = np.argsort(columns["step"], kind="stable")
    return {key: value[order] for key, value in columns.items()}


def _decode_rows(
    bag_dir: Path, topic: str, messages: list[tuple[int, bytes]]
) -> list[dict[str, Any]]:
    codec = codec_for(message_class_for(ALL_TOPIC_TYPES[topic]))
    rows = []
    for number, (timestamp, data) in enumerate(messages):
        try:
            row = codec.decode(data)
            int(row["step"])
        except Exception as error:  # corrupt bytes: name the message
            msg = (
                f"bag {bag_dir}: {topic} message {number} (t = {timestamp / 1e9:.3f} s) cannot be "
                f"decoded as {ALL_TOPIC_TYPES[topic]} ({type(error).__name__}: {cut(str(error))})"
            )
            raise BagReadError(msg) from error
        rows.append(row)
    return rows


def _sensor_columns(
    bag_dir: Path, topic: str, messages: list[tuple[int, bytes]]
) -> dict[str, np.ndarray]:
    """A sensor topic's messages as the columns of `acrv_gnc.sensor_messages`' values."""
    from rclpy.serialization import deserialize_message

    cls = message_class_for(ALL_TOPIC_TYPES[topic])
    values = _SENSOR_VALUES[topic]
    rows = []
    for number, (timestamp, data) in enumerate(messages):
        try:
            rows.append(values(deserialize_message(data, cls)))
        except Exception as error:  # corrupt bytes: name the message
            msg = (
                f"bag {bag_dir}: {topic} message {number} (t = {timestamp / 1e9:.3f} s) cannot be "
                f"decoded as {ALL_TOPIC_TYPES[topic]} ({type(error).__name__}: {cut(str(error))})"
            )
            raise BagReadError(msg) from error
    return {key: np.asarray([row[key] for row in rows]) for key in rows[0]}


def load_flight_log(path: Path, topics: tuple[str, ...] = FLIGHT_TOPICS) -> FlightLog:
    """Decode the step-chain topics of a run directory or bag into column arrays.

    Raises FileNotFoundError (no bag there) or BagReadError (the bag is unreadable or foreign).
    """
    bag_dir = find_bag_dir(path)
    raw, recorded = read_flight_raw(bag_dir, topics)
    columns: dict[str, dict[str, np.ndarray]] = {}
    for topic in topics:
        columns[topic] = _decode_columns(bag_dir, topic, raw[topic])
    return FlightLog(
        topics=columns,
        counts={t: len(raw[t]) for t in topics},
        recorded=recorded,
        bag_dir=bag_dir,
    )


def flight_record(log: FlightLog) -> FlightRecord:
    """The summary's view of a flight log (ends at the last plant state)."""
    state = log.require(PLANT_STATE, " (the summary needs them)")
    reference = log[ATTITUDE_REFERENCE]
    final_step = int(state["step"][-1])
    guidance = log[GUIDANCE_COMMAND]
    torque = log[TORQUE_COMMAND]

    def at_or_before(columns: dict[str, np.ndarray], key: str, default: Any) -> Any:
        if not columns:
            return default
        index = np.nonzero(columns["step"] <= final_step)[0]
        return columns[key][index[-1]] if index.size else default

    keep = reference["step"] <= final_step if reference else np.zeros(0, dtype=bool)
    return FlightRecord(
        state_step=state["step"].astype(np.int64),
        time_s=state["time_s"],
        latitude_rad=state["latitude_rad"],
        longitude_rad=state["longitude_rad"],
        altitude_m=state["altitude_m"],
        heading_rad=state["heading_rad"],
        load_factor_g=state["load_factor_g"],
        heat_flux_w_m2=state["heat_flux_w_m2"],
        heat_load_j_m2=state["heat_load_j_m2"],
        dynamic_pressure_pa=state["dynamic_pressure_pa"],
        orientation=state["orientation"],
        reference_step=reference["step"][keep].astype(np.int64)
        if reference
        else np.zeros(0, np.int64),
        reference_orientation=reference["orientation"][keep] if reference else np.zeros((0, 4)),
        # The propellant the plant lost (truth), not the modulator's own count.
        propellant_used_kg=float(state["propellant_used_kg"][-1]),
        thruster_firings=count_firings(state["thrust_torque_body"]),
        bank_reversals=int(at_or_before(guidance, "reversal_count", 0)),
        torque_command=torque["torque"][torque["step"] <= final_step]
        if torque
        else np.zeros((0, 3)),
    )
