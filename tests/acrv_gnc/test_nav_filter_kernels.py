"""The navigation tick's compiled kernels (acrv_gnc.nav_filter) against the module docstring's
equations written out here with dense numpy matrices.

Independent truth: Phi = I + F T with F assembled block by block from the docstring's error
dynamics (dr' = dv; dv' = G dr - [a x] phi - R dba - R (dK f); phi' = -R dbg), P <- Phi P Phi^T
+ diag(Q T); the sparse kernel must give the same covariance to round-off. A navigator's tick
must not depend on the vehicles beside it (a batch of five against each vehicle alone).
"""

from __future__ import annotations

import numpy as np

from acrv_gnc.constants import EARTH_GM_M3_S2
from acrv_gnc.nav_filter import InsGnssNavigator, NavFilterConfig, propagate_kernel, uplinked_state
from acrv_gnc.quaternion import quaternion_from_rotation_vector


def _rotation(q: np.ndarray) -> np.ndarray:
    x, y, z, w = q / np.linalg.norm(q)
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
            [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
            [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
        ]
    )


def _dense_phi(rotation: np.ndarray, a_eci: np.ndarray, f_body: np.ndarray, r: np.ndarray,
               t: float) -> np.ndarray:  # fmt: skip
    f = np.zeros((24, 24))
    radius = np.linalg.norm(r)
    u = r / radius
    f[0:3, 3:6] = np.eye(3)
    f[3:6, 0:3] = EARTH_GM_M3_S2 / radius**3 * (3.0 * np.outer(u, u) - np.eye(3))
    skew = np.array([[0, -a_eci[2], a_eci[1]], [a_eci[2], 0, -a_eci[0]], [-a_eci[1], a_eci[0], 0]])
    f[3:6, 6:9] = -skew
    f[3:6, 9:12] = -rotation
    for j in range(3):  # d(R dK f)/d dK[j, k] = R[:, j] f[k], dK row-major at 15 + 3 j + k
        for k in range(3):
            f[3:6, 15 + 3 * j + k] = -rotation[:, j] * f_body[k]
    f[6:9, 12:15] = -rotation
    assert np.count_nonzero(f) == 63  # 66 entries of F's blocks, less the zero diagonal of [a x]
    return np.eye(24) + f * t


def test_the_sparse_covariance_step_is_phi_p_phi_transpose_plus_q() -> None:
    rng = np.random.default_rng(7)
    n = 4
    r = rng.normal(size=(n, 3)) * 3e6 + np.array([6.0e6, 0.0, 0.0])
    v = rng.normal(size=(n, 3)) * 3e3
    q = rng.normal(size=(n, 4))
    q /= np.linalg.norm(q, axis=1, keepdims=True)
    a = rng.normal(size=(n, 24, 24))
    p = np.einsum("nij,nkj->nik", a, a) * 1e-2 + np.eye(24)  # symmetric positive definite
    theta = rng.normal(size=(n, 2, 3)) * 1e-3
    dv = rng.normal(size=(n, 2, 3)) * 0.2 + np.array([-0.3, 0.05, 0.1])
    dt = np.array([0.01, 0.01])
    gyro_bias, accel_bias = rng.normal(size=(n, 3)) * 1e-5, rng.normal(size=(n, 3)) * 1e-2
    accel_matrix = rng.normal(size=(n, 3, 3)) * 1e-3
    psd = rng.random(24) * 1e-6
    expected = np.empty_like(p)
    got_p = p.copy()
    rr, vv, qq = r.copy(), v.copy(), q.copy()
    propagate_kernel(
        rr, vv, qq, theta, dv, dt, np.zeros((n, 3)), np.zeros((n, 3)), True, False, gyro_bias,
        accel_bias, accel_matrix, got_p, psd, 0.0, np.zeros((n, 3)), np.zeros((n, 3)),
        np.zeros((n, 24)),
    )  # fmt: skip
    for i in range(n):
        rotation = _rotation(q[i])
        dv_eci = np.zeros(3)
        q_step = q[i].copy()
        for s in range(2):
            dv_c = dv[i, s] - accel_matrix[i] @ dv[i, s] - accel_bias[i] * dt[s]
            dv_eci += _rotation(q_step) @ dv_c
            q_step = _quaternion_step(q_step, theta[i, s] - gyro_bias[i] * dt[s])
        t = dt.sum()
        phi = _dense_phi(rotation, dv_eci / t, dv[i].sum(axis=0) / t, rr[i], t)
        expected[i] = phi @ p[i] @ phi.T + np.diag(psd * t)
        np.testing.assert_allclose(qq[i], q_step, rtol=0.0, atol=1e-15)
    scale = np.max(np.abs(expected), axis=(1, 2), keepdims=True)
    assert np.max(np.abs(got_p - expected) / scale) < 1e-13
    assert np.array_equal(got_p, np.transpose(got_p, (0, 2, 1)))


def _quaternion_step(q: np.ndarray, phi: np.ndarray) -> np.ndarray:
    """q (x) exp(phi), Hamilton product written out."""
    e = quaternion_from_rotation_vector(phi)
    x1, y1, z1, w1 = q
    x2, y2, z2, w2 = e
    out = np.array([
        w1 * x2 + x1 * w2 + y1 * z2 - z1 * y2,
        w1 * y2 - x1 * z2 + y1 * w2 + z1 * x2,
        w1 * z2 + x1 * y2 - y1 * x2 + z1 * w2,
        w1 * w2 - x1 * x2 - y1 * y2 - z1 * z2,
    ])  # fmt: skip
    return out / np.linalg.norm(out)


def test_a_vehicles_tick_is_the_same_alone_and_in_a_batch() -> None:
    rng = np.random.default_rng(3)
    n = 5
    r = rng.normal(size=(n, 3)) * 1e3 + np.array([6.5e6, 0.0, 0.0])
    v = np.tile([0.0, 7.5e3, 1e3], (n, 1))
    q = rng.normal(size=(n, 4))
    q /= np.linalg.norm(q, axis=1, keepdims=True)
    error = rng.normal(size=(n, 9)) * 1e-3
    batch = InsGnssNavigator(NavFilterConfig(), uplinked_state(r, v, q, error), 0.0)
    alone = [
        InsGnssNavigator(NavFilterConfig(), uplinked_state(r[i:i+1], v[i:i+1], q[i:i+1],
                                                           error[i:i+1]), 0.0)
        for i in range(n)
    ]  # fmt: skip
    for _ in range(20):
        samples = [(rng.normal(size=(n, 3)) * 1e-3, rng.normal(size=(n, 3)), 0.01)
                   for _ in range(2)]  # fmt: skip
        batch.propagate(samples)
        for i, nav in enumerate(alone):
            nav.propagate([(th[i : i + 1], d[i : i + 1], dt) for th, d, dt in samples])
    for i, nav in enumerate(alone):
        assert np.array_equal(nav.covariance[0], batch.covariance[i])
        assert np.array_equal(nav.ins.state.position_eci[0], batch.ins.state.position_eci[i])
        assert np.array_equal(nav.ins.state.orientation[0], batch.ins.state.orientation[i])
        assert np.array_equal(nav.specific_force_body[0], batch.specific_force_body[i])
