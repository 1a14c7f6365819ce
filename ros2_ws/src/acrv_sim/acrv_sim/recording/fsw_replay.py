"""`./acrv replay DIR --fsw`: flight-software regression replay against a recorded run.

The recorded truth (/acrv/plant/state) is fed by `/acrv/replay_plant` into freshly started
flight-software node processes (the real executables: navigation, guidance, reference,
attitude_controller, modulator), configured from the run's `config.yaml` re-resolved plus the
`--set flight_software.<section>.<param>=value` overrides, in the plant's lockstep protocol. The
recorder node records their outputs to `OUT/bag`, and every output message is compared with the
recorded one of the same topic and step, all fields, exact equality (floats bit for bit). The
loop is open (the commands do not change the replayed truth), so the same code and configuration
must give identical outputs; anything else is a regression, reported as the first divergence
per topic.
"""

from __future__ import annotations

import json
import signal
import struct
import sys
import time
from collections.abc import Iterator, Sequence
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

from rclpy.serialization import deserialize_message

from acrv_gnc.graph import REPLAY
from acrv_gnc.message_types import message_class_for
from acrv_gnc.sensor_messages import gnss_schedule
from acrv_gnc.topics import (
    ATTITUDE_REFERENCE,
    GUIDANCE_COMMAND,
    NAV_STATE,
    PLANT_STATE,
    RCS_COMMAND,
    SENSOR_TOPIC_TYPES,
    TOPIC_TYPES,
    TORQUE_COMMAND,
    USE_SIM_TIME,
)
from acrv_sim.engines.runner import (
    RosRun,
    RosRunResult,
    RunError,
    RunProcesses,
    exit_status_for,
    prepare_run,
)
from acrv_sim.errors import print_error
from acrv_sim.recording.bag import find_bag_dir, read_raw

#: the flight-software outputs compared, in pipeline order
COMPARED_TOPICS = (NAV_STATE, GUIDANCE_COMMAND, ATTITUDE_REFERENCE, TORQUE_COMMAND, RCS_COMMAND)
EXIT_DIVERGED = 1
EXIT_USAGE = 2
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


# -- the run --------------------------------------------------------------------------------------


#: the run's graph with /acrv/replay_plant driving the lockstep in the plant's place
REPLAY_GRAPH = RunProcesses.of(REPLAY)


@dataclass
class FswReplaySetup:
    """Where a regression replay reads and writes, and with which configuration."""

    source_bag: Path
    out_dir: Path
    params_file: Path
    changed: dict[str, tuple[Any, Any]] = field(default_factory=dict)


def config_path_of(path: Path) -> Path:
    """The config.yaml of a run directory (given the run or its bag directory)."""
    for candidate in (path / "config.yaml", path.parent / "config.yaml"):
        if candidate.exists():
            return candidate
    msg = f"no config.yaml at {path} or {path.parent}: --fsw needs a run directory written by ./acrv run"
    raise FswReplayError(msg)


def changed_parameters(before: Any, after: Any) -> dict[str, tuple[Any, Any]]:
    """{flight_software.<section>.<param>: (recorded, replay)} of the parameters that differ."""
    out: dict[str, tuple[Any, Any]] = {}
    for section, values in after.flight_software.items():
        old = before.flight_software.get(section, {})
        for key, value in values.items():
            if old.get(key) != value:
                out[f"flight_software.{section}.{key}"] = (old.get(key), value)
    return out


def prepare_fsw_replay(
    path: Path, overrides: Sequence[str], out: Path | None, input_timeout_s: float
) -> FswReplaySetup:
    """Re-resolve the run's configuration with the overrides and write OUT's run files."""
    from acrv_sim.config.run_config import ConfigError, load_run_config
    from acrv_sim.recording.flight_log import BagReadError, check_flight_bag

    source_bag = find_bag_dir(path)
    try:  # before any process starts: a truncated or foreign bag is one line, exit 2
        check_flight_bag(source_bag)
    except BagReadError as error:
        raise FswReplayError(str(error)) from error
    config_file = config_path_of(path)
    wrong = [o for o in overrides if not o.startswith("flight_software.")]
    if wrong:
        msg = (
            f"--set {wrong[0]}: a regression replay changes only flight-software parameters "
            f"(flight_software.<section>.<param>=value); the truth is the recorded one"
        )
        raise FswReplayError(msg)
    try:
        recorded = load_run_config(config_file)
        config = load_run_config(config_file, list(overrides))
    except ConfigError as error:
        raise FswReplayError(str(error)) from error
    run_dir = config_file.parent
    rates = config.rates
    replay_plant: dict[str, Any] = {
        "use_sim_time": USE_SIM_TIME,
        "source_bag": str(source_bag.resolve()),
        "command_period_steps": rates.command_period_steps,
        "input_timeout_s": float(input_timeout_s),
        "wait_for_nodes": list(REPLAY_GRAPH.nodes),
    }
    if config.fsw_config().navigation.mode == "ins_gnss":  # the navigation reads the sensors
        try:
            check_flight_bag(source_bag, required=(PLANT_STATE, *SENSOR_TOPIC_TYPES))
        except BagReadError as error:
            msg = f"{error} (the navigation mode is ins_gnss: it flies from the sensor topics)"
            raise FswReplayError(msg) from error
        gnss = config.scenario.sensors.gnss
        _, latency = gnss_schedule(gnss.rate_hz, gnss.latency_s, rates.plant_hz)
        replay_plant |= {"sensors": True, "gnss_latency_steps": latency}
    try:
        params_file = prepare_run(
            out
            if out is not None
            else run_dir / time.strftime("fsw_replay_%Y%m%dT%H%M%SZ", time.gmtime()),
            config,
            input_timeout_s=input_timeout_s,
            graph=REPLAY_GRAPH,
            node_parameters={"/acrv/plant": None, "/acrv/replay_plant": replay_plant},
        )
    except RunError as error:
        raise FswReplayError(str(error)) from error
    out_dir = params_file.parent
    return FswReplaySetup(source_bag, out_dir, params_file, changed_parameters(recorded, config))


def _fly(args: Any, setup: FswReplaySetup, domain_lock: Any) -> RosRunResult:
    """Fly the flight software against the recorded truth on the locked domain."""
    changes = ", ".join(f"{k}: {a!r} -> {b!r}" for k, (a, b) in setup.changed.items()) or "none"
    print(
        f"acrv replay --fsw: {setup.source_bag} -> {setup.out_dir} on "
        f"ROS_DOMAIN_ID={domain_lock.domain_id}; parameter changes: {changes}",
        file=sys.stderr,
        flush=True,
    )
    run = RosRun(
        setup.out_dir,
        setup.params_file,
        domain_id=domain_lock.domain_id,
        network=args.network,
        graph=REPLAY_GRAPH,
        show_progress=not args.quiet,
        inherit_fds=(domain_lock.fd,),
    )
    return run.fly()


def fsw_replay_command(args: Any) -> int:
    """`./acrv replay DIR --fsw`: exit 0 identical, 1 diverged or failed, 2 bad input, 128 + N
    stopped by signal N (130 Ctrl-C)."""
    try:
        setup = prepare_fsw_replay(args.path, args.set, args.out, args.input_timeout)
    except (FswReplayError, FileNotFoundError) as error:
        print_error(f"replay --fsw: {error}")
        return EXIT_USAGE
    from acrv_sim.engines.domain_lock import DomainBusyError, acquire_domain

    try:
        domain_lock = acquire_domain(args.domain)
    except DomainBusyError as error:
        print_error(f"replay --fsw: {error}")
        return EXIT_USAGE
    try:
        outcome = _fly(args, setup, domain_lock)
    finally:
        domain_lock.release()
    if outcome.interrupted:
        print(f"acrv replay --fsw: interrupted; partial bag in {setup.out_dir}", file=sys.stderr)
        return exit_status_for(outcome.signal or signal.SIGINT)
    if outcome.failure:
        print(f"acrv replay --fsw: failed: {outcome.failure}", file=sys.stderr)
        return EXIT_DIVERGED
    results = compare_bags(setup.source_bag, setup.out_dir / "bag")
    document = comparison_document(results)
    document["parameter_changes"] = {k: list(v) for k, v in setup.changed.items()}
    (setup.out_dir / "comparison.json").write_text(
        json.dumps(document, indent=2, default=str) + "\n"
    )
    print(format_comparison(results))
    return 0 if document["identical"] else EXIT_DIVERGED
