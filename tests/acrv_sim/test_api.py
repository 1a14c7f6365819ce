"""The notebook API (acrv_sim.api) and ./acrv export: the same numbers as ./acrv run, the tables
equal to what the bag holds (read with rosbags' own deserializer), the example notebook runs."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from acrv_gnc.topics import ATTITUDE_REFERENCE, PLANT_STATE
from acrv_sim import api
from support.recorded_run import acrv, short_run

NOTEBOOK = Path(__file__).resolve().parents[2] / "docs" / "notebook_example.ipynb"
#: the summary keys that depend on the machine, not on the flight
WALL_CLOCK = ("wall_time_s", "real_time_factor")


def test_fly_equals_acrv_run_inprocess(tmp_path: Path) -> None:
    flight = api.fly(overrides={"termination.max_time_s": 60})
    result = acrv(
        "run", "--engine", "inprocess", "--quiet", "--set", "termination.max_time_s=60",
        "--out", str(tmp_path / "run"),
    )  # fmt: skip
    assert result.returncode == 0, result.stderr[-2000:]
    expected = json.loads((tmp_path / "run" / "summary.json").read_text())
    got = {k: v for k, v in flight.summary.items() if k not in WALL_CLOCK}
    assert got == {k: v for k, v in expected.items() if k not in WALL_CLOCK}
    state = flight.topics[PLANT_STATE]
    # one row per control tick, indexed by sim time, vectors split into components
    assert state.index.name == "time_s" and state.index[0] == 0.0
    np.testing.assert_allclose(np.diff(state.index), 0.02, atol=1e-12)
    assert {"position_eci_x", "orientation_w", "altitude_m"} <= set(state.columns)


def test_load_run_tables_are_what_the_bag_holds(tmp_path_factory: pytest.TempPathFactory) -> None:
    from acrv_sim.recording.bag import read_messages

    run = short_run(tmp_path_factory)
    flight = api.load_run(run)
    assert flight.summary == json.loads((run / "summary.json").read_text())
    for topic in (PLANT_STATE, ATTITUDE_REFERENCE):
        messages = sorted(
            ((m.header.stamp.sec + 1e-9 * m.header.stamp.nanosec, m)
             for _, _, m in read_messages(run / "bag", [topic])),
            key=lambda row: row[0],
        )  # fmt: skip
        frame = flight.topics[topic]
        assert len(frame) == len(messages)
        np.testing.assert_array_equal(frame.index.to_numpy(), [t for t, _ in messages])
        np.testing.assert_array_equal(frame["step"], [m.step for _, m in messages])
        np.testing.assert_array_equal(
            frame["orientation_w"], [m.orientation.w for _, m in messages]
        )
    states = [m for _, _, m in read_messages(run / "bag", [PLANT_STATE])]
    np.testing.assert_array_equal(
        np.sort(flight.topics[PLANT_STATE]["altitude_m"].to_numpy()),
        np.sort([m.altitude_m for m in states]),
    )


@pytest.mark.parametrize("fmt", ["parquet", "csv"])
def test_export_round_trips(
    tmp_path_factory: pytest.TempPathFactory, tmp_path: Path, fmt: str
) -> None:
    run = short_run(tmp_path_factory)
    result = acrv("export", str(run), "--format", fmt, "--out", str(tmp_path))
    assert result.returncode == 0, result.stderr
    flight = api.load_run(run)
    files = sorted(tmp_path.iterdir())
    assert [p.name for p in files] == sorted(
        f"{t.strip('/').replace('/', '_')}.{fmt}" for t in flight.topics
    )
    state = tmp_path / f"acrv_plant_state.{fmt}"
    if fmt == "parquet":
        back = pd.read_parquet(state)
    else:  # 17 significant digits: every double exactly, read back with the round-trip parser
        back = pd.read_csv(state, index_col="time_s", float_precision="round_trip")
    expected = flight.topics[PLANT_STATE]
    assert list(back.columns) == list(expected.columns)
    np.testing.assert_array_equal(back.to_numpy(dtype=float), expected.to_numpy(dtype=float))
    np.testing.assert_array_equal(back.index.to_numpy(), expected.index.to_numpy())


def test_export_of_a_run_without_a_bag_is_one_line(tmp_path: Path) -> None:
    (tmp_path / "summary.json").write_text("{}")
    result = acrv("export", str(tmp_path))
    assert result.returncode == 2
    assert result.stderr.count("\n") == 1 and "acrv: error:" in result.stderr


def test_example_notebook_runs(tmp_path: Path) -> None:
    """Every code cell of docs/notebook_example.ipynb, in order, in a fresh interpreter."""
    notebook = json.loads(NOTEBOOK.read_text())
    code = "\n\n".join(
        "".join(cell["source"]) for cell in notebook["cells"] if cell["cell_type"] == "code"
    )
    result = run_script(
        tmp_path, code + "\nprint('notebook ok', flight.summary['end_condition'])\n"
    )
    assert "notebook ok time_limit" in result.stdout


def run_script(directory: Path, code: str) -> subprocess.CompletedProcess[str]:
    """`code` as a script in a fresh interpreter (matplotlib without a display); it must exit 0."""
    script = directory / "script.py"
    script.write_text(code)
    result = subprocess.run(
        [sys.executable, str(script)],
        capture_output=True,
        text=True,
        cwd=directory,
        env={**os.environ, "MPLBACKEND": "Agg"},
        timeout=900,
    )
    assert result.returncode == 0, result.stderr[-3000:]
    return result


def test_user_guide_example_runs(tmp_path: Path) -> None:
    """The user guide's notebook-API example, as printed there, in a fresh interpreter."""
    guide = (Path(__file__).resolve().parents[2] / "docs" / "user_guide.md").read_text()
    section = guide[guide.index("## From a notebook or pandas") :]
    code = section[section.index("```python") + len("```python") : section.index("```\n", 10)]
    result = run_script(tmp_path, code + "\nprint('example ok', len(cases))\n")
    assert "example ok 4" in result.stdout
