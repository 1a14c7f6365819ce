"""./acrv run --foxglove: a real WebSocket client (the `websockets` package, Foxglove's SDK
protocol foxglove.sdk.v1) against a real run: every topic advertised with its ros2msg schema,
the bytes it receives equal the bag's at the same step, and the viewer changes nothing: a run
whose client never reads completes with the same bag as a run without --foxglove."""

from __future__ import annotations

import asyncio
import json
import math
import socket
import struct
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

import pytest

from acrv_gnc.topics import ALL_TOPIC_TYPES, PLANT_STATE, TOPIC_TYPES
from acrv_sim.recording.bag import read_raw
from support.recorded_run import SHORT_RUN_ARGS, SHORT_RUN_S, short_run
from support.ros import fresh_domain_id

pytestmark = [pytest.mark.ros, pytest.mark.slow]
SUBPROTOCOL = "foxglove.sdk.v1"
#: the derived pictures and their Foxglove well-known schemas
VIZ_SCHEMAS = {
    "/viz/location": "foxglove.LocationFix",
    "/viz/transforms": "foxglove.FrameTransforms",
    "/viz/capsule": "foxglove.SceneUpdate",
}
MESSAGE_DATA = 0x01  # binary opcode: subscription id (u32), log time (u64), payload


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def start_run(out: Path, port: int, *extra: str) -> subprocess.Popen[str]:
    cmd = [sys.executable, "-m", "acrv_sim.cli", "run", "--out", str(out), "--quiet"]
    cmd += ["--domain", str(fresh_domain_id()), *SHORT_RUN_ARGS]
    cmd += ["--foxglove", "--foxglove-port", str(port), *extra]
    return subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)


async def connect(port: int, timeout_s: float = 60.0) -> Any:
    import websockets

    deadline = time.monotonic() + timeout_s
    while True:
        try:
            return await websockets.connect(
                f"ws://127.0.0.1:{port}", subprotocols=[SUBPROTOCOL], max_size=None
            )
        except OSError:
            if time.monotonic() > deadline:
                raise
            await asyncio.sleep(0.2)


async def watch(port: int, process: subprocess.Popen[str]) -> tuple[dict[int, Any], list[Any]]:
    """Subscribe to every advertised channel; (channels by id, [(topic, log time, payload)])."""
    ws = await connect(port)
    channels: dict[int, Any] = {}
    received: list[tuple[str, int, bytes]] = []
    try:
        while process.poll() is None:
            try:
                message = await asyncio.wait_for(ws.recv(), timeout=0.5)
            except TimeoutError:
                continue
            except Exception:  # the server went away with the run
                break
            if isinstance(message, str):
                op = json.loads(message)
                if op.get("op") == "advertise":
                    new = {c["id"]: c for c in op["channels"]}
                    channels.update(new)
                    subscriptions = [{"id": cid, "channelId": cid} for cid in new]
                    await ws.send(json.dumps({"op": "subscribe", "subscriptions": subscriptions}))
            elif message[0] == MESSAGE_DATA:
                subscription, log_time = struct.unpack_from("<IQ", message, 1)
                received.append((channels[subscription]["topic"], log_time, bytes(message[13:])))
    finally:
        await ws.close()
    return channels, received


def test_a_client_sees_every_topic_as_the_bag_records_it(tmp_path: Path) -> None:
    """In the sensor mode, so the plant's Imu / NavSatFix / Twist topics are served too."""
    port = free_port()
    sensor_mode = ["--set", "flight_software.navigation.mode=ins_gnss"]
    process = start_run(tmp_path / "run", port, "--realtime", "2", *sensor_mode)
    channels, received = asyncio.run(watch(port, process))
    _, err = process.communicate(timeout=300)
    assert process.returncode == 0, err[-3000:]
    advertised = {c["topic"]: c for c in channels.values()}
    assert set(advertised) == set(ALL_TOPIC_TYPES) | set(VIZ_SCHEMAS)
    for topic, schema in VIZ_SCHEMAS.items():
        assert (advertised[topic]["schemaName"], advertised[topic]["encoding"]) == (
            schema,
            "protobuf",
        )
    for topic, msgtype in ALL_TOPIC_TYPES.items():
        channel = advertised[topic]
        assert (channel["encoding"], channel["schemaName"]) == ("cdr", msgtype)
        first_field = (
            "std_msgs/Header header" if topic != "/clock" else "builtin_interfaces/Time clock"
        )  # after the constants (NavSatFix's)
        assert channel["schemaEncoding"] == "ros2msg"
        assert first_field in channel["schema"].splitlines(), topic
    bag = read_raw(tmp_path / "run" / "bag", list(ALL_TOPIC_TYPES))
    recorded = {topic: {data for _, data in messages} for topic, messages in bag.items()}
    live = [(t, stamp, data) for t, stamp, data in received if t in ALL_TOPIC_TYPES]
    assert {t for t, _, _ in live} == set(ALL_TOPIC_TYPES), "no message on some topic"
    # every forwarded message is, byte for byte, one the bag recorded (the same step: the step
    # and stamp are in the bytes); its log time is the header stamp
    for topic, stamp, data in live:
        assert data in recorded[topic], topic
        sec, nanosec = struct.unpack_from("<iI", data, 4)
        assert stamp == sec * 1_000_000_000 + nanosec
    plant = [data for t, _, data in live if t == PLANT_STATE]
    assert len(plant) > 100  # seconds of the flight, live
    # the derived map position is the plant state's, at the same sim time
    states = {stamp: data for t, stamp, data in bag_states(tmp_path / "run")}
    fixes = [(stamp, data) for t, stamp, data in received if t == "/viz/location"]
    assert len(fixes) > 10
    for stamp, data in fixes:
        assert_fix_matches_state(protobuf_doubles(data), states[stamp])
    # and after the run, DIR/viz.mcap holds the same pictures for the whole flight
    check_viz_mcap(tmp_path / "run")


def bag_states(run: Path) -> list[tuple[str, int, bytes]]:
    """(topic, header stamp ns, CDR bytes) of every recorded plant state."""
    out = []
    for _, data in read_raw(run / "bag", [PLANT_STATE])[PLANT_STATE]:
        sec, nanosec = struct.unpack_from("<iI", data, 4)
        out.append((PLANT_STATE, sec * 1_000_000_000 + nanosec, data))
    return out


def protobuf_doubles(data: bytes) -> dict[int, float]:
    """The 64-bit (double) fields of a protobuf message by field number, the rest skipped (a
    wire-format reader of our own: the SDK is not the reference here)."""
    out: dict[int, float] = {}
    i = 0
    while i < len(data):
        key, i = _varint(data, i)
        field, wire = key >> 3, key & 7
        if wire == 1:
            (out[field],) = struct.unpack_from("<d", data, i)
            i += 8
        elif wire == 0:
            _, i = _varint(data, i)
        elif wire == 2:
            length, i = _varint(data, i)
            i += length
        elif wire == 5:
            i += 4
        else:
            raise AssertionError(f"wire type {wire}")
    return out


def _varint(data: bytes, i: int) -> tuple[int, int]:
    value = shift = 0
    while True:
        byte = data[i]
        i += 1
        value |= (byte & 0x7F) << shift
        shift += 7
        if byte < 0x80:
            return value, i


def assert_fix_matches_state(fix: dict[int, float], state_cdr: bytes) -> None:
    """foxglove.LocationFix fields 1-3 (latitude, longitude deg, altitude m) vs the state."""
    state = deserialize(state_cdr, TOPIC_TYPES[PLANT_STATE])
    assert fix[1] == pytest.approx(math.degrees(state.latitude_rad), abs=1e-12)
    assert fix[2] == pytest.approx(math.degrees(state.longitude_rad), abs=1e-12)
    assert fix[3] == pytest.approx(state.altitude_m, abs=1e-9)


def deserialize(data: bytes, msgtype: str) -> Any:
    from acrv_sim.recording.bag import make_typestore

    return make_typestore().deserialize_cdr(data, msgtype)


def check_viz_mcap(run: Path) -> None:
    from mcap.reader import make_reader

    with (run / "viz.mcap").open("rb") as f:
        reader = make_reader(f)
        summary = reader.get_summary()
        assert summary is not None
        schemas = {c.topic: summary.schemas[c.schema_id].name for c in summary.channels.values()}
        assert schemas == VIZ_SCHEMAS
        states = {stamp: data for _, stamp, data in bag_states(run)}
        fixes = [
            (message.log_time, message.data)
            for _, channel, message in reader.iter_messages(topics=["/viz/location"])
        ]
    # five frames a simulated second, from the first state to the last
    assert len(fixes) == SHORT_RUN_S * 5 + 1
    for stamp, data in fixes:
        assert_fix_matches_state(protobuf_doubles(data), states[stamp])


def test_a_client_that_never_reads_changes_nothing(
    tmp_path: Path, tmp_path_factory: pytest.TempPathFactory
) -> None:
    port = free_port()
    process = start_run(tmp_path / "run", port)

    async def connect_and_sleep() -> None:
        ws = await connect(port)
        try:
            while process.poll() is None:
                await asyncio.sleep(0.5)
        finally:
            ws.transport.abort()

    asyncio.run(connect_and_sleep())
    _, err = process.communicate(timeout=300)
    assert process.returncode == 0, err[-3000:]
    plain = short_run(tmp_path_factory)  # the same configuration, without --foxglove
    a = read_raw(tmp_path / "run" / "bag", list(TOPIC_TYPES))
    b = read_raw(plain / "bag", list(TOPIC_TYPES))
    for topic in TOPIC_TYPES:
        assert len(a[topic]) > 0, topic
        assert sorted(a[topic]) == sorted(b[topic]), topic


def test_foxglove_needs_the_ros_engine(tmp_path: Path) -> None:
    cmd = [sys.executable, "-m", "acrv_sim.cli", "run", "--engine", "inprocess", "--foxglove"]
    result = subprocess.run([*cmd, "--out", str(tmp_path / "r")], capture_output=True, text=True)
    assert result.returncode == 2
    assert result.stderr.count("\n") == 1 and "--foxglove" in result.stderr
    assert not (tmp_path / "r").exists()


def test_replay_serves_the_recorded_bytes(tmp_path_factory: pytest.TempPathFactory) -> None:
    run = short_run(tmp_path_factory)
    port = free_port()
    cmd = [sys.executable, "-m", "acrv_sim.cli", "replay", str(run), "--foxglove"]
    cmd += ["--foxglove-port", str(port), "--domain", str(fresh_domain_id()), "--quiet"]
    cmd += ["--rate", "4"]
    process = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    channels, received = asyncio.run(watch(port, process))
    _, err = process.communicate(timeout=300)
    assert process.returncode == 0, err[-3000:]
    # the bridge serves the sensor topics too (a run in the truth mode has no message on them)
    assert {c["topic"] for c in channels.values()} == set(ALL_TOPIC_TYPES) | set(VIZ_SCHEMAS)
    recorded = {
        t: {data for _, data in m} for t, m in read_raw(run / "bag", list(TOPIC_TYPES)).items()
    }
    forwarded = [(t, data) for t, _, data in received if t in TOPIC_TYPES]
    assert len(forwarded) > 1000
    assert all(data in recorded[t] for t, data in forwarded)


@pytest.mark.parametrize(
    ("bank_deg", "expected"),
    [
        (0.0, (0.0, 0.0, -1.0)),
        (90.0, (0.0, 1.0, 0.0)),
        (-90.0, (0.0, -1.0, 0.0)),
        (180.0, (0, 0, 1)),
    ],
)
def test_lift_arrow_turns_with_the_bank_angle(bank_deg: float, expected: tuple[float, ...]) -> None:
    """Flying level toward north: lift up at zero bank, to the right (east) at +90 deg."""
    import numpy as np

    from acrv_sim.recording.viz import lift_direction_ned

    got = lift_direction_ned(np.array([7000.0, 0.0, 0.0]), math.radians(bank_deg))
    np.testing.assert_allclose(got, expected, atol=1e-12)
    descending = np.array([7000.0, 0.0, 500.0])  # 4 deg down: lift stays perpendicular
    assert abs(lift_direction_ned(descending, math.radians(bank_deg)) @ descending) < 1e-9


def test_a_run_with_foxglove_and_no_client_records_the_same_bag(
    tmp_path: Path, tmp_path_factory: pytest.TempPathFactory
) -> None:
    process = start_run(tmp_path / "run", free_port())
    _, err = process.communicate(timeout=300)
    assert process.returncode == 0, err[-3000:]
    a = read_raw(tmp_path / "run" / "bag", list(TOPIC_TYPES))
    b = read_raw(short_run(tmp_path_factory) / "bag", list(TOPIC_TYPES))
    for topic in TOPIC_TYPES:
        assert len(a[topic]) > 0 and sorted(a[topic]) == sorted(b[topic]), topic


def test_foxglove_is_refused_with_the_regression_replay(tmp_path: Path) -> None:
    cmd = [sys.executable, "-m", "acrv_sim.cli", "replay", str(tmp_path), "--fsw", "--foxglove"]
    result = subprocess.run(cmd, capture_output=True, text=True)
    assert result.returncode == 2
    assert result.stderr.count("\n") == 1 and "--foxglove" in result.stderr
