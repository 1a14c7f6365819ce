"""The fast CDR codec writes what rclpy reads as the same message, and reads rclpy's bytes exactly."""

from __future__ import annotations

import struct

import numpy as np
import pytest
from rclpy.serialization import deserialize_message, serialize_message

from acrv_gnc.cdr import MessageCodec
from acrv_gnc.topics import ACRV_MESSAGE_TYPES
from support.messages import filled_message, message_arrays, message_class, message_fields


def _same(a: object, b: object) -> bool:
    if isinstance(a, np.ndarray) or isinstance(b, np.ndarray):
        a_arr, b_arr = np.asarray(a), np.asarray(b)
        return a_arr.shape == b_arr.shape and bool(np.array_equal(a_arr, b_arr))
    return type(a) is type(b) and a == b


@pytest.mark.parametrize("name", ACRV_MESSAGE_TYPES)
def test_encode_gives_what_rclpy_decodes_to_the_same_message(name: str) -> None:
    """Same length as rclpy's serialization and the same fields when rclpy reads it back.

    (Not byte for byte: CDR leaves alignment padding unspecified and rclpy's padding bytes are
    whatever was in its buffer; ours are zeros.)
    """
    cls = message_class(f"acrv_msgs/msg/{name}")
    message = filled_message(cls)
    values = message_arrays(message)
    codec = MessageCodec(cls)
    encoded = codec.encode(
        values,
        step=message.step,
        sec=message.header.stamp.sec,
        nanosec=message.header.stamp.nanosec,
        frame_id=message.header.frame_id,
    )
    reference = serialize_message(message)
    assert len(encoded) == len(reference)
    assert message_fields(deserialize_message(encoded, cls)) == message_fields(message)
    differing = [i for i, (a, b) in enumerate(zip(encoded, reference, strict=True)) if a != b]
    assert all(encoded[i] == 0 for i in differing)  # only padding may differ


@pytest.mark.parametrize("name", ACRV_MESSAGE_TYPES)
def test_decode_gives_message_arrays(name: str) -> None:
    cls = message_class(f"acrv_msgs/msg/{name}")
    message = filled_message(cls)
    decoded = MessageCodec(cls).decode(serialize_message(message))
    expected = message_arrays(deserialize_message(serialize_message(message), cls))
    assert decoded.keys() == expected.keys()
    for key, value in expected.items():
        assert _same(decoded[key], value) or np.array_equal(decoded[key], value), key


def test_variable_lengths_round_trip() -> None:
    cls = message_class("acrv_msgs/msg/ThrusterCommand")
    codec = MessageCodec(cls)
    for count in (0, 1, 7, 12, 13):
        values = {
            "axis_state": [1, -1, 0],
            "thruster_on": [True, False] * (count // 2) + [True] * (count % 2),
        }
        raw = codec.encode(values, step=3, sec=1, nanosec=5, frame_id="e" * (count % 5))
        reference = deserialize_message(raw, cls)
        assert list(reference.thruster_on) == list(values["thruster_on"])
        assert list(reference.axis_state) == [1, -1, 0]
        assert reference.header.frame_id == "e" * (count % 5)
        decoded = codec.decode(raw)
        assert decoded["thruster_on"].tolist() == list(values["thruster_on"])
        assert decoded["step"] == 3


def test_wrong_array_length_is_refused_naming_the_field() -> None:
    codec = MessageCodec(message_class("acrv_msgs/msg/ThrusterCommand"))
    with pytest.raises(ValueError, match="axis_state"):
        codec.encode({"axis_state": [1, 0]}, step=0, sec=0, nanosec=0)


def _mixed_messages(name: str) -> list[bytes]:
    """Serialized (by rclpy) messages of one type with distinct values, frame ids of several
    lengths and, for a sequence field, several counts (an empty one too), interleaved."""
    cls = message_class(f"acrv_msgs/msg/{name}")
    counter = [0]
    raws = []
    for number in range(12):
        message = filled_message(cls, counter)
        message.header.frame_id = ("eci", "", "body_frame", "eci")[number % 4]
        if hasattr(message, "thruster_on"):
            message.thruster_on = [bool(i % 2) for i in range((0, 12, 13)[number % 3])]
        raws.append(serialize_message(message))
    return raws


@pytest.mark.parametrize("name", ACRV_MESSAGE_TYPES)
def test_decode_columns_reads_what_rclpy_reads_message_by_message(name: str) -> None:
    """Row i of every column is the value rclpy deserializes from message i."""
    cls = message_class(f"acrv_msgs/msg/{name}")
    raws = _mixed_messages(name)
    codec = MessageCodec(cls)
    if name == "ThrusterCommand":  # ragged thruster_on: one layout per count
        raws = [r for r in raws if len(deserialize_message(r, cls).thruster_on) == 12]
    columns = codec.decode_columns(raws)
    for row, raw in enumerate(raws):
        expected = message_arrays(deserialize_message(raw, cls))
        for key, value in expected.items():
            assert np.array_equal(np.asarray(columns[key][row]), np.asarray(value)), (row, key)


@pytest.mark.parametrize("name", ACRV_MESSAGE_TYPES)
def test_decode_columns_equals_stacked_decode(name: str) -> None:
    """Same keys, order, dtypes and values as `decode` of each message stacked (what the flight
    log built before), whatever mix of layouts the messages have."""
    cls = message_class(f"acrv_msgs/msg/{name}")
    codec = MessageCodec(cls)
    raws = _mixed_messages(name)
    if name == "ThrusterCommand":
        raws = [r for r in raws if len(deserialize_message(r, cls).thruster_on) == 13]
    rows = [codec.decode(raw) for raw in raws]
    stacked = {key: np.asarray([r[key] for r in rows]) for key in rows[0]}
    columns = codec.decode_columns(raws)
    assert list(columns) == list(stacked)
    for key, value in stacked.items():
        assert columns[key].dtype == value.dtype and columns[key].shape == value.shape, key
        assert np.array_equal(columns[key], value), key


def test_decode_columns_refuses_a_truncated_message_as_decode_does() -> None:
    cls = message_class("acrv_msgs/msg/NavState")
    raws = _mixed_messages("NavState")
    raws[5] = raws[5][:40]
    with pytest.raises(struct.error):
        MessageCodec(cls).decode(raws[5])
    with pytest.raises(struct.error):
        MessageCodec(cls).decode_columns(raws)
