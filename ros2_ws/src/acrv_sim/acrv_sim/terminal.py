"""The progress line of ./acrv's long commands (run, replay, montecarlo), written to stderr.

On a terminal it is one line, redrawn in place (carriage return, erase to the end of the line)
at most every `REDRAW_S`; ended with a newline when the command finishes. When stderr is not a
terminal (a pipe, a CI log) it is a plain line every `ACRV_PROGRESS_PERIOD_S` seconds of wall
time (default 10 s), so a log shows where a long run was without one line per simulated second.
"""

from __future__ import annotations

import math
import os
import sys
import time
from typing import TextIO

REDRAW_S = 0.2
DEFAULT_PERIOD_S = 10.0
PERIOD_VARIABLE = "ACRV_PROGRESS_PERIOD_S"


def log_period_s() -> float:
    """Seconds between progress lines when stderr is not a terminal ($ACRV_PROGRESS_PERIOD_S)."""
    text = os.environ.get(PERIOD_VARIABLE, "")
    try:
        value = float(text)
    except ValueError:
        return DEFAULT_PERIOD_S
    return value if math.isfinite(value) and value >= 0.0 else DEFAULT_PERIOD_S


class ProgressLine:
    """One updating progress line (see the module docstring); `update` as often as convenient."""

    def __init__(
        self, enabled: bool = True, stream: TextIO | None = None, tty: bool | None = None
    ) -> None:
        self.stream = stream if stream is not None else sys.stderr
        self.enabled = enabled
        self.tty = self.stream.isatty() if tty is None else tty
        self.period_s = REDRAW_S if self.tty else log_period_s()
        self._last: float | None = None
        self._pending: str | None = None  # a terminal line not yet ended with a newline

    def update(self, text: str, force: bool = False) -> None:
        """Show `text` if the last line is older than the period (or `force`)."""
        if not self.enabled:
            return
        now = time.monotonic()
        if not force and self._last is not None and now - self._last < self.period_s:
            return
        self._last = now
        if self.tty:
            self._write("\r" + text + "\x1b[K")
            self._pending = text
        else:
            self._write(text + "\n")

    def close(self, text: str | None = None) -> None:
        """End the line (showing `text` last, if given), so what follows starts on its own."""
        if not self.enabled:
            return
        if text is not None:
            self.update(text, force=True)
        if self.tty and self._pending is not None:
            self._write("\n")
        self._pending = None

    def _write(self, text: str) -> None:
        """Write and flush; a terminal that is gone (hung up: EIO; a closed pipe: EPIPE) ends the
        progress line instead of the caller: there is no one left to show it to, and the run's
        shutdown and files must not depend on it."""
        try:
            self.stream.write(text)
            self.stream.flush()
        except OSError:
            self.enabled = False
