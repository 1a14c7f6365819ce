"""`./acrv report DIR`: the paper's result figures (Figs. 2-6, 8-11) and more, from a run's bag.

Writes DIR/report/: one PNG per figure (matplotlib, Agg backend) and report.md embedding them
with the run's summary table (DIR/summary.json; computed from the bag and DIR/config.yaml when a
run directory has none, e.g. a `./acrv replay --fsw` output). Every quantity comes from the
recorded messages:

* Fig. 2  quaternion tracking errors q1, q2: TorqueCommand.quaternion_error (q-hat - q)
* Fig. 3  rate error w_x: TorqueCommand.angular_velocity_error.x
* Fig. 4  control torque M_x: TorqueCommand.torque.x (continuous u) and ThrusterCommand.torque.x
* Fig. 5  geodetic altitude: VehicleState.altitude_m, nominal = the guidance reference trajectory
* Fig. 6  ground track of the last 340 s, actual and nominal
* Fig. 8  q1 with thrusters: VehicleState.orientation.x and AttitudeReference.orientation.x
* Fig. 9  w_x with thrusters: VehicleState.angular_velocity.x and AttitudeReference.angular_velocity.x
* Fig. 10 alpha, beta errors: VehicleState alpha/beta minus GuidanceCommand alpha/beta
* Fig. 11 bank angle: VehicleState.bank_angle_rad, GuidanceCommand bank_angle_rad (F(s)) and
  bank_angle_raw_rad
* load factor, heat flux, dynamic pressure against 4 g, 500 kW/m^2, 15 kPa; RCS firing chart
  (ThrusterCommand.axis_state) with propellant used.
* sensors (ins_gnss bags; left out of a bag without the sensor topics): the IMU's sensed specific
  force |Imu.linear_acceleration| against the truth's aerodynamic one (VehicleState.load_factor_g
  x g0) and its rates Imu.angular_velocity against VehicleState.angular_velocity; the GNSS
  fixes (NavSatFix.status at each epoch, against altitude and the blackout) with those the filter
  used (NavState.gnss_fix_used) and its largest innovation test ratio (NavState.gnss_test_ratio).
* environment: Mach (VehicleState.mach) against time; the wind profile flown (north, east against
  altitude) and the wind along the trajectory; the density flown over US76 along the trajectory.
  The bag holds neither wind nor density: both are rebuilt from the run directory's
  scenario.yaml (else config.yaml) and, for a `./acrv run --case` run, its dispersion.json,
  through PlantCore's own environment tables, at the recorded altitudes
  (:func:`flown_environment`).

Time axes are sim time in seconds. The figure functions take a `FlightLog` and are pure apart
from writing their PNG.
"""

from __future__ import annotations

import json
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from acrv_gnc.constants import STANDARD_GRAVITY_M_S2
from acrv_gnc.sensor_messages import STATUS_FIX
from acrv_gnc.topics import (
    ATTITUDE_REFERENCE,
    GNSS_FIX,
    GUIDANCE_COMMAND,
    IMU,
    NAV_STATE,
    PLANT_STATE,
    RCS_COMMAND,
    TORQUE_COMMAND,
)
from acrv_sim.recording.flight_log import FlightLog, describe_topics

FloatArray = NDArray[np.float64]
GROUND_TRACK_WINDOW_S = 340.0
LOAD_FACTOR_LIMIT_G = 4.0
HEAT_FLUX_LIMIT_KW_M2 = 500.0
DYNAMIC_PRESSURE_LIMIT_KPA = 15.0
FIGURE_SIZE = (10.0, 5.2)
DPI = 110
AXIS_NAMES = ("x (roll)", "y", "z")


class ReportError(RuntimeError):
    """The report cannot be made; the message names what is missing."""


@dataclass
class Nominal:
    """The nominal (reference) entry against time, for the actual-vs-nominal figures."""

    time_s: FloatArray
    altitude_m: FloatArray
    latitude_rad: FloatArray
    longitude_rad: FloatArray
    load_factor_g: FloatArray | None = None
    heat_flux_w_m2: FloatArray | None = None
    dynamic_pressure_pa: FloatArray | None = None
    source: str = ""


def load_nominal(path: Path | None = None) -> Nominal | None:
    """The guidance reference trajectory (`ReferenceTrajectory.load()`), or None if unavailable."""
    from acrv_gnc.guidance import ReferenceTrajectory

    try:
        reference = ReferenceTrajectory.load(path)
    except (FileNotFoundError, ValueError, KeyError):
        return None
    arrays = reference.arrays
    return Nominal(
        time_s=np.asarray(arrays["time_s"]),
        altitude_m=np.asarray(arrays["altitude_m"]),
        latitude_rad=np.asarray(arrays["latitude_rad"]),
        longitude_rad=np.asarray(arrays["longitude_rad"]),
        load_factor_g=np.asarray(arrays["load_factor"]) if "load_factor" in arrays else None,
        heat_flux_w_m2=np.asarray(arrays["heat_flux_w_m2"]) if "heat_flux_w_m2" in arrays else None,
        dynamic_pressure_pa=(
            np.asarray(arrays["dynamic_pressure_pa"]) if "dynamic_pressure_pa" in arrays else None
        ),
        source=str(reference.path),
    )


# -- helpers --------------------------------------------------------------------------------------


def wrap_rad(angle: ArrayLike) -> FloatArray:
    """Angles wrapped to [-pi, pi)."""
    return np.asarray((np.asarray(angle) + np.pi) % (2.0 * np.pi) - np.pi, dtype=np.float64)


def hold_at(times: FloatArray, sample_times: FloatArray, values: FloatArray) -> FloatArray:
    """Zero-order hold of `values` (given at `sample_times`, increasing) at `times`."""
    index = np.clip(
        np.searchsorted(sample_times, times, side="right") - 1, 0, len(sample_times) - 1
    )
    return np.asarray(values)[index]


def unwrap_longitude(longitude_rad: FloatArray) -> FloatArray:
    """Longitude in degrees, unwrapped so a track across the antimeridian stays continuous."""
    return np.degrees(np.unwrap(np.asarray(longitude_rad)))


def _require(log: FlightLog, topic: str) -> dict[str, np.ndarray]:
    columns = log.topics.get(topic) or {}
    if not columns:
        where = f"bag {log.bag_dir}" if log.bag_dir is not None else "the bag"
        holds = f"; it holds {describe_topics(log.recorded)}" if log.recorded else ""
        msg = f"{where}: no {topic} messages; every figure of the report needs this topic{holds}"
        raise ReportError(msg)
    return columns


def _figure(
    title: str, rows: int = 1, height: float | None = None, sharex: bool = True
) -> tuple[Any, Any]:
    import matplotlib.pyplot as plt

    size = (FIGURE_SIZE[0], height if height is not None else FIGURE_SIZE[1])
    fig, axes = plt.subplots(rows, 1, figsize=size, sharex=sharex and rows > 1, squeeze=False)
    fig.suptitle(title, fontsize=13)
    return fig, [a for a in axes[:, 0]]


def _finish(fig: Any, axes: Sequence[Any], path: Path, xlabel: str = "sim time t [s]") -> Path:
    import matplotlib.pyplot as plt

    for ax in axes:
        ax.grid(True, alpha=0.35)
        if ax.get_legend_handles_labels()[0]:
            ax.legend(loc="best", fontsize=9, framealpha=0.85)
    if xlabel:
        axes[-1].set_xlabel(xlabel)
    fig.tight_layout()
    fig.savefig(path, dpi=DPI)
    plt.close(fig)
    return path


# -- figures --------------------------------------------------------------------------------------


def fig_quaternion_errors(log: FlightLog, path: Path) -> Path:
    """Paper Fig. 2: quaternion tracking errors e_q1, e_q2 (q-hat - q)."""
    torque = _require(log, TORQUE_COMMAND)
    fig, (ax,) = _figure("Quaternion tracking errors q1, q2 (cf. paper Fig. 2)")
    t, error = torque["time_s"], torque["quaternion_error"]
    ax.plot(t, error[:, 0], "-", color="tab:blue", lw=1.2, label="q1 error")
    ax.plot(t, error[:, 1], ":", color="tab:red", lw=1.6, label="q2 error")
    ax.set_ylabel("quaternion error [-]")
    return _finish(fig, [ax], path)


def fig_rate_error(log: FlightLog, path: Path) -> Path:
    """Paper Fig. 3: angular velocity error e_wx (w-hat - w)."""
    torque = _require(log, TORQUE_COMMAND)
    fig, (ax,) = _figure("Angular velocity error w_x (cf. paper Fig. 3)")
    ax.plot(
        torque["time_s"], torque["angular_velocity_error"][:, 0], "-", lw=1.0, label="w_x error"
    )
    ax.set_ylabel("w_x error [rad/s]")
    return _finish(fig, [ax], path)


def fig_torque_mx(log: FlightLog, path: Path) -> Path:
    """Paper Fig. 4: control torque M_x, continuous u and the modulator's pulses; zoom on the peak."""
    torque = _require(log, TORQUE_COMMAND)
    rcs = _require(log, RCS_COMMAND)
    fig, axes = _figure("Control torque M_x (cf. paper Fig. 4)", rows=2, height=7.5, sharex=False)
    t, u = torque["time_s"], torque["torque"][:, 0]
    tp, pulsed = rcs["time_s"], rcs["torque"][:, 0]
    peak = float(t[int(np.argmax(np.abs(u)))]) if len(u) else 0.0
    window = (max(peak - 15.0, float(t[0])), min(peak + 15.0, float(t[-1])))
    for ax, zoom in zip(axes, (False, True), strict=True):
        ax.step(
            tp, pulsed, where="post", color="tab:orange", lw=0.8, alpha=0.8, label="pulsed (RCS)"
        )
        ax.plot(t, u, "-", color="tab:blue", lw=1.3, label="continuous u (Theorem 2)")
        ax.set_ylabel("M_x [N m]")
        if zoom:
            ax.set_xlim(*window)
            ax.set_title(
                f"zoom: 15 s either side of the largest |u_x| (t = {peak:.1f} s)", fontsize=10
            )
    return _finish(fig, axes, path)


def fig_altitude(log: FlightLog, nominal: Nominal | None, path: Path) -> Path:
    """Paper Fig. 5: geodetic altitude, actual and nominal."""
    state = _require(log, PLANT_STATE)
    fig, (ax,) = _figure("Geodetic altitude, actual and nominal (cf. paper Fig. 5)")
    ax.plot(state["time_s"], state["altitude_m"] / 1000.0, "-", lw=1.6, label="actual")
    if nominal is not None:
        span = _within(nominal.time_s, state["time_s"])
        ax.plot(
            nominal.time_s[span],
            nominal.altitude_m[span] / 1000.0,
            "--",
            lw=1.4,
            label="nominal (reference trajectory)",
        )
    ax.set_ylabel("geodetic altitude [km]")
    return _finish(fig, [ax], path)


def _within(times: FloatArray, flown: FloatArray) -> NDArray[np.bool_]:
    """Samples of a nominal history inside the flown sim-time span (a short run: its phase only)."""
    return np.asarray((times >= flown[0]) & (times <= flown[-1] + 1.0))


def _last(times: FloatArray, window_s: float) -> NDArray[np.bool_]:
    return np.asarray(times >= times[-1] - window_s)


def fig_ground_track(
    log: FlightLog, nominal: Nominal | None, path: Path, target_deg: tuple[float, float] | None
) -> Path:
    """Paper Fig. 6: ground track of the last 340 s, actual and nominal (geodetic degrees).

    The nominal is drawn over the same sim-time window as the actual track.
    """
    state = _require(log, PLANT_STATE)
    fig, (ax,) = _figure(f"Ground track, last {GROUND_TRACK_WINDOW_S:.0f} s (cf. paper Fig. 6)")
    keep = _last(state["time_s"], GROUND_TRACK_WINDOW_S)
    lon = unwrap_longitude(state["longitude_rad"])[keep]
    ax.plot(lon, np.degrees(state["latitude_rad"][keep]), "-", lw=1.6, label="actual")
    ax.plot(lon[-1:], np.degrees(state["latitude_rad"][keep][-1:]), "o", color="tab:blue", ms=5)
    if nominal is not None:
        # the nominal over the same sim-time window (a short run is compared with the same phase)
        t_actual = state["time_s"][keep]
        nkeep = (nominal.time_s >= t_actual[0]) & (nominal.time_s <= t_actual[-1])
        ax.plot(
            unwrap_longitude(nominal.longitude_rad)[nkeep],
            np.degrees(nominal.latitude_rad[nkeep]),
            ":",
            lw=2.0,
            color="tab:red",
            label="nominal",
        )
    if target_deg is not None:
        lat_track = np.degrees(state["latitude_rad"][keep])
        near = (
            abs(target_deg[0] - np.clip(target_deg[0], lat_track.min(), lat_track.max())) < 1.0
            and abs(target_deg[1] - np.clip(target_deg[1], lon.min(), lon.max())) < 1.0
        )
        if near:
            ax.plot(target_deg[1], target_deg[0], "x", color="k", ms=10, mew=2, label="target")
        else:  # a partial flight: keep the scale of the track, name the target
            ax.plot([], [], "x", color="k", ms=10, mew=2,
                    label=f"target (off the plot: {target_deg[0]:.2f}, {target_deg[1]:.2f} deg)")  # fmt: skip
    ax.set_ylabel("geodetic latitude [deg]")
    ax.set_aspect("equal", adjustable="datalim")
    return _finish(fig, [ax], path, xlabel="longitude [deg]")


def fig_q1_tracking(log: FlightLog, path: Path) -> Path:
    """Paper Fig. 8: q1 with thrusters, actual (truth) and reference (q-hat)."""
    state = _require(log, PLANT_STATE)
    reference = _require(log, ATTITUDE_REFERENCE)
    fig, (ax,) = _figure("Quaternion q1 tracking with thrusters (cf. paper Fig. 8)")
    ax.plot(state["time_s"], state["orientation"][:, 0], "-", lw=1.4, label="actual q1")
    ax.plot(
        reference["time_s"],
        reference["orientation"][:, 0],
        ":",
        lw=1.8,
        color="tab:red",
        label="reference q1",
    )
    ax.set_ylabel("q1 [-]")
    return _finish(fig, [ax], path)


def fig_wx_tracking(log: FlightLog, path: Path) -> Path:
    """Paper Fig. 9: w_x with thrusters, actual (truth) and reference (w-hat)."""
    state = _require(log, PLANT_STATE)
    reference = _require(log, ATTITUDE_REFERENCE)
    fig, (ax,) = _figure("Angular velocity w_x tracking with thrusters (cf. paper Fig. 9)")
    ax.plot(state["time_s"], state["angular_velocity"][:, 0], "-", lw=1.0, label="actual w_x")
    ax.plot(
        reference["time_s"],
        reference["angular_velocity"][:, 0],
        "--",
        lw=1.2,
        color="tab:red",
        label="reference w_x",
    )
    ax.set_ylabel("w_x [rad/s]")
    return _finish(fig, [ax], path)


def alpha_beta_errors(log: FlightLog) -> tuple[FloatArray, FloatArray, FloatArray]:
    """(t, alpha error, beta error) [s, rad, rad]: truth minus the command held at the plant steps."""
    state = _require(log, PLANT_STATE)
    guidance = _require(log, GUIDANCE_COMMAND)
    t = state["time_s"]
    alpha_cmd = hold_at(t, guidance["time_s"], guidance["angle_of_attack_rad"])
    beta_cmd = hold_at(t, guidance["time_s"], guidance["sideslip_rad"])
    return (
        t,
        wrap_rad(state["angle_of_attack_rad"] - alpha_cmd),
        wrap_rad(state["sideslip_rad"] - beta_cmd),
    )


def fig_alpha_beta_errors(log: FlightLog, path: Path) -> Path:
    """Paper Fig. 10: alpha and beta errors (truth minus commanded)."""
    t, alpha_error, beta_error = alpha_beta_errors(log)
    fig, (ax,) = _figure("Angle of attack and sideslip errors (cf. paper Fig. 10)")
    ax.plot(t, np.degrees(beta_error), "-.", lw=0.7, color="tab:red", label="beta error")
    ax.plot(t, np.degrees(alpha_error), "-", lw=0.8, color="tab:blue", label="alpha error")
    ax.set_ylabel("error [deg]")
    return _finish(fig, [ax], path)


def fig_bank_angle(log: FlightLog, path: Path) -> Path:
    """Paper Fig. 11: bank angle, actual and commanded (after F(s), and the raw 1 Hz command)."""
    state = _require(log, PLANT_STATE)
    guidance = _require(log, GUIDANCE_COMMAND)
    fig, (ax,) = _figure("Actual and commanded bank angle (cf. paper Fig. 11)")
    ax.plot(
        guidance["time_s"],
        np.degrees(wrap_rad(guidance["bank_angle_raw_rad"])),
        "-",
        lw=0.9,
        color="0.6",
        label="commanded, raw (guidance law, before F(s))",
    )
    ax.plot(
        state["time_s"], np.degrees(wrap_rad(state["bank_angle_rad"])), "-", lw=1.6, label="actual"
    )
    ax.plot(
        guidance["time_s"],
        np.degrees(wrap_rad(guidance["bank_angle_rad"])),
        "-.",
        lw=1.4,
        color="tab:red",
        label="commanded (after ITAE filter F(s))",
    )
    ax.set_ylabel("bank angle sigma [deg]")
    return _finish(fig, [ax], path)


def fig_loads(log: FlightLog, nominal: Nominal | None, path: Path) -> Path:
    """Load factor, stagnation heat flux and dynamic pressure against their limits."""
    state = _require(log, PLANT_STATE)
    fig, axes = _figure("Load factor, heat flux and dynamic pressure vs limits", rows=3, height=8.5)
    t = state["time_s"]
    panels = (
        ("load factor [g]", state["load_factor_g"], LOAD_FACTOR_LIMIT_G, "4 g limit",
         None if nominal is None else nominal.load_factor_g, 1.0),
        ("heat flux [kW/m^2]", state["heat_flux_w_m2"] / 1000.0, HEAT_FLUX_LIMIT_KW_M2,
         "500 kW/m^2 limit", None if nominal is None else nominal.heat_flux_w_m2, 1e-3),
        ("dynamic pressure [kPa]", state["dynamic_pressure_pa"] / 1000.0, DYNAMIC_PRESSURE_LIMIT_KPA,
         "15 kPa limit", None if nominal is None else nominal.dynamic_pressure_pa, 1e-3),
    )  # fmt: skip
    for ax, (label, values, limit, limit_label, nominal_values, scale) in zip(
        axes, panels, strict=True
    ):
        ax.plot(t, values, "-", lw=1.5, label=f"actual (peak {np.max(values):.3g})")
        if nominal is not None and nominal_values is not None:
            span = _within(nominal.time_s, t)
            ax.plot(
                nominal.time_s[span],
                nominal_values[span] * scale,
                "--",
                lw=1.1,
                color="0.45",
                label="nominal",
            )
        ax.axhline(limit, color="tab:red", lw=1.2, ls=(0, (6, 3)), label=limit_label)
        ax.set_ylabel(label)
        ax.set_ylim(bottom=0.0, top=max(limit, float(np.max(values))) * 1.12)
    return _finish(fig, axes, path)


def fig_thrusters(log: FlightLog, path: Path) -> Path:
    """RCS firing chart: modulator axis states (-1/0/+1) per axis and the propellant used."""
    rcs = _require(log, RCS_COMMAND)
    t, states = rcs["time_s"], rcs["axis_state"].astype(float)
    counts = rcs["firing_count"][-1]
    used = float(rcs["propellant_used_kg"][-1])
    fig, axes = _figure(
        f"RCS firings and propellant (total {used:.2f} kg, {int(np.sum(counts))} firings)",
        rows=4,
        height=8.5,
    )
    for i, ax in enumerate(axes[:3]):
        ax.fill_between(t, 0.0, states[:, i], step="post", color=f"C{i}", alpha=0.6, lw=0)
        ax.step(t, states[:, i], where="post", color=f"C{i}", lw=0.6)
        ax.set_yticks([-1, 0, 1])
        ax.set_ylim(-1.3, 1.3)
        ax.set_ylabel(f"axis {AXIS_NAMES[i]}\nstate [-]")
        ax.set_title(f"{int(counts[i])} firings", fontsize=9, loc="right")
    axes[3].plot(t, rcs["propellant_used_kg"], "-", color="k", lw=1.4, label="propellant used")
    axes[3].set_ylabel("propellant [kg]")
    return _finish(fig, axes, path)


def navigation_errors(log: FlightLog) -> dict[str, FloatArray]:
    """Navigation minus truth at each NavState's plant step: time, position / velocity error
    norms (m, m/s), attitude error angle (rad), and the filter's 3-sigma norms of the same (0 in
    the truth mode; acrv_gnc.nav_filter layout)."""
    from acrv_gnc.quaternion import dcm_from_quaternion

    nav, state = _require(log, NAV_STATE), _require(log, PLANT_STATE)
    index = {int(s): i for i, s in enumerate(np.asarray(state["step"]))}
    rows = [(j, index[int(s)]) for j, s in enumerate(np.asarray(nav["step"])) if int(s) in index]
    j, i = (np.array([r[n] for r in rows], dtype=np.int64) for n in (0, 1))
    d = dcm_from_quaternion(state["orientation"][i]) @ np.transpose(
        dcm_from_quaternion(nav["orientation"][j]), (0, 2, 1)
    )
    angle = 0.5 * np.linalg.norm(
        np.stack([d[:, 2, 1] - d[:, 1, 2], d[:, 0, 2] - d[:, 2, 0], d[:, 1, 0] - d[:, 0, 1]], 1),
        axis=1,
    )
    sigma = np.asarray(nav["error_sigma"])[j] if "error_sigma" in nav else np.zeros((len(j), 24))
    return {
        "time_s": np.asarray(state["time_s"])[i],
        "position_m": np.linalg.norm(nav["position_eci"][j] - state["position_eci"][i], axis=1),
        "velocity_m_s": np.linalg.norm(nav["velocity_eci"][j] - state["velocity_eci"][i], axis=1),
        "attitude_rad": angle,
        "position_3sigma_m": 3.0 * np.linalg.norm(sigma[:, 0:3], axis=1),
        "velocity_3sigma_m_s": 3.0 * np.linalg.norm(sigma[:, 3:6], axis=1),
        "attitude_3sigma_rad": 3.0 * np.linalg.norm(sigma[:, 6:9], axis=1),
    }


def fig_navigation_errors(log: FlightLog, path: Path) -> Path:
    """Navigation error (estimate minus truth) with the filter's 3-sigma (docs/navigation.md)."""
    e = navigation_errors(log)
    fig, axes = _figure("Navigation error and the filter's 3-sigma", rows=3, height=8.0)
    t = e["time_s"]
    for ax, key, bound, scale, label in (
        (axes[0], "position_m", "position_3sigma_m", 1.0, "position [m]"),
        (axes[1], "velocity_m_s", "velocity_3sigma_m_s", 1.0, "velocity [m/s]"),
        (axes[2], "attitude_rad", "attitude_3sigma_rad", 1e3, "attitude [mrad]"),
    ):
        ax.semilogy(t, np.maximum(e[key] * scale, 1e-12), "-", lw=1.0, label="|estimate - truth|")
        if np.any(e[bound] > 0):
            ax.semilogy(t, e[bound] * scale, "--", color="tab:red", lw=1.0, label="3 sigma")
        ax.set_ylabel(label)
    return _finish(fig, axes, path)


def has_sensors(log: FlightLog) -> bool:
    """True when the bag holds the sensor topics (a run in the ins_gnss navigation mode)."""
    return bool(log.topics.get(IMU)) and bool(log.topics.get(GNSS_FIX))


def fig_sensors(log: FlightLog, path: Path) -> Path:
    """The IMU against the truth, and the GNSS fixes through the blackout (ins_gnss bags)."""
    imu, fix = _require(log, IMU), _require(log, GNSS_FIX)
    state, nav = _require(log, PLANT_STATE), log.topics.get(NAV_STATE) or {}
    fig, axes = _figure("Sensors: IMU against truth, GNSS fixes", rows=4, height=10.0)
    t_imu, t_state = np.asarray(imu["time_s"]), np.asarray(state["time_s"])
    sensed = np.linalg.norm(np.asarray(imu["linear_acceleration"]), axis=1)
    truth = np.asarray(state["load_factor_g"]) * STANDARD_GRAVITY_M_S2
    axes[0].plot(t_imu, sensed, "-", lw=1.0, label="IMU |specific force|")
    axes[0].plot(t_state, truth, "--", color="k", lw=1.0, label="truth |aero force| / m")
    axes[0].set_ylabel("specific force [m/s^2]")
    rate, true_rate = np.asarray(imu["angular_velocity"]), np.asarray(state["angular_velocity"])
    for i, color in enumerate(("tab:blue", "tab:orange", "tab:green")):
        axis = "xyz"[i]
        axes[1].plot(t_imu, np.degrees(rate[:, i]), "-", color=color, lw=0.8, label=f"IMU {axis}")
        axes[1].plot(
            t_state, np.degrees(true_rate[:, i]), "--", color=color, lw=0.8, label=f"truth {axis}"
        )
    axes[1].set_ylabel("body rate [deg/s]")
    t_fix, status = np.asarray(fix["time_s"]), np.asarray(fix["status"])
    axes[2].step(t_fix, (status >= STATUS_FIX).astype(float), where="post", lw=1.0,
                 label="receiver fix (1) / none (0)")  # fmt: skip
    if nav and "gnss_fix_used" in nav:
        used = np.asarray(nav["gnss_fix_used"], dtype=bool)
        axes[2].plot(np.asarray(nav["time_s"])[used], np.ones(int(used.sum())) * 0.9, "|",
                     color="tab:red", label="fix used by the filter")  # fmt: skip
    axes[2].set_ylim(-0.1, 1.1)
    axes[2].set_ylabel("GNSS fix")
    twin = axes[2].twinx()
    twin.plot(t_state, np.asarray(state["altitude_m"]) / 1e3, ":", color="gray", lw=1.0)
    twin.set_ylabel("altitude [km]", color="gray")
    if nav and "gnss_test_ratio" in nav:
        ratio = np.asarray(nav["gnss_test_ratio"])
        keep = ratio > 0
        axes[3].semilogy(np.asarray(nav["time_s"])[keep], ratio[keep], ".", ms=3,
                         label="largest innovation test ratio")  # fmt: skip
    axes[3].set_ylabel("test ratio [-]")
    return _finish(fig, axes, path)


# -- environment ----------------------------------------------------------------------------------


@dataclass(frozen=True)
class FlownEnvironment:
    """The atmosphere and wind of a run, rebuilt from its scenario (and case), along its altitudes.

    profile_*: the wind profile the plant interpolates (its grid; empty without a profile);
    time_s / altitude_m: the recorded plant states; wind_*: north and east wind [m/s] at them
    (profile plus the constant wind); density_kg_m3 the density flown (table or model, times the
    density-perturbation profile), us76_density_kg_m3 the US76 table's at the same altitudes."""

    atmosphere: str
    wind_model: str
    case_file: str | None
    profile_altitude_m: FloatArray
    profile_north_m_s: FloatArray
    profile_east_m_s: FloatArray
    time_s: FloatArray
    altitude_m: FloatArray
    wind_north_m_s: FloatArray
    wind_east_m_s: FloatArray
    density_kg_m3: FloatArray
    us76_density_kg_m3: FloatArray

    @property
    def density_ratio(self) -> FloatArray:
        """Density flown over US76 [-] along the trajectory."""
        return np.asarray(self.density_kg_m3 / self.us76_density_kg_m3)


def flown_environment(
    scenario: Any,
    case: Any | None,
    time_s: ArrayLike,
    altitude_m: ArrayLike,
    case_file: str | None = None,
) -> FlownEnvironment:
    """Rebuild the environment a run flew: a one-vehicle PlantCore of `scenario` (a resolved
    Scenario) with the case's dispersion applied (`case`: a one-case BatchDispersion, as
    `./acrv run --case` flies it), its tables interpolated at altitude_m [m] (geodetic) the way
    the kernel does (models.kernel._atmosphere, _air_velocity_eci)."""
    from acrv_sim.models import kernel
    from acrv_sim.models.atmosphere import us76
    from acrv_sim.models.plant import PlantCore

    core = PlantCore(scenario, batch_size=1)
    if case is not None:
        case.plant_setup(core)
    params = core.params[0]
    h = np.asarray(altitude_m, dtype=np.float64)
    if params[kernel.P_ENV_ATMOSPHERE_TABLE] > 0.5:  # log-linear, end intervals extrapolated
        log_density = core.env_atmosphere[0, :, 0]
        position = (h - core.env_atmosphere_start_m) / core.env_atmosphere_step_m
        i = np.clip(np.floor(position), 0, log_density.size - 2).astype(np.intp)
        f = position - i
        rho = np.exp(log_density[i] + f * (log_density[i + 1] - log_density[i]))
    elif params[kernel.P_ATMOSPHERE_MODEL] > 0.5:
        rho = params[kernel.P_RHO0] * np.exp(-h / params[kernel.P_SCALE_HEIGHT])
    else:
        rho = us76(h).density_kg_m3
    perturbation = core.density_perturbation
    grid = perturbation.altitude_start_m + perturbation.altitude_step_m * np.arange(
        perturbation.factors.shape[1]
    )
    rho = rho * np.interp(h, grid, perturbation.factors[0])  # end values held
    constant = core.constant_wind_ned_m_s
    north = np.full_like(h, constant[0])
    east = np.full_like(h, constant[1])
    empty = np.zeros(0)
    profile = (empty, empty, empty)
    if params[kernel.P_ENV_WIND_PROFILE] > 0.5:  # linear, end values held
        wind = core.env_wind[0]
        wind_grid = core.env_wind_start_m + core.env_wind_step_m * np.arange(wind.shape[0])
        north = north + np.interp(h, wind_grid, wind[:, 0])
        east = east + np.interp(h, wind_grid, wind[:, 1])
        profile = (wind_grid, wind[:, 0] + constant[0], wind[:, 1] + constant[1])
    env = scenario.environment
    return FlownEnvironment(
        atmosphere=str(env.atmosphere),
        wind_model=str(env.wind.model),
        case_file=case_file,
        profile_altitude_m=profile[0],
        profile_north_m_s=profile[1],
        profile_east_m_s=profile[2],
        time_s=np.asarray(time_s, dtype=np.float64),
        altitude_m=h,
        wind_north_m_s=north,
        wind_east_m_s=east,
        density_kg_m3=np.asarray(rho, dtype=np.float64),
        us76_density_kg_m3=us76(h).density_kg_m3,
    )


def run_environment(run_dir: Path, log: FlightLog) -> FlownEnvironment | None:
    """The environment of the run in run_dir along its recorded plant states (scenario.yaml,
    else config.yaml's scenario; dispersion.json for a `--case` run); None without either file."""
    from acrv_sim.campaigns.dispersions import DispersionError, load_case_file
    from acrv_sim.config.run_config import load_run_config
    from acrv_sim.config.scenario import ScenarioError, load_scenario

    scenario_file, config_file = run_dir / "scenario.yaml", run_dir / "config.yaml"
    case_path = run_dir / "dispersion.json"
    try:
        if scenario_file.exists():
            scenario = load_scenario(scenario_file)
        elif config_file.exists():
            scenario = load_run_config(config_file).scenario
        else:
            return None
    except ScenarioError as error:
        raise ReportError(str(error)) from error
    try:
        case = load_case_file(case_path) if case_path.exists() else None
    except (DispersionError, ValueError, KeyError, TypeError, AttributeError) as error:
        msg = f"{case_path}: not a readable case draw ({type(error).__name__}: {error})"
        raise ReportError(msg) from error
    state = _require(log, PLANT_STATE)
    return flown_environment(
        scenario,
        case,
        state["time_s"],
        state["altitude_m"],
        case_file=case_path.name if case is not None else None,
    )


def fig_environment(log: FlightLog, environment: FlownEnvironment | None, path: Path) -> Path:
    """Mach against time; wind profile and wind along the trajectory; density over US76."""
    state = _require(log, PLANT_STATE)
    fig, axes = _figure("Environment flown: Mach, wind, density", rows=4, height=12.0, sharex=False)
    t = state["time_s"]
    axes[0].plot(t, state["mach"], "-", lw=1.5, label="Mach (VehicleState.mach)")
    axes[0].set_ylabel("Mach [-]")
    axes[0].set_xlabel("sim time t [s]")
    if environment is None:
        for ax in axes[1:]:
            ax.text(0.5, 0.5, "no scenario.yaml or config.yaml in the run directory: "
                    "wind and density not rebuilt", ha="center", va="center",
                    transform=ax.transAxes)  # fmt: skip
        return _finish(fig, axes, path, xlabel="")
    env = environment
    case = f", case {env.case_file}" if env.case_file else ""
    low, high = float(np.min(env.altitude_m)) / 1e3, float(np.max(env.altitude_m)) / 1e3
    ax = axes[1]
    if env.profile_altitude_m.size:
        km = env.profile_altitude_m / 1e3
        ax.plot(km, env.profile_north_m_s, "-", lw=1.3, label="north")
        ax.plot(km, env.profile_east_m_s, "-", lw=1.3, label="east")
        ax.set_title(f"wind model {env.wind_model}{case}: the profile flown", fontsize=10)
    else:
        ax.plot([0.0, max(high, 1.0)], [env.wind_north_m_s[0]] * 2, "-", lw=1.3, label="north")
        ax.plot([0.0, max(high, 1.0)], [env.wind_east_m_s[0]] * 2, "--", lw=1.3, label="east")
        ax.set_title(
            f"wind model {env.wind_model}: no profile, constant north "
            f"{env.wind_north_m_s[0]:g} m/s, east {env.wind_east_m_s[0]:g} m/s",
            fontsize=10,
        )
    ax.axvspan(low, high, color="0.85", alpha=0.6, lw=0, label="altitudes of the run")
    ax.set_xlabel("geodetic altitude [km]")
    ax.set_ylabel("wind [m/s]")
    ax = axes[2]
    ax.plot(env.time_s, env.wind_north_m_s, "-", lw=1.3, label="north")
    ax.plot(env.time_s, env.wind_east_m_s, "--", lw=1.3, label="east")
    ax.set_title("wind along the trajectory", fontsize=10)
    ax.set_xlabel("sim time t [s]")
    ax.set_ylabel("wind [m/s]")
    ax = axes[3]
    ratio = env.density_ratio
    ax.plot(env.altitude_m / 1e3, ratio, "-", lw=1.4, label=f"{env.atmosphere}{case} / US76")
    ax.axhline(1.0, color="0.5", lw=0.8, ls=":")
    if env.atmosphere == "us76" and np.all(ratio == 1.0):
        ax.set_title("atmosphere us76: density ratio 1 (the US76 table flown)", fontsize=10)
    else:
        ax.set_title(f"atmosphere {env.atmosphere}{case}: density over US76", fontsize=10)
    ax.set_xlabel("geodetic altitude [km]")
    ax.set_ylabel("density / US76 [-]")
    return _finish(fig, axes, path, xlabel="")


@dataclass(frozen=True)
class FigureSpec:
    """One figure of the report: file stem, heading, caption, the function drawing it, and
    whether the bag has what it draws (None: every bag)."""

    stem: str
    title: str
    caption: str
    draw: Callable[
        [FlightLog, Nominal | None, Path, tuple[float, float] | None, FlownEnvironment | None],
        Path,
    ]
    applies: Callable[[FlightLog], bool] | None = None


FIGURES: tuple[FigureSpec, ...] = (
    FigureSpec("fig02_quaternion_errors", "Paper Fig. 2: quaternion tracking errors", "Quaternion tracking errors q1, q2 (paper Fig. 2); TorqueCommand.quaternion_error = q-hat - q.",
               lambda log, nom, p, tgt, env: fig_quaternion_errors(log, p)),
    FigureSpec("fig03_rate_error_wx", "Paper Fig. 3: angular velocity error w_x", "Angular velocity error w_x (paper Fig. 3); TorqueCommand.angular_velocity_error.x = w-hat_x - w_x.",
               lambda log, nom, p, tgt, env: fig_rate_error(log, p)),
    FigureSpec("fig04_torque_mx", "Paper Fig. 4: control torque M_x", "Control torque M_x (paper Fig. 4): continuous law u_x and the modulator's pulsed torque; lower panel zooms on the largest |u_x|.",
               lambda log, nom, p, tgt, env: fig_torque_mx(log, p)),
    FigureSpec("fig05_altitude", "Paper Fig. 5: geodetic altitude", "Geodetic altitude, actual and nominal (paper Fig. 5); nominal = the guidance reference trajectory.",
               lambda log, nom, p, tgt, env: fig_altitude(log, nom, p)),
    FigureSpec("fig06_ground_track", "Paper Fig. 6: ground track, last 340 s", "Ground track of the last 340 s, actual and nominal over the same sim-time window (paper Fig. 6), geodetic coordinates.",
               lambda log, nom, p, tgt, env: fig_ground_track(log, nom, p, tgt)),
    FigureSpec("fig08_q1_tracking", "Paper Fig. 8: q1 tracking with thrusters", "Quaternion q1 tracking with thrusters, actual and reference (paper Fig. 8).",
               lambda log, nom, p, tgt, env: fig_q1_tracking(log, p)),
    FigureSpec("fig09_wx_tracking", "Paper Fig. 9: w_x tracking with thrusters", "Angular velocity w_x tracking with thrusters, actual and reference (paper Fig. 9).",
               lambda log, nom, p, tgt, env: fig_wx_tracking(log, p)),
    FigureSpec("fig10_alpha_beta_errors", "Paper Fig. 10: alpha and beta errors", "Angle of attack and sideslip errors, truth minus GuidanceCommand (paper Fig. 10).",
               lambda log, nom, p, tgt, env: fig_alpha_beta_errors(log, p)),
    FigureSpec("fig11_bank_angle", "Paper Fig. 11: bank angle", "Bank angle, actual and commanded: after the ITAE filter F(s) (what the reference tracks) and the raw guidance command (paper Fig. 11).",
               lambda log, nom, p, tgt, env: fig_bank_angle(log, p)),
    FigureSpec("loads_vs_limits", "Loads against the limits", "Load factor, stagnation-point heat flux and dynamic pressure against the 4 g, 500 kW/m^2 and 15 kPa limits.",
               lambda log, nom, p, tgt, env: fig_loads(log, nom, p)),
    FigureSpec("navigation_errors", "Navigation error", "Navigation minus truth (position and velocity error norms, attitude error angle) and the filter's 3-sigma (3 x the norm of the per-axis sigmas; ins_gnss mode, none in the truth mode).",
               lambda log, nom, p, tgt, env: fig_navigation_errors(log, p)),
    FigureSpec("sensors", "Sensors (ins_gnss)", "IMU sensed specific force magnitude against the truth's aerodynamic acceleration (load factor x g0) and IMU rates against the truth's body rates; GNSS receiver fix (1) or none (0) at each epoch, against altitude (no fix in the plasma blackout), the fixes the filter used and its largest innovation test ratio. Only for bags with the sensor topics.",
               lambda log, nom, p, tgt, env: fig_sensors(log, p), has_sensors),
    FigureSpec("rcs_firings", "RCS firing chart and propellant", "RCS firing chart (modulator axis state per body axis) and cumulative propellant used.",
               lambda log, nom, p, tgt, env: fig_thrusters(log, p)),
    FigureSpec("environment", "Environment flown", "Mach against time; the wind profile flown (north, east against altitude; the band is the altitude span of the run) and the wind along the trajectory; the density flown over US76 along the trajectory. Wind and density rebuilt from the run's scenario (and Monte Carlo case) through the plant's tables.",
               lambda log, nom, p, tgt, env: fig_environment(log, env, p)),
)  # fmt: skip


# -- the report -----------------------------------------------------------------------------------


def format_value(value: Any) -> str:
    """A summary value as the report's table shows it (floats to 6 significant digits)."""
    if isinstance(value, bool) or value is None:
        return str(value)
    if isinstance(value, float):
        return f"{value:.6g}"
    return str(value)


def summary_table(summary: dict[str, Any]) -> str:
    """The summary as a Markdown table (key | value), in the summary's order."""
    lines = ["| quantity | value |", "|---|---|"]
    lines += [f"| {key} | {format_value(value)} |" for key, value in summary.items()]
    return "\n".join(lines)


def run_summary(run_dir: Path, log: FlightLog) -> tuple[dict[str, Any], str]:
    """(summary, where it came from): DIR/summary.json, else computed from the bag + config.yaml."""
    path = run_dir / "summary.json"
    if path.exists():
        try:
            summary = json.loads(path.read_text(encoding="utf-8"))
        except (OSError, ValueError) as error:
            msg = f"{path}: not a readable JSON summary ({type(error).__name__}: {error})"
            raise ReportError(msg) from error
        if not isinstance(summary, dict):
            msg = f"{path}: {type(summary).__name__}: expected a JSON object (the run summary)"
            raise ReportError(msg)
        return summary, "summary.json"
    config_file = run_dir / "config.yaml"
    if not config_file.exists():
        return {}, "none (no summary.json or config.yaml in the run directory)"
    from acrv_sim.analysis.summary import summarise
    from acrv_sim.config.run_config import load_run_config
    from acrv_sim.recording.flight_log import flight_record

    config = load_run_config(config_file)
    summary = summarise(flight_record(log), config, wall_time_s=0.0, engine="bag")
    return summary, "computed from the bag and config.yaml (the directory has no summary.json)"


def target_of(run_dir: Path) -> tuple[float, float] | None:
    """(latitude, longitude) [deg] of the run's target, from config.yaml (None without one)."""
    from acrv_sim.config.scenario import ScenarioError, read_yaml_file

    path = run_dir / "config.yaml"
    if not path.exists():
        return None
    try:
        target = read_yaml_file(path, "run configuration").get("target") or {}
    except ScenarioError as error:
        raise ReportError(str(error)) from error
    try:
        return float(target["latitude_deg"]), float(target["longitude_deg"])
    except (KeyError, TypeError, ValueError):
        return None


def write_report(run_dir: Path, out_dir: Path | None = None) -> Path:
    """Draw every figure and write report.md; returns the report directory."""
    import matplotlib

    matplotlib.use("Agg")
    from acrv_sim.recording.bag import find_bag_dir
    from acrv_sim.recording.flight_log import RUN_TOPICS, load_flight_log

    bag_dir = find_bag_dir(run_dir)
    run_dir = bag_dir.parent if run_dir.resolve() == bag_dir.resolve() else run_dir
    log = load_flight_log(bag_dir, RUN_TOPICS)
    _require(log, PLANT_STATE)
    nominal = load_nominal()
    target = target_of(run_dir)
    summary, summary_source = run_summary(run_dir, log)
    environment = run_environment(run_dir, log)
    report_dir = out_dir if out_dir is not None else run_dir / "report"
    report_dir.mkdir(parents=True, exist_ok=True)
    sections = []
    drawn = [spec for spec in FIGURES if spec.applies is None or spec.applies(log)]
    for spec in drawn:
        spec.draw(log, nominal, report_dir / f"{spec.stem}.png", target, environment)
        sections.append(f"### {spec.title}\n\n![{spec.stem}]({spec.stem}.png)\n\n{spec.caption}\n")
    state = log[PLANT_STATE]
    lines = [
        f"# ACRV entry report: {run_dir.name}",
        "",
        f"Run directory `{run_dir}`, bag `{bag_dir}`: {len(state['time_s'])} plant states, "
        f"sim time {state['time_s'][0]:.2f} to {state['time_s'][-1]:.2f} s. "
        f"Nominal trajectory: {nominal.source if nominal is not None else 'not available'}.",
        "",
        "## Summary",
        "",
        f"Source: {summary_source}.",
        "",
        summary_table(summary) if summary else "(no summary)",
        "",
        "## Figures",
        "",
        *sections,
    ]
    (report_dir / "report.md").write_text("\n".join(lines))
    return report_dir


def report_figures(report_dir: Path) -> int:
    """How many figures report.md of `report_dir` embeds."""
    text = (report_dir / "report.md").read_text()
    return sum(f"]({spec.stem}.png)" in text for spec in FIGURES)
