"""End to end: `./acrv run` flies the nominal entry with six node processes and a recorder.

One full nominal flight with each engine (module fixtures), then short flights for determinism,
the live graph and a crashed node. Real processes, real DDS, real bags.
"""

from __future__ import annotations

import hashlib
import json
import math
import os
import signal
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import yaml
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory

from acrv_gnc.graph import NODES
from acrv_gnc.topics import (
    ALL_TOPIC_TYPES,
    CLOCK,
    PLANT_STATE,
    RCS_COMMAND,
    TOPIC_TYPES,
    recorded_topic_types,
)
from acrv_sim.recording.bag import read_raw
from acrv_sim.recording.flight_log import RUN_TOPICS, load_flight_log
from support.recorded_run import SENSOR_RUN_ARGS, sensor_run

pytestmark = pytest.mark.slow

SHORT_FLIGHT = ["--set", "termination.max_time_s=30"]
TRUTH_NAVIGATION = ("--set", "flight_software.navigation.mode=truth")


def acrv_run(
    out: Path, *args: str, domain: int | None = None, timeout: float = 1800
) -> subprocess.CompletedProcess[str]:
    """A run on a domain the runner picks and locks (or the given one)."""
    cmd = [sys.executable, "-m", "acrv_sim.cli", "run", "--out", str(out), "--quiet", *args]
    if domain is not None:
        cmd += ["--domain", str(domain)]
    return subprocess.run(cmd, capture_output=True, text=True, timeout=timeout)


def start_acrv_run(out: Path, *args: str) -> subprocess.Popen[str]:
    cmd = [sys.executable, "-m", "acrv_sim.cli", "run", "--out", str(out), *args]
    return subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)


@pytest.fixture(scope="module")
def nominal_ros(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("nominal") / "ros"
    result = acrv_run(out)
    assert result.returncode == 0, result.stderr[-3000:]
    return out


@pytest.fixture(scope="module")
def nominal_inprocess(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("nominal") / "inprocess"
    result = acrv_run(out, "--engine", "inprocess")
    assert result.returncode == 0, result.stderr[-3000:]
    return out


def summary_of(run_dir: Path) -> dict[str, Any]:
    return json.loads((run_dir / "summary.json").read_text())


def test_nominal_run_completes_and_records_every_topic(nominal_ros: Path) -> None:
    summary = summary_of(nominal_ros)
    assert summary["completed"] is True
    assert summary["engine"] == "ros"
    for name in ("config.yaml", "params.yaml", "summary.json", "bag/metadata.yaml"):
        assert (nominal_ros / name).exists(), name
    assert {p.stem for p in (nominal_ros / "logs").glob("*.log")} >= {*NODES, "recorder"}

    metadata = yaml.safe_load((nominal_ros / "bag" / "metadata.yaml").read_text())
    info = metadata["rosbag2_bagfile_information"]
    assert info["version"] == 9 and info["storage_identifier"] == "mcap"
    counts = {
        t["topic_metadata"]["name"]: t["message_count"] for t in info["topics_with_message_count"]
    }
    assert set(counts) == set(recorded_topic_types(sensors=True))  # the default navigates

    # Message counts follow each node's rate over the flight (100 Hz plant, 50 Hz chain).
    log = load_flight_log(nominal_ros)
    final_step = int(log["/acrv/plant/state"]["step"][-1])
    assert counts["/acrv/plant/state"] == final_step + 1
    control_ticks = final_step // 2 + 1
    # /clock at the control rate (the plant's clock_period_steps)
    assert counts["/clock"] == control_ticks
    for topic in (
        "/acrv/nav/state",
        "/acrv/guidance/command",
        "/acrv/attitude/reference",
        "/acrv/attitude/torque_command",
    ):
        assert counts[topic] == control_ticks, topic
    assert counts["/acrv/rcs/command"] == 2 * control_ticks
    raw_guidance = log["/acrv/guidance/command"]["bank_angle_raw_rad"]
    changes = np.count_nonzero(np.diff(raw_guidance))
    flight_time_s = final_step / 100.0
    assert changes <= flight_time_s + 1  # the raw command changes at most once a second


def test_bag_decodes_with_the_independent_mcap_reader(nominal_ros: Path) -> None:
    [mcap_file] = list((nominal_ros / "bag").glob("*.mcap"))
    seen: dict[str, int] = {}
    with mcap_file.open("rb") as stream:
        reader = make_reader(stream, decoder_factories=[DecoderFactory()])
        for _, channel, _, decoded in reader.iter_decoded_messages(topics=["/acrv/plant/state"]):
            seen[channel.topic] = seen.get(channel.topic, 0) + 1
            last = decoded
    assert seen["/acrv/plant/state"] > 1000
    assert last.altitude_m <= 7000.0


def test_summary_is_consistent_with_the_bag(nominal_ros: Path) -> None:
    summary = summary_of(nominal_ros)
    state = load_flight_log(nominal_ros)["/acrv/plant/state"]
    assert summary["peak_load_factor_g"] == pytest.approx(
        float(np.max(state["load_factor_g"])), rel=1e-12
    )
    assert summary["peak_heat_flux_kw_m2"] == pytest.approx(
        float(np.max(state["heat_flux_w_m2"])) / 1e3, rel=1e-12
    )
    assert summary["heat_load_mj_m2"] == pytest.approx(
        float(state["heat_load_j_m2"][-1]) / 1e6, rel=1e-12
    )
    # Propellant is what the plant lost (VehicleState mass), not the modulator's count.
    assert summary["propellant_kg"] == pytest.approx(
        float(state["mass_kg"][0] - state["mass_kg"][-1]), rel=1e-9
    )
    # Saturation shares from the recorded TorqueCommand against E of the paper (Eq. 53-55).
    torque = np.abs(load_flight_log(nominal_ros)["/acrv/attitude/torque_command"]["torque"])
    amplitude = np.array([800.0, 200.0, 400.0])
    for i, axis in enumerate("xyz"):
        share = float(np.mean(torque[:, i] > amplitude[i]))
        assert summary[f"torque_command_saturation_fraction_{axis}"] == pytest.approx(share)
        assert summary[f"max_torque_command_{axis}_n_m"] == pytest.approx(torque[:, i].max())


def test_inprocess_engine_flies_the_same_trajectory(
    nominal_ros: Path, nominal_inprocess: Path
) -> None:
    ros, inproc = summary_of(nominal_ros), summary_of(nominal_inprocess)
    assert inproc["engine"] == "inprocess" and inproc["completed"] is True
    assert ros["config_hash"] == inproc["config_hash"]
    skip = {"wall_time_s", "real_time_factor", "engine", "config_hash", "completed"}
    # the same numbers to the last digit: the same cores in the same order, whichever engine
    for key, value in ros.items():
        if key in skip:
            continue
        if isinstance(value, float) and math.isnan(value):
            assert math.isnan(inproc[key]), key
        else:
            assert inproc[key] == value, key


def burning_steps(run_dir: Path) -> dict[int, bool]:
    """{plant step k: the RCS burned propellant over k -> k + 1}, from the plant's own count."""
    state = load_flight_log(run_dir).topics[PLANT_STATE]
    used = np.diff(np.asarray(state["propellant_used_kg"]))
    return dict(zip(np.asarray(state["step"])[:-1].tolist(), (used > 0).tolist(), strict=True))


def firing_commands(run_dir: Path) -> dict[int, bool]:
    """{step: some thruster on} of the modulator's recorded commands."""
    command = load_flight_log(run_dir).topics[RCS_COMMAND]
    on = np.asarray(command["thruster_on"]).any(axis=1)
    return dict(zip(np.asarray(command["step"]).tolist(), on.tolist(), strict=True))


def test_the_plant_burns_what_the_modulator_commanded_one_frame_earlier(nominal_ros: Path) -> None:
    """The default, a flight computer's frame: what the flight software computes at tick k burns
    from step k + 2 on (one 20 ms frame later; nothing burns in the first frame)."""
    burned, commanded = burning_steps(nominal_ros), firing_commands(nominal_ros)
    assert sum(burned.values()) > 100  # the flight fires
    assert not burned[0] and not burned[1]
    assert all(burned[k] == commanded[k - 2] for k in burned if k >= 2)


def test_the_papers_chain_burns_on_the_commanded_step_in_both_engines_alike(
    tmp_path: Path,
) -> None:
    """`rates.actuation_delay_ticks = 0`, the paper's zero-latency chain: the thrusters commanded
    for step k burn over step k, and both engines give the same summary."""
    flight = ["--set", "termination.max_time_s=40", "--set", "rates.actuation_delay_ticks=0"]
    ros, inproc = tmp_path / "ros", tmp_path / "inprocess"
    for out, engine in ((ros, "ros"), (inproc, "inprocess")):
        result = acrv_run(out, *flight, "--engine", engine)
        assert result.returncode == 0, result.stderr[-3000:]
    burned, commanded = burning_steps(ros), firing_commands(ros)
    assert sum(burned.values()) > 10
    assert all(burned[k] == commanded[k] for k in burned)
    a, b = summary_of(ros), summary_of(inproc)
    skip = {"wall_time_s", "real_time_factor", "engine"}
    assert {k: v for k, v in a.items() if k not in skip} == {
        k: v for k, v in b.items() if k not in skip
    }


def _topic_payloads(run_dir: Path) -> dict[str, list[tuple[int, bytes]]]:
    return read_raw(run_dir / "bag", list(ALL_TOPIC_TYPES))


@pytest.mark.parametrize("navigation", ["truth", "ins_gnss"])
def test_two_ros_runs_with_the_same_seed_give_identical_bags(
    navigation: str, tmp_path: Path, tmp_path_factory: pytest.TempPathFactory
) -> None:
    """Byte for byte: the same messages in the same order and chunks, the same metadata.yaml
    (docs/design.md, Byte-identical bags); in the sensor mode with the sensor topics, whose GNSS
    samples are stamped with their epoch and sent 0.1 s later."""
    sensors = navigation == "ins_gnss"
    first, second = tmp_path / "a", tmp_path / "b"
    if sensors:
        first = sensor_run(tmp_path_factory)  # SENSOR_RUN_ARGS: the same 5 s, seed 7
    for out in (second,) if sensors else (first, second):
        args = (
            SENSOR_RUN_ARGS
            if sensors
            else (*TRUTH_NAVIGATION, "--set", "termination.max_time_s=5", "--seed", "7")
        )
        result = acrv_run(out, *args)
        assert result.returncode == 0, result.stderr[-3000:]
    recorded = _topic_payloads(first)
    expected = recorded_topic_types(sensors)
    assert {topic for topic, messages in recorded.items() if messages} == set(expected)
    files = sorted(p.name for p in (first / "bag").iterdir())
    assert files == ["bag.mcap", "metadata.yaml"]
    for name in files:
        digests = [
            hashlib.sha256((out / "bag" / name).read_bytes()).hexdigest() for out in (first, second)
        ]
        assert digests[0] == digests[1], name


@pytest.mark.parametrize("actuation_delay_ticks", [0, 1])
def test_first_run_on_a_cold_compile_cache_flies(
    tmp_path: Path, actuation_delay_ticks: int
) -> None:
    """A fresh machine's first `./acrv run`: every process compiles its numba kernels on its
    first tick (seconds each, on two shared cores), which must not count against the input
    timeout (here 2 s, shorter than any process's compile); with the frame delay the first round
    trip is one tick longer."""
    cache = tmp_path / "numba-cache"
    env = {**os.environ, "NUMBA_CACHE_DIR": str(cache)}
    cmd = [sys.executable, "-m", "acrv_sim.cli", "run", "--out", str(tmp_path / "run"), "--quiet",
           "--set", "termination.max_time_s=2", "--input-timeout", "2",
           "--set", f"rates.actuation_delay_ticks={actuation_delay_ticks}"]  # fmt: skip
    result = subprocess.run(cmd, capture_output=True, text=True, timeout=600, env=env)
    assert result.returncode == 0, result.stderr[-3000:]
    # the kernels were compiled by this run's processes, not read from an earlier cache
    assert any(cache.rglob("*.nbi"))
    summary = json.loads((tmp_path / "run" / "summary.json").read_text())
    assert summary["sim_time_s"] == pytest.approx(2.0)


def test_bad_config_fails_before_any_process_starts(tmp_path: Path) -> None:
    result = acrv_run(tmp_path / "bad", "--set", "vehicle.mass_kg=-5")
    assert result.returncode == 2
    assert "vehicle.mass_kg" in result.stderr
    assert not (tmp_path / "bad" / "logs").exists()


def _wait_for_progress(process: subprocess.Popen[str], timeout_s: float = 120.0) -> int:
    """Read the run's stderr up to its first progress line; the ROS_DOMAIN_ID it picked."""
    assert process.stderr is not None
    deadline = time.monotonic() + timeout_s
    domain = -1
    while time.monotonic() < deadline:
        line = process.stderr.readline()
        if "ROS_DOMAIN_ID=" in line:
            domain = int(line.split("ROS_DOMAIN_ID=")[1].split()[0])
        if "altitude" in line:
            return domain
        if process.poll() is not None:
            pytest.fail(f"run ended early: {process.stderr.read()[-2000:]}")
    pytest.fail("no progress from the run")


def test_live_graph_has_six_nodes_with_their_topics(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    import rclpy

    run = start_acrv_run(
        tmp_path / "live", "--set", "termination.max_time_s=120", "--realtime", "2.0"
    )
    context = rclpy.Context()
    try:
        domain = _wait_for_progress(run)
        monkeypatch.setenv("ROS_DOMAIN_ID", str(domain))
        monkeypatch.setenv("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
        rclpy.init(context=context)
        node = rclpy.create_node("acrv_graph_probe", context=context)
        executor = rclpy.executors.SingleThreadedExecutor(context=context)
        executor.add_node(node)
        # Discovery is eventual: the graph may list a node before all its endpoints.
        # Poll until the whole expected graph is seen (or 20 s pass), then assert it.
        deadline = time.monotonic() + 20
        problems = _graph_problems(node)
        while time.monotonic() < deadline and problems:
            executor.spin_once(timeout_sec=0.2)
            problems = _graph_problems(node)
        assert not problems, problems
        pids = _node_pids(tmp_path / "live")
        assert len(set(pids.values())) >= 6
        # loopback only (no --network): no node listens on another address (acrv_sim.engines.dds)
        addresses = _udp_addresses(set(pids.values()))
        assert addresses and addresses <= {"127.0.0.1"}, addresses
        # a late `ros2 topic echo` (it adopts the publisher's QoS) starts at the current step
        lag_s = _late_echo_lag_s(node, executor, PLANT_STATE)
        assert lag_s <= 1.0, f"the first sample a late reader got is {lag_s:.1f} s of sim time old"
    finally:
        rclpy.try_shutdown(context=context)
        run.send_signal(signal.SIGINT)
        run.communicate(timeout=120)
    assert run.returncode == 130
    assert (tmp_path / "live" / "summary.json").exists()
    assert json.loads((tmp_path / "live" / "summary.json").read_text())["completed"] is False


_WIRING = {
    "plant": ({"/acrv/plant/state", "/clock"}, {"/acrv/rcs/command"}),
    "navigation": ({"/acrv/nav/state"}, {"/acrv/plant/state"}),
    "guidance": ({"/acrv/guidance/command"}, {"/acrv/nav/state"}),
    "reference": (
        {"/acrv/attitude/reference"},
        {"/acrv/nav/state", "/acrv/guidance/command"},
    ),
    "attitude_controller": (
        {"/acrv/attitude/torque_command"},
        {"/acrv/nav/state", "/acrv/attitude/reference"},
    ),
    "modulator": ({"/acrv/rcs/command"}, {"/acrv/attitude/torque_command"}),
}
"""Per node (namespace /acrv): the topics it must publish and subscribe to."""


def _graph_problems(node: Any) -> list[str]:
    """What the live graph seen by ``node`` lacks against the six-node design; empty if nothing."""
    problems: list[str] = []
    names = {n for n, ns in node.get_node_names_and_namespaces() if ns == "/acrv"}
    problems += [f"node {name} missing" for name in sorted(set(NODES) - names)]
    topics = dict(node.get_topic_names_and_types())
    for topic, msgtype in TOPIC_TYPES.items():
        if msgtype not in topics.get(topic, []):
            problems.append(f"topic {topic} ({msgtype}) missing")
    for name, (publishes, subscribes) in _WIRING.items():
        if name not in names:
            continue
        pubs = {t for t, _ in node.get_publisher_names_and_types_by_node(name, "/acrv")}
        subs = {t for t, _ in node.get_subscriber_names_and_types_by_node(name, "/acrv")}
        problems += [f"{name} does not publish {t}" for t in sorted(publishes - pubs)]
        problems += [f"{name} does not subscribe to {t}" for t in sorted(subscribes - subs)]
    return problems


def _late_echo_lag_s(node: Any, executor: Any, topic: str, timeout_s: float = 20.0) -> float:
    """Sim time between the first `topic` sample a late subscriber with the publisher's
    reliability and durability receives (what `ros2 topic echo` does) and the first /clock it
    receives: how stale the echo's first line is."""
    from acrv_msgs.msg import VehicleState
    from rclpy.qos import QoSProfile, qos_profile_sensor_data
    from rosgraph_msgs.msg import Clock as ClockMsg

    offered = node.get_publishers_info_by_topic(topic)[0].qos_profile
    qos = QoSProfile(depth=10, reliability=offered.reliability, durability=offered.durability)
    first: dict[str, float] = {}

    def stamp_s(stamp: Any) -> float:
        return float(stamp.sec) + 1e-9 * float(stamp.nanosec)

    node.create_subscription(
        VehicleState, topic, lambda m: first.setdefault("state", stamp_s(m.header.stamp)), qos
    )
    node.create_subscription(
        ClockMsg, CLOCK, lambda m: first.setdefault("clock", stamp_s(m.clock)),
        qos_profile_sensor_data,
    )  # fmt: skip
    deadline = time.monotonic() + timeout_s
    while len(first) < 2 and time.monotonic() < deadline:
        executor.spin_once(timeout_sec=0.1)
    assert len(first) == 2, f"no {topic} or /clock within {timeout_s} s: {first}"
    return first["clock"] - first["state"]


def _udp_addresses(pids: set[int]) -> set[str]:
    """The local addresses of the UDP sockets (IPv4 and IPv6) the processes `pids` hold."""
    inodes: set[str] = set()
    for pid in pids:
        for fd in Path(f"/proc/{pid}/fd").iterdir():
            try:
                target = os.readlink(fd)
            except OSError:
                continue
            if target.startswith("socket:["):
                inodes.add(target[8:-1])
    addresses: set[str] = set()
    for table in ("/proc/net/udp", "/proc/net/udp6"):
        for line in Path(table).read_text().splitlines()[1:]:
            fields = line.split()
            if fields[9] not in inodes:
                continue
            hex_address = fields[1].split(":")[0]
            if len(hex_address) == 8:  # IPv4, little-endian
                addresses.add(".".join(str(int(hex_address[i : i + 2], 16)) for i in (6, 4, 2, 0)))
            else:
                addresses.add(f"ipv6:{hex_address}")
    return addresses


def _node_pids(run_dir: Path) -> dict[str, int]:
    """PIDs of the run's node processes, from /proc (each node is its own OS process)."""
    pids: dict[str, int] = {}
    executables = {exe: name for name, (_, exe) in NODES.items()}
    for proc in Path("/proc").iterdir():
        if not proc.name.isdigit():
            continue
        try:
            cmdline = (proc / "cmdline").read_bytes().split(b"\0")
        except OSError:
            continue
        args = [c.decode(errors="replace") for c in cmdline]
        if not any(str(run_dir.resolve()) in a for a in args):
            continue
        for arg in args:
            name = executables.get(os.path.basename(arg))
            if name:
                pids[name] = int(proc.name)
    return pids


def test_killing_a_node_ends_the_run_naming_it_and_keeps_the_bag(tmp_path: Path) -> None:
    out = tmp_path / "killed"
    run = start_acrv_run(out, "--set", "termination.max_time_s=300", "--realtime", "5.0")
    try:
        _wait_for_progress(run)
        pids = _node_pids(out)
        os.kill(pids["navigation"], signal.SIGKILL)
        _, stderr = run.communicate(timeout=180)
    finally:
        if run.poll() is None:
            run.kill()
    assert run.returncode == 1
    assert "failed: node navigation killed by SIGKILL" in stderr
    log = load_flight_log(out)
    assert len(log["/acrv/plant/state"]["step"]) > 0


def test_bag_repair_of_a_cut_off_bag(nominal_ros: Path, tmp_path: Path) -> None:
    """A bag cut off mid-file (its writer SIGKILLed) is rebuilt: every whole chunk is kept, the
    repaired bag opens in rosbags' AnyReader with consistent metadata.yaml."""
    from rosbags.highlevel import AnyReader

    from acrv_sim.recording.bag_repair import is_complete, repair_bag

    [original] = list((nominal_ros / "bag").glob("*.mcap"))
    bag = tmp_path / "bag"
    bag.mkdir()
    data = original.read_bytes()
    (bag / original.name).write_bytes(data[: len(data) * 3 // 5])
    assert not is_complete(bag)
    result = repair_bag(tmp_path)
    assert result.truncated
    assert is_complete(bag)
    full = read_raw(nominal_ros / "bag", list(TOPIC_TYPES))
    cut = read_raw(bag, list(TOPIC_TYPES))
    for topic in TOPIC_TYPES:
        assert 0 < len(cut[topic]) < len(full[topic]), topic
        assert cut[topic] == full[topic][: len(cut[topic])], topic  # a prefix, byte for byte
    with AnyReader([bag]) as reader:
        assert reader.message_count == result.messages
        counts = {c.topic: c.msgcount for c in reader.connections}
        qos = {c.topic: c.ext.offered_qos_profiles for c in reader.connections}
    assert counts == result.counts
    metadata = yaml.safe_load((bag / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    assert metadata["version"] == 9
    assert qos["/acrv/plant/state"][0].depth == 5000


def test_the_sensor_mode_flies_alike_in_both_engines(tmp_path: Path) -> None:
    """ins_gnss navigation over 30 s (IMU every step, GNSS fixes at 1 Hz): the ROS graph, with
    its Imu / NavSatFix / TwistWithCovarianceStamped topics, and the in-process engine give the
    same summary to the last digit, and the recorded NavState carries the filter."""
    sensor_mode = [*SHORT_FLIGHT, "--set", "flight_software.navigation.mode=ins_gnss"]
    ros_run = acrv_run(tmp_path / "ros", *sensor_mode)
    assert ros_run.returncode == 0, ros_run.stderr[-3000:]
    inproc_run = acrv_run(tmp_path / "inprocess", "--engine", "inprocess", *sensor_mode)
    assert inproc_run.returncode == 0, inproc_run.stderr[-3000:]
    ros, inproc = summary_of(tmp_path / "ros"), summary_of(tmp_path / "inprocess")
    skip = {"wall_time_s", "real_time_factor", "engine", "config_hash", "completed"}
    for key, value in ros.items():
        if key not in skip and not (isinstance(value, float) and math.isnan(value)):
            assert inproc[key] == value, key
    log = load_flight_log(tmp_path / "ros", RUN_TOPICS)
    # the bag holds the sensor topics: an Imu per plant state, a fix per epoch released (1 Hz)
    assert len(log["/acrv/sensors/imu"]["time_s"]) == len(log[PLANT_STATE]["time_s"])
    assert len(log["/acrv/sensors/gnss/fix"]["time_s"]) == 30  # epochs 0..29 s, released +0.1 s
    assert len(log["/acrv/sensors/gnss/velocity"]["time_s"]) == 30
    nav = log.topics["/acrv/nav/state"]
    assert np.all(np.asarray(nav["specific_force_valid"])[1:])
    assert 25 <= int(np.count_nonzero(nav["gnss_fix_used"])) <= 31  # 1 Hz over 30 s
    sigma = np.asarray(nav["error_sigma"])
    assert sigma[-1, 0] < sigma[0, 0]  # GNSS brings the 100 m uplink uncertainty down
