"""The one error line of every command: ``acrv: error: <key/file>: <value>: <what is allowed>``."""

from __future__ import annotations

import sys


def print_error(message: str) -> None:
    """Print a user error as one line on stderr (the message names the key or file first)."""
    print(f"acrv: error: {message}", file=sys.stderr, flush=True)


class UsageError(ValueError):
    """A command-line value that is not allowed: `acrv: error: --opt: value: what is allowed`."""
