"""Pictures of a flight in Foxglove's well-known schemas (foxglove-sdk), from the plant state:

* /viz/location, foxglove.LocationFix: the geodetic position (degrees, metres), for the Map
  panel (the ground track toward the target);
* /viz/transforms, foxglove.FrameTransforms: ECEF -> `ned` (the local north-east-down frame at
  the vehicle) -> `body`, and `ned` -> `reference` (the attitude the controller chases, from
  /acrv/attitude/reference), for the 3-D panel;
* /viz/capsule, foxglove.SceneUpdate: the capsule in `body` (heat shield and aft cone from
  primitives, body x toward the apex), its air-relative velocity and its lift direction
  (perpendicular to it, turned by the bank angle from lift-up) as arrows in `ned`.

Used live by the Foxglove bridge and after a run for DIR/viz.mcap (the rosbag2 bag stays pure
ROS). Times are sim time (the header stamps).
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np

from acrv_gnc.frames import eci_to_ecef_matrix, ned_from_ecef_matrix
from acrv_gnc.quaternion import (
    dcm_from_quaternion,
    quaternion_from_dcm,
    quaternion_from_rotation_vector,
)
from acrv_gnc.topics import ATTITUDE_REFERENCE, PLANT_STATE
from acrv_sim.models.aerodynamics import CapsuleGeometry

LOCATION_TOPIC = "/viz/location"
TRANSFORMS_TOPIC = "/viz/transforms"
CAPSULE_TOPIC = "/viz/capsule"
VIZ_TOPICS = (LOCATION_TOPIC, TRANSFORMS_TOPIC, CAPSULE_TOPIC)
VIZ_FILE = "viz.mcap"
#: the capsule's outline (m), the simulated vehicle's (models.aerodynamics.CapsuleGeometry):
#: heat-shield diameter, aft-cone top diameter (the apex) and cone length from the shoulder
_GEOMETRY = CapsuleGeometry()
_SHIELD_DIAMETER_M = _GEOMETRY.diameter_m
_CONE_TOP_M = 2.0 * _GEOMETRY.apex_radius_m
_CONE_LENGTH_M = (0.5 * _GEOMETRY.diameter_m - _GEOMETRY.apex_radius_m) / math.tan(
    _GEOMETRY.cone_half_angle_rad
)


def _quaternion(rotation: np.ndarray) -> Any:
    """foxglove Quaternion of a rotation matrix (parent-from-child)."""
    from foxglove.messages import Quaternion

    x, y, z, w = (float(v) for v in quaternion_from_dcm(rotation))
    return Quaternion(x=x, y=y, z=z, w=w)


def _timestamp(time_s: float) -> Any:
    from foxglove.messages import Timestamp

    ns = round(time_s * 1e9)
    return Timestamp(sec=ns // 1_000_000_000, nsec=ns % 1_000_000_000)


def _ned_from_eci(state: dict[str, Any]) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(NED-from-ECI rotation, NED-from-ECEF rotation, ECEF position) of a plant state, at the
    geodetic latitude and longitude the state carries."""
    ecef_from_eci = eci_to_ecef_matrix(float(state["time_s"]))
    r_ecef = ecef_from_eci @ np.asarray(state["position_eci"], dtype=float)
    ned_from_ecef = ned_from_ecef_matrix(
        float(state["latitude_rad"]), float(state["longitude_rad"])
    )
    return ned_from_ecef @ ecef_from_eci, ned_from_ecef, r_ecef


def lift_direction_ned(velocity_ned: np.ndarray, bank_angle_rad: float) -> np.ndarray:
    """Unit lift direction (NED) for an air-relative velocity direction and a bank angle:
    perpendicular to the velocity, turned by the bank angle about it from the lift-up direction
    (positive bank: lift to the right of the flight path, paper Eq. 1's sigma)."""
    u = np.asarray(velocity_ned, dtype=float) / np.linalg.norm(velocity_ned)
    up = np.array([0.0, 0.0, -1.0])
    lift_up = up - (up @ u) * u
    lift_up /= np.linalg.norm(lift_up)
    return math.cos(bank_angle_rad) * lift_up + math.sin(bank_angle_rad) * np.cross(u, lift_up)


def location(state: dict[str, Any]) -> Any:
    """The foxglove.LocationFix of a plant state (decoded VehicleState values)."""
    from foxglove.messages import LocationFix

    return LocationFix(
        timestamp=_timestamp(float(state["time_s"])),
        frame_id="ecef",
        latitude=math.degrees(float(state["latitude_rad"])),
        longitude=math.degrees(float(state["longitude_rad"])),
        altitude=float(state["altitude_m"]),
    )


def transforms(state: dict[str, Any], reference_orientation: Any = None) -> Any:
    """ECEF -> ned -> body (and ned -> reference) of a plant state, as foxglove.FrameTransforms."""
    from foxglove.messages import FrameTransform, FrameTransforms, Vector3

    ned_from_eci, ned_from_ecef, r_ecef = _ned_from_eci(state)
    ecef_from_ned = ned_from_ecef.T
    stamp = _timestamp(float(state["time_s"]))
    out = [
        FrameTransform(
            timestamp=stamp, parent_frame_id="ecef", child_frame_id="ned",
            translation=Vector3(x=float(r_ecef[0]), y=float(r_ecef[1]), z=float(r_ecef[2])),
            rotation=_quaternion(ecef_from_ned),
        ),
        FrameTransform(
            timestamp=stamp, parent_frame_id="ned", child_frame_id="body",
            translation=Vector3(x=0.0, y=0.0, z=0.0),
            rotation=_quaternion(ned_from_eci @ dcm_from_quaternion(state["orientation"])),
        ),
    ]  # fmt: skip
    if reference_orientation is not None:
        out.append(
            FrameTransform(
                timestamp=stamp, parent_frame_id="ned", child_frame_id="reference",
                translation=Vector3(x=0.0, y=0.0, z=0.0),
                rotation=_quaternion(ned_from_eci @ dcm_from_quaternion(reference_orientation)),
            )
        )  # fmt: skip
    return FrameTransforms(transforms=out)


def capsule(state: dict[str, Any]) -> Any:
    """The capsule (body frame) and its air-relative velocity (ned), as a foxglove.SceneUpdate."""
    from foxglove.messages import (
        ArrowPrimitive,
        Color,
        CylinderPrimitive,
        Pose,
        Quaternion,
        SceneEntity,
        SceneUpdate,
        Vector3,
    )

    from acrv_gnc.frames import relative_velocity_eci

    stamp = _timestamp(float(state["time_s"]))
    along_x = Quaternion(x=0.0, y=math.sqrt(0.5), z=0.0, w=math.sqrt(0.5))  # cylinder z -> x
    shield = CylinderPrimitive(
        pose=Pose(position=Vector3(x=0.0, y=0.0, z=0.0), orientation=along_x),
        size=Vector3(x=_SHIELD_DIAMETER_M, y=_SHIELD_DIAMETER_M, z=0.3),
        bottom_scale=1.0, top_scale=1.0, color=Color(r=0.55, g=0.27, b=0.07, a=1.0),
    )  # fmt: skip
    cone = CylinderPrimitive(
        pose=Pose(position=Vector3(x=_CONE_LENGTH_M / 2, y=0.0, z=0.0), orientation=along_x),
        size=Vector3(x=_SHIELD_DIAMETER_M, y=_SHIELD_DIAMETER_M, z=_CONE_LENGTH_M),
        bottom_scale=1.0, top_scale=_CONE_TOP_M / _SHIELD_DIAMETER_M,
        color=Color(r=0.8, g=0.8, b=0.85, a=1.0),
    )  # fmt: skip
    ned_from_eci, _, _ = _ned_from_eci(state)
    v_rel = relative_velocity_eci(
        np.asarray(state["position_eci"], float), np.asarray(state["velocity_eci"], float)
    )
    velocity = ned_from_eci @ (v_rel / np.linalg.norm(v_rel))
    lift = lift_direction_ned(velocity, float(state["bank_angle_rad"]))

    def arrow(direction: np.ndarray, color: Any) -> Any:
        """An arrow from the centre of mass along `direction` (ned): +x of the arrow turned
        onto it."""
        x_axis = np.array([1.0, 0.0, 0.0])
        axis = np.cross(x_axis, direction)
        norm = float(np.linalg.norm(axis))
        angle = math.atan2(norm, float(x_axis @ direction))
        unit = axis / norm if norm > 0 else np.array([0.0, 0.0, 1.0])
        qx, qy, qz, qw = (float(c) for c in quaternion_from_rotation_vector(angle * unit))
        return ArrowPrimitive(
            pose=Pose(
                position=Vector3(x=0.0, y=0.0, z=0.0),
                orientation=Quaternion(x=qx, y=qy, z=qz, w=qw),
            ),
            shaft_length=6.0, shaft_diameter=0.15, head_length=1.0, head_diameter=0.5,
            color=color,
        )  # fmt: skip

    return SceneUpdate(
        entities=[
            SceneEntity(timestamp=stamp, frame_id="body", id="capsule", cylinders=[shield, cone]),
            SceneEntity(
                timestamp=stamp, frame_id="ned", id="air_velocity",
                arrows=[arrow(velocity, Color(r=0.1, g=0.5, b=1.0, a=1.0))],
            ),
            SceneEntity(
                timestamp=stamp, frame_id="ned", id="lift",
                arrows=[arrow(lift, Color(r=0.1, g=0.8, b=0.2, a=1.0))],
            ),
        ]
    )  # fmt: skip


class VizChannels:
    """The three derived channels on a foxglove Context (a live server or an MCAP file)."""

    def __init__(self, context: Any = None) -> None:
        from foxglove.channels import (
            FrameTransformsChannel,
            LocationFixChannel,
            SceneUpdateChannel,
        )

        self.location = LocationFixChannel(LOCATION_TOPIC, context=context)
        self.transforms = FrameTransformsChannel(TRANSFORMS_TOPIC, context=context)
        self.capsule = SceneUpdateChannel(CAPSULE_TOPIC, context=context)

    def log(self, state: dict[str, Any], reference_orientation: Any = None) -> None:
        log_time = round(float(state["time_s"]) * 1e9)
        self.location.log(location(state), log_time=log_time)
        self.transforms.log(transforms(state, reference_orientation), log_time=log_time)
        self.capsule.log(capsule(state), log_time=log_time)


def write_viz_mcap(run_dir: Path, period_s: float = 0.2) -> Path:
    """DIR/viz.mcap: the derived channels of a recorded run, a frame every `period_s` of sim
    time (the reference attitude at the same step, else the latest before it)."""
    import foxglove

    from acrv_sim.recording.flight_log import load_flight_log

    log = load_flight_log(Path(run_dir), topics=(PLANT_STATE, ATTITUDE_REFERENCE))
    state, reference = log.require(PLANT_STATE), log[ATTITUDE_REFERENCE]
    path = Path(run_dir) / VIZ_FILE
    context = foxglove.Context()
    writer = foxglove.open_mcap(str(path), allow_overwrite=True, context=context)
    try:
        channels = VizChannels(context)
        times = state["time_s"]
        last = -math.inf
        for i in range(times.size):
            if times[i] < last + period_s - 1e-9:
                continue
            last = float(times[i])
            row = {key: values[i] for key, values in state.items()}
            q_ref = None
            if reference:
                j = int(np.searchsorted(reference["step"], state["step"][i], side="right")) - 1
                q_ref = reference["orientation"][j] if j >= 0 else None
            channels.log(row, q_ref)
    finally:
        writer.close()
    return path
