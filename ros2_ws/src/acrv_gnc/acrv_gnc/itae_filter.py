"""ITAE bank-angle smoothing filter F(s) = 1/(36 s^2 + 8.484 s + 1) (paper Eq. 46).

Second-order ITAE prototype with omega_n = 1/6 rad/s and zeta = 8.484/(2*6) = 0.707; 10-90 % rise
time 12.9 s (the paper's "12-s rise time"), 4.3 % overshoot, unit DC gain.

Discretisation: exact zero-order-hold equivalent of the state-space form
    x = (sigma_f, dsigma_f/dt),  dx/dt = A x + B u,  A = [[0, 1], [-a0/a2, -a1/a2]], B = [0, b0/a2]
so x_{k+1} = Ad x_k + Bd u_k with [Ad Bd; 0 I] = expm([[A, B], [0, 0]] dt), computed once.
``step(u_k)`` returns the filter state at t_k (exact samples of the continuous filter driven by the
zero-order-held command) and then advances the state to t_{k+1}. The acceleration output is the
continuous d2sigma_f/dt2 at t_k+ (it has direct feed-through of u_k).
The filter is linear on the raw command: the caller supplies a continuous (unwrapped) bank angle.

The configuration also holds the second stage of the bank command shaping, the rate and
acceleration limits of :mod:`acrv_gnc.bank_manoeuvre` (not part of the paper; ``manoeuvre_limits:
false`` gives the paper's F(s) alone).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.linalg import expm

from acrv_gnc.bank_manoeuvre import (
    DEFAULT_AUTHORITY_FRACTION,
    DEFAULT_ONSET_FRACTION,
    NOMINAL_BANK_ACCELERATION_LIMIT_RAD_S2,
    NOMINAL_BANK_RATE_LIMIT_RAD_S,
    NOMINAL_ONSET_ACCELERATION_LIMIT_RAD_S2,
)

FloatArray = NDArray[np.float64]

__all__ = ["ItaeFilter", "ItaeFilterConfig", "ItaeFilterOutput"]


@dataclass(frozen=True)
class ItaeFilterConfig:
    """F(s) = b0 / (a2 s^2 + a1 s + a0); defaults = paper Eq. 46 at 50 Hz.

    a2 (s^2), a1 (s), a0 (-), b0 (-): transfer-function coefficients. rate_hz: step rate (Hz).
    manoeuvre_limits: follow the F(s) output with the rate/acceleration-limited follower
        (acrv_gnc.bank_manoeuvre); false = the paper (F(s) only).
    bank_rate_limit_rad_s, bank_acceleration_limit_rad_s2: its limits; defaults from E, J0 and
        alpha = 160 deg with half the torque amplitude (bank_manoeuvre_limits).
    modulator_onset_limit: also bound the acceleration by the modulator-onset limit of the
        nominal E, c, H2, eps = 0.005, J0 and alpha = 160 deg (bank_manoeuvre.
        onset_acceleration_limit, 0.0166 rad/s^2) before the final phase, so the attitude
        command stays within E while the modulator switches a reversal's torque sign; false =
        the mean-torque bound alone.
    axis_limits: evaluate the rate and acceleration limits (and with modulator_onset_limit the
        onset limit) at each guidance tick's commanded alpha and beta, the axis the bank turns
        about, with the flight software's E, c, H2, eps and J0 (bank_manoeuvre.
        axis_manoeuvre_limits); bank_rate_limit_rad_s and bank_acceleration_limit_rad_s2 are then
        not used. false = the limits at alpha = 160 deg.
    authority_fraction, onset_fraction: with axis_limits, the share of E the mean-torque bounds
        and the onset limit plan with (-, in (0, 1]).
    alpha_ramp_lead: with a trim schedule, F(s) is given the law's alpha extrapolated by its
        ramp lag a1/a0 (8.48 s) along the change over the last guidance period, so the shaped
        alpha follows a schedule that ramps with Mach without that lag; false = the law's alpha.
    """

    a2: float = 36.0
    a1: float = 8.484
    a0: float = 1.0
    b0: float = 1.0
    rate_hz: float = 50.0
    manoeuvre_limits: bool = True
    bank_rate_limit_rad_s: float = NOMINAL_BANK_RATE_LIMIT_RAD_S
    bank_acceleration_limit_rad_s2: float = NOMINAL_BANK_ACCELERATION_LIMIT_RAD_S2
    modulator_onset_limit: bool = False
    axis_limits: bool = False
    authority_fraction: float = DEFAULT_AUTHORITY_FRACTION
    onset_fraction: float = DEFAULT_ONSET_FRACTION
    alpha_ramp_lead: bool = False

    def __post_init__(self) -> None:
        for key in (
            "a2",
            "a1",
            "a0",
            "rate_hz",
            "bank_rate_limit_rad_s",
            "bank_acceleration_limit_rad_s2",
        ):
            value = getattr(self, key)
            if not np.isfinite(value) or value <= 0.0:
                raise ValueError(
                    f"ItaeFilterConfig.{key} = {value!r}: must be finite and > 0 "
                    "(a stable second-order low-pass needs a2, a1, a0 > 0)"
                )
        for key in ("authority_fraction", "onset_fraction"):
            value = getattr(self, key)
            if not (0.0 < value <= 1.0):
                raise ValueError(f"ItaeFilterConfig.{key} = {value!r}: must be in (0, 1]")
        if not np.isfinite(self.b0):
            raise ValueError(f"ItaeFilterConfig.b0 = {self.b0!r}: must be finite")

    @property
    def acceleration_limit_rad_s2(self) -> float:
        """The manoeuvre limiter's acceleration bound (rad/s^2): the configured limit, and with
        modulator_onset_limit the onset limit if lower."""
        if self.modulator_onset_limit:
            return min(self.bank_acceleration_limit_rad_s2, NOMINAL_ONSET_ACCELERATION_LIMIT_RAD_S2)
        return self.bank_acceleration_limit_rad_s2

    @property
    def ramp_lag_s(self) -> float:
        """Steady lag of F(s) behind a ramp (s): a1/a0 (b0 = a0, unit DC gain)."""
        return self.a1 / self.a0

    @property
    def dt(self) -> float:
        """Step period (s)."""
        return 1.0 / self.rate_hz


@dataclass(frozen=True)
class ItaeFilterOutput:
    """Smoothed bank angle (rad), its rate (rad/s) and acceleration (rad/s^2), shape (...)."""

    bank_angle: FloatArray
    bank_angle_rate: FloatArray
    bank_angle_acceleration: FloatArray


class ItaeFilter:
    """Exact-ZOH discrete ITAE filter (Eq. 46), batch over any leading shape of the command."""

    def __init__(self, config: ItaeFilterConfig | None = None) -> None:
        self.config = config if config is not None else ItaeFilterConfig()
        c = self.config
        self.A = np.array([[0.0, 1.0], [-c.a0 / c.a2, -c.a1 / c.a2]])
        self.B = np.array([0.0, c.b0 / c.a2])
        augmented = np.zeros((3, 3))
        augmented[:2, :2] = self.A
        augmented[:2, 2] = self.B
        phi = expm(augmented * c.dt)
        self.Ad: FloatArray = phi[:2, :2]
        self.Bd: FloatArray = phi[:2, 2]
        self._state: FloatArray | None = None  # (..., 2): (bank_angle, bank_angle_rate)

    @property
    def initialized(self) -> bool:
        return self._state is not None

    def reset(self, bank_angle: ArrayLike | None = None) -> None:
        """Forget the state; with ``bank_angle`` (rad), rest there (output = input, zero rate)."""
        if bank_angle is None:
            self._state = None
            return
        value = np.asarray(bank_angle, dtype=np.float64)
        dc_gain = self.config.b0 / self.config.a0
        self._state = np.stack([dc_gain * value, np.zeros_like(value)], axis=-1)

    def step(self, bank_angle_command: ArrayLike) -> ItaeFilterOutput:
        """Advance one period with the command held (ZOH); returns the smoothed values at t_k.

        On the first call the filter starts at rest on the command (no start-up transient).
        """
        u = np.asarray(bank_angle_command, dtype=np.float64)
        if self._state is None:
            self.reset(u)
        assert self._state is not None
        # Written out per element, not as a matrix product: numpy's matmul of a (n, 2) batch may
        # round differently from that of one vehicle's (2,) state, and a case must fly the same
        # bits alone and in a batch.
        x0, x1 = self._state[..., 0], self._state[..., 1]
        A, B, Ad, Bd = self.A, self.B, self.Ad, self.Bd
        out = ItaeFilterOutput(
            bank_angle=x0.copy(),
            bank_angle_rate=x1.copy(),
            bank_angle_acceleration=x0 * A[1, 0] + x1 * A[1, 1] + B[1] * u,
        )
        self._state = np.stack(
            [x0 * Ad[0, 0] + x1 * Ad[0, 1] + Bd[0] * u, x0 * Ad[1, 0] + x1 * Ad[1, 1] + Bd[1] * u],
            axis=-1,
        )
        return out
