"""The onboard flow-direction offset of the trimmed capsule (acrv_gnc.trim_offset).

Truth here: the body attitude is built from its aerodynamic angles with the body-axes relative
velocity V (cos a cos b, sin b, sin a cos b) of Eq. 4 (constructed below from orthonormal
frames, not with the flight software's Eq. 1-4 chain), and the estimator's output is held to the
closed-form response of a one-pole low pass: a constant departure d reached as
d (1 - exp(-t / tau)), a sinusoid of angular frequency w passed with gain 1 / sqrt(1 + (w tau)^2).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from acrv_gnc.constants import EARTH_ROTATION_RATE_RAD_S
from acrv_gnc.quaternion import inertial_to_body_dcm, quaternion_from_dcm
from acrv_gnc.reference import ReferenceConfig
from acrv_gnc.trim_offset import TrimOffsetConfig, TrimOffsetEstimator

RATE_HZ = 50.0
TAU_S = 10.0
R_ECI = np.array([6_371_000.0 + 8_000.0, 0.0, 0.0])
V_ECI = np.array([-40.0, 120.0, 30.0])  # inertial; the relative velocity subtracts omega x r
ALPHA_C = math.radians(167.5)
BETA_C = 0.0


def _frame(x: np.ndarray) -> np.ndarray:
    """Right-handed orthonormal columns (x, y, z) with x along the given vector."""
    x = x / np.linalg.norm(x)
    helper = np.array([0.0, 0.0, 1.0]) if abs(x[2]) < 0.9 else np.array([1.0, 0.0, 0.0])
    y = np.cross(helper, x)
    y /= np.linalg.norm(y)
    return np.column_stack([x, y, np.cross(x, y)])


def _orientation(alpha: float, beta: float) -> np.ndarray:
    """Body -> ECI quaternion of a body whose relative velocity has the angles (alpha, beta)."""
    u = V_ECI - np.cross([0.0, 0.0, EARTH_ROTATION_RATE_RAD_S], R_ECI)
    body_velocity = np.array(
        [math.cos(alpha) * math.cos(beta), math.sin(beta), math.sin(alpha) * math.cos(beta)]
    )
    body_from_eci = _frame(body_velocity) @ _frame(u).T
    q = quaternion_from_dcm(body_from_eci.T)
    assert np.allclose(inertial_to_body_dcm(q), body_from_eci, atol=1e-12)
    return q


def _estimator() -> TrimOffsetEstimator:
    config = TrimOffsetConfig(time_constant_s=TAU_S, activation_speed_m_s=700.0, rate_hz=RATE_HZ)
    return TrimOffsetEstimator(config)


def _step(est: TrimOffsetEstimator, alpha: float, beta: float, speed: float = 130.0):  # type: ignore[no-untyped-def]
    return est.step(ALPHA_C, BETA_C, _orientation(alpha, beta), R_ECI, V_ECI, speed)


def test_off_by_default_passes_the_command() -> None:
    est = TrimOffsetEstimator(TrimOffsetConfig())
    alpha, beta = est.step(ALPHA_C, 0.01, _orientation(ALPHA_C + 0.05, 0.03), R_ECI, V_ECI, 130.0)
    assert float(alpha) == ALPHA_C and float(beta) == 0.01
    assert ReferenceConfig().trim_offset_time_constant_s == 0.0


def test_constant_departure_is_reached_as_a_first_order_lag() -> None:
    est = _estimator()
    d_alpha, d_beta = math.radians(1.5), math.radians(-2.0)
    n = int(2.0 * TAU_S * RATE_HZ)
    for _ in range(n):
        alpha, beta = _step(est, ALPHA_C + d_alpha, BETA_C + d_beta)
    share = 1.0 - math.exp(-n / (RATE_HZ * TAU_S))
    assert float(alpha) - ALPHA_C == pytest.approx(share * d_alpha, rel=1e-6)
    assert float(beta) - BETA_C == pytest.approx(share * d_beta, rel=1e-6)


def test_weathercock_oscillation_is_filtered_out() -> None:
    """A 3 s sideslip oscillation of 2 deg about a -1.5 deg wind angle: after 6 tau the offset
    is the wind angle within the one-pole ripple bound."""
    est = _estimator()
    bias, amplitude, w = math.radians(-1.5), math.radians(2.0), 2.0 * math.pi / 3.0
    offsets = []
    for k in range(int(6.0 * TAU_S * RATE_HZ)):
        t = k / RATE_HZ
        _, beta = _step(est, ALPHA_C, bias + amplitude * math.sin(w * t))
        offsets.append(float(beta))
    tail = np.asarray(offsets[-int(3.0 * RATE_HZ * 3) :])  # the last three periods
    ripple = amplitude / math.sqrt(1.0 + (w * TAU_S) ** 2)
    lag_residue = abs(bias) * math.exp(-5.0)  # the start-up not yet decayed, at most
    assert np.all(np.abs(tail - bias) <= 1.05 * ripple + lag_residue)
    assert np.ptp(tail) >= ripple  # the oscillation is there, attenuated, not removed by a bug


def test_zero_above_the_activation_speed_and_no_step_at_it() -> None:
    est = _estimator()
    d_beta = math.radians(-2.0)
    for _ in range(100):
        alpha, beta = _step(est, ALPHA_C, d_beta, speed=900.0)
    assert float(alpha) == ALPHA_C and float(beta) == BETA_C
    _, beta = _step(est, ALPHA_C, d_beta, speed=650.0)
    gain = 1.0 - math.exp(-1.0 / (RATE_HZ * TAU_S))
    assert float(beta) == pytest.approx(gain * d_beta, rel=1e-6)  # one tick's share, not d


def test_batch_rows_are_independent() -> None:
    est = _estimator()
    q = np.stack([_orientation(ALPHA_C, math.radians(-2.0)), _orientation(ALPHA_C, 0.0)])
    r, v = np.stack([R_ECI, R_ECI]), np.stack([V_ECI, V_ECI])
    alpha, beta = est.step(np.full(2, ALPHA_C), np.zeros(2), q, r, v, np.array([130.0, 900.0]))
    gain = 1.0 - math.exp(-1.0 / (RATE_HZ * TAU_S))
    assert beta[0] == pytest.approx(gain * math.radians(-2.0), rel=1e-6)
    assert beta[1] == 0.0 and np.allclose(alpha, ALPHA_C)


@pytest.mark.parametrize("key", ["trim_offset_time_constant_s", "trim_offset_activation_speed_m_s"])
def test_negative_settings_are_refused(key: str) -> None:
    with pytest.raises(ValueError, match=key):
        ReferenceConfig(**{key: -1.0})
