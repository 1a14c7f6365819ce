"""Topic names and message types of the ACRV graph, each defined once (no rclpy here); the nodes
and who reads and publishes what are `acrv_gnc.graph`."""

from __future__ import annotations

from typing import Final

NAMESPACE: Final = "/acrv"

PLANT_STATE: Final = "/acrv/plant/state"
NAV_STATE: Final = "/acrv/nav/state"
GUIDANCE_COMMAND: Final = "/acrv/guidance/command"
ATTITUDE_REFERENCE: Final = "/acrv/attitude/reference"
TORQUE_COMMAND: Final = "/acrv/attitude/torque_command"
RCS_COMMAND: Final = "/acrv/rcs/command"
CLOCK: Final = "/clock"
#: the plant's sensors (navigation mode ins_gnss; acrv_gnc.sensor_messages)
IMU: Final = "/acrv/sensors/imu"
GNSS_FIX: Final = "/acrv/sensors/gnss/fix"
GNSS_VELOCITY: Final = "/acrv/sensors/gnss/velocity"
#: sensor topic -> message type (published only in the sensor mode)
SENSOR_TOPIC_TYPES: Final[dict[str, str]] = {
    IMU: "sensor_msgs/msg/Imu",
    GNSS_FIX: "sensor_msgs/msg/NavSatFix",
    GNSS_VELOCITY: "geometry_msgs/msg/TwistWithCovarianceStamped",
}

#: topic -> message type, in the rosbag2 / rosbags spelling.
TOPIC_TYPES: Final[dict[str, str]] = {
    PLANT_STATE: "acrv_msgs/msg/VehicleState",
    NAV_STATE: "acrv_msgs/msg/NavState",
    GUIDANCE_COMMAND: "acrv_msgs/msg/GuidanceCommand",
    ATTITUDE_REFERENCE: "acrv_msgs/msg/AttitudeReference",
    TORQUE_COMMAND: "acrv_msgs/msg/TorqueCommand",
    RCS_COMMAND: "acrv_msgs/msg/ThrusterCommand",
    CLOCK: "rosgraph_msgs/msg/Clock",
}


def recorded_topic_types(sensors: bool) -> dict[str, str]:
    """topic -> message type of what a run records, in the recorder's rank order (ties of equal
    stamps are written in it): the step chain and /clock, then, in the sensor mode (`sensors`),
    the plant's sensor topics."""
    return {**TOPIC_TYPES, **(SENSOR_TOPIC_TYPES if sensors else {})}


#: every topic a run's bag may hold, with its type
ALL_TOPIC_TYPES: Final[dict[str, str]] = recorded_topic_types(sensors=True)

#: use_sim_time of every node of the step protocol: false. They take their time from the step
#: of their inputs (a flight computer has no simulator clock) and never read their ROS clock, so
#: none of them subscribes to /clock; the plant publishes /clock for tools (ros2 bag, Foxglove,
#: a user's use_sim_time node); each /clock reader would be a Python callback at 50 Hz.
USE_SIM_TIME: Final = False

ACRV_MESSAGE_TYPES: Final = (
    "VehicleState",
    "NavState",
    "GuidanceCommand",
    "AttitudeReference",
    "TorqueCommand",
    "ThrusterCommand",
)
