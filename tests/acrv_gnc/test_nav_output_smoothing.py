"""The navigation output's smoothing of the GNSS corrections (acrv_gnc.nav_filter.OutputSmoother,
flight_software.navigation.output_smoothing_time_s, docs/navigation.md).

Independent truth, analytic: the filter is held still (no IMU samples, so its state changes only
by the injected corrections, read from the filter itself), a GNSS fix of known offset is fused,
and the output must be (a) continuous at the injection (the same before and after it, to
rounding), (b) the filter's state plus the negated correction times exp(-t / tau) afterwards
(attitude: the rotation between output and filter about the correction's axis, by its angle
times exp(-t / tau)), (c) the sum of such terms for two corrections (the offset is linear in
position and velocity), (d) the filter's state exactly with tau = 0; and the filter itself
(state, covariance, NIS) must not depend on tau.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from acrv_gnc.ins import InsState
from acrv_gnc.nav_filter import GnssMeasurement, InsGnssNavigator, NavFilterConfig
from acrv_gnc.quaternion import quaternion_conjugate, quaternion_multiply

TAU_S = 1.5
TICK_S = 0.02
N = 2
R0 = np.array([[6.5e6, 1.0e5, -2.0e5], [6.45e6, -3.0e5, 4.0e5]])
V0 = np.array([[100.0, 7000.0, 2500.0], [-50.0, 6900.0, 2600.0]])
Q0 = np.array([[0.0, 0.0, math.sin(0.3), math.cos(0.3)], [math.sin(0.2), 0.0, 0.0, math.cos(0.2)]])
POSITION_OFFSET_M = np.array([[30.0, -20.0, 10.0], [-15.0, 25.0, 40.0]])
VELOCITY_OFFSET_M_S = np.array([[0.05, -0.02, 0.03], [0.01, 0.04, -0.06]])


def _navigator(tau_s: float) -> InsGnssNavigator:
    navigator = InsGnssNavigator(NavFilterConfig(), InsState(R0, V0, Q0), 0.0, tau_s)
    # a position-attitude correlation, so that a position fix corrects the attitude too
    navigator.covariance[:, 0:3, 6:9] = 0.05 * np.eye(3)
    navigator.covariance[:, 6:9, 0:3] = 0.05 * np.eye(3)
    return navigator


def _fix(navigator: InsGnssNavigator, scale: float, turn: int = 0) -> GnssMeasurement:
    """A fix off the filter by scale times the offsets, their axes cycled by turn."""
    s = navigator.ins.state
    return GnssMeasurement(
        epoch_s=navigator.time_s,
        position_eci_m=s.position_eci + scale * np.roll(POSITION_OFFSET_M, turn, axis=1),
        velocity_eci_m_s=s.velocity_eci + scale * np.roll(VELOCITY_OFFSET_M_S, turn, axis=1),
        valid=np.ones(N, dtype=bool),
        position_sigma_m=2.0,
        velocity_sigma_m_s=0.02,
    )


def _tick(navigator: InsGnssNavigator, time_s: float, fix: GnssMeasurement | None = None) -> None:
    navigator.time_s = time_s
    navigator._remember()  # what propagate stores for the fixes' epochs (the state does not move)
    navigator.update(fix)


def _filter(navigator: InsGnssNavigator) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    s = navigator.ins.state
    return s.position_eci.copy(), s.velocity_eci.copy(), s.orientation.copy()


def _angle_axis(q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Rotation angle (rad) and unit axis of unit quaternions (N, 4), sign-free."""
    q = np.where(q[:, 3:4] < 0.0, -q, q)
    sin_half = np.linalg.norm(q[:, :3], axis=1)
    return 2.0 * np.arctan2(sin_half, q[:, 3]), q[:, :3] / sin_half[:, None]


@pytest.fixture(scope="module")
def one_correction() -> dict[str, np.ndarray]:
    navigator = _navigator(TAU_S)
    _tick(navigator, TICK_S)
    before = navigator.output()
    filter_before = _filter(navigator)
    _tick(navigator, 2 * TICK_S, _fix(navigator, 1.0))
    at = navigator.output()
    filter_after = _filter(navigator)
    later: list[tuple[float, tuple[np.ndarray, ...]]] = []
    for k in range(1, 301):
        t = 2 * TICK_S + k * TICK_S
        _tick(navigator, t)
        later.append((t - 2 * TICK_S, tuple(np.copy(x) for x in navigator.output())))
    return {
        "before": before, "at": at, "filter_before": filter_before,
        "filter_after": filter_after, "later": later, "filter_end": _filter(navigator),
    }  # fmt: skip


def test_the_correction_is_injected_into_the_filter(one_correction: dict) -> None:
    r0, v0, q0 = one_correction["filter_before"]
    r1, v1, q1 = one_correction["filter_after"]
    assert np.all(np.linalg.norm(r1 - r0, axis=1) > 10.0)
    assert np.all(np.linalg.norm(v1 - v0, axis=1) > 0.01)
    angle, _ = _angle_axis(quaternion_multiply(q1, quaternion_conjugate(q0)))
    assert np.all(angle > 1e-4)
    # held still: without fixes the filter does not move
    for x, y in zip(one_correction["filter_end"], one_correction["filter_after"], strict=True):
        assert np.array_equal(x, y)


def test_output_is_continuous_at_the_injection(one_correction: dict) -> None:
    before, at = one_correction["before"], one_correction["at"]
    assert np.allclose(at[0], before[0], rtol=0.0, atol=1e-8)  # m, on 6.5e6 m
    assert np.allclose(at[1], before[1], rtol=0.0, atol=1e-11)
    angle, _ = _angle_axis(quaternion_multiply(at[2], quaternion_conjugate(before[2])))
    assert np.all(angle < 1e-12)


def test_output_decays_to_the_filter_as_exp_minus_t_over_tau(one_correction: dict) -> None:
    r0, v0, q0 = one_correction["filter_before"]
    r1, v1, q1 = one_correction["filter_after"]
    injected_angle, injected_axis = _angle_axis(quaternion_multiply(q1, quaternion_conjugate(q0)))
    for elapsed_s, (r, v, q) in one_correction["later"]:
        decay = math.exp(-elapsed_s / TAU_S)
        assert np.allclose(r - r1, -(r1 - r0) * decay, rtol=0.0, atol=1e-8)
        assert np.allclose(v - v1, -(v1 - v0) * decay, rtol=0.0, atol=1e-11)
        # output = exp(-phi e^(-t/tau)) (x) filter: the rotation filter -> output is about -axis
        angle, axis = _angle_axis(quaternion_multiply(q, quaternion_conjugate(q1)))
        assert np.allclose(angle, injected_angle * decay, rtol=1e-6, atol=1e-14)
        if decay > 1e-3:
            assert np.allclose(axis, -injected_axis, atol=1e-6)
    # after 6 s = 4 tau the output is within 2 % of the correction of the filter
    r, v, q = one_correction["later"][-1][1]
    assert np.all(np.linalg.norm(r - r1, axis=1) <= 0.02 * np.linalg.norm(r1 - r0, axis=1))


def test_two_corrections_superpose() -> None:
    navigator = _navigator(TAU_S)
    _tick(navigator, TICK_S)
    r0 = navigator.ins.state.position_eci.copy()
    _tick(navigator, 2 * TICK_S, _fix(navigator, 1.0))
    r1 = navigator.ins.state.position_eci.copy()
    for k in range(3, 53):
        _tick(navigator, k * TICK_S)
    fix = _fix(navigator, -0.1, turn=1)
    navigator.time_s = 53 * TICK_S
    navigator._remember()
    pre = tuple(np.copy(x) for x in navigator.output())  # the output before the injection
    q_filter = navigator.ins.state.orientation.copy()
    navigator.update(fix)
    post = navigator.output()
    r2 = navigator.ins.state.position_eci.copy()
    # both offsets are rotations: continuity needs them composed (not added as vectors)
    angle, _ = _angle_axis(
        quaternion_multiply(navigator.ins.state.orientation, quaternion_conjugate(q_filter))
    )
    offset, _ = _angle_axis(quaternion_multiply(pre[2], quaternion_conjugate(q_filter)))
    assert np.all(angle > 1e-6) and np.all(offset > 1e-5)
    angle, _ = _angle_axis(quaternion_multiply(post[2], quaternion_conjugate(pre[2])))
    assert np.all(angle < 1e-13), angle
    assert np.allclose(post[0], pre[0], rtol=0.0, atol=1e-8)
    assert np.linalg.norm(r2 - r1) > 1.0
    # continuous: what the first correction's term alone gives at this instant
    before = r1 - (r1 - r0) * math.exp(-51 * TICK_S / TAU_S)
    assert np.allclose(navigator.output()[0], before, rtol=0.0, atol=1e-8)
    for k in range(54, 154):
        _tick(navigator, k * TICK_S)
    t = 153 * TICK_S
    expected = (
        r2
        - (r1 - r0) * math.exp(-(t - 2 * TICK_S) / TAU_S)
        - (r2 - r1) * math.exp(-(t - 53 * TICK_S) / TAU_S)
    )
    assert np.allclose(navigator.output()[0], expected, rtol=0.0, atol=1e-8)


def test_zero_time_constant_outputs_the_filter_state_and_the_filter_ignores_tau() -> None:
    plain, smoothed = _navigator(0.0), _navigator(TAU_S)
    for k in range(1, 120):
        for navigator in (plain, smoothed):
            fix = _fix(navigator, 1.0 / k) if k % 50 == 2 else None
            navigator.time_s = k * TICK_S
            navigator._remember()
            report = navigator.update(fix)
            if navigator is plain:
                nis = report.nis
        for x, y in zip(plain.output(), _filter(plain), strict=True):
            assert np.array_equal(x, y)
        assert np.array_equal(report.nis, nis)
        for x, y in zip(_filter(plain), _filter(smoothed), strict=True):
            assert np.array_equal(x, y)
        assert np.array_equal(plain.covariance, smoothed.covariance)
        assert np.array_equal(plain.accel_bias, smoothed.accel_bias)
    assert plain.smoother is None
    assert not np.allclose(smoothed.output()[0], plain.output()[0], rtol=0.0, atol=1e-3)
