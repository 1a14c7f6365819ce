"""`./acrv export DIR`: each topic of a run's bag as a parquet or csv table
(acrv_sim.recording.tables, as the notebook API)."""

from __future__ import annotations

from pathlib import Path
from typing import Any

from acrv_sim.commands.shell import EXIT_OK, EXIT_USAGE


def export_command(args: Any) -> int:
    """`./acrv export DIR --format parquet|csv [--out DIR2]`: 0 written, 2 bad input."""
    from acrv_sim.errors import print_error
    from acrv_sim.files import check_writable
    from acrv_sim.recording.flight_log import BagReadError
    from acrv_sim.recording.tables import export_run

    try:
        if args.out is not None:
            check_writable(args.out)
        written = export_run(args.directory, args.format, args.out)
    except (FileNotFoundError, BagReadError, ValueError) as error:
        print_error(str(error))
        return EXIT_USAGE
    for path in written:
        print(path)
    return EXIT_OK


def register(subparsers: Any, handlers: dict[str, Any]) -> None:
    parser = subparsers.add_parser(
        "export",
        help="write each topic of a run's bag as a parquet or csv table (pandas, PlotJuggler)",
        description=(
            "One file per step-chain topic of a ./acrv run directory: columns are the message "
            "fields in SI units (vectors split into _x/_y/_z), indexed by sim time (time_s)."
        ),
    )
    parser.add_argument("directory", type=Path, help="a run directory (or its bag)")
    parser.add_argument("--format", choices=("parquet", "csv"), default="parquet")
    parser.add_argument("--out", type=Path, help="output directory (default DIR/export)")
    handlers["export"] = export_command
