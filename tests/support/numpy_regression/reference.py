"""Reference attitude generator (paper Eq. 1-4, 40-44, 47), batch over a leading vehicle axis.

Commanded (alpha, beta, sigma) + navigation state -> E = body-from-ECI through the local, wind and
body frames (``acrv_gnc.frames``: Eq. 2/3 re-derived for Z-north ECI, Eq. 1, Eq. 4) -> q_hat by
Eq. 40-43 (Shepperd's robust form, so nothing breaks where |q4| is small) with the sign of Eq. 40
chosen continuous with the previous q_hat at every step (no jump through a 180 deg roll reversal
or when q4 crosses zero). The first sign is put on the hemisphere of a measured attitude if one is
given, else q4 >= 0.

dq_hat/dt comes from the high-pass filter H(s) = a s/(s + a), a = 100 rad/s (Eq. 47), applied to
each sign-continuous component of q_hat, and w_hat = 2 Omega(q_hat)^T dq_hat/dt (Eq. 44 with the
dot that the printed equation lost).

Discretisation of H(s) at the node rate (a T = 2 at 50 Hz, so a naive forward-Euler form would be
at its stability limit and the matched-pole-zero one badly biased):
* ``"ramp_invariant"`` (default): first-order-hold equivalent, exact for piecewise-linear input,
      y_k = p y_{k-1} + ((1 - p)/T) (x_k - x_{k-1}),  p = exp(-a T).
  Stable and non-oscillating at every rate (0 < p < 1), exact derivative of a ramp (unit DC gain
  of the derivative). Effective lag on a smooth signal L = T/2 + p T/(1 - p): 13.1 ms at 50 Hz
  (continuous H: 1/a = 10 ms). At 50 Hz the transient decays by e^-2 per step.
* ``"tustin"``: bilinear, p = (2 - a T)/(2 + a T), gain 2a/(2 + a T). At exactly a T = 2 (50 Hz)
  p = 0 and it degenerates to the backward difference (x_k - x_{k-1})/T (lag T/2 = 10 ms); for
  a T > 2 (rates below 50 Hz) its pole turns negative and the estimate rings, hence not default.
The filter starts on the first sample with x_{-1} = x_0 and zero output (no start-up spike).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from support.numpy_regression.frames import body_from_eci_matrix, flight_path_state
from support.numpy_regression.quaternion import (
    omega_transpose_times,
    quaternion_from_E,
    same_hemisphere,
)

FloatArray = NDArray[np.float64]

__all__ = ["ReferenceConfig", "ReferenceGenerator", "ReferenceOutput"]


# Configuration and output records were not rewritten for speed: shared with the
# product; only the algorithm below is the old numpy code.
from acrv_gnc.reference import (  # noqa: E402
    ReferenceConfig,
    ReferenceOutput,
)


class ReferenceGenerator:
    """Eq. 40-44 reference generator with the Eq. 47 high-pass rate estimate."""

    def __init__(self, config: ReferenceConfig | None = None) -> None:
        self.config = config if config is not None else ReferenceConfig()
        self._pole, self._gain = self.config.filter_coefficients()
        self._previous_q: FloatArray | None = None
        self._rate: FloatArray | None = None

    def reset(self) -> None:
        """Forget the sign history and the filter state (next step is a first sample)."""
        self._previous_q = None
        self._rate = None

    def step(
        self,
        angle_of_attack_rad: ArrayLike,
        sideslip_rad: ArrayLike,
        bank_angle_rad: ArrayLike,
        position_eci: ArrayLike,
        velocity_eci: ArrayLike,
        time_s: ArrayLike,
        measured_orientation: ArrayLike | None = None,
    ) -> ReferenceOutput:
        """One node tick. Angles (rad), position (m), inertial velocity (m/s) in ECI, time (s).

        measured_orientation (..., 4): used only on the first sample, to put q_hat on the same
        hemisphere as the vehicle's attitude.
        """
        speed, gamma, psi = flight_path_state(position_eci, velocity_eci, time_s)
        E = body_from_eci_matrix(
            angle_of_attack_rad, sideslip_rad, bank_angle_rad, gamma, psi, position_eci, time_s
        )
        if self._previous_q is None:
            q_hat = quaternion_from_E(E, measured_orientation)
            self._rate = np.zeros_like(q_hat)
        else:
            q_hat = same_hemisphere(quaternion_from_E(E), self._previous_q)
            if q_hat.shape != self._previous_q.shape:
                raise ValueError(
                    f"batch shape changed from {self._previous_q.shape[:-1]} to "
                    f"{q_hat.shape[:-1]}; call reset()"
                )
            assert self._rate is not None
            self._rate = self._pole * self._rate + self._gain * (q_hat - self._previous_q)
        self._previous_q = q_hat
        w_hat = 2.0 * omega_transpose_times(q_hat, self._rate)  # Eq. 44
        return ReferenceOutput(
            orientation=q_hat,
            angular_velocity=w_hat,
            orientation_rate=self._rate,
            body_from_eci=E,
            speed_relative_m_s=speed,
            flight_path_angle_rad=gamma,
            heading_rad=psi,
        )
