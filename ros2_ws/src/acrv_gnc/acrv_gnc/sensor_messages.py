"""The sensor values as the standard messages carry them, and back (no rclpy).

Both engines route the sensor data through these functions, so the navigation sees the same
numbers whether they crossed DDS or not (the messages are float64; the conversions here are the
only place the values change):

* sensor_msgs/Imu: angular_velocity = delta_theta / dt [rad/s], linear_acceleration =
  delta_v / dt [m/s^2] (body axes, the averages over the step ending at the stamp); no
  orientation (orientation_covariance[0] = -1, as the message defines).
* sensor_msgs/NavSatFix: WGS-84 latitude / longitude [deg] and ellipsoidal height [m] of the
  fix, stamped with its epoch; status 0 (fix) or -1 (no fix); the position covariance diagonal
  (m^2, type 2 = diagonal known).
* geometry_msgs/TwistWithCovarianceStamped: the Earth-relative velocity in ECEF components
  [m/s] (frame "ecef"), stamped with the epoch; the covariance diagonal.

What a reader takes from each message (`imu_values`, `fix_values`, `velocity_values`: the
navigation node, the bag's flight log) and what the in-process engine hands over instead
(`sensor_topic_values`) are the same dicts, so a recorded and an in-process flight carry the
sensor topics alike (`acrv_sim.api`, `./acrv export`, `./acrv report`).

The receiver's schedule (`gnss_schedule`): epochs every `period` plant steps from step 0, each
released `latency` steps later; the release step of a fix is its epoch step plus the latency.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import NDArray

from acrv_gnc.frames import (
    ecef_velocity_from_eci,
    eci_velocity_from_ecef,
    geodetic_from_eci,
    geodetic_to_ecef,
)
from acrv_gnc.nav_filter import GnssMeasurement
from acrv_gnc.schedule import stamp_seconds, time_through_stamp

FloatArray = NDArray[np.float64]
#: sensor_msgs/NavSatStatus
STATUS_FIX = 0
STATUS_NO_FIX = -1
COVARIANCE_TYPE_DIAGONAL_KNOWN = 2


def gnss_schedule(rate_hz: float, latency_s: float, plant_hz: float) -> tuple[int, int]:
    """(epoch period, latency) of the GNSS receiver in plant steps."""
    return max(1, round(plant_hz / rate_hz)), max(0, round(latency_s * plant_hz))


def gnss_release_steps(first: int, last: int, period: int, latency: int) -> list[int]:
    """The release steps of the receiver in [first, last]."""
    start = max(first, latency)
    offset = (start - latency) % period
    step = start if offset == 0 else start + period - offset
    return list(range(step, last + 1, period))


def imu_message_values(delta_theta: FloatArray, delta_v: FloatArray, dt_s: float) -> dict[str, Any]:
    """Imu fields (N, 3) of an IMU sample's increments."""
    return {
        "angular_velocity": np.asarray(delta_theta) / dt_s,
        "linear_acceleration": np.asarray(delta_v) / dt_s,
    }


def imu_increments(
    angular_velocity: FloatArray, linear_acceleration: FloatArray, dt_s: float
) -> tuple[FloatArray, FloatArray, float]:
    """(delta_theta, delta_v, dt) of an Imu message's rates over a step of dt_s."""
    return (
        np.asarray(angular_velocity, dtype=np.float64) * dt_s,
        np.asarray(linear_acceleration, dtype=np.float64) * dt_s,
        dt_s,
    )


def gnss_message_values(fix: GnssMeasurement) -> dict[str, Any]:
    """NavSatFix / Twist fields of a fix, per vehicle ((N,) and (N, 3) arrays)."""
    lat, lon, alt = geodetic_from_eci(fix.position_eci_m, fix.epoch_s)
    return {
        "epoch_s": float(time_through_stamp(fix.epoch_s)),
        "latitude_deg": np.degrees(lat),
        "longitude_deg": np.degrees(lon),
        "altitude_m": np.asarray(alt),
        "velocity_ecef_m_s": ecef_velocity_from_eci(
            fix.position_eci_m, fix.velocity_eci_m_s, fix.epoch_s
        ),
        "status": np.where(np.asarray(fix.valid), STATUS_FIX, STATUS_NO_FIX),
        "position_variance_m2": fix.position_sigma_m**2,
        "velocity_variance_m2_s2": fix.velocity_sigma_m_s**2,
    }


def gnss_measurement(values: dict[str, Any]) -> GnssMeasurement:
    """The filter's measurement of NavSatFix / Twist fields (inverse of gnss_message_values)."""
    epoch = float(values["epoch_s"])
    r_ecef = geodetic_to_ecef(
        np.radians(np.asarray(values["latitude_deg"], dtype=np.float64)),
        np.radians(np.asarray(values["longitude_deg"], dtype=np.float64)),
        np.asarray(values["altitude_m"], dtype=np.float64),
    ).reshape(-1, 3)
    v_ecef = np.asarray(values["velocity_ecef_m_s"], dtype=np.float64).reshape(-1, 3)
    r_eci, v_eci = eci_velocity_from_ecef(r_ecef, v_ecef, epoch)
    return GnssMeasurement(
        epoch_s=epoch,
        position_eci_m=r_eci,
        velocity_eci_m_s=v_eci,
        valid=np.asarray(values["status"]).reshape(-1) >= STATUS_FIX,
        position_sigma_m=float(np.sqrt(values["position_variance_m2"])),
        velocity_sigma_m_s=float(np.sqrt(values["velocity_variance_m2_s2"])),
    )


def _stamp_s(message: Any) -> float:
    return stamp_seconds(message.header.stamp.sec, message.header.stamp.nanosec)


def imu_values(message: Any) -> dict[str, Any]:
    """time_s [s], angular_velocity [rad/s] and linear_acceleration [m/s^2] (3,) of an Imu
    message (an rclpy or a rosbags object)."""
    w, a = message.angular_velocity, message.linear_acceleration
    return {
        "time_s": _stamp_s(message),
        "angular_velocity": np.array([w.x, w.y, w.z], dtype=np.float64),
        "linear_acceleration": np.array([a.x, a.y, a.z], dtype=np.float64),
    }


def fix_values(message: Any) -> dict[str, Any]:
    """time_s (the epoch) [s], latitude_deg, longitude_deg, altitude_m, status and
    position_variance_m2 of a NavSatFix message."""
    return {
        "time_s": _stamp_s(message),
        "latitude_deg": float(message.latitude),
        "longitude_deg": float(message.longitude),
        "altitude_m": float(message.altitude),
        "status": int(message.status.status),
        "position_variance_m2": float(message.position_covariance[0]),
    }


def velocity_values(message: Any) -> dict[str, Any]:
    """time_s (the epoch) [s], velocity_ecef_m_s (3,) and velocity_variance_m2_s2 of a
    TwistWithCovarianceStamped message."""
    v = message.twist.twist.linear
    return {
        "time_s": _stamp_s(message),
        "velocity_ecef_m_s": np.array([v.x, v.y, v.z], dtype=np.float64),
        "velocity_variance_m2_s2": float(message.twist.covariance[0]),
    }


def sensor_topic_values(
    time_s: float,
    delta_theta: FloatArray,
    delta_v: FloatArray,
    dt_s: float,
    fix: GnssMeasurement | None,
    vehicle: int = 0,
) -> tuple[dict[str, Any], dict[str, Any] | None, dict[str, Any] | None]:
    """(Imu, NavSatFix, TwistWithCovarianceStamped) values of one plant step of vehicle
    `vehicle`, as `imu_values` / `fix_values` / `velocity_values` read them from the messages the
    plant publishes (the fix and velocity None at a step that releases no fix); `time_s` is the
    step's stamp time."""
    rates = imu_message_values(delta_theta, delta_v, dt_s)
    imu = {
        "time_s": time_s,
        "angular_velocity": np.array(rates["angular_velocity"][vehicle], dtype=np.float64),
        "linear_acceleration": np.array(rates["linear_acceleration"][vehicle], dtype=np.float64),
    }
    if fix is None:
        return imu, None, None
    values = gnss_message_values(fix)
    fix_row = {
        "time_s": values["epoch_s"],
        "latitude_deg": float(values["latitude_deg"][vehicle]),
        "longitude_deg": float(values["longitude_deg"][vehicle]),
        "altitude_m": float(values["altitude_m"][vehicle]),
        "status": int(values["status"][vehicle]),
        "position_variance_m2": float(values["position_variance_m2"]),
    }
    velocity_row = {
        "time_s": values["epoch_s"],
        "velocity_ecef_m_s": np.array(values["velocity_ecef_m_s"][vehicle], dtype=np.float64),
        "velocity_variance_m2_s2": float(values["velocity_variance_m2_s2"]),
    }
    return imu, fix_row, velocity_row
