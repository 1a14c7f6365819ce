"""Load-factor violations of a Monte Carlo campaign by entry flight-path-angle dispersion.

    ./acrv env -- python benchmarks/campaign_breakdown.py runs/mc200 [--limit-g 4.0]

Reads the campaign's cases.parquet and prints the README table: per bin of the entry
flight-path-angle dispersion (positive = shallower), the number of cases, the share over the
load-factor limit and the largest peak load factor.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np
import pyarrow.parquet as pq

BINS_DEG = ((-np.inf, -0.05), (-0.05, 0.0), (0.0, 0.05), (0.05, 0.10), (0.10, np.inf))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("campaign", type=Path, help="campaign directory (holds cases.parquet)")
    parser.add_argument("--limit-g", type=float, default=4.0)
    args = parser.parse_args()
    table = pq.read_table(args.campaign / "cases.parquet").to_pydict()
    angle = np.asarray(table["entry_flight_path_angle_deg"], dtype=float)
    peak = np.asarray(table["peak_load_factor_g"], dtype=float)
    print("| entry flight-path angle dispersion | cases | over the limit | max g |")
    print("|---|---|---|---|")
    for low, high in BINS_DEG:
        inside = (angle >= low) & (angle < high)
        if not inside.any():
            continue
        over = float(np.mean(peak[inside] > args.limit_g)) * 100.0
        label = f"{low:+.2f} to {high:+.2f} deg".replace("-inf to ", "below ").replace(
            " to +inf", " and above"
        )
        print(f"| {label} | {int(inside.sum())} | {over:.1f} % | {peak[inside].max():.2f} |")


if __name__ == "__main__":
    main()
