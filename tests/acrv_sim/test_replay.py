"""`./acrv replay`: bag -> ROS 2 -> bag round trip, --fsw regression replay, errors, options.

Real processes and real bags: one short recorded run (shared), replayed at full speed into the
recorder node running as another process on its own ROS_DOMAIN_ID, and regression-replayed
through freshly started flight-software nodes.
"""

from __future__ import annotations

import json
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest
from rclpy.qos import DurabilityPolicy, HistoryPolicy, ReliabilityPolicy
from rclpy.serialization import deserialize_message
from rosbags.interfaces import QosDurability, QosReliability
from rosbags.rosbag2 import Reader, StoragePlugin, Writer
from rosbags.typesys import Stores, get_types_from_msg, get_typestore
from rosgraph_msgs.msg import Clock

from acrv_gnc.nodes.lockstep import STEP_QOS
from acrv_gnc.topics import (
    ALL_TOPIC_TYPES,
    CLOCK,
    NAV_STATE,
    PLANT_STATE,
    SENSOR_TOPIC_TYPES,
    TOPIC_TYPES,
    TORQUE_COMMAND,
)
from acrv_sim.engines.runner import executable_path
from acrv_sim.recording.bag import BagWriter, TopicSpec, bag_qos, read_raw
from acrv_sim.recording.fsw_replay import compare_topic, first_field_difference, format_comparison
from acrv_sim.recording.replay import (
    AckThrottle,
    BagPlayer,
    BagTopic,
    Pacer,
    ReplayError,
    ReplayOptions,
    bag_topics,
    clock_cdr,
    rclpy_qos,
    resolve_message_class,
    window_ns,
)
from support.recorded_run import acrv, sensor_run, short_run
from support.ros import fresh_domain_id, ros_env

FSW_TOPICS = 5


@pytest.fixture(scope="module")
def recorded(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return short_run(tmp_path_factory)


class Recorder:
    """The recorder node as another process, writing what it receives to `bag`."""

    def __init__(self, bag: Path, domain: int, *, sensors: bool = False) -> None:
        cmd = [
            sys.executable,
            str(executable_path("acrv_sim", "recorder_node")),
            "--ros-args",
            "-p",
            f"bag_path:={bag}",
            "-p",
            f"sensors:={str(sensors).lower()}",
        ]
        self.bag = bag
        self.process = subprocess.Popen(
            cmd, env=ros_env(domain), stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True
        )
        assert self.process.stdout is not None
        line = self.process.stdout.readline()
        assert json.loads(line).get("ready"), line
        # keep reading its progress lines: a full pipe would block the recorder's callbacks
        self.lines: list[str] = []
        threading.Thread(target=self._drain, daemon=True).start()

    def _drain(self) -> None:
        assert self.process.stdout is not None
        for line in self.process.stdout:
            self.lines.append(line)

    def stop(self) -> None:
        self.process.send_signal(signal.SIGINT)
        self.process.wait(timeout=60)
        assert self.process.returncode == 0


def replay_into_recorder(
    source: Path, out: Path, *args: str, sensors: bool = False
) -> subprocess.CompletedProcess[str]:
    domain = fresh_domain_id()
    recorder = Recorder(out, domain, sensors=sensors)
    try:
        result = acrv(
            "replay", str(source), "--domain", str(domain), "--wait-subscribers", "1", *args
        )
    finally:
        recorder.stop()
    return result


# -- replay round trip ----------------------------------------------------------------------------


@pytest.mark.slow
def test_full_speed_replay_reproduces_every_message(recorded: Path, tmp_path: Path) -> None:
    result = replay_into_recorder(recorded, tmp_path / "again", "--rate", "0")
    assert result.returncode == 0, result.stderr[-3000:]
    original = read_raw(recorded / "bag", list(TOPIC_TYPES))
    again = read_raw(tmp_path / "again", list(TOPIC_TYPES))
    for topic in TOPIC_TYPES:
        assert original[topic], topic
        # same sequence of (sim-time stamp, CDR payload), message for message
        assert again[topic] == original[topic], topic


@pytest.mark.slow
def test_full_speed_replay_of_a_sensor_mode_bag_reproduces_the_sensor_topics(
    tmp_path_factory: pytest.TempPathFactory, tmp_path: Path
) -> None:
    """The player knows the sensor topics' standard types: an ins_gnss bag goes out whole."""
    run = sensor_run(tmp_path_factory)
    result = replay_into_recorder(run, tmp_path / "again", "--rate", "0", sensors=True)
    assert result.returncode == 0, result.stderr[-3000:]
    original = read_raw(run / "bag", list(ALL_TOPIC_TYPES))
    again = read_raw(tmp_path / "again", list(ALL_TOPIC_TYPES))
    for topic in ALL_TOPIC_TYPES:
        assert original[topic] and again[topic] == original[topic], topic


@pytest.mark.slow
def test_replay_of_a_bag_without_clock_synthesizes_clock(recorded: Path, tmp_path: Path) -> None:
    """Any rosbag2 MCAP bag of these types: here one topic, depth-1000 QoS, no /clock."""
    source = tmp_path / "nav_only"
    nav = read_raw(recorded / "bag", [NAV_STATE])[NAV_STATE]
    writer = BagWriter(
        source,
        [
            TopicSpec(
                NAV_STATE,
                TOPIC_TYPES[NAV_STATE],
                bag_qos(reliable=True, transient_local=True, depth=1000),
            )
        ],
    )
    for timestamp, data in nav:
        writer.write(NAV_STATE, timestamp, data)
    writer.close()
    result = replay_into_recorder(source, tmp_path / "again", "--rate", "0")
    assert result.returncode == 0, result.stderr[-3000:]
    again = read_raw(tmp_path / "again", [NAV_STATE, CLOCK])
    assert again[NAV_STATE] == nav
    clocks = [deserialize_message(data, Clock).clock for _, data in again[CLOCK]]
    assert [c.sec * 1_000_000_000 + c.nanosec for c in clocks] == [t for t, _ in nav]


@pytest.mark.slow
def _list_parameters(domain: int, node_name: str, timeout_s: float) -> list[str]:
    """What `ros2 param list NODE` asks: the node's list_parameters service, from a client on
    `domain` (localhost discovery, as a ros2 CLI user on this machine)."""
    import os

    import rclpy
    from rcl_interfaces.srv import ListParameters

    previous = os.environ.get("ROS_AUTOMATIC_DISCOVERY_RANGE")
    os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
    context = rclpy.Context()
    rclpy.init(context=context, domain_id=domain)
    try:
        node = rclpy.create_node("acrv_param_probe", context=context)
        client = node.create_client(ListParameters, f"{node_name}/list_parameters")
        executor = rclpy.executors.SingleThreadedExecutor(context=context)
        executor.add_node(node)
        deadline = time.monotonic() + timeout_s
        while not client.service_is_ready() and time.monotonic() < deadline:
            executor.spin_once(timeout_sec=0.1)
        future = client.call_async(ListParameters.Request())
        while not future.done() and time.monotonic() < deadline:
            executor.spin_once(timeout_sec=0.1)
        return list(future.result().result.names) if future.done() else []
    finally:
        rclpy.try_shutdown(context=context)
        if previous is None:
            os.environ.pop("ROS_AUTOMATIC_DISCOVERY_RANGE", None)
        else:
            os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = previous


def test_ctrl_c_stops_cleanly_and_loop_repeats(recorded: Path) -> None:
    domain = fresh_domain_id()
    cmd = [sys.executable, "-m", "acrv_sim.cli", "replay", str(recorded), "--domain", str(domain)]
    cmd += ["--rate", "0", "--loop", "--topics", NAV_STATE, "--start", "0", "--end", "1"]
    process = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    started = time.monotonic()
    # while it publishes, the player answers its parameter services (`ros2 param list`)
    names = _list_parameters(domain, "/acrv/bag_player", timeout_s=30.0)
    time.sleep(max(0.0, 6.0 - (time.monotonic() - started)))
    process.send_signal(signal.SIGINT)
    _, stderr = process.communicate(timeout=30)
    assert "use_sim_time" in names, names
    assert process.returncode == 130, stderr[-2000:]
    assert "interrupted" in stderr
    # 51 nav messages lie in [0, 1] s: several passes went out before Ctrl-C
    published = int(stderr.split(f"{NAV_STATE} ")[-1].split(",")[0])
    assert published > 51, stderr[-2000:]


# -- --fsw regression replay ----------------------------------------------------------------------


@pytest.fixture(scope="module")
def fsw_replays(
    recorded: Path, tmp_path_factory: pytest.TempPathFactory
) -> dict[str, tuple[subprocess.CompletedProcess[str], Path]]:
    """The unchanged and the changed-gain regression replays, run side by side."""
    base = tmp_path_factory.mktemp("fsw")
    variants = {
        "unchanged": [],
        "epsilon": ["--set", "flight_software.attitude_controller.epsilon=0.002"],
    }
    processes = {}
    for name, extra in variants.items():
        cmd = [sys.executable, "-m", "acrv_sim.cli", "replay", str(recorded), "--fsw", "--quiet"]
        cmd += ["--out", str(base / name), "--domain", str(fresh_domain_id()), *extra]
        processes[name] = subprocess.Popen(
            cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True
        )
    results = {}
    for name, process in processes.items():
        stdout, stderr = process.communicate(timeout=600)
        results[name] = (
            subprocess.CompletedProcess(process.args, process.returncode, stdout, stderr),
            base / name,
        )
    return results


@pytest.mark.slow
def test_fsw_replay_of_unchanged_system_is_exact(recorded: Path, fsw_replays: dict) -> None:
    result, out = fsw_replays["unchanged"]
    assert result.returncode == 0, result.stdout + result.stderr[-3000:]
    original = read_raw(recorded / "bag", list(TOPIC_TYPES))
    expected = sum(len(original[t]) for t in TOPIC_TYPES if t not in (PLANT_STATE, CLOCK))
    assert f"identical: {expected} messages on {FSW_TOPICS} topics" in result.stdout
    comparison = json.loads((out / "comparison.json").read_text())
    assert comparison["identical"] is True
    # the replayed truth went out unchanged, and the replay used the recorded configuration
    replayed = read_raw(out / "bag", [PLANT_STATE])
    assert replayed[PLANT_STATE] == original[PLANT_STATE]
    assert (out / "config.yaml").read_text() == (recorded / "config.yaml").read_text()


@pytest.mark.slow
def test_fsw_replay_with_changed_gain_reports_the_divergence(fsw_replays: dict) -> None:
    result, out = fsw_replays["epsilon"]
    assert result.returncode == 1, result.stdout + result.stderr[-3000:]
    assert "diverged" in result.stdout
    rows = {line.split()[0]: line for line in result.stdout.splitlines() if line.startswith("/")}
    assert "identical" in rows["/acrv/nav/state"]
    assert "identical" not in rows[TORQUE_COMMAND]
    comparison = json.loads((out / "comparison.json").read_text())
    torque = next(t for t in comparison["topics"] if t["topic"] == TORQUE_COMMAND)
    assert torque["first"]["field"].startswith(("torque", "sliding_surface"))
    assert torque["first"]["recorded"] != torque["first"]["replayed"]
    recorded_value, replayed_value = comparison["parameter_changes"][
        "flight_software.attitude_controller.epsilon"
    ]
    assert replayed_value == 0.002 and recorded_value != 0.002


def test_fsw_replay_refuses_scenario_overrides(recorded: Path, tmp_path: Path) -> None:
    result = acrv(
        "replay", str(recorded), "--fsw", "--out", str(tmp_path / "x"), "--set", "vehicle.mass_kg=1"
    )
    assert result.returncode == 2
    assert "vehicle.mass_kg" in result.stderr and "flight_software" in result.stderr


@pytest.mark.slow
def test_fsw_replay_of_a_sensor_mode_run_flies_the_navigation_from_the_recorded_sensors(
    tmp_path_factory: pytest.TempPathFactory,
) -> None:
    """ins_gnss: the navigation reads the Imu / NavSatFix / Twist topics, not the truth (a
    replay without them would time out the navigation's first tick; with other values its
    filter's NavState would differ): the replay plant publishes the recorded ones, every output
    is identical, and the replayed bag carries the same sensor bytes."""
    run = sensor_run(tmp_path_factory)
    out = tmp_path_factory.mktemp("fsw_sensors") / "replay"
    result = acrv(
        "replay", str(run), "--fsw", "--quiet", "--out", str(out),
        "--domain", str(fresh_domain_id()),
    )  # fmt: skip
    assert result.returncode == 0, result.stdout + result.stderr[-3000:]
    assert "identical:" in result.stdout and f"on {FSW_TOPICS} topics" in result.stdout
    original = read_raw(run / "bag", [NAV_STATE, *SENSOR_TOPIC_TYPES])
    replayed = read_raw(out / "bag", [NAV_STATE, *SENSOR_TOPIC_TYPES])
    for topic in SENSOR_TOPIC_TYPES:
        assert original[topic] and replayed[topic] == original[topic], topic
    assert replayed[NAV_STATE] == original[NAV_STATE]


def test_fsw_replay_in_the_sensor_mode_needs_the_sensor_topics(
    recorded: Path, tmp_path: Path
) -> None:
    """A truth-mode bag replayed with the navigation switched to ins_gnss: refused before any
    process starts, one line naming the missing topic."""
    result = acrv(
        "replay", str(recorded), "--fsw", "--out", str(tmp_path / "x"),
        "--set", "flight_software.navigation.mode=ins_gnss",
    )  # fmt: skip
    assert result.returncode == 2, result.stderr
    assert "/acrv/sensors/" in result.stderr and "ins_gnss" in result.stderr
    assert len(result.stderr.strip().splitlines()) == 1 and "Traceback" not in result.stderr
    assert not (tmp_path / "x").exists()


# -- errors ---------------------------------------------------------------------------------------


def _bag_with_unknown_type(path: Path) -> None:
    store = get_typestore(Stores.ROS2_JAZZY)
    store.register(get_types_from_msg("float64 level\n", "mystery_msgs/msg/Gauge"))
    writer = Writer(path, version=9, storage_plugin=StoragePlugin.MCAP)
    writer.open()
    gauge = store.types["mystery_msgs/msg/Gauge"]
    connection = writer.add_connection("/mystery/gauge", "mystery_msgs/msg/Gauge", typestore=store)
    writer.write(connection, 5, store.serialize_cdr(gauge(level=1.0), "mystery_msgs/msg/Gauge"))
    writer.close()


def test_unknown_message_type_is_a_clear_error(tmp_path: Path) -> None:
    bag = tmp_path / "mystery"
    _bag_with_unknown_type(bag)
    result = acrv("replay", str(bag), "--domain", str(fresh_domain_id()))
    assert result.returncode == 2
    assert "/mystery/gauge" in result.stderr
    assert "mystery_msgs/msg/Gauge" in result.stderr
    with pytest.raises(ReplayError, match="unknown message type mystery_msgs/msg/Gauge"):
        resolve_message_class("/mystery/gauge", "mystery_msgs/msg/Gauge")
    with pytest.raises(ReplayError, match="has no message Nothing"):
        resolve_message_class("/x", "acrv_msgs/msg/Nothing")


def test_missing_topic_and_empty_window_are_clear_errors(recorded: Path) -> None:
    with pytest.raises(ReplayError, match=r"/no/such/topic.*not in the bag"):
        BagPlayer(recorded / "bag", ReplayOptions(topics=["/no/such/topic"]))
    with pytest.raises(ReplayError, match="holds no message"):
        BagPlayer(recorded / "bag", ReplayOptions(start_s=1000.0, end_s=1001.0))
    with pytest.raises(ReplayError, match="--rate"):
        Pacer(-1.0, 0)
    result = acrv("replay", str(recorded.parent / "nothing_here"))
    assert result.returncode == 2 and "no rosbag2 bag" in result.stderr


# -- pure parts -----------------------------------------------------------------------------------


def test_recorded_qos_is_offered_again(recorded: Path) -> None:
    with Reader(recorded / "bag") as reader:
        topics = bag_topics(reader)
        recorded_profiles = {c.topic: c.ext.offered_qos_profiles[0] for c in reader.connections}
    for name, topic in topics.items():
        profile = recorded_profiles[name]
        assert topic.msgtype == TOPIC_TYPES[name]
        assert topic.qos.depth == profile.depth
        assert topic.qos.history == HistoryPolicy.KEEP_LAST
        assert (topic.qos.reliability == ReliabilityPolicy.RELIABLE) == (
            profile.reliability == QosReliability.RELIABLE
        )
        assert (topic.qos.durability == DurabilityPolicy.TRANSIENT_LOCAL) == (
            profile.durability == QosDurability.TRANSIENT_LOCAL
        )
    # the bag records what the step publishers offer (STEP_QOS: volatile, depth 5000)
    assert topics[PLANT_STATE].qos.durability == STEP_QOS.durability == DurabilityPolicy.VOLATILE
    assert topics[PLANT_STATE].qos.depth == STEP_QOS.depth
    assert topics[CLOCK].qos.durability == DurabilityPolicy.VOLATILE
    # two different recorded publishers: the most compatible offer
    mixed = rclpy_qos(
        [bag_qos(reliable=True, transient_local=True, depth=5), bag_qos(reliable=False, depth=50)],
        "/t",
    )
    assert mixed.reliability == ReliabilityPolicy.BEST_EFFORT
    assert mixed.durability == DurabilityPolicy.VOLATILE
    assert mixed.depth == 50


def test_window_topics_and_clock_selection(recorded: Path) -> None:
    player = BagPlayer(recorded / "bag", ReplayOptions(topics=[NAV_STATE], start_s=2.0, end_s=3.0))
    messages = list(player.messages())
    topics = {topic for topic, _, _ in messages}
    assert topics == {NAV_STATE, CLOCK}  # /clock always comes along (unless --no-clock)
    stamps = [t for _, t, _ in messages]
    assert min(stamps) == 2_000_000_000 and max(stamps) == 3_000_000_000
    assert stamps == sorted(stamps)
    quiet = BagPlayer(recorded / "bag", ReplayOptions(topics=[NAV_STATE], clock=False))
    assert {topic for topic, _, _ in quiet.messages()} == {NAV_STATE}
    assert window_ns(None, None, 5, 10) == (5, 10)
    assert window_ns(0.5, None, 0, 2_000_000_000) == (500_000_000, 2_000_000_000)


def test_clock_cdr_and_pacer() -> None:
    clock = deserialize_message(clock_cdr(12_345_678_901), Clock).clock
    assert (clock.sec, clock.nanosec) == (12, 345_678_901)
    now = [100.0]
    pacer = Pacer(2.0, 1_000_000_000, now=lambda: now[0])
    assert pacer.delay_s(3_000_000_000) == pytest.approx(1.0)  # 2 s of sim time at x2
    now[0] = 101.5
    assert pacer.delay_s(3_000_000_000) == pytest.approx(-0.5)
    assert Pacer(0.0, 0).delay_s(10**12) == 0.0


def test_comparison_finds_the_first_differing_field(recorded: Path) -> None:
    raw = read_raw(recorded / "bag", [TORQUE_COMMAND])[TORQUE_COMMAND]
    from acrv_msgs.msg import TorqueCommand
    from rclpy.serialization import serialize_message

    changed = deserialize_message(raw[3][1], TorqueCommand)
    changed.quaternion_error[2] = changed.quaternion_error[2] + 1e-12
    edited = [*raw[:3], (raw[3][0], bytes(serialize_message(changed))), *raw[4:]]
    result = compare_topic(TORQUE_COMMAND, TOPIC_TYPES[TORQUE_COMMAND], raw, edited)
    assert result.differing == 1 and result.identical == len(raw) - 1
    assert result.first is not None and result.first.field == "quaternion_error[2]"
    assert result.first.step == deserialize_message(raw[3][1], TorqueCommand).step
    missing = compare_topic(TORQUE_COMMAND, TOPIC_TYPES[TORQUE_COMMAND], raw, raw[:-1])
    assert missing.first is not None and missing.first.replayed == "(no message)"
    table = format_comparison([result, missing])
    assert "quaternion_error[2]" in table and "diverged on 2 of 2 topics" in table
    assert format_comparison(
        [compare_topic(TORQUE_COMMAND, TOPIC_TYPES[TORQUE_COMMAND], raw, raw)]
    ) == (f"identical: {len(raw)} messages on 1 topics")
    # floats compare bit for bit: NaN equals NaN, -0.0 differs from 0.0
    a, b = TorqueCommand(), TorqueCommand()
    a.torque.x = b.torque.x = float("nan")
    assert first_field_difference(a, b) is None
    b.torque.y = -0.0
    assert first_field_difference(a, b) == ("torque.y", 0.0, -0.0)


class _FakePublisher:
    def __init__(self) -> None:
        self.waits = 0

    def wait_for_all_acked(self, timeout: object) -> bool:
        self.waits += 1
        return True


def test_ack_throttle_waits_before_a_reliable_history_overflows() -> None:
    reliable = rclpy_qos([bag_qos(reliable=True, depth=10)], "/a")
    best_effort = rclpy_qos([bag_qos(reliable=False, depth=10)], "/b")
    publishers = {"/a": _FakePublisher(), "/b": _FakePublisher()}
    topics = [BagTopic("/a", "x/msg/A", reliable, 0), BagTopic("/b", "x/msg/B", best_effort, 0)]
    throttle = AckThrottle(publishers, topics, active=True, fill=0.8)
    for _ in range(7):
        throttle.published("/a")
        throttle.published("/b")
    assert publishers["/a"].waits == 0  # 7 of 10 in flight: no wait yet
    throttle.published("/a")  # the 8th (80 % of the depth): wait for the acknowledgements
    assert publishers["/a"].waits == 1 and publishers["/b"].waits == 0
    throttle.flush(final=True)
    assert publishers["/a"].waits == 2 and publishers["/b"].waits == 0
    idle = AckThrottle(publishers, topics, active=False)  # paced replay: only the final flush
    for _ in range(50):
        idle.published("/a")
    assert publishers["/a"].waits == 2


def test_fsw_replay_graph_is_the_run_graph_with_the_replay_plant_driving() -> None:
    from acrv_sim.commands.fsw_replay import REPLAY_GRAPH
    from acrv_sim.engines.runner import ENTRY_GRAPH

    assert REPLAY_GRAPH.recorder == "recorder" and REPLAY_GRAPH.driver == "replay_plant"
    assert set(REPLAY_GRAPH.nodes) == set(ENTRY_GRAPH.nodes) - {"plant"} | {"replay_plant"}
    assert REPLAY_GRAPH.publisher_of[PLANT_STATE] == "replay_plant"
    assert REPLAY_GRAPH.publisher_of[NAV_STATE] == "navigation"


def _processes_naming(text: str) -> list[int]:
    pids = []
    for proc in Path("/proc").iterdir():
        try:
            if proc.name.isdigit() and text in (proc / "cmdline").read_text(errors="replace"):
                pids.append(int(proc.name))
        except OSError:
            continue
    return pids


@pytest.mark.slow
def test_fsw_replay_killed_leaves_no_process(recorded: Path, tmp_path: Path) -> None:
    """SIGKILL of `replay --fsw` while its graph flies: every node (the replay plant among them)
    dies with it (the run's death signal), none is left flying headless."""
    out = tmp_path / "killed"
    cmd = [sys.executable, "-m", "acrv_sim.cli", "replay", str(recorded), "--fsw", "--quiet"]
    # an input timeout longer than the wait below: a node must go because its run died, not
    # because its inputs stopped
    cmd += ["--out", str(out), "--domain", str(fresh_domain_id()), "--input-timeout", "60"]
    process = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    params = str(out / "params.yaml")
    deadline = time.monotonic() + 120.0
    while len(_processes_naming(params)) < 7 and time.monotonic() < deadline:
        time.sleep(0.2)
    assert len(_processes_naming(params)) == 7, "the replay graph did not start"
    process.kill()
    process.wait()
    deadline = time.monotonic() + 10.0
    while _processes_naming(params) and time.monotonic() < deadline:
        time.sleep(0.2)
    assert _processes_naming(params) == []
