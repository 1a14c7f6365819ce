"""The launch file's parameter file is what `./acrv params` generates from the current defaults."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import yaml

REPO_ROOT = Path(__file__).resolve().parents[2]
CHECKED_IN = REPO_ROOT / "ros2_ws" / "src" / "acrv_sim" / "config" / "entry_params.yaml"


def test_checked_in_entry_params_match_the_generator(tmp_path: Path) -> None:
    out = tmp_path / "entry_params.yaml"
    result = subprocess.run(
        [sys.executable, "-m", "acrv_sim.cli", "params", "--out", str(out)],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert result.returncode == 0, result.stderr
    assert yaml.safe_load(CHECKED_IN.read_text()) == yaml.safe_load(out.read_text()), (
        "regenerate with ./acrv params --out ros2_ws/src/acrv_sim/config/entry_params.yaml"
    )


def test_entry_params_configure_every_node_with_the_nominal_rates() -> None:
    params = yaml.safe_load(CHECKED_IN.read_text())
    for node in ("navigation", "guidance", "reference", "attitude_controller", "modulator"):
        values = params[f"/acrv/{node}"]["ros__parameters"]
        assert values["use_sim_time"] is False  # time from the step (acrv_gnc.topics.USE_SIM_TIME)
        assert values["rates"]["plant_hz"] == 100.0
    assert (
        params["/acrv/attitude_controller"]["ros__parameters"]["attitude_controller"]["epsilon"]
        == 0.005
    )
