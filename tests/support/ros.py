"""Helpers for tests that use real ROS 2 processes (Fast DDS on localhost)."""

from __future__ import annotations

import os
import subprocess
import sys
import threading
import time
from pathlib import Path

REPO_ROOT = Path(__file__).resolve().parents[2]
_domain_counter = [0]


def fresh_domain_id() -> int:
    """A ROS_DOMAIN_ID not used by another test of this pytest process (or a parallel one)."""
    _domain_counter[0] += 1
    return 1 + (os.getpid() * 7 + _domain_counter[0]) % 100


def ros_env(domain_id: int) -> dict[str, str]:
    env = dict(os.environ)
    env["ROS_DOMAIN_ID"] = str(domain_id)
    env["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
    env["PYTHONUNBUFFERED"] = "1"
    return env


def start_python(
    script: Path, args: list[str], domain_id: int, **kwargs: object
) -> subprocess.Popen[str]:
    """Start `python script args...` as another OS process on the given domain."""
    return subprocess.Popen(
        [sys.executable, str(script), *args],
        env=ros_env(domain_id),
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        **kwargs,  # type: ignore[arg-type]
    )


class Lines:
    """The stderr lines of a process, collected by a thread as they come."""

    def __init__(self, process: subprocess.Popen[str]) -> None:
        self.lines: list[str] = []
        assert process.stderr is not None
        self._thread = threading.Thread(target=self._read, args=(process.stderr,), daemon=True)
        self._thread.start()

    def _read(self, stream: object) -> None:
        for line in stream:  # type: ignore[attr-defined]
            self.lines.append(line.rstrip("\n"))

    def wait_for(self, predicate: object, timeout_s: float) -> list[str]:
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            found = [ln for ln in list(self.lines) if predicate(ln)]  # type: ignore[operator]
            if found:
                return found
            time.sleep(0.1)
        raise AssertionError("not printed within the time: " + "\n".join(self.lines[-20:]))

    def text(self) -> str:
        self._thread.join(timeout=10)
        return "\n".join(self.lines)
