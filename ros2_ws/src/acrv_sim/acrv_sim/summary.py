"""The run summary, computed the same way from a bag (ROS engine) or from memory (in-process).

Landing point = where the trajectory crosses the end altitude (drogue opening, 7 km), linearly
interpolated between the two plant states around the crossing. Its miss from the target is
resolved in the target's local east-north plane (WGS-84 ECEF difference projected on the
target's tangent plane; error below 0.1 % for misses of tens of km) into down-range (along the
heading at the crossing) and cross-range (positive to the right of the ground track).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np
from numpy.typing import NDArray

from acrv_gnc.frames import geodetic_to_ecef, ned_from_ecef_matrix
from acrv_gnc.thrusters import THRUSTER_TORQUE_BODY_N_M

FloatArray = NDArray[np.float64]
ATTITUDE_ERROR_START_S = 60.0

SUMMARY_KEYS = (
    "completed",
    "end_condition",
    "miss_distance_km",
    "downrange_error_km",
    "crossrange_error_km",
    "flight_time_s",
    "peak_load_factor_g",
    "peak_heat_flux_kw_m2",
    "heat_load_mj_m2",
    "peak_dynamic_pressure_kpa",
    "propellant_kg",
    "thruster_firings",
    "bank_reversals",
    "max_attitude_error_deg",
    *(f"torque_command_saturation_fraction_{a}" for a in "xyz"),
    *(f"max_torque_command_{a}_n_m" for a in "xyz"),
    "sim_time_s",
    "wall_time_s",
    "real_time_factor",
    "engine",
    "seed",
    "config_hash",
)


@dataclass
class FlightRecord:
    """Time series of one flight, at the plant steps (state) and the reference steps."""

    state_step: NDArray[np.int64]
    time_s: FloatArray
    latitude_rad: FloatArray
    longitude_rad: FloatArray
    altitude_m: FloatArray
    heading_rad: FloatArray
    load_factor_g: FloatArray
    heat_flux_w_m2: FloatArray
    heat_load_j_m2: FloatArray
    dynamic_pressure_pa: FloatArray
    orientation: FloatArray  # (n, 4)
    reference_step: NDArray[np.int64]
    reference_orientation: FloatArray  # (m, 4)
    propellant_used_kg: float
    thruster_firings: int
    bank_reversals: int
    torque_command: FloatArray = field(default_factory=lambda: np.zeros((0, 3)))  # (m, 3) N m
    extra: dict[str, Any] = field(default_factory=dict)


def landing_point(
    record: FlightRecord, end_altitude_m: float
) -> tuple[bool, float, float, float, float]:
    """(crossed, time_s, latitude, longitude, heading) at the end-altitude crossing (or last state)."""
    below = np.nonzero(record.altitude_m <= end_altitude_m)[0]
    if below.size == 0 or below[0] == 0:
        i = len(record.time_s) - 1
        return (
            False,
            float(record.time_s[i]),
            float(record.latitude_rad[i]),
            float(record.longitude_rad[i]),
            float(record.heading_rad[i]),
        )
    j = int(below[0])
    h0, h1 = record.altitude_m[j - 1], record.altitude_m[j]
    w = float((h0 - end_altitude_m) / (h0 - h1)) if h0 != h1 else 1.0

    def lerp(values: FloatArray) -> float:
        return float(values[j - 1] + w * (values[j] - values[j - 1]))

    heading = float(np.arctan2(lerp(np.sin(record.heading_rad)), lerp(np.cos(record.heading_rad))))
    return True, lerp(record.time_s), lerp(record.latitude_rad), lerp(record.longitude_rad), heading


def miss_components(
    latitude_rad: float,
    longitude_rad: float,
    heading_rad: float,
    target_latitude_rad: float,
    target_longitude_rad: float,
    altitude_m: float,
) -> tuple[float, float, float]:
    """(miss, down-range error, cross-range error) in metres of a point from the target."""
    point = geodetic_to_ecef(latitude_rad, longitude_rad, altitude_m)
    target = geodetic_to_ecef(target_latitude_rad, target_longitude_rad, altitude_m)
    ned = ned_from_ecef_matrix(target_latitude_rad, target_longitude_rad) @ (point - target)
    north, east = float(ned[0]), float(ned[1])
    along = north * np.cos(heading_rad) + east * np.sin(heading_rad)
    right = -north * np.sin(heading_rad) + east * np.cos(heading_rad)
    return float(np.hypot(north, east)), float(along), float(right)


def firing_axes(thrust_torque_body_n_m: FloatArray) -> NDArray[np.bool_]:
    """Which body axes the RCS is firing on (..., 3), from the thrust torque the plant applied:
    above half the torque one thruster of the nominal couple gives on that axis (a misaligned
    thruster's cross-axis torque is a few per cent of it)."""
    per_thruster = np.max(np.abs(THRUSTER_TORQUE_BODY_N_M), axis=0)
    return np.abs(np.asarray(thrust_torque_body_n_m)) > 0.5 * per_thruster


def count_firings(thrust_torque_body_n_m: FloatArray) -> int:
    """Off -> on transitions summed over the three axes, of a (steps, 3) thrust-torque series
    (a pulse on at the first step counts): the pulses the vehicle really fired."""
    on = firing_axes(np.asarray(thrust_torque_body_n_m).reshape(-1, 3))
    if on.shape[0] == 0:
        return 0
    return int(np.sum(on[0]) + np.sum(on[1:] & ~on[:-1]))


def torque_command_statistics(
    commands: FloatArray, amplitude_n_m: Sequence[float] | None
) -> tuple[tuple[float, float, float], tuple[float, float, float]]:
    """(share of control ticks with abs(u_i) > E_i, largest abs(u_i) in N m) per body axis of the
    attitude law's continuous command u (before the modulator); nan where undefined."""
    u = np.abs(np.asarray(commands, dtype=np.float64).reshape(-1, 3))
    if u.shape[0] == 0:
        nan3 = (math.nan, math.nan, math.nan)
        return nan3, nan3
    peak = u.max(axis=0)
    if amplitude_n_m is None:
        share = np.full(3, math.nan)
    else:
        share = (u > np.asarray(amplitude_n_m, dtype=np.float64)).mean(axis=0)
    return (float(share[0]), float(share[1]), float(share[2])), (
        float(peak[0]),
        float(peak[1]),
        float(peak[2]),
    )


def max_attitude_error_rad(record: FlightRecord, start_s: float = ATTITUDE_ERROR_START_S) -> float:
    """Largest rotation angle between the attitude and the reference after `start_s`."""
    index = {int(s): i for i, s in enumerate(record.state_step)}
    rows = [
        (index[int(s)], k)
        for k, s in enumerate(record.reference_step)
        if int(s) in index and record.time_s[index[int(s)]] >= start_s
    ]
    if not rows:
        return float("nan")
    state_rows, ref_rows = (np.array(c) for c in zip(*rows, strict=True))
    dots = np.abs(
        np.sum(record.orientation[state_rows] * record.reference_orientation[ref_rows], axis=1)
    )
    return float(np.max(2.0 * np.arccos(np.clip(dots, -1.0, 1.0))))


@dataclass(frozen=True)
class FlightStatistics:
    """What the summary needs of one flight (SI units), from a full record or streamed per step.

    landing_*: the end-altitude crossing (interpolated) or, when `crossed` is False, the last
    state; peaks over every recorded state; heat load at the last state; the attitude error is
    the largest reference-attitude error after ATTITUDE_ERROR_START_S (nan if none).
    """

    crossed: bool
    landing_time_s: float
    landing_latitude_rad: float
    landing_longitude_rad: float
    landing_heading_rad: float
    sim_time_s: float
    peak_load_factor_g: float
    peak_heat_flux_w_m2: float
    heat_load_j_m2: float
    peak_dynamic_pressure_pa: float
    propellant_used_kg: float
    thruster_firings: int
    bank_reversals: int
    max_attitude_error_rad: float
    torque_command_saturation_fraction: tuple[float, float, float] = (math.nan,) * 3
    max_torque_command_n_m: tuple[float, float, float] = (math.nan,) * 3


def flight_statistics(
    record: FlightRecord,
    end_altitude_m: float,
    torque_amplitude_n_m: Sequence[float] | None = None,
) -> FlightStatistics:
    """The FlightStatistics of a full flight record (E per axis for the saturation shares)."""
    crossed, t_land, lat, lon, heading = landing_point(record, end_altitude_m)
    share, peak = torque_command_statistics(record.torque_command, torque_amplitude_n_m)
    return FlightStatistics(
        crossed=crossed,
        landing_time_s=t_land,
        landing_latitude_rad=lat,
        landing_longitude_rad=lon,
        landing_heading_rad=heading,
        sim_time_s=float(record.time_s[-1]),
        peak_load_factor_g=float(np.max(record.load_factor_g)),
        peak_heat_flux_w_m2=float(np.max(record.heat_flux_w_m2)),
        heat_load_j_m2=float(record.heat_load_j_m2[-1]),
        peak_dynamic_pressure_pa=float(np.max(record.dynamic_pressure_pa)),
        propellant_used_kg=float(record.propellant_used_kg),
        thruster_firings=int(record.thruster_firings),
        bank_reversals=int(record.bank_reversals),
        max_attitude_error_rad=max_attitude_error_rad(record),
        torque_command_saturation_fraction=share,
        max_torque_command_n_m=peak,
    )


def summary_from_statistics(
    stats: FlightStatistics,
    *,
    target_latitude_rad: float,
    target_longitude_rad: float,
    end_altitude_m: float,
    wall_time_s: float,
    engine: str,
    seed: int,
    config_hash: str,
) -> dict[str, Any]:
    """The summary table (SUMMARY_KEYS) of a flight's statistics; see :func:`flight_summary`."""
    miss, along, right = miss_components(
        stats.landing_latitude_rad,
        stats.landing_longitude_rad,
        stats.landing_heading_rad,
        target_latitude_rad,
        target_longitude_rad,
        end_altitude_m,
    )
    sim_time_s = stats.sim_time_s
    return {
        "completed": True,
        "end_condition": "altitude" if stats.crossed else "time_limit",
        "miss_distance_km": miss / 1000.0,
        "downrange_error_km": along / 1000.0,
        "crossrange_error_km": right / 1000.0,
        "flight_time_s": stats.landing_time_s,
        "peak_load_factor_g": stats.peak_load_factor_g,
        "peak_heat_flux_kw_m2": stats.peak_heat_flux_w_m2 / 1000.0,
        "heat_load_mj_m2": stats.heat_load_j_m2 / 1e6,
        "peak_dynamic_pressure_kpa": stats.peak_dynamic_pressure_pa / 1000.0,
        "propellant_kg": stats.propellant_used_kg,
        "thruster_firings": stats.thruster_firings,
        "bank_reversals": stats.bank_reversals,
        "max_attitude_error_deg": float(np.degrees(stats.max_attitude_error_rad)),
        **{
            f"torque_command_saturation_fraction_{a}": v
            for a, v in zip("xyz", stats.torque_command_saturation_fraction, strict=True)
        },
        **{
            f"max_torque_command_{a}_n_m": v
            for a, v in zip("xyz", stats.max_torque_command_n_m, strict=True)
        },
        "sim_time_s": sim_time_s,
        "wall_time_s": float(wall_time_s),
        "real_time_factor": sim_time_s / wall_time_s if wall_time_s > 0 else float("inf"),
        "engine": engine,
        "seed": int(seed),
        "config_hash": config_hash,
    }


def flight_summary(
    record: FlightRecord,
    *,
    target_latitude_rad: float,
    target_longitude_rad: float,
    end_altitude_m: float,
    wall_time_s: float,
    engine: str,
    seed: int,
    config_hash: str,
    torque_amplitude_n_m: Sequence[float] | None = None,
) -> dict[str, Any]:
    """The summary table of a run (see SUMMARY_KEYS for the fields; SI-derived units in names).

    torque_amplitude_n_m: the modulator amplitudes E (N m) the saturation shares refer to.

    `end_condition` is "altitude" when the flight crossed the end altitude (the miss is then the
    landing miss) or "time_limit" (miss and flight time refer to the last state). The caller sets
    `completed` False for a run that failed or was interrupted.
    """
    return summary_from_statistics(
        flight_statistics(record, end_altitude_m, torque_amplitude_n_m),
        target_latitude_rad=target_latitude_rad,
        target_longitude_rad=target_longitude_rad,
        end_altitude_m=end_altitude_m,
        wall_time_s=wall_time_s,
        engine=engine,
        seed=seed,
        config_hash=config_hash,
    )


def format_summary(summary: Mapping[str, Any]) -> str:
    """The summary as an aligned two-column text table."""
    width = max(len(k) for k in summary)
    lines = []
    for key, value in summary.items():
        text = f"{value:.6g}" if isinstance(value, float) else str(value)
        lines.append(f"{key:<{width}}  {text}")
    return "\n".join(lines)


def summarise(
    record: FlightRecord, config: Any, *, wall_time_s: float, engine: str
) -> dict[str, Any]:
    """The summary of a flight flown with a run configuration (acrv_sim.run_config.RunConfig): its
    target, end altitude and modulator amplitudes; an ideal (continuous) actuator fired nothing."""
    if config.scenario["vehicle"]["rcs"]["actuator"] == "continuous":
        record = replace(record, thruster_firings=0)  # an ideal actuator: no thrusters fired
    target = config.scenario["target"]
    return flight_summary(
        record,
        target_latitude_rad=float(np.radians(target["latitude_deg"])),
        target_longitude_rad=float(np.radians(target["longitude_deg"])),
        end_altitude_m=float(config.scenario["termination"]["altitude_m"]),
        wall_time_s=wall_time_s,
        engine=engine,
        seed=config.seed,
        config_hash=config.hash(),
        torque_amplitude_n_m=config.fsw_config().modulator.torque_amplitude_n_m,
    )
