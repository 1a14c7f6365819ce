"""The comparison of a flight-software regression replay (`./acrv replay DIR --fsw`,
acrv_sim.commands.fsw_replay) with the recorded run: every output message against the recorded
one of the same topic and step, all fields, exact equality (floats bit for bit). The loop is open
(the commands do not change the replayed truth), so the same code and configuration must give
identical outputs; anything else is a regression, reported as the first divergence per topic.
"""

from __future__ import annotations

import struct
from collections.abc import Iterator, Sequence
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

from rclpy.serialization import deserialize_message

from acrv_gnc.message_types import message_class_for
from acrv_gnc.topics import (
    ATTITUDE_REFERENCE,
    GUIDANCE_COMMAND,
    NAV_STATE,
    RCS_COMMAND,
    TOPIC_TYPES,
    TORQUE_COMMAND,
)
from acrv_sim.recording.bag import read_raw

#: the flight-software outputs compared, in pipeline order
COMPARED_TOPICS = (NAV_STATE, GUIDANCE_COMMAND, ATTITUDE_REFERENCE, TORQUE_COMMAND, RCS_COMMAND)
MISSING = "(no message)"


class FswReplayError(RuntimeError):
    """The regression replay could not be set up or did not complete."""


# -- comparison (pure) ----------------------------------------------------------------------------


def flatten_fields(message: Any, prefix: str = "") -> Iterator[tuple[str, Any]]:
    """(dotted field path, leaf value) of a ROS message, arrays element by element, in order."""
    for name in message.get_fields_and_field_types():
        value = getattr(message, name)
        path = f"{prefix}{name}"
        if hasattr(value, "get_fields_and_field_types"):
            yield from flatten_fields(value, f"{path}.")
        elif isinstance(value, (str, bytes, bool, int, float)):
            yield path, value
        else:  # fixed arrays (numpy) and sequences
            for i, item in enumerate(list(value)):
                if hasattr(item, "get_fields_and_field_types"):
                    yield from flatten_fields(item, f"{path}[{i}].")
                else:
                    yield f"{path}[{i}]", item.item() if hasattr(item, "item") else item


def same_value(a: Any, b: Any) -> bool:
    """Exact equality; floats bit for bit (NaN equals the same NaN, -0.0 differs from 0.0)."""
    if isinstance(a, float) and isinstance(b, float):
        return struct.pack("<d", a) == struct.pack("<d", b)
    return bool(type(a) is type(b) and a == b)


def first_field_difference(recorded: Any, replayed: Any) -> tuple[str, Any, Any] | None:
    """(field, recorded value, replayed value) of the first differing field, or None."""
    left = list(flatten_fields(recorded))
    right = dict(flatten_fields(replayed))
    for path, value in left:
        other = right.get(path, MISSING)
        if not same_value(value, other):
            return path, value, other
    extra = [p for p in right if p not in dict(left)]
    if extra:
        return extra[0], MISSING, right[extra[0]]
    return None


@dataclass
class Divergence:
    """The first message of a topic whose replayed version differs from the recorded one."""

    step: int
    field: str
    recorded: Any
    replayed: Any


@dataclass
class TopicComparison:
    """Result of comparing one topic: counts and the first divergence (None = identical)."""

    topic: str
    recorded: int
    replayed: int
    identical: int
    differing: int
    first: Divergence | None = None

    @property
    def ok(self) -> bool:
        return self.first is None


def _by_step(messages: Sequence[tuple[int, bytes]], cls: type) -> dict[int, list[bytes]]:
    out: dict[int, list[bytes]] = {}
    for _, data in messages:
        out.setdefault(int(deserialize_message(data, cls).step), []).append(data)
    return out


def compare_topic(
    topic: str,
    msgtype: str,
    recorded: Sequence[tuple[int, bytes]],
    replayed: Sequence[tuple[int, bytes]],
) -> TopicComparison:
    """Compare the recorded and replayed messages of one topic, matched by `step`.

    Messages are equal when their CDR bytes are (or, failing that, every decoded field is);
    a step present on one side only is a divergence too (field "(no message)").
    """
    cls = message_class_for(msgtype)
    left, right = _by_step(recorded, cls), _by_step(replayed, cls)
    result = TopicComparison(topic, len(recorded), len(replayed), 0, 0)
    for step in sorted(set(left) | set(right)):
        a, b = left.get(step, []), right.get(step, [])
        for i in range(max(len(a), len(b))):
            difference: tuple[str, Any, Any] | None
            if i >= len(a):
                difference = (MISSING, MISSING, "present")
            elif i >= len(b):
                difference = (MISSING, "present", MISSING)
            elif a[i] == b[i]:
                difference = None
            else:
                difference = first_field_difference(
                    deserialize_message(a[i], cls), deserialize_message(b[i], cls)
                )
            if difference is None:
                result.identical += 1
                continue
            result.differing += 1
            if result.first is None:
                result.first = Divergence(step, *difference)
    return result


def compare_bags(
    recorded_bag: Path, replayed_bag: Path, topics: Sequence[str] = COMPARED_TOPICS
) -> list[TopicComparison]:
    """Compare `topics` of two bags message by message (see `compare_topic`)."""
    recorded = read_raw(recorded_bag, topics)
    replayed = read_raw(replayed_bag, topics)
    return [
        compare_topic(topic, TOPIC_TYPES[topic], recorded[topic], replayed[topic])
        for topic in topics
    ]


def _text(value: Any) -> str:
    return repr(value) if isinstance(value, float) else str(value)


def format_comparison(results: Sequence[TopicComparison]) -> str:
    """'identical: N messages on T topics', or a table of the first divergence per topic."""
    if all(r.ok for r in results):
        total = sum(r.identical for r in results)
        return f"identical: {total} messages on {len(results)} topics"
    rows = [("topic", "step", "field", "recorded", "replayed", "differing")]
    for r in results:
        if r.first is None:
            rows.append((r.topic, "-", "identical", "", "", f"0 of {r.recorded}"))
        else:
            rows.append(
                (
                    r.topic,
                    str(r.first.step),
                    r.first.field,
                    _text(r.first.recorded),
                    _text(r.first.replayed),
                    f"{r.differing} of {max(r.recorded, r.replayed)}",
                )
            )
    widths = [max(len(row[i]) for row in rows) for i in range(len(rows[0]))]
    lines = [
        "  ".join(cell.ljust(w) for cell, w in zip(row, widths, strict=True)).rstrip()
        for row in rows
    ]
    lines.insert(1, "  ".join("-" * w for w in widths))
    diverged = sum(not r.ok for r in results)
    return (
        f"diverged on {diverged} of {len(results)} topics (first divergence per topic):\n"
        + "\n".join(lines)
    )


def comparison_document(results: Sequence[TopicComparison]) -> dict[str, Any]:
    """The comparison as JSON-able data (written to OUT/comparison.json)."""
    return {
        "identical": all(r.ok for r in results),
        "topics": [
            {**asdict(r), "first": asdict(r.first) if r.first is not None else None}
            for r in results
        ],
    }
