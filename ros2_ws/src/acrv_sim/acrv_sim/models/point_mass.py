"""3-DOF point-mass entry model of the ACRV over the plant's Earth, atmosphere and trim aerodynamics.

Used by the offline trajectory design (:mod:`acrv_sim.models.trajectory_design`) and by the closed-loop
guidance tests and benchmarks. Same environment as the 6-DOF plant:

* gravity: J2 in ECI (:func:`acrv_sim.models.gravity.gravity_acceleration_eci`);
* atmosphere: US76 table (:func:`acrv_sim.models.atmosphere.us76`) co-rotating with the Earth, times
  a per-vehicle constant density factor and an optional altitude profile
  (:class:`acrv_sim.models.atmosphere.DensityPerturbation`);
* aerodynamics: the modified-Newtonian capsule table evaluated once at each vehicle's trim angle of
  attack (default 160 deg, CL 0.415, CD 1.369, L/D 0.303), sideslip 0, so the attitude is assumed to
  track (alpha_trim, 0, sigma) perfectly ("perfect attitude tracking").

Equations of motion (ECI, Z north, state r, v inertial):

    dr/dt = v,   dv/dt = g_J2(r) + a_aero,
    a_aero = q S / m (-CD u + CL (cos(sigma) l0 + sin(sigma) (u x l0))),   q = rho |v_rel|^2 / 2,

with v_rel = v - omega x r, u = v_rel / |v_rel|, l0 the unit vector perpendicular to u in the
vertical plane pointing up (the lift direction -Z_A of paper Eq. 1 at sigma = 0) and u x l0 the
right-hand horizontal; positive bank turns right (toward +Y_A), as paper Eq. 1.

Outputs: altitude above WGS-84 (geodetic height; computed from the ECI position directly, a
rotation about Z does not change it), load factor n = |a_aero| / g0, Sutton-Graves stagnation heat
flux q_s = K sqrt(rho / Rn) |v_rel|^3 (K = 1.7415e-4 SI, Rn = 5.4 m), dynamic pressure.

Integration: classical RK4 with the bank angle held over the step (zero-order hold, as the
attitude loop sees a sampled reference). Everything has a leading batch axis N.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any, NamedTuple

import numpy as np
from numpy.typing import ArrayLike, NDArray

from acrv_gnc.constants import (
    HEAT_SHIELD_RADIUS_M,
    STANDARD_GRAVITY_M_S2,
    SUTTON_GRAVES_K,
    VEHICLE_MASS_KG,
    VEHICLE_REFERENCE_AREA_M2,
)
from acrv_gnc.frames import (
    EARTH_RATE_VECTOR_ECI,
    ecef_to_eci,
    ecef_to_geodetic,
    geodetic_to_ecef,
    local_from_eci_matrix,
    relative_velocity_eci,
)
from acrv_sim.models.aerodynamics import capsule_aero, lift_drag
from acrv_sim.models.atmosphere import DensityPerturbation, us76
from acrv_sim.models.gravity import gravity_acceleration_eci

FloatArray = NDArray[np.float64]

TRIM_ALPHA_DEG = 160.0
TRIM_ALPHA_RAD = math.radians(TRIM_ALPHA_DEG)


def trim_coefficients(alpha_rad: ArrayLike) -> tuple[FloatArray, FloatArray]:
    """(CL, CD) of the Newtonian capsule at angle of attack alpha [rad], sideslip 0, shape of alpha.

    CL is along -Z_A (paper Eq. 4), CD opposite the relative velocity, per unit q S.
    """
    a = np.atleast_1d(np.asarray(alpha_rad, dtype=float))
    v_body = np.stack([np.cos(a), np.zeros_like(a), np.sin(a)], axis=-1)
    aero = capsule_aero(
        v_body, np.full(a.shape, 2.0 / VEHICLE_REFERENCE_AREA_M2), np.zeros_like(v_body)
    )
    lift, drag = lift_drag(aero.force_body, v_body)
    return lift.reshape(np.shape(alpha_rad)), drag.reshape(np.shape(alpha_rad))


@dataclass
class PointMassVehicle:
    """Per-vehicle parameters (each scalar or shape (N,)). Dispersions enter here.

    trim_alpha_rad: trim angle of attack [rad] (CL, CD from the Newtonian table there).
    lift_to_drag_scale: multiplies CL (L/D dispersion, CD unchanged) [-].
    density_scale: constant multiplier on the US76 density [-] (density bias dispersion).
    density_perturbation: optional altitude profile multiplier (plant's dispersion hook).
    mass_kg, reference_area_m2, nose_radius_m: vehicle data (paper / docs/design.md, Vehicle and aerodynamics).
    """

    trim_alpha_rad: ArrayLike = TRIM_ALPHA_RAD
    lift_to_drag_scale: ArrayLike = 1.0
    density_scale: ArrayLike = 1.0
    density_perturbation: DensityPerturbation | None = None
    mass_kg: ArrayLike = VEHICLE_MASS_KG
    reference_area_m2: ArrayLike = VEHICLE_REFERENCE_AREA_M2
    nose_radius_m: ArrayLike = HEAT_SHIELD_RADIUS_M

    def broadcast(self, batch_size: int) -> dict[str, FloatArray]:
        """Arrays of shape (N,) of every parameter, with CL and CD evaluated at trim."""
        out: dict[str, FloatArray] = {}
        for key in (
            "trim_alpha_rad",
            "lift_to_drag_scale",
            "density_scale",
            "mass_kg",
            "reference_area_m2",
            "nose_radius_m",
        ):
            value = np.broadcast_to(
                np.asarray(getattr(self, key), dtype=float), (batch_size,)
            ).copy()
            if not np.all(np.isfinite(value)):
                raise ValueError(f"PointMassVehicle.{key} must be finite, got {value}")
            if key != "trim_alpha_rad" and np.any(value <= 0.0):
                raise ValueError(f"PointMassVehicle.{key} must be > 0, got {value}")
            out[key] = value
        if (
            self.density_perturbation is not None
            and self.density_perturbation.factors.shape[0] != batch_size
        ):
            raise ValueError(
                f"density_perturbation has {self.density_perturbation.factors.shape[0]} rows, "
                f"batch size is {batch_size}"
            )
        cl, cd = trim_coefficients(out["trim_alpha_rad"])
        out["lift_coefficient"] = cl * out["lift_to_drag_scale"]
        out["drag_coefficient"] = cd
        return out


class PointMassOutputs(NamedTuple):
    """Derived quantities at a state, each shape (N,) (vectors (N, 3))."""

    altitude_m: FloatArray
    speed_relative_m_s: FloatArray
    density_kg_m3: FloatArray
    dynamic_pressure_pa: FloatArray
    load_factor: FloatArray
    heat_flux_w_m2: FloatArray
    aero_acceleration_eci: FloatArray


@dataclass
class PointMassModel:
    """Batch 3-DOF model; ``derivatives`` and ``rk4_step`` are pure functions of (t, r, v, bank)."""

    vehicle: PointMassVehicle = field(default_factory=PointMassVehicle)
    batch_size: int = 1

    def __post_init__(self) -> None:
        if self.batch_size < 1:
            raise ValueError(f"PointMassModel.batch_size must be >= 1, got {self.batch_size}")
        self.params = self.vehicle.broadcast(self.batch_size)
        p = self.params
        # Per unit dynamic pressure: acceleration coefficients S C / m [m^2/kg].
        self._drag_k = p["reference_area_m2"] * p["drag_coefficient"] / p["mass_kg"]
        self._lift_k = p["reference_area_m2"] * p["lift_coefficient"] / p["mass_kg"]

    def _density(self, altitude_m: FloatArray) -> FloatArray:
        rho = us76(altitude_m).density_kg_m3 * self.params["density_scale"]
        if self.vehicle.density_perturbation is not None:
            rho = rho * self.vehicle.density_perturbation.factor(altitude_m)
        return rho

    def evaluate(
        self, r_eci: FloatArray, v_eci: FloatArray, bank_angle_rad: FloatArray
    ) -> tuple[FloatArray, PointMassOutputs]:
        """Total acceleration [m/s^2] (N, 3) and the derived outputs at (r, v, sigma)."""
        _, _, altitude = ecef_to_geodetic(r_eci)
        v_rel = relative_velocity_eci(r_eci, v_eci)
        speed = np.sqrt(np.einsum("ni,ni->n", v_rel, v_rel))
        u = v_rel / speed[:, None]
        r_hat = r_eci / np.sqrt(np.einsum("ni,ni->n", r_eci, r_eci))[:, None]
        up = r_hat - np.einsum("ni,ni->n", r_hat, u)[:, None] * u
        up = up / np.sqrt(np.einsum("ni,ni->n", up, up))[:, None]
        right = np.cross(u, up)
        rho = self._density(altitude)
        qbar = 0.5 * rho * speed**2
        sigma = np.asarray(bank_angle_rad, dtype=float)
        lift_dir = np.cos(sigma)[:, None] * up + np.sin(sigma)[:, None] * right
        a_aero = qbar[:, None] * (self._lift_k[:, None] * lift_dir - self._drag_k[:, None] * u)
        accel = gravity_acceleration_eci(r_eci) + a_aero
        heat = SUTTON_GRAVES_K * np.sqrt(rho / self.params["nose_radius_m"]) * speed**3
        load = qbar * np.hypot(self._lift_k, self._drag_k) / STANDARD_GRAVITY_M_S2
        return accel, PointMassOutputs(altitude, speed, rho, qbar, load, heat, a_aero)

    def rk4_step(
        self, r_eci: FloatArray, v_eci: FloatArray, bank_angle_rad: FloatArray, dt_s: float
    ) -> tuple[FloatArray, FloatArray, PointMassOutputs]:
        """One RK4 step of dt_s [s] with sigma held; returns (r, v) after and the outputs before."""
        a1, out = self.evaluate(r_eci, v_eci, bank_angle_rad)
        r2, v2 = r_eci + 0.5 * dt_s * v_eci, v_eci + 0.5 * dt_s * a1
        a2, _ = self.evaluate(r2, v2, bank_angle_rad)
        r3, v3 = r_eci + 0.5 * dt_s * v2, v_eci + 0.5 * dt_s * a2
        a3, _ = self.evaluate(r3, v3, bank_angle_rad)
        r4, v4 = r_eci + dt_s * v3, v_eci + dt_s * a3
        a4, _ = self.evaluate(r4, v4, bank_angle_rad)
        r_new = r_eci + dt_s / 6.0 * (v_eci + 2.0 * v2 + 2.0 * v3 + v4)
        v_new = v_eci + dt_s / 6.0 * (a1 + 2.0 * a2 + 2.0 * a3 + a4)
        return r_new, v_new, out


class Trajectory(NamedTuple):
    """Sampled histories, arrays (K, N) or (K, N, 3) on the common time grid (K samples).

    ``active[k, n]`` is False once vehicle n has passed the terminal altitude (its later samples
    repeat the terminal state). ``terminal_*`` hold the state interpolated to the terminal altitude.
    """

    time_s: FloatArray
    position_eci: FloatArray
    velocity_eci: FloatArray
    bank_angle_rad: FloatArray
    altitude_m: FloatArray
    speed_relative_m_s: FloatArray
    load_factor: FloatArray
    heat_flux_w_m2: FloatArray
    dynamic_pressure_pa: FloatArray
    active: FloatArray
    terminal_time_s: FloatArray
    terminal_position_eci: FloatArray
    terminal_velocity_eci: FloatArray
    heat_load_j_m2: FloatArray

    @property
    def peak_load_factor(self) -> FloatArray:
        return np.max(np.where(self.active, self.load_factor, 0.0), axis=0)

    @property
    def peak_heat_flux_w_m2(self) -> FloatArray:
        return np.max(np.where(self.active, self.heat_flux_w_m2, 0.0), axis=0)

    @property
    def peak_dynamic_pressure_pa(self) -> FloatArray:
        return np.max(np.where(self.active, self.dynamic_pressure_pa, 0.0), axis=0)


BankLaw = Callable[[float, FloatArray, FloatArray, PointMassOutputs | None], FloatArray]


def simulate(
    model: PointMassModel,
    r0_eci: ArrayLike,
    v0_eci: ArrayLike,
    bank_law: BankLaw,
    dt_s: float = 0.5,
    t0_s: float = 0.0,
    terminal_altitude_m: float = 7000.0,
    max_time_s: float = 2000.0,
) -> Trajectory:
    """Fly all N vehicles from (r0, v0) until each passes terminal_altitude_m (or max_time_s).

    bank_law(t, r, v, outputs_prev) -> sigma (N,) is called once per step (held over it);
    outputs_prev are the outputs at the start of the previous step (None on the first).
    The terminal state is linearly interpolated in altitude between the two steps around the
    crossing. The heat load integral uses the trapezoidal rule up to the crossing.
    """
    if dt_s <= 0.0:
        raise ValueError(f"dt_s must be > 0, got {dt_s}")
    n = model.batch_size
    r = np.broadcast_to(np.asarray(r0_eci, dtype=float), (n, 3)).copy()
    v = np.broadcast_to(np.asarray(v0_eci, dtype=float), (n, 3)).copy()
    active = np.ones(n, dtype=bool)
    term_t = np.full(n, np.nan)
    term_r = np.full((n, 3), np.nan)
    term_v = np.full((n, 3), np.nan)
    heat_load = np.zeros(n)
    hist: dict[str, list[FloatArray]] = {
        k: [] for k in ("t", "r", "v", "bank", "h", "vr", "n", "q", "qbar", "active")
    }
    t = t0_s
    prev_out: PointMassOutputs | None = None
    prev_heat = None
    steps = math.ceil((max_time_s - t0_s) / dt_s)
    for _ in range(steps):
        bank = np.asarray(bank_law(t, r, v, prev_out), dtype=float)
        r_new, v_new, out = model.rk4_step(r, v, bank, dt_s)
        for key, val in (
            ("t", np.full(n, t)),
            ("r", r),
            ("v", v),
            ("bank", bank),
            ("h", out.altitude_m),
            ("vr", out.speed_relative_m_s),
            ("n", out.load_factor),
            ("q", out.heat_flux_w_m2),
            ("qbar", out.dynamic_pressure_pa),
            ("active", active.copy()),
        ):
            hist[key].append(val)
        if prev_heat is not None:
            heat_load += np.where(active, 0.5 * (prev_heat + out.heat_flux_w_m2) * dt_s, 0.0)
        prev_heat = out.heat_flux_w_m2
        # Terminal crossing inside this step: altitude at the end of the step.
        _, _, h_new = ecef_to_geodetic(r_new)
        crossing = active & (h_new <= terminal_altitude_m)
        if np.any(crossing):
            frac = np.clip(
                (out.altitude_m - terminal_altitude_m) / (out.altitude_m - h_new), 0.0, 1.0
            )
            term_t = np.where(crossing, t + frac * dt_s, term_t)
            term_r = np.where(crossing[:, None], r + frac[:, None] * (r_new - r), term_r)
            term_v = np.where(crossing[:, None], v + frac[:, None] * (v_new - v), term_v)
            # Heat load over the partial step (flux at the crossing ~ linear in time).
            _, out_new = model.evaluate(r_new, v_new, bank)
            q_end = out.heat_flux_w_m2 + frac * (out_new.heat_flux_w_m2 - out.heat_flux_w_m2)
            heat_load += np.where(crossing, 0.5 * (out.heat_flux_w_m2 + q_end) * frac * dt_s, 0.0)
            prev_heat = np.where(crossing, 0.0, prev_heat)
        active = active & ~crossing
        r = np.where(active[:, None], r_new, r)
        v = np.where(active[:, None], v_new, v)
        prev_out = out
        t = t0_s + (len(hist["t"])) * dt_s
        if not np.any(active):
            break
    stacked = {k: np.stack(vals) for k, vals in hist.items()}
    return Trajectory(
        time_s=stacked["t"][:, 0],
        position_eci=stacked["r"],
        velocity_eci=stacked["v"],
        bank_angle_rad=stacked["bank"],
        altitude_m=stacked["h"],
        speed_relative_m_s=stacked["vr"],
        load_factor=stacked["n"],
        heat_flux_w_m2=stacked["q"],
        dynamic_pressure_pa=stacked["qbar"],
        active=stacked["active"],
        terminal_time_s=term_t,
        terminal_position_eci=term_r,
        terminal_velocity_eci=term_v,
        heat_load_j_m2=heat_load,
    )


def entry_state_eci(
    latitude_rad: ArrayLike,
    longitude_rad: ArrayLike,
    altitude_m: ArrayLike,
    speed_m_s: ArrayLike,
    flight_path_angle_rad: ArrayLike,
    heading_rad: ArrayLike,
    time_s: float = 0.0,
    velocity_reference: str = "inertial",
) -> tuple[FloatArray, FloatArray]:
    """ECI (r [m], v [m/s]) from geodetic lat/lon/alt and speed, gamma, psi in the local geocentric NED.

    velocity_reference "inertial": (speed, gamma, psi) describe the inertial velocity;
    "relative": they describe the Earth-relative velocity and omega x r is added.
    """
    r_ecef = geodetic_to_ecef(latitude_rad, longitude_rad, altitude_m)
    r_eci = ecef_to_eci(r_ecef, time_s)
    gamma = np.asarray(flight_path_angle_rad, dtype=float)
    psi = np.asarray(heading_rad, dtype=float)
    speed = np.asarray(speed_m_s, dtype=float)
    v_local = np.stack(
        np.broadcast_arrays(
            speed * np.cos(gamma) * np.cos(psi),
            speed * np.cos(gamma) * np.sin(psi),
            -speed * np.sin(gamma),
        ),
        axis=-1,
    )
    v_eci = np.einsum("...ji,...j->...i", local_from_eci_matrix(r_eci), v_local)
    if velocity_reference == "relative":
        v_eci = v_eci + np.cross(EARTH_RATE_VECTOR_ECI, r_eci)
    elif velocity_reference != "inertial":
        raise ValueError(
            f"velocity_reference must be 'inertial' or 'relative', got {velocity_reference!r}"
        )
    return r_eci, v_eci


class GuidedFlight(NamedTuple):
    """Closed-loop result: the trajectory, the raw/filtered bank history and the reversal log."""

    trajectory: Trajectory
    guidance_time_s: FloatArray  # (G,)
    bank_angle_raw_rad: FloatArray  # (G, N) guidance command
    reversal_count: NDArray[np.int64]  # (N,) at the end
    reversal_times_s: list[list[float]]  # per vehicle, times the guidance commanded a reversal
    terminal_range_to_go_m: FloatArray  # (N,) miss distance at the terminal altitude
    guidance_outputs: list[object]  # GuidanceOutput per guidance call


def simulate_guided(
    model: PointMassModel,
    r0_eci: ArrayLike,
    v0_eci: ArrayLike,
    guidance: object,
    bank_filter: object,
    guidance_rate_hz: float = 1.0,
    filter_rate_hz: float = 50.0,
    dynamics_rate_hz: float = 10.0,
    terminal_altitude_m: float = 7000.0,
    max_time_s: float = 2000.0,
) -> GuidedFlight:
    """Fly the 3-DOF model under a guidance core and the ITAE bank filter, perfect attitude tracking.

    Per dynamics step (rate dynamics_rate_hz, RK4): on guidance ticks (every 1/guidance_rate_hz s)
    ``guidance.step(t, r, v)`` gives the raw bank (held between ticks); the bank filter
    (``step(u) -> output.bank_angle``, e.g. acrv_gnc.itae_filter.ItaeFilter) runs at
    filter_rate_hz on the held raw command and the vehicle flies the filtered bank at the start of
    the step, held over it (filter_rate_hz / dynamics_rate_hz filter steps per dynamics step).
    The miss is the guidance's range to go evaluated at the interpolated terminal state.
    """
    sub = filter_rate_hz / dynamics_rate_hz
    per_guidance = dynamics_rate_hz / guidance_rate_hz
    if abs(sub - round(sub)) > 1e-9 or abs(per_guidance - round(per_guidance)) > 1e-9:
        raise ValueError(
            "simulate_guided: filter_rate_hz / dynamics_rate_hz and dynamics_rate_hz / "
            f"guidance_rate_hz must be integers, got {sub} and {per_guidance}"
        )
    n_sub, n_guid = round(sub), round(per_guidance)
    n = model.batch_size
    state: dict[str, object] = {"k": 0, "raw": np.zeros(n), "count": np.zeros(n, dtype=np.int64)}
    times: list[float] = []
    raws: list[FloatArray] = []
    outputs: list[object] = []
    reversal_times: list[list[float]] = [[] for _ in range(n)]

    def law(t: float, r: FloatArray, v: FloatArray, _out: object) -> FloatArray:
        k = int(state["k"])  # type: ignore[call-overload]
        if k % n_guid == 0:
            g = guidance.step(t, r, v)  # type: ignore[attr-defined]
            raw = np.asarray(g.bank_angle_raw_rad, dtype=float)
            count = np.asarray(g.reversal_count)
            for i in np.flatnonzero(count != state["count"]):
                reversal_times[i].append(t)
            state["raw"], state["count"] = raw, count
            times.append(t)
            raws.append(raw)
            outputs.append(g)
        raw_held: Any = state["raw"]
        bank: FloatArray = np.asarray(bank_filter.step(raw_held).bank_angle, dtype=np.float64)  # type: ignore[attr-defined]
        for _ in range(n_sub - 1):
            bank_filter.step(raw_held)  # type: ignore[attr-defined]
        state["k"] = k + 1
        return bank

    tr = simulate(
        model,
        r0_eci,
        v0_eci,
        law,
        dt_s=1.0 / dynamics_rate_hz,
        terminal_altitude_m=terminal_altitude_m,
        max_time_s=max_time_s,
    )
    from acrv_gnc.guidance.geometry import target_relations

    miss, _, _, _ = target_relations(
        tr.terminal_time_s,
        tr.terminal_position_eci,
        tr.terminal_velocity_eci,
        guidance.target_position_ecef,  # type: ignore[attr-defined]
    )
    return GuidedFlight(
        trajectory=tr,
        guidance_time_s=np.asarray(times),
        bank_angle_raw_rad=np.stack(raws),
        reversal_count=np.asarray(state["count"]),
        reversal_times_s=reversal_times,
        terminal_range_to_go_m=miss,
        guidance_outputs=outputs,
    )


# --- Closed-loop guidance verification cases ---------------------------------------------------


class DispersionCase(NamedTuple):
    """One-at-a-time dispersion of the guidance verification (deltas from the nominal entry)."""

    name: str
    flight_path_angle_delta_deg: float = 0.0
    speed_delta_m_s: float = 0.0
    lift_to_drag_scale: float = 1.0
    density_scale: float = 1.0
    trim_alpha_delta_deg: float = 0.0


GUIDANCE_DISPERSION_CASES: tuple[DispersionCase, ...] = (
    DispersionCase("nominal"),
    DispersionCase("gamma -0.15 deg", flight_path_angle_delta_deg=-0.15),
    DispersionCase("gamma +0.15 deg", flight_path_angle_delta_deg=+0.15),
    DispersionCase("speed -15 m/s", speed_delta_m_s=-15.0),
    DispersionCase("speed +15 m/s", speed_delta_m_s=+15.0),
    DispersionCase("L/D -10 %", lift_to_drag_scale=0.9),
    DispersionCase("L/D +10 %", lift_to_drag_scale=1.1),
    DispersionCase("density -20 %", density_scale=0.8),
    DispersionCase("density +20 %", density_scale=1.2),
    DispersionCase("alpha -2 deg", trim_alpha_delta_deg=-2.0),
    DispersionCase("alpha +2 deg", trim_alpha_delta_deg=+2.0),
)


def fly_guidance_cases(
    entry: dict[str, float],
    guidance_factory: Callable[[int], object],
    filter_factory: Callable[[], object],
    cases: tuple[DispersionCase, ...] = GUIDANCE_DISPERSION_CASES,
    dynamics_rate_hz: float = 10.0,
    guidance_rate_hz: float = 1.0,
    filter_rate_hz: float = 50.0,
    terminal_altitude_m: float = 7000.0,
) -> GuidedFlight:
    """Fly all cases as ONE batch (row i = cases[i]) from the entry interface.

    entry: latitude_deg, longitude_deg, altitude_m, speed_m_s, flight_path_angle_deg,
    heading_deg (inertial velocity, local geocentric frame). guidance_factory(N) builds the
    guidance core for N vehicles, filter_factory() the bank filter.
    """
    n = len(cases)
    gamma = np.radians(
        entry["flight_path_angle_deg"] + np.array([c.flight_path_angle_delta_deg for c in cases])
    )
    speed = entry["speed_m_s"] + np.array([c.speed_delta_m_s for c in cases])
    r0, v0 = entry_state_eci(
        np.full(n, math.radians(entry["latitude_deg"])),
        np.full(n, math.radians(entry["longitude_deg"])),
        np.full(n, entry["altitude_m"]),
        speed,
        gamma,
        np.full(n, math.radians(entry["heading_deg"])),
    )
    vehicle = PointMassVehicle(
        trim_alpha_rad=np.radians(
            TRIM_ALPHA_DEG + np.array([c.trim_alpha_delta_deg for c in cases])
        ),
        lift_to_drag_scale=np.array([c.lift_to_drag_scale for c in cases]),
        density_scale=np.array([c.density_scale for c in cases]),
    )
    model = PointMassModel(vehicle, batch_size=n)
    return simulate_guided(
        model,
        r0,
        v0,
        guidance_factory(n),
        filter_factory(),
        guidance_rate_hz=guidance_rate_hz,
        filter_rate_hz=filter_rate_hz,
        dynamics_rate_hz=dynamics_rate_hz,
        terminal_altitude_m=terminal_altitude_m,
    )
