"""Real-time factor of the nominal entry: `--engine ros` (six processes + recorder) and
`--engine inprocess`, median of N runs each, and the machine's calibration.

    ./acrv env -- python benchmarks/run_speed.py [--runs 3] [--engines ros inprocess]
        [--set rates.actuation_delay_ticks=0]

Prints a Markdown table (the README quotes it); `--set KEY=VALUE` (repeatable) is passed to
every `./acrv run`, e.g. the paper's zero-latency chain in place of the default one-frame
actuation delay. Each run is a full `./acrv run` of the nominal
entry to 7 km; the real-time factor is sim time / wall time of the whole command's flight
(process start-up, the start-up handshake and shutdown included for ros). With the ros engine
the same session also runs `step_protocol_calibration.py` (six bare rclpy processes in the naive
step protocol, as long a flight) and prints engine / calibration: machines differ, the ratio
carries over.
"""

from __future__ import annotations

import argparse
import json
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path

from step_protocol_calibration import calibrate


def one_run(engine: str, out: Path, domain: int, overrides: list[str]) -> dict[str, float]:
    cmd = [sys.executable, "-m", "acrv_sim.cli", "run", "--engine", engine, "--out", str(out)]
    cmd += ["--quiet", "--domain", str(domain)]
    for override in overrides:
        cmd += ["--set", override]
    result = subprocess.run(cmd, capture_output=True, text=True)
    if result.returncode != 0:
        raise SystemExit(f"{engine} run failed: {result.stderr[-2000:]}")
    return json.loads((out / "summary.json").read_text())


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--runs", type=int, default=3)
    parser.add_argument("--engines", nargs="+", default=["ros", "inprocess"])
    parser.add_argument("--set", action="append", default=[], metavar="KEY=VALUE")
    args = parser.parse_args()
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        for engine in args.engines:
            summaries = [
                one_run(engine, Path(tmp) / f"{engine}-{i}", 60 + i, args.set)
                for i in range(args.runs)
            ]
            rtf = [s["real_time_factor"] for s in summaries]
            wall = [s["wall_time_s"] for s in summaries]
            rows.append(
                (
                    engine,
                    summaries[0]["sim_time_s"],
                    statistics.median(wall),
                    statistics.median(rtf),
                    rtf,
                )
            )
    if "ros" in args.engines:
        sim_time_s = next(sim for engine, sim, *_ in rows if engine == "ros")
        factors = [calibrate(sim_time_s, 70 + i) for i in range(args.runs)]
        rows.append(
            ("calibration", sim_time_s, sim_time_s / statistics.median(factors),
             statistics.median(factors), factors)
        )  # fmt: skip
    if args.set:
        print(f"with --set {' --set '.join(args.set)}\n")
    print("| engine | sim time (s) | wall time, median (s) | real-time factor, median | all runs |")
    print("|---|---|---|---|---|")
    for engine, sim, wall, rtf, all_rtf in rows:
        runs = ", ".join(f"{r:.1f}" for r in all_rtf)
        print(f"| {engine} | {sim:.1f} | {wall:.1f} | {rtf:.1f}x | {runs} |")
    by_engine = {engine: rtf for engine, _, _, rtf, _ in rows}
    if "ros" in by_engine:
        ratio = by_engine["ros"] / by_engine["calibration"]
        print(f"\nros engine / calibration: {ratio:.2f} (goal >= 1.2)")


if __name__ == "__main__":
    main()
