"""Theorem 2 controller against the paper's closed-loop claims (Eq. 48-52, Figs. 2-3).

The plant is a rigid body integrated with RK4 in this file (J w' + w x J w = u,
q' = 1/2 Omega(q) w),
with a 2 % inertia error on the true J as in the paper. The paper's printed q0, q_hat0 (Eq. 51) are
not exactly unit norm (|q_hat0| = 1.00002, |q0| = 0.99999): they are normalised here.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
import pytest

from acrv_gnc import quaternion as qt
from acrv_gnc.attitude_control import (
    AttitudeControlConfig,
    SlidingManifoldController,
    check_theorem2_conditions,
    nominal_inertia_matrix,
)

Q_HAT0 = qt.normalize(np.array([0.7272, 0.1207, -0.6426, -0.2091]))  # Eq. 51
Q0 = qt.normalize(np.array([0.7268, 0.14, -0.6274, -0.2419]))
W_HAT0 = np.array([0.0008, 0.001, -0.002])  # Eq. 52
W0 = np.zeros(3)
J0 = nominal_inertia_matrix()
# "s near 0": 5 % of the largest term the surface is built from, |H2 (w_hat0 - w0)| = 0.1.
S_NEAR_ZERO = 0.05 * np.abs(np.diag([100.0, 50.0, 50.0]) @ (W_HAT0 - W0)).max()
# 2 % inertia error (paper), with mixed signs and a small product of inertia.
J_TRUE = J0 @ np.diag([1.02, 0.98, 1.02]) + 0.02 * 8889.0 * (np.ones((3, 3)) - np.eye(3)) / 4.0

#: RCS torque per axis (paper Eq. 53-55), N m
RCS_AUTHORITY_N_M = np.array([800.0, 200.0, 400.0])
#: The paper's law, Eq. 38 (no reference feedforward).
PAPER = AttitudeControlConfig(reference_feedforward=False)


def reference(t: float | np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Reference spinning at constant body rate w_hat0: exact q_hat(t) = q_hat0 ⊗ exp(w_hat0 t)."""
    t_arr = np.asarray(t, dtype=np.float64)
    q_hat = qt.quaternion_multiply(
        Q_HAT0, qt.quaternion_from_rotation_vector(W_HAT0 * t_arr[..., None])
    )
    return q_hat, np.broadcast_to(W_HAT0, (*q_hat.shape[:-1], 3))


def rigid_body_derivative(state: np.ndarray, torque: np.ndarray, J: np.ndarray) -> np.ndarray:
    q, w = state[..., :4], state[..., 4:]
    w_dot = (torque - qt.cross(w, w @ J.T)) @ np.linalg.inv(J).T
    return np.concatenate([qt.quaternion_derivative(q, w), w_dot], axis=-1)


def rk4(
    state: np.ndarray, dt: float, f: Callable[[np.ndarray, float], np.ndarray], t: float
) -> np.ndarray:
    k1 = f(state, t)
    k2 = f(state + 0.5 * dt * k1, t + 0.5 * dt)
    k3 = f(state + 0.5 * dt * k2, t + 0.5 * dt)
    k4 = f(state + dt * k3, t + dt)
    out = state + dt / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
    out[..., :4] = qt.normalize(out[..., :4])
    return out


def simulate(
    duration_s: float,
    plant_rate_hz: float,
    controller_rate_hz: float | None,
    config: AttitudeControlConfig | None = None,
) -> dict[str, np.ndarray]:
    """Closed loop. controller_rate_hz None = continuous feedback (control evaluated in every RK4
    stage); otherwise the controller runs at that rate and its torque is held (ZOH)."""
    ctrl = SlidingManifoldController(config or PAPER)
    dt = 1.0 / plant_rate_hz
    n = round(duration_s * plant_rate_hz)
    state = np.concatenate([Q0, W0])
    log: dict[str, list] = {"t": [], "err_q": [], "err_w": [], "u": [], "s": [], "u_star": []}

    def control(x: np.ndarray, t: float):
        q_hat, w_hat = reference(t)
        return ctrl.step(t, x[:4], x[4:], q_hat, w_hat)

    held = control(state, 0.0)
    ratio = None if controller_rate_hz is None else round(plant_rate_hz / controller_rate_hz)
    for k in range(n):
        t = k * dt
        if ratio is None:
            out = control(state, t)

            def f(x: np.ndarray, tau: float) -> np.ndarray:
                return rigid_body_derivative(x, control(x, tau).torque, J_TRUE)
        else:
            if k % ratio == 0:
                held = control(state, t)
            out = held

            def f(x: np.ndarray, tau: float, u_zoh: np.ndarray = held.torque) -> np.ndarray:
                return rigid_body_derivative(x, u_zoh, J_TRUE)

        q_hat, w_hat = reference(t)
        log["t"].append(t)
        log["err_q"].append(np.linalg.norm(qt.same_hemisphere(q_hat, state[:4]) - state[:4]))
        log["err_w"].append(np.linalg.norm(w_hat - state[4:]))
        log["u"].append(out.torque)
        log["s"].append(out.sliding_surface)
        log["u_star"].append(out.equivalent_torque)
        state = rk4(state, dt, f, t)
    return {k: np.asarray(v) for k, v in log.items()}


def error_at(log: dict[str, np.ndarray], t: float) -> float:
    return float(log["err_q"][np.argmin(np.abs(log["t"] - t))])


@pytest.fixture(scope="module")
def continuous_run() -> dict[str, np.ndarray]:
    return simulate(100.0, plant_rate_hz=50.0, controller_rate_hz=None)


@pytest.fixture(scope="module")
def zoh_run() -> dict[str, np.ndarray]:
    return simulate(100.0, plant_rate_hz=100.0, controller_rate_hz=50.0)


def test_initial_mismatch_is_about_4e_2() -> None:
    assert np.linalg.norm(Q_HAT0 - Q0) == pytest.approx(0.041, abs=0.002)


def test_continuous_control_recovers_mismatch(continuous_run: dict[str, np.ndarray]) -> None:
    log = continuous_run
    assert log["err_q"][0] == pytest.approx(0.041, abs=0.002)
    assert error_at(log, 50.0) < 2e-3
    assert error_at(log, 100.0) < 2e-4
    # Theorem 1: s stays near 0 and u is continuous (no jumps between 10 ms samples).
    assert np.abs(log["s"]).max() < S_NEAR_ZERO
    assert np.abs(np.diff(log["u"], axis=0)).max() < 0.5  # N m per 20 ms step
    # no peaking: the continuous command stays within what the thrusters can give on each
    # axis (E_x, E_y, E_z = 800, 200, 400 N m, Eq. 53-55), so the modulator can follow it
    assert np.all(np.abs(log["u"]).max(axis=0) <= RCS_AUTHORITY_N_M)
    # Control close to the equivalent control after the initial layer.
    late = log["t"] > 5.0
    np.testing.assert_allclose(
        log["u"][late], log["u_star"][late], atol=0.05 * np.abs(log["u"]).max()
    )


def test_zoh_50hz_control_recovers_mismatch(zoh_run: dict[str, np.ndarray]) -> None:
    log = zoh_run
    assert error_at(log, 50.0) < 2e-3
    assert error_at(log, 100.0) < 2e-4
    assert np.abs(log["s"]).max() < S_NEAR_ZERO


def test_sliding_surface_is_zero_at_start() -> None:
    ctrl = SlidingManifoldController(PAPER)
    out = ctrl.step(12.0, Q0, W0, Q_HAT0, W_HAT0)
    np.testing.assert_array_equal(out.sliding_surface, 0.0)
    np.testing.assert_array_equal(out.torque, 0.0)
    assert out.elapsed_s == 0.0
    again = ctrl.step(12.0, Q0, W0, Q_HAT0, W_HAT0)
    np.testing.assert_array_equal(again.sliding_surface, 0.0)


def test_measured_sign_is_aligned_with_reference() -> None:
    ctrl_a = SlidingManifoldController(PAPER)
    ctrl_b = SlidingManifoldController(PAPER)
    a = ctrl_a.step(0.0, Q0, W0, Q_HAT0, W_HAT0)
    b = ctrl_b.step(0.0, -Q0, W0, Q_HAT0, W_HAT0)
    np.testing.assert_array_equal(a.quaternion_error, b.quaternion_error)
    q1, _ = reference(3.0)
    a = ctrl_a.step(3.0, Q0, W0, q1, W_HAT0)
    b = ctrl_b.step(3.0, -Q0, W0, q1, W_HAT0)
    np.testing.assert_allclose(a.torque, b.torque, atol=1e-12)


def test_eq38_by_hand() -> None:
    cfg = PAPER
    ctrl = SlidingManifoldController(cfg)
    ctrl.step(0.0, Q0, W0, Q_HAT0, W_HAT0)
    q = qt.normalize(np.array([0.72, 0.13, -0.64, -0.22]))
    w = np.array([1e-4, 2e-4, -3e-4])
    q_hat, w_hat = reference(7.0)
    out = ctrl.step(7.0, q, w, q_hat, w_hat)
    f = np.exp(-0.1 * 7.0) * np.concatenate([Q_HAT0 - Q0, W_HAT0 - W0])
    e = np.concatenate([q_hat - q, w_hat - w]) - f
    H = np.hstack([10.0 * qt.Omega(q).T, np.diag([100.0, 50.0, 50.0])])
    np.testing.assert_allclose(out.torque, H @ e / 0.001, rtol=1e-12, atol=1e-9)


def test_saturation() -> None:
    ctrl = SlidingManifoldController(
        AttitudeControlConfig(torque_limit_n_m=(1.0, 1.0, 1.0), reference_feedforward=False)
    )
    ctrl.step(0.0, Q0, W0, Q_HAT0, W_HAT0)
    out = ctrl.step(1.0, Q0, W0 + 0.01, Q_HAT0, W_HAT0)
    assert np.all(np.abs(out.torque) <= 1.0)
    assert np.all(out.saturated == (np.abs(out.torque_unsaturated) > 1.0))


def test_theorem2_check_reports_equality_for_paper_gains() -> None:
    report = check_theorem2_conditions(AttitudeControlConfig())
    assert report.condition_35 and report.margin_35 == pytest.approx(50.0 / 12015.0)
    assert report.condition_ratio_spd
    np.testing.assert_allclose(np.sort(report.ratio_eigenvalues), [0.1, 0.2, 0.2])
    assert report.margin_36 == pytest.approx(0.0, abs=1e-12)
    assert report.equality_36 and not report.condition_36_strict
    assert not report.strict and report.holds_up_to_equality
    assert "EQUALITY" in report.messages[2]
    strict = check_theorem2_conditions(
        AttitudeControlConfig(c_quaternion=-0.2, c_angular_velocity=-0.2)
    )
    assert strict.strict and strict.margin_36 == pytest.approx(0.1)
    # The controller still runs with the paper's gains and exposes the report.
    assert SlidingManifoldController(PAPER).theorem2.equality_36


def test_batch_equals_single() -> None:
    single = SlidingManifoldController(PAPER)
    batch = SlidingManifoldController(PAPER)
    n = 1000
    for t in (0.0, 0.02, 1.0, 30.0):
        q_hat, w_hat = reference(t)
        q = qt.normalize(Q0 + 1e-3 * t * np.array([1.0, -1.0, 0.5, 0.2]))
        w = W0 + 1e-4 * t
        a = single.step(t, q, w, q_hat, w_hat)
        b = batch.step(
            np.full(n, t),
            np.tile(q, (n, 1)),
            np.tile(w, (n, 1)),
            np.tile(q_hat, (n, 1)),
            np.tile(w_hat, (n, 1)),
        )
        for name in ("torque", "sliding_surface", "equivalent_torque", "quaternion_error"):
            np.testing.assert_allclose(
                getattr(b, name),
                np.broadcast_to(getattr(a, name), getattr(b, name).shape),
                rtol=0,
                atol=1e-12,
            )


def test_partial_reset_relatches_only_masked_vehicles() -> None:
    ctrl = SlidingManifoldController(PAPER)
    q_hat, w_hat = reference(0.0)
    ctrl.step(
        0.0, np.tile(Q0, (2, 1)), np.zeros((2, 3)), np.tile(q_hat, (2, 1)), np.tile(w_hat, (2, 1))
    )
    ctrl.reset(mask=np.array([False, True]))
    q_hat, w_hat = reference(5.0)
    out = ctrl.step(
        5.0, np.tile(Q0, (2, 1)), np.zeros((2, 3)), np.tile(q_hat, (2, 1)), np.tile(w_hat, (2, 1))
    )
    assert out.elapsed_s[0] == 5.0 and out.elapsed_s[1] == 0.0
    np.testing.assert_array_equal(out.sliding_surface[1], 0.0)


def test_bad_config_messages() -> None:
    with pytest.raises(ValueError, match="epsilon"):
        AttitudeControlConfig(epsilon=0.0)
    with pytest.raises(ValueError, match="c_quaternion"):
        AttitudeControlConfig(c_quaternion=0.1)
    with pytest.raises(ValueError, match="h2"):
        AttitudeControlConfig(h2=(1.0, 2.0))
