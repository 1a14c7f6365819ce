"""One run per ROS_DOMAIN_ID on this machine: an flock'd file per domain id.

Two runs on the same domain would mix their messages (every node subscribes to the same topic
names), so a run holds `<lock dir>/domain-<id>.lock` for as long as any of its processes lives:
the runner takes the lock and its node processes inherit the descriptor, so the lock is
released only when the last process of the run has exited (even after a SIGKILL of the runner).
The lock directory is `$XDG_RUNTIME_DIR/acrv-domains`, else `/tmp/acrv-domains-<uid>`.
"""

from __future__ import annotations

import fcntl
import os
import time
from dataclasses import dataclass
from pathlib import Path

#: ROS 2 domain ids usable with the default port mapping of Fast DDS (0..101 on every OS; up to
#: 232 is possible on Linux at the cost of the ephemeral port range).
MAX_DOMAIN_ID = 101


def parse_domain(text: object) -> int:
    """A --domain value: an integer 0..MAX_DOMAIN_ID (ValueError: what is allowed)."""
    allowed = f"must be an integer 0..{MAX_DOMAIN_ID} (ROS 2 limit with the default ports)"
    try:
        number = int(str(text), 10)
    except ValueError:
        raise ValueError(allowed) from None
    if not 0 <= number <= MAX_DOMAIN_ID:
        raise ValueError(allowed)
    return number


#: automatically picked domains (explicit --domain may use 0..MAX_DOMAIN_ID)
AUTO_DOMAINS = range(10, 100)


class DomainBusyError(RuntimeError):
    """The requested domain id is locked by another run (or every automatic one is)."""


def lock_dir() -> Path:
    runtime = os.environ.get("XDG_RUNTIME_DIR")
    if runtime and os.path.isdir(runtime) and os.access(runtime, os.W_OK):
        return Path(runtime) / "acrv-domains"
    return Path(f"/tmp/acrv-domains-{os.getuid()}")


@dataclass
class DomainLock:
    domain_id: int
    fd: int
    path: Path

    def release(self) -> None:
        if self.fd >= 0:
            os.close(self.fd)
            self.fd = -1


def try_lock(domain_id: int) -> DomainLock | None:
    """The lock of `domain_id`, or None when another live run holds it."""
    directory = lock_dir()
    directory.mkdir(mode=0o700, parents=True, exist_ok=True)
    path = directory / f"domain-{domain_id}.lock"
    fd = os.open(path, os.O_RDWR | os.O_CREAT | os.O_CLOEXEC, 0o600)
    try:
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except BlockingIOError:
        os.close(fd)
        return None
    os.ftruncate(fd, 0)
    os.write(fd, f"{os.getpid()}\n".encode())
    return DomainLock(domain_id, fd, path)


def holder(domain_id: int) -> str:
    """The pid written by the run holding the lock of `domain_id` ('' if unknown)."""
    try:
        return (lock_dir() / f"domain-{domain_id}.lock").read_text().strip()
    except OSError:
        return ""


def acquire_domain(requested: int | None) -> DomainLock:
    """Lock the requested domain, or pick a free automatic one (10..99)."""
    if requested is not None:
        lock = try_lock(requested)
        if lock is None:
            pid = holder(requested)
            msg = (
                f"--domain: {requested}: in use by another run"
                + (f" (pid {pid})" if pid else "")
                + "; choose another domain or omit --domain"
            )
            raise DomainBusyError(msg)
        return lock
    start = (os.getpid() * 31 + int(time.time())) % len(AUTO_DOMAINS)
    for i in range(len(AUTO_DOMAINS)):
        lock = try_lock(AUTO_DOMAINS[(start + i) % len(AUTO_DOMAINS)])
        if lock is not None:
            return lock
    msg = f"every ROS_DOMAIN_ID {AUTO_DOMAINS.start}..{AUTO_DOMAINS.stop - 1} is in use by another run"
    raise DomainBusyError(msg)
