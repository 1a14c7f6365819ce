"""Navigation error and filter consistency in campaigns (acrv_sim.analysis.navigation_consistency).

Independent truth: the chi-square distribution (scipy.stats.chi2) of the NEES e^T P^-1 e of a
Gaussian error e ~ N(0, P) and of the NIS of Gaussian innovations (Bar-Shalom, Li, Kirubarajan,
"Estimation with Applications to Tracking and Navigation", 2001, sec. 5.4.2): the mean over M
independent runs of a chi-square(n) value lies in [chi2.ppf(0.025, M n), chi2.ppf(0.975, M n)] / M
with 95 % probability.

The campaign test flies 100 dispersed cases of the default world (ins_gnss navigation) over the
first 60 s from the entry interface (GNSS-aided flight down to about 105 km, where the uplinked state's
error is corrected: the phase in which a filter's covariance is most often wrong). It is the
standard Monte Carlo consistency test of the filter, run on the campaign's own path (./acrv
montecarlo, cases.parquet, summary.json); the full flight, with the blackout, is in
docs/navigation.md from its command.
"""

from __future__ import annotations

import json
import types
from pathlib import Path

import numpy as np
import pytest
from scipy.stats import chi2

from acrv_sim.analysis.navigation_consistency import NavigationConsistency, navigation_statistics

CASES = 100
DOF = 6


def _bounds(cases: int) -> tuple[float, float]:
    return chi2.ppf(0.025, cases * DOF) / cases, chi2.ppf(0.975, cases * DOF) / cases


class _Navigator:
    """What NavigationConsistency reads of an InsGnssNavigator: a state, a covariance."""

    def __init__(self, r: np.ndarray, v: np.ndarray, q: np.ndarray, p: np.ndarray) -> None:
        self.ins = types.SimpleNamespace(
            state=types.SimpleNamespace(position_eci=r, velocity_eci=v, orientation=q)
        )
        self.covariance = p

    def attitude_error(self, q_true: np.ndarray) -> np.ndarray:
        return np.zeros((q_true.shape[0], 3))


def _mean_nees(scale: float) -> float:
    """Campaign mean NEES of Gaussian errors of covariance P against a filter claiming scale P."""
    rng = np.random.default_rng(11)
    cases, ticks = CASES, 40
    a = rng.normal(size=(cases, 6, 6))
    p6 = np.einsum("nij,nkj->nik", a, a) + 0.5 * np.eye(6)
    p = np.tile(np.eye(24), (cases, 1, 1))
    p[:, :6, :6] = p6 * scale
    consistency = NavigationConsistency(cases)
    q = np.tile([0.0, 0.0, 0.0, 1.0], (cases, 1))
    for _ in range(ticks):
        e = np.einsum("nij,nj->ni", np.linalg.cholesky(p6), rng.normal(size=(cases, 6)))
        truth = {"position_eci": e[:, :3], "velocity_eci": e[:, 3:], "orientation": q}
        navigator = _Navigator(np.zeros((cases, 3)), np.zeros((cases, 3)), q, p)
        seen = np.ones(cases, dtype=bool)
        consistency.tick(truth, navigator, np.full(cases, 6.0), seen, seen)
    rows = [consistency.row(i) for i in range(cases)]
    return float(np.mean([r["nav_nees_mean"] for r in rows]))


def test_the_nees_bounds_take_a_consistent_covariance_and_refuse_a_wrong_one() -> None:
    low, high = _bounds(CASES)
    assert low <= _mean_nees(1.0) <= high
    assert _mean_nees(0.5) > high  # the filter claims half the true covariance: overconfident
    assert _mean_nees(2.0) < low  # twice: pessimistic


def test_campaign_statistics_report_the_bounds_of_the_chi_square_mean() -> None:
    nees = np.full(CASES, 6.0)
    columns = {
        "nav_position_error_m": np.full(CASES, 2.0),
        "nav_velocity_error_m_s": np.full(CASES, 0.1),
        "nav_attitude_error_deg": np.full(CASES, 0.05),
        "nav_position_sigma_m": np.full(CASES, 1.0),
        "nav_velocity_sigma_m_s": np.full(CASES, 0.05),
        "nav_attitude_sigma_deg": np.full(CASES, 0.02),
        "nav_nees_mean": nees,
        "nav_nis_mean": nees * 3.0,
    }
    stats = navigation_statistics(columns)
    assert stats is not None
    assert stats["position_error_3sigma_m"] == pytest.approx(6.0)
    assert stats["position_filter_3sigma_m"] == pytest.approx(3.0)
    assert stats["nees"]["bounds_95"] == pytest.approx(list(_bounds(CASES)))
    assert stats["nees"]["inside"] and not stats["nis"]["inside"]
    truth_mode = dict.fromkeys(columns, np.full(CASES, np.nan))
    assert navigation_statistics(truth_mode) is None


@pytest.mark.slow
def test_a_dispersed_sensor_campaign_has_nees_and_nis_inside_their_chi_square_bounds(
    tmp_path: Path,
) -> None:
    import pandas as pd

    from acrv_sim import cli

    out = tmp_path / "campaign"
    code = cli.main(
        ["montecarlo", "--runs", str(CASES), "--seed", "5", "--out", str(out), "--quiet",
         "--batch-size", str(CASES), "--workers", "0",
         "--set", "termination.max_time_s=60"]
    )  # fmt: skip
    assert code == 0
    table = pd.read_parquet(out / "cases.parquet")
    low, high = _bounds(CASES)
    assert low <= table["nav_nees_mean"].mean() <= high
    assert low <= table["nav_nis_mean"].mean() <= high
    navigation = json.loads((out / "summary.json").read_text())["statistics"]["navigation"]
    assert navigation["nees"]["inside"] and navigation["nis"]["inside"]
    # the error at the end lies within the filter's 3-sigma (norms, per case)
    assert np.all(table["nav_position_error_m"] <= 3.0 * table["nav_position_sigma_m"] + 1e-9)
