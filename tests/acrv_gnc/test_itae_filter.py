"""ITAE filter (Eq. 46) against the analytic continuous step response."""

from __future__ import annotations

import numpy as np
import pytest

from acrv_gnc.itae_filter import ItaeFilter, ItaeFilterConfig

OMEGA_N = 1.0 / 6.0  # rad/s, sqrt(1/36)
ZETA = 8.484 / 36.0 / (2.0 * OMEGA_N)


def analytic_step(t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Continuous unit-step response of 1/(36 s^2 + 8.484 s + 1) and its derivative."""
    wd = OMEGA_N * np.sqrt(1.0 - ZETA**2)
    decay = np.exp(-ZETA * OMEGA_N * t)
    y = 1.0 - decay * (np.cos(wd * t) + ZETA / np.sqrt(1.0 - ZETA**2) * np.sin(wd * t))
    ydot = OMEGA_N / np.sqrt(1.0 - ZETA**2) * decay * np.sin(wd * t)
    return y, ydot


def run_step(rate_hz: float, duration_s: float, amplitude: float = 1.0) -> tuple:
    filt = ItaeFilter(ItaeFilterConfig(rate_hz=rate_hz))
    filt.reset(0.0)  # at rest on zero; the unit step is applied from t = 0
    n = round(duration_s * rate_hz)
    t = np.arange(n) / rate_hz
    y = np.empty(n)
    ydot = np.empty(n)
    for k in range(n):
        out = filt.step(amplitude)
        y[k], ydot[k] = out.bank_angle, out.bank_angle_rate
    return t, y, ydot


def test_zeta_is_the_itae_value() -> None:
    assert ZETA == pytest.approx(1.0 / np.sqrt(2.0), rel=1e-3)


@pytest.mark.parametrize("rate_hz", [50.0, 10.0, 1.0])
def test_step_response_equals_sampled_continuous_response(rate_hz: float) -> None:
    t, y, ydot = run_step(rate_hz, 80.0)
    y_ref, ydot_ref = analytic_step(t)
    np.testing.assert_allclose(y, y_ref, atol=1e-12)
    np.testing.assert_allclose(ydot, ydot_ref, atol=1e-12)


def test_unit_dc_gain_and_rise_time() -> None:
    t, y, _ = run_step(50.0, 200.0)
    assert y[-1] == pytest.approx(1.0, abs=1e-9)
    rise_10_90 = t[np.argmax(y >= 0.9)] - t[np.argmax(y >= 0.1)]
    assert 12.0 <= rise_10_90 <= 13.5  # paper: "12-s rise time"; exact value 12.89 s
    assert y.max() < 1.05  # ITAE: small overshoot (4.3 %)


def test_bank_reversal_180_deg_in_about_12_s() -> None:
    filt = ItaeFilter()
    sigma0 = np.deg2rad(90.0)
    filt.step(sigma0)
    target = np.deg2rad(-90.0)
    t = np.arange(1, 50 * 60) * 0.02
    sigma = np.array([filt.step(target).bank_angle for _ in t])
    progress = (sigma0 - sigma) / np.pi
    rise = t[np.argmax(progress >= 0.9)] - t[np.argmax(progress >= 0.1)]
    assert rise == pytest.approx(12.9, abs=0.1)
    assert np.all(np.abs(np.diff(sigma)) < np.deg2rad(0.5))  # smooth, no jumps


def test_first_input_starts_at_rest() -> None:
    filt = ItaeFilter()
    for _ in range(100):
        out = filt.step(1.234)
        assert out.bank_angle == pytest.approx(1.234, abs=1e-15)
        assert out.bank_angle_rate == pytest.approx(0.0, abs=1e-15)
        assert out.bank_angle_acceleration == pytest.approx(0.0, abs=1e-15)


def test_acceleration_is_continuous_second_derivative() -> None:
    filt = ItaeFilter()
    filt.step(0.0)
    out = filt.step(1.0)
    assert out.bank_angle_acceleration == pytest.approx(1.0 / 36.0, rel=1e-12)


def test_batch_equals_single() -> None:
    rng = np.random.default_rng(3)
    cmds = rng.uniform(-3, 3, size=200)
    single = ItaeFilter()
    batch = ItaeFilter()
    for u in cmds:
        a = single.step(u)
        b = batch.step(np.full(1000, u))
        np.testing.assert_allclose(b.bank_angle, a.bank_angle, rtol=0, atol=1e-12)
        np.testing.assert_allclose(b.bank_angle_rate, a.bank_angle_rate, rtol=0, atol=1e-12)


def test_bad_config() -> None:
    with pytest.raises(ValueError, match="a1"):
        ItaeFilterConfig(a1=-1.0)
    with pytest.raises(ValueError, match="rate_hz"):
        ItaeFilterConfig(rate_hz=0.0)
