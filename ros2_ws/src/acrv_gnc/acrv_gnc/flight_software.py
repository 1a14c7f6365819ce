"""The tick logic of each flight-software node, free of rclpy (both schedulers call this).

A task wraps one core and knows what the node does on its tick k: which inputs it takes, what it
outputs (dicts named like the message fields), and how rates relate (the guidance law at 1 Hz
inside a 50 Hz ITAE filter; the modulator's 100 Hz substeps inside a 50 Hz control period).
The ROS nodes (`acrv_gnc.nodes.*`) translate messages to these dicts and back; the in-process
engine (`acrv_sim.engines.inprocess`) passes the dicts directly. Same code, same order, same numbers.

When each task runs and which steps it consumes is `acrv_gnc.schedule`.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass, field, fields
from typing import Any

import numpy as np
from numpy.typing import NDArray

from acrv_gnc.attitude_control import AttitudeControlConfig, SlidingManifoldController
from acrv_gnc.bank_manoeuvre import BankManoeuvreLimiter, axis_manoeuvre_limits
from acrv_gnc.guidance import GuidanceConfig, GuidanceCore, ReferenceTrajectory
from acrv_gnc.ins import InsState
from acrv_gnc.itae_filter import ItaeFilter, ItaeFilterConfig
from acrv_gnc.modulator import ModulatorConfig, ThrusterModulator
from acrv_gnc.nav_filter import N_STATES, FilterReport, GnssMeasurement, InsGnssNavigator
from acrv_gnc.navigation import NavigationConfig, NavigationCore, navigation_solution
from acrv_gnc.quaternion import rotate_rows
from acrv_gnc.reference import ReferenceConfig, ReferenceGenerator
from acrv_gnc.schedule import Rates, time_through_stamp
from acrv_gnc.trim_offset import TrimOffsetConfig, TrimOffsetEstimator

FloatArray = NDArray[np.float64]
Values = dict[str, Any]


@dataclass(frozen=True)
class FlightSoftwareConfig:
    """Configuration of all five flight-software nodes (one section per core)."""

    rates: Rates = field(default_factory=Rates)
    navigation: NavigationConfig = field(default_factory=NavigationConfig)
    guidance: GuidanceConfig = field(default_factory=GuidanceConfig)
    itae: ItaeFilterConfig = field(default_factory=ItaeFilterConfig)
    reference: ReferenceConfig = field(default_factory=ReferenceConfig)
    attitude_controller: AttitudeControlConfig = field(default_factory=AttitudeControlConfig)
    modulator: ModulatorConfig = field(default_factory=ModulatorConfig)


class UndeclaredSection:
    """Stands in for a flight-software section a node does not declare: reading any of its
    values raises, so a task cannot fly that section's defaults where the configuration says
    otherwise (the node would disagree with the in-process engine, which has every section)."""

    def __init__(self, node: str, section: str) -> None:
        self._where = (node, section)

    def __getattr__(self, name: str) -> Any:
        node, section = self._where
        msg = f"/acrv/{node} reads {section}.{name}, but {section} is not one of its sections"
        raise AttributeError(msg)


def node_flight_software_config(
    node: str, rates: Rates, sections: Mapping[str, Any]
) -> FlightSoftwareConfig:
    """The FlightSoftwareConfig of one node: its declared `sections` (section name -> config),
    every other section an UndeclaredSection."""
    names = [f.name for f in fields(FlightSoftwareConfig) if f.name != "rates"]
    unknown = sorted(set(sections) - set(names))
    if unknown:
        raise ValueError(f"/acrv/{node}: unknown flight-software sections {unknown}")
    filled = {name: sections.get(name, UndeclaredSection(node, name)) for name in names}
    return FlightSoftwareConfig(rates=rates, **filled)


#: the NavState fields of the filter (zeros in truth mode): the error-state standard deviations
#: (acrv_gnc.nav_filter layout), the sensed specific force (body, m/s^2) and whether it is
#: sensed, and the GNSS innovation test ratio / use of this tick
FILTER_FIELDS = (
    "error_sigma",
    "specific_force_body",
    "specific_force_valid",
    "gnss_test_ratio",
    "gnss_fix_used",
)


@dataclass(frozen=True)
class SensorInputs:
    """What the navigation takes from the sensors on one tick (ins_gnss mode).

    imu: the IMU samples since the last tick, [(delta_theta (N, 3) rad, delta_v (N, 3) m/s, dt s)],
    body axes; gnss: the fix released this tick or None; uplink: the pre-entry state the
    navigation starts from (its first tick only)."""

    imu: list[tuple[FloatArray, FloatArray, float]]
    gnss: GnssMeasurement | None = None
    uplink: InsState | None = None


class NavigationTask:
    """Navigation node tick: truth (truth mode) or sensors (ins_gnss mode) -> NavState fields.

    `time_s` of the output is the time of the truth sample the solution was computed from (the
    NavState header stamp, as ROS stamps data with the time it refers to).
    """

    def __init__(self, config: NavigationConfig) -> None:
        self.config = config
        self.core = NavigationCore(config)
        self.navigator: InsGnssNavigator | None = None
        #: the filter's report of the last tick (ins_gnss mode)
        self.report: FilterReport | None = None

    def tick(self, truth: Values, sensors: SensorInputs | None = None) -> Values:
        if self.config.mode == "ins_gnss":
            if sensors is None:
                msg = "navigation mode ins_gnss needs the IMU and GNSS inputs"
                raise ValueError(msg)
            return self._filter_tick(truth, sensors)
        out = self.core.step(
            truth["position_eci"],
            truth["velocity_eci"],
            truth["orientation"],
            truth["angular_velocity"],
            truth["time_s"],
        )
        values = {f.name: getattr(out, f.name) for f in fields(out)}
        values["time_s"] = time_through_stamp(values["time_s"])
        single = np.ndim(values["position_eci"]) == 1
        batch = () if single else np.shape(values["position_eci"])[:1]
        values["error_sigma"] = np.zeros((*batch, N_STATES))
        values["specific_force_body"] = np.zeros((*batch, 3))
        values["specific_force_valid"] = np.zeros(batch, dtype=bool) if batch else False
        values["gnss_test_ratio"] = np.zeros(batch) if batch else 0.0
        values["gnss_fix_used"] = np.zeros(batch, dtype=bool) if batch else False
        return values

    def _filter_tick(self, truth: Values, sensors: SensorInputs) -> Values:
        time_s = float(np.asarray(truth["time_s"]).flat[0])
        single = np.ndim(truth["position_eci"]) == 1
        if self.navigator is None:
            if sensors.uplink is None:
                msg = "navigation mode ins_gnss: the first tick needs the uplinked state"
                raise ValueError(msg)
            self.navigator = InsGnssNavigator(
                self.config.ins_gnss, sensors.uplink, time_s,
                output_smoothing_time_s=self.config.output_smoothing_time_s,
            )  # fmt: skip
        nav = self.navigator
        nav.propagate(sensors.imu)
        nav.time_s = time_s  # the tick's time (the sum of the IMU steps, exactly)
        report = self.report = nav.update(sensors.gnss)
        position, velocity, orientation = nav.output()
        n = nav.batch_size
        pick: Callable[[FloatArray], FloatArray] = (
            (lambda a: a[0].copy()) if single else (lambda a: a.copy())
        )
        out = navigation_solution(
            pick(position), pick(velocity), pick(orientation),
            pick(nav.angular_velocity), np.asarray(time_s) if single else np.full(n, time_s),
        )  # fmt: skip
        values = {f.name: getattr(out, f.name) for f in fields(out)}
        values["time_s"] = time_through_stamp(values["time_s"])
        sensed = bool(sensors.imu)
        values["error_sigma"] = pick(report.sigma)
        values["specific_force_body"] = pick(nav.specific_force_body)
        values["specific_force_valid"] = sensed if single else np.full(n, sensed)
        values["gnss_test_ratio"] = float(report.test_ratio[0]) if single else report.test_ratio
        values["gnss_fix_used"] = bool(report.fix_used[0]) if single else report.fix_used
        return values


class GuidanceTask:
    """Guidance node tick (50 Hz): the guidance law on its 1 Hz ticks, the ITAE filter and the
    bank manoeuvre limiter (unless disabled) always. With a trim schedule
    (GuidanceConfig.angle_of_attack_schedule_*) the 1 Hz alpha command passes the same F(s) as
    the bank (Eq. 46), so the reference quaternion, and with it w-hat through H(s), stays
    continuous; with itae.alpha_ramp_lead F(s) is given that command plus its change over the
    last guidance period times F(s)'s ramp lag. With itae.axis_limits the limiter's bounds are
    evaluated on each guidance tick at the commanded alpha and beta (E and c of the modulator,
    H2, eps and J0 of the attitude controller)."""

    def __init__(self, config: FlightSoftwareConfig, batch_size: int = 1) -> None:
        rates = config.rates
        self.period_steps = rates.control_period_steps
        self.law_period_steps = rates.period_steps(rates.guidance_hz, "guidance_hz")
        if self.law_period_steps % self.period_steps:
            msg = f"rates.guidance_hz = {rates.guidance_hz} must divide the control rate"
            raise ValueError(msg)
        self.core = GuidanceCore(
            config.guidance, ReferenceTrajectory.load(), batch_size=batch_size, shaping=config.itae
        )
        self.itae = ItaeFilter(config.itae)
        scheduled = config.guidance.angle_of_attack_schedule_mach is not None
        self.alpha_filter = ItaeFilter(config.itae) if scheduled else None
        itae = config.itae
        self.limiter = (
            BankManoeuvreLimiter(
                itae.bank_rate_limit_rad_s, itae.acceleration_limit_rad_s2, itae.dt
            )
            if itae.manoeuvre_limits
            else None
        )
        self._authority = (
            config.modulator.torque_amplitude_n_m,
            config.modulator.hysteresis_shift_n_m_s,
            config.attitude_controller.H2,
            config.attitude_controller.epsilon,
            config.attitude_controller.J0,
        )
        self._law: Values | None = None
        self._alpha_input: FloatArray | None = None  # what F(s) is given for alpha
        self._law_alpha: FloatArray | None = None  # the law's alpha of the last law tick
        self._shaped: tuple[FloatArray, FloatArray] | None = None  # the last tick's bank, rate
        # sum and count of the sensed aerodynamic acceleration (ECI) since the last law tick
        self._sensed_sum: FloatArray | None = None
        self._sensed_count = 0

    def _sense(self, nav: Values) -> None:
        """Accumulate the navigation's sensed specific force, rotated to ECI (ins_gnss mode)."""
        if not np.all(nav.get("specific_force_valid", False)):
            return
        a_eci = rotate_rows(nav["orientation"], nav["specific_force_body"])
        self._sensed_sum = a_eci if self._sensed_sum is None else self._sensed_sum + a_eci
        self._sensed_count += 1

    def tick(self, step: int, nav: Values) -> Values:
        self._sense(nav)
        if self._law is None or step % self.law_period_steps == 0:
            sensed = None
            if self._sensed_sum is not None:
                sensed = self._sensed_sum / self._sensed_count
                self._sensed_sum, self._sensed_count = None, 0
            out = self.core.step(
                nav["time_s"], nav["position_eci"], nav["velocity_eci"], shaped_bank=self._shaped,
                sensed_aero_acceleration_eci=sensed,
            )  # fmt: skip
            self._law = {
                "angle_of_attack_rad": out.angle_of_attack_rad,
                "sideslip_rad": out.sideslip_rad,
                "bank_angle_raw_rad": out.bank_angle_raw_rad,
                "range_to_go_m": out.range_to_go_m,
                "crossrange_m": out.crossrange_m,
                "heading_error_rad": out.heading_error_rad,
                "reversal_count": out.reversal_count,
            }
            self._law_tick_updates(out.angle_of_attack_rad, out.sideslip_rad)
        smoothed = self.itae.step(self._law["bank_angle_raw_rad"])
        bank, bank_rate = smoothed.bank_angle, smoothed.bank_angle_rate
        if self.limiter is not None:
            if self.itae.config.modulator_onset_limit and not self.itae.config.axis_limits:
                # The onset limit shapes the reversals; the final phase keeps the mean-torque
                # bound (its bank loop needs the faster response).
                final = self.core.final_phase.reshape(np.shape(bank))
                self.limiter.acceleration_limit = np.where(
                    final,
                    self.itae.config.bank_acceleration_limit_rad_s2,
                    self.itae.config.acceleration_limit_rad_s2,
                )
            limited = self.limiter.step(bank, bank_rate)
            bank, bank_rate = limited.bank_angle, limited.bank_angle_rate
        self._shaped = (bank, bank_rate)
        shaped = {"bank_angle_rad": bank, "bank_angle_rate_rad_s": bank_rate}
        if self.alpha_filter is not None:
            assert self._alpha_input is not None
            shaped["angle_of_attack_rad"] = self.alpha_filter.step(self._alpha_input).bank_angle
        return {**self._law, **shaped}

    def _law_tick_updates(self, alpha: FloatArray, beta: FloatArray) -> None:
        """On a guidance-law tick: F(s)'s alpha input (with the ramp lead if selected) and the
        limiter's bounds about the commanded axis (if selected)."""
        itae = self.itae.config
        alpha = np.asarray(alpha, dtype=np.float64)
        if self.alpha_filter is not None:
            previous = self._law_alpha
            self._law_alpha = alpha
            if itae.alpha_ramp_lead and previous is not None:
                law_period_s = self.law_period_steps / self.period_steps * itae.dt
                slope = (alpha - previous) / law_period_s
                self._alpha_input = alpha + itae.ramp_lag_s * slope
            else:
                self._alpha_input = alpha
        if self.limiter is not None and itae.axis_limits:
            assert self._law is not None
            shape = np.shape(self._law["bank_angle_raw_rad"])
            limits = axis_manoeuvre_limits(
                alpha, beta, *self._authority,
                authority_fraction=itae.authority_fraction, onset_fraction=itae.onset_fraction,
            )  # fmt: skip
            self.limiter.rate_limit = limits.rate_rad_s.reshape(shape)
            acceleration = limits.acceleration_rad_s2.reshape(shape)
            if itae.modulator_onset_limit:
                # as in tick: the final phase keeps the mean-torque bound
                final = self.core.final_phase.reshape(shape)
                onset = limits.onset_acceleration_rad_s2.reshape(shape)
                acceleration = np.where(final, acceleration, onset)
            self.limiter.acceleration_limit = acceleration


class ReferenceTask:
    """Reference node tick: (alpha, beta, sigma) commands + navigation -> q_hat, w_hat."""

    def __init__(self, config: ReferenceConfig) -> None:
        self.core = ReferenceGenerator(config)
        self.trim_offset = TrimOffsetEstimator(
            TrimOffsetConfig(
                time_constant_s=config.trim_offset_time_constant_s,
                activation_speed_m_s=config.trim_offset_activation_speed_m_s,
                rate_hz=config.rate_hz,
            )
        )

    def tick(self, nav: Values, command: Values) -> Values:
        alpha, beta = self.trim_offset.step(
            command["angle_of_attack_rad"],
            command["sideslip_rad"],
            nav["orientation"],
            nav["position_eci"],
            nav["velocity_eci"],
            nav["speed_relative_m_s"],
        )
        out = self.core.step(
            alpha,
            beta,
            command["bank_angle_rad"],
            nav["position_eci"],
            nav["velocity_eci"],
            nav["time_s"],
            measured_orientation=nav["orientation"],
        )
        return {"orientation": out.orientation, "angular_velocity": out.angular_velocity}


class AttitudeTask:
    """Attitude-controller node tick: Theorem 2 law (Eq. 38) -> continuous torque."""

    def __init__(self, config: AttitudeControlConfig) -> None:
        self.core = SlidingManifoldController(config)
        self.acceleration_start_s = config.reference_acceleration_start_s
        bound = config.reference_acceleration_torque_limit_n_m
        self._torque_bound = None if bound is None else np.asarray(bound, dtype=np.float64)
        self._J0, self._J0_inv = config.J0, np.linalg.inv(config.J0)
        self._previous: tuple[float, FloatArray] | None = None
        self._first_time_s: float | None = None
        self._acceleration_time_constant_s = np.asarray(
            config.reference_acceleration_time_constant_s, dtype=np.float64
        )
        self._filtered = bool(np.any(self._acceleration_time_constant_s > 0.0))
        self._feedforward: FloatArray | None = None

    def tick(self, nav: Values, reference: Values) -> Values:
        """dw_hat/dt is the backward difference of w_hat over one control period (0 at first,
        and for reference_acceleration_start_s from the first tick); J0 dw_hat/dt is low-passed
        per axis with reference_acceleration_time_constant_s where > 0 (from its first
        difference) and clipped to reference_acceleration_torque_limit_n_m if given."""
        time_s = float(np.asarray(nav["time_s"]).flat[0])
        if self._first_time_s is None:
            self._first_time_s = time_s
        w_hat = np.asarray(reference["angular_velocity"], dtype=np.float64)
        w_hat_dot = np.zeros_like(w_hat)
        started = time_s - self._first_time_s >= self.acceleration_start_s
        if self._previous is not None and time_s > self._previous[0] and started:
            dt = time_s - self._previous[0]
            w_hat_dot = (w_hat - self._previous[1]) / dt
            if self._filtered or self._torque_bound is not None:
                torque = w_hat_dot @ self._J0.T
                if self._filtered:
                    if self._feedforward is not None:
                        tau = self._acceleration_time_constant_s
                        on = tau > 0.0
                        gain = -np.expm1(-dt / np.where(on, tau, 1.0))
                        low_passed = self._feedforward + gain * (torque - self._feedforward)
                        torque = np.where(on, low_passed, torque)
                    self._feedforward = torque
                if self._torque_bound is not None:
                    torque = np.clip(torque, -self._torque_bound, self._torque_bound)
                w_hat_dot = torque @ self._J0_inv.T
        self._previous = (time_s, w_hat.copy())
        out = self.core.step(
            nav["time_s"],
            nav["orientation"],
            nav["angular_velocity"],
            reference["orientation"],
            w_hat,
            reference_angular_acceleration=w_hat_dot,
        )
        return {
            "torque": out.torque,
            "sliding_surface": out.sliding_surface,
            "quaternion_error": out.quaternion_error,
            "angular_velocity_error": out.angular_velocity_error,
            "equivalent_torque": out.equivalent_torque,
        }


class ModulatorTask:
    """Modulator node tick: one control period of 100 Hz substeps, torque held (ZOH)."""

    def __init__(self, config: FlightSoftwareConfig) -> None:
        rates = config.rates
        control = rates.control_period_steps
        self.substep_steps = rates.period_steps(rates.modulator_hz, "modulator_hz")
        if control % self.substep_steps:
            msg = "rates.modulator_hz must be a multiple of the control rate"
            raise ValueError(msg)
        self.substeps = control // self.substep_steps
        self.core = ThrusterModulator(config.modulator)

    def tick(self, step: int, torque_command: Values) -> list[tuple[int, Values]]:
        """[(plant step, ThrusterCommand fields)] for each substep of this control period."""
        commands = []
        for i in range(self.substeps):
            out = self.core.step(torque_command["torque"])
            commands.append(
                (
                    step + i * self.substep_steps,
                    {
                        "axis_state": out.axis_state,
                        "torque": out.torque,
                        "thruster_on": out.thruster_on,
                        "firing_count": out.firing_count,
                        "propellant_used_kg": out.propellant_used_kg,
                    },
                )
            )
        return commands
