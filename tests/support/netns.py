"""Two test hosts on one machine: network namespaces joined by a veth pair on a private /24,
made and removed by `two_hosts()` (root and iproute2's `ip` needed). Used by the
processor-in-the-loop tests and benchmarks/pil_speed.py.
"""

from __future__ import annotations

import os
import shutil
import subprocess
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path


def available() -> bool:
    """True where network namespaces can be made (root, iproute2)."""
    return os.geteuid() == 0 and shutil.which("ip") is not None


@dataclass
class Hosts:
    """Two network namespaces and their addresses on the veth link between them."""

    desktop: str
    target: str
    desktop_address: str
    target_address: str
    desktop_link: str
    processes: list[subprocess.Popen[str]] = field(default_factory=list)

    def popen(
        self, host: str, cmd: list[str], log: Path | None = None, env: dict[str, str] | None = None
    ) -> subprocess.Popen[str]:
        """`cmd` in namespace `host`: stderr piped (read it with Lines), or both streams to
        `log` (a node's terminal)."""
        output = log.open("w") if log is not None else None
        process = subprocess.Popen(
            ["ip", "netns", "exec", host, *cmd],
            stdout=output or subprocess.DEVNULL,
            stderr=output or subprocess.PIPE,
            text=True,
            env=env,
        )
        self.processes.append(process)
        return process


def ip(*args: str) -> None:
    subprocess.run(["ip", *args], check=True, capture_output=True, text=True)


def pids(namespace: str) -> list[int]:
    out = subprocess.run(["ip", "netns", "pids", namespace], capture_output=True, text=True)
    return [int(p) for p in out.stdout.split()]


@contextmanager
def two_hosts() -> Iterator[Hosts]:
    tag = f"{os.getpid() % 100000}"
    octet = os.getpid() % 250 + 1
    hosts = Hosts(
        desktop=f"acrv_desk{tag}",
        target=f"acrv_tgt{tag}",
        desktop_address=f"10.231.{octet}.1",
        target_address=f"10.231.{octet}.2",
        desktop_link=f"acrvd{tag}",
    )
    target_link = f"acrvt{tag}"
    try:
        ip("netns", "add", hosts.desktop)
        ip("netns", "add", hosts.target)
        ip("link", "add", hosts.desktop_link, "type", "veth", "peer", "name", target_link)
        ip("link", "set", hosts.desktop_link, "netns", hosts.desktop)
        ip("link", "set", target_link, "netns", hosts.target)
        for ns, link, address in (
            (hosts.desktop, hosts.desktop_link, hosts.desktop_address),
            (hosts.target, target_link, hosts.target_address),
        ):
            ip("-n", ns, "addr", "add", f"{address}/24", "dev", link)
            ip("-n", ns, "link", "set", link, "up")
            ip("-n", ns, "link", "set", "lo", "up")
        yield hosts
    finally:
        for process in hosts.processes:
            if process.poll() is None:
                process.kill()
            process.wait()
        for ns in (hosts.desktop, hosts.target):
            for pid in pids(ns):
                try:
                    os.kill(pid, 9)
                except ProcessLookupError:
                    pass
            subprocess.run(["ip", "netns", "del", ns], capture_output=True)
