"""What one message costs on this machine, and what the step protocol's graph therefore costs per
control tick, against the calibration's graph (`step_protocol_calibration.py`).

    ./acrv env -- python benchmarks/dds_message_cost.py [--messages 5000]

Measured, over the run's own DDS profile (loopback, shared memory) and the step topics' QoS:
the CPU time (every thread of the process) per published sample, with one reader and with two,
and per received sample for a reader spun by rclpy's events executor with a raw callback (how
the flight-software nodes and the plant read) and for a reader that takes its samples every
5 ms without an executor (how the recorder reads). Samples are VehicleState-sized and one
millisecond apart, so each is its own wake-up, as on the step chain; the publisher's own
sleep is measured and subtracted.

Then the model: per 20 ms control tick, how many samples each graph publishes and delivers
(the acrv graph from `acrv_gnc.graph.READERS` and the rates; the calibration graph from its
script), times the measured costs. This is why the ROS engine's speed is bound by the number of
deliveries per tick, not by the flight software's compute.
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

PERIOD_S = 0.001  # between published samples
NAIVE_QOS = 10  # the calibration's: reliable, volatile, keep last 10


def role_publisher(count: int, readers: int, naive: bool) -> None:
    import rclpy
    from acrv_msgs.msg import VehicleState
    from rclpy.experimental import EventsExecutor
    from rclpy.serialization import serialize_message
    from std_msgs.msg import Float64MultiArray

    from acrv_gnc.nodes.lockstep import STEP_QOS

    rclpy.init()
    node = rclpy.create_node(f"cost_pub_{os.getpid()}", start_parameter_services=False)
    if naive:
        publisher = node.create_publisher(Float64MultiArray, "/cost/naive", NAIVE_QOS)
    else:
        publisher = node.create_publisher(VehicleState, "/cost/state", STEP_QOS)
    executor = EventsExecutor()
    executor.add_node(node)
    deadline = time.monotonic() + 60.0
    while publisher.get_subscription_count() < readers and time.monotonic() < deadline:
        executor.spin_once(timeout_sec=0.05)
    time.sleep(1.0)
    raw = serialize_message(VehicleState())
    cpu = time.process_time()
    for _ in range(count):
        time.sleep(PERIOD_S)
    sleep_cpu = time.process_time() - cpu
    cpu = time.process_time()
    for step in range(count):
        if naive:  # as the calibration sends: a message object of 24 doubles
            message = Float64MultiArray()
            message.data = [float(step)] + [0.5] * 23
            publisher.publish(message)
        else:
            publisher.publish(raw)
        time.sleep(PERIOD_S)
    publish_cpu = time.process_time() - cpu - sleep_cpu
    print(f"{publish_cpu / count * 1e6:.1f}", flush=True)
    publisher.wait_for_all_acked()
    node.destroy_node()
    rclpy.try_shutdown()


def role_reader(count: int, kind: str) -> None:
    import rclpy
    from acrv_msgs.msg import VehicleState
    from rclpy.experimental import EventsExecutor
    from std_msgs.msg import Float64MultiArray

    from acrv_gnc.nodes.lockstep import STEP_QOS

    rclpy.init()
    node = rclpy.create_node(f"cost_{kind}_{os.getpid()}", start_parameter_services=False)
    received = {"n": 0, "cpu": 0.0}

    def on_sample(_raw: bytes) -> None:
        if received["n"] == 0:
            received["cpu"] = time.process_time()
        received["n"] += 1

    deadline = time.monotonic() + 120.0
    if kind == "naive":  # as the calibration reads: message objects, rclpy.spin_once
        node.create_subscription(Float64MultiArray, "/cost/naive", on_sample, NAIVE_QOS)
        while received["n"] < count and time.monotonic() < deadline:
            rclpy.spin_once(node, timeout_sec=0.1)
        return _report(node, received)
    subscription = node.create_subscription(
        VehicleState, "/cost/state", on_sample, STEP_QOS, raw=True
    )
    if kind == "events":
        executor = EventsExecutor()
        executor.add_node(node)
        while received["n"] < count and time.monotonic() < deadline:
            executor.spin_once(timeout_sec=0.1)
    else:
        while received["n"] < count and time.monotonic() < deadline:
            while (taken := subscription.handle.take_message(VehicleState, True)) is not None:
                on_sample(taken[0])
            time.sleep(0.005)
    _report(node, received)


def _report(node: Any, received: dict[str, float]) -> None:
    import rclpy

    cpu = time.process_time() - received["cpu"]
    print(f"{cpu / max(1, received['n'] - 1) * 1e6:.1f}", flush=True)
    node.destroy_node()
    rclpy.try_shutdown()


def measure(
    count: int, readers: list[str], domain: int, env: dict[str, str], naive: bool = False
) -> list[float]:
    """[CPU us per publish, CPU us per received sample of each reader]."""
    env = dict(env, ROS_DOMAIN_ID=str(domain))
    me = [sys.executable, __file__, "--messages", str(count)] + (["--naive"] if naive else [])
    reading = [
        subprocess.Popen([*me, "--role", kind], env=env, stdout=subprocess.PIPE, text=True)
        for kind in readers
    ]
    time.sleep(1.0)
    publishing = subprocess.Popen(
        [*me, "--role", "publisher", "--readers", str(len(readers))],
        env=env,
        stdout=subprocess.PIPE,
        text=True,
    )
    processes = [publishing, *reading]
    try:
        outputs = [p.communicate(timeout=180)[0] for p in processes]
    finally:
        for p in processes:
            if p.poll() is None:
                p.kill()
                p.wait()
    if any(p.returncode for p in processes):
        raise SystemExit(f"a measuring process failed: {[p.returncode for p in processes]}")
    return [float(out.strip().splitlines()[-1]) for out in outputs]


def graph_per_tick() -> dict[str, dict[str, float]]:
    """Per 20 ms control tick: samples published, delivered to a node, delivered to the recorder
    (acrv graph) or to a node (calibration graph)."""
    from acrv_gnc.graph import READERS, RUN_GRAPH
    from acrv_gnc.schedule import Rates
    from acrv_gnc.topics import (
        ATTITUDE_REFERENCE,
        CLOCK,
        GUIDANCE_COMMAND,
        NAV_STATE,
        PLANT_STATE,
        RCS_COMMAND,
        TORQUE_COMMAND,
    )

    rates = Rates()
    tick_s = rates.control_period_steps / rates.plant_hz
    clock_period_steps = 2  # the plant's default clock_period_steps
    topic_hz = {
        PLANT_STATE: rates.plant_hz,
        CLOCK: rates.plant_hz / clock_period_steps,
        NAV_STATE: rates.navigation_hz,
        GUIDANCE_COMMAND: rates.reference_hz,  # the shaped command, every control tick
        ATTITUDE_REFERENCE: rates.reference_hz,
        TORQUE_COMMAND: rates.attitude_hz,
        RCS_COMMAND: rates.modulator_hz,
    }
    acrv = {"published": 0.0, "to a node": 0.0, "to the recorder": 0.0}
    for topic, hz in topic_hz.items():
        per_tick = hz * tick_s
        readers = [r for r in READERS[topic] if r in RUN_GRAPH]
        acrv["published"] += per_tick
        acrv["to the recorder"] += per_tick * readers.count("recorder")
        acrv["to a node"] += per_tick * (len(readers) - readers.count("recorder"))
    # step_protocol_calibration.py: plant 100 Hz -> navigation (50 Hz) -> guidance (1 Hz),
    # reference, controller; reference -> controller -> modulator -> plant, one command a tick
    guidance_per_tick = 1.0 * tick_s
    calibration = {
        "published": 2 + 1 + guidance_per_tick + 1 + 1 + 1,
        "to a node": 2 + 3 + guidance_per_tick + 1 + 1 + 1,
        "to the recorder": 0.0,
    }
    return {"acrv graph": acrv, "calibration graph": calibration}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--messages", type=int, default=5000)
    parser.add_argument("--domain", type=int, default=80)
    parser.add_argument(
        "--role", choices=("publisher", "events", "take", "naive"), help=argparse.SUPPRESS
    )
    parser.add_argument("--readers", type=int, default=1, help=argparse.SUPPRESS)
    parser.add_argument("--naive", action="store_true", help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.role == "publisher":
        role_publisher(args.messages, args.readers, args.naive)
        return
    if args.role:
        role_reader(args.messages, args.role)
        return
    from acrv_sim.engines.dds import dds_environment

    with tempfile.TemporaryDirectory() as tmp:
        env = dds_environment(args.domain, network=False, profile_dir=Path(tmp))
        one = measure(args.messages, ["events"], args.domain, env)
        two = measure(args.messages, ["events", "take"], args.domain + 1, env)
        naive = measure(args.messages, ["naive", "naive"], args.domain + 2, env, naive=True)
    # (publish, one reader; each further reader; received by a node; by the recorder)
    costs = {
        "acrv graph": (one[0], two[0] - one[0], (one[1] + two[1]) / 2, two[2]),
        "calibration graph": (naive[0], 0.0, (naive[1] + naive[2]) / 2, 0.0),
    }
    acrv, calibration = costs["acrv graph"], costs["calibration graph"]
    print("| sample | CPU per sample (us) |")
    print("|---|---|")
    print(f"| published (acrv: CDR bytes), one reader | {acrv[0]:.0f} |")
    print(f"| published (acrv), two readers | {acrv[0] + acrv[1]:.0f} |")
    print(f"| received by an acrv node (events executor, raw callback) | {acrv[2]:.0f} |")
    print(f"| received by the recorder (taken every 5 ms) | {acrv[3]:.0f} |")
    print(
        f"| published as the calibration does (message object), two readers | {calibration[0]:.0f} |"
    )
    print(
        f"| received as the calibration does (message object, rclpy.spin_once) | {calibration[2]:.0f} |"
    )
    print()
    print("| per 20 ms tick | published | to a node | to the recorder | messaging CPU (ms) |")
    print("|---|---|---|---|---|")
    cost = {}
    for name, counts in graph_per_tick().items():
        publish_us, per_reader_us, node_us, recorder_us = costs[name]
        deliveries = counts["to a node"] + counts["to the recorder"]
        extra_readers = deliveries - counts["published"]
        ms = (
            counts["published"] * publish_us
            + max(0.0, extra_readers) * per_reader_us
            + counts["to a node"] * node_us
            + counts["to the recorder"] * recorder_us
        ) / 1000
        cost[name] = ms
        print(
            f"| {name} | {counts['published']:.2f} | {counts['to a node']:.2f} | "
            f"{counts['to the recorder']:.2f} | {ms:.2f} |"
        )
    ratio = cost["acrv graph"] / cost["calibration graph"]
    print(f"\nacrv graph / calibration graph, messaging CPU per tick: {ratio:.2f}")


if __name__ == "__main__":
    main()
