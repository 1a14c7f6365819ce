"""Navigation core: exact truth pass-through, seeded error statistics, delay, derived quantities."""

from __future__ import annotations

import numpy as np
import pytest

from acrv_gnc import frames
from acrv_gnc import quaternion as qt
from acrv_gnc.navigation import ChannelErrorConfig, NavigationConfig, NavigationCore

R0 = np.array([6378137.0 + 80000.0, 1000.0, 2.0e5])
V0 = np.array([-50.0, 7400.0, 300.0])
Q0 = qt.normalize(np.array([0.1, -0.3, 0.2, 0.9]))
W0 = np.array([0.01, -0.02, 0.005])


def truth(k: int, n: int | None = None) -> tuple:
    t = 0.02 * k
    r, v, q, w = R0 + V0 * t, V0, Q0, W0
    if n is not None:
        return (
            np.tile(r, (n, 1)),
            np.tile(v, (n, 1)),
            np.tile(q, (n, 1)),
            np.tile(w, (n, 1)),
            np.full(n, t),
        )
    return r, v, q, w, t


def test_zero_errors_output_equals_truth() -> None:
    nav = NavigationCore()
    for k in range(5):
        r, v, q, w, t = truth(k)
        out = nav.step(r, v, q, w, t)
        np.testing.assert_array_equal(out.position_eci, r)
        np.testing.assert_array_equal(out.velocity_eci, v)
        np.testing.assert_array_equal(out.orientation, q)
        np.testing.assert_array_equal(out.angular_velocity, w)
        assert bool(out.valid)
        lat, lon, alt = frames.ecef_to_geodetic(frames.eci_to_ecef(r, t))
        speed, gamma, psi = frames.flight_path_state(r, v, t)
        assert (out.latitude_rad, out.longitude_rad, out.altitude_m) == (lat, lon, alt)
        assert (out.speed_relative_m_s, out.flight_path_angle_rad, out.heading_rad) == (
            speed,
            gamma,
            psi,
        )
        assert out.geocentric_latitude_rad == frames.geocentric_latitude(r)
    assert 70e3 < out.altitude_m < 90e3


def error_config(seed: int = 42) -> NavigationConfig:
    return NavigationConfig(
        position=ChannelErrorConfig(bias=(10.0, -20.0, 5.0), white_sigma=(3.0, 4.0, 5.0)),
        velocity=ChannelErrorConfig(bias=0.1, white_sigma=0.05),
        attitude=ChannelErrorConfig(bias=(1e-3, 0.0, -2e-3), white_sigma=5e-4),
        angular_velocity=ChannelErrorConfig(
            bias=(1e-4, 0.0, 0.0),
            white_sigma=1e-5,
            gauss_markov_sigma=(2e-4, 2e-4, 2e-4),
            gauss_markov_tau_s=1.0,
        ),
        seed=seed,
    )


def run_batch(config: NavigationConfig, n: int, steps: int) -> dict[str, np.ndarray]:
    nav = NavigationCore(config)
    logs: dict[str, list] = {"dr": [], "dv": [], "dtheta": [], "dw": []}
    for k in range(steps):
        r, v, q, w, t = truth(k, n)
        out = nav.step(r, v, q, w, t)
        logs["dr"].append(out.position_eci - r)
        logs["dv"].append(out.velocity_eci - v)
        dq = qt.quaternion_multiply(qt.quaternion_conjugate(q), out.orientation)
        dq = np.where(dq[..., 3:] < 0, -dq, dq)
        logs["dtheta"].append(
            2.0
            * np.arcsin(np.linalg.norm(dq[..., :3], axis=-1, keepdims=True))
            * qt.normalize(dq[..., :3])
        )
        logs["dw"].append(out.angular_velocity - w)
    return {k: np.asarray(v) for k, v in logs.items()}  # (steps, n, 3)


def test_error_statistics_match_configuration() -> None:
    n, steps = 2000, 100
    log = run_batch(error_config(), n, steps)
    m = n * steps
    for key, bias, sigma in [
        ("dr", [10.0, -20.0, 5.0], [3.0, 4.0, 5.0]),
        ("dv", [0.1] * 3, [0.05] * 3),
        ("dtheta", [1e-3, 0.0, -2e-3], [5e-4] * 3),
    ]:
        x = log[key].reshape(-1, 3)
        assert np.all(np.abs(x.mean(axis=0) - bias) <= 5 * np.array(sigma) / np.sqrt(m)), key
        np.testing.assert_allclose(x.std(axis=0), sigma, rtol=0.01)
    # Rates: bias + white + Gauss-Markov (stationary sigma 2e-4, tau 1 s, dt 0.02 s).
    dw = log["dw"]
    np.testing.assert_allclose(dw.reshape(-1, 3).mean(axis=0), [1e-4, 0.0, 0.0], atol=2e-5)
    np.testing.assert_allclose(dw.reshape(-1, 3).std(axis=0), np.sqrt(2e-4**2 + 1e-5**2), rtol=0.02)
    centred = dw - dw.mean(axis=(0, 1))
    lag1 = (centred[1:] * centred[:-1]).mean() / (centred**2).mean()
    expected_phi = np.exp(-0.02 / 1.0) * 2e-4**2 / (2e-4**2 + 1e-5**2)
    assert lag1 == pytest.approx(expected_phi, abs=0.01)


def test_same_seed_same_output_and_different_seed_differs() -> None:
    a = run_batch(error_config(seed=7), 3, 50)
    b = run_batch(error_config(seed=7), 3, 50)
    c = run_batch(error_config(seed=8), 3, 50)
    for key in a:
        np.testing.assert_array_equal(a[key], b[key])
    assert not np.array_equal(a["dr"], c["dr"])


def test_reset_restarts_the_stream() -> None:
    nav = NavigationCore(error_config())
    first = [nav.step(*truth(k)).position_eci for k in range(3)]
    nav.reset()
    again = [nav.step(*truth(k)).position_eci for k in range(3)]
    np.testing.assert_array_equal(first, again)


def test_delay_in_steps() -> None:
    nav = NavigationCore(NavigationConfig(delay_steps=3))
    outs = [nav.step(*truth(k)) for k in range(8)]
    for k, out in enumerate(outs):
        if k < 3:
            assert not bool(out.valid)
            np.testing.assert_array_equal(out.position_eci, truth(0)[0])
        else:
            assert bool(out.valid)
            np.testing.assert_array_equal(out.position_eci, truth(k - 3)[0])
            assert out.time_s == truth(k - 3)[4]


def test_invalid_on_non_finite_input() -> None:
    nav = NavigationCore()
    r, v, q, w, t = truth(0, 2)
    r[1, 0] = np.nan
    out = nav.step(r, v, q, w, t)
    np.testing.assert_array_equal(out.valid, [True, False])


def test_batch_equals_single() -> None:
    for cfg in (
        NavigationConfig(),
        NavigationConfig(
            position=ChannelErrorConfig(bias=3.0), attitude=ChannelErrorConfig(bias=1e-3)
        ),
    ):
        single, batch = NavigationCore(cfg), NavigationCore(cfg)
        for k in range(3):
            a = single.step(*truth(k))
            b = batch.step(*truth(k, 1000))
            for name in (
                "position_eci",
                "orientation",
                "latitude_rad",
                "altitude_m",
                "heading_rad",
                "flight_path_angle_rad",
            ):
                np.testing.assert_allclose(
                    getattr(b, name),
                    np.broadcast_to(getattr(a, name), getattr(b, name).shape),
                    rtol=0,
                    atol=1e-12,
                )


def test_bad_config() -> None:
    with pytest.raises(ValueError, match=r"position\.white_sigma"):
        NavigationConfig(position=ChannelErrorConfig(white_sigma=-1.0))
    with pytest.raises(ValueError, match="gauss_markov_tau_s"):
        NavigationConfig(velocity=ChannelErrorConfig(gauss_markov_tau_s=0.0))
    with pytest.raises(ValueError, match="delay_steps"):
        NavigationConfig(delay_steps=-1)
