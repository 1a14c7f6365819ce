"""`./acrv bag repair DIR`: rebuild a bag whose recorder was killed (acrv_sim.recording.bag_repair)."""

from __future__ import annotations

import sys
from pathlib import Path
from typing import Any

from acrv_sim.commands.shell import EXIT_FAILED, EXIT_OK, EXIT_USAGE
from acrv_sim.errors import print_error
from acrv_sim.recording.bag_repair import BagRepairError, describe, repair_bag


def repair_command(args: Any) -> int:
    """`./acrv bag repair DIR`: 0 repaired, 2 no bag to repair at DIR, 1 writing the repaired
    bag failed (a full disk, a read-only file system; the bag is left as it was)."""
    try:
        result = repair_bag(Path(args.dir))
    except BagRepairError as error:
        print_error(f"bag repair: {error}")
        return EXIT_USAGE
    except OSError as error:
        where = error.filename or args.dir
        reason = (error.strerror or str(error)).lower()
        print_error(f"bag repair: {where}: {reason}: the bag is left as it was")
        return EXIT_FAILED
    print(describe(result), file=sys.stderr)
    for topic, count in sorted(result.counts.items()):
        print(f"{topic:40s} {count}")
    return EXIT_OK


def register(subparsers: Any, handlers: dict[str, Any]) -> None:
    parser = subparsers.add_parser(
        "bag",
        help="bag tools: `bag repair DIR` rebuilds a bag whose recorder was killed",
        description="Tools for a run's rosbag2 bag.",
    )
    sub = parser.add_subparsers(dest="bag_command", metavar="SUBCOMMAND", required=True)
    repair = sub.add_parser(
        "repair",
        help="rebuild the MCAP summary/footer and metadata.yaml (like `ros2 bag reindex`)",
        description=(
            "Rebuild a bag whose writer died (SIGKILL, power cut): every message of the chunks "
            "that reached the file is kept, the MCAP summary/footer and metadata.yaml (rosbag2 "
            "v9: message counts, types, offered QoS) are written anew, the old files are "
            "replaced atomically."
        ),
    )
    repair.add_argument("dir", metavar="DIR", help="a run directory or its bag/ directory")
    handlers["bag"] = repair_command
