"""A small dispersed campaign (40 full 6-DOF entries, seed 7) against the mission requirements.

Requirements (paper / issue): landing within 7.6 km of the target, peak heat flux <= 500 kW/m^2,
peak dynamic pressure <= 15 kPa, the attitude law's continuous command within the thruster
amplitude E on every axis in >= 99 % of the control ticks of every case, and peak load factor
<= 4 g (the predictor-corrector guidance with its load barrier; README, Monte Carlo), and the
issue's worst-case accuracy goal, every miss <= 3 km. Its RMS goal (<= 0.5 km over 1000 cases)
is a campaign statistic, 0.38 and 0.36 km on seeds 1 and 2 (README, Monte Carlo): not asserted here.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import pytest

from acrv_sim.campaigns.campaign import load_campaign
from acrv_sim.campaigns.montecarlo import run_campaign

RUNS = 40


@pytest.fixture(scope="module")
def cases(tmp_path_factory: pytest.TempPathFactory) -> dict[str, np.ndarray]:
    out: Path = tmp_path_factory.mktemp("campaign")
    campaign = load_campaign(None, [], runs=RUNS, seed=7, batch_size=RUNS)
    result = run_campaign(campaign, out, workers=0, show_progress=False, report=False)
    table: dict[str, Any] = result.table.to_pydict()
    return {k: np.asarray(v) for k, v in table.items()}


def test_every_dispersed_case_lands_within_the_requirement(cases: dict[str, np.ndarray]) -> None:
    assert cases["end_condition"].tolist() == ["altitude"] * RUNS
    assert np.all(cases["miss_distance_km"] <= 7.6), cases["miss_distance_km"].max()


def test_every_dispersed_case_lands_within_the_worst_case_goal(
    cases: dict[str, np.ndarray],
) -> None:
    assert np.all(cases["miss_distance_km"] <= 3.0), cases["miss_distance_km"].max()


def test_heating_and_dynamic_pressure_limits(cases: dict[str, np.ndarray]) -> None:
    assert np.all(cases["peak_heat_flux_kw_m2"] <= 500.0)
    assert np.all(cases["peak_dynamic_pressure_kpa"] <= 15.0)


def test_command_within_thruster_authority_in_every_case(cases: dict[str, np.ndarray]) -> None:
    for axis in "xyz":
        share = cases[f"torque_command_saturation_fraction_{axis}"]
        assert np.all(share <= 0.01), (axis, share.max())


def test_no_dispersed_case_exceeds_4_g(cases: dict[str, np.ndarray]) -> None:
    assert np.all(cases["peak_load_factor_g"] <= 4.0), cases["peak_load_factor_g"].max()
