"""Closed-loop guidance dispersions (3-DOF point mass + guidance core + ITAE filter), Markdown table.

Run: ``/tmp/v1/bin/python benchmarks/guidance_dispersions.py`` (or ``./acrv env -- python ...``).
All cases fly as ONE batch from the nominal entry interface of the checked-in reference
(acrv_gnc/guidance/data/reference_trajectory.npz): guidance 1 Hz, ITAE filter F(s) 50 Hz, RK4
dynamics 10 Hz with perfect attitude tracking of the filtered bank angle. Miss = great-circle
distance to the target at 7 km altitude.
"""

from __future__ import annotations

import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
for pkg in ("acrv_gnc", "acrv_sim"):
    sys.path.insert(0, str(ROOT / "ros2_ws" / "src" / pkg))

from acrv_gnc.guidance import GuidanceConfig, GuidanceCore, ReferenceTrajectory  # noqa: E402
from acrv_gnc.itae_filter import ItaeFilter  # noqa: E402
from acrv_sim.models.point_mass import GUIDANCE_DISPERSION_CASES, fly_guidance_cases  # noqa: E402


def entry_from_reference(reference: ReferenceTrajectory) -> dict[str, float]:
    """Entry-interface values (inertial speed/gamma/heading, geodetic position) of the reference."""
    s = reference.settings
    return {
        key: float(s[f"entry_{key}"])
        for key in (
            "latitude_deg",
            "longitude_deg",
            "altitude_m",
            "speed_m_s",
            "flight_path_angle_deg",
            "heading_deg",
        )
    }


def main() -> int:
    reference = ReferenceTrajectory.load()
    config = GuidanceConfig()
    start = time.perf_counter()
    result = fly_guidance_cases(
        entry_from_reference(reference),
        lambda n: GuidanceCore(config, reference, n),
        ItaeFilter,
    )
    wall = time.perf_counter() - start
    tr = result.trajectory
    print(
        "| case | miss [km] | peak load [g] | peak heat flux [kW/m^2] | heat load [MJ/m^2] "
        "| reversals | reversal times [s] |"
    )
    print("|---|---:|---:|---:|---:|---:|---|")
    for i, case in enumerate(GUIDANCE_DISPERSION_CASES):
        times = ", ".join(f"{t:.0f}" for t in result.reversal_times_s[i])
        print(
            f"| {case.name} | {result.terminal_range_to_go_m[i] / 1e3:.2f} "
            f"| {tr.peak_load_factor[i]:.2f} | {tr.peak_heat_flux_w_m2[i] / 1e3:.1f} "
            f"| {tr.heat_load_j_m2[i] / 1e6:.1f} | {int(result.reversal_count[i])} | {times} |"
        )
    s = reference.settings
    print(
        f"\nTarget {s['target_latitude_deg']:.4f} deg N, {s['target_longitude_deg']:.4f} deg E; "
        f"{len(GUIDANCE_DISPERSION_CASES)} cases in one batch, {wall:.1f} s wall."
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
