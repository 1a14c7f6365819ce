"""The paper's scenarios (config/paper_continuous.yaml, paper_modulated.yaml): the README table.

    ./acrv env -- python benchmarks/paper_scenarios.py [--set key=value ...]

Flies each configuration with the in-process engine (the same cores and numbers as the ROS
graph) and prints, from the attitude controller's quaternion error q_hat - q at every control
tick, its vector-part norm at the start, the largest over 50-200 s (the recovery from the
Eq. 51-52 mismatch, before the first bank manoeuvre) and after 50 s, next to the run summary.
"""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

import numpy as np

from acrv_sim.analysis.summary import summarise
from acrv_sim.config.run_config import load_run_config
from acrv_sim.engines.inprocess import InProcessFlight

CONFIG = Path(__file__).resolve().parents[1] / "ros2_ws" / "src" / "acrv_sim" / "config"
SCENARIOS = ("paper_continuous", "paper_modulated")


def fly(name: str, overrides: list[str]) -> tuple[np.ndarray, dict[str, Any]]:
    """(rows of (time s, quaternion error norm), summary) of one scenario."""
    config = load_run_config(CONFIG / f"{name}.yaml", overrides)
    rows: list[tuple[float, float]] = []

    def tick(k: int, truth: Any, nav: Any, command: Any, ref: Any, att: Any) -> None:
        error = np.asarray(att["quaternion_error"], dtype=float).reshape(4)
        rows.append((float(nav["time_s"]), float(np.linalg.norm(error[:3]))))

    result = InProcessFlight(config).fly(control_tick=tick)
    summary = summarise(
        result.records[0], config, wall_time_s=result.wall_time_s, engine="inprocess"
    )
    return np.asarray(rows), summary


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--set", action="append", default=[], metavar="KEY=VALUE")
    args = parser.parse_args()
    print("| | " + " | ".join(SCENARIOS) + " |")
    print("|---|" + "---|" * len(SCENARIOS))
    cells: dict[str, list[str]] = {}
    for name in SCENARIOS:
        history, summary = fly(name, args.set)
        t, error = history[:, 0], history[:, 1]
        recovery = error[(t >= 50.0) & (t <= 200.0)].max()
        rows = {
            "quaternion error norm at start / max over 50-200 s": f"{error[0]:.3f} / {recovery:.1e}",
            "max quaternion error norm after 50 s": f"{error[t >= 50.0].max():.1e}",
            "miss / peak load factor": f"{summary['miss_distance_km']:.2f} km / "
            f"{summary['peak_load_factor_g']:.2f} g",
            "max attitude error after 60 s": f"{summary['max_attitude_error_deg']:.2f} deg",
            "largest continuous command roll / pitch / yaw": " / ".join(
                f"{summary[f'max_torque_command_{a}_n_m']:.0f}" for a in "xyz"
            )
            + " N m",
            "RCS propellant": f"{summary['propellant_kg']:.1f} kg",
        }
        for key, value in rows.items():
            cells.setdefault(key, []).append(value)
    for key, values in cells.items():
        print(f"| {key} | " + " | ".join(values) + " |")


if __name__ == "__main__":
    main()
