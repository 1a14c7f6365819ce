"""Cost of navigation from sensors (ins_gnss) against truth navigation, measured side by side.

    ./acrv env -- python benchmarks/nav_speed.py [--repeat 3] [--max-time 0]
        [--tick-time 60] [--campaign-runs 200 --batch-size 100 --workers 2]
        [--batch 100 --batch-time 0] [--skip-flight] [--skip-ticks] [--skip-batch]
        [--skip-campaign]

1. One vehicle, in-process engine, the default (harder) world: `--repeat` flights
   in each navigation mode, interleaved (truth, ins_gnss, truth, ...) so that other jobs on the
   machine load both alike; median wall and process-CPU seconds per flight, and their ratio
   ins_gnss / truth (the goal: <= 1.2). `--max-time S` ends each flight at S seconds.
2. A campaign in each mode, the same cases (`./acrv montecarlo --runs R
   --seed 5 --batch-size B --workers W`, the aerodynamic dispersions of the trim off as in the
   qualification's sensor campaigns), one after the other: vehicle-steps/s of each and the ratio
   ins_gnss / truth (the goal: >= 0.8).

3. The navigation node's cost per tick (`--tick-time S`, default 60 s of that flight): the
   navigation task's tick (NavigationTask.tick, what the node runs per 50 Hz tick) timed inside
   the in-process engine in each mode, and the plant-side sensor models per plant step
   (SensorSuite.observe); the truth mode's tick, measured in the same run, is the calibration.

4. A campaign worker's batch per CPU second (`--batch B`, default 100; `--batch-time S`, default
   the whole flight): the first B cases of that campaign flown together in this process
   (montecarlo._fly_draws, what a worker runs for one batch), each mode `--repeat` times
   interleaved; vehicle-steps per process-CPU second, median, and the ratio ins_gnss / truth.
   On a machine shared with other jobs this is the robust form of section 2.

Load on the machine (os.getloadavg) is printed before each measurement.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parents[1]
for package in ("acrv_gnc", "acrv_sim"):
    sys.path.insert(0, str(ROOT / "ros2_ws" / "src" / package))

from acrv_sim.config.run_config import load_run_config  # noqa: E402
from acrv_sim.engines.inprocess import InProcessFlight  # noqa: E402

#: the default run (the harder world); None = config/nominal_entry.yaml + flight_software.yaml
CONFIG = None
MODES = ("truth", "ins_gnss")
CAMPAIGN_SETS: tuple[str, ...] = ()


def _load() -> str:
    one, five, _ = os.getloadavg()
    return f"{one:.2f} / {five:.2f}"


def one_flight(mode: str, max_time_s: float) -> tuple[float, float, float]:
    """(wall s, process CPU s, sim time s) of one in-process flight of the harder world."""
    overrides = [f"flight_software.navigation.mode={mode}"]
    if max_time_s > 0:
        overrides.append(f"termination.max_time_s={max_time_s}")
    config = load_run_config(CONFIG, overrides)
    wall, cpu = time.perf_counter(), time.process_time()
    result = InProcessFlight(config).fly()
    wall, cpu = time.perf_counter() - wall, time.process_time() - cpu
    return wall, cpu, result.steps / config.rates.plant_hz


def flights(repeat: int, max_time_s: float) -> None:
    for mode in MODES:  # compile / load the kernels of both modes before timing
        one_flight(mode, 2.0)
    times: dict[str, list[tuple[float, float, float]]] = {m: [] for m in MODES}
    print(f"## One vehicle, in-process, harder world ({repeat} flights per mode, interleaved)\n")
    print(f"load before (1 / 5 min): {_load()}\n")
    for _ in range(repeat):
        for mode in MODES:
            times[mode].append(one_flight(mode, max_time_s))
    print("| mode | sim time [s] | wall [s] (median) | CPU [s] (median) | CPU runs |")
    print("|---|---:|---:|---:|---|")
    medians = {}
    for mode in MODES:
        wall = statistics.median(t[0] for t in times[mode])
        cpu = statistics.median(t[1] for t in times[mode])
        medians[mode] = (wall, cpu)
        runs = ", ".join(f"{t[1]:.1f}" for t in times[mode])
        print(f"| {mode} | {times[mode][0][2]:.1f} | {wall:.1f} | {cpu:.1f} | {runs} |")
    wall_ratio = medians["ins_gnss"][0] / medians["truth"][0]
    cpu_ratio = medians["ins_gnss"][1] / medians["truth"][1]
    print(f"\nins_gnss / truth: wall {wall_ratio:.3f}, CPU {cpu_ratio:.3f} (goal <= 1.2)\n")


def _timed(function: Any, spent: list[float]) -> Any:
    """function, adding its wall and CPU seconds and one call to spent [wall, cpu, calls]."""

    def timed(*args: Any) -> Any:
        wall, cpu = time.perf_counter(), time.process_time()
        out = function(*args)
        spent[0] += time.perf_counter() - wall
        spent[1] += time.process_time() - cpu
        spent[2] += 1
        return out

    return timed


def tick_costs(max_time_s: float, repeat: int) -> None:
    print(f"## Navigation per tick, one vehicle ({max_time_s:.0f} s of the harder world)\n")
    print(f"load before (1 / 5 min): {_load()}\n")
    best: dict[str, list[float]] = {}
    for _ in range(repeat):
        for mode in MODES:
            config = load_run_config(
                CONFIG,
                [f"flight_software.navigation.mode={mode}", f"termination.max_time_s={max_time_s}"],
            )
            flight = InProcessFlight(config)
            nav, sensors = [0.0, 0.0, 0.0], [0.0, 0.0, 0.0]
            flight.navigation.tick = _timed(flight.navigation.tick, nav)  # type: ignore[method-assign]
            if flight.sensors is not None:
                flight.sensors.observe = _timed(flight.sensors.observe, sensors)  # type: ignore[method-assign]
            flight.fly()
            us = [1e6 * nav[1] / nav[2], 1e6 * sensors[1] / max(sensors[2], 1.0)]
            if mode not in best or us[0] < best[mode][0]:
                best[mode] = us
    print("| mode | navigation tick, CPU [us] (best of runs) | sensors per plant step, CPU [us] |")
    print("|---|---:|---:|")
    for mode in MODES:
        print(f"| {mode} | {best[mode][0]:.1f} | {best[mode][1]:.1f} |")
    ratio = best["ins_gnss"][0] / best["truth"][0]
    print(f"\nins_gnss tick / truth tick (the calibration, same run): {ratio:.2f}\n")


def batch_rates(batch: int, max_time_s: float, repeat: int) -> None:
    from acrv_sim.campaigns.campaign import load_campaign
    from acrv_sim.campaigns.dispersions import draw_cases
    from acrv_sim.engines.montecarlo import _fly_draws
    from acrv_sim.models import plant as plant_module

    plant_module.PARALLEL_THRESHOLD = sys.maxsize  # the workers' serial kernel
    until = f"{max_time_s:.0f} s" if max_time_s > 0 else "the whole flight"
    print(f"## A batch of {batch} dispersed cases in one process ({until}, seed 5)\n")
    print(f"load before (1 / 5 min): {_load()}\n")
    rates: dict[str, list[float]] = {m: [] for m in MODES}
    for _ in range(repeat):
        for mode in MODES:
            sets = [f"flight_software.navigation.mode={mode}", *CAMPAIGN_SETS]
            if max_time_s > 0:
                sets.append(f"termination.max_time_s={max_time_s}")
            campaign = load_campaign(CONFIG, sets, runs=batch, seed=5, batch_size=batch)
            draws = draw_cases(campaign.dispersions, campaign.seed, list(range(batch)))
            cpu = time.process_time()
            _, result = _fly_draws(campaign, draws, 0)
            cpu = time.process_time() - cpu
            rates[mode].append(float(sum(int(s) + 1 for s in result.final_step)) / cpu)
    print("| mode | vehicle-steps per CPU second (median) | runs |")
    print("|---|---:|---|")
    for mode in MODES:
        runs = ", ".join(f"{r:.3g}" for r in rates[mode])
        print(f"| {mode} | {statistics.median(rates[mode]):.3g} | {runs} |")
    ratio = statistics.median(rates["ins_gnss"]) / statistics.median(rates["truth"])
    print(f"\nins_gnss / truth: {ratio:.3f} (goal >= 0.8)\n")


def campaigns(runs: int, batch_size: int, workers: int) -> None:
    print(f"## Campaigns ({runs} cases, seed 5, batches of {batch_size}, {workers} workers)\n")
    print("| mode | load before | wall [s] | vehicle-steps | vehicle-steps/s |")
    print("|---|---|---:|---:|---:|")
    rate = {}
    with tempfile.TemporaryDirectory(prefix="acrv_nav_speed_") as tmp:
        for mode in MODES:
            out = Path(tmp) / mode
            cmd = [sys.executable, "-m", "acrv_sim.cli", "montecarlo"]
            cmd += ["--runs", str(runs), "--seed", "5", "--out", str(out), "--quiet"]
            cmd += ["--batch-size", str(batch_size), "--workers", str(workers)]
            for item in (f"flight_software.navigation.mode={mode}", *CAMPAIGN_SETS):
                cmd += ["--set", item]
            load = _load()
            done = subprocess.run(cmd, capture_output=True, text=True)
            if done.returncode != 0:
                raise SystemExit(f"{mode} campaign failed: {done.stderr[-2000:]}")
            timing = json.loads((out / "summary.json").read_text())["timing"]
            rate[mode] = timing["vehicle_steps_per_s"]
            print(
                f"| {mode} | {load} | {timing['wall_time_s']:.1f} | "
                f"{timing['vehicle_steps']:.4g} | {rate[mode]:.3g} |",
                flush=True,
            )
    print(f"\nins_gnss / truth: {rate['ins_gnss'] / rate['truth']:.3f} (goal >= 0.8)\n")


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--repeat", type=int, default=3)
    parser.add_argument("--max-time", type=float, default=0.0)
    parser.add_argument("--campaign-runs", type=int, default=200)
    parser.add_argument("--batch-size", type=int, default=100)
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--tick-time", type=float, default=60.0)
    parser.add_argument("--skip-flight", action="store_true")
    parser.add_argument("--skip-ticks", action="store_true")
    parser.add_argument("--skip-campaign", action="store_true")
    parser.add_argument("--batch", type=int, default=100)
    parser.add_argument("--batch-time", type=float, default=0.0)
    parser.add_argument("--skip-batch", action="store_true")
    args = parser.parse_args()
    print(f"machine: {os.cpu_count()} cores\n")
    if not args.skip_flight:
        flights(args.repeat, args.max_time)
    if not args.skip_ticks:
        tick_costs(args.tick_time, args.repeat)
    if not args.skip_batch:
        batch_rates(args.batch, args.batch_time, args.repeat)
    if not args.skip_campaign:
        campaigns(args.campaign_runs, args.batch_size, args.workers)
    return 0


if __name__ == "__main__":
    sys.exit(main())
