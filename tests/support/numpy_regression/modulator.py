"""Closed-loop thruster modulator of paper Fig. 7 (Eq. 53-55), batch over a leading vehicle axis.

Per body axis i the modulator integrates the error between the commanded torque u_i and its own
output torque y_i, I_i = ∫ (u_i - y_i) dt, and feeds I_i to a three-level Schmitt trigger with
outputs -E_i, 0, +E_i. The loop keeps ∫(u - y) bounded, so the mean of the pulsed torque follows
the command (pulse-ratio modulator property).

Trigger thresholds. The paper gives a hysteresis *shift* c (centre of each hysteresis loop) and a
hysteresis *amplitude* 2Δ (loop width). Each of the two loops therefore spans [c - Δ, c + Δ]:
    off -> +E  when I >= c + Δ          +E -> off  when I <= c - Δ   (mirror for -E)
and |I| < c - Δ is the dead zone. With the paper's numbers c_i/E_i = 0.5 s and Δ_i/E_i = 0.25 s
on all three axes (Eq. 53-55; Eq. 54-55 print c_x, Δ_x where c_y, Δ_y and c_z, Δ_z are meant).
For a constant command 0 < u < E the limit cycle is on for 2Δ/(E - u), off for 2Δ/u, mean
E * on/(on + off) = u exactly; the shortest natural pulse is 2Δ/E = 0.5 s, so the hysteresis is
what "takes into account the MIB" in the paper.

Minimum on/off time. Enforced as whole modulator ticks: a state is held for at least
ceil(t_min * rate) ticks. Default 20 ms on / 20 ms off (2 ticks at 100 Hz): the order of the minimum
electrical pulse of a catalytic hydrazine thruster (10-50 ms), far below the 0.5 s natural pulse,
so it binds only in transients (command jumps, integrator wind-up), never in the limit cycle.

Timing. ``step(u_k)`` decides the state y_k from I_k = ∫_0^{t_k}(u - y) (the torque is then held
over [t_k, t_k + dt]) and advances I_{k+1} = I_k + (u_k - y_k) dt. Hence over any window of whole
ticks mean(u) - mean(y) = ΔI / T exactly, and |mean(u) - mean(y)| <= (I_max - I_min)/T with
    I in [-(c + Δ) - δ, c + Δ + δ],  δ = (E + |u|max) * max(dt, t_min_on, t_min_off)
(the δ is the overshoot past a threshold before the switch can happen): the mean-torque error over T
is at most 2 (c + Δ + δ)/T, and 2 (Δ + δ)/T inside the limit cycle of a one-signed command.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

FloatArray = NDArray[np.float64]

__all__ = [
    "ModulatorConfig",
    "ModulatorOutput",
    "ThrusterLayout",
    "ThrusterModulator",
    "default_thruster_layout",
]


# Configuration and output records were not rewritten for speed: shared with the
# product; only the algorithm below is the old numpy code.
from acrv_gnc.modulator import (  # noqa: E402
    ModulatorConfig,
    ModulatorOutput,
    ThrusterLayout,
    default_thruster_layout,
)


class ThrusterModulator:
    """Fig. 7 modulator: integrator + three-level Schmitt trigger + min on/off time, per axis."""

    def __init__(
        self, config: ModulatorConfig | None = None, layout: ThrusterLayout | None = None
    ) -> None:
        self.config = config if config is not None else ModulatorConfig()
        self.layout = layout if layout is not None else default_thruster_layout()
        c = self.config
        self._E = np.asarray(c.torque_amplitude_n_m, dtype=np.float64)
        shift = np.asarray(c.hysteresis_shift_n_m_s, dtype=np.float64)
        half = np.asarray(c.hysteresis_half_width_n_m_s, dtype=np.float64)
        self._on_level = shift + half
        self._off_level = shift - half
        self._limit = (
            None
            if c.integral_limit_n_m_s is None
            else np.asarray(c.integral_limit_n_m_s, dtype=np.float64)
        )
        self._torque_table = np.asarray(self.layout.torque_body_n_m, dtype=np.float64)
        self._mass_flow = self.layout.mass_flow_kg_s
        self._check_layout()
        self._state: dict[str, np.ndarray] | None = None

    def _check_layout(self) -> None:
        n = self.layout.thruster_count
        if self._torque_table.shape != (n, 3):
            raise ValueError(
                f"ThrusterLayout.torque_body_n_m must have shape ({n}, 3), "
                f"got {self._torque_table.shape}"
            )
        unit_states = np.vstack([np.eye(3, dtype=np.int8), -np.eye(3, dtype=np.int8)])
        produced = (
            self.layout.thrusters_for_axis_states(unit_states).astype(float) @ self._torque_table
        )
        expected = unit_states * self._E
        if not np.allclose(produced, expected, rtol=1e-9, atol=1e-9 * self._E.max()):
            raise ValueError(
                "ModulatorConfig.torque_amplitude_n_m does not match the thruster layout: the "
                f"layout gives per-axis torques {produced[:3].diagonal()} (+) and "
                f"{-produced[3:].diagonal()} (-) N m, config E = {self._E}; the trigger amplitude "
                "must equal the torque the thrusters really apply"
            )

    def reset(self) -> None:
        """Zero the integrators, states, timers and cumulative counters (all vehicles)."""
        self._state = None

    def _initial_state(self, batch: tuple[int, ...]) -> dict[str, np.ndarray]:
        n = self.layout.thruster_count
        return {
            "integral": np.zeros((*batch, 3)),
            "axis_state": np.zeros((*batch, 3), dtype=np.int8),
            "ticks_in_state": np.full(
                (*batch, 3), max(self.config.min_off_ticks, 1), dtype=np.int64
            ),
            "firing_count": np.zeros((*batch, 3), dtype=np.uint32),
            "thruster_on": np.zeros((*batch, n), dtype=bool),
            "thruster_firing_count": np.zeros((*batch, n), dtype=np.uint32),
            "thruster_on_time_s": np.zeros((*batch, n)),
            "propellant_used_kg": np.zeros(batch),
        }

    def step(self, torque_command: ArrayLike) -> ModulatorOutput:
        """One tick with the commanded torque u (N m, body axes, (..., 3)) held over the tick."""
        cfg = self.config
        u = np.asarray(torque_command, dtype=np.float64)
        if u.shape[-1:] != (3,):
            raise ValueError(f"torque_command must have shape (..., 3), got {u.shape}")
        if self._state is None:
            self._state = self._initial_state(u.shape[:-1])
        st = self._state
        if st["integral"].shape != u.shape:
            raise ValueError(
                f"batch shape changed from {st['integral'].shape[:-1]} to {u.shape[:-1]}; call reset()"
            )
        integral = st["integral"]
        prev = st["axis_state"]
        ticks = st["ticks_in_state"]

        # Three-level Schmitt trigger with hysteresis (desired level before timing constraints);
        # from +E or -E the only transition is to off, so +E -> -E always passes through 0.
        on_level, off_level = self._on_level, self._off_level
        from_off = np.where(integral >= on_level, 1, np.where(integral <= -on_level, -1, 0))
        from_pos = np.where(integral > off_level, 1, 0)
        from_neg = np.where(integral < -off_level, -1, 0)
        desired = np.where(prev > 0, from_pos, np.where(prev < 0, from_neg, from_off))
        # Minimum impulse bit: hold an on state min_on ticks and an off state min_off ticks.
        blocked_off = (prev != 0) & (desired == 0) & (ticks < cfg.min_on_ticks)
        blocked_on = (prev == 0) & (desired != 0) & (ticks < cfg.min_off_ticks)
        new = np.where(blocked_off | blocked_on, prev, desired).astype(np.int8)

        changed = new != prev
        ticks = np.where(changed, 1, ticks + 1)
        fired = (prev == 0) & (new != 0)
        firing_count = st["firing_count"] + fired.astype(np.uint32)

        thruster_on = np.asarray(self.layout.thrusters_for_axis_states(new), dtype=bool)
        thruster_fired = thruster_on & ~st["thruster_on"]
        thruster_firing_count = st["thruster_firing_count"] + thruster_fired.astype(np.uint32)
        on_f = thruster_on.astype(np.float64)
        thruster_on_time = st["thruster_on_time_s"] + on_f * cfg.dt
        propellant = st["propellant_used_kg"] + (on_f @ self._mass_flow) * cfg.dt
        torque = on_f @ self._torque_table

        next_integral = integral + (u - torque) * cfg.dt
        if self._limit is not None:
            next_integral = np.clip(next_integral, -self._limit, self._limit)

        self._state = {
            "integral": next_integral,
            "axis_state": new,
            "ticks_in_state": ticks,
            "firing_count": firing_count,
            "thruster_on": thruster_on,
            "thruster_firing_count": thruster_firing_count,
            "thruster_on_time_s": thruster_on_time,
            "propellant_used_kg": propellant,
        }
        return ModulatorOutput(
            axis_state=new,
            torque=torque,
            thruster_on=thruster_on,
            firing_count=firing_count,
            thruster_firing_count=thruster_firing_count,
            thruster_on_time_s=thruster_on_time,
            propellant_used_kg=propellant,
            integral=integral,
        )
