"""The lockstep schedule, written once for the three that fly it: the lockstep nodes, the plant
node and the in-process engine (`acrv_sim.engines.inprocess`).

Plant step k is at sim time t0 + k / plant_hz (stamped in integer nanoseconds). The control tasks
(navigation, reference, attitude control) run on the control ticks, every `control_period_steps`
plant steps; the modulator sends a ThrusterCommand every `command_period_steps` (its substeps
of a control period are sent at once); the guidance law runs at `guidance_hz` inside its task.

Pipelining: the reference generator at tick k uses the guidance command of the previous control
tick (`guidance_input_step`: k - period; tick 0 uses tick 0), so guidance is off the critical path
of the step chain; flight software has that one-cycle latency anyway (20 ms, against the 12 s
bank manoeuvres).

Actuation (`Rates.actuation_delay_ticks`, `applied_command_step`): with 1, the default, a flight
computer's frame: what is computed in frame k is output at the start of frame k + 1, so the
command of tick k acts from step k + period (20 ms later; the thrusters are off during the first
frame). The plant then integrates frame k + 1 while the flight software computes frame k's
command: two ticks are in the step chain at once. With 0, the paper's chain, the thruster command
computed from the state of tick k acts from plant step k on (zero computation time).

The flight ends at the first control tick at or below the end altitude, or at the time limit
(`EndCondition`); that tick's commands are still awaited, so every topic is complete.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields
from functools import cached_property
from typing import Any

import numpy as np


def stamp_ns(step: int, plant_rate_hz: float, initial_time_s: float = 0.0) -> int:
    """Sim time of plant step `step` in integer nanoseconds (the message header stamp)."""
    return round(initial_time_s * 1e9) + round(step * 1e9 / plant_rate_hz)


def stamp_seconds(sec: int, nanosec: int) -> float:
    """Seconds of a (sec, nanosec) stamp, computed the same way in every scheduler."""
    return float(sec) + float(nanosec) * 1e-9


def step_time_s(step: int, plant_rate_hz: float, initial_time_s: float = 0.0) -> float:
    """Sim time (s) of plant step `step`, as a flight-software node reads it from a header."""
    ns = stamp_ns(step, plant_rate_hz, initial_time_s)
    return stamp_seconds(ns // 1_000_000_000, ns % 1_000_000_000)


def time_through_stamp(time_s: Any) -> Any:
    """`time_s` after the trip through an integer-nanosecond header stamp (what a node reads)."""
    if isinstance(time_s, float) or (isinstance(time_s, np.ndarray) and time_s.ndim == 0):
        ns_one = round(float(time_s) * 1e9)  # one vehicle: the same operations on Python numbers
        return stamp_seconds(ns_one // 1_000_000_000, ns_one % 1_000_000_000)
    t = np.asarray(time_s, dtype=np.float64)
    ns = np.round(t * 1e9).astype(np.int64)
    out = (ns // 1_000_000_000).astype(np.float64) + (ns % 1_000_000_000).astype(np.float64) * 1e-9
    return out if out.shape else float(out)


@dataclass(frozen=True)
class Rates:
    """Rates of the step protocol (Hz; every rate divides the plant rate) and its actuation delay
    (control ticks from the state a thruster command is computed from to the plant steps it acts
    on: 1 = a flight computer's one-frame output delay, the default; 0 = the paper's zero-latency
    chain)."""

    plant_hz: float = 100.0
    navigation_hz: float = 50.0
    guidance_hz: float = 1.0
    reference_hz: float = 50.0
    attitude_hz: float = 50.0
    modulator_hz: float = 100.0
    actuation_delay_ticks: int = 1

    def __post_init__(self) -> None:
        """Every rate a finite frequency > 0 Hz dividing plant_hz; navigation, reference and
        attitude at one control rate, which guidance_hz divides; the modulator's substep
        dividing the plant rate; actuation_delay_ticks 0 or 1. ValueError naming the key."""
        for item in fields(self):
            value = getattr(self, item.name)
            if item.name == "actuation_delay_ticks":
                if isinstance(value, bool) or value not in (0, 1):
                    msg = (
                        f"rates.actuation_delay_ticks = {value!r}: must be 0 (the paper's chain) "
                        "or 1 (a flight computer's one-frame output delay)"
                    )
                    raise ValueError(msg)
            elif (
                isinstance(value, bool)
                or not isinstance(value, int | float)
                or not math.isfinite(value)
                or value <= 0
            ):
                raise ValueError(f"rates.{item.name} = {value!r}: must be a finite rate > 0 Hz")
        control = self.control_period_steps
        self.command_period_steps  # noqa: B018 (the modulator's substep divides the plant rate)
        if self.period_steps(self.guidance_hz, "guidance_hz") % control:
            msg = (
                f"rates.guidance_hz = {self.guidance_hz}: must divide the control rate "
                f"({self.plant_hz / control} Hz)"
            )
            raise ValueError(msg)

    def period_steps(self, rate_hz: float, name: str) -> int:
        ratio = self.plant_hz / rate_hz
        if rate_hz <= 0 or abs(ratio - round(ratio)) > 1e-9:
            msg = f"rates.{name} = {rate_hz}: must divide rates.plant_hz = {self.plant_hz}"
            raise ValueError(msg)
        return round(ratio)

    @cached_property
    def control_period_steps(self) -> int:
        """Plant steps per control tick (navigation, reference, attitude share one rate)."""
        periods = {
            self.period_steps(self.navigation_hz, "navigation_hz"),
            self.period_steps(self.reference_hz, "reference_hz"),
            self.period_steps(self.attitude_hz, "attitude_hz"),
        }
        if len(periods) != 1:
            msg = (
                "rates.navigation_hz, reference_hz and attitude_hz must be equal (one control "
                f"tick), got {self.navigation_hz}, {self.reference_hz}, {self.attitude_hz}"
            )
            raise ValueError(msg)
        return periods.pop()

    @cached_property
    def command_period_steps(self) -> int:
        """Plant steps per ThrusterCommand (the modulator's substep)."""
        return self.period_steps(self.modulator_hz, "modulator_hz")


def guidance_input_step(step: int, control_period_steps: int) -> int:
    """The guidance command the reference generator uses at tick `step`: the previous control
    tick's (one-cycle pipelining; tick 0 uses tick 0)."""
    return max(0, step - control_period_steps)


def applied_command_step(step: int, rates: Rates) -> int | None:
    """The ThrusterCommand step whose thrusters act at plant step `step`: `step` itself, or with an
    actuation delay the one computed `actuation_delay_ticks` control ticks earlier; None before
    the first command is out (thrusters off)."""
    applied = step - rates.actuation_delay_ticks * rates.control_period_steps
    return applied if applied >= 0 else None


#: what the node driving the steps logs when the flight is complete: a driver stopped by a signal
#: exits 0 too (an orderly stop), and the runner tells the two apart by this line
FLIGHT_COMPLETE = "flight complete"


@dataclass(frozen=True)
class EndCondition:
    """When the flight ends: the first control tick at or below `altitude_m`, or at `max_steps`
    plant steps (the time limit), whichever comes first."""

    altitude_m: float
    max_steps: int
    control_period_steps: int

    @classmethod
    def of(cls, altitude_m: float, max_time_s: float, rates: Rates) -> EndCondition:
        """From the end altitude (m) and the time limit (s) of a flight."""
        return cls(
            altitude_m=float(altitude_m),
            max_steps=round(float(max_time_s) * rates.plant_hz),
            control_period_steps=rates.control_period_steps,
        )

    def reached(self, step: int, altitude_m: Any) -> Any:
        """True where the flight ends at `step`: a bool for one altitude, an array of them for an
        array of altitudes (one per vehicle)."""
        at_control_tick = step % self.control_period_steps == 0
        if np.ndim(altitude_m) == 0:
            return at_control_tick and (
                float(altitude_m) <= self.altitude_m or step >= self.max_steps
            )
        ended = (np.asarray(altitude_m) <= self.altitude_m) | (step >= self.max_steps)
        return ended & at_control_tick
