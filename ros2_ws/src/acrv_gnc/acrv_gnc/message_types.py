"""Message types and sim-time stamps of the ACRV topics (the values themselves go through
`acrv_gnc.cdr`, straight between serialized bytes and the cores' value dicts)."""

from __future__ import annotations

import importlib

from builtin_interfaces.msg import Time

from acrv_gnc.schedule import stamp_ns


def message_class_for(msgtype: str) -> type:
    """'acrv_msgs/msg/VehicleState' -> the generated rclpy message class."""
    package, _, name = msgtype.split("/")
    return getattr(importlib.import_module(f"{package}.msg"), name)  # type: ignore[no-any-return]


def stamp_from_step(step: int, plant_rate_hz: float, initial_time_s: float = 0.0) -> Time:
    """Sim-time stamp of plant step `step` (t = t0 + step / rate), exact to the nanosecond."""
    total_ns = stamp_ns(step, plant_rate_hz, initial_time_s)
    return Time(sec=total_ns // 1_000_000_000, nanosec=total_ns % 1_000_000_000)
