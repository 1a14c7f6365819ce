"""Fast DDS shared-memory files of a run: find the ones no live process owns, remove them.

Fast DDS keeps its shared-memory transport in /dev/shm: a segment per participant
(`fastrtps_<id>`), a port per listener (`fastrtps_port<N>`, `sem.fastrtps_port<N>_mutex`) and
data-sharing pools (`fast_datasharing_*`). Each segment or port has a `<name>_el` file that its
live owner holds an exclusive flock on. A process that exits normally removes its files; a
killed one leaves them behind (about 0.5 MB each). The runner snapshots /dev/shm before it
starts the nodes and, when the run is over, removes the files that appeared during the run and
whose `_el` lock nobody holds, and the files its processes had mapped (`/proc/<pid>/maps`,
read while the run flies and before it is stopped: that covers ports shared with runs on other
domains) once no live process holds them. Files of another live run (their lock is held) are
never touched.
"""

from __future__ import annotations

import fcntl
import os
from pathlib import Path

SHM_DIR = Path("/dev/shm")
PREFIXES = ("fastrtps_", "fast_datasharing_", "sem.fastrtps_", "sem.fast_datasharing_")


def _is_dds(name: str) -> bool:
    return name.startswith(PREFIXES)


def snapshot(shm_dir: Path = SHM_DIR) -> set[str]:
    """Names of the Fast DDS files present now."""
    try:
        return {name for name in os.listdir(shm_dir) if _is_dds(name)}
    except OSError:
        return set()


def _base(name: str) -> str:
    """The segment/port a file belongs to: strips `sem.` / `_mutex` / `_el`."""
    if name.startswith("sem."):
        name = name[len("sem.") :]
        if name.endswith("_mutex"):
            name = name[: -len("_mutex")]
    if name.endswith("_el"):
        name = name[: -len("_el")]
    return name


def lock_is_held(el_file: Path) -> bool:
    """True when a live process holds the flock of a Fast DDS `_el` file."""
    try:
        fd = os.open(el_file, os.O_RDONLY | os.O_CLOEXEC)
    except FileNotFoundError:
        return False
    except OSError:
        return True  # not ours to judge (permissions): leave it
    try:
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except BlockingIOError:
        return True
    else:
        fcntl.flock(fd, fcntl.LOCK_UN)
        return False
    finally:
        os.close(fd)


def mapped_by(pids: list[int] | set[int]) -> set[str]:
    """Fast DDS files the given processes have mapped now (from /proc/<pid>/maps), with the
    companion `_el` / `sem.*_mutex` files of each segment or port: what those processes use."""
    bases: set[str] = set()
    for pid in pids:
        try:
            maps = Path(f"/proc/{pid}/maps").read_text()
        except OSError:
            continue
        for line in maps.splitlines():
            path = line.rsplit(" ", 1)[-1]
            if path.startswith(f"{SHM_DIR}/"):
                name = path[len(str(SHM_DIR)) + 1 :]
                if _is_dds(name):
                    bases.add(_base(name))
    names: set[str] = set()
    for base in bases:
        names |= {base, f"{base}_el", f"sem.{base}_mutex"}
    return names


def orphaned(before: set[str], used: set[str] | None = None, shm_dir: Path = SHM_DIR) -> list[str]:
    """Fast DDS files that appeared since `before` or that the run used (`mapped_by`), and
    that belong to no live process (their `_el` lock is free)."""
    present = snapshot(shm_dir)
    candidates = (present - before) | (present & (used or set()))
    groups: dict[str, list[str]] = {}
    for name in candidates:
        groups.setdefault(_base(name), []).append(name)
    dead: list[str] = []
    for base, names in groups.items():
        if not lock_is_held(shm_dir / f"{base}_el"):
            dead.extend(names)
    return sorted(dead)


def remove_orphaned(
    before: set[str], used: set[str] | None = None, shm_dir: Path = SHM_DIR
) -> list[str]:
    """Remove the orphaned Fast DDS files of a run (see `orphaned`); the names removed."""
    removed: list[str] = []
    for name in orphaned(before, used, shm_dir):
        try:
            (shm_dir / name).unlink()
            removed.append(name)
        except OSError:
            continue
    return removed
