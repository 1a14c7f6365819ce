"""Frames and geodesy: round trips, orthonormality, paper Eq. 1/4 on known angles and attitudes."""

from __future__ import annotations

import numpy as np
import pytest

from acrv_gnc import frames
from acrv_gnc.constants import (
    EARTH_EQUATORIAL_RADIUS_M,
    EARTH_POLAR_RADIUS_M,
    EARTH_ROTATION_RATE_RAD_S,
)

RNG = np.random.default_rng(1234)


def _random_geodetic(n: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    lat = RNG.uniform(-np.pi / 2, np.pi / 2, n)
    lon = RNG.uniform(-np.pi, np.pi, n)
    alt = RNG.uniform(-1000.0, 4.0e7, n)
    return lat, lon, alt


def test_geodetic_known_points() -> None:
    # Equator, prime meridian, pole: closed-form ECEF coordinates.
    r = frames.geodetic_to_ecef(
        np.array([0.0, np.pi / 2]), np.array([0.0, 0.0]), np.array([0.0, 0.0])
    )
    np.testing.assert_allclose(r[0], [EARTH_EQUATORIAL_RADIUS_M, 0.0, 0.0], atol=1e-9)
    np.testing.assert_allclose(r[1], [0.0, 0.0, EARTH_POLAR_RADIUS_M], atol=1e-6)
    lat, lon, alt = frames.ecef_to_geodetic(np.array([0.0, 0.0, EARTH_POLAR_RADIUS_M + 100.0]))
    assert lon == 0.0
    assert lat == pytest.approx(np.pi / 2) and alt == pytest.approx(100.0, abs=1e-6)
    # NESC case 01 initial ECEF position: 30,000 ft over (0, 0).
    _, _, alt = frames.ecef_to_geodetic(np.array([6387280.999951441, 0.0, 0.0]))
    assert alt == pytest.approx(9144.0, abs=1e-3)


def test_geodetic_ecef_round_trip_mm() -> None:
    lat, lon, alt = _random_geodetic(20000)
    r = frames.geodetic_to_ecef(lat, lon, alt)
    lat2, lon2, alt2 = frames.ecef_to_geodetic(r)
    r2 = frames.geodetic_to_ecef(lat2, lon2, alt2)
    assert np.max(np.abs(alt2 - alt)) < 1e-3
    assert np.max(np.linalg.norm(r2 - r, axis=-1)) < 1e-3
    np.testing.assert_allclose(lat2, lat, atol=1e-3 / 6.4e6)


def test_eci_ecef_round_trip_and_rotation_sense() -> None:
    t = np.array([0.0, 100.0, 5000.0])
    r = RNG.normal(size=(3, 3)) * 7e6
    np.testing.assert_allclose(frames.ecef_to_eci(frames.eci_to_ecef(r, t), t), r, atol=1e-6)
    np.testing.assert_allclose(frames.eci_to_ecef(r[0], 0.0), r[0])
    # A point fixed on the equator at lon 0 is at inertial longitude omega t in ECI.
    r_eci = frames.ecef_to_eci(np.array([1.0, 0.0, 0.0]), 1000.0)
    np.testing.assert_allclose(np.arctan2(r_eci[1], r_eci[0]), EARTH_ROTATION_RATE_RAD_S * 1000.0)
    m = frames.eci_to_ecef_matrix(t)
    assert m.shape == (3, 3, 3)
    np.testing.assert_allclose(
        np.einsum("nij,nkj->nik", m, m), np.broadcast_to(np.eye(3), (3, 3, 3)), atol=1e-15
    )


def test_ecef_velocity_round_trip_and_ned() -> None:
    lat, lon, alt = np.radians(35.0), np.radians(-120.0), 1000.0
    v_ned = np.array([100.0, 200.0, -50.0])
    r_eci, v_eci = frames.eci_velocity_from_ned(lat, lon, alt, v_ned, 321.0)
    np.testing.assert_allclose(frames.velocity_ned(r_eci, v_eci, 321.0), v_ned, atol=1e-9)


def _is_rotation(m: np.ndarray) -> None:
    eye = np.broadcast_to(np.eye(3), m.shape)
    np.testing.assert_allclose(np.einsum("...ij,...kj->...ik", m, m), eye, atol=1e-12)
    np.testing.assert_allclose(np.linalg.det(m), 1.0, atol=1e-12)


def test_orthonormality_of_all_matrices() -> None:
    n = 500
    g, p, s, a, b = (RNG.uniform(-np.pi, np.pi, n) for _ in range(5))
    r = RNG.normal(size=(n, 3)) * 6.5e6
    _is_rotation(frames.wind_from_local_matrix(g, p, s))
    _is_rotation(frames.wind_from_body_matrix(a, b))
    _is_rotation(frames.local_from_eci_matrix(r, 0.0))
    _is_rotation(frames.body_from_eci_matrix(a, b, s, g, p, r, 0.0))
    lat, lon, _ = _random_geodetic(n)
    _is_rotation(frames.ned_from_ecef_matrix(lat, lon))


def test_eq4_known_angles() -> None:
    # alpha = 90 deg, beta = 0: body z is the wind X axis (velocity), body x is -Z_A.
    m = frames.wind_from_body_matrix(np.pi / 2, 0.0)
    np.testing.assert_allclose(m, [[0, 0, 1], [0, 1, 0], [-1, 0, 0]], atol=1e-15)
    # alpha = 0, beta = 90 deg: X_A = body y.
    m = frames.wind_from_body_matrix(0.0, np.pi / 2)
    np.testing.assert_allclose(m, [[0, 1, 0], [-1, 0, 0], [0, 0, 1]], atol=1e-15)
    # Element-wise against the printed Eq. 4 at arbitrary angles.
    a, b = 0.3, -0.2
    expected = [
        [np.cos(a) * np.cos(b), np.sin(b), np.sin(a) * np.cos(b)],
        [-np.sin(b) * np.cos(a), np.cos(b), -np.sin(b) * np.sin(a)],
        [-np.sin(a), 0.0, np.cos(a)],
    ]
    np.testing.assert_allclose(frames.wind_from_body_matrix(a, b), expected, atol=1e-15)


def test_eq1_known_angles() -> None:
    # Heading east (psi = 90 deg), level, no bank: X_A = east, Y_A = south, Z_A = down.
    m = frames.wind_from_local_matrix(0.0, np.pi / 2, 0.0)
    np.testing.assert_allclose(m, [[0, 1, 0], [-1, 0, 0], [0, 0, 1]], atol=1e-15)
    # Climbing 30 deg toward north: velocity has an up (negative down) component.
    m = frames.wind_from_local_matrix(np.radians(30.0), 0.0, 0.0)
    np.testing.assert_allclose(m[0], [np.cos(np.radians(30)), 0.0, -0.5], atol=1e-15)
    # Eq. 1 row 3 at gamma = psi = 0 is (0, -sin s, cos s): flying north with bank +90 deg the
    # lift (-Z_A) points east (a right bank turns the vehicle toward east).
    m = frames.wind_from_local_matrix(0.0, 0.0, np.pi / 2)
    np.testing.assert_allclose(-m[2], [0.0, 1.0, 0.0], atol=1e-15)


def test_local_frame_rows_at_known_position() -> None:
    # On the equator at inertial longitude 90 deg: north = +Z, east = -X, down = -Y.
    r = np.array([0.0, 7.0e6, 0.0])
    np.testing.assert_allclose(
        frames.local_from_eci_matrix(r, 0.0), [[0, 0, 1], [-1, 0, 0], [0, -1, 0]], atol=1e-15
    )
    # Over the north pole region the down row is -r_hat.
    r = np.array([1.0e6, 2.0e6, 6.0e6])
    np.testing.assert_allclose(frames.local_from_eci_matrix(r)[2], -r / np.linalg.norm(r))


def test_known_attitude_alpha_180_body_x_opposite_velocity() -> None:
    # Horizontal eastward flight relative to the atmosphere over lat 0 at t = 0.
    r = np.array([6.5e6, 0.0, 0.0])
    v_rel_east = 7000.0
    v = np.array([0.0, v_rel_east + EARTH_ROTATION_RATE_RAD_S * 6.5e6, 0.0])
    speed, gamma, psi = frames.flight_path_state(r, v, 0.0)
    assert speed == pytest.approx(v_rel_east) and gamma == pytest.approx(0.0, abs=1e-15)
    assert psi == pytest.approx(np.pi / 2)
    e = frames.body_from_eci_matrix(np.pi, 0.0, 0.0, gamma, psi, r, 0.0)
    body_x_eci = e[0]
    np.testing.assert_allclose(body_x_eci, [0.0, -1.0, 0.0], atol=1e-15)
    # Eq. 4 at alpha = 180 deg: body z = -Z_A; with sigma = 0, Z_A = down, so body z points up.
    np.testing.assert_allclose(e[2], [1.0, 0.0, 0.0], atol=1e-15)


def test_aerodynamic_angles_invert_the_chain() -> None:
    n = 400
    alpha = RNG.uniform(-np.pi + 0.01, np.pi - 0.01, n)
    beta = RNG.uniform(-1.4, 1.4, n)
    sigma = RNG.uniform(-np.pi + 0.01, np.pi - 0.01, n)
    lat, lon, alt = _random_geodetic(n)
    alt = np.abs(alt) % 2e5
    t = RNG.uniform(0, 1e4, n)
    r_ecef = frames.geodetic_to_ecef(lat, lon, alt)
    r = frames.ecef_to_eci(r_ecef, t)
    v_rel = RNG.normal(size=(n, 3)) * 3000.0
    v = v_rel + np.cross(frames.EARTH_RATE_VECTOR_ECI, r)
    speed, gamma, psi = frames.flight_path_state(r, v, t)
    np.testing.assert_allclose(speed, np.linalg.norm(v_rel, axis=1))
    e = frames.body_from_eci_matrix(alpha, beta, sigma, gamma, psi, r, t)
    a2, b2, s2 = frames.aerodynamic_angles(e, r, v, t)
    np.testing.assert_allclose(a2, alpha, atol=1e-9)
    np.testing.assert_allclose(b2, beta, atol=1e-9)
    np.testing.assert_allclose(np.angle(np.exp(1j * (s2 - sigma))), 0.0, atol=1e-8)
    # Single-vehicle shapes behave the same.
    a1, b1, s1 = frames.aerodynamic_angles(e[0], r[0], v[0], t[0])
    assert np.shape(a1) == () and a1 == pytest.approx(alpha[0])
    assert b1 == pytest.approx(beta[0]) and s1 == pytest.approx(s2[0])


def test_geocentric_latitude_and_flight_path_sign() -> None:
    r = frames.geodetic_to_ecef(np.radians(45.0), 0.0, 0.0)
    phi = frames.geocentric_latitude(r)
    # Closed form tan(phi_c) = (1 - e^2) tan(phi) on the surface.
    assert np.tan(phi) == pytest.approx((EARTH_POLAR_RADIUS_M / EARTH_EQUATORIAL_RADIUS_M) ** 2)
    # Descending flight has negative gamma.
    r = np.array([6.5e6, 0.0, 0.0])
    v = np.array([-100.0, EARTH_ROTATION_RATE_RAD_S * 6.5e6, 100.0])
    _, gamma, psi = frames.flight_path_state(r, v)
    assert gamma == pytest.approx(-np.pi / 4) and psi == pytest.approx(0.0)
