"""The `./acrv run` command: arguments, configuration (or a campaign case), the engine, the
summary. The ROS engine's process supervision is `acrv_sim.engines.runner`; the
in-process engine is `acrv_sim.engines.inprocess`.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import signal
import sys
import time
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

from acrv_sim.commands.shell import domain_held, exit_status_for, registered
from acrv_sim.commands.shell import run as shell_run
from acrv_sim.engines.dds import NetworkSettings, add_network_arguments, validate_network_args
from acrv_sim.engines.runner import (
    ENTRY_GRAPH,
    RosRun,
    RunError,
    RunInterrupted,
    SignalGuard,
    format_progress,
    prepare_run,
)
from acrv_sim.errors import UsageError, print_error
from acrv_sim.files import write_text_atomically
from acrv_sim.terminal import ProgressLine

if TYPE_CHECKING:
    from acrv_sim.campaigns.dispersions import CaseDraw
    from acrv_sim.config.run_config import RunConfig


def _inprocess_progress(
    line: ProgressLine, step: int, outputs: dict[str, Any], started: float, plant_hz: float
) -> None:
    t = step / plant_hz
    wall = time.monotonic() - started
    line.update(
        format_progress(
            {
                "sim_time_s": t,
                "altitude_km": float(outputs["altitude_m"][0]) / 1000.0,
                "speed_km_s": float(outputs["speed_relative_m_s"][0]) / 1000.0,
                "load_factor_g": float(outputs["load_factor_g"][0]),
                "real_time_factor": round(t / wall, 1) if wall > 0 else None,
            }
        )
    )


def _number(option: str, value: Any, allowed: str) -> float:
    try:
        number = float(value)
    except (TypeError, ValueError):
        number = math.nan
    if not math.isfinite(number):
        raise UsageError(f"{option}: {value}: {allowed}")
    return number


def validate_run_args(args: Any) -> None:
    """--domain, --realtime, --input-timeout, --foxglove-port and --out, before anything is
    written."""
    from acrv_sim.engines.domain_lock import parse_domain

    if getattr(args, "foxglove", False):
        if getattr(args, "engine", "ros") != "ros":
            raise UsageError("--foxglove: --engine inprocess: needs --engine ros (the live topics)")
        port = args.foxglove_port
        if not 0 <= port <= 65535:
            raise UsageError(f"--foxglove-port: {port}: must be a TCP port 0..65535")

    domain = getattr(args, "domain", None)
    if domain is not None:
        try:
            args.domain = parse_domain(domain)
        except ValueError as error:
            raise UsageError(f"--domain: {domain}: {error}") from None
    realtime = _number("--realtime", args.realtime, "must be a finite number >= 0 (0 = unpaced)")
    if realtime < 0:
        raise UsageError(f"--realtime: {args.realtime}: must be a finite number >= 0 (0 = unpaced)")
    args.realtime = realtime
    allowed_timeout = "must be a finite number of seconds > 0"
    timeout = _number("--input-timeout", args.input_timeout, allowed_timeout)
    if timeout <= 0:
        raise UsageError(f"--input-timeout: {args.input_timeout}: {allowed_timeout}")
    args.input_timeout = timeout
    if getattr(args, "engine", "ros") == "ros":
        args.network_settings = validate_network_args(args)
        args.local_nodes = _local_nodes(args)
        join = args.join_timeout
        if join is None:
            join = 120.0 if args.local_nodes is None else 600.0
        join_timeout = _number("--join-timeout", join, allowed_timeout)
        if join_timeout <= 0:
            raise UsageError(f"--join-timeout: {args.join_timeout}: {allowed_timeout}")
        args.join_timeout = join_timeout
    elif getattr(args, "only", None) is not None:
        raise UsageError(
            f"--only: {args.only}: needs --engine ros (the in-process engine has no nodes)"
        )
    elif getattr(args, "external", None) is not None:
        raise UsageError(
            f"--external: {args.external}: needs --engine ros (the in-process engine has no nodes)"
        )
    out = getattr(args, "out", None)
    if out is not None:
        out = Path(out)
        allowed_out = "must be a new or empty directory in a writable place"
        if out.exists() and not out.is_dir():
            raise UsageError(f"--out: {out}: is an existing file; {allowed_out}")
        if out.is_dir() and any(out.iterdir()):
            raise UsageError(f"--out: {out}: exists and is not empty; {allowed_out}")
        existing = out
        while not existing.exists() and existing != existing.parent:
            existing = existing.parent
        if not existing.is_dir() or not os.access(existing, os.W_OK | os.X_OK):
            raise UsageError(f"--out: {out}: {existing} is not writable; {allowed_out}")
        args.out = out


def _local_nodes(args: Any) -> tuple[str, ...] | None:
    """--only / --external: the parts this runner starts (it must hold the plant and the
    recorder, which own the run directory); None: all of them."""
    external = getattr(args, "external", None)
    if external is not None:
        return _external_local_nodes(args, str(external))
    text = getattr(args, "only", None)
    if text is None:
        return None
    names = tuple(dict.fromkeys(n.strip() for n in str(text).split(",") if n.strip()))
    allowed = ", ".join(ENTRY_GRAPH.nodes)
    for name in names:
        if name not in ENTRY_GRAPH.nodes:
            raise UsageError(f"--only: {name}: not a part of the run; expected some of {allowed}")
    for needed in (ENTRY_GRAPH.driver, ENTRY_GRAPH.recorder):
        if needed not in names:
            msg = (
                f"--only: {text}: must include {needed} (the plant and the recorder run where "
                "the run directory is; the flight-software nodes join from elsewhere)"
            )
            raise UsageError(msg)
    if not args.network:
        raise UsageError(f"--only: {text}: needs --network (the other nodes join over it)")
    return names


def _external_local_nodes(args: Any, text: str) -> tuple[str, ...]:
    """--external NODE,...: every part but these flight-software nodes, which the user starts
    (any executable, any language) on this machine, or with --network on another."""
    if getattr(args, "only", None) is not None:
        raise UsageError(f"--external: {text}: give --only or --external, not both")
    names = tuple(dict.fromkeys(n.strip() for n in text.split(",") if n.strip()))
    own = (ENTRY_GRAPH.driver, ENTRY_GRAPH.recorder)
    allowed = ", ".join(n for n in ENTRY_GRAPH.nodes if n not in own)
    if not names:
        raise UsageError(f"--external: {text!r}: expected some of {allowed}")
    for name in names:
        if name not in ENTRY_GRAPH.nodes or name in own:
            raise UsageError(
                f"--external: {name}: not a flight-software node; expected some of {allowed}"
            )
    return tuple(n for n in ENTRY_GRAPH.nodes if n not in names)


def run_command(args: Any) -> int:
    """`./acrv run`: the exit status (0 complete, 1 failed, 2 bad config or arguments,
    130 SIGINT / 143 SIGTERM / 129 SIGHUP)."""
    guard = SignalGuard().install()
    try:
        return _run_command(args, guard)
    except RunInterrupted as stopped:  # before or after the flight: nothing to stop
        print(f"acrv run: interrupted ({stopped})", file=sys.stderr)
        return exit_status_for(stopped.signum)
    finally:
        guard.restore()


def _run_command(args: Any, guard: SignalGuard) -> int:
    from acrv_sim.config.run_config import ConfigError, load_run_config

    case = None
    try:
        validate_run_args(args)
    except UsageError as error:
        print_error(str(error))
        return 2
    try:
        if getattr(args, "case", None):
            from acrv_sim.campaigns.campaign import CampaignError, case_inputs

            if args.config is not None or args.set or args.seed is not None:
                msg = "--case flies the campaign's own configuration; drop --config/--set/--seed"
                raise RunError(msg)
            try:
                config, case = case_inputs(args.case)
            except CampaignError as error:
                raise RunError(str(error)) from error
        else:
            config = load_run_config(args.config, args.set, args.seed)
    except (ConfigError, RunError) as error:
        print_error(str(error))
        return 2
    if args.engine == "inprocess":
        return _fly(args, guard, config, case, None)
    with domain_held(args.domain) as domain_lock:  # a domain held by another run: exit 2
        if getattr(args, "local_nodes", None) is not None:
            domain_lock.invite([n for n in ENTRY_GRAPH.nodes if n not in args.local_nodes])
        return _fly(args, guard, config, case, domain_lock)


@dataclass
class _Flown:
    """What a run's flight left: the record (None if no state), why it failed, if it did."""

    record: Any = None
    failure: str | None = None
    interrupted: bool = False
    signum: int | None = None
    wall_time_s: float = 0.0
    #: what the runner's repair of the bag said (shown with the summary)
    bag_repair: str | None = None


def _fly(
    args: Any, guard: SignalGuard, config: RunConfig, case: CaseDraw | None, domain_lock: Any
) -> int:
    try:
        params_file = prepare_run(
            args.out,
            config,
            input_timeout_s=args.input_timeout,
            startup_timeout_s=getattr(args, "join_timeout", None),
            realtime=args.realtime,
            case=case,
        )
    except (RunError, OSError) as error:
        print_error(str(error))
        return 2
    run_dir = params_file.parent
    print(f"acrv run: {args.engine} engine, output in {run_dir}", file=sys.stderr, flush=True)
    if args.engine == "inprocess":
        flown = _fly_inprocess(args, guard, config, case)
    else:
        flown = _fly_ros(args, guard, run_dir, params_file, domain_lock)
    try:
        summary = _write_summary(run_dir, flown, config, args.engine)
    except OSError as error:  # a full disk: one line on what is kept, nothing half-written
        print_error(_incomplete_run(run_dir, flown, error))
        return 1
    if flown.bag_repair:
        print(f"acrv run: {flown.bag_repair}", file=sys.stderr)
    return _exit_status(flown, summary, guard, run_dir)


def _incomplete_run(run_dir: Path, flown: _Flown, error: OSError) -> str:
    """The one line of a run whose files could not be written (`error`, e.g. ENOSPC)."""
    from acrv_sim.recording.bag_repair import is_complete

    reason = (error.strerror or str(error)).lower()
    kept = "no summary.json"
    bag = run_dir / "bag"
    if bag.is_dir() and not is_complete(bag):
        kept += f"; the bag lacks its index (free space, then ./acrv bag repair {run_dir})"
    what = f"the run failed ({flown.failure}); " if flown.failure else ""
    return f"--out: {run_dir}: {reason}: {what}{kept}"


def _fly_inprocess(
    args: Any, guard: SignalGuard, config: RunConfig, case: CaseDraw | None
) -> _Flown:

    from acrv_sim.engines.inprocess import InProcessFlight

    flown = _Flown()
    started = time.monotonic()
    try:
        flight = (
            InProcessFlight(config) if case is None else InProcessFlight.of_cases(config, [case])
        )
        plant_hz = flight.rates.plant_hz
        line = ProgressLine(enabled=not args.quiet)
        try:
            result = flight.fly(
                None
                if args.quiet
                else lambda k, o: _inprocess_progress(line, k, o, started, plant_hz)
            )
        finally:
            line.close()
        flown.record = result.records[0]
    except (RunInterrupted, KeyboardInterrupt) as error:
        flown.signum = getattr(error, "signum", signal.SIGINT)
        flown.interrupted = True
        flown.failure = f"interrupted ({signal.Signals(flown.signum).name})"
    guard.disarm()
    flown.wall_time_s = time.monotonic() - started
    return flown


def _fly_ros(
    args: Any, guard: SignalGuard, run_dir: Path, params_file: Path, domain_lock: Any
) -> _Flown:
    from acrv_sim.recording.flight_log import flight_record, load_flight_log

    domain = domain_lock.domain_id
    settings: NetworkSettings = args.network_settings
    if args.network and settings.needs_profile:
        where = f"(network: {settings.describe()}; {run_dir / 'fastdds_network.xml'})"
    elif args.network:
        where = "(network: discovery on the subnet)"
    else:
        where = (
            f"(loopback only: {run_dir / 'fastdds_loopback.xml'}; a ros2 CLI on this "
            "machine sees it with ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST)"
        )
    print(f"acrv run: ROS_DOMAIN_ID={domain} {where}", file=sys.stderr, flush=True)
    if args.local_nodes is not None:
        _print_join_commands(args, run_dir, domain, settings)
    ros_run = RosRun(
        run_dir,
        params_file,
        domain_id=domain,
        network=args.network,
        show_progress=not args.quiet,
        inherit_fds=(domain_lock.fd,),
        guard=guard,
        foxglove_port=args.foxglove_port if args.foxglove else None,
        local_nodes=args.local_nodes,
        network_settings=settings,
    )
    outcome = ros_run.fly()
    flown = _Flown(
        failure=outcome.failure,
        interrupted=outcome.interrupted,
        signum=outcome.signal if outcome.interrupted else None,
        wall_time_s=outcome.wall_time_s,
    )
    flown.bag_repair = outcome.bag_repair
    try:
        log = load_flight_log(run_dir)
        if log[next(iter(log.topics))]:
            flown.record = flight_record(log)
    except Exception as error:  # an unreadable bag must not cost the summary line
        flown.failure = flown.failure or f"bag unreadable: {type(error).__name__}: {error}"
    if flown.record is not None:
        try:
            from acrv_sim.recording.viz import write_viz_mcap

            write_viz_mcap(run_dir)
        except Exception as error:  # the pictures are extra: never a reason to fail the run
            print(f"acrv run: warning: viz.mcap not written ({error})", file=sys.stderr)
    return flown


def _print_join_commands(args: Any, run_dir: Path, domain: int, settings: NetworkSettings) -> None:
    """The command that starts each node this runner leaves to another computer (copy
    DIR/params.yaml there; add --interface ADDR to pin that computer's interface)."""
    import shlex
    import socket

    remote = [n for n in ENTRY_GRAPH.nodes if n not in args.local_nodes]
    params = run_dir.resolve() / "params.yaml"
    if not args.network:
        _print_external_instructions(args, remote, run_dir, domain, params)
        return
    # the target asks this host by the address it listens on (--interface), else by name; with
    # multicast discovery on both sides (no --peers here) it needs no peer
    here = settings.interface or (socket.gethostname() if settings.peers else None)
    print(
        f"acrv run: waiting up to {args.join_timeout:.0f} s for {', '.join(remote)} to join on "
        f"ROS_DOMAIN_ID={domain}; start each on its computer (with a copy of {params}):",
        file=sys.stderr,
    )
    for name in remote:
        words = ["./acrv", "node", name, "--params", str(params), "--domain", str(domain)]
        words += ["--network", *(["--peers", here] if here else [])]
        print("  " + shlex.join(words), file=sys.stderr)
    sys.stderr.flush()


def _print_external_instructions(
    args: Any, remote: list[str], run_dir: Path, domain: int, params: Path
) -> None:
    """--external on this machine: what each awaited node needs (the run's domain, its loopback
    DDS profile and parameter file, its node name) and the product's own node as an example."""
    import shlex

    from acrv_sim.engines.dds import dds_environment

    env = dds_environment(domain, False, run_dir, base={})
    variables = " ".join(f"{key}={shlex.quote(value)}" for key, value in sorted(env.items()))
    print(
        f"acrv run: waiting up to {args.join_timeout:.0f} s for {', '.join(remote)} to join on "
        f"ROS_DOMAIN_ID={domain} (loopback only); start each with this environment and arguments "
        "(docs/node_contract.md says what it must do):",
        file=sys.stderr,
    )
    print(f"  environment: {variables}", file=sys.stderr)
    for name in remote:
        ros_args = ["--ros-args", "-r", f"__node:={name}", "-r", "__ns:=/acrv"]
        ros_args += ["--params-file", str(params)]
        print(f"  {name}: YOUR_EXECUTABLE {shlex.join(ros_args)}", file=sys.stderr)
        own = ["./acrv", "node", name, "--run-dir", str(run_dir.resolve()), "--domain", str(domain)]
        print(f"    (the product's own: {shlex.join(own)})", file=sys.stderr)
    sys.stderr.flush()


def _write_summary(run_dir: Path, flown: _Flown, config: RunConfig, engine: str) -> dict[str, Any]:
    """DIR/summary.json (and the table on stdout) of what was flown, a partial one on failure."""
    from acrv_sim.analysis.summary import format_summary, summarise

    summary: dict[str, Any] = {}
    if flown.record is not None and len(flown.record.time_s):
        summary = summarise(flown.record, config, wall_time_s=flown.wall_time_s, engine=engine)
    elif flown.failure:
        summary = {"engine": engine, "seed": config.seed, "config_hash": config.hash()}
    if flown.failure:
        summary["completed"] = False
        summary["end_condition"] = "interrupted" if flown.interrupted else "failed"
        summary["failure"] = flown.failure
    if summary:
        write_text_atomically(run_dir / "summary.json", json.dumps(summary, indent=2) + "\n")
        if "sim_time_s" in summary:
            print(format_summary(summary))
    return summary


def _exit_status(flown: _Flown, summary: dict[str, Any], guard: SignalGuard, run_dir: Path) -> int:
    if flown.interrupted:
        name = signal.Signals(flown.signum or signal.SIGINT).name
        print(
            f"acrv run: interrupted ({name}); partial summary and bag kept in {run_dir}",
            file=sys.stderr,
        )
        return exit_status_for(flown.signum or signal.SIGINT)
    if flown.failure:
        print(f"acrv run: failed: {flown.failure}", file=sys.stderr)
        return 1
    if not summary:
        print("acrv run: failed: no plant state was recorded", file=sys.stderr)
        return 1
    if guard.signum is not None:  # a signal after the flight: the run is complete, say so
        return exit_status_for(guard.signum)
    return 0


def register(subparsers: Any, handlers: dict[str, Any]) -> None:
    parser = subparsers.add_parser(
        "run",
        help="fly the nominal entry (six ROS 2 nodes + recorder), record a bag, print the summary",
        description="Fly an entry with the six ACRV nodes in lockstep and record it.",
    )
    parser.add_argument(
        "--config", type=Path, help="run configuration YAML (scenario + flight_software)"
    )
    parser.add_argument(
        "--set",
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help="override one setting (repeatable)",
    )
    parser.add_argument("--out", type=Path, help="run directory (default runs/<UTC time>/)")
    parser.add_argument("--seed", type=int, help="random seed (navigation errors; dispersions)")
    parser.add_argument(
        "--realtime",
        default=0.0,
        metavar="FACTOR",
        help=(
            "pace sim time against the wall clock, a finite number >= 0 (1.0 = real time; "
            "0 = as fast as possible)"
        ),
    )
    parser.add_argument("--engine", choices=("ros", "inprocess"), default="ros")
    parser.add_argument(
        "--domain",
        metavar="ID",
        help=(
            "ROS_DOMAIN_ID, an integer 0..101 (the ROS 2 limit with the default port mapping); "
            "locked for the whole run, refused if another run holds it (default: a free one "
            "of 10..99)"
        ),
    )
    add_network_arguments(parser)
    parser.add_argument(
        "--only",
        metavar="NODE,...",
        help=(
            "with --network: start only these parts (they must include plant and recorder) and "
            "wait for the others to join from anywhere on the domain (`./acrv node NAME`; the "
            "runner prints each command): processor-in-the-loop"
        ),
    )
    parser.add_argument(
        "--external",
        metavar="NODE,...",
        help=(
            "start every part but these flight-software nodes and wait (--join-timeout) for "
            "them to be started by hand: your own node in their place, any executable (the "
            "runner prints the environment, node name and parameter file each needs; with "
            "--network they may join from another computer)"
        ),
    )
    parser.add_argument(
        "--join-timeout",
        default=None,
        metavar="S",
        help=(
            "seconds (finite, > 0) the plant waits for every node before step 0 (default 120; "
            "600 with --only or --external)"
        ),
    )
    parser.add_argument(
        "--input-timeout",
        default=10.0,
        metavar="S",
        help="seconds (finite, > 0) a node waits for an input before the run fails",
    )
    parser.add_argument("--quiet", action="store_true", help="no progress lines")
    parser.add_argument(
        "--foxglove",
        action="store_true",
        help=(
            "serve the run live to Foxglove (WebSocket, ws://127.0.0.1:PORT; --engine ros): every "
            "topic with its ros2msg schema, off the lockstep (a slow viewer drops samples)"
        ),
    )
    parser.add_argument(
        "--foxglove-port", type=int, default=8765, metavar="PORT", help="its port (default 8765)"
    )
    parser.add_argument(
        "--case",
        metavar="DIR:INDEX",
        help="re-fly case INDEX of the Monte Carlo campaign in DIR (its config and dispersions)",
    )
    handlers["run"] = run_command


def run_arguments(
    out: Path,
    *,
    config: Path | None = None,
    overrides: Sequence[str] = (),
    seed: int | None = None,
    quiet: bool = True,
) -> argparse.Namespace:
    """The arguments of `./acrv run --out OUT [--config FILE] [--set KEY=VALUE ...] [--seed N]
    [--quiet]`: every other option at its default (the ROS engine)."""
    args = registered(register).parse_args([])  # the options' defaults
    args.out, args.config, args.set = out, config, list(overrides)
    args.seed, args.quiet = seed, quiet
    return args


def fly_run(
    out: Path,
    *,
    config: Path | None = None,
    overrides: Sequence[str] = (),
    seed: int | None = None,
    quiet: bool = True,
) -> int:
    """`./acrv run` with `run_arguments`, in the commands' shell: its exit status (the notebook
    API's `fly(engine="ros")`)."""
    args = run_arguments(out, config=config, overrides=overrides, seed=seed, quiet=quiet)
    return shell_run(run_command, args)
