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
and the plant integrates each step with its command.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from acrv_gnc.flight_software import (
    AttitudeTask,
    GuidanceTask,
    ModulatorTask,
    NavigationTask,
    ReferenceTask,
    step_time_s,
)
from acrv_sim.plant import PlantCore
from acrv_sim.run_config import RunConfig
from acrv_sim.summary import FlightRecord

FloatArray = NDArray[np.float64]
Values = dict[str, Any]

#: VehicleState fields kept per step for the summary and reports
RECORDED_STATE_FIELDS = (
    "latitude_rad",
    "longitude_rad",
    "altitude_m",
    "heading_rad",
    "load_factor_g",
    "heat_flux_w_m2",
    "heat_load_j_m2",
    "dynamic_pressure_pa",
    "orientation",
)


@dataclass
class BatchResult:
    """Per-vehicle flight records of an in-process batch, plus the final plant outputs."""

    records: list[FlightRecord]
    final_outputs: list[dict[str, Any]]
    final_step: NDArray[np.int64]
    wall_time_s: float
    steps: int
    extra: dict[str, Any] = field(default_factory=dict)


def _row(values: Values, i: int) -> Values:
    """Vehicle i of batched values, with the shapes a node gets from its message."""
    out: Values = {}
    for key, value in values.items():
        array = np.asarray(value)
        out[key] = array[i] if array.ndim >= 1 and array.shape[0] > i else value
        if key != "time_s" and isinstance(out[key], np.ndarray) and out[key].ndim == 0:
            out[key] = out[key].item()
    return out


class InProcessFlight:
    """Flies `batch_size` vehicles of one run configuration (identical unless dispersed)."""

    def __init__(
        self,
        config: RunConfig,
        batch_size: int = 1,
        plant_setup: Callable[[PlantCore], None] | None = None,
    ) -> None:
        self.config = config
        self.batch_size = batch_size
        fsw = config.fsw_config()
        self.rates = fsw.rates
        self.plant = PlantCore(config.scenario, batch_size=batch_size)
        if plant_setup is not None:
            plant_setup(self.plant)
        self.navigation = NavigationTask(fsw.navigation)
        self.guidance = GuidanceTask(fsw, batch_size=batch_size)
        self.reference = ReferenceTask(fsw.reference)
        self.attitude = AttitudeTask(fsw.attitude_controller)
        self.modulator = ModulatorTask(fsw)
        self.control_period = self.rates.control_period_steps
        self.command_period = self.rates.period_steps(self.rates.modulator_hz, "modulator_hz")
        self.initial_time_s = float(config.scenario["initial"]["time_s"])
        self.end_altitude_m = float(config.scenario["termination"]["altitude_m"])
        self.max_steps = round(
            float(config.scenario["termination"]["max_time_s"]) * self.rates.plant_hz
        )

    def _squeeze(self, values: Values) -> Values:
        return _row(values, 0) if self.batch_size == 1 else values

    def fly(self, progress: Callable[[int, Values], None] | None = None) -> BatchResult:
        started = time.monotonic()
        n = self.batch_size
        history: dict[str, list[Any]] = {name: [] for name in RECORDED_STATE_FIELDS}
        times: list[float] = []
        ref_steps: list[int] = []
        ref_q: list[FloatArray] = []
        commands: dict[int, Values] = {}
        previous_guidance: Values | None = None
        last_thrusters: Values | None = None
        reversals = np.zeros(n, dtype=np.int64)
        finished = np.zeros(n, dtype=bool)
        final_step = np.full(n, -1, dtype=np.int64)
        final_outputs: list[dict[str, Any]] = [{} for _ in range(n)]
        thruster_on = np.zeros((n, 12), dtype=bool)
        final_firings = np.zeros(n, dtype=np.int64)
        final_propellant = np.zeros(n)
        final_reversals = np.zeros(n, dtype=np.int64)
        k = 0
        while True:
            outputs = self.plant.outputs()
            t = step_time_s(k, self.rates.plant_hz, self.initial_time_s)
            times.append(t)
            for name in RECORDED_STATE_FIELDS:
                history[name].append(np.array(outputs[name], copy=True))
            at_control = k % self.control_period == 0
            if at_control:
                truth = self._squeeze({**outputs, "time_s": t})
                nav = self.navigation.tick(truth)
                guidance = self.guidance.tick(k, nav)
                reversals = np.broadcast_to(np.asarray(guidance["reversal_count"]), (n,)).copy()
                command = previous_guidance if previous_guidance is not None else guidance
                reference = self.reference.tick(nav, command)
                ref_steps.append(k)
                ref_q.append(np.array(np.broadcast_to(reference["orientation"], (n, 4)), copy=True))
                torque = self.attitude.tick(nav, reference)
                for step, values in self.modulator.tick(k, torque):
                    commands[step] = values
                previous_guidance = guidance
            if k % self.command_period == 0:
                last_thrusters = commands.pop(k)
                thruster_on = np.broadcast_to(
                    np.asarray(last_thrusters["thruster_on"], dtype=bool), (n, 12)
                )
            if at_control:
                assert last_thrusters is not None
                done_now = ~finished & (
                    (np.asarray(outputs["altitude_m"]) <= self.end_altitude_m)
                    | (k >= self.max_steps)
                )
                firing = np.broadcast_to(np.asarray(last_thrusters["firing_count"]), (n, 3))
                propellant = np.broadcast_to(np.asarray(last_thrusters["propellant_used_kg"]), (n,))
                for j in np.nonzero(done_now)[0]:
                    i = int(j)
                    final_step[i] = k
                    final_outputs[i] = {
                        key: np.array(v[i], copy=True) for key, v in outputs.items()
                    }
                    final_firings[i] = int(np.sum(firing[i]))
                    final_propellant[i] = float(propellant[i])
                    final_reversals[i] = int(reversals[i])
                finished |= done_now
            if progress is not None and k % 100 == 0:
                progress(k, outputs)
            if at_control and finished.all():
                break
            self.plant.step(thruster_on)
            k += 1
        time_array = np.asarray(times)
        stacked = {name: np.stack(values) for name, values in history.items()}  # (steps, n, ...)
        ref_stack = np.stack(ref_q)  # (ticks, n, 4)
        records = []
        for i in range(n):
            last = int(final_step[i]) + 1
            ref_last = int(np.searchsorted(np.asarray(ref_steps), final_step[i], side="right"))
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
                    reference_step=np.asarray(ref_steps[:ref_last], dtype=np.int64),
                    reference_orientation=ref_stack[:ref_last, i],
                    propellant_used_kg=float(final_propellant[i]),
                    thruster_firings=int(final_firings[i]),
                    bank_reversals=int(final_reversals[i]),
                )
            )
        return BatchResult(
            records=records,
            final_outputs=final_outputs,
            final_step=final_step,
            wall_time_s=time.monotonic() - started,
            steps=k + 1,
        )
