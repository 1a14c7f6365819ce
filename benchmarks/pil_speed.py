"""Real-time factor of a processor-in-the-loop run across a network link, and of the same run on
one host (the calibration, in the same session).

    ./acrv env -- python benchmarks/pil_speed.py [--sim-time 200] [--runs 1]

Needs root and iproute2: the two "computers" are network namespaces joined by a veth pair
(tests/support/netns.py). On the desktop: `./acrv run --network --interface A --peers B --only
plant,recorder`; on the target: the five `./acrv node NAME ...` commands the runner prints, plus
`--interface B`, so every sample crosses the link over UDP. The single-host run is the default
loopback `./acrv run` (shared memory between the processes). The factor is sim time / wall time
of the flight phase, from the plant's log ("graph complete; flying" to "end condition"), so the
seconds spent starting the nodes by hand do not count. Prints a Markdown table (the README's
processor-in-the-loop section quotes it).
"""

from __future__ import annotations

import argparse
import re
import shlex
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))

from support.netns import Hosts, available, two_hosts

FLIGHT_SOFTWARE = ("navigation", "guidance", "reference", "attitude_controller", "modulator")
_STAMP = re.compile(r"\[(\d+\.\d+)\] \[acrv\.plant\]: (graph complete|end condition)")


def flight_phase_factor(run_dir: Path, sim_time_s: float) -> float:
    """sim time / wall time between the plant's 'graph complete' and 'end condition' lines."""
    stamps = dict(
        (m.group(2), float(m.group(1)))
        for m in map(_STAMP.search, (run_dir / "logs" / "plant.log").read_text().splitlines())
        if m
    )
    return sim_time_s / (stamps["end condition"] - stamps["graph complete"])


def single_host(out: Path, sim_time_s: float) -> float:
    cmd = [sys.executable, "-m", "acrv_sim.cli", "run", "--out", str(out), "--quiet"]
    cmd += ["--set", f"termination.max_time_s={sim_time_s}"]
    result = subprocess.run(cmd, capture_output=True, text=True)
    if result.returncode != 0:
        raise SystemExit(f"single-host run failed: {result.stderr[-2000:]}")
    return flight_phase_factor(out, sim_time_s)


def split(hosts: Hosts, out: Path, sim_time_s: float) -> float:
    runner = hosts.popen(
        hosts.desktop,
        [sys.executable, "-m", "acrv_sim.cli", "run", "--out", str(out), "--quiet",
         "--network", "--interface", hosts.desktop_address, "--peers", hosts.target_address,
         "--only", "plant,recorder", "--set", f"termination.max_time_s={sim_time_s}"],
    )  # fmt: skip
    assert runner.stderr is not None
    commands: dict[str, list[str]] = {}
    deadline = time.monotonic() + 120
    while set(commands) != set(FLIGHT_SOFTWARE) and time.monotonic() < deadline:
        words = shlex.split(runner.stderr.readline().strip() or "#")
        if words[:2] == ["./acrv", "node"]:
            commands[words[2]] = words
    nodes = [
        hosts.popen(
            hosts.target,
            [
                sys.executable,
                "-m",
                "acrv_sim.cli",
                *commands[name][1:],
                "--interface",
                hosts.target_address,
            ],
            out.parent / f"{out.name}_{name}.log",
        )
        for name in FLIGHT_SOFTWARE
    ]
    _, stderr = runner.communicate()
    if runner.returncode != 0:
        raise SystemExit(f"split run failed: {stderr[-2000:]}")
    for node in nodes:
        node.wait(timeout=60)
    return flight_phase_factor(out, sim_time_s)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--sim-time", type=float, default=200.0, help="seconds of flight")
    parser.add_argument("--runs", type=int, default=1)
    args = parser.parse_args()
    if not available():
        raise SystemExit("needs root and iproute2 (ip netns) for the two hosts")
    local, across = [], []
    with tempfile.TemporaryDirectory() as tmp:
        for i in range(args.runs):
            local.append(single_host(Path(tmp) / f"local-{i}", args.sim_time))
            with two_hosts() as hosts:
                across.append(split(hosts, Path(tmp) / f"split-{i}", args.sim_time))
    print(f"flight phase, {args.sim_time:.0f} s of the nominal entry, {args.runs} run(s)\n")
    print("| graph | real-time factor, median | all runs |")
    print("|---|---|---|")
    for name, values in (("one host (loopback, shared memory)", local),
                         ("split across the veth link (UDP)", across)):  # fmt: skip
        runs = ", ".join(f"{v:.2f}" for v in values)
        print(f"| {name} | {statistics.median(values):.2f}x | {runs} |")
    ratio = statistics.median(across) / statistics.median(local)
    print(f"\nsplit / one host: {ratio:.2f}")


if __name__ == "__main__":
    main()
