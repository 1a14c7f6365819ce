"""Rates a live viewer sees: a paced `./acrv run --realtime 1.0` watched by a late subscriber,
as `ros2 topic hz` would (the topic's rate and its longest gap, by arrival time and by stamp).

    ./acrv env -- python benchmarks/live_rates.py [--seconds 30] [--domain 44]

Subscribes, 10 s into the flight, to /clock twice (reliable, and best effort as rclpy's time
source and `ros2 topic hz` do) and to /acrv/plant/state and /acrv/nav/state with the publisher's
QoS (volatile, reliable), for `--seconds` of wall time; prints a Markdown table.
"""

from __future__ import annotations

import argparse
import itertools
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any


def probe(seconds: float) -> dict[str, list[tuple[float, float]]]:
    import rclpy
    from acrv_msgs.msg import NavState, VehicleState
    from rclpy.qos import QoSProfile, ReliabilityPolicy, qos_profile_sensor_data
    from rosgraph_msgs.msg import Clock

    from acrv_gnc.nodes.lockstep import STEP_QOS
    from acrv_gnc.topics import CLOCK, NAV_STATE, PLANT_STATE

    rclpy.init()
    node = rclpy.create_node("acrv_rate_probe")
    seen: dict[str, list[tuple[float, float]]] = {}

    def track(name: str, stamp_of: Any) -> Any:
        seen[name] = []
        return lambda m: seen[name].append((time.monotonic(), stamp_of(m)))

    def header(m: Any) -> float:
        return float(m.header.stamp.sec) + 1e-9 * float(m.header.stamp.nanosec)

    def clock(m: Any) -> float:
        return float(m.clock.sec) + 1e-9 * float(m.clock.nanosec)

    reliable = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE)
    node.create_subscription(Clock, CLOCK, track("/clock (reliable)", clock), reliable)
    node.create_subscription(
        Clock, CLOCK, track("/clock (best effort)", clock), qos_profile_sensor_data
    )
    node.create_subscription(VehicleState, PLANT_STATE, track(PLANT_STATE, header), STEP_QOS)
    node.create_subscription(NavState, NAV_STATE, track(NAV_STATE, header), STEP_QOS)
    start = time.monotonic()
    while time.monotonic() - start < seconds:
        rclpy.spin_once(node, timeout_sec=0.05)
    node.destroy_node()
    rclpy.try_shutdown()
    return seen


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--seconds", type=float, default=30.0)
    parser.add_argument("--domain", type=int, default=44)
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        cmd = [sys.executable, "-m", "acrv_sim.cli", "run", "--realtime", "1.0", "--quiet"]
        cmd += ["--domain", str(args.domain), "--out", str(Path(tmp) / "run")]
        cmd += ["--set", f"termination.max_time_s={args.seconds + 40.0}"]
        run = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        try:
            time.sleep(10.0)

            os.environ["ROS_DOMAIN_ID"] = str(args.domain)
            os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
            seen = probe(args.seconds)
        finally:
            run.terminate()
            run.wait(timeout=60)
    print(
        "| topic | messages | rate by arrival (Hz) | per sim second | longest gap: arrival / stamp (ms) |"
    )
    print("|---|---|---|---|---|")
    for name, samples in seen.items():
        if len(samples) < 2:
            print(f"| {name} | {len(samples)} | - | - | - |")
            continue
        wall = samples[-1][0] - samples[0][0]
        sim = samples[-1][1] - samples[0][1]
        arrival = max(b[0] - a[0] for a, b in itertools.pairwise(samples))
        stamp = max(b[1] - a[1] for a, b in itertools.pairwise(samples))
        print(
            f"| {name} | {len(samples)} | {(len(samples) - 1) / wall:.1f} | "
            f"{(len(samples) - 1) / sim:.1f} | {arrival * 1e3:.0f} / {stamp * 1e3:.0f} |"
        )


if __name__ == "__main__":
    main()
