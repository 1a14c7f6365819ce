"""Reference generator (Eq. 1-4, 40-44, 47) on known attitudes and an ITAE bank reversal."""

from __future__ import annotations

import numpy as np
import pytest

from acrv_gnc import quaternion as qt
from acrv_gnc.constants import EARTH_ROTATION_RATE_RAD_S
from acrv_gnc.itae_filter import ItaeFilter
from acrv_gnc.reference import ReferenceConfig, ReferenceGenerator

RADIUS_M = 6378137.0 + 60000.0
INERTIAL_SPEED_M_S = 7500.0
ORBIT_RATE = INERTIAL_SPEED_M_S / RADIUS_M  # rad/s, about ECI +Z
ALPHA = np.deg2rad(160.0)


def equatorial_eastward(t: np.ndarray | float) -> tuple[np.ndarray, np.ndarray]:
    """Circular equatorial motion eastward: gamma = 0, psi = 90 deg relative to the atmosphere."""
    theta = ORBIT_RATE * np.asarray(t, dtype=float)
    r = RADIUS_M * np.stack([np.cos(theta), np.sin(theta), np.zeros_like(theta)], axis=-1)
    v = INERTIAL_SPEED_M_S * np.stack(
        [-np.sin(theta), np.cos(theta), np.zeros_like(theta)], axis=-1
    )
    return r, v


def analytic_body_rate(E: np.ndarray, r: np.ndarray, v: np.ndarray, sigma_dot: float) -> np.ndarray:
    """Body rate of a body fixed in the wind frame (constant alpha, beta): local-frame turn
    (ORBIT_RATE about ECI Z, since gamma = 0 and psi constant) plus sigma-dot about wind X_A."""
    v_rel = v - np.cross([0.0, 0.0, EARTH_ROTATION_RATE_RAD_S], r)
    x_wind = v_rel / np.linalg.norm(v_rel)
    return E @ (ORBIT_RATE * np.array([0.0, 0.0, 1.0]) + sigma_dot * x_wind)


def test_dcm_orthonormal_and_quaternion_consistent() -> None:
    gen = ReferenceGenerator()
    rng = np.random.default_rng(5)
    n = 200
    r, v = equatorial_eastward(rng.uniform(0, 3000, n))
    out = gen.step(
        rng.uniform(0, 2 * np.pi, n),
        rng.uniform(-0.3, 0.3, n),
        rng.uniform(-np.pi, np.pi, n),
        r,
        v,
        0.0,
    )
    E = out.body_from_eci
    np.testing.assert_allclose(
        E @ np.swapaxes(E, -1, -2), np.broadcast_to(np.eye(3), E.shape), atol=1e-14
    )
    np.testing.assert_allclose(np.linalg.det(E), 1.0, atol=1e-14)
    np.testing.assert_allclose(qt.inertial_to_body_dcm(out.orientation), E, atol=1e-14)


def test_alpha_180_puts_body_x_opposite_velocity() -> None:
    gen = ReferenceGenerator()
    r, v = equatorial_eastward(0.0)
    out = gen.step(np.pi, 0.0, 0.0, r, v, 0.0)
    v_rel = v - np.cross([0.0, 0.0, EARTH_ROTATION_RATE_RAD_S], r)
    body_x_eci = qt.rotate_vector(out.orientation, [1.0, 0.0, 0.0])
    np.testing.assert_allclose(body_x_eci, -v_rel / np.linalg.norm(v_rel), atol=1e-14)
    assert out.flight_path_angle_rad == pytest.approx(0.0, abs=1e-14)
    assert out.heading_rad == pytest.approx(np.pi / 2, abs=1e-14)
    # sigma = 0, gamma = 0: lift (-Z_A) is up, Z_A is down; with alpha = 180 deg body z = -Z_A.
    body_z_eci = qt.rotate_vector(out.orientation, [0.0, 0.0, 1.0])
    np.testing.assert_allclose(body_z_eci, r / np.linalg.norm(r), atol=1e-14)


def test_first_sign_follows_measured_attitude() -> None:
    r, v = equatorial_eastward(0.0)
    plain = ReferenceGenerator().step(ALPHA, 0.0, 0.3, r, v, 0.0).orientation
    assert plain[3] >= 0.0
    flipped = ReferenceGenerator().step(ALPHA, 0.0, 0.3, r, v, 0.0, measured_orientation=-plain)
    np.testing.assert_array_equal(flipped.orientation, -plain)
    np.testing.assert_array_equal(flipped.angular_velocity, 0.0)  # no start-up spike


def test_sign_continuous_when_q4_crosses_zero() -> None:
    gen = ReferenceGenerator()
    sigma = np.linspace(0.0, 4 * np.pi, 400)  # two full rolls: q4 of q_hat passes through 0
    q = []
    for k, s in enumerate(sigma):
        r, v = equatorial_eastward(k * 0.02)
        q.append(gen.step(ALPHA, 0.0, s, r, v, k * 0.02).orientation)
    q = np.asarray(q)
    dots = np.sum(q[1:] * q[:-1], axis=-1)
    assert dots.min() > 0.999
    assert np.any(np.sign(q[1:, 3]) != np.sign(q[:-1, 3]))  # q4 changed sign without a jump


@pytest.fixture(scope="module")
def bank_reversal() -> dict[str, np.ndarray]:
    return fly_bank_reversal()


def fly_bank_reversal(corner_rad_s: float = 100.0) -> dict[str, np.ndarray]:
    """An ITAE-smoothed 180 deg bank reversal (90 -> -90 deg at t = 5 s) through the reference
    generator at 50 Hz, with the body rate it implies computed analytically."""
    rate = 50.0
    itae = ItaeFilter()
    gen = ReferenceGenerator(ReferenceConfig(rate_hz=rate, high_pass_corner_rad_s=corner_rad_s))
    sigma0, sigma1 = np.deg2rad(90.0), np.deg2rad(-90.0)
    itae.step(sigma0)
    logs: dict[str, list] = {"t": [], "q": [], "w_hat": [], "w_true": [], "sigma": []}
    for k in range(round(60.0 * rate)):
        t = k / rate
        cmd = sigma0 if t < 5.0 else sigma1
        bank = itae.step(cmd)
        r, v = equatorial_eastward(t)
        out = gen.step(ALPHA, 0.0, bank.bank_angle, r, v, t)
        logs["t"].append(t)
        logs["q"].append(out.orientation)
        logs["w_hat"].append(out.angular_velocity)
        logs["w_true"].append(
            analytic_body_rate(out.body_from_eci, r, v, float(bank.bank_angle_rate))
        )
        logs["sigma"].append(bank.bank_angle)
    return {k: np.asarray(val) for k, val in logs.items()}


def test_bank_reversal_quaternion_continuous(bank_reversal: dict[str, np.ndarray]) -> None:
    q = bank_reversal["q"]
    assert np.sum(q[1:] * q[:-1], axis=-1).min() > 0.9999
    assert bank_reversal["sigma"][-1] == pytest.approx(np.deg2rad(-90.0), abs=np.deg2rad(1.0))


def test_analytic_rate_matches_dcm_kinematics(bank_reversal: dict[str, np.ndarray]) -> None:
    # Cross-check the "analytic" rate against dq/dt = 1/2 Omega(q) w by central differences
    # (skipping the two samples around t = 5 s, where the ITAE acceleration jumps).
    q, w, t, dt = bank_reversal["q"], bank_reversal["w_true"], bank_reversal["t"], 0.02
    w_fd = 2.0 * qt.omega_transpose_times(q[1:-1], (q[2:] - q[:-2]) / (2 * dt))
    smooth = np.abs(t[1:-1] - 5.0) > 1.5 * dt
    peak = np.abs(w).max()
    assert np.abs(w_fd - w[1:-1])[smooth].max() < 1e-4 * peak


def test_bank_reversal_rate_matches_analytic(bank_reversal: dict[str, np.ndarray]) -> None:
    w_hat, w_true, t = bank_reversal["w_hat"], bank_reversal["w_true"], bank_reversal["t"]
    peak = np.linalg.norm(w_true, axis=-1).max()
    assert peak > 0.1  # ~0.14 rad/s roll rate at the peak of the reversal
    settled = t >= 0.2  # ten steps: the filter transient decays as exp(-2 k)
    err = np.linalg.norm(w_hat - w_true, axis=-1)[settled].max()
    # The ramp-invariant H(s) = a s/(s + a) lags a smooth signal by L = T/2 + p T/(1 - p),
    # p = exp(-a T): with Eq. 47's a = 100 rad/s at T = 20 ms, 13.1 ms. So the rate error is
    # at most L x the largest angular acceleration (+5 % for the acceleration's own change over
    # L); a slower filter (50 rad/s: L = 21.6 ms) fails this.
    T, a = 0.02, 100.0
    p = np.exp(-a * T)
    lag_s = T / 2 + p * T / (1 - p)
    acceleration = np.linalg.norm(np.diff(w_true, axis=0), axis=-1).max() / T
    assert err < 1.05 * lag_s * acceleration
    assert err < 0.005 * peak  # docs/gnc.md: "within 0.47 % of its peak"
    # Before the reversal only the local frame turns (orbit rate ~1.2e-3 rad/s).
    quiet = settled & (t < 5.0)
    np.testing.assert_allclose(w_hat[quiet], w_true[quiet], atol=1e-6)


def test_tustin_option_at_50hz_is_backward_difference() -> None:
    cfg = ReferenceConfig(discretisation="tustin")
    pole, gain = cfg.filter_coefficients()
    assert pole == pytest.approx(0.0, abs=1e-15) and gain == pytest.approx(50.0)
    assert cfg.effective_lag_s == pytest.approx(0.01)
    assert ReferenceConfig().effective_lag_s == pytest.approx(0.01313, abs=1e-5)


@pytest.mark.parametrize("rate_hz", [25.0, 50.0, 100.0])
@pytest.mark.parametrize("corner_rad_s", [20.0, 100.0])
@pytest.mark.parametrize(
    ("discretisation", "method"), [("ramp_invariant", "foh"), ("tustin", "bilinear")]
)
def test_hpf_coefficients_are_scipys_discretisation(
    rate_hz: float, corner_rad_s: float, discretisation: str, method: str
) -> None:
    """y_k = p y_{k-1} + g (x_k - x_{k-1}) is H(z) = g (z - 1) / (z - p): the same transfer
    function as scipy's discretisation of H(s) = a s / (s + a) (Eq. 47) by first-order hold
    (ramp invariant) or by the bilinear transform."""
    from scipy.signal import cont2discrete

    cfg = ReferenceConfig(
        high_pass_corner_rad_s=corner_rad_s, rate_hz=rate_hz, discretisation=discretisation
    )
    pole, gain = cfg.filter_coefficients()
    num, den, _ = cont2discrete(([corner_rad_s, 0.0], [1.0, corner_rad_s]), 1.0 / rate_hz, method)
    num, den = np.ravel(num) / den[0], np.ravel(den) / den[0]
    np.testing.assert_allclose(den, [1.0, -pole], rtol=1e-12, atol=1e-15)
    np.testing.assert_allclose(num, [gain, -gain], rtol=1e-12, atol=1e-12 * gain)


def test_hpf_corner_is_eq47() -> None:
    """H(s) = 100 s / (s + 100) (Eq. 47)."""
    assert ReferenceConfig().high_pass_corner_rad_s == 100.0


def test_batch_equals_single() -> None:
    single = ReferenceGenerator()
    batch = ReferenceGenerator()
    n = 1000
    for k in range(20):
        t = 0.02 * k
        r, v = equatorial_eastward(t)
        sigma = 0.5 + 0.05 * k
        a = single.step(ALPHA, 0.0, sigma, r, v, t)
        b = batch.step(
            np.full(n, ALPHA),
            np.zeros(n),
            np.full(n, sigma),
            np.tile(r, (n, 1)),
            np.tile(v, (n, 1)),
            np.full(n, t),
        )
        np.testing.assert_allclose(
            b.orientation, np.broadcast_to(a.orientation, (n, 4)), rtol=0, atol=1e-12
        )
        np.testing.assert_allclose(
            b.angular_velocity, np.broadcast_to(a.angular_velocity, (n, 3)), rtol=0, atol=1e-12
        )


def test_bad_config() -> None:
    with pytest.raises(ValueError, match="discretisation"):
        ReferenceConfig(discretisation="euler")
    with pytest.raises(ValueError, match="high_pass_corner_rad_s"):
        ReferenceConfig(high_pass_corner_rad_s=-1.0)
