"""The machine's calibration for the ROS engine's speed: six bare rclpy processes in the naive
step protocol, no compute, no recorder.

    ./acrv env -- python benchmarks/step_protocol_calibration.py [--sim-time-s 582] [--runs 3]

A plant steps at 100 Hz and, every second step (a 20 ms control tick), waits for the command of
that tick; the command goes round plant -> navigation -> reference -> controller -> modulator ->
plant (five hops per tick), a guidance process answers navigation once per simulated second and
the reference uses its previous answer. Every message is a `std_msgs/Float64MultiArray` of 24
doubles (the step in the first); the processes use rclpy as its tutorials do: message objects,
`rclpy.spin` (the single-threaded executor), reliable volatile keep-last-10 QoS, the default
Fast DDS transports (with discovery kept on this host). Nothing here imports the project.

The real-time factor is simulated time / wall time from starting the six processes to the last
one's exit (start-up included, as `./acrv run` counts it). `benchmarks/run_speed.py` runs this in
the same session as the engine and quotes engine / calibration, so the ratio carries over
between machines where the absolute factor does not.
"""

from __future__ import annotations

import argparse
import os
import statistics
import subprocess
import sys
import time

PLANT_HZ = 100
TICK_STEPS = 2  # plant steps per control tick (50 Hz)
GUIDANCE_STEPS = 100  # plant steps per guidance call (1 Hz)
DOUBLES = 24
INPUT_TIMEOUT_S = 10.0
ROLES = ("plant", "navigation", "guidance", "reference", "controller", "modulator")
#: role -> the topics it reads (the plant also reads `command`)
INPUTS = {
    "navigation": ("state",),
    "guidance": ("nav",),
    "reference": ("nav", "guidance"),
    "controller": ("nav", "reference"),
    "modulator": ("torque",),
    "plant": ("command",),
}
OUTPUT = {
    "plant": "state",
    "navigation": "nav",
    "guidance": "guidance",
    "reference": "reference",
    "controller": "torque",
    "modulator": "command",
}


def guidance_step_used(k: int) -> int | None:
    """The guidance answer tick k's reference uses: the last one before this tick (none at first)."""
    if k < TICK_STEPS:
        return None
    return ((k - TICK_STEPS) // GUIDANCE_STEPS) * GUIDANCE_STEPS


def run_role(role: str, steps: int) -> int:
    """One process of the calibration graph; exit 0 after its last step, 3 on an input timeout."""
    import rclpy
    from rclpy.duration import Duration
    from rclpy.node import Node
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    from std_msgs.msg import Float64MultiArray

    qos = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)
    rclpy.init()
    node = Node(f"calibration_{role}")
    publisher = node.create_publisher(Float64MultiArray, f"/calibration/{OUTPUT[role]}", qos)
    received: dict[str, dict[int, list[float]]] = {topic: {} for topic in INPUTS[role]}
    last_tick = ((steps - 1) // TICK_STEPS) * TICK_STEPS
    state = {"next": 0, "done": False, "progress": time.monotonic()}

    def send(step: int) -> None:
        message = Float64MultiArray()
        message.data = [float(step)] + [0.5] * (DOUBLES - 1)
        publisher.publish(message)

    def needed(k: int) -> dict[str, int | None]:
        if role == "reference":
            return {"nav": k, "guidance": guidance_step_used(k)}
        return {topic: k for topic in INPUTS[role]}

    def advance() -> None:
        while not state["done"]:
            k = int(state["next"])
            wanted = needed(k)
            if any(s is not None and s not in received[t] for t, s in wanted.items()):
                return
            send(k)
            state["progress"] = time.monotonic()
            state["next"] = k + (GUIDANCE_STEPS if role == "guidance" else TICK_STEPS)
            state["done"] = state["next"] > last_tick
            for topic, s in wanted.items():
                if topic != "guidance" and s is not None:
                    received[topic].pop(s, None)

    def on_message(topic: str, message: Float64MultiArray) -> None:
        step = int(message.data[0])
        if topic == "state" and step % TICK_STEPS:
            return  # navigation runs at the control rate
        if topic == "nav" and role == "guidance" and step % GUIDANCE_STEPS:
            return
        received[topic][step] = list(message.data)
        if role != "plant":  # the plant steps in `_drive`
            advance()

    for topic in INPUTS[role]:
        node.create_subscription(
            Float64MultiArray,
            f"/calibration/{topic}",
            lambda m, topic=topic: on_message(topic, m),
            qos,
        )
    code = 0
    try:
        if role == "plant":
            code = _drive(node, rclpy, send, received["command"], steps)
        else:
            while rclpy.ok() and not state["done"]:
                rclpy.spin_once(node, timeout_sec=0.5)
                if time.monotonic() - float(state["progress"]) > INPUT_TIMEOUT_S * 3:
                    print(f"calibration {role}: timed out at step {state['next']}", file=sys.stderr)
                    code = 3
                    break
            if code == 0:  # its last output must reach the readers before the writer goes away
                publisher.wait_for_all_acked(Duration(seconds=EXIT_GRACE_S / 3))
    finally:
        node.destroy_node()
        rclpy.try_shutdown()
    return code


def _drive(node, rclpy, send, commands: dict[int, list[float]], steps: int) -> int:
    """The plant: wait for every reader, then step; wait for each tick's command."""
    readers = {"state": 1, "nav": 3, "guidance": 1, "reference": 1, "torque": 1, "command": 1}
    deadline = time.monotonic() + 60.0
    while any(node.count_subscribers(f"/calibration/{t}") < n for t, n in readers.items()) or any(
        node.count_publishers(f"/calibration/{t}") < 1 for t in readers
    ):
        rclpy.spin_once(node, timeout_sec=0.05)
        if time.monotonic() > deadline:
            print("calibration plant: graph incomplete after 60 s", file=sys.stderr)
            return 3
    time.sleep(0.5)  # let every publisher match its readers (volatile: nothing is resent)
    for k in range(steps):
        send(k)
        if k % TICK_STEPS == 0:
            waited = time.monotonic()
            while k not in commands:
                rclpy.spin_once(node, timeout_sec=0.1)
                if time.monotonic() - waited > INPUT_TIMEOUT_S:
                    print(f"calibration plant: timed out at step {k}", file=sys.stderr)
                    return 3
            commands.pop(k)
    return 0


#: how long the other processes may take to exit once the plant has (normally well under 1 s)
EXIT_GRACE_S = 15.0


def calibrate(sim_time_s: float, domain: int) -> float:
    """One calibration run: its real-time factor. A process still running `EXIT_GRACE_S` after
    the plant ended, or any process past the run's wall-time limit, is killed and the run fails
    naming it: a calibration never hangs its benchmark, nor leaves a process or a Fast DDS
    shared-memory file behind (a killed process cannot remove its own)."""
    from acrv_sim.engines import shm  # here, not at the top: the role processes stay bare rclpy

    shm_before = shm.snapshot()
    steps = round(sim_time_s * PLANT_HZ)
    env = dict(os.environ, ROS_DOMAIN_ID=str(domain), ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST")
    env.pop("FASTRTPS_DEFAULT_PROFILES_FILE", None)
    started = time.monotonic()
    limit = started + 120.0 + 10.0 * sim_time_s  # the slowest machine seen flew at 3.6x
    processes = {
        role: subprocess.Popen(
            [sys.executable, __file__, "--role", role, "--steps", str(steps)], env=env
        )
        for role in ROLES
    }
    try:
        codes = _wait_all(processes, limit)
    finally:
        for process in processes.values():
            if process.poll() is None:
                process.kill()
                process.wait()
        shm.remove_orphaned(shm_before)
    wall = time.monotonic() - started
    if any(code != 0 for code in codes.values()):
        raise SystemExit(f"calibration failed: exit codes {codes}")
    return steps / PLANT_HZ / wall


def _wait_all(processes: dict[str, subprocess.Popen], limit: float) -> dict[str, int | str]:
    """Exit codes by role ("killed: ..." for one that had to be killed)."""
    codes: dict[str, int | str] = {}
    plant_ended: float | None = None
    while len(codes) < len(processes):
        now = time.monotonic()
        for role, process in processes.items():
            if role not in codes and process.poll() is not None:
                codes[role] = process.returncode
        if "plant" in codes and plant_ended is None:
            plant_ended = now
        late = plant_ended is not None and now - plant_ended > EXIT_GRACE_S
        if late or now > limit:
            why = (
                f"still running {EXIT_GRACE_S:.0f} s after the plant ended"
                if late
                else "past the run's wall-time limit"
            )
            for role, process in processes.items():
                if role not in codes:
                    process.kill()
                    process.wait()
                    codes[role] = f"killed: {why}"
            break
        time.sleep(0.05)
    return codes


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--sim-time-s", type=float, default=582.0, help="simulated time per run")
    parser.add_argument("--runs", type=int, default=3)
    parser.add_argument("--domain", type=int, default=70)
    parser.add_argument("--role", choices=ROLES, help=argparse.SUPPRESS)
    parser.add_argument("--steps", type=int, help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.role:
        sys.exit(run_role(args.role, args.steps))
    factors = [calibrate(args.sim_time_s, args.domain + i) for i in range(args.runs)]
    runs = ", ".join(f"{f:.1f}" for f in factors)
    print(f"calibration: {statistics.median(factors):.1f}x real time (median; runs {runs})")


if __name__ == "__main__":
    main()
