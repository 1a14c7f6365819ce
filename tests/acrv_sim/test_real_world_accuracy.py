"""The nominal entry of the harder world (config/real_world.yaml) flown in-process against the
landing requirement (issue "A world as hard as the real one": nominal miss <= 0.5 km) and the
nominal load margin (<= 3.7 g, 0.3 g under the 4 g mission limit). Without the onboard
trim-aerodynamics schedule of the final phase's glide it misses by 1.30 km (docs/guidance.md)."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import pytest

from acrv_sim.analysis.summary import summarise
from acrv_sim.config.run_config import load_run_config
from acrv_sim.engines.inprocess import InProcessFlight

REAL_WORLD = Path(__file__).resolve().parents[2] / "ros2_ws/src/acrv_sim/config/real_world.yaml"

pytestmark = pytest.mark.slow


@pytest.fixture(scope="module")
def nominal() -> dict[str, Any]:
    config = load_run_config(REAL_WORLD)
    result = InProcessFlight(config).fly()
    return summarise(result.records[0], config, wall_time_s=result.wall_time_s, engine="inprocess")


def test_real_world_nominal_lands_within_half_a_kilometre(nominal: dict[str, Any]) -> None:
    assert nominal["end_condition"] == "altitude"
    assert nominal["miss_distance_km"] <= 0.5


def test_real_world_nominal_peak_load_factor_keeps_the_margin(nominal: dict[str, Any]) -> None:
    assert nominal["peak_load_factor_g"] <= 3.7
