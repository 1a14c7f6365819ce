"""Product commands behind ./acrv (run inside the set-up environment by the ./acrv bootstrap)."""

from __future__ import annotations

import argparse
import sys
from collections.abc import Callable
from typing import Any

Command = Callable[[argparse.Namespace], int]


def build_parser() -> tuple[argparse.ArgumentParser, dict[str, Command]]:
    parser = argparse.ArgumentParser(prog="./acrv", description="ACRV re-entry GNC on ROS 2")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    handlers: dict[str, Command] = {}
    for register in _REGISTRARS:
        register(sub, handlers)
    return parser, handlers


def _registrars() -> list[Callable[[Any, dict[str, Command]], None]]:
    from acrv_sim import bag_repair, montecarlo, replay, report, runner, trajectory_design

    return [
        runner.register,
        runner.register_params,
        trajectory_design.register,
        replay.register,
        report.register,
        montecarlo.register,
        bag_repair.register,
    ]


_REGISTRARS = _registrars()


def main(argv: list[str] | None = None) -> int:
    parser, handlers = build_parser()
    args = parser.parse_args(argv)
    if args.command is None:
        parser.print_help()
        return 2
    return handlers[args.command](args)


if __name__ == "__main__":
    sys.exit(main())
