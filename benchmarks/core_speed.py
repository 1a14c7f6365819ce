"""Per-call cost of the closed-loop cores, one vehicle (N = 1) and a batch (N = 1000).

    ./acrv env -- python benchmarks/core_speed.py [--batch 1000] [--repeat 5]

Inputs have the shapes the in-process engine and the nodes hand over: for N = 1 vectors (3,),
quaternions (4,), scalar time; for the batch (N, 3), (N, 4), (N,). Each core is called in a loop
(state carried over, as in flight) and the best of --repeat loops is printed in microseconds per
call: wall time, and process CPU time (all threads; robust to other jobs on a shared machine).
Numba kernels are compiled / loaded from cache before timing.
"""

from __future__ import annotations

import argparse
import sys
import time
from collections.abc import Callable
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
for package in ("acrv_gnc", "acrv_sim"):
    sys.path.insert(0, str(ROOT / "ros2_ws" / "src" / package))

import numpy as np  # noqa: E402

from acrv_gnc import frames  # noqa: E402
from acrv_gnc.attitude_control import SlidingManifoldController  # noqa: E402
from acrv_gnc.itae_filter import ItaeFilter  # noqa: E402
from acrv_gnc.modulator import ThrusterModulator  # noqa: E402
from acrv_gnc.navigation import NavigationCore  # noqa: E402
from acrv_gnc.quaternion import dcm_from_quaternion  # noqa: E402
from acrv_gnc.reference import ReferenceGenerator  # noqa: E402
from acrv_sim.config.scenario import load_scenario  # noqa: E402
from acrv_sim.models.plant import PlantCore  # noqa: E402


def per_call_us(fn: Callable[[], object], calls: int, repeat: int) -> tuple[float, float]:
    """Best over ``repeat`` loops of the mean (wall, process CPU) time of one call [us]."""
    fn()
    wall = cpu = float("inf")
    for _ in range(repeat):
        t0, c0 = time.perf_counter(), time.process_time()
        for _ in range(calls):
            fn()
        wall = min(wall, (time.perf_counter() - t0) / calls)
        cpu = min(cpu, (time.process_time() - c0) / calls)
    return wall * 1e6, cpu * 1e6


def cases(n: int) -> dict[str, tuple[Callable[[], object], int]]:
    """name -> (zero-argument call, loop length) for batch size n (n = 1: unbatched shapes)."""
    scenario = load_scenario()
    plant = PlantCore(scenario, batch_size=n)
    plant.advance(10)
    out = plant.outputs()
    one = n == 1

    def pick(key: str) -> np.ndarray:
        value = np.asarray(out[key])
        return value[0] if one else value

    r, v, q, w = (
        pick(k) for k in ("position_eci", "velocity_eci", "orientation", "angular_velocity")
    )
    t: float | np.ndarray = plant.time_s if one else np.full(n, plant.time_s)
    alpha = np.radians(160.0) if one else np.full(n, np.radians(160.0))
    zero = 0.0 if one else np.zeros(n)
    sigma = 0.3 if one else np.full(n, 0.3)
    mask = np.zeros((n, 12), dtype=bool)
    mask[:, 0:2] = True

    nav = NavigationCore()
    ref = ReferenceGenerator()
    ref.step(alpha, zero, sigma, r, v, t, measured_orientation=q)
    q_hat = ref.step(alpha, zero, sigma, r, v, t).orientation
    att = SlidingManifoldController()
    att.step(t, q, w, q_hat, w)
    mod = ThrusterModulator()
    torque = np.array([150.0, -60.0, 20.0]) if one else np.tile([150.0, -60.0, 20.0], (n, 1))
    itae = ItaeFilter()
    e_body = np.swapaxes(dcm_from_quaternion(q), -1, -2)
    r_ecef = frames.eci_to_ecef(r, t)
    loop = 2000 if one else 20
    return {
        "plant.step": (lambda: plant.step(mask), loop),
        "plant.outputs": (plant.outputs, loop),
        "navigation.step": (lambda: nav.step(r, v, q, w, t), loop),
        "reference.step": (lambda: ref.step(alpha, zero, sigma, r, v, t), loop),
        "attitude_control.step": (lambda: att.step(t, q, w, q_hat, w), loop),
        "modulator.step": (lambda: mod.step(torque), loop),
        "itae_filter.step": (lambda: itae.step(sigma), loop),
        "frames.ecef_to_geodetic": (lambda: frames.ecef_to_geodetic(r_ecef), loop),
        "frames.flight_path_state": (lambda: frames.flight_path_state(r, v, t), loop),
        "frames.local_from_eci_matrix": (lambda: frames.local_from_eci_matrix(r), loop),
        "frames.aerodynamic_angles": (lambda: frames.aerodynamic_angles(e_body, r, v, t), loop),
        "frames.body_from_eci_matrix": (
            lambda: frames.body_from_eci_matrix(alpha, zero, sigma, zero, zero, r, t),
            loop,
        ),
        "quaternion.dcm_from_quaternion": (lambda: dcm_from_quaternion(q), loop),
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--batch", type=int, default=1000)
    parser.add_argument("--repeat", type=int, default=7)
    args = parser.parse_args()
    single = cases(1)
    batch = cases(args.batch)
    n = args.batch
    print(f"| core | N = 1 wall | N = 1 CPU | N = {n} wall | N = {n} CPU | CPU per vehicle |")
    print("|---|---|---|---|---|---|")
    for name, (fn, calls) in single.items():
        wall1, cpu1 = per_call_us(fn, calls, args.repeat)
        fn_b, calls_b = batch[name]
        wallb, cpub = per_call_us(fn_b, calls_b, args.repeat)
        print(f"| {name} | {wall1:.1f} | {cpu1:.1f} | {wallb:.0f} | {cpub:.0f} | {cpub / n:.2f} |")


if __name__ == "__main__":
    main()
