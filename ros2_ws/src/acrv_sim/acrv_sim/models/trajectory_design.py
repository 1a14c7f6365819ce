"""Offline design of the minimum-heat-load reference entry and its LQ gains (``./acrv design-trajectory``).

Problem (the reference trajectory of the paper's Ref. 3; numbers from docs/design.md):

    minimise   Q_total = int q_s dt,   q_s = 1.7415e-4 sqrt(rho / Rn) V^3  (Sutton-Graves, Rn 5.4 m)
    over       the bank-angle profile sigma(t) = |sigma|(e) * s(t)
    subject to peak load factor <= n_design, peak heat flux <= 500 kW/m^2, peak dynamic pressure
               <= 15 kPa (path), and at 7 km altitude: along-track and cross-track miss to the
               target = 0 (terminal), with the target 100 km off the entry ground track.

Load-factor design limit n_design = ``max_load_factor`` = 3.5 g, below the mission limit
``mission_max_load_factor`` = 4.0 g. A reference that rides the mission limit leaves the dispersed
flights nothing (200-case 6-DOF Monte Carlo on the 4 g reference: 72 % above 4 g, peak g 4.16 +-
0.27 g). Of that spread, the part linear in the dispersions the closed loop reacts to (entry
flight-path angle +0.16 g/sigma, 70 km density -0.14 g/sigma: mostly the lift-down that sheds a
shallow entry's range surplus, a guidance trade) explains R^2 = 0.68; the rest, about 0.15 g
1-sigma, is what the guidance cannot remove, so n_design = 4.0 - 3 x 0.15 = 3.55 -> 3.5 g. The
margin is cheap (heat load 59.51 -> 60.06 MJ/m^2 from 4.0 to 3.5 g; 3.6 g: 59.91).
``./acrv design-trajectory --max-load-factor`` overrides it.

Parameterisation:

* |sigma|(e): piecewise linear in the normalised energy e = (E0 - E) / (E0 - Ef) in [0, 1]
  (E = V^2/2 - mu/r, see :func:`acrv_gnc.guidance.geometry.specific_energy`) through
  ``len(bank_nodes_energy)`` nodes, bounded to [bank_min_deg, bank_max_deg] so that the tracking
  loop keeps authority in both directions around the reference (cos sigma stays inside the
  guidance saturation [cos 90 deg, cos 15 deg] with margin).
* s(t): the sign of the bank (lateral lift toward the target), s0 prod_k -tanh((t - t_k) / tau)
  with ``reversal_count`` reversal times t_k as decision variables. The tanh makes the reversal
  a smooth roll through wings-level (tau = 5.5 s gives the ~12 s 10-90 % reversal of the ITAE
  filter F(s), paper Eq. 46) and the problem differentiable in t_k.

The 3-DOF model is :mod:`acrv_sim.models.point_mass` (J2, US76, Newtonian trim aero, RK4). Every
objective/constraint evaluation flies a batch: the current point and its forward-difference
perturbations in one vectorised simulation, which is what makes SLSQP affordable (about a minute).

Outputs (next to each other, default ``acrv_gnc/guidance/data/``): ``reference_trajectory.npz``
(histories against time, the energy-indexed table, linearised A(t), B(t), LQ gains, metadata JSON),
``reference_trajectory.yaml`` (settings + results) and ``reference_trajectory.png``.
"""

from __future__ import annotations

import dataclasses
import json
import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import yaml
from numpy.typing import NDArray
from scipy.optimize import minimize

from acrv_gnc.constants import EARTH_GM_M3_S2, EARTH_ROTATION_RATE_RAD_S
from acrv_gnc.frames import ecef_to_geodetic, eci_to_ecef, flight_path_state
from acrv_gnc.guidance.core import GuidanceConfig
from acrv_gnc.guidance.geometry import specific_energy, target_ecef, target_relations
from acrv_gnc.guidance.lq import solve_riccati
from acrv_gnc.guidance.reference import DEFAULT_REFERENCE_PATH, FORMAT_VERSION
from acrv_sim.config.scenario import DEFAULT_SCENARIO_PATH, load_scenario
from acrv_sim.models.atmosphere import us76
from acrv_sim.models.point_mass import (
    PointMassModel,
    PointMassVehicle,
    Trajectory,
    entry_state_eci,
    simulate,
)

FloatArray = NDArray[np.float64]


@dataclass
class DesignSettings:
    """Everything that defines the reference (written to the settings YAML and the npz metadata).

    Entry interface (docs/design.md, Entry interface; the scenario defaults): geodetic latitude/longitude
    [deg], altitude [m], speed [m/s], flight-path angle and heading [deg] of the *inertial*
    velocity in the local geocentric frame. Target: geodetic latitude/longitude [deg], chosen
    100 km to the right of the entry ground track (see the module docstring).
    """

    entry_latitude_deg: float = -5.0
    entry_longitude_deg: float = -160.0
    entry_altitude_m: float = 120000.0
    entry_speed_m_s: float = 7870.0
    entry_flight_path_angle_deg: float = -2.0
    entry_heading_deg: float = 60.0
    entry_velocity_reference: str = "inertial"
    target_latitude_deg: float = 5.9777
    target_longitude_deg: float = -140.8048
    terminal_altitude_m: float = 7000.0
    # Load factor [g]: max_load_factor is the design limit (the SLSQP path constraint), below the
    # mission limit by the dispersion margin (module docstring); the mission limit is recorded
    # for the plot and the checks.
    max_load_factor: float = 3.5
    mission_max_load_factor: float = 4.0
    max_heat_flux_w_m2: float = 500.0e3
    max_dynamic_pressure_pa: float = 15.0e3
    # Bank-magnitude profile: nodes in normalised energy, bounds and the initial guess [deg].
    bank_nodes_energy: list[float] = field(
        default_factory=lambda: [0.0, 0.08, 0.16, 0.25, 0.35, 0.5, 0.7, 1.0]
    )
    bank_initial_guess_deg: list[float] = field(
        default_factory=lambda: [60.0, 60.0, 60.0, 60.0, 60.0, 60.0, 60.0, 60.0]
    )
    bank_min_deg: float = 30.0
    bank_max_deg: float = 75.0
    # Terminal energy of the normalisation: relative speed at 7 km of a typical capsule [m/s].
    normalisation_terminal_speed_m_s: float = 200.0
    reversal_count: int = 2
    reversal_initial_guess_s: list[float] = field(default_factory=lambda: [250.0, 420.0])
    reversal_time_constant_s: float = 5.5
    min_reversal_separation_s: float = 30.0
    dt_s: float = 0.5
    max_time_s: float = 1500.0
    max_iterations: int = 60
    tolerance: float = 1e-6
    # Finite-difference steps of the batched gradients: bank node [deg], reversal time [s].
    fd_step_bank_deg: float = 0.05
    fd_step_time_s: float = 0.2

    def __post_init__(self) -> None:
        if len(self.bank_nodes_energy) != len(self.bank_initial_guess_deg):
            raise ValueError(
                "DesignSettings: bank_nodes_energy and bank_initial_guess_deg need the same length "
                f"({len(self.bank_nodes_energy)} vs {len(self.bank_initial_guess_deg)})"
            )
        if len(self.bank_nodes_energy) < 2 or np.any(np.diff(self.bank_nodes_energy) <= 0.0):
            raise ValueError("DesignSettings.bank_nodes_energy must be >= 2 increasing values")
        if len(self.reversal_initial_guess_s) != self.reversal_count:
            raise ValueError(
                f"DesignSettings: reversal_initial_guess_s has {len(self.reversal_initial_guess_s)} "
                f"entries, reversal_count is {self.reversal_count}"
            )
        if not 0.0 < self.bank_min_deg < self.bank_max_deg < 90.0:
            raise ValueError(
                f"DesignSettings: need 0 < bank_min_deg < bank_max_deg < 90 (got "
                f"{self.bank_min_deg}, {self.bank_max_deg}): lift-down references leave no margin"
            )
        for key in (
            "max_load_factor",
            "mission_max_load_factor",
            "max_heat_flux_w_m2",
            "max_dynamic_pressure_pa",
            "dt_s",
        ):
            if not getattr(self, key) > 0.0:
                raise ValueError(f"DesignSettings.{key} must be > 0, got {getattr(self, key)}")
        if self.max_load_factor > self.mission_max_load_factor:
            raise ValueError(
                f"DesignSettings: the load-factor design limit max_load_factor = "
                f"{self.max_load_factor} g exceeds the mission limit mission_max_load_factor = "
                f"{self.mission_max_load_factor} g"
            )

    @classmethod
    def from_scenario(cls, path: Path = DEFAULT_SCENARIO_PATH, **overrides: Any) -> DesignSettings:
        """Entry state, target and end altitude of a scenario YAML (read and validated as
        `./acrv run` reads it). Only geodetic entry states are understood (the design flies
        from lat/lon/alt, speed, gamma, psi)."""
        scenario = load_scenario(path)
        initial = scenario.initial
        if initial.state_frame != "geodetic":
            raise ValueError(f"{path}: the design needs a geodetic initial state")
        values: dict[str, Any] = {
            "entry_latitude_deg": initial.latitude_deg,
            "entry_longitude_deg": initial.longitude_deg,
            "entry_altitude_m": initial.altitude_m,
            "entry_speed_m_s": initial.speed_m_s,
            "entry_flight_path_angle_deg": initial.flight_path_angle_deg,
            "entry_heading_deg": initial.heading_deg,
            "entry_velocity_reference": initial.velocity_reference,
            "target_latitude_deg": scenario.target.latitude_deg,
            "target_longitude_deg": scenario.target.longitude_deg,
            "terminal_altitude_m": scenario.termination.altitude_m,
        }
        return cls(**(values | overrides))

    def entry_state(self) -> tuple[FloatArray, FloatArray]:
        """ECI (r, v) at t = 0 of the entry interface."""
        return entry_state_eci(
            math.radians(self.entry_latitude_deg),
            math.radians(self.entry_longitude_deg),
            self.entry_altitude_m,
            self.entry_speed_m_s,
            math.radians(self.entry_flight_path_angle_deg),
            math.radians(self.entry_heading_deg),
            velocity_reference=self.entry_velocity_reference,
        )

    def target_position_ecef(self) -> FloatArray:
        return target_ecef(
            math.radians(self.target_latitude_deg), math.radians(self.target_longitude_deg)
        )


def target_offset_from_entry(
    settings: DesignSettings, downrange_m: float, crossrange_m: float
) -> tuple[float, float]:
    """Geodetic (lat, lon) [deg] of the point downrange_m along the entry ground track (the great
    circle of the Earth-relative velocity at t = 0) and crossrange_m to its right (spherical)."""
    r0, v0 = settings.entry_state()
    v_rel = v0 - np.cross([0.0, 0.0, EARTH_ROTATION_RATE_RAD_S], r0)
    r_hat = r0 / np.linalg.norm(r0)
    normal = np.cross(r0, v_rel)
    normal /= np.linalg.norm(normal)  # left of the track
    along = np.cross(normal, r_hat)
    radius = 6371.0e3
    a, c = downrange_m / radius, crossrange_m / radius
    point = math.cos(c) * (math.cos(a) * r_hat + math.sin(a) * along) - math.sin(c) * normal
    lat, lon, _ = ecef_to_geodetic(point * radius)
    return math.degrees(float(lat)), math.degrees(float(lon))


@dataclass
class _Problem:
    """The parameterised trajectory problem (batch evaluation with caching for SLSQP)."""

    settings: DesignSettings
    vehicle: PointMassVehicle = field(default_factory=PointMassVehicle)

    def __post_init__(self) -> None:
        s = self.settings
        self.r0, self.v0 = s.entry_state()
        self.target = s.target_position_ecef()
        self.energy_entry = float(specific_energy(self.r0, self.v0))
        self.energy_final = 0.5 * s.normalisation_terminal_speed_m_s**2 - EARTH_GM_M3_S2 / (
            np.linalg.norm(self.r0) - s.entry_altitude_m + s.terminal_altitude_m
        )
        self.nodes = np.asarray(s.bank_nodes_energy, dtype=float)
        self.n_bank = self.nodes.size
        _, cr0, _, _ = target_relations(0.0, self.r0, self.v0, self.target)
        self.initial_sign = 1.0 if float(cr0) >= 0.0 else -1.0
        self._cache: dict[bytes, dict[str, FloatArray]] = {}

    # -- decision vector: bank nodes [deg] then reversal times [s] --------------------------------
    @property
    def x0(self) -> FloatArray:
        s = self.settings
        return np.array([*s.bank_initial_guess_deg, *s.reversal_initial_guess_s], dtype=float)

    @property
    def bounds(self) -> list[tuple[float, float]]:
        s = self.settings
        return [(s.bank_min_deg, s.bank_max_deg)] * self.n_bank + [
            (20.0, s.max_time_s)
        ] * s.reversal_count

    def normalised_energy(self, r: FloatArray, v: FloatArray) -> FloatArray:
        e = specific_energy(r, v)
        return (self.energy_entry - e) / (self.energy_entry - self.energy_final)

    def bank_magnitude(
        self,
        nodes_deg: FloatArray,
        r: FloatArray,
        v: FloatArray,
        rows: NDArray[np.intp] | None = None,
    ) -> FloatArray:
        """|sigma|(e) [rad]: piecewise-linear interpolation of the node values (rows of nodes_deg)."""
        e = np.clip(self.normalised_energy(r, v), self.nodes[0], self.nodes[-1])
        j = np.clip(np.searchsorted(self.nodes, e, side="right") - 1, 0, self.n_bank - 2)
        f = (e - self.nodes[j]) / (self.nodes[j + 1] - self.nodes[j])
        rows = np.arange(nodes_deg.shape[0]) if rows is None else rows
        return np.radians(nodes_deg[rows, j] + f * (nodes_deg[rows, j + 1] - nodes_deg[rows, j]))

    def bank_law(self, params: FloatArray) -> Callable[..., FloatArray]:
        """sigma(t, r, v) = |sigma|(e) s(t) for each row of params (M, n_p)."""
        nodes_deg = params[:, : self.n_bank]
        t_rev = params[:, self.n_bank :]
        tau = self.settings.reversal_time_constant_s
        rows = np.arange(params.shape[0])

        def law(t: float, r: FloatArray, v: FloatArray, _out: object) -> FloatArray:
            sign = self.initial_sign * np.prod(-np.tanh((t - t_rev) / tau), axis=1)
            return self.bank_magnitude(nodes_deg, r, v, rows) * sign

        return law

    def fly(self, params: FloatArray) -> Trajectory:
        params = np.atleast_2d(params)
        model = PointMassModel(self.vehicle, batch_size=params.shape[0])
        return simulate(
            model,
            self.r0,
            self.v0,
            self.bank_law(params),
            dt_s=self.settings.dt_s,
            terminal_altitude_m=self.settings.terminal_altitude_m,
            max_time_s=self.settings.max_time_s,
        )

    def metrics(self, params: FloatArray) -> dict[str, FloatArray]:
        """Objective and constraint values for each row of params (M, n_p)."""
        tr = self.fly(params)
        tf = np.where(np.isfinite(tr.terminal_time_s), tr.terminal_time_s, self.settings.max_time_s)
        rt = np.where(
            np.isfinite(tr.terminal_position_eci), tr.terminal_position_eci, tr.position_eci[-1]
        )
        vt = np.where(
            np.isfinite(tr.terminal_velocity_eci), tr.terminal_velocity_eci, tr.velocity_eci[-1]
        )
        rng, _, dpsi, _ = target_relations(tf, rt, vt, self.target)
        return {
            "heat_load_mj_m2": tr.heat_load_j_m2 / 1e6,
            "peak_load_factor": tr.peak_load_factor,
            "peak_heat_flux_w_m2": tr.peak_heat_flux_w_m2,
            "peak_dynamic_pressure_pa": tr.peak_dynamic_pressure_pa,
            # Signed miss components in the terminal velocity frame (smooth through zero).
            "along_track_miss_m": rng * np.cos(dpsi),
            "cross_track_miss_m": rng * np.sin(dpsi),
            "miss_m": rng,
            "terminal_time_s": tf,
        }

    def _steps(self) -> FloatArray:
        s = self.settings
        return np.array([s.fd_step_bank_deg] * self.n_bank + [s.fd_step_time_s] * s.reversal_count)

    def evaluate(self, x: FloatArray) -> dict[str, FloatArray]:
        """Metrics at x (index 0) and at its forward-difference points (1..n), cached."""
        key = np.asarray(x, dtype=float).tobytes()
        if key not in self._cache:
            steps = self._steps()
            pts = np.vstack([x, x + np.diag(steps)])
            self._cache = {key: self.metrics(pts) | {"_steps": steps}}
        return self._cache[key]

    def value(self, x: FloatArray, name: str) -> float:
        return float(self.evaluate(x)[name][0])

    def gradient(self, x: FloatArray, name: str) -> FloatArray:
        m = self.evaluate(x)
        return (m[name][1:] - m[name][0]) / m["_steps"]

    # -- SLSQP functions (scaled to O(1)) ------------------------------------------------------------
    def constraint_functions(self) -> list[dict[str, Any]]:
        s = self.settings
        scaled: list[tuple[str, str, Callable[[dict[str, FloatArray]], FloatArray]]] = [
            ("ineq", "load_factor", lambda m: 1.0 - m["peak_load_factor"] / s.max_load_factor),
            ("ineq", "heat_flux", lambda m: 1.0 - m["peak_heat_flux_w_m2"] / s.max_heat_flux_w_m2),
            (
                "ineq",
                "dynamic_pressure",
                lambda m: 1.0 - m["peak_dynamic_pressure_pa"] / s.max_dynamic_pressure_pa,
            ),
            ("eq", "along_track_miss", lambda m: m["along_track_miss_m"] / 10.0e3),
            ("eq", "cross_track_miss", lambda m: m["cross_track_miss_m"] / 10.0e3),
        ]
        out: list[dict[str, Any]] = []
        for kind, name, fn in scaled:

            def fun(x: FloatArray, fn: Callable[..., FloatArray] = fn) -> float:
                return float(fn(self.evaluate(x))[0])

            def jac(x: FloatArray, fn: Callable[..., FloatArray] = fn) -> FloatArray:
                m = self.evaluate(x)
                vals = fn(m)
                return (vals[1:] - vals[0]) / m["_steps"]

            out.append({"type": kind, "fun": fun, "jac": jac, "name": name})
        n = self.n_bank
        for k in range(s.reversal_count - 1):
            sep = s.min_reversal_separation_s

            def fun_sep(x: FloatArray, k: int = k, sep: float = sep) -> float:
                return float(x[n + k + 1] - x[n + k] - sep)

            def jac_sep(x: FloatArray, k: int = k) -> FloatArray:
                g = np.zeros_like(x)
                g[n + k + 1], g[n + k] = 1.0, -1.0
                return g

            out.append(
                {"type": "ineq", "fun": fun_sep, "jac": jac_sep, "name": f"reversal_gap_{k}"}
            )
        return out


def _linearise(
    settings: DesignSettings,
    vehicle: PointMassVehicle,
    states: FloatArray,
    u_ref: FloatArray,
    radius_offset: FloatArray,
    cos_dpsi: FloatArray,
) -> tuple[FloatArray, FloatArray]:
    """Jacobians A (K, 4, 4), B (K, 4) of the vertical-plane model at the reference samples.

    x = (h, V, gamma, s), u = cos(sigma), spherical non-rotating Earth (r = R + h, g = mu / r^2),
    US76 density, trim CL, CD:  dh/dt = V sin g,  dV/dt = -D - g sin g,
    dgamma/dt = L u / V + (V / r - g / V) cos g,  ds/dt = -V cos g cos(dpsi_ref) R / r.
    Central differences per state.
    """
    p = vehicle.broadcast(1)
    k_d = float(p["reference_area_m2"][0] * p["drag_coefficient"][0] / (2.0 * p["mass_kg"][0]))
    k_l = float(p["reference_area_m2"][0] * p["lift_coefficient"][0] / (2.0 * p["mass_kg"][0]))
    del settings

    def f(x: FloatArray, u: FloatArray) -> FloatArray:
        h, v, g, _ = x[:, 0], x[:, 1], x[:, 2], x[:, 3]
        r = radius_offset + h
        rho = us76(h).density_kg_m3
        grav = EARTH_GM_M3_S2 / r**2
        drag = k_d * rho * v**2
        lift = k_l * rho * v**2
        return np.stack(
            [
                v * np.sin(g),
                -drag - grav * np.sin(g),
                lift * u / v + (v / r - grav / v) * np.cos(g),
                -v * np.cos(g) * cos_dpsi * radius_offset / r,
            ],
            axis=-1,
        )

    deltas = np.array([20.0, 0.5, 1e-5, 10.0])
    a = np.empty((states.shape[0], 4, 4))
    for j in range(4):
        dx = np.zeros(4)
        dx[j] = deltas[j]
        a[:, :, j] = (f(states + dx, u_ref) - f(states - dx, u_ref)) / (2.0 * deltas[j])
    b = (f(states, u_ref + 1e-3) - f(states, u_ref - 1e-3)) / 2e-3
    return a, b


def _history(problem: _Problem, x_opt: FloatArray) -> dict[str, FloatArray]:
    """Sampled reference (terminal point appended) with all stored quantities."""
    tr = problem.fly(x_opt)
    keep = tr.active[:, 0]
    t = np.append(tr.time_s[keep], tr.terminal_time_s[0])
    r = np.vstack([tr.position_eci[keep, 0], tr.terminal_position_eci[0]])
    v = np.vstack([tr.velocity_eci[keep, 0], tr.terminal_velocity_eci[0]])
    model = PointMassModel(problem.vehicle, batch_size=t.size)
    # The signed bank actually flown (held over each step) and its smooth magnitude profile.
    bank = np.append(tr.bank_angle_rad[keep, 0], tr.bank_angle_rad[keep, 0][-1])
    nodes = np.broadcast_to(x_opt[: problem.n_bank], (t.size, problem.n_bank))
    bank_mag = problem.bank_magnitude(nodes, r, v)
    _, out = model.evaluate(r, v, bank)
    speed, gamma, psi = flight_path_state(r, v)
    lat, lon, alt = ecef_to_geodetic(eci_to_ecef(r, t))
    rng, cr, dpsi, _ = target_relations(t, r, v, problem.target)
    p = model.params
    drag = out.dynamic_pressure_pa * p["reference_area_m2"] * p["drag_coefficient"] / p["mass_kg"]
    return {
        "time_s": t,
        "position_eci_m": r,
        "velocity_eci_m_s": v,
        "altitude_m": alt,
        "speed_relative_m_s": speed,
        "flight_path_angle_rad": gamma,
        "heading_rad": psi,
        "latitude_rad": lat,
        "longitude_rad": lon,
        "range_to_go_m": rng,
        "crossrange_m": cr,
        "heading_error_rad": dpsi,
        "bank_angle_rad": bank,
        "bank_magnitude_rad": bank_mag,
        "drag_acceleration_m_s2": drag,
        "load_factor": out.load_factor,
        "heat_flux_w_m2": out.heat_flux_w_m2,
        "dynamic_pressure_pa": out.dynamic_pressure_pa,
        "energy_j_kg": specific_energy(r, v),
        "radius_m": np.linalg.norm(r, axis=-1),
    }


def lq_gains(
    history: dict[str, FloatArray],
    config: GuidanceConfig,
    vehicle: PointMassVehicle,
    settings: DesignSettings,
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """(A, B, K) of the vertical-plane LQ along the reference (weights from the GuidanceConfig)."""
    states = np.column_stack(
        [
            history["altitude_m"],
            history["speed_relative_m_s"],
            history["flight_path_angle_rad"],
            history["range_to_go_m"],
        ]
    )
    u_ref = np.cos(history["bank_magnitude_rad"])
    radius_offset = history["radius_m"] - history["altitude_m"]
    a, b = _linearise(
        settings, vehicle, states, u_ref, radius_offset, np.cos(history["heading_error_rad"])
    )
    _, gains = solve_riccati(
        history["time_s"],
        a,
        b,
        config.lq_state_weights(),
        config.lq_control_weight(),
        config.lq_terminal_weights(),
    )
    return a, b, gains


def _energy_table(history: dict[str, FloatArray]) -> NDArray[np.intp]:
    """Indices of a strictly decreasing energy subsequence (monotone table for interpolation)."""
    e = history["energy_j_kg"]
    running = np.minimum.accumulate(e)
    keep = np.concatenate([[True], e[1:] < running[:-1]])
    return np.flatnonzero(keep)


def _plot(history: dict[str, FloatArray], settings: DesignSettings, path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    t = history["time_s"]
    fig, axes = plt.subplots(2, 3, figsize=(15, 8.5))
    ax = axes.ravel()
    ax[0].plot(t, history["altitude_m"] / 1e3)
    ax[0].set(xlabel="time [s]", ylabel="altitude [km]", title="Altitude (geodetic)")
    ax[1].plot(t, history["speed_relative_m_s"] / 1e3)
    ax[1].set(xlabel="time [s]", ylabel="relative speed [km/s]", title="Speed")
    ax[2].plot(t, history["load_factor"])
    ax[2].axhline(settings.mission_max_load_factor, color="r", ls="--", label="mission limit")
    ax[2].axhline(settings.max_load_factor, color="tab:orange", ls=":", label="design limit")
    ax[2].set(xlabel="time [s]", ylabel="load factor [g]", title="Load factor")
    ax[2].legend()
    ax[3].plot(t, history["heat_flux_w_m2"] / 1e3)
    ax[3].axhline(settings.max_heat_flux_w_m2 / 1e3, color="r", ls="--", label="limit")
    ax[3].set(
        xlabel="time [s]",
        ylabel="heat flux [kW/m$^2$]",
        title="Stagnation heat flux (Sutton-Graves)",
    )
    ax[3].legend()
    ax[4].plot(t, np.degrees(history["bank_angle_rad"]), label="bank (signed)")
    ax[4].plot(t, np.degrees(history["bank_magnitude_rad"]), "--", label="|bank| profile")
    ax[4].set(xlabel="time [s]", ylabel="bank angle [deg]", title="Reference bank angle")
    ax[4].legend()
    ax[5].plot(
        np.degrees(history["longitude_rad"]),
        np.degrees(history["latitude_rad"]),
        label="ground track",
    )
    ax[5].plot(
        settings.target_longitude_deg, settings.target_latitude_deg, "r*", ms=12, label="target"
    )
    ax[5].set(xlabel="longitude [deg]", ylabel="latitude [deg]", title="Ground track")
    ax[5].legend()
    for a in ax:
        a.grid(True, alpha=0.3)
    fig.suptitle("ACRV minimum-heat-load reference entry (3-DOF, J2, US76, Newtonian trim aero)")
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)


def _active_set(
    metrics: dict[str, float], x: FloatArray, problem: _Problem, multipliers_tol: float = 2e-3
) -> dict[str, Any]:
    s = problem.settings
    slack = {
        "load_factor": 1.0 - metrics["peak_load_factor"] / s.max_load_factor,
        "heat_flux": 1.0 - metrics["peak_heat_flux_w_m2"] / s.max_heat_flux_w_m2,
        "dynamic_pressure": 1.0 - metrics["peak_dynamic_pressure_pa"] / s.max_dynamic_pressure_pa,
    }
    active = [k for k, v in slack.items() if v < multipliers_tol]
    active += ["terminal_along_track (equality)", "terminal_cross_track (equality)"]
    bank = x[: problem.n_bank]
    for i, b in enumerate(bank):
        if b <= s.bank_min_deg + 1e-3 or b >= s.bank_max_deg - 1e-3:
            bound = "min" if b <= s.bank_min_deg + 1e-3 else "max"
            active.append(f"bank_node_{i} (e={s.bank_nodes_energy[i]:.2f}) at {bound} bound")
    return {"active": active, "slack": {k: float(v) for k, v in slack.items()}}


def _plain(obj: Any) -> Any:
    """numpy scalars -> Python types (for YAML/JSON)."""
    return json.loads(json.dumps(obj, default=lambda o: o.item() if hasattr(o, "item") else str(o)))


def design_reference_trajectory(
    settings: DesignSettings | dict[str, Any] | None = None,
    out: Path | str | None = None,
    config: GuidanceConfig | None = None,
    verbose: bool = True,
) -> Path:
    """Solve the minimum-heat-load problem, compute the LQ gains, write npz + yaml + png; return the npz path."""
    if settings is None:
        settings = DesignSettings()
    elif isinstance(settings, dict):
        settings = DesignSettings(**settings)
    config = config if config is not None else GuidanceConfig()
    out_path = Path(out) if out is not None else DEFAULT_REFERENCE_PATH
    out_path.parent.mkdir(parents=True, exist_ok=True)
    problem = _Problem(settings)
    start = time.perf_counter()
    history_log: list[str] = []

    def callback(xk: FloatArray) -> None:
        m = problem.evaluate(xk)
        line = (
            f"iter {len(history_log) + 1:3d}: Q = {m['heat_load_mj_m2'][0]:.3f} MJ/m^2, "
            f"n = {m['peak_load_factor'][0]:.3f} g, q = {m['peak_heat_flux_w_m2'][0] / 1e3:.1f} kW/m^2, "
            f"miss = {m['miss_m'][0] / 1e3:.3f} km"
        )
        history_log.append(line)
        if verbose:
            print(line, flush=True)

    result = minimize(
        lambda x: problem.value(x, "heat_load_mj_m2"),
        problem.x0,
        jac=lambda x: problem.gradient(x, "heat_load_mj_m2"),
        method="SLSQP",
        bounds=problem.bounds,
        constraints=[
            {k: v for k, v in c.items() if k != "name"} for c in problem.constraint_functions()
        ],
        options={"maxiter": settings.max_iterations, "ftol": settings.tolerance},
        callback=callback,
    )
    x_opt = np.asarray(result.x, dtype=float)
    m0 = {k: float(v[0]) for k, v in problem.evaluate(x_opt).items() if not k.startswith("_")}
    active = _active_set(m0, x_opt, problem)
    history = _history(problem, x_opt)
    a, b, gains = lq_gains(history, config, problem.vehicle, settings)
    idx = _energy_table(history)
    elapsed = time.perf_counter() - start
    results = {
        "optimizer": {
            "method": "SLSQP",
            "success": bool(result.success),
            "message": str(result.message),
            "iterations": int(result.nit),
            "wall_time_s": round(elapsed, 1),
        },
        "bank_nodes_deg": [round(float(v), 4) for v in x_opt[: problem.n_bank]],
        "reversal_times_s": [round(float(v), 3) for v in x_opt[problem.n_bank :]],
        "initial_bank_sign": problem.initial_sign,
        "heat_load_mj_m2": m0["heat_load_mj_m2"],
        "peak_load_factor": m0["peak_load_factor"],
        "load_factor_margin_to_mission_limit_g": settings.mission_max_load_factor
        - m0["peak_load_factor"],
        "peak_heat_flux_kw_m2": m0["peak_heat_flux_w_m2"] / 1e3,
        "peak_dynamic_pressure_kpa": m0["peak_dynamic_pressure_pa"] / 1e3,
        "miss_m": m0["miss_m"],
        "terminal_time_s": m0["terminal_time_s"],
        "initial_crossrange_km": float(history["crossrange_m"][0] / 1e3),
        "active_constraints": active["active"],
        "constraint_slack": active["slack"],
        "energy_entry_j_kg": problem.energy_entry,
        "energy_final_normalisation_j_kg": problem.energy_final,
        "iterations_log": history_log,
    }
    results = _plain(results)
    metadata = {
        "format_version": FORMAT_VERSION,
        "settings": dataclasses.asdict(settings),
        "guidance_weights": config.weights_dict(),
        "results": results,
        "state_order": [
            "altitude_m",
            "speed_relative_m_s",
            "flight_path_angle_rad",
            "range_to_go_m",
        ],
        "generator": "acrv_sim.models.trajectory_design.design_reference_trajectory",
    }
    arrays: dict[str, Any] = dict(history)
    arrays["lq_a"] = a
    arrays["lq_b"] = b
    arrays["lq_gains"] = gains
    arrays["energy_table_index"] = idx
    # Energy-indexed table (strictly decreasing energy).
    for key in (
        "time_s",
        "altitude_m",
        "speed_relative_m_s",
        "flight_path_angle_rad",
        "heading_rad",
        "latitude_rad",
        "longitude_rad",
        "range_to_go_m",
        "bank_angle_rad",
        "bank_magnitude_rad",
        "drag_acceleration_m_s2",
        "energy_j_kg",
    ):
        arrays[f"by_energy_{key}"] = history[key][idx]
    arrays["by_energy_lq_gains"] = gains[idx]
    np.savez_compressed(out_path, metadata_json=np.array(json.dumps(metadata)), **arrays)
    yaml_path = out_path.with_suffix(".yaml")
    yaml_path.write_text(
        "# Settings and results of the reference-trajectory design (acrv_sim.models.trajectory_design).\n"
        + yaml.safe_dump(
            {
                "settings": metadata["settings"],
                "guidance_weights": metadata["guidance_weights"],
                "results": results,
            },
            sort_keys=False,
        )
    )
    _plot(history, settings, out_path.with_suffix(".png"))
    if verbose:
        print(f"{result.message} after {result.nit} iterations, {elapsed:.1f} s")
        print(f"active constraints: {active['active']}")
        print(f"wrote {out_path}, {yaml_path.name}, {out_path.with_suffix('.png').name}")
    return out_path
