"""Closed-loop modulator (Fig. 7, Eq. 53-55): mean-torque property, MIB, dead zone, bookkeeping."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from acrv_gnc import thrusters
from acrv_gnc.constants import RCS_ISP_S
from acrv_gnc.modulator import ModulatorConfig, ThrusterLayout, ThrusterModulator

E = np.array([800.0, 200.0, 400.0])


def run(commands: np.ndarray, config: ModulatorConfig | None = None) -> dict[str, np.ndarray]:
    mod = ThrusterModulator(config)
    logs: dict[str, list] = {"torque": [], "state": [], "integral": [], "on": []}
    out = None
    for u in commands:
        out = mod.step(u)
        logs["torque"].append(out.torque)
        logs["state"].append(out.axis_state)
        logs["integral"].append(out.integral)
        logs["on"].append(out.thruster_on)
    result = {k: np.asarray(v) for k, v in logs.items()}
    assert out is not None
    result["final"] = out  # type: ignore[assignment]
    return result


def mean_torque_error_bound(
    cfg: ModulatorConfig,
    window_s: float,
    max_abs_command_n_m: np.ndarray,
    limit_cycle: bool = False,
) -> np.ndarray:
    """|mean(u) - mean(y)| over a window of T seconds, per axis, from the modulator's bookkeeping:
    the integral I = sum (u - y) dt of the window is I_end - I_start, and the trigger keeps I
    inside the hysteresis band, +-(c + Delta), overshooting it by at most (E + |u|max) x the longest
    a state is held (one tick, or the minimum on/off time). Inside the limit cycle of a
    one-signed command I stays within the loop itself, [c - Delta, c + Delta] (width 2 Delta). So
    the error is at most 2 (c + Delta + overshoot) / T, or 2 (Delta + overshoot) / T."""
    c = np.asarray(cfg.hysteresis_shift_n_m_s, float)
    delta = np.asarray(cfg.hysteresis_half_width_n_m_s, float)
    hold = max(cfg.dt, cfg.min_on_time_s, cfg.min_off_time_s)
    overshoot = (E + np.abs(max_abs_command_n_m)) * hold
    return 2.0 * (delta + overshoot if limit_cycle else c + delta + overshoot) / window_s


def pulse_lengths(state: np.ndarray) -> tuple[list[int], list[int]]:
    """Lengths (ticks) of the completed on-runs and off-runs of a 1-D state sequence.

    The first and last runs are dropped (they are cut by the window, not by the trigger)."""
    on_runs, off_runs = [], []
    change = np.flatnonzero(np.diff(state) != 0) + 1
    bounds = np.concatenate([[0], change, [state.size]])
    for a, b in itertools.pairwise(bounds[1:-1]):
        (on_runs if state[a] != 0 else off_runs).append(b - a)
    return on_runs, off_runs


@pytest.mark.parametrize("fraction", [0.05, 0.3, 0.7, -0.5])
def test_constant_command_mean_torque(fraction: float) -> None:
    cfg = ModulatorConfig()
    dt = cfg.dt
    u = fraction * E
    n = round(120.0 / dt)
    log = run(np.tile(u, (n, 1)), cfg)
    # Exact bookkeeping: sum(u - y) dt over whole ticks = I_end - I_start.
    i_next = log["integral"][-1] + (u - log["torque"][-1]) * dt
    np.testing.assert_allclose(((u - log["torque"]) * dt).sum(axis=0), i_next, atol=1e-7)
    # After the first pulse the integrator is inside the limit cycle: window from t = 20 s.
    k0 = round(20.0 / dt)
    window = (n - k0) * dt
    err = np.abs(log["torque"][k0:].mean(axis=0) - u)
    bound = mean_torque_error_bound(cfg, window, np.abs(u), limit_cycle=True)
    assert np.all(err <= bound), (err, bound)
    # And over the whole run with the general (dead-zone) bound.
    err_all = np.abs(log["torque"].mean(axis=0) - u)
    assert np.all(err_all <= mean_torque_error_bound(cfg, n * dt, np.abs(u)))
    assert np.all(np.abs(log["torque"]) <= E + 1e-9)


def test_limit_cycle_matches_analysis() -> None:
    # u = 0.3 E: on for 2Δ/(E - u), off for 2Δ/u (x axis: 0.714 s on, 1.667 s off), paper Δ.
    cfg = ModulatorConfig(hysteresis_half_width_n_m_s=(200.0, 50.0, 100.0), anti_windup=False)
    u = 0.3 * E
    log = run(np.tile(u, (round(60.0 / cfg.dt), 1)), cfg)
    on_runs, off_runs = pulse_lengths(log["state"][:, 0])
    delta = 200.0
    assert np.median(on_runs) * cfg.dt == pytest.approx(2 * delta / (E[0] - u[0]), abs=2 * cfg.dt)
    assert np.median(off_runs) * cfg.dt == pytest.approx(2 * delta / u[0], abs=2 * cfg.dt)


def test_slowly_varying_command_mean_torque() -> None:
    cfg = ModulatorConfig()
    dt = cfg.dt
    t = np.arange(round(400.0 / dt)) * dt
    u = 0.6 * E * np.sin(2 * np.pi * t / 200.0)[:, None]
    log = run(u, cfg)
    window = round(20.0 / dt)
    bound = mean_torque_error_bound(cfg, window * dt, 0.6 * E)
    worst = np.zeros(3)
    for k in range(0, t.size - window + 1, window // 4):
        err = np.abs(log["torque"][k : k + window].mean(axis=0) - u[k : k + window].mean(axis=0))
        worst = np.maximum(worst, err)
    assert np.all(worst <= bound), (worst, bound)


def test_no_pulse_shorter_than_minimum_on_time() -> None:
    cfg = ModulatorConfig(min_on_time_s=0.05, min_off_time_s=0.03)
    rng = np.random.default_rng(7)
    # A violent command (random steps up to 50 E every tick, i.e. up to 2.5 (c + Δ) of integral
    # per tick) tries to chatter the trigger.
    u = rng.uniform(-50.0, 50.0, size=(5000, 3)) * E
    log = run(u, cfg)
    for axis in range(3):
        on_runs, off_runs = pulse_lengths(log["state"][:, axis])
        assert on_runs and min(on_runs) >= cfg.min_on_ticks
        if off_runs:
            assert min(off_runs) >= cfg.min_off_ticks


def test_default_min_times_and_never_shorter_than_two_ticks() -> None:
    cfg = ModulatorConfig()
    assert cfg.min_on_ticks == 2 and cfg.min_off_ticks == 2
    rng = np.random.default_rng(8)
    log = run(rng.uniform(-1, 1, size=(3000, 3)) * E * 50.0, cfg)
    for axis in range(3):
        on_runs, off_runs = pulse_lengths(log["state"][:, axis])
        assert on_runs and min(on_runs) >= 2
        assert min(off_runs) >= 2


def test_zero_command_no_firings_after_settling() -> None:
    cfg = ModulatorConfig()
    mod = ThrusterModulator(cfg)
    for _ in range(300):  # wind the integrator up, then command zero
        mod.step(0.9 * E)
    settle = [mod.step(np.zeros(3)) for _ in range(round(5.0 / cfg.dt))]
    counts = settle[-1].firing_count.copy()
    later = [mod.step(np.zeros(3)) for _ in range(round(60.0 / cfg.dt))]
    np.testing.assert_array_equal(later[-1].firing_count, counts)
    assert all(np.all(o.axis_state == 0) for o in later)
    assert np.all(later[-1].propellant_used_kg == settle[-1].propellant_used_kg)
    fresh = run(np.zeros((1000, 3)), cfg)
    np.testing.assert_array_equal(fresh["final"].firing_count, 0)


def test_thrusters_counts_and_propellant() -> None:
    cfg = ModulatorConfig()
    u = np.array([300.0, -80.0, 150.0])
    n = round(50.0 / cfg.dt)
    log = run(np.tile(u, (n, 1)), cfg)
    final = log["final"]
    np.testing.assert_array_equal(log["on"], thrusters.thrusters_for_axis_states(log["state"]))
    np.testing.assert_allclose(log["torque"], log["state"] * E, atol=1e-9)
    transitions = ((log["state"][1:] != 0) & (log["state"][:-1] == 0)).sum(axis=0)
    transitions = transitions + (log["state"][0] != 0)
    np.testing.assert_array_equal(final.firing_count, transitions)
    on_time = log["on"].sum(axis=0) * cfg.dt
    np.testing.assert_allclose(final.thruster_on_time_s, on_time, rtol=1e-12)
    expected_kg = (on_time * thrusters.THRUSTER_THRUST_N / (RCS_ISP_S * 9.80665)).sum()
    assert final.propellant_used_kg == pytest.approx(expected_kg, rel=1e-12)
    thruster_fires = ((log["on"][1:]) & ~log["on"][:-1]).sum(axis=0) + log["on"][0]
    np.testing.assert_array_equal(final.thruster_firing_count, thruster_fires)
    assert final.firing_count.dtype == np.uint32 and final.axis_state.dtype == np.int8


def test_integral_limit_bounds_windup() -> None:
    cfg = ModulatorConfig(integral_limit_n_m_s=(1000.0, 300.0, 600.0))
    log = run(np.tile(2.0 * E, (2000, 1)), cfg)
    assert np.all(np.abs(log["integral"]) <= np.array([1000.0, 300.0, 600.0]) + 1e-9)


def test_layout_mismatch_is_refused() -> None:
    with pytest.raises(ValueError, match="does not match the thruster layout"):
        ThrusterModulator(ModulatorConfig(torque_amplitude_n_m=(900.0, 200.0, 400.0)))


def test_custom_layout() -> None:
    # Six ideal thrusters, one per axis and sign.
    def mapping(state: np.ndarray) -> np.ndarray:
        s = np.asarray(state)
        return np.concatenate([s == 1, s == -1], axis=-1)

    torque = np.vstack([np.diag(E), -np.diag(E)])
    layout = ThrusterLayout(mapping, np.full(6, 10.0), 200.0, torque)
    mod = ThrusterModulator(layout=layout)
    out = None
    for _ in range(500):
        out = mod.step(0.5 * E)
    assert out is not None and out.thruster_on.shape == (6,)


def test_bad_config() -> None:
    with pytest.raises(ValueError, match="hysteresis_half_width_n_m_s must be <"):
        ModulatorConfig(hysteresis_half_width_n_m_s=(400.0, 50.0, 100.0))
    with pytest.raises(ValueError, match="min_on_time_s"):
        ModulatorConfig(min_on_time_s=-1.0)
    with pytest.raises(ValueError, match="torque_amplitude_n_m"):
        ModulatorConfig(torque_amplitude_n_m=(1.0, 2.0))


def test_batch_equals_single() -> None:
    rng = np.random.default_rng(11)
    u = rng.uniform(-0.8, 0.8, size=(1500, 3)) * E
    single = ThrusterModulator()
    batch = ThrusterModulator()
    for k in range(u.shape[0]):
        a = single.step(u[k])
        b = batch.step(np.broadcast_to(u[k], (1000, 3)))
        if k % 100 == 0 or k == u.shape[0] - 1:
            for name in ("axis_state", "torque", "thruster_on", "firing_count", "integral"):
                np.testing.assert_array_equal(
                    getattr(b, name), np.broadcast_to(getattr(a, name), getattr(b, name).shape)
                )
            np.testing.assert_allclose(
                b.propellant_used_kg, a.propellant_used_kg, rtol=0, atol=1e-12
            )
