"""`./acrv replay`: publish a recorded run onto ROS 2 in this process (the player is
acrv_sim.recording.replay), or with --fsw regression-replay the flight software against it
(acrv_sim.commands.fsw_replay)."""

from __future__ import annotations

import contextlib
import os
import signal
import subprocess
import sys
import threading
from pathlib import Path
from typing import Any

from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor

from acrv_sim.commands.shell import EXIT_INTERRUPTED, EXIT_OK, EXIT_USAGE, domain_held
from acrv_sim.errors import print_error
from acrv_sim.recording.flight_log import BagReadError
from acrv_sim.recording.replay import BagPlayer, PlayerNode, ReplayError, ReplayOptions
from acrv_sim.terminal import ProgressLine


def replay_environment(domain_id: int, network: bool) -> dict[str, str]:
    """The environment that places this process on the replay's DDS domain (acrv_sim.engines.dds:
    loopback only unless `network`; the profile lives in the user's lock directory)."""
    from acrv_sim.engines.dds import dds_environment
    from acrv_sim.engines.domain_lock import lock_dir

    return dds_environment(domain_id, network, lock_dir())


def _spin_quietly(executor: SingleThreadedExecutor) -> None:
    """Spin until the executor or its context is shut down (the end of the replay)."""
    with contextlib.suppress(ExternalShutdownException, RuntimeError):
        executor.spin()


def play_bag(
    bag_dir: Path,
    options: ReplayOptions,
    *,
    domain_id: int,
    network: bool,
    quiet: bool,
    foxglove_port: int | None = None,
) -> int:
    """Replay a bag in this process on `domain_id`; returns the exit status (0, 2, 130). With
    `foxglove_port`, a Foxglove bridge process serves the replayed topics (the player waits for
    its subscriptions before the first message)."""

    player = BagPlayer(bag_dir, options)
    with domain_held(domain_id):  # held until the replay ends; held by another run: exit 2
        return _play_on(player, bag_dir, options, domain_id, network, quiet, foxglove_port)


def _play_on(
    player: BagPlayer,
    bag_dir: Path,
    options: ReplayOptions,
    domain_id: int,
    network: bool,
    quiet: bool,
    foxglove_port: int | None,
) -> int:
    os.environ.update(replay_environment(domain_id, network))
    bridge = _start_bridge(foxglove_port, network) if foxglove_port is not None else None
    try:
        return _play(player, bag_dir, options, domain_id=domain_id, network=network, quiet=quiet)
    finally:
        if bridge is not None:
            bridge.send_signal(signal.SIGINT)
            try:
                bridge.wait(timeout=10.0)
            except subprocess.TimeoutExpired:
                bridge.kill()
                bridge.wait()


def _start_bridge(port: int, network: bool) -> subprocess.Popen[bytes]:
    """The Foxglove bridge node (acrv_sim.nodes.foxglove_bridge_node) on this process's domain."""
    from acrv_sim.engines.runner import foxglove_bridge_command

    return subprocess.Popen(
        foxglove_bridge_command(port, network), stdout=sys.stderr, start_new_session=True
    )


def _play(
    player: BagPlayer,
    bag_dir: Path,
    options: ReplayOptions,
    *,
    domain_id: int,
    network: bool,
    quiet: bool,
) -> int:
    import rclpy
    from rclpy.signals import SignalHandlerOptions

    def request_stop(signum: int, _frame: object) -> None:
        player.stop_requested = True

    previous = {s: signal.signal(s, request_stop) for s in (signal.SIGINT, signal.SIGTERM)}
    context = rclpy.Context()
    rclpy.init(context=context, domain_id=domain_id, signal_handler_options=SignalHandlerOptions.NO)
    node: PlayerNode | None = None
    executor: SingleThreadedExecutor | None = None
    spinner: threading.Thread | None = None
    try:
        node = PlayerNode(player.topics, player.classes, context)
        names = ", ".join(f"{t.name} ({t.msgtype})" for t in player.topics)
        print(
            f"acrv replay: {bag_dir} on ROS_DOMAIN_ID={domain_id} "
            f"({'network' if network else 'localhost only'}), rate "
            f"{'max' if options.rate == 0 else options.rate}, window "
            f"[{player.start_ns / 1e9:.2f}, {player.end_ns / 1e9:.2f}] s; topics: {names}",
            file=sys.stderr,
            flush=True,
        )
        # The node's services (parameters) are answered from a thread while this one publishes.
        executor = SingleThreadedExecutor(context=context)
        executor.add_node(node)
        spinner = threading.Thread(target=_spin_quietly, args=(executor,), daemon=True)
        spinner.start()
        line = ProgressLine(enabled=not quiet)
        try:
            stats = player.play(node, line.update)
        finally:
            line.close()
    finally:
        if executor is not None:
            executor.shutdown(timeout_sec=2.0)
        if spinner is not None:
            spinner.join(timeout=5.0)
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown(context=context)
        for sig, handler in previous.items():
            signal.signal(sig, handler)
    counts = ", ".join(f"{topic} {n}" for topic, n in stats.published.items())
    if stats.interrupted:
        print(f"acrv replay: interrupted; published {counts}", file=sys.stderr)
        return EXIT_INTERRUPTED
    print(f"acrv replay: done ({stats.passes} pass(es)); published {counts}", file=sys.stderr)
    return EXIT_OK


def replay_command(args: Any) -> int:
    """`./acrv replay`: publish a recorded run, or with --fsw regression-replay the flight
    software against it (acrv_sim.commands.fsw_replay)."""
    if args.fsw:
        from acrv_sim.commands.fsw_replay import fsw_replay_command

        if args.foxglove:
            print_error("--foxglove: with --fsw: serves a plain replay only (drop one of them)")
            return EXIT_USAGE
        return fsw_replay_command(args)
    from acrv_sim.recording.bag import find_bag_dir

    if args.set or args.out is not None:
        print_error("--set/--out: belong to --fsw (a regression replay)")
        return EXIT_USAGE
    domain = args.domain if args.domain is not None else int(os.environ.get("ROS_DOMAIN_ID", "0"))
    options = ReplayOptions(
        rate=args.rate,
        topics=args.topics,
        start_s=args.start,
        end_s=args.end,
        loop=args.loop,
        clock=not args.no_clock,
        wait_subscribers=max(args.wait_subscribers, 1 if args.foxglove else 0),
    )
    try:
        bag_dir = find_bag_dir(args.path)
        return play_bag(
            bag_dir,
            options,
            domain_id=domain,
            network=args.network,
            quiet=args.quiet,
            foxglove_port=args.foxglove_port if args.foxglove else None,
        )
    except (ReplayError, BagReadError, FileNotFoundError) as error:
        print_error(str(error))
        return EXIT_USAGE


def register(subparsers: Any, handlers: dict[str, Any]) -> None:
    """Add `replay` to the ./acrv command line."""
    parser = subparsers.add_parser(
        "replay",
        help="publish a recorded run back onto ROS 2 (or --fsw: regression-replay the flight software)",
        description=(
            "Publish every recorded topic of a run (or any rosbag2 MCAP bag of these types) with "
            "its recorded QoS and timing, /clock from the recorded sim time. With --fsw, feed the "
            "recorded truth to freshly started flight-software nodes and compare their outputs "
            "with the recorded ones, message by message."
        ),
    )
    parser.add_argument(
        "path", type=Path, metavar="DIR_OR_BAG", help="run directory or bag directory"
    )
    parser.add_argument(
        "--rate",
        type=float,
        default=1.0,
        help="speed factor (1 = recorded speed, 0 = as fast as possible)",
    )
    parser.add_argument("--topics", nargs="+", metavar="TOPIC", help="replay only these topics")
    parser.add_argument("--start", type=float, metavar="S", help="start of the sim-time window, s")
    parser.add_argument("--end", type=float, metavar="S", help="end of the sim-time window, s")
    parser.add_argument("--loop", action="store_true", help="start again at the end")
    parser.add_argument("--no-clock", action="store_true", help="do not publish /clock")
    parser.add_argument(
        "--wait-subscribers",
        type=int,
        default=0,
        metavar="N",
        help="before publishing, wait (60 s at most) until every topic has N subscribers",
    )
    parser.add_argument(
        "--domain",
        type=int,
        help="ROS_DOMAIN_ID (default: $ROS_DOMAIN_ID, else 0; --fsw: a fresh one)",
    )
    parser.add_argument(
        "--network", action="store_true", help="allow DDS discovery beyond localhost"
    )
    parser.add_argument("--quiet", action="store_true", help="no progress lines")
    parser.add_argument(
        "--foxglove",
        action="store_true",
        help="serve the replay live to Foxglove (WebSocket ws://127.0.0.1:PORT), as run --foxglove",
    )
    parser.add_argument(
        "--foxglove-port", type=int, default=8765, metavar="PORT", help="its port (default 8765)"
    )
    parser.add_argument(
        "--fsw",
        action="store_true",
        help="flight-software regression replay: recorded truth -> fresh FSW nodes -> compare",
    )
    parser.add_argument(
        "--set",
        action="append",
        default=[],
        metavar="flight_software.SECTION.PARAM=VALUE",
        help="--fsw: override one flight-software parameter (repeatable)",
    )
    parser.add_argument(
        "--out", type=Path, help="--fsw: output directory (default DIR/fsw_replay_<UTC time>)"
    )
    parser.add_argument(
        "--input-timeout",
        type=float,
        default=10.0,
        metavar="S",
        help="--fsw: seconds a node waits for an input before the replay fails",
    )
    handlers["replay"] = replay_command
