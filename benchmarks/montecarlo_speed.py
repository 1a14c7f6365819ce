"""Monte Carlo throughput: dispersed full 6-DOF closed-loop entries per minute, Markdown tables.

Run: ``./acrv env -- python benchmarks/montecarlo_speed.py [--runs 1000] [--batch-size 250]
[--workers 1,2] [--scaling-runs 100] [--out DIR]``.

1. Scaling: the same ``--scaling-runs`` cases (default campaign, seed 1, full flights to 7 km)
   on a local Dask cluster of 1 and 2 worker processes (one thread each, serial plant kernel):
   wall time, cases/s, vehicle-steps/s (plant steps summed over vehicles, each to its own end),
   speed-up over 1 worker.
2. The full campaign of ``--runs`` cases on the largest worker count, with the campaign's
   statistics (1-sigma miss etc.) and the peak RSS of a worker for one batch; memory of a
   10,000-case campaign = that per-worker peak (results stream to disk batch by batch, the client
   keeps only the batch timing) + the final table (about 0.5 kB per case).

Load on the machine is printed (os.getloadavg) before each measurement: other processes on a
2-core machine change the numbers.
"""

from __future__ import annotations

import argparse
import os
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
for pkg in ("acrv_gnc", "acrv_sim"):
    sys.path.insert(0, str(ROOT / "ros2_ws" / "src" / pkg))

from acrv_sim.campaigns.campaign import load_campaign  # noqa: E402
from acrv_sim.campaigns.campaign_report import format_statistics  # noqa: E402
from acrv_sim.engines.montecarlo import run_campaign  # noqa: E402


def _load() -> str:
    one, five, _ = os.getloadavg()
    return f"{one:.2f} (1 min) / {five:.2f} (5 min)"


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--runs", type=int, default=1000)
    parser.add_argument("--scaling-runs", type=int, default=100)
    parser.add_argument("--batch-size", type=int, default=250)
    parser.add_argument("--workers", default="1,2")
    parser.add_argument("--seed", type=int, default=1)
    parser.add_argument("--out", type=Path, help="keep the campaigns here (default: a temp dir)")
    args = parser.parse_args()
    workers = [int(w) for w in args.workers.split(",")]
    root = args.out or Path(tempfile.mkdtemp(prefix="acrv_mc_bench_"))
    print(f"machine: {os.cpu_count()} cores; campaigns in {root}\n")

    print(f"## Scaling ({args.scaling_runs} full entries, one batch per worker)\n")
    print("| workers | load before | wall [s] | cases/s | vehicle-steps/s | speed-up |")
    print("|---:|---|---:|---:|---:|---:|")
    base = None
    for w in workers:
        batch = -(-args.scaling_runs // w)
        campaign = load_campaign(None, [], runs=args.scaling_runs, seed=args.seed, batch_size=batch)
        load = _load()
        result = run_campaign(
            campaign, root / f"scaling_w{w}", workers=w, show_progress=False, report=False
        )
        t = result.timing
        base = base or t["wall_time_s"]
        print(
            f"| {w} | {load} | {t['wall_time_s']:.1f} | {args.scaling_runs / t['wall_time_s']:.2f} "
            f"| {t['vehicle_steps_per_s']:.3g} | {base / t['wall_time_s']:.2f} |",
            flush=True,
        )

    w = max(workers)
    print(f"\n## Campaign ({args.runs} full entries, {w} workers, batches of {args.batch_size})\n")
    campaign = load_campaign(None, [], runs=args.runs, seed=args.seed, batch_size=args.batch_size)
    load = _load()
    started = time.monotonic()
    result = run_campaign(campaign, root / f"campaign_{args.runs}", workers=w, show_progress=True)
    wall = time.monotonic() - started
    t = result.timing
    rss = t["max_worker_peak_rss_mb"]
    per_case_kb = (
        (root / f"campaign_{args.runs}" / "cases.parquet").stat().st_size / args.runs / 1e3
    )
    print("| quantity | value |")
    print("|---|---|")
    print(f"| load before | {load} |")
    print(f"| wall time (incl. cluster start and reports) | {wall:.1f} s |")
    print(f"| cases per minute | {60 * args.runs / wall:.1f} |")
    print(f"| vehicle-steps/s | {t['vehicle_steps_per_s']:.3g} |")
    print(f"| vehicle-steps | {t['vehicle_steps']:.4g} |")
    print(f"| peak RSS of a worker (batch of {args.batch_size}) | {rss:.0f} MB |")
    print(
        f"| 10,000 cases, {w} workers (extrapolated) | {w} x {rss:.0f} MB workers + "
        f"{10_000 * per_case_kb / 1e3:.1f} MB table (parquet {per_case_kb:.2f} kB/case) |"
    )
    print("\n```")
    print(format_statistics(result.statistics))
    print("```")
    return 0


if __name__ == "__main__":
    sys.exit(main())
