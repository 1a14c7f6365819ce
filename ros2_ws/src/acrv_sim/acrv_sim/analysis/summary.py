"""The run summary, computed the same way from a bag (ROS engine) or from memory (in-process).

Landing point = where the trajectory crosses the end altitude (drogue opening, 7 km), linearly
interpolated between the two plant states around the crossing. Its miss from the target is
resolved in the target's local east-north plane (WGS-84 ECEF difference projected on the
target's tangent plane; error below 0.1 % for misses of tens of km) into down-range (along the
approach azimuth: that of the great circle from the configured entry point arriving at the target,
`RunConfig.approach_azimuth_rad`; positive = long) and cross-range (positive to the right of it).
One axis for every flight of a configuration: the heading at the crossing would not do, since a
capsule that overflies the target and descends near the vertical turns its heading anywhere.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from acrv_gnc.frames import geodetic_to_ecef, ned_from_ecef_matrix
from acrv_gnc.thrusters import THRUSTER_TORQUE_BODY_N_M
from acrv_sim.config.run_config import RunConfig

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


def miss_components(
    latitude_rad: float,
    longitude_rad: float,
    along_azimuth_rad: float,
    target_latitude_rad: float,
    target_longitude_rad: float,
    altitude_m: float,
) -> tuple[float, float, float]:
    """(miss, down-range error, cross-range error) in metres of a point from the target, the
    down-range along ``along_azimuth_rad`` (from north toward east), the cross-range to its right."""
    point = geodetic_to_ecef(latitude_rad, longitude_rad, altitude_m)
    target = geodetic_to_ecef(target_latitude_rad, target_longitude_rad, altitude_m)
    ned = ned_from_ecef_matrix(target_latitude_rad, target_longitude_rad) @ (point - target)
    north, east = float(ned[0]), float(ned[1])
    along = north * np.cos(along_azimuth_rad) + east * np.sin(along_azimuth_rad)
    right = -north * np.sin(along_azimuth_rad) + east * np.cos(along_azimuth_rad)
    return float(np.hypot(north, east)), float(along), float(right)


#: half the largest torque one thruster gives on each body axis (N m; `firing_axes`)
_FIRING_THRESHOLD_N_M = 0.5 * np.max(np.abs(THRUSTER_TORQUE_BODY_N_M), axis=0)


def firing_axes(thrust_torque_body_n_m: FloatArray) -> NDArray[np.bool_]:
    """Which body axes the RCS is firing on (..., 3), from the thrust torque the plant applied:
    above half the torque one thruster of the nominal couple gives on that axis (a misaligned
    thruster's cross-axis torque is a few per cent of it)."""
    return np.abs(np.asarray(thrust_torque_body_n_m)) > _FIRING_THRESHOLD_N_M


def count_firings(thrust_torque_body_n_m: FloatArray) -> int:
    """Off -> on transitions summed over the three axes, of a (steps, 3) thrust-torque series
    (a pulse on at the first step counts): the pulses the vehicle really fired."""
    on = firing_axes(np.asarray(thrust_torque_body_n_m).reshape(-1, 3))
    if on.shape[0] == 0:
        return 0
    return int(np.sum(on[0]) + np.sum(on[1:] & ~on[:-1]))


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


#: the plant-state fields `StatisticsAccumulator.add_states` reads
STATISTICS_STATE_FIELDS = (
    "latitude_rad",
    "longitude_rad",
    "altitude_m",
    "heading_rad",
    "load_factor_g",
    "heat_flux_w_m2",
    "dynamic_pressure_pa",
    "heat_load_j_m2",
)
#: the state columns kept for the landing point, in `StatisticsAccumulator.last`'s order
_TRACK = ("time_s", "latitude_rad", "longitude_rad", "heading_rad", "altitude_m")


class StatisticsAccumulator:
    """The FlightStatistics of N flights, accumulated from their states, reference attitudes and
    torque commands in time order: a whole record at once (`flight_statistics`) or one step at a
    time (the in-process engine's campaigns, O(N) memory). The one implementation of the
    summary's statistics; every value comes out the same whichever way it was fed.

    Each `add_*` takes a block of T rows (steps) for the N vehicles and `active` (T, N): the rows
    that belong to each vehicle's flight (a vehicle that has ended has no active rows after its
    end; the statistics cover exactly its active rows).

    Landing: the first active state at or below the end altitude, interpolated linearly against
    the state before it (time, latitude, longitude, and the heading through its sine and cosine);
    a flight whose first state is already below never crosses, and one that never crosses lands
    at its last state. Peaks over the states, heat load at the last state; attitude error: the
    largest rotation angle between the attitude and the reference from `attitude_error_start_s`
    on (nan if none); torque commands: the share of control ticks with abs(u_i) > E_i and the
    largest abs(u_i) per body axis (nan without commands, shares nan without E).
    """

    def __init__(
        self,
        n: int,
        end_altitude_m: float,
        torque_amplitude_n_m: ArrayLike | None = None,
        attitude_error_start_s: float = ATTITUDE_ERROR_START_S,
    ) -> None:
        self.end_altitude_m = float(end_altitude_m)
        self.amplitude = (
            None if torque_amplitude_n_m is None else np.asarray(torque_amplitude_n_m, float)
        )
        self.attitude_error_start_s = attitude_error_start_s
        self.states = np.zeros(n, dtype=np.int64)  # active states seen
        self.last = np.zeros((n, 6))  # time, latitude, longitude, heading, altitude, heat load
        self.peaks = np.full((n, 3), -np.inf)  # load factor, heat flux, dynamic pressure
        self.decided = np.zeros(n, dtype=bool)  # first state at/below the end altitude seen
        self.crossed = np.zeros(n, dtype=bool)
        self.landing = np.zeros((n, 4))  # time, latitude, longitude, heading at the crossing
        self.attitude_error = np.full(n, np.nan)
        self.ticks = np.zeros(n, dtype=np.int64)
        self.ticks_over = np.zeros((n, 3), dtype=np.int64)
        self.command_peak = np.full((n, 3), -np.inf)

    def add_states(self, time_s: ArrayLike, outputs: Mapping[str, Any], active: ArrayLike) -> None:
        """time_s (T,); outputs: latitude_rad, longitude_rad, altitude_m, heading_rad,
        load_factor_g, heat_flux_w_m2, dynamic_pressure_pa, heat_load_j_m2, each (T, N)."""
        on = np.asarray(active, dtype=bool)
        rows, n = on.shape

        def column(values: Any) -> FloatArray:
            a = np.asarray(values, dtype=np.float64)
            return a if a.shape == (rows, n) else np.broadcast_to(a, (rows, n))

        t = column(np.asarray(time_s, dtype=np.float64)[:, None])
        # the track kept for the landing: time, latitude, longitude, heading, altitude
        track = [t] + [column(outputs[key]) for key in _TRACK[1:]]
        below = on & (track[4] <= self.end_altitude_m) & ~self.decided
        if below.any():
            self._cross(below, track)
        count = on.sum(axis=0)
        seen = count > 0
        if rows == 1:

            def last(values: FloatArray) -> FloatArray:
                return values[0]
        else:
            last_row = np.maximum(count - 1, 0)  # active rows come first: a flight never restarts
            vehicles = np.arange(n)

            def last(values: FloatArray) -> FloatArray:
                return values[last_row, vehicles]

        everyone = bool(seen.all())  # (no masking needed: the common case while all fly)
        for i, key in enumerate(("load_factor_g", "heat_flux_w_m2", "dynamic_pressure_pa")):
            values = column(outputs[key])
            peak = values[0] if rows == 1 else np.max(np.where(on, values, -np.inf), axis=0)
            if everyone:
                np.fmax(self.peaks[:, i], peak, out=self.peaks[:, i])
            else:
                self.peaks[:, i] = np.where(seen, np.fmax(self.peaks[:, i], peak), self.peaks[:, i])
        for i, values in enumerate((*track, column(outputs["heat_load_j_m2"]))):
            if everyone:
                self.last[:, i] = last(values)
            else:
                self.last[:, i] = np.where(seen, last(values), self.last[:, i])
        self.states += count

    def _cross(self, below: NDArray[np.bool_], track: list[FloatArray]) -> None:
        """Record the landing of the vehicles with a first state at/below the end altitude."""
        first = np.argmax(below, axis=0)
        vehicles = np.nonzero(below.any(axis=0))[0]
        row = first[vehicles]
        has_before = (row > 0) | (self.states[vehicles] > 0)
        crossing, row = vehicles[has_before], row[has_before]
        self.decided[vehicles] = True
        if not crossing.size:
            return
        after = np.stack([values[row, crossing] for values in track], axis=-1)
        previous = np.stack([values[np.maximum(row - 1, 0), crossing] for values in track], -1)
        before = np.where((row > 0)[:, None], previous, self.last[crossing, :5])
        h0, h1 = before[:, 4], after[:, 4]
        same = h0 == h1
        w = np.where(same, 1.0, (h0 - self.end_altitude_m) / np.where(same, 1.0, h0 - h1))

        def lerp(a: FloatArray, b: FloatArray) -> FloatArray:
            return a + w * (b - a)

        self.landing[crossing, 0] = lerp(before[:, 0], after[:, 0])
        self.landing[crossing, 1] = lerp(before[:, 1], after[:, 1])
        self.landing[crossing, 2] = lerp(before[:, 2], after[:, 2])
        self.landing[crossing, 3] = np.arctan2(
            lerp(np.sin(before[:, 3]), np.sin(after[:, 3])),
            lerp(np.cos(before[:, 3]), np.cos(after[:, 3])),
        )
        self.crossed[crossing] = True

    def add_references(
        self,
        time_s: ArrayLike,
        reference_orientation: ArrayLike,
        orientation: ArrayLike,
        active: ArrayLike,
    ) -> None:
        """The reference attitude q_hat and the attitude q (T, N, 4) at the same T steps."""
        t = np.asarray(time_s, dtype=np.float64)
        late = t >= self.attitude_error_start_s
        if not late.any():
            return
        on = np.asarray(active, dtype=bool) & late[:, None]
        dots = np.abs(np.sum(np.asarray(orientation) * np.asarray(reference_orientation), axis=-1))
        angle = 2.0 * np.arccos(np.clip(dots, -1.0, 1.0))
        block = np.max(np.where(on, angle, -np.inf), axis=0, initial=-np.inf)
        self.attitude_error = np.where(
            on.any(axis=0), np.fmax(self.attitude_error, block), self.attitude_error
        )

    def add_commands(self, torque_n_m: ArrayLike, active: ArrayLike) -> None:
        """The attitude law's continuous command u (T, N, 3), N m."""
        on = np.asarray(active, dtype=bool)
        u = np.abs(np.asarray(torque_n_m, dtype=np.float64))
        self.ticks += on.sum(axis=0)
        if self.amplitude is not None:
            self.ticks_over += (on[..., None] & (u > self.amplitude)).sum(axis=0)
        block = np.max(np.where(on[..., None], u, -np.inf), axis=0, initial=-np.inf)
        self.command_peak = np.maximum(self.command_peak, block)

    def statistics(
        self, propellant_used_kg: ArrayLike, thruster_firings: ArrayLike, bank_reversals: ArrayLike
    ) -> list[FlightStatistics]:
        """One FlightStatistics per vehicle (with its propellant, firings and reversals)."""
        n = self.states.size
        propellant = np.broadcast_to(np.asarray(propellant_used_kg, dtype=np.float64), (n,))
        firings = np.broadcast_to(np.asarray(thruster_firings), (n,))
        reversals = np.broadcast_to(np.asarray(bank_reversals), (n,))
        ticks = np.maximum(self.ticks, 1)[:, None]
        share = self.ticks_over / ticks if self.amplitude is not None else np.full((n, 3), np.nan)
        share = np.where(self.ticks[:, None] > 0, share, np.nan)
        peak = np.where(self.ticks[:, None] > 0, self.command_peak, np.nan)
        out = []
        for i in range(n):
            landing = self.landing[i] if self.crossed[i] else self.last[i, :4]
            out.append(
                FlightStatistics(
                    crossed=bool(self.crossed[i]),
                    landing_time_s=float(landing[0]),
                    landing_latitude_rad=float(landing[1]),
                    landing_longitude_rad=float(landing[2]),
                    landing_heading_rad=float(landing[3]),
                    sim_time_s=float(self.last[i, 0]),
                    peak_load_factor_g=float(self.peaks[i, 0]),
                    peak_heat_flux_w_m2=float(self.peaks[i, 1]),
                    heat_load_j_m2=float(self.last[i, 5]),
                    peak_dynamic_pressure_pa=float(self.peaks[i, 2]),
                    propellant_used_kg=float(propellant[i]),
                    thruster_firings=int(firings[i]),
                    bank_reversals=int(reversals[i]),
                    max_attitude_error_rad=float(self.attitude_error[i]),
                    torque_command_saturation_fraction=(
                        float(share[i, 0]),
                        float(share[i, 1]),
                        float(share[i, 2]),
                    ),
                    max_torque_command_n_m=(
                        float(peak[i, 0]),
                        float(peak[i, 1]),
                        float(peak[i, 2]),
                    ),
                )
            )
        return out


def flight_statistics(
    record: FlightRecord,
    end_altitude_m: float,
    torque_amplitude_n_m: Sequence[float] | None = None,
) -> FlightStatistics:
    """The FlightStatistics of a full flight record (E per axis for the saturation shares)."""
    accumulator = StatisticsAccumulator(1, end_altitude_m, torque_amplitude_n_m)
    steps = record.time_s.shape[0]
    accumulator.add_states(
        record.time_s,
        {key: np.asarray(getattr(record, key))[:, None] for key in STATISTICS_STATE_FIELDS},
        np.ones((steps, 1), dtype=bool),
    )
    # the reference attitudes at the steps that have a state
    index = {int(s): i for i, s in enumerate(record.state_step)}
    pairs = [(index[int(s)], k) for k, s in enumerate(record.reference_step) if int(s) in index]
    state_rows = np.array([i for i, _ in pairs], dtype=np.int64)
    reference_rows = np.array([k for _, k in pairs], dtype=np.int64)
    accumulator.add_references(
        record.time_s[state_rows],
        np.asarray(record.reference_orientation).reshape(-1, 4)[reference_rows][:, None],
        np.asarray(record.orientation).reshape(-1, 4)[state_rows][:, None],
        np.ones((state_rows.size, 1), dtype=bool),
    )
    commands = np.asarray(record.torque_command, dtype=np.float64).reshape(-1, 3)
    accumulator.add_commands(commands[:, None], np.ones((commands.shape[0], 1), dtype=bool))
    (statistics,) = accumulator.statistics(
        record.propellant_used_kg, record.thruster_firings, record.bank_reversals
    )
    return statistics


def summary_from_statistics(
    stats: FlightStatistics,
    *,
    target_latitude_rad: float,
    target_longitude_rad: float,
    approach_azimuth_rad: float,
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
        approach_azimuth_rad,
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
    approach_azimuth_rad: float,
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
        approach_azimuth_rad=approach_azimuth_rad,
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
    record: FlightRecord, config: RunConfig, *, wall_time_s: float, engine: str
) -> dict[str, Any]:
    """The summary of a flight flown with a run configuration: its
    target, end altitude and modulator amplitudes; an ideal (continuous) actuator fired nothing."""
    if config.scenario.vehicle.rcs.continuous:
        record = replace(record, thruster_firings=0)  # an ideal actuator: no thrusters fired
    target_latitude_rad, target_longitude_rad = config.target_rad
    return flight_summary(
        record,
        target_latitude_rad=target_latitude_rad,
        target_longitude_rad=target_longitude_rad,
        approach_azimuth_rad=config.approach_azimuth_rad,
        end_altitude_m=config.scenario.termination.altitude_m,
        wall_time_s=wall_time_s,
        engine=engine,
        seed=config.seed,
        config_hash=config.hash(),
        torque_amplitude_n_m=config.fsw_config().modulator.torque_amplitude_n_m,
    )
