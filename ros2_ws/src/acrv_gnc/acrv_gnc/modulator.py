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

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from numba import njit
from numpy.typing import ArrayLike, NDArray

from acrv_gnc import thrusters
from acrv_gnc.constants import RCS_ISP_S, STANDARD_GRAVITY_M_S2

FloatArray = NDArray[np.float64]

__all__ = [
    "ModulatorConfig",
    "ModulatorOutput",
    "ThrusterLayout",
    "ThrusterModulator",
    "default_thruster_layout",
]


@dataclass(frozen=True)
class ThrusterLayout:
    """RCS layout the modulator drives.

    thrusters_for_axis_states: maps axis states (..., 3) in {-1, 0, 1} to an on-mask (..., n),
        row by row (the modulator tabulates it once for the 27 possible rows).
    thrust_n: (n,) thrust of each thruster when on (N).
    isp_s: (n,) or scalar specific impulse (s).
    torque_body_n_m: (n, 3) torque of each thruster when on, body axes (N m).
    """

    thrusters_for_axis_states: Callable[[NDArray[np.int8]], NDArray[np.bool_]]
    thrust_n: FloatArray
    isp_s: FloatArray | float
    torque_body_n_m: FloatArray

    @property
    def thruster_count(self) -> int:
        return int(np.asarray(self.thrust_n).shape[0])

    @property
    def mass_flow_kg_s(self) -> FloatArray:
        """m_dot = F / (Isp g0) of each thruster (kg/s)."""
        return np.asarray(self.thrust_n, float) / (
            np.asarray(self.isp_s, float) * STANDARD_GRAVITY_M_S2
        )


def default_thruster_layout() -> ThrusterLayout:
    """The vehicle's nominal 12-thruster couple layout (acrv_gnc.thrusters)."""
    return ThrusterLayout(
        thrusters_for_axis_states=thrusters.thrusters_for_axis_states,
        thrust_n=np.asarray(thrusters.THRUSTER_THRUST_N, dtype=np.float64),
        isp_s=float(RCS_ISP_S),
        torque_body_n_m=np.asarray(thrusters.THRUSTER_TORQUE_BODY_N_M, dtype=np.float64),
    )


def _positive3(value: object, key: str, allow_zero: bool = False) -> FloatArray:
    arr = np.asarray(value, dtype=np.float64)
    ok = (
        arr.shape == (3,)
        and np.all(np.isfinite(arr))
        and np.all(arr >= 0.0 if allow_zero else arr > 0.0)
    )
    if not ok:
        bound = ">= 0" if allow_zero else "> 0"
        raise ValueError(f"ModulatorConfig.{key} = {value!r}: expected 3 finite values {bound}")
    return arr


@dataclass(frozen=True)
class ModulatorConfig:
    """Modulator parameters at 100 Hz; E and c are the paper's (Eq. 53-55).

    torque_amplitude_n_m: E per axis (N m).
    hysteresis_shift_n_m_s: c per axis (N m s), centre of the hysteresis loop.
    hysteresis_half_width_n_m_s: Δ per axis (N m s), the loop is 2Δ wide; requires Δ < c.
        Default 0.05 s x E (shortest natural pulse 2Δ/E = 0.1 s); the paper's Eq. 53-55 value is
        0.25 s x E = (200, 50, 100), whose 0.5 s pulses ring the capsule's aerodynamic pitch/yaw
        mode into a limit cycle that asks for several times E (docs/gnc.md, "Actuator-aware GNC").
    min_on_time_s, min_off_time_s: minimum impulse bit constraints (s).
    anti_windup: clamp |I| at c + Δ + E max(dt, t_min_on, t_min_off) per axis (just past the
        switch-on level by one hold of overshoot), so a command beyond E saturates the trigger
        without storing an integral that later fires against the error; the paper has none.
    integral_limit_n_m_s: explicit |I| clamp per axis (N m s), overrides the anti_windup level.
    continuous: pass the continuous command through as the torque (no pulses, no thrusters):
        the paper's continuous-torque case (Figs. 2-4), for a plant with the ideal continuous
        actuator (scenario vehicle.rcs.actuator: continuous).
    rate_hz: modulator step rate (Hz).
    """

    torque_amplitude_n_m: tuple[float, float, float] = (800.0, 200.0, 400.0)
    hysteresis_shift_n_m_s: tuple[float, float, float] = (400.0, 100.0, 200.0)
    hysteresis_half_width_n_m_s: tuple[float, float, float] = (40.0, 10.0, 20.0)
    min_on_time_s: float = 0.020
    min_off_time_s: float = 0.020
    anti_windup: bool = True
    integral_limit_n_m_s: tuple[float, float, float] | None = None
    continuous: bool = False
    rate_hz: float = 100.0

    def __post_init__(self) -> None:
        E = _positive3(self.torque_amplitude_n_m, "torque_amplitude_n_m")
        c = _positive3(self.hysteresis_shift_n_m_s, "hysteresis_shift_n_m_s")
        delta = _positive3(self.hysteresis_half_width_n_m_s, "hysteresis_half_width_n_m_s")
        del E
        if np.any(delta >= c):
            raise ValueError(
                "ModulatorConfig.hysteresis_half_width_n_m_s must be < hysteresis_shift_n_m_s per "
                f"axis (switch-off level c - Δ must stay > 0), got Δ = {delta}, c = {c}"
            )
        for key in ("min_on_time_s", "min_off_time_s"):
            value = getattr(self, key)
            if not np.isfinite(value) or value < 0.0:
                raise ValueError(f"ModulatorConfig.{key} = {value!r}: must be finite and >= 0 s")
        if not np.isfinite(self.rate_hz) or self.rate_hz <= 0.0:
            raise ValueError(f"ModulatorConfig.rate_hz = {self.rate_hz!r}: must be > 0 Hz")
        if self.integral_limit_n_m_s is not None:
            limit = _positive3(self.integral_limit_n_m_s, "integral_limit_n_m_s")
            if np.any(limit <= c + delta):
                raise ValueError(
                    "ModulatorConfig.integral_limit_n_m_s must exceed c + Δ per axis (else the "
                    f"trigger can never switch on), got {limit} vs c + Δ = {c + delta}"
                )

    @property
    def dt(self) -> float:
        """Modulator period (s)."""
        return 1.0 / self.rate_hz

    @property
    def integral_bound_n_m_s(self) -> FloatArray | None:
        """The |I| clamp in force per axis (N m s), or None (no anti-windup, the paper)."""
        if self.integral_limit_n_m_s is not None:
            return np.asarray(self.integral_limit_n_m_s, dtype=np.float64)
        if not self.anti_windup:
            return None
        E = np.asarray(self.torque_amplitude_n_m, dtype=np.float64)
        on_level = np.asarray(self.hysteresis_shift_n_m_s, dtype=np.float64) + np.asarray(
            self.hysteresis_half_width_n_m_s, dtype=np.float64
        )
        return on_level + E * max(self.dt, self.min_on_time_s, self.min_off_time_s)

    @property
    def min_on_ticks(self) -> int:
        return int(np.ceil(self.min_on_time_s * self.rate_hz - 1e-9))

    @property
    def min_off_ticks(self) -> int:
        return int(np.ceil(self.min_off_time_s * self.rate_hz - 1e-9))


@dataclass(frozen=True)
class ModulatorOutput:
    """One modulator tick; leading batch shape (...) as the command.

    axis_state: int8 (..., 3) in {-1, 0, +1}.
    torque: pulsed torque applied over this tick, body axes (N m), (..., 3) (from the layout).
    thruster_on: bool (..., n_thrusters).
    firing_count: uint32 (..., 3), cumulative off->on transitions per axis.
    thruster_firing_count: uint32 (..., n_thrusters), cumulative off->on transitions.
    thruster_on_time_s: (..., n_thrusters), cumulative on-time including this tick (s).
    propellant_used_kg: (...), cumulative including this tick.
    integral: I_k (N m s), (..., 3), the trigger input of this tick.
    """

    axis_state: NDArray[np.int8]
    torque: FloatArray
    thruster_on: NDArray[np.bool_]
    firing_count: NDArray[np.uint32]
    thruster_firing_count: NDArray[np.uint32]
    thruster_on_time_s: FloatArray
    propellant_used_kg: FloatArray
    integral: FloatArray


# Packed configuration of _modulator_kernel.
_CFG_ON, _CFG_OFF, _CFG_LIMIT = 0, 3, 6
_CFG_DT, _CFG_MIN_ON, _CFG_MIN_OFF, _CFG_HAS_LIMIT = 9, 10, 11, 12
_CFG_SIZE = 13


@njit(cache=True, error_model="numpy")
def _modulator_kernel(  # type: ignore[no-untyped-def]
    u, f_prev, u32_prev, axis_prev, ticks_prev, on_prev, f_new, u32_new, axis_new, ticks_new,
    on_new, cfg, on_table, thruster_table,
):  # fmt: skip
    """One tick for every vehicle (the numpy formulas of ThrusterModulator.step, per element).

    Float blocks (flat, field-major, M rows each): integral (3), thruster on-time (n),
    propellant (1), torque (3). uint32 blocks: firing count (3), thruster firing count (n).
    axis (M, 3) int8, ticks (M, 3) int64, on (M, n) bool. on_table (27, n): on-mask of each axis
    state row, index 9 (s0 + 1) + 3 (s1 + 1) + (s2 + 1). thruster_table (n, 4): torque, mass flow.
    """
    m, n_thr = axis_prev.shape[0], on_prev.shape[1]
    integral_p = f_prev[0 : 3 * m].reshape(m, 3)
    on_time_p = f_prev[3 * m : (3 + n_thr) * m].reshape(m, n_thr)
    prop_p = f_prev[(3 + n_thr) * m : (4 + n_thr) * m]
    integral_n = f_new[0 : 3 * m].reshape(m, 3)
    on_time_n = f_new[3 * m : (3 + n_thr) * m].reshape(m, n_thr)
    prop_n = f_new[(3 + n_thr) * m : (4 + n_thr) * m]
    torque_n = f_new[(4 + n_thr) * m : (7 + n_thr) * m].reshape(m, 3)
    fc_p = u32_prev[0 : 3 * m].reshape(m, 3)
    tfc_p = u32_prev[3 * m : (3 + n_thr) * m].reshape(m, n_thr)
    fc_n = u32_new[0 : 3 * m].reshape(m, 3)
    tfc_n = u32_new[3 * m : (3 + n_thr) * m].reshape(m, n_thr)
    dt = cfg[_CFG_DT]
    min_on, min_off = cfg[_CFG_MIN_ON], cfg[_CFG_MIN_OFF]
    has_limit = cfg[_CFG_HAS_LIMIT] > 0.5
    for r in range(m):
        row = 0
        for a in range(3):
            level = integral_p[r, a]
            prev = axis_prev[r, a]
            on_level, off_level = cfg[_CFG_ON + a], cfg[_CFG_OFF + a]
            if prev > 0:
                desired = 1 if level > off_level else 0
            elif prev < 0:
                desired = -1 if level < -off_level else 0
            elif level >= on_level:
                desired = 1
            elif level <= -on_level:
                desired = -1
            else:
                desired = 0
            ticks = ticks_prev[r, a]
            blocked = (prev != 0 and desired == 0 and ticks < min_on) or (
                prev == 0 and desired != 0 and ticks < min_off
            )
            new = prev if blocked else desired
            axis_new[r, a] = new
            ticks_new[r, a] = 1 if new != prev else ticks + 1
            fc_n[r, a] = fc_p[r, a] + (1 if (prev == 0 and new != 0) else 0)
            row = 3 * row + (new + 1)
        t0 = t1 = t2 = 0.0
        mdot = 0.0
        for k in range(n_thr):
            on = on_table[row, k]
            on_new[r, k] = on
            tfc_n[r, k] = tfc_p[r, k] + (1 if (on and not on_prev[r, k]) else 0)
            on_f = 1.0 if on else 0.0
            on_time_n[r, k] = on_time_p[r, k] + on_f * dt
            t0 += on_f * thruster_table[k, 0]
            t1 += on_f * thruster_table[k, 1]
            t2 += on_f * thruster_table[k, 2]
            mdot += on_f * thruster_table[k, 3]
        prop_n[r] = prop_p[r] + mdot * dt
        torque_n[r, 0], torque_n[r, 1], torque_n[r, 2] = t0, t1, t2
        for a, ta in ((0, t0), (1, t1), (2, t2)):
            nxt = integral_p[r, a] + (u[r, a] - ta) * dt
            if has_limit:
                lim = cfg[_CFG_LIMIT + a]
                nxt = min(max(nxt, -lim), lim)
            integral_n[r, a] = nxt


class _ModulatorState:
    """Per-vehicle modulator state, packed for the kernel (see _modulator_kernel)."""

    __slots__ = ("axis", "batch", "floats", "m", "on", "ticks", "u32")

    def __init__(self, batch: tuple[int, ...], n_thr: int) -> None:
        self.batch = batch
        self.m = math.prod(batch)
        self.floats = np.empty((7 + n_thr) * self.m)
        self.u32 = np.empty((3 + n_thr) * self.m, dtype=np.uint32)
        self.axis = np.empty((self.m, 3), dtype=np.int8)
        self.ticks = np.empty((self.m, 3), dtype=np.int64)
        self.on = np.empty((self.m, n_thr), dtype=np.bool_)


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
        self._limit = c.integral_bound_n_m_s
        self._torque_table = np.asarray(self.layout.torque_body_n_m, dtype=np.float64)
        self._mass_flow = self.layout.mass_flow_kg_s
        self._check_layout()
        n = self.layout.thruster_count
        levels = np.array(
            [(i // 9 - 1, (i // 3) % 3 - 1, i % 3 - 1) for i in range(27)], dtype=np.int8
        )
        self._on_table = np.ascontiguousarray(
            np.asarray(self.layout.thrusters_for_axis_states(levels), dtype=np.bool_)
        )
        table = np.empty((n, 4))
        table[:, 0:3] = self._torque_table
        table[:, 3] = self._mass_flow
        self._thruster_table = table
        cfg = np.zeros(_CFG_SIZE)
        cfg[_CFG_ON : _CFG_ON + 3] = self._on_level
        cfg[_CFG_OFF : _CFG_OFF + 3] = self._off_level
        cfg[_CFG_DT] = c.dt
        cfg[_CFG_MIN_ON] = c.min_on_ticks
        cfg[_CFG_MIN_OFF] = c.min_off_ticks
        if self._limit is not None:
            cfg[_CFG_HAS_LIMIT] = 1.0
            cfg[_CFG_LIMIT : _CFG_LIMIT + 3] = self._limit
        self._cfg = cfg
        self._state: _ModulatorState | None = None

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

    def _initial_state(self, batch: tuple[int, ...]) -> _ModulatorState:
        st = _ModulatorState(batch, self.layout.thruster_count)
        st.floats[:] = 0.0
        st.u32[:] = 0
        st.axis[:] = 0
        st.ticks[:] = max(self.config.min_off_ticks, 1)
        st.on[:] = False
        return st

    def _pass_through(self, u: FloatArray, state: _ModulatorState) -> ModulatorOutput:
        """The continuous mode: torque = command, every thruster off, counters at zero."""
        batch, n = state.batch, self.layout.thruster_count
        return ModulatorOutput(
            axis_state=np.zeros((*batch, 3), dtype=np.int8),
            torque=u.copy(),
            thruster_on=np.zeros((*batch, n), dtype=np.bool_),
            firing_count=np.zeros((*batch, 3), dtype=np.uint32),
            thruster_firing_count=np.zeros((*batch, n), dtype=np.uint32),
            thruster_on_time_s=np.zeros((*batch, n)),
            propellant_used_kg=np.zeros(batch),
            integral=np.zeros((*batch, 3)),
        )

    def step(self, torque_command: ArrayLike) -> ModulatorOutput:
        """One tick with the commanded torque u (N m, body axes, (..., 3)) held over the tick."""
        u = np.asarray(torque_command, dtype=np.float64)
        if u.shape[-1:] != (3,):
            raise ValueError(f"torque_command must have shape (..., 3), got {u.shape}")
        batch = u.shape[:-1]
        if self._state is None:
            self._state = self._initial_state(batch)
        prev = self._state
        if prev.batch != batch:
            raise ValueError(f"batch shape changed from {prev.batch} to {batch}; call reset()")
        if self.config.continuous:
            return self._pass_through(u, prev)
        n, m = self.layout.thruster_count, prev.m
        st = _ModulatorState(batch, n)
        _modulator_kernel(
            np.ascontiguousarray(u.reshape(m, 3)),
            prev.floats, prev.u32, prev.axis, prev.ticks, prev.on,
            st.floats, st.u32, st.axis, st.ticks, st.on,
            self._cfg, self._on_table, self._thruster_table,
        )  # fmt: skip
        self._state = st
        vec3, vecn = (*batch, 3), (*batch, n)
        return ModulatorOutput(
            axis_state=st.axis.reshape(vec3),
            torque=st.floats[(4 + n) * m : (7 + n) * m].reshape(vec3),
            thruster_on=st.on.reshape(vecn),
            firing_count=st.u32[0 : 3 * m].reshape(vec3),
            thruster_firing_count=st.u32[3 * m : (3 + n) * m].reshape(vecn),
            thruster_on_time_s=st.floats[3 * m : (3 + n) * m].reshape(vecn),
            propellant_used_kg=(
                st.floats[(3 + n) * m : (4 + n) * m].reshape(batch)
                if batch
                else st.floats[(3 + n) * m]
            ),
            integral=prev.floats[0 : 3 * m].reshape(vec3),
        )
