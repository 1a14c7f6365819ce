"""One short recorded `./acrv run` per pytest process, shared by the replay and report tests."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

from support.ros import fresh_domain_id

SHORT_RUN_S = 20
#: the shared short run: 20 s with truth navigation (its bag holds the six step-chain topics and
#: /clock, no sensor topics)
SHORT_RUN_ARGS = (
    "--set", f"termination.max_time_s={SHORT_RUN_S}",
    "--set", "flight_software.navigation.mode=truth",
)  # fmt: skip
#: the sensor-mode run: ins_gnss navigation, 5 s (IMU every step, 5 GNSS fixes), seed 7
SENSOR_RUN_S = 5
SENSOR_RUN_ARGS = (
    "--set", f"termination.max_time_s={SENSOR_RUN_S}",
    "--set", "flight_software.navigation.mode=ins_gnss",
    "--seed", "7",
)  # fmt: skip
_cache: dict[str, Path] = {}


def acrv(*args: str, timeout: float = 600) -> subprocess.CompletedProcess[str]:
    """Run `./acrv <args>` (the CLI module, in this environment) and capture its output."""
    cmd = [sys.executable, "-m", "acrv_sim.cli", *args]
    return subprocess.run(cmd, capture_output=True, text=True, timeout=timeout)


def short_run(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A ROS run directory of `SHORT_RUN_ARGS` (recorded once per process)."""
    if "short" not in _cache:
        out = tmp_path_factory.mktemp("recorded") / "run"
        result = acrv(
            "run",
            "--out",
            str(out),
            "--quiet",
            "--domain",
            str(fresh_domain_id()),
            *SHORT_RUN_ARGS,
        )
        # a time-limited run is a completed run: exit 0, ended by the time limit above 7 km
        assert result.returncode == 0, result.stderr[-3000:]
        assert (out / "bag" / "metadata.yaml").exists(), result.stderr[-3000:]
        summary = json.loads((out / "summary.json").read_text())
        assert summary["completed"] is True and summary["end_condition"] == "time_limit", summary
        _cache["short"] = out
    return _cache["short"]


def sensor_run(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A ROS run directory of `SENSOR_RUN_ARGS` (recorded once per process): its bag holds the
    sensor topics."""
    if "sensor" not in _cache:
        out = tmp_path_factory.mktemp("recorded_sensors") / "run"
        result = acrv(
            "run", "--out", str(out), "--quiet", "--domain", str(fresh_domain_id()),
            *SENSOR_RUN_ARGS,
        )  # fmt: skip
        assert result.returncode == 0, result.stderr[-3000:]
        _cache["sensor"] = out
    return _cache["sensor"]
