"""Bank manoeuvres shaped from the torque that exists about the axis actually flown.

Each check states the defining inequality by hand (Euler's equation about the relative velocity
of Eq. 4, the modulator-onset quadratic, F(s)'s ramp lag, H(s)'s start-up) and does not use
the product's helpers for the reference values.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from acrv_gnc.attitude_control import AttitudeControlConfig
from acrv_gnc.bank_manoeuvre import (
    NOMINAL_BANK_ACCELERATION_LIMIT_RAD_S2,
    NOMINAL_BANK_RATE_LIMIT_RAD_S,
    BankManoeuvreLimiter,
    axis_manoeuvre_limits,
)
from acrv_gnc.flight_software import AttitudeTask, FlightSoftwareConfig, GuidanceTask
from acrv_gnc.guidance import GuidanceConfig
from acrv_gnc.itae_filter import ItaeFilterConfig

E = np.array([800.0, 200.0, 400.0])  # paper Eq. 53-55, N m
C = np.array([400.0, 100.0, 200.0])  # hysteresis shift c, Eq. 53-55, N m s
H2 = np.array([100.0, 50.0, 50.0])  # Eq. 48
EPS = 0.005  # Eq. 38 with the modulator
J = np.array([8889.0, 12015.0, 12015.0])  # paper Eq. 45, kg m^2

# The trim schedule's range (171 deg subsonic to 154 deg near Mach 2) and beyond, with sideslip.
ALPHAS_DEG = np.array([150.0, 154.0, 154.5, 157.0, 160.0, 165.0, 171.0, 175.0])
BETAS_DEG = np.array([-2.0, 0.0, 1.0])


def _axis(alpha: float, beta: float) -> np.ndarray:
    """Relative-velocity direction in body axes (paper Eq. 4), by hand."""
    return np.array(
        [math.cos(alpha) * math.cos(beta), math.sin(beta), math.sin(alpha) * math.cos(beta)]
    )


@pytest.mark.parametrize("fraction", [0.5, 0.8])
def test_manoeuvre_torque_about_the_flown_axis_stays_within_the_share_of_e(
    fraction: float,
) -> None:
    """J a sigma'' (the torque of the acceleration) and (a x J a) sigma'^2 (the gyroscopic torque
    of the rate, Eq. 5) within f E_i on every axis, tight on one, at every alpha and beta; the
    onset quadratic (sigma'' (J a)_i)^2 + 4 k_i c_i sigma'' <= (f_o E_i)^2, k_i = H2_i |a_i| / eps,
    tight on one axis unless the mean-torque bound is lower."""
    alpha, beta = np.meshgrid(np.radians(ALPHAS_DEG), np.radians(BETAS_DEG), indexing="ij")
    onset_fraction = 0.9
    limits = axis_manoeuvre_limits(
        alpha, beta, E, C, H2, EPS, J, authority_fraction=fraction, onset_fraction=onset_fraction
    )
    assert limits.rate_rad_s.shape == alpha.shape
    for idx in np.ndindex(alpha.shape):
        a = _axis(alpha[idx], beta[idx])
        inertial = J * a
        accel = limits.acceleration_rad_s2[idx]
        torque = np.abs(inertial) * accel
        assert np.all(torque <= fraction * E * (1 + 1e-12))
        assert np.max(torque / (fraction * E)) == pytest.approx(1.0, rel=1e-12)
        gyro = np.abs(np.cross(a, inertial)) * limits.rate_rad_s[idx] ** 2
        assert np.all(gyro <= fraction * E * (1 + 1e-12))
        assert np.max(gyro / (fraction * E)) == pytest.approx(1.0, rel=1e-12)
        onset = limits.onset_acceleration_rad_s2[idx]
        k = H2 * np.abs(a) / EPS
        demand = (onset * inertial) ** 2 + 4.0 * k * C * onset
        assert np.all(demand <= (onset_fraction * E) ** 2 * (1 + 1e-9))
        if onset < accel:
            assert np.max(demand / (onset_fraction * E) ** 2) == pytest.approx(1.0, rel=1e-9)
        else:
            assert onset == accel


def test_the_160_deg_limits_would_overdrive_yaw_and_pitch_near_mach_2() -> None:
    """Why the axis matters: at the schedule's 154.5 deg the 160 deg acceleration limit asks yaw
    for more than half of E_z and the 160 deg rate limit pitch for more than half of E_y; the
    limits at the flown axis do not."""
    a = _axis(math.radians(154.5), 0.0)
    yaw = J[2] * abs(a[2]) * NOMINAL_BANK_ACCELERATION_LIMIT_RAD_S2
    pitch = abs(np.cross(a, J * a)[1]) * NOMINAL_BANK_RATE_LIMIT_RAD_S**2
    assert yaw > 0.5 * E[2] * 1.2
    assert pitch > 0.5 * E[1] * 1.15
    limits = axis_manoeuvre_limits(math.radians(154.5), 0.0, E, C, H2, EPS, J)
    assert J[2] * abs(a[2]) * limits.acceleration_rad_s2 == pytest.approx(0.5 * E[2], rel=1e-12)
    assert float(limits.rate_rad_s) < NOMINAL_BANK_RATE_LIMIT_RAD_S


def test_limiter_holds_each_vehicle_to_its_own_limits() -> None:
    """A 90 deg step for three vehicles with three (rate, acceleration) pairs: each output's
    acceleration and rate stay within its own pair and each reaches the command."""
    dt = 0.02
    rate = np.array([0.1, 0.2, 0.3])
    accel = np.array([0.01, 0.02, 0.04])
    limiter = BankManoeuvreLimiter(1.0, 1.0, dt)
    limiter.rate_limit, limiter.acceleration_limit = rate, accel
    target = np.full(3, math.radians(90.0))
    limiter.step(np.zeros(3), np.zeros(3))
    previous = np.zeros(3)
    for _ in range(round(60.0 / dt)):
        out = limiter.step(target, np.zeros(3))
        assert np.all(np.abs(out.bank_angle_rate) <= rate * (1 + 1e-12))
        assert np.all(np.abs(out.bank_angle_rate - previous) <= accel * dt * (1 + 1e-9))
        previous = out.bank_angle_rate
    assert np.allclose(out.bank_angle, target, atol=math.radians(0.5))


def _shaped_alpha_after_ramp(lead: bool) -> tuple[float, float, float]:
    """(shaped alpha, law alpha, slope) after 60 s of a law alpha ramping at 0.3 deg/s, the
    guidance task's alpha path alone (F(s) at 50 Hz, 1 Hz law ticks)."""
    guidance = GuidanceConfig(
        angle_of_attack_schedule_mach=(0.2, 20.5),
        angle_of_attack_schedule_rad=(math.radians(171.0), math.radians(160.7)),
    )
    config = FlightSoftwareConfig(guidance=guidance, itae=ItaeFilterConfig(alpha_ramp_lead=lead))
    task = GuidanceTask(config)
    assert task.alpha_filter is not None
    slope = math.radians(0.3)
    shaped = law = 0.0
    for second in range(61):
        law = math.radians(160.0) + slope * second
        task._law = {"bank_angle_raw_rad": np.zeros(1)}
        task._law_tick_updates(np.array([law]), np.zeros(1))
        for _ in range(50):
            assert task._alpha_input is not None
            shaped = float(task.alpha_filter.step(task._alpha_input).bank_angle[0])
    return shaped, law, slope


def test_trim_schedule_ramp_passes_f_of_s_without_its_lag() -> None:
    """F(s) = 1/(a2 s^2 + a1 s + 1) lags a ramp by a1 = 8.484 s; the law's alpha is a 1 Hz
    staircase (half a period late on average), sampled here at the end of a law period, where
    the continuous ramp is one period past the law's value. With the ramp lead the shaped alpha
    lags the ramp by the staircase's 0.5 s alone (0.5 slope ahead of the law's value); without
    it by a1 + 0.5 s (a1 - 0.5 behind the law's value)."""
    a1 = 8.484
    shaped, law, slope = _shaped_alpha_after_ramp(lead=True)
    assert (shaped - law) == pytest.approx(0.5 * slope, abs=0.05 * slope)
    shaped, law, slope = _shaped_alpha_after_ramp(lead=False)
    assert (law - shaped) == pytest.approx((a1 - 0.5) * slope, abs=0.05 * slope)


def _first_ticks_peak_over_e(start_s: float) -> float:
    """Largest |u_i| / E_i over the first 10 control ticks when w_hat comes out of H(s)'s start
    (Eq. 47 ramp-invariant, a = 100 rad/s at 50 Hz: w_hat_k = (1 - p^k) w, p = exp(-2)) on a
    vehicle that sits on the reference with zero rate."""
    task = AttitudeTask(AttitudeControlConfig(epsilon=EPS, reference_acceleration_start_s=start_s))
    w_ref = np.array([-0.00042, -0.00032, -0.00108])  # the entry's w_hat (rad/s)
    p = math.exp(-2.0)
    q = np.array([0.0, 0.0, 0.0, 1.0])
    peak = 0.0
    for k in range(10):
        nav = {"time_s": 0.02 * k, "orientation": q, "angular_velocity": np.zeros(3)}
        reference = {"orientation": q, "angular_velocity": (1.0 - p**k) * w_ref}
        torque = np.asarray(task.tick(nav, reference)["torque"])
        peak = max(peak, float(np.max(np.abs(torque) / E)))
    return peak


def test_reference_rate_start_up_is_no_reference_acceleration() -> None:
    """The backward difference of H(s)'s start asks J0 (1 - p) w / T = 1.4 E on yaw; skipping
    10 / a = 0.1 s leaves the law's own response H2 dw / eps, a few per cent of E."""
    assert _first_ticks_peak_over_e(0.0) > 1.0
    assert _first_ticks_peak_over_e(0.1) <= 0.05


def test_fractions_are_validated() -> None:
    for key in ("authority_fraction", "onset_fraction"):
        for bad in (0.0, 1.5, -0.1, math.nan):
            with pytest.raises(ValueError, match=key):
                ItaeFilterConfig(**{key: bad})
    with pytest.raises(ValueError, match="reference_acceleration_start_s"):
        AttitudeControlConfig(reference_acceleration_start_s=-1.0)


def _navigation_step_peak_over_e(bound: tuple[float, float, float] | None) -> float:
    """Largest |u_i| / E_i when w_hat jumps by 0.003 rad/s per axis for one tick and comes back
    (H(s) of Eq. 47 on a 7e-5 rad step of q_hat: (1 - p)/T x step = 43 x 7e-5 rad/s, then the
    decay), on a vehicle that sits on the reference with zero rate."""
    task = AttitudeTask(
        AttitudeControlConfig(epsilon=EPS, reference_acceleration_torque_limit_n_m=bound)
    )
    q = np.array([0.0, 0.0, 0.0, 1.0])
    p = math.exp(-2.0)
    peak = 0.0
    for k in range(20):
        jump = 0.0 if k < 10 else 0.003 * p ** (k - 10)
        nav = {"time_s": 0.02 * k, "orientation": q, "angular_velocity": np.zeros(3)}
        reference = {"orientation": q, "angular_velocity": np.full(3, jump)}
        torque = np.asarray(task.tick(nav, reference)["torque"])
        peak = max(peak, float(np.max(np.abs(torque) / E)))
    return peak


def test_a_navigation_step_of_q_hat_is_not_flown_as_reference_acceleration() -> None:
    """Unbounded, J0 dw_hat/dt of the jump is 12015 x 0.15 = 1800 N m, 4.5 E on yaw; bounded at
    half of E, the bound plus the law's H2 dw / eps (60 N m on roll) stays within E."""
    assert _navigation_step_peak_over_e(None) > 4.0
    assert _navigation_step_peak_over_e((400.0, 100.0, 200.0)) <= 1.0
    with pytest.raises(ValueError, match="reference_acceleration_torque_limit_n_m"):
        AttitudeControlConfig(reference_acceleration_torque_limit_n_m=(1.0, 0.0, 1.0))


def _noise_torque_std(time_constants_s: tuple[float, float, float]) -> np.ndarray:
    """Per-axis std of the command on a vehicle that sits on the reference while w_hat carries
    white noise of 2e-4 rad/s per tick (the INS/GNSS frame's below Mach 1)."""
    task = AttitudeTask(
        AttitudeControlConfig(epsilon=EPS, reference_acceleration_time_constant_s=time_constants_s)
    )
    q = np.array([0.0, 0.0, 0.0, 1.0])
    noise = np.random.default_rng(7).normal(0.0, 2e-4, (4000, 3))
    torques = []
    for k, w_hat in enumerate(noise):
        nav = {"time_s": 0.02 * k, "orientation": q, "angular_velocity": np.zeros(3)}
        reference = {"orientation": q, "angular_velocity": w_hat}
        torques.append(np.asarray(task.tick(nav, reference)["torque"]))
    return np.std(np.array(torques[100:]), axis=0)


def test_the_low_pass_takes_the_navigation_noise_out_of_the_feedforward_on_its_axes() -> None:
    """J0 dw_hat/dt of white noise s has std J sqrt(2) s / T (170 N m on pitch); a first-order
    low-pass y += g (x - y), g = 1 - exp(-T / tau), scales the std of a differenced white noise
    by g / sqrt(2 - g): 0.134 at T = 20 ms, tau = 0.1 s. The law's own H2 w_e / eps (2 N m)
    stays. Roll, left at 0, is untouched."""
    g = -math.expm1(-0.02 / 0.1)
    ratio = _noise_torque_std((0.0, 0.1, 0.1)) / _noise_torque_std((0.0, 0.0, 0.0))
    assert ratio[0] == pytest.approx(1.0, abs=1e-12)
    assert ratio[1:] == pytest.approx(np.full(2, g / math.sqrt(2.0 - g)), rel=0.1)
    with pytest.raises(ValueError, match="reference_acceleration_time_constant_s"):
        AttitudeControlConfig(reference_acceleration_time_constant_s=(0.0, -0.1, 0.1))
