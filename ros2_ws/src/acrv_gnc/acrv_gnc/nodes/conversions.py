"""ROS message <-> core arrays, generic over the acrv_msgs field layout.

Cores speak dicts of numpy arrays named like the message fields (`position_eci` (3,),
`orientation` (4,) in x, y, z, w order, scalars as floats); these two functions are the whole
translation layer, so a node file holds no per-field copying.
"""

from __future__ import annotations

import importlib
from collections.abc import Mapping
from typing import Any

import numpy as np
from builtin_interfaces.msg import Time
from geometry_msgs.msg import Point, Quaternion, Vector3

from acrv_gnc.flight_software import stamp_ns, stamp_seconds

_VECTOR_TYPES = (Point, Vector3)


def message_class_for(msgtype: str) -> type:
    """'acrv_msgs/msg/VehicleState' -> the generated rclpy message class."""
    package, _, name = msgtype.split("/")
    return getattr(importlib.import_module(f"{package}.msg"), name)  # type: ignore[no-any-return]


def stamp_from_step(step: int, plant_rate_hz: float, initial_time_s: float = 0.0) -> Time:
    """Sim-time stamp of plant step `step` (t = t0 + step / rate), exact to the nanosecond."""
    total_ns = stamp_ns(step, plant_rate_hz, initial_time_s)
    return Time(sec=total_ns // 1_000_000_000, nanosec=total_ns % 1_000_000_000)


def fill_message(message: Any, values: Mapping[str, Any]) -> Any:
    """Set the fields of `message` that `values` names; vectors/quaternions from arrays."""
    for name in message.get_fields_and_field_types():
        if name not in values:
            continue
        value = values[name]
        current = getattr(message, name)
        if isinstance(current, _VECTOR_TYPES):
            x, y, z = (float(v) for v in np.asarray(value, dtype=np.float64).reshape(3))
            setattr(message, name, type(current)(x=x, y=y, z=z))
        elif isinstance(current, Quaternion):
            x, y, z, w = (float(v) for v in np.asarray(value, dtype=np.float64).reshape(4))
            setattr(message, name, Quaternion(x=x, y=y, z=z, w=w))
        elif isinstance(current, bool):
            setattr(message, name, bool(np.asarray(value).reshape(())))
        elif isinstance(current, float):
            setattr(message, name, float(np.asarray(value, dtype=np.float64).reshape(())))
        elif isinstance(current, int):
            setattr(message, name, int(np.asarray(value).reshape(())))
        else:  # fixed arrays and sequences
            array = np.asarray(value).reshape(-1)
            setattr(message, name, array.tolist() if isinstance(current, list) else array)
    return message


def message_arrays(message: Any) -> dict[str, Any]:
    """All fields of `message` as numpy arrays / Python scalars; the header as `time_s`."""
    out: dict[str, Any] = {}
    for name in message.get_fields_and_field_types():
        if name == "header":
            out["time_s"] = stamp_seconds(message.header.stamp.sec, message.header.stamp.nanosec)
            continue
        value = getattr(message, name)
        if isinstance(value, _VECTOR_TYPES):
            out[name] = np.array([value.x, value.y, value.z])
        elif isinstance(value, Quaternion):
            out[name] = np.array([value.x, value.y, value.z, value.w])
        elif isinstance(value, (bool, int, float)):
            out[name] = value
        else:
            out[name] = np.asarray(value)
    return out
