"""The INS + error-state EKF (acrv_gnc.nav_filter) on a synthetic flight with the plant's IMU
and GNSS models: consistency, bias estimation, covariance through a blackout.

Independent truth: a trajectory integrated here (RK4 at 0.01 s, our own point-mass + J2 gravity;
the attitude in closed form for a constant body rate, q(t) = q0 (x) exp(w t)), with a constant
body specific force per phase: coast 0-60 s, "entry" -20 m/s^2 along body x 60-200 s, -8 m/s^2
after. The IMU (HG1700 errors, acrv_sim.models.sensors) measures its exact increments
(w dt, f dt); the GNSS receiver is blacked out from 80 s to 200 s (its band, driven by a
synthetic altitude / speed), then reacquires after its 10 s. Sixteen seeded vehicles in one batch.

Consistency: the normalised estimation error squared of position, velocity and attitude,
averaged over the 16 runs, lies inside the two-sided 99.9 % chi-square interval of 9 x 16 degrees
of freedom (Bar-Shalom, Li, Kirubarajan, "Estimation with Applications to Tracking and
Navigation", 2001, sec. 5.4) at every checkpoint.
"""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest
from scipy.stats import chi2

from acrv_gnc.constants import EARTH_EQUATORIAL_RADIUS_M, EARTH_GM_M3_S2, EARTH_J2
from acrv_gnc.ins import InsState
from acrv_gnc.nav_filter import (
    ACCEL_BIAS,
    ATTITUDE,
    POSITION,
    VELOCITY,
    GnssMeasurement,
    InsGnssNavigator,
    NavFilterConfig,
    uplinked_state,
)
from acrv_gnc.quaternion import quaternion_from_rotation_vector, quaternion_multiply
from acrv_sim.config.scenario import Sensors
from acrv_sim.models.sensors import GnssReceiver, ImuModel, case_draws

RUNS = 16
DT = 0.01
TICK = 2  # IMU samples per navigation tick (50 Hz)
DURATION_S = 260.0
BLACKOUT_S = (80.0, 200.0)
CHECKPOINTS_S = (30.0, 60.0, 79.0, 120.0, 160.0, 199.0, 215.0, 240.0, 259.0)
RATE = np.array([0.0, 0.004, 0.001])  # body rate, rad/s


def _specific_force(t: float) -> np.ndarray:
    if t < 60.0:
        return np.zeros(3)
    if t < 200.0:
        return np.array([-20.0, 0.0, 1.5])
    return np.array([-8.0, 0.0, 0.6])


def _gravity(r: np.ndarray) -> np.ndarray:
    r2 = np.sum(r * r, axis=-1, keepdims=True)
    z2 = r[..., 2:3] ** 2 / r2
    k = 1.5 * EARTH_J2 * EARTH_EQUATORIAL_RADIUS_M**2 / r2
    factor = np.concatenate([1 + k * (1 - 5 * z2)] * 2 + [1 + k * (3 - 5 * z2)], axis=-1)
    return -EARTH_GM_M3_S2 / (r2 * np.sqrt(r2)) * factor * r


def _rotation(q: np.ndarray) -> np.ndarray:
    x, y, z, w = q
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
            [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
            [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
        ]
    )


def _attitude(q0: np.ndarray, t: float) -> np.ndarray:
    return np.asarray(quaternion_multiply(q0, quaternion_from_rotation_vector(RATE * t)))


@pytest.fixture(scope="module")
def flight() -> dict[str, dict[float, np.ndarray]]:
    sensors = Sensors()
    draws = case_draws(sensors, seed=2027, case_indices=np.arange(RUNS))
    imu = ImuModel(sensors.imu, draws, DT)
    gnss = GnssReceiver(sensors.gnss, draws, plant_hz=1.0 / DT)
    r = np.tile([EARTH_EQUATORIAL_RADIUS_M + 120e3, 0.0, 0.0], (RUNS, 1))
    v = np.tile([0.0, 7000.0, 2500.0], (RUNS, 1))
    q0 = np.array([0.0, 0.0, math.sin(0.3), math.cos(0.3)])
    uplink = uplinked_state(r, v, np.tile(q0, (RUNS, 1)), draws.initial_error)
    navigator = InsGnssNavigator(NavFilterConfig(), uplink, 0.0)
    record: dict[str, dict[float, np.ndarray]] = {
        k: {} for k in ("nees", "sigma_r", "bias_error", "bias_sigma", "bias_true")
    }
    samples: list[tuple[np.ndarray, np.ndarray, float]] = []
    fix = None
    steps = round(DURATION_S / DT)
    for k in range(1, steps + 1):
        t0 = (k - 1) * DT
        f = _specific_force(t0)

        # truth: RK4 of r, v with the closed-form attitude
        def accel(rr: np.ndarray, tt: float, f: np.ndarray = f) -> np.ndarray:
            return _gravity(rr) + _rotation(_attitude(q0, tt)) @ f

        a1 = accel(r, t0)
        a2 = accel(r + 0.5 * DT * v, t0 + 0.5 * DT)
        a3 = accel(r + 0.5 * DT * v + 0.25 * DT * DT * a1, t0 + 0.5 * DT)
        a4 = accel(r + DT * v + 0.5 * DT * DT * a2, t0 + DT)
        r = r + DT * v + DT * DT / 6.0 * (a1 + a2 + a3)
        v = v + DT / 6.0 * (a1 + 2 * a2 + 2 * a3 + a4)
        t = k * DT
        out = imu.measure(np.tile(RATE * DT, (RUNS, 1)), np.tile(f * DT, (RUNS, 1)))
        samples.append((out.delta_theta_rad, out.delta_v_m_s, DT))
        blacked = BLACKOUT_S[0] <= t < BLACKOUT_S[1]
        altitude = np.full(RUNS, 50e3)
        speed = np.full(RUNS, 6000.0 if blacked else 1000.0)
        released = gnss.update(k, t, r, v, altitude, speed)
        fix = released if released is not None else fix
        if k % TICK:
            continue
        navigator.propagate(samples)
        navigator.update(fix)
        samples, fix = [], None
        checkpoint = round(t, 6)
        if checkpoint in CHECKPOINTS_S:
            s = navigator.ins.state
            q_true = np.tile(_attitude(q0, t), (RUNS, 1))
            error = np.concatenate(
                [r - s.position_eci, v - s.velocity_eci, navigator.attitude_error(q_true)], axis=1
            )
            block = np.r_[POSITION, VELOCITY, ATTITUDE]
            p = navigator.covariance[:, block][:, :, block]
            nees = np.einsum("ni,ni->n", error, np.linalg.solve(p, error[..., None])[..., 0])
            record["nees"][checkpoint] = nees
            record["sigma_r"][checkpoint] = np.sqrt(np.einsum("nii->n", p[:, :3, :3]))
            true_bias = draws.accel_bias + imu._accel_gm
            record["bias_true"][checkpoint] = true_bias
            record["bias_error"][checkpoint] = true_bias - navigator.accel_bias
            record["bias_sigma"][checkpoint] = navigator.sigma()[:, ACCEL_BIAS]
    return record


def test_position_velocity_attitude_errors_are_consistent_with_the_covariance(
    flight: dict[str, dict[float, np.ndarray]],
) -> None:
    dof = 9 * RUNS
    low, high = chi2.ppf(0.0005, dof) / RUNS, chi2.ppf(0.9995, dof) / RUNS
    for t, nees in flight["nees"].items():
        assert low <= float(np.mean(nees)) <= high, (t, float(np.mean(nees)), low, high)


def test_accelerometer_bias_estimate_converges_while_coasting_on_gnss(
    flight: dict[str, dict[float, np.ndarray]],
) -> None:
    initial = NavFilterConfig().initial_covariance()[9, 9] ** 0.5
    rms_true = float(np.sqrt(np.mean(flight["bias_true"][60.0] ** 2)))
    rms_error = float(np.sqrt(np.mean(flight["bias_error"][60.0] ** 2)))
    # learned: the error is a fraction of the bias itself, and the filter knows it
    assert rms_error < 0.2 * rms_true
    assert float(np.max(flight["bias_sigma"][60.0])) < 0.2 * initial
    assert rms_error < 2.0 * float(np.sqrt(np.mean(flight["bias_sigma"][60.0] ** 2)))


def test_covariance_grows_through_the_blackout_and_collapses_at_reacquisition(
    flight: dict[str, dict[float, np.ndarray]],
) -> None:
    sigma = {t: float(np.mean(s)) for t, s in flight["sigma_r"].items()}
    inside = [79.0, 120.0, 160.0, 199.0]
    assert all(sigma[a] < sigma[b] for a, b in itertools.pairwise(inside))
    assert sigma[199.0] > 10.0 * sigma[79.0]
    # 10 s of reacquisition (fixes again from 210 s): a few fixes bring it back near GNSS noise
    gnss_sigma = math.sqrt(3.0) * Sensors().gnss.position_sigma_m
    assert sigma[215.0] < gnss_sigma < sigma[199.0]


def test_a_vehicle_without_a_fix_is_untouched_whatever_its_batch_mates_receive() -> None:
    """Two vehicles, a fix valid for the first only: the second's navigation state (position,
    velocity, orientation to the last bit, biases, covariance) is the one it had before the
    update and the one it has alone with no valid fix (a batch flies like its single runs).
    Its orientation is one that re-normalising moves in the last bits, so a state touched by the
    other vehicle's correction shows."""
    q_moved = quaternion_from_rotation_vector(np.array([0.1, 0.2, 0.3]))
    assert not np.array_equal(q_moved / np.linalg.norm(q_moved), q_moved)
    r = np.array([[6.5e6, 1.0e5, 2.0e5], [6.45e6, -3.0e5, 1.0e5]])
    v = np.array([[100.0, 7500.0, 50.0], [-80.0, 7400.0, 300.0]])
    q = np.array([[0.0, 0.0, 0.0, 1.0], q_moved])
    config = NavFilterConfig()
    pair = InsGnssNavigator(config, InsState(r, v, q), 0.0)
    alone = InsGnssNavigator(config, InsState(r[1:], v[1:], q[1:]), 0.0)
    report = pair.update(
        GnssMeasurement(0.0, r + 30.0, v + 0.3, np.array([True, False]), 10.0, 0.1)
    )
    alone.update(GnssMeasurement(0.0, r[1:] + 30.0, v[1:] + 0.3, np.array([False]), 10.0, 0.1))
    assert report.fix_used.tolist() == [True, False]
    assert not np.array_equal(pair.ins.state.position_eci[0], r[0])  # the first is corrected
    for name, was in (("position_eci", r[1]), ("velocity_eci", v[1]), ("orientation", q[1])):
        got = getattr(pair.ins.state, name)[1]
        assert np.array_equal(got, was), name
        assert np.array_equal(got, getattr(alone.ins.state, name)[0]), name
    assert np.array_equal(pair.covariance[1], config.initial_covariance())
    for name in ("accel_bias", "gyro_bias", "accel_matrix", "covariance"):
        assert np.array_equal(getattr(pair, name)[1], getattr(alone, name)[0]), name
