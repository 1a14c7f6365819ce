"""`./acrv report DIR`: the paper's figures and the summary of a run, from its bag
(acrv_sim.recording.report)."""

from __future__ import annotations

from pathlib import Path
from typing import Any

from acrv_sim.commands.shell import EXIT_OK, EXIT_USAGE
from acrv_sim.errors import UsageError, print_error
from acrv_sim.files import check_writable
from acrv_sim.recording.flight_log import BagReadError
from acrv_sim.recording.report import ReportError, report_figures, write_report


def report_command(args: Any) -> int:
    """`./acrv report DIR`: exit 0 written, 2 no bag / unreadable or foreign bag / missing topic."""
    from acrv_sim.config.run_config import ConfigError

    try:
        if args.out is not None:
            check_writable(args.out)
        report_dir = write_report(args.path, args.out)
    except (FileNotFoundError, ReportError, BagReadError, ConfigError, UsageError) as error:
        print_error(str(error))
        return EXIT_USAGE
    print(f"acrv report: wrote {report_dir / 'report.md'} and {report_figures(report_dir)} figures")
    return EXIT_OK


def register(subparsers: Any, handlers: dict[str, Any]) -> None:
    """Add `report` to the ./acrv command line."""
    parser = subparsers.add_parser(
        "report",
        help="figures of the paper's results (Figs. 2-11) and the summary, from a run's bag",
        description="Write DIR/report/: PNG figures and report.md, from the bag of a run.",
    )
    parser.add_argument("path", type=Path, metavar="DIR", help="run directory (or its bag)")
    parser.add_argument("--out", type=Path, help="report directory (default DIR/report)")
    handlers["report"] = report_command
