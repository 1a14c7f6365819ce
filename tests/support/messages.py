"""Fill every field of a ROS 2 message with distinct deterministic values, and compare messages.

Works from the rosidl type metadata (`SLOT_TYPES`), so a field added to a .msg is covered
automatically.
"""

from __future__ import annotations

import importlib
from typing import Any

import numpy as np
from rosidl_parser import definition as idl

_INTEGER_RANGES = {
    "int8": (-128, 127),
    "uint8": (0, 255),
    "int16": (-32768, 32767),
    "uint16": (0, 65535),
    "int32": (-(2**31), 2**31 - 1),
    "uint32": (0, 2**32 - 1),
    "int64": (-(2**63), 2**63 - 1),
    "uint64": (0, 2**64 - 1),
}


def message_class(type_name: str) -> type:
    """'acrv_msgs/msg/VehicleState' -> the rclpy message class."""
    package, _, name = type_name.split("/")
    return getattr(importlib.import_module(f"{package}.msg"), name)


def _basic_value(typename: str, counter: list[int]) -> Any:
    counter[0] += 1
    n = counter[0]
    if typename in ("double", "float"):
        return float(n) + 0.25 if typename == "float" else float(n) * 1.0001 + 1e-9 * n
    if typename == "boolean":
        return n % 2 == 1
    if typename in ("octet", "char"):
        return bytes([n % 256]) if typename == "octet" else chr(65 + n % 26)
    low, high = _INTEGER_RANGES[typename]
    # Alternate between the top of the range and small values to exercise the encoding.
    return high - n if n % 2 else low + n


def _value_for(slot: Any, counter: list[int]) -> Any:
    if isinstance(slot, idl.BasicType):
        return _basic_value(slot.typename, counter)
    if isinstance(slot, idl.AbstractString):
        counter[0] += 1
        return f"value-{counter[0]}"
    if isinstance(slot, idl.NamespacedType):
        cls = message_class("/".join([*slot.namespaces, slot.name]))
        return filled_message(cls, counter)
    if isinstance(slot, idl.Array):
        return [_value_for(slot.value_type, counter) for _ in range(slot.size)]
    if isinstance(slot, idl.AbstractSequence):
        return [_value_for(slot.value_type, counter) for _ in range(5)]
    msg = f"unsupported slot type {slot!r}"
    raise TypeError(msg)


def filled_message(cls: type, counter: list[int] | None = None) -> Any:
    """An instance of `cls` with every field (recursively) set to a distinct value."""
    counter = counter if counter is not None else [0]
    instance = cls()
    for field_name, slot in zip(cls.get_fields_and_field_types(), cls.SLOT_TYPES, strict=True):
        value = _value_for(slot, counter)
        if field_name == "frame_id":
            value = "eci"
        setattr(instance, field_name, value)
    return instance


def message_fields(message: Any) -> dict[str, Any]:
    """Nested dict of plain Python values of an rclpy or rosbags message (for comparison)."""
    if hasattr(message, "get_fields_and_field_types"):
        names = list(message.get_fields_and_field_types())
    elif hasattr(message, "__dataclass_fields__"):
        names = [n for n in message.__dataclass_fields__ if n != "__msgtype__"]
    else:
        return message
    out: dict[str, Any] = {}
    for name in names:
        value = getattr(message, name)
        if isinstance(value, np.ndarray):
            out[name] = value.tolist()
        elif isinstance(value, (list, tuple)) or hasattr(value, "tolist"):
            out[name] = [message_fields(v) for v in list(value)]
        elif hasattr(value, "get_fields_and_field_types") or hasattr(value, "__dataclass_fields__"):
            out[name] = message_fields(value)
        else:
            out[name] = value
    return out


def message_arrays(message: Any) -> dict[str, Any]:
    """Reference decoder (through rclpy's message object) of what `MessageCodec.decode` returns:
    every field as numpy arrays / Python scalars, the header as `time_s`."""
    from geometry_msgs.msg import Point, Quaternion, Vector3

    from acrv_gnc.schedule import stamp_seconds

    out: dict[str, Any] = {}
    for name in message.get_fields_and_field_types():
        if name == "header":
            out["time_s"] = stamp_seconds(message.header.stamp.sec, message.header.stamp.nanosec)
            continue
        value = getattr(message, name)
        if isinstance(value, (Point, Vector3)):
            out[name] = np.array([value.x, value.y, value.z])
        elif isinstance(value, Quaternion):
            out[name] = np.array([value.x, value.y, value.z, value.w])
        elif isinstance(value, (bool, int, float)):
            out[name] = value
        else:
            out[name] = np.asarray(value)
    return out
