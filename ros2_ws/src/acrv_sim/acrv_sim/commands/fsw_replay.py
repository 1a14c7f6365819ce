"""`./acrv replay DIR --fsw`: flight-software regression replay against a recorded run.

The recorded truth (/acrv/plant/state) is fed by `/acrv/replay_plant` into freshly started
flight-software node processes (the real executables: navigation, guidance, reference,
attitude_controller, modulator), configured from the run's `config.yaml` re-resolved plus the
`--set flight_software.<section>.<param>=value` overrides, in the plant's lockstep protocol. The
recorder node records their outputs to `OUT/bag`, and every output message is compared with the
recorded one of the same topic and step (acrv_sim.recording.fsw_replay). Exit 0 identical, 1
diverged or failed, 2 bad input, 128 + N stopped by signal N.
"""

from __future__ import annotations

import json
import signal
import sys
import time
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from acrv_gnc.graph import REPLAY
from acrv_gnc.sensor_messages import gnss_schedule
from acrv_gnc.topics import PLANT_STATE, SENSOR_TOPIC_TYPES, USE_SIM_TIME
from acrv_sim.commands.shell import EXIT_FAILED, EXIT_OK, EXIT_USAGE, domain_held, exit_status_for
from acrv_sim.engines.runner import RosRun, RosRunResult, RunError, RunProcesses, prepare_run
from acrv_sim.errors import print_error
from acrv_sim.recording.bag import find_bag_dir
from acrv_sim.recording.fsw_replay import (
    FswReplayError,
    compare_bags,
    comparison_document,
    format_comparison,
)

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
    with domain_held(args.domain, "replay --fsw: ") as domain_lock:  # held elsewhere: exit 2
        outcome = _fly(args, setup, domain_lock)
    if outcome.interrupted:
        print(f"acrv replay --fsw: interrupted; partial bag in {setup.out_dir}", file=sys.stderr)
        return exit_status_for(outcome.signal or signal.SIGINT)
    if outcome.failure:
        print(f"acrv replay --fsw: failed: {outcome.failure}", file=sys.stderr)
        return EXIT_FAILED
    results = compare_bags(setup.source_bag, setup.out_dir / "bag")
    document = comparison_document(results)
    document["parameter_changes"] = {k: list(v) for k, v in setup.changed.items()}
    (setup.out_dir / "comparison.json").write_text(
        json.dumps(document, indent=2, default=str) + "\n"
    )
    print(format_comparison(results))
    return EXIT_OK if document["identical"] else EXIT_FAILED
