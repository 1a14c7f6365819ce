"""Quaternion algebra against the paper's identities (A1-A4, Eq. 6, 11-12, 40-43)."""

from __future__ import annotations

import numpy as np
import pytest

from acrv_gnc import quaternion as qt

RNG = np.random.default_rng(20240601)


def random_unit_quaternions(n: int) -> np.ndarray:
    return qt.normalize(RNG.normal(size=(n, 4)))


def test_omega_properties_a1_a2_a3() -> None:
    q = random_unit_quaternions(200)
    p = random_unit_quaternions(200)
    Om = qt.Omega(q)
    assert Om.shape == (200, 4, 3)
    np.testing.assert_allclose(
        np.swapaxes(Om, -1, -2) @ Om, np.broadcast_to(np.eye(3), (200, 3, 3)), atol=1e-14
    )  # A3
    np.testing.assert_allclose(np.einsum("nji,nj->ni", Om, q), 0.0, atol=1e-15)  # A2
    lhs = np.einsum("nji,nj->ni", qt.Omega(q), p)
    rhs = -np.einsum("nji,nj->ni", qt.Omega(p), q)
    np.testing.assert_allclose(lhs, rhs, atol=1e-15)  # A1


def test_omega_matches_eq12_entries() -> None:
    q = np.array([0.1, 0.2, 0.3, 0.9])
    expected = np.array([[0.9, -0.3, 0.2], [0.3, 0.9, -0.1], [-0.2, 0.1, 0.9], [-0.1, -0.2, -0.3]])
    np.testing.assert_array_equal(qt.Omega(q), expected)


def test_skew_is_cross_product_corrected_eq6() -> None:
    w = RNG.normal(size=(50, 3))
    v = RNG.normal(size=(50, 3))
    S = qt.skew(w)
    np.testing.assert_allclose(np.einsum("nij,nj->ni", S, v), np.cross(w, v), atol=1e-14)
    # Third row is (-wy, wx, 0), not the misprinted (-wy, wz, 0).
    np.testing.assert_array_equal(qt.skew([1.0, 2.0, 3.0])[2], [-2.0, 1.0, 0.0])


def test_dcm_round_trip_and_orthonormal() -> None:
    q = random_unit_quaternions(500)
    R = qt.dcm_from_quaternion(q)
    np.testing.assert_allclose(
        R @ np.swapaxes(R, -1, -2), np.broadcast_to(np.eye(3), R.shape), atol=1e-14
    )
    np.testing.assert_allclose(np.linalg.det(R), 1.0, atol=1e-14)
    q_back = qt.quaternion_from_dcm(R, previous_q=q)
    np.testing.assert_allclose(q_back, q, atol=1e-14)
    q_default = qt.quaternion_from_dcm(R)
    assert np.all(q_default[:, 3] >= 0.0)
    np.testing.assert_allclose(np.abs(np.sum(q_default * q, axis=-1)), 1.0, atol=1e-14)


def test_dcm_round_trip_near_180_deg_rotations() -> None:
    # |q4| tiny or zero: Eq. 41-43 alone would divide by ~0; Shepperd must stay exact.
    axes = qt.normalize(RNG.normal(size=(100, 3)))
    q4 = np.concatenate([np.zeros(50), RNG.uniform(-1e-9, 1e-9, 50)])
    q = np.concatenate([axes * np.sqrt(1.0 - q4**2)[:, None], q4[:, None]], axis=-1)
    q_back = qt.quaternion_from_dcm(qt.dcm_from_quaternion(q), previous_q=q)
    np.testing.assert_allclose(q_back, q, atol=1e-14)


def test_dcm_maps_body_to_inertial_for_a_known_rotation() -> None:
    # +90 deg about inertial z: body x axis points along inertial y.
    q = np.array([0.0, 0.0, np.sin(np.pi / 4), np.cos(np.pi / 4)])
    np.testing.assert_allclose(qt.rotate_vector(q, [1.0, 0.0, 0.0]), [0.0, 1.0, 0.0], atol=1e-15)
    E = qt.inertial_to_body_dcm(q)
    np.testing.assert_allclose(E @ np.array([0.0, 1.0, 0.0]), [1.0, 0.0, 0.0], atol=1e-15)


def test_E_matches_eq_40_to_43() -> None:
    q = random_unit_quaternions(300)
    q = np.where(q[:, 3:] < 0, -q, q)
    E = qt.inertial_to_body_dcm(q)
    q4 = 0.5 * np.sqrt(1.0 + E[:, 0, 0] + E[:, 1, 1] + E[:, 2, 2])  # Eq. 40, + sign
    q1 = (E[:, 1, 2] - E[:, 2, 1]) / (4.0 * q4)  # Eq. 41
    q2 = (E[:, 2, 0] - E[:, 0, 2]) / (4.0 * q4)  # Eq. 42
    q3 = (E[:, 0, 1] - E[:, 1, 0]) / (4.0 * q4)  # Eq. 43
    keep = q4 > 0.05  # the printed formulas are ill-conditioned near q4 = 0
    np.testing.assert_allclose(np.stack([q1, q2, q3, q4], axis=-1)[keep], q[keep], atol=1e-12)
    np.testing.assert_allclose(qt.quaternion_from_E(E, previous_q=q), q, atol=1e-14)


def test_quaternion_from_E_sign_continuity() -> None:
    q = random_unit_quaternions(100)
    E = qt.inertial_to_body_dcm(q)
    np.testing.assert_allclose(qt.quaternion_from_E(E, previous_q=-q), -q, atol=1e-14)


def test_hamilton_product_composes_dcms_and_conjugate_inverts() -> None:
    p = random_unit_quaternions(100)
    q = random_unit_quaternions(100)
    np.testing.assert_allclose(
        qt.dcm_from_quaternion(qt.quaternion_multiply(p, q)),
        qt.dcm_from_quaternion(p) @ qt.dcm_from_quaternion(q),
        atol=1e-14,
    )
    ident = qt.quaternion_multiply(q, qt.quaternion_conjugate(q))
    np.testing.assert_allclose(
        ident, np.broadcast_to([0.0, 0.0, 0.0, 1.0], ident.shape), atol=1e-15
    )


def test_kinematics_equal_hamilton_form() -> None:
    q = random_unit_quaternions(100)
    w = RNG.normal(size=(100, 3))
    w_quat = np.concatenate([w, np.zeros((100, 1))], axis=-1)
    np.testing.assert_allclose(
        qt.quaternion_derivative(q, w), 0.5 * qt.quaternion_multiply(q, w_quat), atol=1e-15
    )


def test_kinematics_give_body_rates_in_body_axes() -> None:
    # Propagate with a constant body rate: the DCM must satisfy dR/dt = R S(w).
    q0 = random_unit_quaternions(1)[0]
    w = np.array([0.3, -0.2, 0.5])
    dt = 1e-6
    q1 = qt.quaternion_multiply(q0, qt.quaternion_from_rotation_vector(w * dt))
    dR = (qt.dcm_from_quaternion(q1) - qt.dcm_from_quaternion(q0)) / dt
    np.testing.assert_allclose(dR, qt.dcm_from_quaternion(q0) @ qt.skew(w), atol=1e-5)
    np.testing.assert_allclose((q1 - q0) / dt, qt.quaternion_derivative(q0, w), atol=1e-6)


def test_error_vector_a4_equals_a13() -> None:
    p = random_unit_quaternions(100)
    q = random_unit_quaternions(100)
    a4 = q[:, 3:] * p[:, :3] - p[:, 3:] * q[:, :3] - np.cross(q[:, :3], p[:, :3])
    np.testing.assert_allclose(qt.quaternion_error_vector(p, q), a4, atol=1e-15)
    np.testing.assert_allclose(qt.quaternion_error_vector(q, q), 0.0, atol=1e-15)
    np.testing.assert_allclose(qt.quaternion_error_vector(-q, q), 0.0, atol=1e-15)


def test_batch_equals_single() -> None:
    q = random_unit_quaternions(1)[0]
    w = RNG.normal(size=3)
    qb = np.broadcast_to(q, (1000, 4))
    wb = np.broadcast_to(w, (1000, 3))
    R = qt.dcm_from_quaternion(q)
    for single, batch in [
        (qt.Omega(q), qt.Omega(qb)),
        (R, qt.dcm_from_quaternion(qb)),
        (qt.quaternion_from_dcm(R), qt.quaternion_from_dcm(np.broadcast_to(R, (1000, 3, 3)))),
        (qt.quaternion_derivative(q, w), qt.quaternion_derivative(qb, wb)),
        (qt.skew(w), qt.skew(wb)),
    ]:
        np.testing.assert_array_equal(batch, np.broadcast_to(single, batch.shape))


def test_bad_shapes_raise() -> None:
    with pytest.raises(ValueError, match=r"\(\.\.\., 4\)"):
        qt.Omega(np.zeros(3))
    with pytest.raises(ValueError, match="zero-norm"):
        qt.normalize(np.zeros(4))


def test_rotation_vector_from_quaternion_inverts_the_exponential() -> None:
    # known rotations: angle a about a unit axis n is (sin(a/2) n, cos(a/2)), so log = a n
    axis = np.array([2.0, -1.0, 2.0]) / 3.0
    for angle in (0.0, 1e-12, 1e-9, 1e-4, 0.3, 2.0, 3.1):
        q = np.r_[np.sin(angle / 2) * axis, np.cos(angle / 2)]
        assert np.allclose(qt.rotation_vector_from_quaternion(q), angle * axis, atol=1e-15)
        assert np.allclose(qt.rotation_vector_from_quaternion(-q), angle * axis, atol=1e-15)
    rng = np.random.default_rng(4)
    phi = rng.normal(size=(50, 3))
    phi *= (rng.uniform(0.0, np.pi, 50) / np.linalg.norm(phi, axis=1))[:, None]
    back = qt.rotation_vector_from_quaternion(qt.quaternion_from_rotation_vector(phi))
    assert np.allclose(back, phi, atol=1e-12)
