"""`--engine inprocess`: the plant and the five flight-software tasks in one process, no DDS.

Same cores, same tick order, same rates and pipelining as the ROS graph
(`acrv_gnc.flight_software`), so both schedulers fly the same trajectory; and batch-capable: N
vehicles advance together, one numpy call per core per tick (Monte Carlo, benchmarks). For N = 1
the values handed between tasks have exactly the shapes the nodes get from their messages.

Order within control tick k (plant step k, a multiple of the control period):
    navigation(k) <- plant state k
    guidance(k)   <- navigation(k)
    reference(k)  <- navigation(k), guidance(k - period)   (one-cycle pipelining)
    attitude(k)   <- navigation(k), reference(k)
    modulator     -> thruster commands for steps k .. k + period - 1
and the plant integrates each step with the command that acts at it
(`acrv_gnc.schedule.applied_command_step`: its own, or one control tick earlier's).
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from acrv_gnc.flight_software import (
    AttitudeTask,
    GuidanceTask,
    ModulatorTask,
    NavigationTask,
    ReferenceTask,
)
from acrv_gnc.schedule import (
    EndCondition,
    applied_command_step,
    guidance_input_step,
    step_time_s,
)
from acrv_gnc.thrusters import NUMBER_OF_THRUSTERS
from acrv_sim.analysis.navigation_consistency import NAVIGATION_KEYS, NavigationConsistency
from acrv_sim.analysis.summary import (
    STATISTICS_STATE_FIELDS,
    FlightRecord,
    FlightStatistics,
    StatisticsAccumulator,
    firing_axes,
    summary_from_statistics,
)
from acrv_sim.config.run_config import RunConfig
from acrv_sim.models.plant import PlantCore
from acrv_sim.models.sensors import SensorSuite, plant_specific_force_body

if TYPE_CHECKING:
    from acrv_sim.campaigns.dispersions import CaseDraw

FloatArray = NDArray[np.float64]
Values = dict[str, Any]
#: (plant step k, plant outputs, navigation, guidance command used, reference, attitude output)
ControlTickObserver = Callable[[int, Values, Values, Values, Values, Values], None]
#: (plant step k, its sim time s, the sensors just fed with step k's truth: `last_imu`, `last_fix`)
SensorStepObserver = Callable[[int, float, SensorSuite], None]

#: VehicleState fields kept per step for the summary (its statistics and the attitude error)
RECORDED_STATE_FIELDS = (*STATISTICS_STATE_FIELDS, "orientation")


@dataclass
class BatchResult:
    """Per-vehicle flight records of an in-process batch, plus the final plant outputs."""

    records: list[FlightRecord]
    final_outputs: list[dict[str, Any]]
    final_step: NDArray[np.int64]
    wall_time_s: float
    steps: int
    extra: dict[str, Any] = field(default_factory=dict)


@dataclass
class StreamingResult:
    """Per-vehicle statistics and summaries of a streamed batch (no per-step history kept)."""

    statistics: list[FlightStatistics]
    summaries: list[dict[str, Any]]
    final_step: NDArray[np.int64]
    wall_time_s: float
    steps: int
    #: per vehicle, the navigation columns (NAVIGATION_KEYS; NaN in the truth mode)
    navigation: list[dict[str, float]] = field(default_factory=list)


@dataclass
class _Finals:
    """Per-vehicle values captured at the control tick where each vehicle finishes."""

    step: NDArray[np.int64]
    outputs: list[dict[str, Any]]
    firings: NDArray[np.int64]
    propellant: FloatArray
    reversals: NDArray[np.int64]


class _HistoryObserver:
    """Keeps every step of every vehicle (FlightRecord per vehicle; for N = 1 runs and tests)."""

    def __init__(self) -> None:
        self.history: dict[str, list[Any]] = {name: [] for name in RECORDED_STATE_FIELDS}
        self.times: list[float] = []
        self.ref_steps: list[int] = []
        self.ref_q: list[FloatArray] = []
        self.commands: list[FloatArray] = []

    def state(self, k: int, t: float, outputs: Values, active: NDArray[np.bool_]) -> None:
        self.times.append(t)
        for name in RECORDED_STATE_FIELDS:  # PlantCore.outputs allocates them afresh each step
            self.history[name].append(outputs[name])

    def reference(
        self, k: int, t: float, q_ref: FloatArray, outputs: Values, active: NDArray[np.bool_]
    ) -> None:
        self.ref_steps.append(k)
        self.ref_q.append(np.array(q_ref, copy=True))

    def command(self, torque: FloatArray, active: NDArray[np.bool_]) -> None:
        self.commands.append(np.array(torque, copy=True))

    def records(self, finals: _Finals) -> list[FlightRecord]:
        time_array = np.asarray(self.times)
        stacked = {name: _stack(v) for name, v in self.history.items()}  # (steps, n, ...)
        ref_stack = _stack(self.ref_q)  # (ticks, n, 4)
        command_stack = _stack(self.commands)  # (ticks, n, 3)
        records = []
        for i in range(finals.step.size):
            last = int(finals.step[i]) + 1
            ref_last = int(
                np.searchsorted(np.asarray(self.ref_steps), finals.step[i], side="right")
            )
            records.append(
                FlightRecord(
                    state_step=np.arange(last, dtype=np.int64),
                    time_s=time_array[:last],
                    latitude_rad=stacked["latitude_rad"][:last, i],
                    longitude_rad=stacked["longitude_rad"][:last, i],
                    altitude_m=stacked["altitude_m"][:last, i],
                    heading_rad=stacked["heading_rad"][:last, i],
                    load_factor_g=stacked["load_factor_g"][:last, i],
                    heat_flux_w_m2=stacked["heat_flux_w_m2"][:last, i],
                    heat_load_j_m2=stacked["heat_load_j_m2"][:last, i],
                    dynamic_pressure_pa=stacked["dynamic_pressure_pa"][:last, i],
                    orientation=stacked["orientation"][:last, i],
                    reference_step=np.asarray(self.ref_steps[:ref_last], dtype=np.int64),
                    reference_orientation=ref_stack[:ref_last, i],
                    propellant_used_kg=float(finals.propellant[i]),
                    thruster_firings=int(finals.firings[i]),
                    bank_reversals=int(finals.reversals[i]),
                    torque_command=command_stack[:ref_last, i],
                )
            )
        return records


class _StreamingObserver:
    """Feeds each step of the batch to the summary's StatisticsAccumulator (O(N) memory), so a
    campaign's statistics are computed by the same code as a recorded flight's."""

    def __init__(self, n: int, end_altitude_m: float, torque_amplitude_n_m: FloatArray) -> None:
        self.accumulator = StatisticsAccumulator(n, end_altitude_m, torque_amplitude_n_m)

    def state(self, k: int, t: float, outputs: Values, active: NDArray[np.bool_]) -> None:
        self.accumulator.add_states(
            np.array([t]), {key: outputs[key][np.newaxis] for key in STATISTICS_STATE_FIELDS},
            active[np.newaxis],
        )  # fmt: skip

    def reference(
        self, k: int, t: float, q_ref: FloatArray, outputs: Values, active: NDArray[np.bool_]
    ) -> None:
        self.accumulator.add_references(
            np.array([t]), q_ref[np.newaxis], np.asarray(outputs["orientation"])[np.newaxis],
            active[np.newaxis],
        )  # fmt: skip

    def command(self, torque: FloatArray, active: NDArray[np.bool_]) -> None:
        self.accumulator.add_commands(torque[np.newaxis], active[np.newaxis])

    def statistics(self, finals: _Finals) -> list[FlightStatistics]:
        return self.accumulator.statistics(finals.propellant, finals.firings, finals.reversals)


def _stack(arrays: list[Any]) -> FloatArray:
    """np.stack of equal-shape arrays (one new leading axis), at a quarter of its cost."""
    if np.ndim(arrays[0]) == 0:
        return np.stack(arrays)
    return np.concatenate(arrays).reshape(len(arrays), *np.shape(arrays[0]))


def _row(values: Values, i: int) -> Values:
    """Vehicle i of batched values, with the shapes a node gets from its message."""
    out: Values = {}
    for key, value in values.items():
        array = value if isinstance(value, np.ndarray) else np.asarray(value)
        if array.ndim and array.shape[0] > i:  # one per vehicle: a row, or a scalar field's number
            out[key] = array[i] if array.ndim >= 2 or key == "time_s" else array.item(i)
        elif key != "time_s" and isinstance(value, np.generic | np.ndarray) and value.ndim == 0:
            out[key] = value.item()
        else:
            out[key] = value
    return out


def _per_vehicle(value: Any, shape: tuple[int, ...]) -> NDArray[Any]:
    """`value` as an array of `shape` (vehicles first): itself, one vehicle's row given a
    leading axis, or one value for every vehicle (a read-only broadcast view)."""
    array = value if isinstance(value, np.ndarray) else np.asarray(value)
    if array.shape == shape:
        return array
    if array.ndim == len(shape) - 1 and shape[0] == 1 and array.shape == shape[1:]:
        return array[np.newaxis]
    return np.broadcast_to(array, shape)


class InProcessFlight:
    """Flies `batch_size` vehicles of one run configuration (identical unless dispersed).

    plant_setup(plant) may edit the PlantCore's per-vehicle arrays before the first step
    (dispersions); navigation_input(truth) -> truth may alter the truth the navigation task sees
    on each control tick (per-vehicle navigation errors; same shapes in and out). case_indices
    (N,): the Monte Carlo case of each vehicle, whose sensor errors it flies (ins_gnss); by
    default the plant's ``case_indices`` after plant_setup.
    """

    def __init__(
        self,
        config: RunConfig,
        batch_size: int = 1,
        plant_setup: Callable[[PlantCore], None] | None = None,
        navigation_input: Callable[[Values], Values] | None = None,
        case_indices: NDArray[np.int64] | None = None,
    ) -> None:
        self.config = config
        self.batch_size = batch_size
        fsw = config.fsw_config()
        self.rates = fsw.rates
        self.plant = PlantCore(config.scenario, batch_size=batch_size)
        if plant_setup is not None:
            plant_setup(self.plant)
        self.navigation_input = navigation_input
        self.navigation = NavigationTask(fsw.navigation)
        # ins_gnss navigation: the plant's IMU and GNSS, errors of case i of campaign seed s from
        # (s, i); the plant's rows name their cases (a dispersion's plant_setup sets its draws'
        # indices and seeds)
        if case_indices is None:
            cases, seeds = self.plant.case_indices, self.plant.case_seeds
        else:
            cases, seeds = np.asarray(case_indices), np.full(len(case_indices), config.seed)
        self.sensors = (
            SensorSuite(config.scenario.sensors, seeds, cases, self.rates.plant_hz)
            if fsw.navigation.mode == "ins_gnss"
            else None
        )
        self.guidance = GuidanceTask(fsw, batch_size=batch_size)
        self.reference = ReferenceTask(fsw.reference)
        self.attitude = AttitudeTask(fsw.attitude_controller)
        self.modulator = ModulatorTask(fsw)
        self.control_period = self.rates.control_period_steps
        self.command_period = self.rates.command_period_steps
        self.initial_time_s = config.scenario.initial.time_s
        termination = config.scenario.termination
        self.end = EndCondition.of(termination.altitude_m, termination.max_time_s, self.rates)
        self.end_altitude_m = self.end.altitude_m

    @classmethod
    def of_cases(cls, config: RunConfig, draws: Sequence[CaseDraw]) -> InProcessFlight:
        """One vehicle per Monte Carlo draw, each with its dispersions applied (plant and
        navigation inputs; its own sensors): a campaign's batch, or one case re-flown by
        `./acrv run --case`."""
        from acrv_sim.campaigns.dispersions import BatchDispersion

        applied = BatchDispersion(list(draws))
        return cls(
            config,
            batch_size=len(draws),
            plant_setup=applied.plant_setup,  # names the cases: their own sensors
            navigation_input=applied.navigation_input,
        )

    def _consistency_tick(
        self, consistency: NavigationConsistency, outputs: Values, active: NDArray[np.bool_]
    ) -> None:
        """The navigation error and NEES / NIS of this control tick (ins_gnss mode)."""
        navigator, report = self.navigation.navigator, self.navigation.report
        if navigator is None or report is None:
            return
        consistency.tick(
            outputs, navigator, report.nis, report.fix_used | report.fix_rejected, active
        )

    def _squeeze(self, values: Values) -> Values:
        return _row(values, 0) if self.batch_size == 1 else values

    def fly(
        self,
        progress: Callable[[int, Values], None] | None = None,
        control_tick: ControlTickObserver | None = None,
        sensor_step: SensorStepObserver | None = None,
    ) -> BatchResult:
        """Fly to the end condition keeping every step (a FlightRecord per vehicle).

        control_tick(k, truth, nav, guidance_command, reference, torque), if given, sees the
        values every task exchanged on each control tick (analysis scripts, tests);
        sensor_step(k, t, sensors), in the ins_gnss mode, the sensors after each plant step's
        sample (what the ROS plant publishes on its sensor topics at k)."""
        started = time.monotonic()
        observer = _HistoryObserver()
        finals, steps = self._loop(observer, progress, control_tick, sensor_step)
        return BatchResult(
            records=observer.records(finals),
            final_outputs=finals.outputs,
            final_step=finals.step,
            wall_time_s=time.monotonic() - started,
            steps=steps,
        )

    def fly_streaming(
        self,
        progress: Callable[[int, Values], None] | None = None,
        *,
        engine: str = "inprocess",
    ) -> StreamingResult:
        """Fly to the end condition keeping only running per-vehicle statistics (campaigns).

        Memory is O(N), independent of the flight length. Each vehicle's summary equals
        `flight_summary` of the FlightRecord `fly` would return (same numbers, same order of
        operations); wall_time_s of each summary is the batch wall time divided by N.
        """
        started = time.monotonic()
        observer = _StreamingObserver(
            self.batch_size,
            self.end_altitude_m,
            np.asarray(self.config.fsw_config().modulator.torque_amplitude_n_m),
        )
        consistency = NavigationConsistency(self.batch_size) if self.sensors is not None else None
        finals, steps = self._loop(observer, progress, consistency=consistency)
        wall = time.monotonic() - started
        stats = observer.statistics(finals)
        target_latitude_rad, target_longitude_rad = self.config.target_rad
        config_hash = self.config.hash()
        approach_azimuth_rad = self.config.approach_azimuth_rad
        summaries = [
            summary_from_statistics(
                s,
                target_latitude_rad=target_latitude_rad,
                target_longitude_rad=target_longitude_rad,
                approach_azimuth_rad=approach_azimuth_rad,
                end_altitude_m=self.end_altitude_m,
                wall_time_s=wall / self.batch_size,
                engine=engine,
                seed=self.config.seed,
                config_hash=config_hash,
            )
            for s in stats
        ]
        return StreamingResult(
            statistics=stats,
            summaries=summaries,
            final_step=finals.step,
            wall_time_s=wall,
            steps=steps,
            navigation=[
                consistency.row(i) if consistency is not None else dict.fromkeys(
                    NAVIGATION_KEYS, math.nan
                )
                for i in range(self.batch_size)
            ],
        )  # fmt: skip

    def _loop(
        self,
        observer: _HistoryObserver | _StreamingObserver,
        progress: Callable[[int, Values], None] | None,
        control_tick: ControlTickObserver | None = None,
        sensor_step: SensorStepObserver | None = None,
        consistency: NavigationConsistency | None = None,
    ) -> tuple[_Finals, int]:
        n = self.batch_size
        commands: dict[int, Values] = {}
        guidance_by_step: dict[int, Values] = {}
        reversals = np.zeros(n, dtype=np.int64)
        finished = np.zeros(n, dtype=bool)
        finals = _Finals(
            step=np.full(n, -1, dtype=np.int64),
            outputs=[{} for _ in range(n)],
            firings=np.zeros(n, dtype=np.int64),
            propellant=np.zeros(n),
            reversals=np.zeros(n, dtype=np.int64),
        )
        thruster_on = np.zeros((n, NUMBER_OF_THRUSTERS), dtype=bool)
        commanded_torque = np.zeros((n, 3))
        axes_on = np.zeros((n, 3), dtype=bool)  # as summary.count_firings, step by step
        firings = np.zeros(n, dtype=np.int64)
        k = 0
        while True:
            outputs = self.plant.outputs()
            t = step_time_s(k, self.rates.plant_hz, self.initial_time_s)
            active = ~finished
            observer.state(k, t, outputs, active)
            if self.sensors is not None:
                self.sensors.observe(k, t, outputs, plant_specific_force_body(self.plant))
                if sensor_step is not None:
                    sensor_step(k, t, self.sensors)
            if not self.plant.continuous_actuator:  # no thrusters, no firings
                now_on = firing_axes(outputs["thrust_torque_body"])
                firings += np.where(active, (now_on & ~axes_on).sum(axis=1), 0)
                axes_on = now_on
            at_control = k % self.control_period == 0
            if at_control:
                truth = self._squeeze({**outputs, "time_s": t})
                if self.navigation_input is not None:
                    truth = self.navigation_input(truth)
                nav = self.navigation.tick(
                    truth, None if self.sensors is None else self.sensors.take()
                )
                if self.batch_size > 1:
                    # One sim time for the whole batch: the scalar a node reads from its header.
                    nav["time_s"] = float(np.asarray(nav["time_s"]).flat[0])
                if consistency is not None:
                    self._consistency_tick(consistency, outputs, ~finished)
                guidance = guidance_by_step[k] = self.guidance.tick(k, nav)
                reversals = guidance["reversal_count"]
                command = guidance_by_step[guidance_input_step(k, self.control_period)]
                for old in [s for s in guidance_by_step if s < k]:
                    del guidance_by_step[old]  # consumed; this tick's serves the next one
                reference = self.reference.tick(nav, command)
                q_ref = _per_vehicle(reference["orientation"], (n, 4))
                observer.reference(k, t, q_ref, outputs, active)
                torque = self.attitude.tick(nav, reference)
                observer.command(_per_vehicle(torque["torque"], (n, 3)), active)
                if control_tick is not None:
                    control_tick(k, outputs, nav, command, reference, torque)
                for step, values in self.modulator.tick(k, torque):
                    commands[step] = values
            applied = applied_command_step(k, self.rates) if k % self.command_period == 0 else None
            if applied is not None:  # None between commands, or in a delayed first frame
                acting = commands.pop(applied)
                thruster_on = _per_vehicle(acting["thruster_on"], (n, NUMBER_OF_THRUSTERS))
                commanded_torque = _per_vehicle(acting["torque"], (n, 3))
            if at_control:
                done_now = ~finished & self.end.reached(k, np.asarray(outputs["altitude_m"]))
                # The propellant the plant lost (truth), not the modulator's own count.
                propellant = _per_vehicle(outputs["propellant_used_kg"], (n,))
                reversal_count = _per_vehicle(reversals, (n,))
                for j in np.nonzero(done_now)[0]:
                    i = int(j)
                    finals.step[i] = k
                    finals.outputs[i] = {
                        key: np.array(v[i], copy=True) for key, v in outputs.items()
                    }
                    finals.firings[i] = int(firings[i])
                    finals.propellant[i] = float(propellant[i])
                    finals.reversals[i] = int(reversal_count[i])
                    if consistency is not None:
                        consistency.finish(i)
                finished |= done_now
            if progress is not None and k % 100 == 0:
                progress(k, outputs)
            if at_control and finished.all():
                break
            self.plant.step(thruster_on, commanded_torque)
            k += 1
        return finals, k + 1
