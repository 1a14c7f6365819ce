"""./acrv's top-level parser: it collects the commands' parsers (acrv_sim.commands) and runs the
one chosen in the commands' shell (run inside the set-up environment by the ./acrv bootstrap)."""

from __future__ import annotations

import argparse
import sys

from acrv_sim.commands import (
    bag_repair,
    design_trajectory,
    export,
    montecarlo,
    node,
    params,
    replay,
    report,
)
from acrv_sim.commands import run as run_
from acrv_sim.commands.shell import EXIT_USAGE, Command, run

#: the commands in the order ./acrv --help lists them
REGISTERS = (
    run_.register,
    params.register,
    node.register,
    design_trajectory.register,
    replay.register,
    report.register,
    montecarlo.register,
    bag_repair.register,
    export.register,
)


def build_parser() -> tuple[argparse.ArgumentParser, dict[str, Command]]:
    from acrv_sim.errors import OneLineArgumentParser

    parser = OneLineArgumentParser(prog="./acrv", description="ACRV re-entry GNC on ROS 2")
    parser.add_argument(
        "--debug", action="store_true", help="show the traceback of an unexpected error"
    )
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    handlers: dict[str, Command] = {}
    for register in REGISTERS:
        register(sub, handlers)
    return parser, handlers


def main(argv: list[str] | None = None) -> int:
    parser, handlers = build_parser()
    args = parser.parse_args(argv)
    if args.command is None:
        parser.print_help()
        return EXIT_USAGE
    return run(handlers[args.command], args)


if __name__ == "__main__":
    sys.exit(main())
