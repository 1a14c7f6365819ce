"""./acrv montecarlo: reproducible tables, batch/resume independence, Dask clusters, --case re-fly."""

from __future__ import annotations

import csv
import json
import math
import os
import socket
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

import pyarrow.parquet as pq
import pytest

from acrv_sim.campaigns.batches import CASE_COLUMNS, batch_path, campaign_row
from acrv_sim.campaigns.campaign import CampaignError, load_campaign, load_campaign_dir
from acrv_sim.campaigns.campaign_report import sensitivity_markdown
from acrv_sim.campaigns.dispersions import DISPERSION_NAMES
from acrv_sim.engines.montecarlo import run_campaign
from support.ros import fresh_domain_id

#: short flights (the campaign machinery does not depend on the flight length)
SHORT = ["termination.max_time_s=4"]


def campaign(runs: int = 4, seed: int = 1, batch_size: int = 2, extra: tuple[str, ...] = ()) -> Any:
    return load_campaign(None, [*SHORT, *extra], runs=runs, seed=seed, batch_size=batch_size)


def fly(out: Path, **kwargs: Any) -> Any:
    options = {"workers": 0, "show_progress": False, "report": False}
    options.update(kwargs.pop("options", {}))
    return run_campaign(campaign(**kwargs), out, **options)


def without(table: Any, *names: str) -> Any:
    return table.drop_columns(list(names))


def rows(table: Any) -> list[dict[str, Any]]:
    """Table rows with NaN replaced by a marker (NaN != NaN would hide equal tables)."""
    return [
        {k: "nan" if isinstance(v, float) and math.isnan(v) else v for k, v in row.items()}
        for row in table.to_pylist()
    ]


def test_same_seed_same_table_different_seed_different_draws(tmp_path: Path) -> None:
    a = fly(tmp_path / "a", options={"report": True})
    fly(tmp_path / "b", options={"report": True})
    assert a.table.column_names == list(CASE_COLUMNS)
    assert rows(pq.read_table(tmp_path / "a" / "cases.parquet")) == rows(a.table)
    assert (tmp_path / "a" / "cases.parquet").read_bytes() == (
        tmp_path / "b" / "cases.parquet"
    ).read_bytes()
    c = fly(tmp_path / "c", seed=2)
    for name in DISPERSION_NAMES:
        assert a.table.column(name).to_pylist() != c.table.column(name).to_pylist(), name
    # batch layout does not matter (only the batch number column differs)
    d = fly(tmp_path / "d", batch_size=3)
    assert rows(without(d.table, "batch")) == rows(without(a.table, "batch"))
    out = tmp_path / "a"
    for name in ("footprint.png", "histograms.png"):
        assert (out / name).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n", name
    # the CSV holds the table: same columns, same cases, the same values to its print precision
    with (out / "cases.csv").open() as stream:
        csv_rows = list(csv.DictReader(stream))
    assert list(csv_rows[0]) == list(CASE_COLUMNS)
    assert len(csv_rows) == a.table.num_rows
    for row, expected in zip(csv_rows, a.table.to_pylist(), strict=True):
        for key in ("miss_distance_km", "peak_load_factor_g"):
            assert float(row[key]) == pytest.approx(expected[key], rel=1e-9, abs=1e-12), key
    assert "| entry_flight_path_angle_deg |" in (out / "sensitivity.md").read_text()
    summary = json.loads((out / "summary.json").read_text())
    assert summary["statistics"]["cases"] == 4
    assert set(summary["statistics"]["fraction_violating"]) >= {"peak_load_factor_g", "any"}
    assert "| entry_flight_path_angle_deg |" in sensitivity_markdown(a.table)


def test_named_cases_fly_as_in_their_campaigns(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """`--cases` flies case (s, i) as campaign seed s flew its case i, whatever the other cases
    of the batch (here cases of two seeds, named out of order): every input and output column
    equal, the rows in the order named."""
    from acrv_sim import cli

    one, two = fly(tmp_path / "one", seed=1), fly(tmp_path / "two", seed=2, runs=2)
    out = tmp_path / "named"
    code = cli.main(["montecarlo", "--cases", "2:1,1:3,1:0", "--set", SHORT[0], "--out", str(out)])
    printed = capsys.readouterr().out
    assert code == 0
    expected = [two.table.to_pylist()[1], one.table.to_pylist()[3], one.table.to_pylist()[0]]
    table = pq.read_table(out / "cases.parquet")
    assert table.column_names == list(CASE_COLUMNS)
    # the batch number and the configuration hash (of the campaign that flew them) differ
    assert rows(without(table, "batch", "config_hash")) == [
        {k: v for k, v in row.items() if k not in ("batch", "config_hash")}
        for row in rows_of(expected)
    ]
    with (out / "cases.csv").open() as stream:
        assert [(r["seed"], r["index"]) for r in csv.DictReader(stream)] == [
            ("2", "1"), ("1", "3"), ("1", "0")
        ]  # fmt: skip
    assert printed.count("\n") == 4  # a header and a line per case


@pytest.mark.parametrize(
    ("argv", "fragment"),
    [
        (["--cases", "1:x"], "expected SEED:INDEX"),
        (["--cases", "1:2,1:2"], "named twice"),
        (["--cases", "1:2", "--resume"], "drop --resume"),
        (["--cases", "1:2:3"], "expected SEED:INDEX"),
    ],
)
def test_bad_named_cases_are_one_line_and_nothing_is_written(
    argv: list[str], fragment: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    from acrv_sim import cli

    out = tmp_path / "named"
    code = cli.main(["montecarlo", *argv, "--out", str(out)])
    err = capsys.readouterr().err
    assert code == 2
    lines = [line for line in err.splitlines() if line.strip()]
    assert len(lines) == 1 and "error:" in lines[0] and fragment in lines[0], err
    assert not out.exists()


def rows_of(dicts: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """rows() of a list of row dicts."""
    return [
        {k: "nan" if isinstance(v, float) and math.isnan(v) else v for k, v in row.items()}
        for row in dicts
    ]


def test_resume_flies_only_the_missing_batches(tmp_path: Path) -> None:
    out = tmp_path / "mc"
    first = fly(out, runs=6)
    batch_path(out, 1).unlink()
    resumed = run_campaign(load_campaign_dir(out), out, workers=0, resume=True, show_progress=False)
    assert resumed.timing["batches_flown"] == 1
    assert rows(resumed.table) == rows(first.table)


def test_configuration_errors() -> None:
    with pytest.raises(CampaignError, match=r"montecarlo.runs \(--runs\) = 0"):
        load_campaign(None, [], runs=0)
    with pytest.raises(CampaignError, match=r"dispersions\.entry\.speed_m_s = -2"):
        load_campaign(None, ["dispersions.entry.speed_m_s=-2"])
    with pytest.raises(CampaignError, match="shared by the whole batch"):
        load_campaign(
            None,
            [
                "flight_software.navigation.mode=truth",  # the truth mode's error models
                "flight_software.navigation.position.white_sigma=1.0",
            ],
        )
    with pytest.raises(CampaignError, match="unknown key"):
        load_campaign(None, ["vehicle.mass=1"])


def test_cli_refuses_a_non_empty_directory(tmp_path: Path) -> None:
    (tmp_path / "file").write_text("x")
    cmd = [sys.executable, "-m", "acrv_sim.cli", "montecarlo", "--out", str(tmp_path)]
    result = subprocess.run(cmd, capture_output=True, text=True, timeout=120)
    assert result.returncode == 2
    assert "not empty" in result.stderr


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def _dask_env() -> dict[str, str]:
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join(p for p in sys.path if p)
    return env


def test_external_scheduler_gives_the_local_cluster_table(tmp_path: Path) -> None:
    local = fly(tmp_path / "local", runs=4, options={"workers": 2})
    port = _free_port()
    address = f"tcp://127.0.0.1:{port}"
    dask = str(Path(sys.executable).with_name("dask"))  # the `dask` CLI of this environment
    scheduler = subprocess.Popen(
        [
            dask,
            "scheduler",
            "--host",
            "127.0.0.1",
            "--port",
            str(port),
            "--dashboard-address",
            ":0",
        ],
        env=_dask_env(),
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )
    worker = None
    try:
        deadline = time.monotonic() + 60
        while True:
            try:
                socket.create_connection(("127.0.0.1", port), timeout=1).close()
                break
            except OSError:
                if time.monotonic() > deadline:
                    raise
                time.sleep(0.2)
        worker = subprocess.Popen(
            [dask, "worker", address, "--nthreads", "1", "--nworkers", "1", "--no-dashboard"],
            env=_dask_env(),
            stdout=subprocess.DEVNULL,
            stderr=subprocess.DEVNULL,
        )
        remote = fly(tmp_path / "remote", runs=4, options={"scheduler": address})
    finally:
        for process in (worker, scheduler):
            if process is not None:
                process.terminate()
                try:
                    process.wait(timeout=20)
                except subprocess.TimeoutExpired:
                    process.kill()
    assert rows(remote.table) == rows(local.table)


def test_run_case_through_ros_equals_the_campaign_row(tmp_path: Path) -> None:
    """A dispersed case re-flown by the six ROS 2 nodes: same summary as its campaign row."""
    out = tmp_path / "mc"
    run_campaign(
        load_campaign(None, ["termination.max_time_s=61"], runs=2, seed=4, batch_size=2),
        out,
        workers=0,
        show_progress=False,
    )
    run_dir = tmp_path / "case1"
    cmd = [sys.executable, "-m", "acrv_sim.cli", "run", "--case", f"{out}:1", "--out", str(run_dir)]
    cmd += ["--quiet", "--domain", str(fresh_domain_id())]
    result = subprocess.run(cmd, capture_output=True, text=True, timeout=600)
    assert result.returncode == 0, result.stderr[-2000:]
    summary = json.loads((run_dir / "summary.json").read_text())
    row = campaign_row(f"{out}:1")
    assert summary["engine"] == "ros"
    compared = 0
    for key, value in summary.items():
        if key not in row or key in ("engine",):
            continue
        expected = row[key]
        if isinstance(value, float):
            assert not math.isnan(value), key
            assert value == pytest.approx(expected, rel=1e-9, abs=1e-12), key
        else:
            assert value == expected, key
        compared += 1
    assert compared >= 15
    assert row["atmosphere_density_bias_sigmas"] != 0.0
