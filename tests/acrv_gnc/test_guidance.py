"""Guidance core: reference file, Riccati, geometry, batch equality, config errors, closed loop."""

from __future__ import annotations

import math

import numpy as np
import pytest

from acrv_gnc.guidance import GuidanceConfig, GuidanceCore, ReferenceTrajectory, solve_riccati
from acrv_gnc.guidance.geometry import target_ecef, target_relations, wrap_angle
from acrv_gnc.itae_filter import ItaeFilter


@pytest.fixture(scope="module")
def reference() -> ReferenceTrajectory:
    return ReferenceTrajectory.load()


def test_reference_file_contents(reference: ReferenceTrajectory) -> None:
    t = reference.time_s
    assert np.all(np.diff(t) > 0.0)
    assert reference.lq_gains.shape == (t.size, 4)
    assert reference.lq_a.shape == (t.size, 4, 4)
    # energy table strictly decreasing; terminal at 7 km at the target
    e = reference.by_energy_energy_j_kg
    assert np.all(np.diff(e) < 0.0)
    assert reference.altitude_m[-1] == pytest.approx(7000.0, abs=5.0)
    assert reference.range_to_go_m[-1] < 200.0
    assert reference.crossrange_m[0] == pytest.approx(100e3, rel=0.05)
    res = reference.metadata["results"]
    assert "load_factor" in res["active_constraints"]
    # designed to the load-factor design limit, below the 4 g mission limit
    assert res["peak_load_factor"] <= reference.settings["max_load_factor"] + 1e-3
    assert reference.settings["max_load_factor"] < reference.settings["mission_max_load_factor"]


def test_riccati_scalar_matches_closed_form() -> None:
    # dx/dt = b u, cost int q x^2 + r u^2, P(tf) = 0: P(t) = sqrt(q r)/b tanh(b sqrt(q/r) (tf - t))
    t = np.linspace(0.0, 10.0, 201)
    q, r, b = 2.0, 0.5, 1.5
    p, k = solve_riccati(t, np.zeros((t.size, 1, 1)), np.full((t.size, 1), b), [q], r, [0.0])
    exact = math.sqrt(q * r) / b * np.tanh(b * math.sqrt(q / r) * (t[-1] - t))
    np.testing.assert_allclose(p[:, 0, 0], exact, rtol=1e-6, atol=1e-9)
    np.testing.assert_allclose(k[:, 0], b * exact / r, rtol=1e-6, atol=1e-9)


def test_geometry_signs() -> None:
    # Vehicle on the equator at lon 0 flying north; target 1 deg east of north track -> right.
    r = np.array([6478137.0, 0.0, 0.0])
    v = np.array([0.0, 0.0, 7000.0]) + np.cross([0.0, 0.0, 7.292115e-5], r)
    tgt = target_ecef(math.radians(5.0), math.radians(0.5))
    rng, cr, dpsi, psi = target_relations(0.0, r, v, tgt)
    assert psi == pytest.approx(0.0, abs=1e-9)
    assert dpsi > 0.0 and cr > 0.0
    assert rng == pytest.approx(6378e3 * math.radians(math.hypot(5.0, 0.5)), rel=0.01)
    assert wrap_angle(3.5 * math.pi) == pytest.approx(-0.5 * math.pi)


def test_config_errors() -> None:
    with pytest.raises(ValueError, match="lq_range_scale_m"):
        GuidanceConfig(lq_range_scale_m=0.0)
    with pytest.raises(ValueError, match="max_bank_rad"):
        GuidanceConfig(min_bank_rad=1.0, max_bank_rad=0.5)
    with pytest.raises(ValueError, match="final_phase_speed_m_s"):
        GuidanceConfig(final_phase_speed_m_s=-1.0)
    with pytest.raises(ValueError, match="g_guard_scale_height_m"):
        GuidanceConfig(g_guard_scale_height_m=0.0)
    with pytest.raises(ValueError, match="target_longitude_rad"):
        GuidanceConfig(target_latitude_rad=0.1)


def test_other_weights_recompute_gains(reference: ReferenceTrajectory) -> None:
    core = GuidanceCore(GuidanceConfig(lq_range_scale_m=10e3), reference)
    default = GuidanceCore(GuidanceConfig(), reference)
    e = reference.energy_j_kg[reference.time_s.size // 2]
    g1 = core.reference.at_energy(np.array([e])).gains
    g0 = default.reference.at_energy(np.array([e])).gains
    assert not np.allclose(g0, g1)
    # the shared reference object keeps the stored gains
    np.testing.assert_allclose(reference.at_energy(np.array([e])).gains, g0)


def test_batch_of_1000_equals_single(reference: ReferenceTrajectory) -> None:
    one = GuidanceCore(GuidanceConfig(), reference, batch_size=1)
    many = GuidanceCore(GuidanceConfig(), reference, batch_size=1000)
    r = reference.position_eci_m
    v = reference.velocity_eci_m_s
    for k in range(0, r.shape[0] - 1, 40):
        t = float(reference.time_s[k])
        a = one.step(t, r[k], v[k])
        b = many.step(t, np.broadcast_to(r[k], (1000, 3)), np.broadcast_to(v[k], (1000, 3)))
        for name in (
            "bank_angle_raw_rad",
            "range_to_go_m",
            "heading_error_rad",
            "cos_bank_command",
        ):
            np.testing.assert_array_equal(np.full(1000, getattr(a, name)), getattr(b, name))
        np.testing.assert_array_equal(b.reversal_count, np.full(1000, a.reversal_count))
        assert np.ndim(a.bank_angle_raw_rad) == 0


def test_onboard_load_factor_estimate(reference: ReferenceTrajectory) -> None:
    core = GuidanceCore(GuidanceConfig(), reference)
    k = int(np.argmax(reference.load_factor))
    core.step(
        reference.time_s[k - 2], reference.position_eci_m[k - 2], reference.velocity_eci_m_s[k - 2]
    )
    out = core.step(reference.time_s[k], reference.position_eci_m[k], reference.velocity_eci_m_s[k])
    assert out.load_factor_estimate == pytest.approx(reference.load_factor[k - 1], rel=0.02)


def test_reference_followed_open_loop_gives_zero_correction(reference: ReferenceTrajectory) -> None:
    core = GuidanceCore(GuidanceConfig(), reference)
    k = int(np.argmax(reference.load_factor)) + 40
    out = core.step(reference.time_s[k], reference.position_eci_m[k], reference.velocity_eci_m_s[k])
    assert np.all(np.abs(out.state_error) <= np.array([1.0, 0.1, 1e-5, 1.0]))
    assert out.cos_bank_command == pytest.approx(
        math.cos(reference.bank_magnitude_rad[k]), abs=1e-6
    )
    assert out.angle_of_attack_rad == pytest.approx(math.radians(160.0))
    assert out.sideslip_rad == 0.0


def test_itae_filter_is_available() -> None:
    # the closed-loop verification runs the raw command through F(s) at 50 Hz
    assert ItaeFilter().config.rate_hz == 50.0
