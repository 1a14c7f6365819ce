"""The recorder's write order: the same samples give the same order and the same bag file,
whatever order they arrive in and however the wall clock runs (bytes compared with sha256)."""

from __future__ import annotations

import hashlib
import random
import time
from pathlib import Path

from acrv_gnc.topics import CLOCK, NAV_STATE, PLANT_STATE, RCS_COMMAND, TOPIC_TYPES
from acrv_sim.recording.bag import BagWriter, TopicSpec, bag_qos
from acrv_sim.recording.write_order import StampOrder

TOPICS = [PLANT_STATE, NAV_STATE, RCS_COMMAND, CLOCK]
STEP_NS = 10_000_000


def streams(steps: int) -> dict[str, list[tuple[int, bytes]]]:
    """Per topic, what its one writer sends, in its order: the state and nav every step, the
    commands of a control period (2 steps) ahead at once, /clock every other step."""
    out: dict[str, list[tuple[int, bytes]]] = {t: [] for t in TOPICS}
    for k in range(steps):
        out[PLANT_STATE].append((k * STEP_NS, f"state {k}".encode()))
        out[NAV_STATE].append((k * STEP_NS, f"nav {k}".encode()))
        if k % 2 == 0:
            out[CLOCK].append((k * STEP_NS, f"clock {k}".encode()))
            for j in (k, k + 1):
                out[RCS_COMMAND].append((j * STEP_NS, f"rcs {j}".encode()))
    return out


def arrival(
    seed: int, per_topic: dict[str, list[tuple[int, bytes]]]
) -> list[tuple[str, int, bytes]]:
    """One interleaving of the writers' streams (each stream's own order kept)."""
    rng = random.Random(seed)
    cursors = dict.fromkeys(per_topic, 0)
    out = []
    while any(cursors[t] < len(per_topic[t]) for t in per_topic):
        topic = rng.choice([t for t in per_topic if cursors[t] < len(per_topic[t])])
        stamp, raw = per_topic[topic][cursors[topic]]
        cursors[topic] += 1
        out.append((topic, stamp, raw))
    return out


def recorded_order(seed: int, per_topic: dict[str, list[tuple[int, bytes]]]) -> list[bytes]:
    """What the recorder writes when the samples come in `arrival(seed)`, taken in batches of
    random size; every topic has a live writer until the end."""
    rng = random.Random(seed + 1000)
    order = StampOrder(TOPICS)
    written: list[tuple[str, int, bytes]] = []
    pending = arrival(seed, per_topic)
    while pending:
        size = rng.randint(1, 9)
        batch, pending = pending[:size], pending[size:]
        for topic, stamp, raw in batch:
            order.push(topic, stamp, raw)
        written += order.release(TOPICS)
    written += order.drain()
    return [raw for _, _, raw in written]


def test_arrival_order_does_not_change_the_written_order() -> None:
    per_topic = streams(60)
    rank = {t: i for i, t in enumerate(TOPICS)}
    expected = [
        raw
        for _, _, raw in sorted(
            ((stamp, rank[t], raw) for t, s in per_topic.items() for stamp, raw in s),
            key=lambda item: (item[0], item[1]),
        )
    ]
    orders = {tuple(recorded_order(seed, per_topic)) for seed in range(8)}
    assert orders == {tuple(expected)}


def test_nothing_is_written_before_a_live_topic_has_spoken() -> None:
    order = StampOrder(TOPICS)
    order.push(PLANT_STATE, 0, b"state 0")
    order.push(CLOCK, 0, b"clock 0")
    assert order.release(TOPICS) == []  # the nav and the command of step 0 may still come
    # a topic whose writer has gone holds nothing back
    assert [raw for _, _, raw in order.release([PLANT_STATE, CLOCK])] == [b"state 0", b"clock 0"]


def _bag_sha256(bag_dir: Path) -> str:
    return hashlib.sha256((bag_dir / f"{bag_dir.name}.mcap").read_bytes()).hexdigest()


def test_same_messages_give_the_same_file_whatever_the_wall_clock(tmp_path: Path) -> None:
    """The chunk boundaries follow the sim time of the messages: a writer that pauses longer
    than the flush period (a loaded machine) writes the same bytes as one that does not."""
    per_topic = streams(300)  # 3 s of sim time: several flush periods
    messages = recorded_order(0, per_topic)
    stamps = [stamp for s in per_topic.values() for stamp, _ in s]
    by_raw = {raw: (t, stamp) for t, s in per_topic.items() for stamp, raw in s}
    specs = [TopicSpec(t, TOPIC_TYPES[t], bag_qos(reliable=True)) for t in TOPICS]
    digests = []
    for name, pause_at in (("fast", None), ("paused", len(messages) // 3)):
        bag_dir = tmp_path / name / "bag"
        bag_dir.parent.mkdir()
        writer = BagWriter(bag_dir, specs, flush_period_s=0.2)
        for i, raw in enumerate(messages):
            if i == pause_at:
                time.sleep(0.3)
            topic, stamp = by_raw[raw]
            writer.write(topic, stamp, raw)
        writer.close()
        digests.append(_bag_sha256(bag_dir))
        metadata = (bag_dir / "metadata.yaml").read_text()
        assert f"message_count: {len(stamps)}" in metadata
    assert digests[0] == digests[1]
    assert (tmp_path / "fast" / "bag" / "metadata.yaml").read_text() == (
        tmp_path / "paused" / "bag" / "metadata.yaml"
    ).read_text()


def test_a_topic_stamped_before_it_is_sent_is_written_in_stamp_order() -> None:
    """The GNSS fix is stamped with its epoch and sent `latency` steps later (the plant's release
    step), once a second: every sample is still written in (stamp, rank) order, whatever the
    arrival, and none before the fix that may precede it has arrived."""
    from acrv_gnc.topics import GNSS_FIX, IMU

    topics = [PLANT_STATE, IMU, GNSS_FIX]
    latency, period, steps = 10, 100, 350
    sent: list[tuple[str, int, bytes]] = []  # in the order the plant publishes them
    for k in range(steps):
        sent.append((IMU, k * STEP_NS, f"imu {k}".encode()))
        if k >= latency and (k - latency) % period == 0:
            sent.append((GNSS_FIX, (k - latency) * STEP_NS, f"fix {k - latency}".encode()))
        sent.append((PLANT_STATE, k * STEP_NS, f"state {k}".encode()))
    rank = {t: i for i, t in enumerate(topics)}
    expected = [raw for t, stamp, raw in sorted(sent, key=lambda m: (m[1], rank[m[0]]))]
    for seed in range(4):
        rng = random.Random(seed)
        queues = {t: [m for m in sent if m[0] == t] for t in topics}
        order = StampOrder(topics)
        written: list[bytes] = []
        while any(queues.values()):
            topic = rng.choice([t for t in topics if queues[t]])
            for _ in range(rng.randint(1, 30)):
                if queues[topic]:
                    _, stamp, raw = queues[topic].pop(0)
                    order.push(topic, stamp, raw)
            released = order.release(topics)
            last_fix = order.last_ns[GNSS_FIX]
            # nothing stamped after the last fix that arrived: the next may still precede it
            assert all(last_fix is not None and s <= last_fix for _, s, _ in released)
            written += [raw for _, _, raw in released]
        written += [raw for _, _, raw in order.drain()]
        assert written == expected
