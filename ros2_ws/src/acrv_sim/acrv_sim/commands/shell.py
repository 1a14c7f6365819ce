"""The shell every ./acrv command runs in, in one place: the exit statuses, the one-line error of
anything the user can fix (`acrv: error: <key/file>: <value>: <what is allowed>`, exit 2), the
domain lock a ROS 2 command holds while it runs, and the last line of an unexpected error."""

from __future__ import annotations

import argparse
import contextlib
import errno
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import TYPE_CHECKING, Any

from acrv_sim.errors import UsageError, print_error

if TYPE_CHECKING:
    from acrv_sim.engines.domain_lock import DomainLock

#: a command: its parsed arguments -> its exit status
Command = Callable[[argparse.Namespace], int]

#: the exit statuses of every command
EXIT_OK = 0
#: a run that failed, a regression replay that diverged, a file system that gave out
EXIT_FAILED = 1
#: bad configuration or arguments (one line, nothing written)
EXIT_USAGE = 2
#: stopped by Ctrl-C (128 + SIGINT)
EXIT_INTERRUPTED = 130

#: errno of a file the user pointed at that cannot be written -> (what is allowed, exit status):
#: 2 for a place no one can write to (a user error), 1 for a file system that gave out
FILE_SYSTEM_ERRORS = {
    errno.EROFS: ("expected a writable location", EXIT_USAGE),
    errno.EACCES: ("expected a location this user may write", EXIT_USAGE),
    errno.EPERM: ("expected a location this user may write", EXIT_USAGE),
    errno.EISDIR: ("expected a file name, not a directory", EXIT_USAGE),
    errno.ENOTDIR: ("expected a directory path (a part of it is a file)", EXIT_USAGE),
    errno.ENOSPC: ("the disk is full; free space and run again", EXIT_FAILED),
    errno.EDQUOT: ("the disk quota is used up; free space and run again", EXIT_FAILED),
    errno.EFBIG: ("the file is larger than this system allows", EXIT_FAILED),
}


def exit_status_for(signum: int) -> int:
    """The exit status of a command stopped by signal `signum`: 128 + N (130 SIGINT, 143 SIGTERM,
    129 SIGHUP)."""
    return 128 + int(signum)


@contextlib.contextmanager
def domain_held(domain: int | None, what: str = "") -> Iterator[DomainLock]:
    """Hold the lock of ROS_DOMAIN_ID `domain` (None: a free one of 10..99) while the block runs;
    a domain held by another run is a UsageError (`what` prefixes its line)."""
    from acrv_sim.engines.domain_lock import DomainBusyError, acquire_domain

    try:
        lock = acquire_domain(domain)
    except DomainBusyError as error:
        raise UsageError(f"{what}{error}") from None
    try:
        yield lock
    finally:
        lock.release()


def run(command: Command, args: argparse.Namespace) -> int:
    """Run `command`; what escapes it becomes its exit status: a UsageError one line and 2,
    Ctrl-C 130, a file that cannot be written one line (2 or 1, FILE_SYSTEM_ERRORS), any other
    exception one `internal error` line and 1 (`--debug` shows the traceback instead)."""
    debug = getattr(args, "debug", False)
    try:
        return command(args)
    except KeyboardInterrupt:
        return EXIT_INTERRUPTED
    except UsageError as error:
        print_error(str(error))
        return EXIT_USAGE
    except OSError as error:
        if error.errno not in FILE_SYSTEM_ERRORS or debug:
            raise
        key, code = FILE_SYSTEM_ERRORS[error.errno]
        where = str(error.filename) if error.filename is not None else "?"
        out = getattr(args, "out", None)
        if out is not None and Path(where).is_relative_to(Path(out)):
            where = f"--out: {where}"
        print_error(f"{where}: {(error.strerror or str(error)).lower()}: {key}")
        return code
    except Exception as error:  # a bug, not a user error (those are one line and exit 2)
        if debug:
            raise
        print_error(f"internal error: {type(error).__name__}: {error} (--debug shows where)")
        return EXIT_FAILED


def registered(register: Callable[[Any, dict[str, Command]], None]) -> Any:
    """The parser one command's `register` builds, alone (its defaults are the command's)."""
    from acrv_sim.errors import OneLineArgumentParser

    handlers: dict[str, Command] = {}
    sub = OneLineArgumentParser(prog="./acrv").add_subparsers()
    register(sub, handlers)
    return next(iter(sub.choices.values()))
