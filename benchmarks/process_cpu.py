"""Where the ROS engine's time goes: CPU of each node process over one `./acrv run`, and the
flight phase's wall time, per 20 ms control tick.

    ./acrv env -- python benchmarks/process_cpu.py [--sim-time 300] [--set KEY=VALUE ...]

Samples /proc/<pid>/stat (user + system time) of every node process every 0.1 s until the run
ends and keeps each one's last reading; the reading taken when the plant logs "graph complete;
flying" splits it into start-up (imports, discovery, handshake) and flight (plus shutdown). The
flight phase's wall time is the plant log's "flying" to "end condition" (ROS log timestamps).
Prints a Markdown table (the README quotes it).
"""

from __future__ import annotations

import argparse
import os
import re
import subprocess
import sys
import tempfile
import time
from pathlib import Path

CLOCK_TICKS_S = os.sysconf("SC_CLK_TCK")
LOG_STAMP = re.compile(r"^\[\w+\] \[(\d+\.\d+)\]")


def node_cpu_s() -> dict[str, float]:
    """{executable name: user + system CPU seconds} of the running `*_node` processes."""
    readings: dict[str, float] = {}
    for pid in filter(str.isdigit, os.listdir("/proc")):
        try:
            args = Path(f"/proc/{pid}/cmdline").read_bytes().split(b"\0")
            names = [a.decode().rsplit("/", 1)[-1] for a in args if a.endswith(b"_node")]
            if not names:
                continue
            fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
        except OSError:
            continue  # ended between listing and reading
        readings[names[0]] = (int(fields[11]) + int(fields[12])) / CLOCK_TICKS_S
    return readings


def flight_phase_s(plant_log: Path) -> float:
    """Wall seconds from the plant's "flying" line to its "end condition" line."""
    stamps = {}
    for line in plant_log.read_text().splitlines():
        match = LOG_STAMP.match(line)
        if match and ("flying" in line or "end condition" in line):
            stamps["end" if "end condition" in line else "start"] = float(match.group(1))
    return stamps["end"] - stamps["start"]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--sim-time", type=float, default=300.0, help="flight length, s")
    parser.add_argument("--set", action="append", default=[], metavar="KEY=VALUE")
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "run"
        cmd = [sys.executable, "-m", "acrv_sim.cli", "run", "--out", str(out), "--quiet"]
        cmd += ["--set", f"termination.max_time_s={args.sim_time}"]
        for override in args.set:
            cmd += ["--set", override]
        started = time.monotonic()
        process = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
        last: dict[str, float] = {}
        at_flying: dict[str, float] | None = None
        plant_log = out / "logs" / "plant.log"
        while process.poll() is None:
            last |= node_cpu_s()
            if at_flying is None and plant_log.exists() and "flying" in plant_log.read_text():
                at_flying = dict(last)
            time.sleep(0.1)
        wall_s = time.monotonic() - started
        if process.returncode != 0:
            raise SystemExit(f"run failed: {process.stderr.read().decode()[-2000:]}")
        flight_s = flight_phase_s(plant_log)
    startup = at_flying or {}
    ticks = args.sim_time * 50.0
    if args.set:
        print(f"with --set {' --set '.join(args.set)}\n")
    print(f"flight of {args.sim_time:.0f} s: {wall_s:.1f} s wall for the command, flight phase "
          f"{flight_s:.1f} s = {1e3 * flight_s / ticks:.2f} ms per control tick\n")  # fmt: skip
    print("| process | CPU to start (s) | CPU flying and ending (s) | of which per tick (ms) |")
    print("|---|---|---|---|")
    rows = [
        (name, startup.get(name, 0.0), cpu - startup.get(name, 0.0)) for name, cpu in last.items()
    ]
    rows.append(("all", sum(r[1] for r in rows), sum(r[2] for r in rows)))
    for name, start_s, flying_s in sorted(rows, key=lambda row: -row[2]):
        print(f"| {name} | {start_s:.1f} | {flying_s:.1f} | {1e3 * flying_s / ticks:.3f} |")
    flying_total = rows[-1][2]
    print(f"\nCPU in use while flying: {flying_total / flight_s:.2f} of the machine's cores "
          f"(all of the command: {sum(last.values()) / wall_s:.2f})")  # fmt: skip


if __name__ == "__main__":
    main()
