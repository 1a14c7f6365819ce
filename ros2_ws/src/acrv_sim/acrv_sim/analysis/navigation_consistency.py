"""Navigation error and filter consistency of flights in the ins_gnss mode (streamed per tick).

Per vehicle, over its control ticks (acrv_gnc.nav_filter's error state and covariance):

* NEES of position and velocity, e^T P^-1 e with e = truth - estimate (ECI position m, inertial
  velocity m/s) and P the filter's 6 x 6 block of those states, averaged over the vehicle's
  control ticks: a consistent filter has E[NEES] = 6 (chi-square, 6 degrees of freedom).
* NIS of the GNSS fixes, nu^T S^-1 nu (position and velocity innovation, 6 degrees of freedom),
  averaged over the fixes the filter was given while the receiver had lock (used or rejected).
* At its last control tick (the end altitude, 7 km): the navigation error, estimate minus truth,
  as norms (position m, velocity m/s, attitude deg: the angle of the rotation from the estimate
  to the truth), and the filter's own 1-sigma norms (root of the sum of the per-axis variances).

Campaign bounds (Bar-Shalom, Li, Kirubarajan, "Estimation with Applications to Tracking and
Navigation", 2001, sec. 5.4.2): the mean over M independent runs of a chi-square(n) statistic
lies in [chi2.ppf(0.025, M n), chi2.ppf(0.975, M n)] / M with 95 % probability. Each case enters
with its flight average, whose spread is smaller than one sample's (its ticks are correlated, so
the exact spread is unknown); the bounds are therefore wide for a consistent filter and still
reject a covariance too small or too large by the factor the bounds' width allows.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from numpy.typing import NDArray

FloatArray = NDArray[np.float64]

#: case-table columns (NaN in the truth mode), in this order
NAVIGATION_KEYS = (
    "nav_position_error_m",
    "nav_velocity_error_m_s",
    "nav_attitude_error_deg",
    "nav_position_sigma_m",
    "nav_velocity_sigma_m_s",
    "nav_attitude_sigma_deg",
    "nav_nees_mean",
    "nav_nis_mean",
)
#: degrees of freedom of the NEES (position + velocity) and of the NIS (GNSS position + velocity)
NEES_DOF = 6
NIS_DOF = 6
#: two-sided probability of the campaign bounds
BOUND_PROBABILITY = 0.95


def quadratic_form(error: FloatArray, covariance: FloatArray) -> FloatArray:
    """e^T C^-1 e per row: error (N, n), covariance (N, n, n) -> (N,)."""
    solved = np.linalg.solve(covariance, error[..., None])[..., 0]
    return np.asarray(np.einsum("ni,ni->n", error, solved))


class NavigationConsistency:
    """Running NEES / NIS sums of N vehicles and their navigation error at the end."""

    def __init__(self, n: int) -> None:
        self.nees_sum = np.zeros(n)
        self.ticks = np.zeros(n, dtype=np.int64)
        self.nis_sum = np.zeros(n)
        self.fixes = np.zeros(n, dtype=np.int64)
        self.final = {key: np.full(n, math.nan) for key in NAVIGATION_KEYS[:6]}
        self._last: dict[str, FloatArray] = {}

    def tick(self, truth: dict[str, Any], navigator: Any, nis: FloatArray,
             fix_seen: NDArray[np.bool_], active: NDArray[np.bool_]) -> None:  # fmt: skip
        """One control tick: truth the plant outputs of the tick's step (batched), navigator the
        InsGnssNavigator after its tick, nis / fix_seen (N,) its report's NIS and whether a fix
        with lock was processed, active (N,) the vehicles still flying."""
        state = navigator.ins.state
        n = state.position_eci.shape[0]
        r_true = np.asarray(truth["position_eci"], dtype=np.float64).reshape(n, 3)
        v_true = np.asarray(truth["velocity_eci"], dtype=np.float64).reshape(n, 3)
        q_true = np.asarray(truth["orientation"], dtype=np.float64).reshape(n, 4)
        error = np.concatenate([r_true - state.position_eci, v_true - state.velocity_eci], 1)
        nees = quadratic_form(error, navigator.covariance[:, :6, :6])
        self.nees_sum += np.where(active, nees, 0.0)
        self.ticks += active
        counted = active & fix_seen
        self.nis_sum += np.where(counted, nis, 0.0)
        self.fixes += counted
        variance = np.einsum("nii->ni", navigator.covariance[:, :9, :9])
        self._last = {
            "nav_position_error_m": np.linalg.norm(error[:, 0:3], axis=1),
            "nav_velocity_error_m_s": np.linalg.norm(error[:, 3:6], axis=1),
            "nav_attitude_error_deg": np.degrees(
                np.linalg.norm(navigator.attitude_error(q_true), axis=1)
            ),
            "nav_position_sigma_m": np.sqrt(variance[:, 0:3].sum(axis=1)),
            "nav_velocity_sigma_m_s": np.sqrt(variance[:, 3:6].sum(axis=1)),
            "nav_attitude_sigma_deg": np.degrees(np.sqrt(variance[:, 6:9].sum(axis=1))),
        }

    def finish(self, i: int) -> None:
        """Vehicle i ended at the last tick: keep its navigation error there."""
        for key, values in self._last.items():
            self.final[key][i] = values[i]

    def row(self, i: int) -> dict[str, float]:
        """The case-table columns of vehicle i."""
        out = {key: float(values[i]) for key, values in self.final.items()}
        out["nav_nees_mean"] = (
            float(self.nees_sum[i] / self.ticks[i]) if self.ticks[i] else math.nan
        )
        out["nav_nis_mean"] = float(self.nis_sum[i] / self.fixes[i]) if self.fixes[i] else math.nan
        return out


def mean_bounds(
    cases: int, dof: int, probability: float = BOUND_PROBABILITY
) -> tuple[float, float]:
    """Two-sided `probability` interval of the mean of `cases` chi-square(dof) values."""
    from scipy.stats import chi2

    tail = 0.5 * (1.0 - probability)
    total = cases * dof
    return float(chi2.ppf(tail, total) / cases), float(chi2.ppf(1.0 - tail, total) / cases)


def navigation_statistics(columns: dict[str, FloatArray]) -> dict[str, Any] | None:
    """The campaign's navigation statistics from the case columns (NAVIGATION_KEYS), or None
    when no case flew the ins_gnss mode: the 3-sigma (3 x RMS over cases) of each error norm at
    the end and of the filter's 1-sigma norms there, and the campaign mean NEES / NIS with their
    chi-square bounds (module docstring)."""
    nees = np.asarray(columns["nav_nees_mean"], dtype=np.float64)
    flown = np.isfinite(nees)
    if not np.any(flown):
        return None

    def three_sigma(key: str) -> float:
        values = np.asarray(columns[key], dtype=np.float64)[flown]
        return float(3.0 * np.sqrt(np.mean(values**2)))

    out: dict[str, Any] = {"cases": int(np.sum(flown))}
    for what in ("position", "velocity", "attitude"):
        unit = {"position": "m", "velocity": "m_s", "attitude": "deg"}[what]
        out[f"{what}_error_3sigma_{unit}"] = three_sigma(f"nav_{what}_error_{unit}")
        out[f"{what}_filter_3sigma_{unit}"] = three_sigma(f"nav_{what}_sigma_{unit}")
    for name, dof in (("nees", NEES_DOF), ("nis", NIS_DOF)):
        values = np.asarray(columns[f"nav_{name}_mean"], dtype=np.float64)
        values = values[np.isfinite(values)]
        if values.size == 0:
            continue
        low, high = mean_bounds(int(values.size), dof)
        mean = float(np.mean(values))
        out[name] = {
            "dof": dof,
            "cases": int(values.size),
            "mean": mean,
            "bounds_95": [low, high],
            "inside": bool(low <= mean <= high),
        }
    return out
