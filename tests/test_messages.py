"""acrv_msgs: every type crosses Fast DDS between two OS processes, and round-trips through a bag."""

from __future__ import annotations

import time
from pathlib import Path

import pytest
import yaml
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory
from rclpy.serialization import deserialize_message, serialize_message

from acrv_gnc.topics import ACRV_MESSAGE_TYPES
from acrv_sim.recording.bag import BagWriter, TopicSpec, bag_qos, make_typestore, read_messages
from support.messages import filled_message, message_class, message_fields
from support.ros import fresh_domain_id, ros_env, start_python

SUPPORT = Path(__file__).parent / "support"


def test_filled_messages_have_no_default_fields() -> None:
    """The filler itself: no numeric field of a filled message keeps its zero default."""
    for name in ACRV_MESSAGE_TYPES:
        cls = message_class(f"acrv_msgs/msg/{name}")
        fields = message_fields(filled_message(cls))
        flat: list[object] = []

        def walk(value: object, out: list[object] = flat) -> None:
            if isinstance(value, dict):
                for v in value.values():
                    walk(v)
            elif isinstance(value, list):
                for v in value:
                    walk(v)
            else:
                out.append(value)

        walk(fields)
        numbers = [v for v in flat if isinstance(v, (int, float)) and not isinstance(v, bool)]
        assert numbers and all(v != 0 for v in numbers), name


def test_every_message_type_crosses_dds_between_processes(monkeypatch: pytest.MonkeyPatch) -> None:
    import rclpy
    from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy

    domain = fresh_domain_id()
    for key, value in ros_env(domain).items():
        monkeypatch.setenv(key, value)
    publisher = start_python(SUPPORT / "publish_messages.py", ["30"], domain)
    received: dict[str, object] = {}
    context = rclpy.Context()
    rclpy.init(context=context)
    try:
        node = rclpy.create_node("acrv_test_subscriber", context=context)
        qos = QoSProfile(
            depth=1,
            reliability=ReliabilityPolicy.RELIABLE,
            durability=DurabilityPolicy.TRANSIENT_LOCAL,
        )
        for name in ACRV_MESSAGE_TYPES:
            cls = message_class(f"acrv_msgs/msg/{name}")
            node.create_subscription(
                cls, f"/test/{name}", lambda m, n=name: received.setdefault(n, m), qos
            )
        executor = rclpy.executors.SingleThreadedExecutor(context=context)
        executor.add_node(node)
        deadline = time.monotonic() + 25.0
        while len(received) < len(ACRV_MESSAGE_TYPES) and time.monotonic() < deadline:
            executor.spin_once(timeout_sec=0.1)
            assert publisher.poll() is None, publisher.stderr.read() if publisher.stderr else ""
    finally:
        rclpy.shutdown(context=context)
        publisher.terminate()
        publisher.wait(timeout=10)
    missing = sorted(set(ACRV_MESSAGE_TYPES) - set(received))
    assert not missing, f"not received over DDS: {missing}"
    for name, message in received.items():
        expected = filled_message(message_class(f"acrv_msgs/msg/{name}"))
        assert message_fields(message) == message_fields(expected), name


@pytest.mark.parametrize("name", ACRV_MESSAGE_TYPES)
def test_message_round_trips_through_mcap_bag(tmp_path: Path, name: str) -> None:
    msgtype = f"acrv_msgs/msg/{name}"
    cls = message_class(msgtype)
    original = filled_message(cls)
    bag_dir = tmp_path / "bag"
    writer = BagWriter(bag_dir, [TopicSpec(f"/test/{name}", msgtype, bag_qos(reliable=True))])
    try:
        writer.write(f"/test/{name}", 123_456_789, serialize_message(original))
    finally:
        writer.close()

    metadata = yaml.safe_load((bag_dir / "metadata.yaml").read_text())
    info = metadata["rosbag2_bagfile_information"]
    assert info["version"] == 9
    assert info["storage_identifier"] == "mcap"
    assert info["message_count"] == 1

    # rosbags: decoded field by field equals the original; the raw bytes decode in rclpy too.
    [(topic, stamp, decoded)] = list(read_messages(bag_dir, typestore=make_typestore()))
    assert (topic, stamp) == (f"/test/{name}", 123_456_789)
    assert message_fields(decoded) == message_fields(original)

    # Independent reader: the .mcap carries the ros2msg schema, so mcap-ros2-support decodes it
    # with no access to our sources.
    [mcap_file] = list(bag_dir.glob("*.mcap"))
    with mcap_file.open("rb") as stream:
        reader = make_reader(stream, decoder_factories=[DecoderFactory()])
        summary = reader.get_summary()
        assert summary is not None
        schemas = {s.name: s for s in summary.schemas.values()}
        assert schemas[msgtype].encoding == "ros2msg"
        assert b"geometry_msgs/" in schemas[msgtype].data or name == "GuidanceCommand"
        [(_, _, message, ros_msg)] = list(reader.iter_decoded_messages())
    assert message.log_time == 123_456_789
    roundtrip = deserialize_message(message.data, cls)
    assert message_fields(roundtrip) == message_fields(original)
    assert ros_msg.step == original.step
    assert ros_msg.header.frame_id == "eci"
