"""Helpers for tests that use real ROS 2 processes (Fast DDS on localhost)."""

from __future__ import annotations

import fcntl
import os
import subprocess
import sys
import threading
import time
from pathlib import Path

REPO_ROOT = Path(__file__).resolve().parents[2]
#: The domains the tests pick for themselves: outside `./acrv run`'s automatic pick (10..99,
#: acrv_sim.engines.domain_lock.AUTO_DOMAINS), so a run that another test (or another xdist
#: worker) starts without --domain never lands on the domain of a test that starts its nodes
#: itself and holds no lock; 0, ROS's default, is left to everyone else.
TEST_DOMAINS = (*range(1, 10), 100, 101)
_domain_counter = [0]


def _worker_domains() -> tuple[int, ...]:
    """This pytest process's share of TEST_DOMAINS: all of them, or under pytest-xdist
    (PYTEST_XDIST_WORKER=gw<k> of PYTEST_XDIST_WORKER_COUNT) every count-th from the k-th, so
    two workers of one session never pick the same domain."""
    worker = os.environ.get("PYTEST_XDIST_WORKER", "")
    if not worker.startswith("gw"):
        return TEST_DOMAINS
    count = int(os.environ.get("PYTEST_XDIST_WORKER_COUNT", "1"))
    share = TEST_DOMAINS[int(worker[2:]) :: count]
    assert share, f"{count} xdist workers: more than the {len(TEST_DOMAINS)} test domains"
    return share


def _held_by_a_run(domain_id: int) -> bool:
    """True when a live run holds the domain's lock (acrv_sim.engines.domain_lock)."""
    from acrv_sim.engines.domain_lock import lock_dir

    try:
        fd = os.open(lock_dir() / f"domain-{domain_id}.lock", os.O_RDONLY | os.O_CLOEXEC)
    except OSError:
        return False  # no lock file: no run ever held it
    try:
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except BlockingIOError:
        return True
    finally:
        os.close(fd)  # closing the descriptor releases the lock this check took
    return False


def fresh_domain_id() -> int:
    """A ROS_DOMAIN_ID for a test: from this process's share of TEST_DOMAINS, the next one in
    turn (starting at a place set by the pid, so parallel pytest processes differ) that no run
    holds now."""
    share = _worker_domains()
    for _ in range(len(share)):
        _domain_counter[0] += 1
        domain = share[(os.getpid() + _domain_counter[0]) % len(share)]
        if not _held_by_a_run(domain):
            return domain
    raise AssertionError(f"every test domain {share} is held by a run")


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
