"""`./acrv design-trajectory`: the minimum-heat-load reference entry and its LQ gains
(acrv_sim.models.trajectory_design)."""

from __future__ import annotations

import argparse
from collections.abc import Callable
from pathlib import Path
from typing import Any

from acrv_gnc.guidance.reference import DEFAULT_REFERENCE_PATH
from acrv_sim.commands.shell import EXIT_OK
from acrv_sim.models.trajectory_design import DesignSettings, design_reference_trajectory


def register(
    subparsers: argparse._SubParsersAction, handlers: dict[str, Callable[[argparse.Namespace], int]]
) -> None:
    """Add ``design-trajectory`` to the ./acrv CLI."""
    p = subparsers.add_parser(
        "design-trajectory",
        help="design the minimum-heat-load reference entry and LQ gains (about a minute)",
    )
    p.add_argument(
        "--out",
        type=Path,
        default=DEFAULT_REFERENCE_PATH,
        help="output .npz (yaml and png next to it)",
    )
    p.add_argument(
        "--scenario",
        type=Path,
        default=None,
        help="take the entry state and target from this scenario YAML (default: the design settings)",
    )
    p.add_argument("--max-iterations", type=int, default=None, help="SLSQP iteration limit")
    p.add_argument(
        "--max-load-factor",
        type=float,
        default=None,
        help="load-factor design limit [g] (default 3.5, below the 4 g mission limit)",
    )

    handlers["design-trajectory"] = design_trajectory_command


def design_trajectory_command(args: argparse.Namespace) -> int:
    """`./acrv design-trajectory`: design with the settings (or the scenario's entry) and the
    options' limits, write OUT (.npz, .yaml, .png); 0 written."""
    overrides: dict[str, Any] = {}
    if args.max_iterations is not None:
        overrides["max_iterations"] = args.max_iterations
    if args.max_load_factor is not None:
        overrides["max_load_factor"] = args.max_load_factor
    if args.scenario is not None:
        settings = DesignSettings.from_scenario(args.scenario, **overrides)
    else:
        settings = DesignSettings(**overrides)
    design_reference_trajectory(settings, args.out)
    return EXIT_OK
