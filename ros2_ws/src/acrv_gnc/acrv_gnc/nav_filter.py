"""Error-state extended Kalman filter around the strapdown INS, aided by GNSS (numpy, batch).

Error state dx = truth - estimate, N_STATES = 24, per vehicle (leading axis N):

    index   symbol  what                                                        frame  unit
    0:3     dr      position error                                              ECI    m
    3:6     dv      inertial velocity error                                     ECI    m/s
    6:9     phi     attitude error, R_true = (I + [phi x]) R_est                ECI    rad
    9:12    dba     accelerometer bias error                                    body   m/s^2
    12:15   dbg     gyro bias error                                             body   rad/s
    15:24   dK      accelerometer scale-factor / misalignment matrix, row-major body   -

Sensor model the filter assumes (acrv_sim.models.sensors flies the same form):
f_meas = (I + K) f + b_a + n_a, w_meas = w + b_g + n_g; the gyro scale factor and misalignment
are not states: they enter as process noise on phi in proportion to the rotation angle.
Corrected increments: delta_theta_c = delta_theta - b_g dt, delta_v_c = (I - K) delta_v - b_a dt.

Error dynamics (continuous; a = R f the specific force in ECI, G the point-mass gravity
gradient GM / r^3 (3 u u^T - I)):
    dr'  = dv
    dv'  = G dr - [a x] phi - R dba - R (dK f) - R n_a
    phi' = -R dbg - R n_g
    dba' = w_ba,  dbg' = w_bg (random walks of PSD 2 sigma_bi^2 / tau),  dK' = 0
discretised per navigation tick T as Phi = I + F T, Q = diag(PSD) T; P <- Phi P Phi^T + Q is
evaluated on F's sparse structure (rows 0-8 only, 66 entries) as
P + (F P + P F^T) T + F P F^T T^2 + Q, the same product term by term. One compiled pass per
tick and vehicle (propagate_kernel) runs the strapdown over the tick's IMU samples and this step.

GNSS update (position and velocity, ECI, H = [I 0 ...] and [0 I 0 ...]): the innovation is
formed against the INS state stored at the fix's epoch (the receiver's latency), the correction
applied to the current state (the error state changes little over a latency of 0.1 s). Each axis'
innovation test ratio nu^2 / (gate^2 S) is reported as in PX4's EKF; a fix whose largest ratio
exceeds 1 is rejected. After an update the error state is injected into the nominal state
(r += dr, v += dv, q <- exp(phi) (x) q, b += db, K += dK) and reset to zero.

Output smoothing (OutputSmoother, docs/navigation.md): the published position, velocity and
attitude are the filter's plus an offset (o_r, o_v ECI; o_phi an ECI rotation vector,
q_out = exp(o_phi) (x) q) that takes up each injected correction at its tick, so the output does
not step there (o_r -= dr, o_v -= dv, exp(o_phi) <- exp(o_phi) (x) exp(-phi)), and decays as
exp(-t / tau) between them: the output converges to the filter without steps. The filter (its
state, covariance, NEES, NIS) does not see the offset.
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass
from typing import cast

import numpy as np
from numba import njit
from numpy.typing import NDArray

from acrv_gnc import sensor_specs as spec
from acrv_gnc.constants import EARTH_GM_M3_S2
from acrv_gnc.ins import InsState, StrapdownIns, strapdown_step
from acrv_gnc.quaternion import (
    dcm_from_quaternion,
    normalize,
    quaternion_from_rotation_vector,
    quaternion_multiply,
    rotation_vector_from_quaternion,
)

FloatArray = NDArray[np.float64]

N_STATES = 24
POSITION = slice(0, 3)
VELOCITY = slice(3, 6)
ATTITUDE = slice(6, 9)
ACCEL_BIAS = slice(9, 12)
GYRO_BIAS = slice(12, 15)
ACCEL_MATRIX = slice(15, 24)
#: GNSS history kept for latency compensation (navigation ticks)
HISTORY_TICKS = 100


@dataclass(frozen=True)
class NavFilterConfig:
    """What the filter assumes (1 sigma, SI; defaults: acrv_gnc.sensor_specs) and its initial
    uncertainty (the pre-entry state's, docs/navigation.md)."""

    gyro_bias_rad_s: float = spec.GYRO_BIAS_RAD_S
    gyro_bias_instability_rad_s: float = spec.GYRO_BIAS_INSTABILITY_RAD_S
    gyro_random_walk_rad_sqrt_s: float = spec.GYRO_ARW_RAD_SQRT_S
    gyro_scale_factor: float = spec.GYRO_SCALE_FACTOR
    gyro_misalignment_rad: float = spec.MISALIGNMENT_RAD
    accel_bias_m_s2: float = spec.ACCEL_BIAS_M_S2
    accel_bias_instability_m_s2: float = spec.ACCEL_BIAS_INSTABILITY_M_S2
    accel_random_walk_m_s_sqrt_s: float = spec.ACCEL_VRW_M_S_SQRT_S
    accel_scale_factor: float = spec.ACCEL_SCALE_FACTOR
    accel_misalignment_rad: float = spec.MISALIGNMENT_RAD
    bias_correlation_time_s: float = spec.BIAS_CORRELATION_TIME_S
    initial_position_sigma_m: float = 100.0
    initial_velocity_sigma_m_s: float = 0.1
    initial_attitude_sigma_rad: float = 1.0e-3
    innovation_gate_sigma: float = 5.0

    def initial_covariance(self) -> FloatArray:
        """P0 (24, 24), diagonal."""
        c = self
        diag = np.zeros(N_STATES)
        diag[POSITION] = c.initial_position_sigma_m**2
        diag[VELOCITY] = c.initial_velocity_sigma_m_s**2
        diag[ATTITUDE] = c.initial_attitude_sigma_rad**2
        diag[ACCEL_BIAS] = c.accel_bias_m_s2**2 + c.accel_bias_instability_m_s2**2
        diag[GYRO_BIAS] = c.gyro_bias_rad_s**2 + c.gyro_bias_instability_rad_s**2
        k = np.full((3, 3), c.accel_misalignment_rad**2)
        np.fill_diagonal(k, c.accel_scale_factor**2)
        diag[ACCEL_MATRIX] = k.ravel()
        return np.diag(diag)


@dataclass(frozen=True)
class GnssMeasurement:
    """A GNSS fix as the filter takes it: epoch (s), ECI position / inertial velocity (N, 3),
    per-vehicle validity (N,), 1-sigma noise per axis."""

    epoch_s: float
    position_eci_m: FloatArray
    velocity_eci_m_s: FloatArray
    valid: NDArray[np.bool_]
    position_sigma_m: float
    velocity_sigma_m_s: float


@dataclass(frozen=True)
class FilterReport:
    """After a tick: the largest innovation test ratio of the fix used this tick (0 if none),
    whether a fix was used, rejected, the error-state standard deviations (N, 24) and the
    normalised innovation squared nu^T S^-1 nu of the fix (6 degrees of freedom; 0 if none)."""

    test_ratio: FloatArray
    fix_used: NDArray[np.bool_]
    fix_rejected: NDArray[np.bool_]
    sigma: FloatArray
    nis: FloatArray


def gravity_gradient(r_eci: FloatArray) -> FloatArray:
    """Point-mass gravity gradient dg/dr (N, 3, 3) [1/s^2]: GM / r^3 (3 u u^T - I)."""
    radius = np.linalg.norm(r_eci, axis=-1)
    u = r_eci / radius[:, None]
    scale = EARTH_GM_M3_S2 / radius**3
    return cast(
        FloatArray, scale[:, None, None] * (3.0 * np.einsum("ni,nj->nij", u, u) - np.eye(3))
    )


@njit(cache=True, inline="always")
def _f_times(x, row, gradient, skew, rotation, f, y, out_row):  # type: ignore[no-untyped-def]
    """y[out_row, 0:9] = (F x)[0:9] for the 24-vector x = x[row, :] (module docstring: F's rows
    9-23 are zero; its 66 non-zeros are I, G, -[a x], -R, -R (. f) and -R). gradient, skew,
    rotation (3, 3): G, [a x], R; f (3,) the measured specific force, body."""
    m0 = x[row, 9] + f[0] * x[row, 15] + f[1] * x[row, 16] + f[2] * x[row, 17]
    m1 = x[row, 10] + f[0] * x[row, 18] + f[1] * x[row, 19] + f[2] * x[row, 20]
    m2 = x[row, 11] + f[0] * x[row, 21] + f[1] * x[row, 22] + f[2] * x[row, 23]
    for i in range(3):
        y[out_row, i] = x[row, 3 + i]
        y[out_row, 3 + i] = (
            (gradient[i, 0] * x[row, 0] + gradient[i, 1] * x[row, 1] + gradient[i, 2] * x[row, 2])
            - (skew[i, 0] * x[row, 6] + skew[i, 1] * x[row, 7] + skew[i, 2] * x[row, 8])
            - (rotation[i, 0] * m0 + rotation[i, 1] * m1 + rotation[i, 2] * m2)
        )
        y[out_row, 6 + i] = -(
            rotation[i, 0] * x[row, 12] + rotation[i, 1] * x[row, 13] + rotation[i, 2] * x[row, 14]
        )


@njit(cache=True, inline="always")
def _propagate_covariance(p, n, rotation, a_eci, f_body, r_eci, t, q, fp, fpt, fpf):  # type: ignore[no-untyped-def]
    """P <- Phi P Phi^T + diag(q) of vehicle n in place, Phi = I + F t (module docstring), as
    P + (F P + P F^T) t + F P F^T t^2 + diag(q) on F's sparse structure: p (N, 24, 24);
    rotation (3, 3) body -> ECI; a_eci (3,) specific force in ECI and f_body (3,) measured
    specific force in body axes [m/s^2]; r_eci (3,) [m]; t [s]; q (24,); fp (9, 24),
    fpt (24, 9), fpf (9, 9) scratch."""
    pn = p[n]
    x, y, z = r_eci[0], r_eci[1], r_eci[2]
    radius = math.sqrt(x * x + y * y + z * z)
    u = (x / radius, y / radius, z / radius)
    gm = EARTH_GM_M3_S2 / radius**3
    gradient = np.empty((3, 3))
    skew = np.zeros((3, 3))
    for i in range(3):
        for j in range(3):
            eye = 1.0 if i == j else 0.0
            gradient[i, j] = gm * (3.0 * u[i] * u[j] - eye)
    skew[0, 1], skew[0, 2] = -a_eci[2], a_eci[1]
    skew[1, 0], skew[1, 2] = a_eci[2], -a_eci[0]
    skew[2, 0], skew[2, 1] = -a_eci[1], a_eci[0]
    # (F P)[0:9, :] (the other rows are zero): fpt[c] = F P[c, :] (P symmetric), fp its transpose
    for c in range(N_STATES):
        _f_times(pn, c, gradient, skew, rotation, f_body, fpt, c)
    for a in range(9):
        for c in range(N_STATES):
            fp[a, c] = fpt[c, a]
    # (F P F^T)[0:9, 0:9] = (F P) F^T, row by row
    for a in range(9):
        _f_times(fp, a, gradient, skew, rotation, f_body, fpf, a)
    t2 = t * t
    for a in range(N_STATES):
        for b in range(a, N_STATES):
            value = pn[a, b]
            if a < 9:
                value += fp[a, b] * t
            if b < 9:
                value += fp[b, a] * t
                if a < 9:
                    value += fpf[a, b] * t2
            if a == b:
                value += q[a]
            pn[a, b] = value
            pn[b, a] = value


@njit(cache=True)
def propagate_kernel(  # type: ignore[no-untyped-def]
    r, v, q, theta, dv, dt, previous_theta, previous_dv, first, compensation,
    gyro_bias, accel_bias, accel_matrix, p, psd, gyro_geometry,
    angular_velocity, specific_force_body, sigma,
):  # fmt: skip
    """One navigation tick of every vehicle (module docstring), in place: the S IMU samples
    theta, dv (N, S, 3) [rad, m/s, body] over dt (S,) [s] corrected with the estimated biases
    gyro_bias, accel_bias (N, 3) and accelerometer matrix K (N, 3, 3), integrated by the
    strapdown (acrv_gnc.ins.strapdown_step) into r, v (N, 3), q (N, 4) with its previous_theta,
    previous_dv (N, 3) (first: no sample yet); the covariance p (N, 24, 24) propagated over the
    tick with R at its start, the mean ECI specific force, the mean measured body specific force
    and r at its end, Q = diag(psd) T (psd (24,), the attitude's plus gyro_geometry times the sum
    of the squared angle increments). Writes angular_velocity (N, 3), the last corrected sample's
    rate [rad/s], specific_force_body (N, 3), the corrected mean [m/s^2], and sigma (N, 24), the
    error-state standard deviations. Returns the tick's length [s]."""
    n_samples = dt.shape[0]
    total = 0.0
    for s in range(n_samples):
        total += dt[s]
    rotation = np.empty((3, 3))
    theta_c = np.empty(3)
    dv_c = np.empty(3)
    f_meas = np.empty(3)
    a_eci = np.empty(3)
    noise = np.empty(N_STATES)
    fp = np.empty((9, N_STATES))
    fpt = np.empty((N_STATES, 9))
    fpf = np.empty((9, 9))
    sum_dv = np.empty(3)
    sum_eci = np.empty(3)
    for n in range(r.shape[0]):
        # R(q) at the tick's start, q normalised first (acrv_gnc.quaternion.dcm_from_quaternion)
        norm = math.sqrt(q[n, 0] ** 2 + q[n, 1] ** 2 + q[n, 2] ** 2 + q[n, 3] ** 2)
        qx, qy, qz, qw = q[n, 0] / norm, q[n, 1] / norm, q[n, 2] / norm, q[n, 3] / norm
        rotation[0, 0] = 1.0 - 2.0 * (qy * qy + qz * qz)
        rotation[0, 1] = 2.0 * (qx * qy - qw * qz)
        rotation[0, 2] = 2.0 * (qx * qz + qw * qy)
        rotation[1, 0] = 2.0 * (qx * qy + qw * qz)
        rotation[1, 1] = 1.0 - 2.0 * (qx * qx + qz * qz)
        rotation[1, 2] = 2.0 * (qy * qz - qw * qx)
        rotation[2, 0] = 2.0 * (qx * qz - qw * qy)
        rotation[2, 1] = 2.0 * (qy * qz + qw * qx)
        rotation[2, 2] = 1.0 - 2.0 * (qx * qx + qy * qy)
        sum_dv[:] = 0.0
        sum_eci[:] = 0.0
        sum_theta_sq = 0.0
        for s in range(n_samples):
            h = dt[s]
            for i in range(3):
                theta_c[i] = theta[n, s, i] - gyro_bias[n, i] * h
                dv_c[i] = (
                    dv[n, s, i]
                    - (
                        accel_matrix[n, i, 0] * dv[n, s, 0]
                        + accel_matrix[n, i, 1] * dv[n, s, 1]
                        + accel_matrix[n, i, 2] * dv[n, s, 2]
                    )
                    - accel_bias[n, i] * h
                )
            if first and s == 0:
                wx, wy, wz = strapdown_step(r, v, q, n, theta_c, dv_c, theta_c, dv_c, h,
                                            compensation)  # fmt: skip
            else:
                wx, wy, wz = strapdown_step(r, v, q, n, theta_c, dv_c, previous_theta[n],
                                            previous_dv[n], h, compensation)  # fmt: skip
            sum_eci[0] += wx
            sum_eci[1] += wy
            sum_eci[2] += wz
            for i in range(3):
                previous_theta[n, i] = theta_c[i]
                previous_dv[n, i] = dv_c[i]
                sum_dv[i] += dv[n, s, i]
                sum_theta_sq += theta[n, s, i] * theta[n, s, i]
                angular_velocity[n, i] = theta_c[i] / h
        for i in range(3):
            f_meas[i] = sum_dv[i] / total
            a_eci[i] = sum_eci[i] / total
        for i in range(3):
            specific_force_body[n, i] = (
                f_meas[i]
                - (
                    accel_matrix[n, i, 0] * f_meas[0]
                    + accel_matrix[n, i, 1] * f_meas[1]
                    + accel_matrix[n, i, 2] * f_meas[2]
                )
                - accel_bias[n, i]
            )
        for i in range(N_STATES):
            noise[i] = psd[i] * total
        for i in range(6, 9):
            noise[i] += gyro_geometry * sum_theta_sq
        _propagate_covariance(p, n, rotation, a_eci, f_meas, r[n], total, noise, fp, fpt, fpf)
        for i in range(N_STATES):
            sigma[n, i] = math.sqrt(max(p[n, i, i], 0.0))
    return total


def uplinked_state(
    position_eci: FloatArray, velocity_eci: FloatArray, orientation: FloatArray, error: FloatArray
) -> InsState:
    """The pre-entry state the navigation starts from: truth (N, k) plus the initial navigation
    error (N, 9): position m, velocity m/s (ECI), attitude rad (body-axis rotation, q (x) exp)."""
    e = np.asarray(error, dtype=np.float64).reshape(-1, 9)
    q = quaternion_multiply(
        np.asarray(orientation, dtype=np.float64).reshape(-1, 4),
        quaternion_from_rotation_vector(e[:, 6:9]),
    )
    return InsState(
        np.asarray(position_eci, dtype=np.float64).reshape(-1, 3) + e[:, 0:3],
        np.asarray(velocity_eci, dtype=np.float64).reshape(-1, 3) + e[:, 3:6],
        normalize(q),
    )


class OutputSmoother:
    """The offset between the published navigation output and the filter (module docstring) of
    N vehicles, time constant tau = time_constant_s > 0 [s].

    smoother.advance(time_s)              # decay to this tick: offset *= exp(-(t - t_last) / tau)
    smoother.absorb(dx)                   # the correction (N, >= 9) injected this tick
    r, v, q = smoother.apply(r, v, q)     # the output of the filter state (r, v, q)
    """

    def __init__(self, n: int, time_constant_s: float, time_s: float) -> None:
        if not time_constant_s > 0.0:
            msg = f"OutputSmoother: time_constant_s = {time_constant_s!r}: must be > 0"
            raise ValueError(msg)
        self.time_constant_s = float(time_constant_s)
        self.time_s = float(time_s)
        self.position_m = np.zeros((n, 3))
        self.velocity_m_s = np.zeros((n, 3))
        self.attitude_rad = np.zeros((n, 3))

    def advance(self, time_s: float) -> None:
        """Decay the offset from its last time to time_s (no change if time_s is not later)."""
        elapsed = float(time_s) - self.time_s
        if elapsed <= 0.0:
            return
        factor = math.exp(-elapsed / self.time_constant_s)
        self.position_m = factor * self.position_m
        self.velocity_m_s = factor * self.velocity_m_s
        self.attitude_rad = factor * self.attitude_rad
        self.time_s = float(time_s)

    def absorb(self, dx: FloatArray, fixed: NDArray[np.bool_] | None = None) -> None:
        """Take up the correction dx (N, >= 9; dr, dv, phi as in the error state) injected into
        the filter, so that the output is the same before and after the injection; rows whose
        `fixed` is false (no correction) keep their offset bit for bit."""
        self.position_m = self.position_m - dx[:, POSITION]
        self.velocity_m_s = self.velocity_m_s - dx[:, VELOCITY]
        composed = rotation_vector_from_quaternion(
            quaternion_multiply(
                quaternion_from_rotation_vector(self.attitude_rad),
                quaternion_from_rotation_vector(-dx[:, ATTITUDE]),
            )
        )
        if fixed is None:
            self.attitude_rad = composed
        else:
            self.attitude_rad = np.where(np.asarray(fixed)[:, None], composed, self.attitude_rad)

    def apply(
        self, position_eci: FloatArray, velocity_eci: FloatArray, orientation: FloatArray
    ) -> tuple[FloatArray, FloatArray, FloatArray]:
        """The output (N, 3), (N, 3), (N, 4) of the filter state: r + o_r, v + o_v,
        exp(o_phi) (x) q."""
        q = quaternion_multiply(quaternion_from_rotation_vector(self.attitude_rad), orientation)
        return position_eci + self.position_m, velocity_eci + self.velocity_m_s, normalize(q)


class InsGnssNavigator:
    """Strapdown INS + error-state EKF for N vehicles (module docstring).

    navigator = InsGnssNavigator(config, initial_state, time_s)
    navigator.propagate(samples)          # [(delta_theta (N, 3), delta_v (N, 3), dt), ...]
    report = navigator.update(fix)        # GnssMeasurement or None
    r, v, q = navigator.output()          # the published state (smoothed if tau > 0)

    output_smoothing_time_s: tau of the output's offset (OutputSmoother); 0: the output is the
    filter's state.
    """

    def __init__(
        self,
        config: NavFilterConfig,
        initial: InsState,
        time_s: float,
        output_smoothing_time_s: float = 0.0,
    ) -> None:
        self.config = config
        n = initial.position_eci.shape[0]
        self.smoother = (
            OutputSmoother(n, output_smoothing_time_s, time_s)
            if output_smoothing_time_s > 0.0
            else None
        )
        self.ins = StrapdownIns(initial)
        self.covariance = np.tile(config.initial_covariance(), (n, 1, 1))
        self.accel_bias = np.zeros((n, 3))
        self.gyro_bias = np.zeros((n, 3))
        self.accel_matrix = np.zeros((n, 3, 3))
        self.time_s = float(time_s)
        self.angular_velocity = np.zeros((n, 3))
        self.specific_force_body = np.zeros((n, 3))
        self._history: deque[tuple[float, FloatArray, FloatArray]] = deque(maxlen=HISTORY_TICKS)
        self._remember()
        c = config
        tau = c.bias_correlation_time_s
        self._psd = np.zeros(N_STATES)  # Q = diag(psd) T (module docstring)
        self._psd[VELOCITY] = c.accel_random_walk_m_s_sqrt_s**2
        self._psd[ATTITUDE] = c.gyro_random_walk_rad_sqrt_s**2
        self._psd[ACCEL_BIAS] = 2.0 * c.accel_bias_instability_m_s2**2 / tau
        self._psd[GYRO_BIAS] = 2.0 * c.gyro_bias_instability_rad_s**2 / tau
        self._gyro_geometry = c.gyro_scale_factor**2 + 2.0 * c.gyro_misalignment_rad**2
        self._sigma = self.sigma()

    @property
    def batch_size(self) -> int:
        return int(self.covariance.shape[0])

    def _remember(self) -> None:
        s = self.ins.state
        self._history.append((self.time_s, s.position_eci.copy(), s.velocity_eci.copy()))

    def propagate(self, samples: list[tuple[FloatArray, FloatArray, float]]) -> None:
        """Integrate the IMU samples of one navigation tick and propagate the covariance."""
        if not samples:
            return
        n = self.batch_size
        theta = np.stack([np.asarray(x[0], dtype=np.float64).reshape(n, 3) for x in samples], 1)
        dv = np.stack([np.asarray(x[1], dtype=np.float64).reshape(n, 3) for x in samples], 1)
        dt = np.array([x[2] for x in samples], dtype=np.float64)
        ins, s = self.ins, self.ins.state
        self.time_s += propagate_kernel(
            s.position_eci, s.velocity_eci, s.orientation, theta, dv, dt, ins.previous_theta,
            ins.previous_dv, ins.first, ins.compensation, self.gyro_bias, self.accel_bias,
            self.accel_matrix, self.covariance, self._psd, self._gyro_geometry,
            self.angular_velocity, self.specific_force_body, self._sigma,
        )  # fmt: skip
        ins.first = False
        self._remember()

    def _state_at(self, epoch_s: float) -> tuple[FloatArray, FloatArray]:
        """The stored INS position and velocity at the tick nearest to epoch_s."""
        times = np.array([h[0] for h in self._history])
        i = int(np.argmin(np.abs(times - epoch_s)))
        return self._history[i][1], self._history[i][2]

    def update(self, fix: GnssMeasurement | None) -> FilterReport:
        """Fuse a GNSS fix (None: no fix this tick); the report of this tick."""
        n = self.batch_size
        zero = np.zeros(n)
        none = np.zeros(n, dtype=bool)
        if self.smoother is not None:
            self.smoother.advance(self.time_s)
        if fix is None or not np.any(fix.valid):
            return FilterReport(zero, none, none, self._sigma.copy(), zero)
        r_then, v_then = self._state_at(fix.epoch_s)
        innovation = np.concatenate(
            [np.asarray(fix.position_eci_m) - r_then, np.asarray(fix.velocity_eci_m_s) - v_then],
            axis=-1,
        ).reshape(n, 6)
        noise = np.repeat([fix.position_sigma_m**2, fix.velocity_sigma_m_s**2], 3)
        h = np.zeros((6, N_STATES))
        h[0:3, POSITION] = np.eye(3)
        h[3:6, VELOCITY] = np.eye(3)
        p = self.covariance
        s = h @ p @ h.T + np.diag(noise)  # (N, 6, 6)
        s_diag = np.einsum("nii->ni", s)
        ratio = innovation**2 / (self.config.innovation_gate_sigma**2 * s_diag)
        worst = ratio.max(axis=-1)
        valid = np.asarray(fix.valid, dtype=bool).reshape(n)
        accept = valid & (worst <= 1.0)
        inverse = np.linalg.inv(s)
        nis = np.einsum("ni,nij,nj->n", innovation, inverse, innovation)
        gain = p @ h.T @ inverse  # (N, 24, 6)
        dx = np.einsum("nij,nj->ni", gain, innovation)
        dx = np.where(accept[:, None], dx, 0.0)
        ikh = np.eye(N_STATES) - gain @ h
        p_new = ikh @ p @ np.transpose(ikh, (0, 2, 1)) + gain @ np.diag(noise) @ np.transpose(
            gain, (0, 2, 1)
        )
        self.covariance = np.where(
            accept[:, None, None], 0.5 * (p_new + np.transpose(p_new, (0, 2, 1))), p
        )
        self._inject(dx, valid)
        self._sigma = self.sigma()
        return FilterReport(
            np.where(valid, worst, 0.0), accept, valid & ~accept, self._sigma.copy(),
            np.where(valid, nis, 0.0),
        )  # fmt: skip

    def _inject(self, dx: FloatArray, fixed: NDArray[np.bool_]) -> None:
        """Inject the error state dx (N, 24) into the nominal state; the orientation of the
        vehicles without a valid fix (fixed false) is left as it is, not re-normalised, as
        when no vehicle has a fix (and so is their output offset)."""
        if self.smoother is not None:
            self.smoother.absorb(dx, fixed)
        s = self.ins.state
        s.position_eci = s.position_eci + dx[:, POSITION]
        s.velocity_eci = s.velocity_eci + dx[:, VELOCITY]
        corrected = normalize(
            quaternion_multiply(quaternion_from_rotation_vector(dx[:, ATTITUDE]), s.orientation)
        )
        s.orientation = np.where(fixed[:, None], corrected, s.orientation)
        self.accel_bias = self.accel_bias + dx[:, ACCEL_BIAS]
        self.gyro_bias = self.gyro_bias + dx[:, GYRO_BIAS]
        self.accel_matrix = self.accel_matrix + dx[:, ACCEL_MATRIX].reshape(-1, 3, 3)

    def output(self) -> tuple[FloatArray, FloatArray, FloatArray]:
        """The published position (N, 3) m, velocity (N, 3) m/s (ECI) and attitude (N, 4): the
        filter's state, plus the smoother's offset if output_smoothing_time_s > 0."""
        s = self.ins.state
        if self.smoother is None:
            return s.position_eci, s.velocity_eci, s.orientation
        self.smoother.advance(self.time_s)
        return self.smoother.apply(s.position_eci, s.velocity_eci, s.orientation)

    def sigma(self) -> FloatArray:
        """Error-state standard deviations (N, 24)."""
        return cast(FloatArray, np.sqrt(np.maximum(np.einsum("nii->ni", self.covariance), 0.0)))

    def attitude_error(self, true_orientation: FloatArray) -> FloatArray:
        """phi (N, 3) [rad, ECI] with R_true = exp(phi) R_est (for consistency checks)."""
        r_true = dcm_from_quaternion(true_orientation)
        r_est = dcm_from_quaternion(self.ins.state.orientation)
        d = r_true @ np.transpose(r_est, (0, 2, 1))
        return 0.5 * np.stack(
            [d[:, 2, 1] - d[:, 1, 2], d[:, 0, 2] - d[:, 2, 0], d[:, 1, 0] - d[:, 0, 1]], axis=-1
        )
