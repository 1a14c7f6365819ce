"""The plant's sensor topics (navigation mode ins_gnss) in the bag and beside it: the recorder and
the plant guard them, the bag carries them with their standard types and schemas, the
in-process engine's tables equal the bag's, `./acrv export` and `./acrv report` use them.

One 5 s ROS run in the sensor mode (`support.recorded_run.sensor_run`, shared with the replay
tests) and the same flight in-process."""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from rosbags.rosbag2 import Reader

from acrv_gnc.constants import EARTH_EQUATORIAL_RADIUS_M
from acrv_gnc.graph import READERS
from acrv_gnc.topics import (
    ALL_TOPIC_TYPES,
    GNSS_FIX,
    GNSS_VELOCITY,
    IMU,
    PLANT_STATE,
    SENSOR_TOPIC_TYPES,
    TOPIC_TYPES,
)
from support.recorded_run import SENSOR_RUN_ARGS, SENSOR_RUN_S, acrv, sensor_run
from support.ros import fresh_domain_id

pytestmark = [pytest.mark.ros, pytest.mark.slow]
PLANT_HZ = 100.0
#: the scenario's receiver: 1 Hz, 0.1 s latency, 5 m / 0.05 m/s 1-sigma (scenario sensors.gnss)
GNSS_PERIOD_STEPS, GNSS_LATENCY_STEPS = 100, 10


@pytest.fixture(scope="module")
def run(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return sensor_run(tmp_path_factory)


def _bag_types(bag_dir: Path) -> dict[str, tuple[str, str]]:
    with Reader(bag_dir) as reader:
        return {c.topic: (c.msgtype, c.msgdef.data) for c in reader.connections}


def test_every_recorded_topic_has_the_recorder_among_its_readers() -> None:
    """The handshake (`graph.READERS`): the plant waits for the recorder on each topic it
    records, the sensor topics too, or their first samples would miss the bag."""
    for topic in ALL_TOPIC_TYPES:
        assert "recorder" in READERS[topic], topic


def test_the_recorder_and_the_plant_guard_the_sensor_topics(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """Graph integrity covers the sensor topics: the plant's writer guard holds them among its
    outputs, the recorder's and the sensor-mode navigation's among their inputs; the recorder
    ranks them after /clock and writes them with their standard types and ros2msg schemas;
    without `sensors` it records exactly the step chain and /clock, as before."""
    import rclpy

    from acrv_gnc.nodes.navigation_node import NavigationNode
    from acrv_sim.nodes.plant_node import PlantNode
    from acrv_sim.nodes.recorder_node import Recorder

    monkeypatch.setenv("ROS_DOMAIN_ID", str(fresh_domain_id()))
    monkeypatch.setenv("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    for sensors in (True, False):
        bag = tmp_path / f"bag_{sensors}"
        args = ["--ros-args", "-p", f"bag_path:={bag}", "-p", f"sensors:={str(sensors).lower()}"]
        rclpy.init(args=args)
        try:
            recorder = Recorder()
            expected = {**TOPIC_TYPES, **(SENSOR_TOPIC_TYPES if sensors else {})}
            assert list(recorder.order.rank) == list(expected)
            assert recorder.writers.inputs == list(expected)
            recorder.close()
            recorder.destroy_node()
            if sensors:
                plant = PlantNode()
                assert set(SENSOR_TOPIC_TYPES) <= set(plant.writers.outputs)
                plant.destroy_node()
        finally:
            rclpy.try_shutdown()
        if sensors:  # the navigation of the sensor mode reads them under the same guard
            rclpy.init(args=["--ros-args", "-p", "navigation.mode:=ins_gnss"])
            try:
                navigation = NavigationNode()
                assert set(SENSOR_TOPIC_TYPES) <= set(navigation.writers.inputs)
                navigation.destroy_node()
            finally:
                rclpy.try_shutdown()
        recorded = _bag_types(bag)
        assert {t: m for t, (m, _) in recorded.items()} == expected
        for topic in SENSOR_TOPIC_TYPES if sensors else ():
            assert "std_msgs/Header header" in recorded[topic][1].splitlines(), topic


def test_the_bag_holds_the_sensor_samples_at_their_steps(run: Path) -> None:
    """One Imu per plant state, stamped alike; one NavSatFix and one Twist per receiver epoch
    released within the flight (epochs every 100 steps, released 10 steps later), stamped with
    the epoch: the fix is the truth at the epoch within the receiver's noise (5 m 1-sigma; at
    7.5 km/s the release time would be 750 m off)."""
    from acrv_sim.recording.flight_log import RUN_TOPICS, load_flight_log

    log = load_flight_log(run, RUN_TOPICS)
    state, imu = log[PLANT_STATE], log[IMU]
    np.testing.assert_array_equal(imu["time_s"], state["time_s"])
    last_step = int(state["step"][-1])
    epochs = [k - GNSS_LATENCY_STEPS for k in range(GNSS_LATENCY_STEPS, last_step + 1)
              if (k - GNSS_LATENCY_STEPS) % GNSS_PERIOD_STEPS == 0]  # fmt: skip
    assert len(epochs) == SENSOR_RUN_S
    fix, velocity = log[GNSS_FIX], log[GNSS_VELOCITY]
    epoch_times = np.asarray(state["time_s"])[epochs]
    np.testing.assert_array_equal(fix["time_s"], epoch_times)
    np.testing.assert_array_equal(velocity["time_s"], epoch_times)
    assert np.all(fix["status"] == 0)  # 120 km, outside the blackout band: a fix each epoch
    north = np.radians(fix["latitude_deg"]) - state["latitude_rad"][epochs]
    east = (np.radians(fix["longitude_deg"]) - state["longitude_rad"][epochs]) * np.cos(
        state["latitude_rad"][epochs]
    )
    horizontal_m = EARTH_EQUATORIAL_RADIUS_M * np.hypot(north, east)
    vertical_m = np.abs(fix["altitude_m"] - state["altitude_m"][epochs])
    sigma_m = math.sqrt(float(fix["position_variance_m2"][0]))
    assert sigma_m == pytest.approx(5.0)
    assert np.all(np.hypot(horizontal_m, vertical_m) < 5.0 * sigma_m)


def test_the_in_process_flight_carries_the_sensor_topics_as_the_bag_does(run: Path) -> None:
    """`api.fly` (in-process) and `api.load_run` of the ROS bag: the same tables, to the bit."""
    from acrv_sim import api

    overrides = [a for a in SENSOR_RUN_ARGS if "=" in a]
    flight = api.fly(overrides=overrides, seed=7)
    recorded = api.load_run(run)
    for topic in SENSOR_TOPIC_TYPES:
        a, b = flight.topics[topic], recorded.topics[topic]
        assert list(a.columns) == list(b.columns), topic
        assert a.equals(b), topic
    assert flight.summary["flight_time_s"] == recorded.summary["flight_time_s"]


def test_export_writes_the_sensor_tables(run: Path, tmp_path: Path) -> None:
    out = tmp_path / "export"
    result = acrv("export", str(run), "--format", "csv", "--out", str(out))
    assert result.returncode == 0, result.stderr
    import pandas as pd

    imu = pd.read_csv(out / "acrv_sensors_imu.csv", float_precision="round_trip")
    fix = pd.read_csv(out / "acrv_sensors_gnss_fix.csv", float_precision="round_trip")
    assert len(imu) == SENSOR_RUN_S * int(PLANT_HZ) + 1 and len(fix) == SENSOR_RUN_S
    assert {"angular_velocity_x", "linear_acceleration_z"} <= set(imu.columns)
    assert (out / "acrv_sensors_gnss_velocity.csv").exists()


def test_the_report_draws_the_sensors_only_for_a_bag_with_them(run: Path, tmp_path: Path) -> None:
    from acrv_sim.recording.flight_log import FLIGHT_TOPICS, RUN_TOPICS, load_flight_log
    from acrv_sim.recording.report import has_sensors

    assert has_sensors(load_flight_log(run, RUN_TOPICS))
    assert not has_sensors(load_flight_log(run, FLIGHT_TOPICS))  # what a truth bag gives
    result = acrv("report", str(run), "--out", str(tmp_path / "report"))
    assert result.returncode == 0, result.stderr
    assert (tmp_path / "report" / "sensors.png").stat().st_size > 10_000
    assert "](sensors.png)" in (tmp_path / "report" / "report.md").read_text()


def test_the_sensor_topics_decode_with_the_independent_mcap_reader(run: Path) -> None:
    """What Foxglove does with the file: the ros2msg schemas in the MCAP alone decode every
    sensor message (mcap_ros2, no ROS sources), to the values the flight log reads."""
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory

    from acrv_sim.recording.flight_log import RUN_TOPICS, load_flight_log

    decoded: dict[str, list[Any]] = {topic: [] for topic in SENSOR_TOPIC_TYPES}
    with (run / "bag" / "bag.mcap").open("rb") as file:
        reader = make_reader(file, decoder_factories=[DecoderFactory()])
        for _, channel, _, message in reader.iter_decoded_messages(topics=list(decoded)):
            decoded[channel.topic].append(message)
    log = load_flight_log(run, RUN_TOPICS)
    np.testing.assert_array_equal(
        [[m.linear_acceleration.x, m.linear_acceleration.y, m.linear_acceleration.z]
         for m in decoded[IMU]],
        log[IMU]["linear_acceleration"],
    )  # fmt: skip
    np.testing.assert_array_equal(
        [m.latitude for m in decoded[GNSS_FIX]], log[GNSS_FIX]["latitude_deg"]
    )
    assert len(decoded[GNSS_VELOCITY]) == len(log[GNSS_VELOCITY]["time_s"])
