"""Plant core: N rigid capsules over a rotating oblate Earth, fixed-step RK4 (pure Python + numba).

    core = PlantCore(load_scenario(), batch_size=1)
    core.step(thruster_on)          # bool (N, 12) held over the step, or None = all off
    out = core.outputs()            # dict with every VehicleState field, arrays with leading N

State per vehicle: position_eci, velocity_eci, q (x, y, z, w body -> ECI), body rates, mass and
heat load, integrated together by RK4 at dt = 1 / rates.plant_hz (quaternion renormalised after
each step). Time t = initial.time_s + step_index * dt; ECEF = ECI at t = 0.

The derivative (``models.kernel``) is compiled with numba (cache=True); derived outputs (geodesy,
wind angles) are computed only in :meth:`PlantCore.outputs`, by one compiled pass over the batch
built on the scalar kernels of ``acrv_gnc.frames``.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from acrv_gnc import frames
from acrv_gnc.quaternion import quaternion_from_dcm, quaternion_multiply
from acrv_sim.config.scenario import Scenario
from acrv_sim.models import kernel, rcs
from acrv_sim.models.aero_database import aero_database
from acrv_sim.models.aerodynamics import newtonian_table
from acrv_sim.models.atmosphere import (
    AtmosphereTable,
    DensityPerturbation,
    nrlmsis_table,
    us76_table,
)
from acrv_sim.models.wind import hwm14_climatology

FloatArray = NDArray[np.float64]
PARALLEL_THRESHOLD = 64  # vehicles; below this the serial kernel has less overhead

VEHICLE_STATE_FIELDS = (
    "position_eci",
    "velocity_eci",
    "orientation",
    "angular_velocity",
    "mass_kg",
    "latitude_rad",
    "longitude_rad",
    "altitude_m",
    "geocentric_latitude_rad",
    "speed_relative_m_s",
    "flight_path_angle_rad",
    "heading_rad",
    "angle_of_attack_rad",
    "sideslip_rad",
    "bank_angle_rad",
    "mach",
    "dynamic_pressure_pa",
    "heat_flux_w_m2",
    "heat_load_j_m2",
    "load_factor_g",
    "aero_torque_body",
    "thrust_torque_body",
    "propellant_used_kg",
)


_KERNEL_NAMES = tuple(name for name, _ in kernel.VECTOR_OUTPUTS) + kernel.SCALAR_OUTPUTS
assert sorted(_KERNEL_NAMES) == sorted(VEHICLE_STATE_FIELDS)
# (field, index into the kernel's vectors + scalars), in VEHICLE_STATE_FIELDS order.
_FIELD_ORDER = tuple((name, _KERNEL_NAMES.index(name)) for name in VEHICLE_STATE_FIELDS)
_SCALAR_RANGE = range(len(kernel.SCALAR_OUTPUTS))


def initial_state_from_scenario(scenario: Scenario) -> tuple[FloatArray, ...]:
    """(r_eci, v_eci, q, w_body) of one vehicle from the ``initial`` section of a scenario."""
    init = scenario.initial
    t0 = init.time_s
    if init.state_frame == "geodetic":
        r_ecef = frames.geodetic_to_ecef(
            np.radians(init.latitude_deg), np.radians(init.longitude_deg), init.altitude_m
        )
        r_eci = frames.ecef_to_eci(r_ecef, t0)
        gamma = np.radians(init.flight_path_angle_deg)
        psi = np.radians(init.heading_deg)
        v_local = init.speed_m_s * np.array(
            [np.cos(gamma) * np.cos(psi), np.cos(gamma) * np.sin(psi), -np.sin(gamma)]
        )
        v_eci = frames.local_from_eci_matrix(r_eci).T @ v_local
        if init.velocity_reference == "relative":
            v_eci = v_eci + np.cross(frames.EARTH_RATE_VECTOR_ECI, r_eci)
    else:
        r_eci = np.asarray(init.position_eci_m, dtype=float)
        v_eci = np.asarray(init.velocity_eci_m_s, dtype=float)
    if init.attitude == "quaternion":
        q = np.asarray(init.quaternion, dtype=float)
    else:
        _, gamma_rel, psi_rel = frames.flight_path_state(r_eci, v_eci, t0)
        body_from_eci = frames.body_from_eci_matrix(
            np.radians(init.angle_of_attack_deg),
            np.radians(init.sideslip_deg),
            np.radians(init.bank_angle_deg),
            gamma_rel,
            psi_rel,
            r_eci,
            t0,
        )
        q = quaternion_from_dcm(body_from_eci.T)
    if init.attitude_offset_quaternion is not None:
        q = quaternion_multiply(q, np.asarray(init.attitude_offset_quaternion, dtype=float))
    w = np.asarray(init.angular_velocity_body_rad_s, dtype=float)
    return r_eci, v_eci, q / np.linalg.norm(q), w


#: kernel code (P_AERO_MODEL) of each vehicle.aero.model
AERO_MODEL_CODES = {"newtonian": 0.0, "constant": 1.0, "apollo": 2.0}


def vehicle_parameter_row(scenario: Scenario) -> FloatArray:
    """Kernel parameter row (models.kernel.P_*) for the scenario's vehicle and environment."""
    veh, env = scenario.vehicle, scenario.environment
    aero = veh.aero
    p = np.zeros(kernel.PARAM_SIZE)
    p[kernel.P_AERO_MODEL] = AERO_MODEL_CODES[aero.model]
    p[kernel.P_AREA] = veh.reference_area_m2
    p[kernel.P_LENGTH] = veh.reference_length_m
    p[kernel.P_CG : kernel.P_CG + 3] = aero.cg_from_vertex_m
    p[kernel.P_CD] = aero.drag_coefficient
    p[kernel.P_CL] = aero.lift_coefficient
    p[kernel.P_DAMP_LENGTH : kernel.P_DAMP_LENGTH + 3] = aero.damping_lengths_m
    p[kernel.P_DAMP_COEFF : kernel.P_DAMP_COEFF + 3] = aero.damping_derivatives
    p[kernel.P_NOSE_RADIUS] = veh.nose_radius_m
    inertia = veh.total_inertia_kg_m2
    p[kernel.P_J : kernel.P_J + 9] = inertia.ravel()
    p[kernel.P_JINV : kernel.P_JINV + 9] = np.linalg.inv(inertia).ravel()
    p[kernel.P_GRAVITY_MODEL] = {"none": 0.0, "point_mass": 1.0, "j2": 2.0}[env.gravity]
    p[kernel.P_ATMOSPHERE_MODEL] = 1.0 if env.atmosphere == "exponential" else 0.0
    p[kernel.P_ENV_ATMOSPHERE_TABLE] = 1.0 if env.atmosphere == "nrlmsis" else 0.0
    p[kernel.P_ENV_WIND_PROFILE] = 1.0 if env.wind.model == "profile" else 0.0
    p[kernel.P_RHO0] = env.sea_level_density_kg_m3
    p[kernel.P_SCALE_HEIGHT] = env.scale_height_m
    p[kernel.P_AERO_FORCE_SCALE] = aero.force_scale
    p[kernel.P_LIFT_SCALE] = 1.0  # dispersions set it per vehicle (PlantCore.params)
    p[kernel.P_IDEAL_TORQUE : kernel.P_IDEAL_TORQUE + 3] = 0.0  # set per step (continuous)
    p[kernel.P_AERO_DB_DRAW : kernel.P_AERO_DB_DRAW + 4] = 0.0  # dispersions set them per vehicle
    prop = veh.propellant
    if prop.follows_propellant:
        cg = np.asarray(aero.cg_from_vertex_m, dtype=float)
        q = prop.inertia_about_kg_m2(cg)
        p[kernel.P_MASS_MODEL] = 1.0
        p[kernel.P_MASS_LOADED] = veh.mass_kg
        p[kernel.P_PROPELLANT_LOADED] = prop.loaded_kg
        p[kernel.P_CG_FROM_PROPELLANT : kernel.P_CG_FROM_PROPELLANT + 3] = cg - prop.centroid_m
        p[kernel.P_PROPELLANT_INERTIA : kernel.P_PROPELLANT_INERTIA + 6] = (
            q[0, 0], q[1, 1], q[2, 2], q[0, 1], q[0, 2], q[1, 2],
        )  # fmt: skip
    return p


class PlantCore:
    """Batch plant core. Per-vehicle arrays (``params``, ``state``) may be edited before stepping
    (Monte Carlo dispersions); :meth:`set_density_perturbation` installs density profiles,
    :meth:`set_thruster_dispersion` per-thruster thrust scales and misalignments.
    ``case_indices`` (N,) and ``case_seeds`` (N,) name the Monte Carlo case each row flies
    (default 0 .. N-1 of the scenario's seed; a dispersion sets its draws' indices and campaign
    seeds): the sensors of row i are those of that case.

    Per-vehicle thruster tables (read them; install them with set_thruster_dispersion):
    ``thruster_force_body`` (N, 12, 3) [N], ``thruster_torque_body`` (N, 12, 3) [N m] about the
    centre of mass, ``thruster_mass_flow_kg_s`` (N, 12); by default every row is the nominal
    layout of ``models.rcs`` with the scenario's Isp.

    Environment (per vehicle; install with set_environment_atmosphere / set_wind_profile):
    ``env_atmosphere`` (N, K, 2) [ln density, speed of sound] on ``env_atmosphere_start_m`` +
    k ``env_atmosphere_step_m`` (flown with atmosphere ``nrlmsis``: by default every row the
    scenario's NRLMSIS table), ``env_wind`` (N, Kw, 2) [north, east m/s] on ``env_wind_start_m``
    + k ``env_wind_step_m`` (flown with wind model ``profile``: by default the HWM14 mean of
    the scenario's month)."""

    def __init__(self, scenario: Scenario, batch_size: int = 1) -> None:
        if batch_size < 1:
            raise ValueError(f"batch_size must be >= 1, got {batch_size}")
        self.scenario = scenario
        self.batch_size = batch_size
        self.dt = 1.0 / scenario.rates.plant_hz
        self.initial_time_s = scenario.initial.time_s
        self.step_index = 0
        self.case_indices = np.arange(batch_size, dtype=np.int64)
        self.case_seeds = np.full(batch_size, scenario.seed, dtype=np.int64)
        r, v, q, w = initial_state_from_scenario(scenario)
        self.state = np.zeros((batch_size, kernel.STATE_SIZE))
        self.state[:, 0:3] = r
        self.state[:, 3:6] = v
        self.state[:, 6:10] = q
        self.state[:, 10:13] = w
        self.state[:, 13] = scenario.vehicle.mass_kg
        self.initial_mass_kg = self.state[:, 13].copy()
        self.params = np.tile(vehicle_parameter_row(scenario), (batch_size, 1))
        self.rcs_enabled = scenario.vehicle.rcs.enabled
        # "thrusters": the 12 RCS thrusters (on-masks); "continuous": an ideal torque actuator
        # that applies the commanded torque as it is (the paper's continuous case, Figs. 2-4).
        self.continuous_actuator = scenario.vehicle.rcs.continuous
        self.isp_s = float(scenario.vehicle.rcs.isp_s)
        self._install_thrusters(rcs.thruster_tables(isp_s=self.isp_s, batch_size=batch_size))
        self._off = np.zeros((batch_size, rcs.NUMBER_OF_THRUSTERS), dtype=np.bool_)
        self.thruster_on = self._off.copy()
        table = newtonian_table()
        self._aero_table = np.ascontiguousarray(
            np.column_stack([table.cx, table.cz, table.cm_vertex])
        )
        database = aero_database()
        self.aero_db = database.coefficients
        self.aero_db_mach = database.mach_table
        self.aero_db_alpha = database.alpha_grid
        atm = us76_table()
        self._atm_table = np.ascontiguousarray(
            np.column_stack([atm.log_density, atm.speed_of_sound_m_s])
        )
        env = scenario.environment
        wind_ned = env.wind_ned_m_s if env.wind.model != "none" else (0.0, 0.0, 0.0)
        self._wind = np.asarray(wind_ned, dtype=float)
        self._vector_shapes = tuple((batch_size, width) for _, width in kernel.VECTOR_OUTPUTS)
        self._pert = np.ones((batch_size, 2))
        self._pert_start, self._pert_step = 0.0, 1.0e6
        self._env_tables_from_scenario()
        self.set_density_perturbation(DensityPerturbation.none(batch_size))

    @property
    def thruster_force_body(self) -> FloatArray:
        return self._thr_force

    @property
    def thruster_torque_body(self) -> FloatArray:
        return self._thr_torque

    @property
    def thruster_mass_flow_kg_s(self) -> FloatArray:
        return self._thr_mdot

    @property
    def density_perturbation(self) -> DensityPerturbation:
        """The installed per-vehicle density profiles (set_density_perturbation)."""
        return DensityPerturbation(self._pert_start, self._pert_step, self._pert.copy())

    @property
    def constant_wind_ned_m_s(self) -> FloatArray:
        """The constant wind (north, east, down) [m/s] every vehicle flies (0 with model none)."""
        return self._wind.copy()

    # --- configuration ---------------------------------------------------------------------

    def _env_tables_from_scenario(self) -> None:
        env = self.scenario.environment
        n = self.batch_size
        if env.atmosphere == "nrlmsis":
            table = nrlmsis_table(env.entry_date_utc, env.f107_sfu, env.f107a_sfu, env.ap)
            self._install_atmosphere([table] * n)
        else:
            self.env_atmosphere = np.zeros((n, 2, 2))
            self.env_atmosphere_start_m, self.env_atmosphere_step_m = 0.0, 1.0
        if env.wind.model == "profile":
            climate = hwm14_climatology()
            profile = climate.profile(env.entry_date_utc.month)
            self._install_wind(np.tile(profile, (n, 1, 1)), 0.0, climate.step_m)
        else:
            self._install_wind(np.zeros((n, 2, 2)), 0.0, 1.0)

    def _install_atmosphere(self, tables: list[AtmosphereTable]) -> None:
        starts = {t.altitude_start_m for t in tables}
        steps = {t.altitude_step_m for t in tables}
        sizes = {t.log_density.size for t in tables}
        if len(starts) != 1 or len(steps) != 1 or len(sizes) != 1:
            raise ValueError("atmosphere tables of one batch must share their altitude grid")
        self.env_atmosphere = np.ascontiguousarray(
            np.stack([np.column_stack([t.log_density, t.speed_of_sound_m_s]) for t in tables]),
            dtype=np.float64,
        )
        self.env_atmosphere_start_m = float(starts.pop())
        self.env_atmosphere_step_m = float(steps.pop())

    def _install_wind(self, profiles: ArrayLike, start_m: float, step_m: float) -> None:
        wind = np.ascontiguousarray(profiles, dtype=np.float64)
        if wind.ndim != 3 or wind.shape[0] != self.batch_size or wind.shape[1:] < (2, 2):
            raise ValueError(f"wind profiles must be (batch_size, K>=2, 2), got {wind.shape}")
        if wind.shape[2] != 2 or step_m <= 0.0:
            raise ValueError(f"wind profiles: shape {wind.shape}, step {step_m} m")
        self.env_wind = wind
        self.env_wind_start_m = float(start_m)
        self.env_wind_step_m = float(step_m)

    def set_environment_atmosphere(self, tables: list[AtmosphereTable]) -> None:
        """Install one atmosphere table per vehicle (flown where P_ENV_ATMOSPHERE_TABLE = 1)."""
        if len(tables) != self.batch_size:
            raise ValueError(f"{len(tables)} atmosphere tables, batch_size is {self.batch_size}")
        self._install_atmosphere(tables)
        self._bind()

    def set_wind_profile(self, profiles: ArrayLike, start_m: float, step_m: float) -> None:
        """Install per-vehicle (north, east) wind profiles [m/s], (N, K, 2) on start_m + k step_m
        (flown where P_ENV_WIND_PROFILE = 1)."""
        self._install_wind(profiles, start_m, step_m)
        self._bind()

    def set_density_perturbation(self, perturbation: DensityPerturbation) -> None:
        """Install per-vehicle multiplicative density profiles (factors of shape (N, K))."""
        if perturbation.factors.shape[0] != self.batch_size:
            raise ValueError(
                f"density perturbation has {perturbation.factors.shape[0]} profiles, "
                f"batch_size is {self.batch_size}"
            )
        self._pert = np.ascontiguousarray(perturbation.factors)
        self._pert_start = float(perturbation.altitude_start_m)
        self._pert_step = float(perturbation.altitude_step_m)
        self._bind()

    def set_thruster_dispersion(
        self,
        thrust_scale: ArrayLike | None = None,
        misalignment_rad: ArrayLike | None = None,
        cg_offset_m: ArrayLike | None = None,
    ) -> None:
        """Install per-vehicle thruster tables (``models.rcs.thruster_tables``, scenario Isp).

        thrust_scale (N, 12): thrust (and mass flow) multiplier per thruster; misalignment_rad
        (N, 12, 2): the two rotation angles of each thruster's force direction about the body
        axes ``rcs.MISALIGNMENT_AXES``; cg_offset_m (N, 3): centre of mass minus the nominal
        one (torque reference). None = nominal (1, 0, 0)."""
        tables = rcs.thruster_tables(
            thrust_scale,
            misalignment_rad,
            cg_offset_m,
            isp_s=self.isp_s,
            batch_size=self.batch_size,
        )
        if tables.mass_flow_kg_s.shape[0] != self.batch_size:
            raise ValueError(
                f"thruster dispersion has {tables.mass_flow_kg_s.shape[0]} vehicles, "
                f"batch_size is {self.batch_size}"
            )
        self._install_thrusters(tables)
        self._bind()

    def _install_thrusters(self, tables: rcs.ThrusterTables) -> None:
        self._thr_force = tables.force_body_n
        self._thr_torque = tables.torque_body_n_m
        self._thr_mdot = tables.mass_flow_kg_s

    def _bind(self) -> None:
        self._tables = (
            self._aero_table,
            float(newtonian_table().step_rad),
            self._atm_table,
            float(us76_table().altitude_start_m),
            float(us76_table().altitude_step_m),
            self._pert,
            self._pert_start,
            self._pert_step,
            self._wind,
            self._thr_force,
            self._thr_torque,
            self._thr_mdot,
            self.aero_db,
            self.aero_db_mach,
            self.aero_db_alpha,
            self.env_atmosphere,
            self.env_atmosphere_start_m,
            self.env_atmosphere_step_m,
            self.env_wind,
            self.env_wind_start_m,
            self.env_wind_step_m,
        )
        self._kernel = (
            kernel.rk4_steps_parallel
            if self.batch_size >= PARALLEL_THRESHOLD
            else kernel.rk4_steps_serial
        )

    # --- stepping --------------------------------------------------------------------------

    @property
    def time_s(self) -> float:
        return self.initial_time_s + self.step_index * self.dt

    def _mask(self, thruster_on: ArrayLike | None) -> NDArray[np.bool_]:
        if thruster_on is None or not self.rcs_enabled:
            return self._off
        on = np.asarray(thruster_on, dtype=np.bool_)
        if on.shape != self._off.shape:
            on = np.broadcast_to(on, self._off.shape)
        return np.ascontiguousarray(on)

    def step(
        self, thruster_on: ArrayLike | None = None, torque_n_m: ArrayLike | None = None
    ) -> None:
        """Advance one RK4 step of dt with the thruster on-mask (N, 12) held over the step; with
        the continuous actuator, the commanded torque (N, 3) in N m instead (mask ignored)."""
        self.advance(1, thruster_on, torque_n_m)

    def advance(
        self,
        n_steps: int,
        thruster_on: ArrayLike | None = None,
        torque_n_m: ArrayLike | None = None,
    ) -> None:
        """Advance n_steps RK4 steps holding one command (one kernel call)."""
        if self.continuous_actuator:
            applied = (
                np.zeros(3)
                if torque_n_m is None or not self.rcs_enabled
                else np.asarray(torque_n_m, dtype=np.float64)
            )
            self.params[:, kernel.P_IDEAL_TORQUE : kernel.P_IDEAL_TORQUE + 3] = applied
            thruster_on = None
        self.thruster_on = self._mask(thruster_on)
        self._kernel(self.state, self.params, self.thruster_on, self.dt, n_steps, *self._tables)
        self.step_index += n_steps

    # --- outputs ---------------------------------------------------------------------------

    def derivatives(self) -> tuple[FloatArray, FloatArray]:
        """(state derivative (N, 15), diagnostics (N, 16)) at the current state and mask."""
        return kernel.evaluate(self.state, self.params, self.thruster_on, *self._tables)

    def outputs(self) -> dict[str, np.ndarray]:
        """Every VehicleState field (vectors (N, 3), quaternion (N, 4), scalars (N,)).

        One compiled pass (``kernel.vehicle_outputs``); every array is freshly allocated."""
        n = self.batch_size
        vectors = tuple([np.empty(shape) for shape in self._vector_shapes])
        scalars = tuple([np.empty(n) for _ in _SCALAR_RANGE])
        kernel.vehicle_outputs(
            self.state,
            self.params,
            self.thruster_on,
            self.time_s,
            self.initial_mass_kg,
            vectors,
            scalars,
            *self._tables,
        )
        arrays = vectors + scalars
        return {name: arrays[i] for name, i in _FIELD_ORDER}

    def mass_properties(self) -> dict[str, np.ndarray]:
        """Centre of mass from the heat-shield vertex (N, 3) [m] and inertia about it (N, 3, 3)
        [kg m^2] at the current masses, as the derivative uses them (``kernel.mass_properties``:
        the loaded vehicle's with the fixed model, the tank model's with
        vehicle.propellant.model = tanks)."""
        shift, inertia = kernel.mass_properties(self.params, self.state[:, 13].copy())
        cg = self.params[:, kernel.P_CG : kernel.P_CG + 3] + shift
        return {"cg_from_vertex_m": cg, "inertia_kg_m2": inertia}

    def atmosphere_outputs(self) -> dict[str, np.ndarray]:
        """Density, speed of sound and geodetic altitude used by the derivative (diagnostics)."""
        _, aux = self.derivatives()
        return {
            "density_kg_m3": aux[:, kernel.A_DENSITY].copy(),
            "speed_of_sound_m_s": aux[:, kernel.A_SOUND].copy(),
            "altitude_m": aux[:, kernel.A_ALTITUDE].copy(),
            "airspeed_m_s": aux[:, kernel.A_AIRSPEED].copy(),
        }
