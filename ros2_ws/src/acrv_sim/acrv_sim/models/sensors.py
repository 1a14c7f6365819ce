"""Sensor models of the plant: a strapdown IMU and a GNSS receiver with plasma blackout (numpy).

Driven from the truth the plant already computes (no change to the plant kernel):

* IMU at the plant rate, at the centre of mass. Per plant step k (interval [t_k-1, t_k]) it
  outputs the angle increment delta_theta = int w dt and the velocity increment
  delta_v = int f dt in body axes (trapezoid of the truth at both ends; the rotation of the body
  within the step is left to the navigation's rotation compensation, as a real IMU's integrated
  outputs are). w is the body rate w.r.t. inertial space, f the specific force, the
  non-gravitational acceleration: (aerodynamic force (kernel aux A_FORCE) + RCS thrust) / mass.
  Errors per axis (sensor s = gyro or accelerometer, x the true increment):
      y = Q[(I + diag(scale) + M) x + (b0 + b_gm) dt + sigma_w sqrt(dt) n]
  b0 the turn-on bias, b_gm the first-order Gauss-Markov bias instability
  (b_gm,k+1 = phi b_gm,k + sigma_bi sqrt(1 - phi^2) n, phi = exp(-dt / tau), stationary start),
  sigma_w the angle / velocity random walk (rad/sqrt(s), m/s/sqrt(s)), M the misalignment
  (off-diagonal, zero trace), Q the quantiser with its residual carried to the next sample (so
  the sum of the outputs stays within one count of the sum of the inputs).
* GNSS at `rate_hz`: position (ECI, m) and inertial velocity (ECI, m/s) with white noise,
  released `latency_s` after the epoch they refer to. No fix inside the plasma blackout band
  (altitude below `blackout_max_altitude_m` and relative speed above `blackout_min_speed_m_s`),
  nor until `reacquisition_s` after the vehicle left it. Criterion and numbers:
  docs/navigation.md.

Randomness (reproducible per case, whatever the batch): the constants of case i of seed s come
from ``default_rng(SeedSequence([s, i, 27001]))``, drawn in a fixed order whatever is enabled;
the noise sequences from two children of that SeedSequence (IMU, GNSS), one Generator per
vehicle, drawn in blocks of `NOISE_BLOCK` steps per vehicle.
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass

import numpy as np
from numba import njit
from numpy.typing import NDArray

from acrv_gnc.flight_software import SensorInputs
from acrv_gnc.ins import InsState
from acrv_gnc.nav_filter import GnssMeasurement, uplinked_state
from acrv_gnc.sensor_messages import (
    gnss_measurement,
    gnss_message_values,
    gnss_schedule,
    imu_increments,
    imu_message_values,
)
from acrv_sim.config.scenario import GnssSettings, ImuSettings, Sensors
from acrv_sim.models import kernel

FloatArray = NDArray[np.float64]

#: the SeedSequence group of the sensor errors (issue #27)
SENSOR_SEED_GROUP = 27001
#: noise samples drawn per vehicle at once (a block per vehicle; the sequence does not depend on it)
NOISE_BLOCK = 1000
#: constants drawn per case, in this order: gyro bias 3, accel bias 3, gyro scale 3, accel scale
#: 3, gyro misalignment 6, accel misalignment 6, gyro GM start 3, accel GM start 3, initial
#: navigation error 9 (position, velocity, attitude)
CONSTANT_DRAWS = 39
_OFF_DIAGONAL = ((0, 1), (0, 2), (1, 0), (1, 2), (2, 0), (2, 1))


@dataclass(frozen=True)
class CaseDraws:
    """Per-vehicle sensor constants (N leading) and the noise generators of each vehicle."""

    gyro_bias: FloatArray  # (N, 3) rad/s
    accel_bias: FloatArray  # (N, 3) m/s^2
    gyro_matrix: FloatArray  # (N, 3, 3): I + diag(scale) + M
    accel_matrix: FloatArray  # (N, 3, 3)
    gyro_gm_start: FloatArray  # (N, 3) rad/s
    accel_gm_start: FloatArray  # (N, 3) m/s^2
    initial_error: FloatArray  # (N, 9): position m, velocity m/s (ECI), attitude rad (body)
    imu_rngs: tuple[np.random.Generator, ...]
    gnss_rngs: tuple[np.random.Generator, ...]


def _error_matrix(scale: FloatArray, misalignment: FloatArray) -> FloatArray:
    """I + diag(scale) + M, M from 6 off-diagonal elements (N, 6)."""
    n = scale.shape[0]
    out = np.tile(np.eye(3), (n, 1, 1))
    out[:, [0, 1, 2], [0, 1, 2]] += scale
    for j, (row, col) in enumerate(_OFF_DIAGONAL):
        out[:, row, col] = misalignment[:, j]
    return out


def case_draws(
    config: Sensors, seed: int | NDArray[np.int64], case_indices: NDArray[np.int64]
) -> CaseDraws:
    """The sensor constants and noise generators of the cases `case_indices` of `seed` (one
    campaign seed for all, or one per case).

    Case i's values depend only on (seed, i, SENSOR_SEED_GROUP), never on the batch."""
    imu = config.imu
    rows = []
    imu_rngs, gnss_rngs = [], []
    indices = np.asarray(case_indices, dtype=np.int64).ravel()
    seeds = np.broadcast_to(np.asarray(seed, dtype=np.int64).ravel(), indices.shape)
    for s, i in zip(seeds, indices, strict=True):
        seq = np.random.SeedSequence([int(s), int(i), SENSOR_SEED_GROUP])
        rows.append(np.random.default_rng(seq).standard_normal(CONSTANT_DRAWS))
        imu_seq, gnss_seq = seq.spawn(2)
        imu_rngs.append(np.random.default_rng(imu_seq))
        gnss_rngs.append(np.random.default_rng(gnss_seq))
    z = np.asarray(rows).reshape(-1, CONSTANT_DRAWS)
    init = config.initial_error
    initial_sigma = np.repeat([init.position_m, init.velocity_m_s, init.attitude_rad], 3)
    return CaseDraws(
        gyro_bias=z[:, 0:3] * imu.gyro_bias_rad_s,
        accel_bias=z[:, 3:6] * imu.accel_bias_m_s2,
        gyro_matrix=_error_matrix(z[:, 6:9] * imu.gyro_scale_factor,
                                  z[:, 12:18] * imu.gyro_misalignment_rad),
        accel_matrix=_error_matrix(z[:, 9:12] * imu.accel_scale_factor,
                                   z[:, 18:24] * imu.accel_misalignment_rad),
        gyro_gm_start=z[:, 24:27] * imu.gyro_bias_instability_rad_s,
        accel_gm_start=z[:, 27:30] * imu.accel_bias_instability_m_s2,
        initial_error=z[:, 30:39] * initial_sigma,
        imu_rngs=tuple(imu_rngs),
        gnss_rngs=tuple(gnss_rngs),
    )  # fmt: skip


class _NoiseBlocks:
    """Standard-normal samples of width `width` per step, per vehicle from its own generator."""

    def __init__(self, rngs: tuple[np.random.Generator, ...], width: int) -> None:
        self._rngs, self._width = rngs, width
        self._block = np.empty((len(rngs), 0, width))
        self._index = 0

    def next(self) -> FloatArray:
        if self._index >= self._block.shape[1]:
            self._block = np.stack(
                [rng.standard_normal((NOISE_BLOCK, self._width)) for rng in self._rngs]
            )
            self._index = 0
        out = self._block[:, self._index]
        self._index += 1
        return out


@njit(cache=True, inline="always")
def _quantise(value: float, residual: FloatArray, n: int, i: int, quantum: float) -> float:
    """Quantised output of value + residual[n, i] (counts of `quantum`, rounded half to even);
    the residual is updated in place. quantum <= 0: no quantiser."""
    if quantum <= 0.0:
        return value
    total = value + residual[n, i]
    out: float = np.rint(total / quantum) * quantum
    residual[n, i] = total - out
    return out


@njit(cache=True)
def imu_kernel(  # type: ignore[no-untyped-def]
    rate0, rate1, force0, force1, trapezoid, dt, gyro_matrix, accel_matrix, gyro_bias,
    accel_bias, gyro_gm, accel_gm, gyro_residual, accel_residual, noise, phi, gyro_drive,
    accel_drive, gyro_white, accel_white, gyro_quantum, accel_quantum, out_theta, out_dv,
):  # fmt: skip
    """The IMU output of every vehicle over one step of dt [s] (module docstring), in place.

    True increments: trapezoid, 0.5 (x0 + x1) dt of the rates rate0, rate1 [rad/s] and specific
    forces force0, force1 [m/s^2] (N, 3) at the step's ends; else rate1, force1 are the
    increments [rad, m/s]. gyro_matrix, accel_matrix (N, 3, 3) I + diag(scale) + M; gyro_bias,
    accel_bias (N, 3) turn-on; gyro_gm, accel_gm (N, 3) Gauss-Markov states (advanced);
    gyro_residual, accel_residual (N, 3) quantiser residuals; noise (N, 12) standard normals
    (gyro white, accel white, gyro GM drive, accel GM drive); phi = exp(-dt / tau); *_drive =
    sigma_bi sqrt(1 - phi^2); *_white = random walk sqrt(dt); *_quantum one count. Writes
    out_theta [rad], out_dv [m/s] (N, 3)."""
    x_theta = np.empty(3)
    x_dv = np.empty(3)
    for n in range(rate1.shape[0]):
        for i in range(3):
            if trapezoid:
                x_theta[i] = 0.5 * (rate0[n, i] + rate1[n, i]) * dt
                x_dv[i] = 0.5 * (force0[n, i] + force1[n, i]) * dt
            else:
                x_theta[i] = rate1[n, i]
                x_dv[i] = force1[n, i]
        for i in range(3):
            gyro_gm[n, i] = phi * gyro_gm[n, i] + gyro_drive * noise[n, 6 + i]
            accel_gm[n, i] = phi * accel_gm[n, i] + accel_drive * noise[n, 9 + i]
        for i in range(3):
            gyro = (
                gyro_matrix[n, i, 0] * x_theta[0]
                + gyro_matrix[n, i, 1] * x_theta[1]
                + gyro_matrix[n, i, 2] * x_theta[2]
                + (gyro_bias[n, i] + gyro_gm[n, i]) * dt
                + gyro_white * noise[n, i]
            )
            accel = (
                accel_matrix[n, i, 0] * x_dv[0]
                + accel_matrix[n, i, 1] * x_dv[1]
                + accel_matrix[n, i, 2] * x_dv[2]
                + (accel_bias[n, i] + accel_gm[n, i]) * dt
                + accel_white * noise[n, 3 + i]
            )
            out_theta[n, i] = _quantise(gyro, gyro_residual, n, i, gyro_quantum)
            out_dv[n, i] = _quantise(accel, accel_residual, n, i, accel_quantum)


@dataclass(frozen=True)
class ImuSample:
    """One IMU output per vehicle: body-axis increments over the last plant step."""

    delta_theta_rad: FloatArray  # (N, 3)
    delta_v_m_s: FloatArray  # (N, 3)
    dt_s: float


class ImuModel:
    """The IMU of N vehicles (module docstring); :meth:`sample` once per plant step."""

    def __init__(self, config: ImuSettings, draws: CaseDraws, dt_s: float) -> None:
        self.config = config
        self.draws = draws
        self.dt_s = float(dt_s)
        n = draws.gyro_bias.shape[0]
        self._noise = _NoiseBlocks(draws.imu_rngs, 12)
        self._gyro_gm = draws.gyro_gm_start.copy()
        self._accel_gm = draws.accel_gm_start.copy()
        self._gyro_residual = np.zeros((n, 3))
        self._accel_residual = np.zeros((n, 3))
        self._previous: tuple[FloatArray, FloatArray] | None = None

    def sample(self, rate_body: FloatArray, specific_force_body: FloatArray) -> ImuSample:
        """Increments over the step ending now, from the truth now and at the previous call
        (rad/s, m/s^2, body axes). The first call returns zero increments (no interval yet)."""
        w = np.asarray(rate_body, dtype=np.float64).reshape(-1, 3)
        f = np.asarray(specific_force_body, dtype=np.float64).reshape(-1, 3)
        if self._previous is None:
            self._previous = (w.copy(), f.copy())
            return ImuSample(np.zeros_like(w), np.zeros_like(f), self.dt_s)
        w0, f0 = self._previous
        self._previous = (w.copy(), f.copy())
        return self._measure(w0, w, f0, f, True)

    def measure(self, delta_theta_true: FloatArray, delta_v_true: FloatArray) -> ImuSample:
        """The IMU output for true increments (N, 3) over one step of dt_s (errors applied)."""
        theta = np.asarray(delta_theta_true, dtype=np.float64).reshape(-1, 3)
        dv = np.asarray(delta_v_true, dtype=np.float64).reshape(-1, 3)
        return self._measure(theta, theta, dv, dv, False)

    def _measure(
        self, w0: FloatArray, w1: FloatArray, f0: FloatArray, f1: FloatArray, trapezoid: bool
    ) -> ImuSample:
        c, d, dt = self.config, self.draws, self.dt_s
        phi = math.exp(-dt / c.bias_correlation_time_s)
        drive = math.sqrt(1.0 - phi * phi)
        root_dt = math.sqrt(dt)
        out_theta, out_dv = np.empty_like(w1), np.empty_like(f1)
        imu_kernel(
            w0, w1, f0, f1, trapezoid, dt, d.gyro_matrix, d.accel_matrix, d.gyro_bias,
            d.accel_bias, self._gyro_gm, self._accel_gm, self._gyro_residual,
            self._accel_residual, self._noise.next(), phi,
            c.gyro_bias_instability_rad_s * drive, c.accel_bias_instability_m_s2 * drive,
            c.gyro_random_walk_rad_sqrt_s * root_dt, c.accel_random_walk_m_s_sqrt_s * root_dt,
            c.gyro_quantum_rad, c.accel_quantum_m_s, out_theta, out_dv,
        )  # fmt: skip
        return ImuSample(out_theta, out_dv, dt)


@njit(cache=True)
def _specific_force_kernel(aero, on, thrust, mass, out):  # type: ignore[no-untyped-def]
    """out (N, 3) = (aero (N, 3) + sum of thrust (N, 12, 3) where on (N, 12)) / mass (N,)."""
    for n in range(aero.shape[0]):
        for i in range(3):
            total = 0.0
            for j in range(on.shape[1]):
                if on[n, j]:
                    total += thrust[n, j, i]
            out[n, i] = (aero[n, i] + total) / mass[n]


def specific_force_body(
    aero_force_body_n: FloatArray,
    thruster_on: NDArray[np.bool_],
    thruster_force_body_n: FloatArray,
    mass_kg: FloatArray,
) -> FloatArray:
    """Specific force at the centre of mass [m/s^2] (N, 3), body axes: (aerodynamic force (N, 3)
    + the force of the thrusters that are on (N, 12) x (N, 12, 3)) / mass (N,)."""
    aero = np.asarray(aero_force_body_n, dtype=np.float64).reshape(-1, 3)
    out = np.empty_like(aero)
    _specific_force_kernel(
        aero, np.asarray(thruster_on, dtype=np.bool_).reshape(aero.shape[0], -1),
        np.asarray(thruster_force_body_n, dtype=np.float64),
        np.asarray(mass_kg, dtype=np.float64).reshape(-1), out,
    )  # fmt: skip
    return out


def plant_specific_force_body(plant: object) -> FloatArray:
    """Specific force of every vehicle of a PlantCore at its current state and on-mask."""
    _, aux = plant.derivatives()  # type: ignore[attr-defined]
    return specific_force_body(
        aux[:, kernel.A_FORCE : kernel.A_FORCE + 3],
        plant.thruster_on,  # type: ignore[attr-defined]
        plant.thruster_force_body,  # type: ignore[attr-defined]
        plant.state[:, 13],  # type: ignore[attr-defined]
    )


def in_blackout(
    config: GnssSettings, altitude_m: FloatArray, speed_relative_m_s: FloatArray
) -> NDArray[np.bool_]:
    """The plasma blackout criterion (docs/navigation.md): below the band's top altitude and
    faster than its speed threshold (relative to the atmosphere)."""
    return np.asarray(
        (np.asarray(altitude_m) < config.blackout_max_altitude_m)
        & (np.asarray(speed_relative_m_s) > config.blackout_min_speed_m_s)
    )


class GnssReceiver:
    """GNSS receiver of N vehicles; :meth:`update` once per plant step with the truth.

    A fix of epoch t (t on the receiver's 1/rate_hz grid) is returned by the update at
    t + latency_s (rounded to plant steps); in between the update returns None."""

    def __init__(self, config: GnssSettings, draws: CaseDraws, plant_hz: float) -> None:
        self.config = config
        n = len(draws.gnss_rngs)
        self._noise = _NoiseBlocks(draws.gnss_rngs, 6)
        self._period_steps, self._latency_steps = gnss_schedule(
            config.rate_hz, config.latency_s, plant_hz
        )
        self._reacquire_steps = round(config.reacquisition_s * plant_hz)
        self._clear_steps = np.full(n, self._reacquire_steps, dtype=np.int64)  # locked at start
        self._pending: deque[tuple[int, GnssMeasurement]] = deque()

    def tracking(self) -> NDArray[np.bool_]:
        """True where the receiver has lock (out of blackout for reacquisition_s)."""
        return np.asarray(self._clear_steps >= self._reacquire_steps)

    def update(
        self,
        step: int,
        time_s: float,
        position_eci_m: FloatArray,
        velocity_eci_m_s: FloatArray,
        altitude_m: FloatArray,
        speed_relative_m_s: FloatArray,
    ) -> GnssMeasurement | None:
        """Advance the lock state to plant step `step`; the fix released at this step, if any."""
        blackout = in_blackout(self.config, altitude_m, speed_relative_m_s)
        self._clear_steps = np.where(blackout, 0, self._clear_steps + 1)
        if step % self._period_steps == 0:
            noise = self._noise.next()
            c = self.config
            fix = GnssMeasurement(
                epoch_s=float(time_s),
                position_eci_m=np.asarray(position_eci_m) + c.position_sigma_m * noise[:, 0:3],
                velocity_eci_m_s=np.asarray(velocity_eci_m_s)
                + c.velocity_sigma_m_s * noise[:, 3:6],
                valid=self.tracking().copy(),
                position_sigma_m=c.position_sigma_m,
                velocity_sigma_m_s=c.velocity_sigma_m_s,
            )
            self._pending.append((step + self._latency_steps, fix))
        if self._pending and self._pending[0][0] <= step:
            return self._pending.popleft()[1]
        return None


class SensorSuite:
    """The IMU and GNSS receiver of a batch, fed with the plant's truth every step; hands the
    navigation its SensorInputs on each navigation tick (both engines use it)."""

    def __init__(
        self,
        config: Sensors,
        seed: int | NDArray[np.int64],
        case_indices: NDArray[np.int64],
        plant_hz: float,
    ) -> None:
        self.config = config
        self.draws = case_draws(config, seed, case_indices)
        self.imu = ImuModel(config.imu, self.draws, 1.0 / plant_hz)
        self.gnss = GnssReceiver(config.gnss, self.draws, plant_hz)
        self._samples: list[tuple[FloatArray, FloatArray, float]] = []
        self._fix: GnssMeasurement | None = None
        self._uplink: InsState | None = None
        self._started = False
        self.last_imu: ImuSample | None = None
        self.last_fix: GnssMeasurement | None = None  # released at the last observed step

    def observe(
        self, step: int, time_s: float, outputs: dict[str, FloatArray], specific_force: FloatArray
    ) -> None:
        """The plant's outputs at `step` (VehicleState fields, (N, ...)) and its specific force
        (N, 3): one IMU sample (from the second step on) and the receiver's update."""
        sample = self.imu.sample(outputs["angular_velocity"], specific_force)
        self.last_imu = sample
        if not self._started:
            self._started = True
            self._uplink = uplinked_state(
                outputs["position_eci"], outputs["velocity_eci"], outputs["orientation"],
                self.draws.initial_error,
            )  # fmt: skip
        else:
            rates = imu_message_values(sample.delta_theta_rad, sample.delta_v_m_s, sample.dt_s)
            self._samples.append(
                imu_increments(rates["angular_velocity"], rates["linear_acceleration"], sample.dt_s)
            )
        fix = self.gnss.update(
            step, time_s, outputs["position_eci"], outputs["velocity_eci"],
            outputs["altitude_m"], outputs["speed_relative_m_s"],
        )  # fmt: skip
        self.last_fix = fix
        if fix is not None:
            self._fix = gnss_measurement(gnss_message_values(fix))  # as the messages carry it

    def take(self) -> SensorInputs:
        """The samples since the last call, the latest fix released since then, the uplink
        (first call only)."""
        inputs = SensorInputs(imu=self._samples, gnss=self._fix, uplink=self._uplink)
        self._samples, self._fix, self._uplink = [], None, None
        return inputs
