"""`./acrv montecarlo`: dispersed full 6-DOF closed-loop entries at scale, on Dask.

    ./acrv montecarlo --runs 1000 --seed 1 --out runs/mc1000 [--workers 2] [--batch-size 100]
    ./acrv montecarlo ... --scheduler tcp://host:8786      # an existing Dask cluster
    ./acrv montecarlo --out runs/mc1000 --resume            # continue an interrupted campaign
    ./acrv run --case runs/mc1000:17                        # re-fly case 17 through ROS 2

A campaign = a run configuration (scenario + flight_software, as `./acrv run --config`) plus a
``montecarlo:`` section (runs, seed, batch_size) and a ``dispersions:`` section
(`acrv_sim.campaigns.dispersions`); defaults in config/montecarlo.yaml; ``--set`` overrides any of them
(``--set dispersions.entry.speed_m_s=5``, ``--set termination.max_time_s=100``).

One Dask task = one batch of consecutive case indices flown together by the in-process engine in
streaming mode (per-vehicle running statistics, no history: memory O(batch), not O(steps)).
Case i's draw depends only on (seed, i), so results do not depend on batch size, worker or order.
The client writes each finished batch to DIR/batches/batch_NNNNN.parquet (atomically) as it
arrives; `--resume` skips the batches already there. At the end: DIR/cases.parquet and
cases.csv (one row per case: index, seed, every dispersed input, every summary output except
the wall-clock columns), summary.json (statistics), footprint.png, histograms.png,
sensitivity.md, and DIR/campaign.yaml (the resolved campaign, the input of --resume / --case).
"""

from __future__ import annotations

import argparse
import copy
import json
import math
import os
import resource
import sys
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from acrv_sim.analysis.summary import SUMMARY_KEYS
from acrv_sim.campaigns.dispersions import (
    DEFAULT_CAMPAIGN_PATH,
    DISPERSION_NAMES,
    BatchDispersion,
    CaseDraw,
    DispersionConfig,
    DispersionError,
    dispersion_config,
    draw_case,
    draw_cases,
)
from acrv_sim.config.run_config import ConfigError, RunConfig, resolve_run_config
from acrv_sim.errors import print_error
from acrv_sim.terminal import ProgressLine

CAMPAIGN_FILE = "campaign.yaml"
BATCH_DIR = "batches"
#: summary columns left out of the case table: they depend on the machine, not on the case
WALL_CLOCK_KEYS = ("wall_time_s", "real_time_factor")
RESULT_KEYS = (
    *(k for k in SUMMARY_KEYS if k not in (*WALL_CLOCK_KEYS, "seed")),
    "landing_latitude_deg",
    "landing_longitude_deg",
)
CASE_COLUMNS = ("index", "seed", "batch", *DISPERSION_NAMES, *RESULT_KEYS)
#: limits checked per case (docs/design.md, Mission limits): load factor, heat flux, dynamic pressure
LIMITS = {
    "peak_load_factor_g": 4.0,
    "peak_heat_flux_kw_m2": 500.0,
    "peak_dynamic_pressure_kpa": 15.0,
}
REQUIREMENT_KM = 7.6  # landing dispersion, 1 sigma, at drogue opening (paper)


class CampaignError(ValueError):
    """A campaign setting or output directory is invalid (the message says which and why)."""


@dataclass(frozen=True)
class Campaign:
    """A resolved campaign: run configuration, case count, seed, batch size, dispersions."""

    run_config: RunConfig
    runs: int
    seed: int
    batch_size: int
    dispersions: DispersionConfig
    dispersions_doc: dict[str, Any]

    def document(self) -> dict[str, Any]:
        """The campaign as one YAML document (DIR/campaign.yaml; loadable with --config)."""
        doc = self.run_config.document()
        doc["montecarlo"] = {"runs": self.runs, "seed": self.seed, "batch_size": self.batch_size}
        doc["dispersions"] = copy.deepcopy(self.dispersions_doc)
        return doc

    def to_yaml(self) -> str:
        return yaml.safe_dump(self.document(), sort_keys=True, default_flow_style=None)

    def batches(self) -> list[list[int]]:
        """Case indices of each batch (consecutive, batch_size each, the last one shorter)."""
        return [
            list(range(start, min(start + self.batch_size, self.runs)))
            for start in range(0, self.runs, self.batch_size)
        ]

    def draw(self, index: int) -> CaseDraw:
        if not 0 <= index < self.runs:
            msg = f"case index {index}: the campaign has cases 0..{self.runs - 1}"
            raise CampaignError(msg)
        return draw_case(self.dispersions, self.seed, index)


def _deep_merge(base: dict[str, Any], update: Mapping[str, Any]) -> dict[str, Any]:
    out = copy.deepcopy(base)
    for key, value in update.items():
        if isinstance(value, Mapping) and isinstance(out.get(key), dict):
            out[key] = _deep_merge(out[key], value)
        else:
            out[key] = copy.deepcopy(value)
    return out


def _read_yaml(path: Path) -> dict[str, Any]:
    """A campaign YAML file, read as every user configuration file is (no aliases, a mapping)."""
    from acrv_sim.config.scenario import ScenarioError, read_yaml_file

    try:
        return read_yaml_file(path, "campaign file")
    except ScenarioError as error:
        raise CampaignError(str(error)) from error


def _positive_int(value: Any, where: str, minimum: int) -> int:
    if isinstance(value, bool) or not isinstance(value, int) or value < minimum:
        msg = f"{where} = {value!r}: expected an integer >= {minimum}"
        raise CampaignError(msg)
    return value


def _check_navigation_noise(config: RunConfig) -> None:
    nav = config.fsw_config().navigation
    for channel in ("position", "velocity", "attitude", "angular_velocity"):
        errors = getattr(nav, channel)
        if np.any(np.asarray(errors.white_sigma)) or np.any(np.asarray(errors.gauss_markov_sigma)):
            msg = (
                f"flight_software.navigation.{channel}: white/Gauss-Markov noise draws from one "
                "random stream shared by the whole batch, so a case's result would depend on its "
                "batch; a campaign allows only the per-case biases of dispersions.navigation "
                "(set white_sigma and gauss_markov_sigma to 0)"
            )
            raise CampaignError(msg)


def resolve_campaign(
    document: Mapping[str, Any] | None = None,
    overrides: Sequence[str] = (),
    *,
    runs: int | None = None,
    seed: int | None = None,
    batch_size: int | None = None,
) -> Campaign:
    """Defaults (config/montecarlo.yaml) <- document <- --set overrides <- CLI values."""
    defaults = _read_yaml(DEFAULT_CAMPAIGN_PATH)
    user = dict(copy.deepcopy(document or {}))
    mc = _deep_merge(defaults.get("montecarlo", {}), user.pop("montecarlo", None) or {})
    disp = _deep_merge(defaults.get("dispersions", {}), user.pop("dispersions", None) or {})
    run_overrides: list[str] = []
    for item in overrides:
        key, sep, text = item.partition("=")
        key = key.strip()
        if not sep:
            msg = f"--set {item!r}: expected dotted.key=value"
            raise CampaignError(msg)
        section, _, rest = key.partition(".")
        if section in ("montecarlo", "dispersions"):
            if not rest:
                msg = f"--set {item!r}: name a key inside {section}"
                raise CampaignError(msg)
            target = mc if section == "montecarlo" else disp
            *parents, leaf = rest.split(".")
            for part in parents:
                target = target.setdefault(part, {})
                if not isinstance(target, dict):
                    msg = f"--set {item!r}: {part} is a value, not a section"
                    raise CampaignError(msg)
            target[leaf] = yaml.safe_load(text)
        else:
            run_overrides.append(item)
    unknown = sorted(set(mc) - {"runs", "seed", "batch_size"})
    if unknown:
        msg = f"montecarlo: unknown keys {unknown}; allowed: ['batch_size', 'runs', 'seed']"
        raise CampaignError(msg)
    values = {
        "runs": runs if runs is not None else mc.get("runs"),
        "seed": seed if seed is not None else mc.get("seed"),
        "batch_size": batch_size if batch_size is not None else mc.get("batch_size"),
    }
    n = _positive_int(values["runs"], "montecarlo.runs (--runs)", 1)
    s = _positive_int(values["seed"], "montecarlo.seed (--seed)", 0)
    b = _positive_int(values["batch_size"], "montecarlo.batch_size (--batch-size)", 1)
    try:
        dispersions = dispersion_config(disp)
        run_config = resolve_run_config(user, run_overrides, seed=s)
    except (DispersionError, ConfigError) as error:
        raise CampaignError(str(error)) from error
    _check_navigation_noise(run_config)
    return Campaign(run_config, n, s, b, dispersions, disp)


def load_campaign(
    path: Path | None = None,
    overrides: Sequence[str] = (),
    **values: int | None,
) -> Campaign:
    """A campaign from a YAML file (default: config/montecarlo.yaml alone) and overrides."""
    document = _read_yaml(path) if path is not None else {}
    return resolve_campaign(document, overrides, **values)


def load_campaign_dir(out: Path) -> Campaign:
    """The campaign of an output directory (DIR/campaign.yaml), checked against its hash."""
    path = out / CAMPAIGN_FILE
    if not path.exists():
        msg = f"{out} is not a campaign directory (no {CAMPAIGN_FILE})"
        raise CampaignError(msg)
    document = _read_yaml(path)
    saved_hash = document.pop("config_hash", None)
    campaign = resolve_campaign(document)
    if saved_hash is not None and saved_hash != campaign.run_config.hash():
        msg = (
            f"{path}: the run configuration resolves to hash {campaign.run_config.hash()}, "
            f"the campaign was flown with {saved_hash} (defaults changed since?)"
        )
        raise CampaignError(msg)
    return campaign


def write_campaign_file(out: Path, campaign: Campaign) -> None:
    doc = campaign.document()
    doc["config_hash"] = campaign.run_config.hash()
    (out / CAMPAIGN_FILE).write_text(yaml.safe_dump(doc, sort_keys=True, default_flow_style=None))


# --- one batch (a Dask task) ------------------------------------------------------------------


@dataclass(frozen=True)
class BatchTask:
    """What a worker needs to fly one batch: the campaign YAML, the batch number and indices."""

    campaign_yaml: str
    batch: int
    indices: tuple[int, ...]
    serial_kernel: bool = True


@dataclass(frozen=True)
class BatchOutput:
    """Rows (CASE_COLUMNS) of one batch plus its cost on the worker."""

    batch: int
    rows: list[dict[str, Any]]
    wall_time_s: float
    steps: int
    vehicle_steps: int
    peak_rss_mb: float


def fly_batch(task: BatchTask) -> BatchOutput:
    """Fly the cases of one batch together (in-process engine, streaming) -> table rows.

    serial_kernel: use the serial plant kernel (one thread per worker, as the Dask workers are
    set up); the numba-parallel kernel only pays off with idle cores.
    """
    from acrv_sim.engines.inprocess import InProcessFlight
    from acrv_sim.models import plant as plant_module

    if task.serial_kernel:
        plant_module.PARALLEL_THRESHOLD = sys.maxsize
    campaign = resolve_campaign(yaml.safe_load(task.campaign_yaml))
    draws = draw_cases(campaign.dispersions, campaign.seed, task.indices)
    batch = BatchDispersion(draws)
    flight = InProcessFlight(
        campaign.run_config,
        batch_size=len(draws),
        plant_setup=batch.plant_setup,
        navigation_input=batch.navigation_input,
    )
    result = flight.fly_streaming()
    rows = []
    for draw, summary, stats in zip(draws, result.summaries, result.statistics, strict=True):
        row: dict[str, Any] = {"index": draw.index, "seed": draw.seed, "batch": task.batch}
        row.update(draw.table_row())
        row.update({k: summary[k] for k in RESULT_KEYS if k in summary})
        row["landing_latitude_deg"] = math.degrees(stats.landing_latitude_rad)
        row["landing_longitude_deg"] = math.degrees(stats.landing_longitude_rad)
        rows.append(row)
    return BatchOutput(
        batch=task.batch,
        rows=rows,
        wall_time_s=result.wall_time_s,
        steps=result.steps,
        vehicle_steps=int(np.sum(result.final_step + 1)),
        peak_rss_mb=resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0,
    )


# --- tables -----------------------------------------------------------------------------------


def rows_to_table(rows: Sequence[Mapping[str, Any]]) -> Any:
    """A pyarrow Table with CASE_COLUMNS (in that order), rows sorted by case index."""
    import pyarrow as pa

    ordered = sorted(rows, key=lambda r: int(r["index"]))
    return pa.table({name: [r[name] for r in ordered] for name in CASE_COLUMNS})


def batch_path(out: Path, batch: int) -> Path:
    return out / BATCH_DIR / f"batch_{batch:05d}.parquet"


#: parquet schema metadata key of a batch file's checksum (`batch_checksum`)
BATCH_CHECKSUM_KEY = b"acrv.batch.sha256"


def batch_checksum(table: Any) -> str:
    """sha256 of a batch table's column names and values (canonical JSON; exact floats)."""
    import hashlib

    doc = {"columns": table.column_names, "rows": table.to_pylist()}
    text = json.dumps(doc, sort_keys=True, separators=(",", ":"), default=repr)
    return hashlib.sha256(text.encode()).hexdigest()


def write_batch(out: Path, output: BatchOutput) -> Path:
    """DIR/batches/batch_NNNNN.parquet with its checksum in the metadata, written atomically."""
    import pyarrow.parquet as pq

    path = batch_path(out, output.batch)
    tmp = path.with_suffix(".parquet.tmp")
    table = rows_to_table(output.rows)
    table = table.replace_schema_metadata({BATCH_CHECKSUM_KEY: batch_checksum(table).encode()})
    pq.write_table(table, tmp)
    os.replace(tmp, path)
    return path


def _same(a: Any, b: Any) -> bool:
    if isinstance(a, float) and isinstance(b, float) and math.isnan(a) and math.isnan(b):
        return True
    return bool(a == b) and type(a) is type(b)


def batch_problem(
    path: Path, number: int, indices: Sequence[int], campaign: Campaign
) -> str | None:
    """Why the batch file cannot be used as batch `number` of `campaign` (None: it can).

    Checks the checksum written with it (any value changed after writing), then re-validates:
    the columns, case indices, batch number, case seeds and every dispersed input against a
    fresh draw from (campaign seed, index).
    """
    import pyarrow.parquet as pq

    try:
        table = pq.read_table(path)
    except Exception as error:  # a damaged file: pyarrow raises several kinds
        return f"unreadable ({type(error).__name__}: {str(error)[:120]})"
    saved = (table.schema.metadata or {}).get(BATCH_CHECKSUM_KEY)
    table = table.replace_schema_metadata(None)
    if saved is None:
        return "no checksum (not written by this version of ./acrv montecarlo)"
    if saved.decode(errors="replace") != batch_checksum(table):
        return "checksum mismatch (its values changed after it was written)"
    if table.column_names != list(CASE_COLUMNS):
        return "its columns are not this version's case-table columns"
    rows = table.to_pylist()
    if [row["index"] for row in rows] != list(indices):
        return f"case indices are not {indices[0]}..{indices[-1]}"
    if any(row["batch"] != number for row in rows):
        return f"its batch column is not {number}"
    for row, draw in zip(
        rows, draw_cases(campaign.dispersions, campaign.seed, indices), strict=True
    ):
        if row["seed"] != draw.seed:
            return f"case {row['index']}: seed {row['seed']!r}, the campaign's is {draw.seed}"
        for name, value in draw.table_row().items():
            if not _same(row.get(name), value):
                return f"case {row['index']}: {name} = {row.get(name)!r} is not the campaign's draw"
    return None


def finished_batches(out: Path, campaign: Campaign) -> set[int]:
    """Batches whose file exists and passes `batch_problem` (for --resume).

    A file that does not is reported on stderr and flown again (its file is replaced).
    """
    done = set()
    for number, indices in enumerate(campaign.batches()):
        path = batch_path(out, number)
        if not path.exists():
            continue
        problem = batch_problem(path, number, indices, campaign)
        if problem is None:
            done.add(number)
        else:
            print(
                f"acrv montecarlo: warning: {path}: {problem}; flying batch {number} again",
                file=sys.stderr,
                flush=True,
            )
    return done


def read_cases(out: Path, campaign: Campaign) -> Any:
    """All batch files of a campaign as one Table sorted by case index (no batch metadata)."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    tables = [
        pq.read_table(batch_path(out, b)).replace_schema_metadata(None)
        for b in range(len(campaign.batches()))
    ]
    table = pa.concat_tables(tables)
    return table.sort_by("index")


# --- progress -----------------------------------------------------------------------------------


class Progress:
    """The campaign's progress line: cases done, rate, time left (`acrv_sim.terminal`)."""

    def __init__(self, total: int, done: int = 0, enabled: bool = True) -> None:
        self.total = total
        self.done = done
        self.start_done = done
        self.started = time.monotonic()
        self.line = ProgressLine(enabled=enabled)

    def update(self, cases: int) -> None:
        self.done += cases
        elapsed = time.monotonic() - self.started
        rate = (self.done - self.start_done) / elapsed if elapsed > 0 else 0.0
        left = (self.total - self.done) / rate if rate > 0 else float("nan")
        width = 30
        filled = int(width * self.done / self.total)
        bar = "#" * filled + "." * (width - filled)
        eta = time.strftime("%H:%M:%S", time.gmtime(left)) if math.isfinite(left) else "--:--:--"
        text = (
            f"[{bar}] {self.done}/{self.total} cases  {rate:6.2f} cases/s  "
            f"elapsed {time.strftime('%H:%M:%S', time.gmtime(elapsed))}  left {eta}"
        )
        if self.done >= self.total:
            self.line.close(text)
        else:
            self.line.update(text)

    def close(self) -> None:
        self.line.close()


# --- execution ----------------------------------------------------------------------------------


def check_scheduler(address: str, timeout_s: float = 5.0) -> None:
    """Refuse a --scheduler address that is malformed or where nothing accepts a connection
    (CampaignError), before the campaign writes anything."""
    import socket
    from urllib.parse import urlsplit

    allowed = "expected the address of a running Dask scheduler, e.g. tcp://host:8786"
    parts = urlsplit(address if "://" in address else f"tcp://{address}")
    try:
        host, port = parts.hostname, parts.port
    except ValueError:
        host, port = None, None
    if parts.scheme not in ("tcp", "tls") or not host or port is None:
        raise CampaignError(f"--scheduler: {address}: {allowed}")
    try:
        socket.create_connection((host, port), timeout=timeout_s).close()
    except OSError as error:
        reason = error.strerror or type(error).__name__
        raise CampaignError(
            f"--scheduler: {address}: cannot connect ({reason}); {allowed}"
        ) from None


def _execute(
    tasks: list[BatchTask],
    on_done: Callable[[BatchOutput], None],
    *,
    workers: int,
    scheduler: str | None,
) -> None:
    """Run the tasks here (workers = 0), on a local Dask cluster, or on a Dask scheduler."""
    if not tasks:
        return
    if scheduler is None and workers == 0:
        for task in tasks:
            on_done(fly_batch(task))
        return
    from distributed import Client, LocalCluster, as_completed

    cluster = None
    if scheduler is None:
        cluster = LocalCluster(
            n_workers=workers,
            threads_per_worker=1,
            processes=True,
            dashboard_address=None,
            silence_logs=40,
            env={"OMP_NUM_THREADS": "1", "OPENBLAS_NUM_THREADS": "1", "MKL_NUM_THREADS": "1"},
        )
        client = Client(cluster)
    else:
        client = Client(scheduler, timeout=30)
    try:
        futures = [
            client.submit(
                fly_batch, task, key=f"acrv-batch-{task.batch}-{task.indices[0]}", pure=False
            )
            for task in tasks
        ]
        for future in as_completed(futures):
            on_done(future.result())
            future.release()
    finally:
        client.close()
        if cluster is not None:
            cluster.close()


@dataclass(frozen=True)
class CampaignResult:
    out: Path
    table: Any
    statistics: dict[str, Any]
    timing: dict[str, Any]


def run_campaign(
    campaign: Campaign,
    out: Path,
    *,
    workers: int = 0,
    scheduler: str | None = None,
    resume: bool = False,
    show_progress: bool = True,
    report: bool = True,
) -> CampaignResult:
    """Fly every batch not yet on disk, then write the case table, statistics and figures."""
    out.mkdir(parents=True, exist_ok=True)
    (out / BATCH_DIR).mkdir(exist_ok=True)
    if not resume:
        write_campaign_file(out, campaign)
    done = finished_batches(out, campaign) if resume else set()
    text = campaign.to_yaml()
    serial = not (scheduler is None and workers == 0)
    tasks = [
        BatchTask(text, number, tuple(indices), serial_kernel=serial)
        for number, indices in enumerate(campaign.batches())
        if number not in done
    ]
    done_cases = sum(len(campaign.batches()[b]) for b in done)
    progress = Progress(campaign.runs, done_cases, enabled=show_progress)
    costs: list[dict[str, Any]] = []
    started = time.monotonic()

    def on_done(output: BatchOutput) -> None:
        write_batch(out, output)
        costs.append(
            {
                "batch": output.batch,
                "cases": len(output.rows),
                "wall_time_s": output.wall_time_s,
                "steps": output.steps,
                "vehicle_steps": output.vehicle_steps,
                "peak_rss_mb": output.peak_rss_mb,
            }
        )
        progress.update(len(output.rows))

    try:
        _execute(tasks, on_done, workers=workers, scheduler=scheduler)
    finally:
        progress.close()
    wall = time.monotonic() - started
    table = read_cases(out, campaign)
    vehicle_steps = sum(c["vehicle_steps"] for c in costs)
    timing = {
        "wall_time_s": wall,
        "batches_flown": len(costs),
        "cases_flown": sum(c["cases"] for c in costs),
        "vehicle_steps": vehicle_steps,
        "vehicle_steps_per_s": vehicle_steps / wall if wall > 0 else float("nan"),
        "workers": workers if scheduler is None else None,
        "scheduler": scheduler,
        "batch_size": campaign.batch_size,
        "max_worker_peak_rss_mb": max((c["peak_rss_mb"] for c in costs), default=float("nan")),
        "batches": sorted(costs, key=lambda c: c["batch"]),
    }
    statistics = campaign_statistics(table)
    if report:
        write_reports(out, table, statistics, timing, campaign)
    return CampaignResult(out, table, statistics, timing)


# --- statistics and reports ----------------------------------------------------------------------


def _column(table: Any, name: str) -> np.ndarray:
    return np.asarray(table.column(name).to_numpy(zero_copy_only=False))


def campaign_statistics(table: Any) -> dict[str, Any]:
    """Landing dispersion, requirement and limit fractions, propellant (km, g, kW/m^2, kPa, kg).

    one_sigma_miss_km: the RMS miss (radial 1-sigma including the mean offset, the conservative
    reading of "7.6 km 1 sigma"); also the 68.27th percentile and per-axis standard deviations.
    """
    miss = _column(table, "miss_distance_km")
    down = _column(table, "downrange_error_km")
    cross = _column(table, "crossrange_error_km")
    prop = _column(table, "propellant_kg")
    index = _column(table, "index")
    crossed = _column(table, "end_condition") == "altitude"
    n = int(miss.size)
    worst = int(np.argmax(miss))
    violations = {key: float(np.mean(_column(table, key) > limit)) for key, limit in LIMITS.items()}
    any_violation = np.zeros(n, dtype=bool)
    for key, limit in LIMITS.items():
        any_violation |= _column(table, key) > limit
    return {
        "cases": n,
        "cases_reaching_end_altitude": int(np.sum(crossed)),
        "downrange_mean_km": float(np.mean(down)),
        "downrange_1sigma_km": float(np.std(down, ddof=1)) if n > 1 else 0.0,
        "crossrange_mean_km": float(np.mean(cross)),
        "crossrange_1sigma_km": float(np.std(cross, ddof=1)) if n > 1 else 0.0,
        "miss_mean_km": float(np.mean(miss)),
        "one_sigma_miss_km": float(np.sqrt(np.mean(miss**2))),
        "miss_p68_km": float(np.percentile(miss, 68.27)),
        "cep50_km": float(np.median(miss)),
        "miss_p99_km": float(np.percentile(miss, 99.0)),
        "worst_case": {"index": int(index[worst]), "miss_km": float(miss[worst])},
        "requirement_km": REQUIREMENT_KM,
        "fraction_within_requirement": float(np.mean(miss <= REQUIREMENT_KM)),
        "limits": dict(LIMITS),
        "fraction_violating": {**violations, "any": float(np.mean(any_violation))},
        "peak_load_factor_g_max": float(np.max(_column(table, "peak_load_factor_g"))),
        "peak_heat_flux_kw_m2_max": float(np.max(_column(table, "peak_heat_flux_kw_m2"))),
        "peak_dynamic_pressure_kpa_max": float(np.max(_column(table, "peak_dynamic_pressure_kpa"))),
        "heat_load_mj_m2_mean": float(np.mean(_column(table, "heat_load_mj_m2"))),
        "propellant_kg": {
            "mean": float(np.mean(prop)),
            "1sigma": float(np.std(prop, ddof=1)) if n > 1 else 0.0,
            "p99": float(np.percentile(prop, 99.0)),
            "max": float(np.max(prop)),
        },
    }


def sensitivity_rows(table: Any) -> list[tuple[str, float, float, float]]:
    """(dispersion, corr with miss, with down-range error, with cross-range error), by |miss|."""
    outputs = [
        _column(table, k) for k in ("miss_distance_km", "downrange_error_km", "crossrange_error_km")
    ]
    rows = []
    for name in DISPERSION_NAMES:
        x = _column(table, name)
        corr = []
        for y in outputs:
            ok = np.std(x) > 0 and np.std(y) > 0
            corr.append(float(np.corrcoef(x, y)[0, 1]) if ok else float("nan"))
        rows.append((name, corr[0], corr[1], corr[2]))
    return sorted(rows, key=lambda r: -abs(r[1]) if math.isfinite(r[1]) else 0.0)


def sensitivity_markdown(table: Any) -> str:
    lines = [
        "# Sensitivity: Pearson correlation of each dispersion with the landing errors",
        "",
        f"{table.num_rows} cases; sorted by |correlation with miss distance|. "
        "Down-range error positive long, cross-range error positive right of the ground track.",
        "",
        "| dispersion | miss distance | down-range error | cross-range error |",
        "|---|---:|---:|---:|",
    ]
    for name, miss, down, cross in sensitivity_rows(table):
        lines.append(f"| {name} | {miss:+.3f} | {down:+.3f} | {cross:+.3f} |")
    return "\n".join(lines) + "\n"


def _ellipse(mean: np.ndarray, cov: np.ndarray, k: float) -> np.ndarray:
    values, vectors = np.linalg.eigh(cov)
    theta = np.linspace(0.0, 2.0 * np.pi, 200)
    circle = np.stack([np.cos(theta), np.sin(theta)])
    return (vectors @ (np.sqrt(np.maximum(values, 0.0))[:, None] * k * circle)).T + mean


def plot_footprint(table: Any, path: Path, statistics: Mapping[str, Any]) -> None:
    """Landing points (cross-range, down-range) with 1/2/3-sigma ellipses, target, 7.6 km circle."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    x = _column(table, "crossrange_error_km")
    y = _column(table, "downrange_error_km")
    fig, ax = plt.subplots(figsize=(7.0, 7.0))
    ax.scatter(x, y, s=8, alpha=0.6, label=f"landing points at 7 km ({x.size} cases)")
    if x.size > 2:
        mean = np.array([np.mean(x), np.mean(y)])
        cov = np.cov(np.stack([x, y]))
        for k, style in ((1, "-"), (2, "--"), (3, ":")):
            e = _ellipse(mean, cov, k)
            ax.plot(e[:, 0], e[:, 1], "C1" + style, label=f"{k}-sigma ellipse")
    t = np.linspace(0, 2 * np.pi, 200)
    ax.plot(REQUIREMENT_KM * np.cos(t), REQUIREMENT_KM * np.sin(t), "C3-", lw=1,
            label=f"{REQUIREMENT_KM} km requirement (1 sigma)")  # fmt: skip
    ax.plot([0], [0], "k+", ms=14, mew=2, label="target")
    ax.set_xlabel("cross-range error [km] (+ right of track)")
    ax.set_ylabel("down-range error [km] (+ long)")
    ax.set_title(
        f"Landing footprint: 1-sigma (RMS) miss {statistics['one_sigma_miss_km']:.2f} km, "
        f"CEP50 {statistics['cep50_km']:.2f} km"
    )
    ax.set_aspect("equal", adjustable="datalim")
    ax.grid(True, alpha=0.3)
    ax.legend(loc="lower right", fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def plot_histograms(table: Any, path: Path) -> None:
    """Histograms of miss distance, peak load factor, heat load and propellant (with limits)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    panels = (
        (
            "miss_distance_km",
            "miss distance at 7 km [km] (requirement 7.6 km 1-sigma)",
            REQUIREMENT_KM,
        ),
        ("peak_load_factor_g", "peak load factor [g]", LIMITS["peak_load_factor_g"]),
        ("heat_load_mj_m2", "stagnation heat load [MJ/m^2]", None),
        ("propellant_kg", "RCS propellant [kg]", None),
    )
    fig, axes = plt.subplots(2, 2, figsize=(10.0, 7.0))
    for ax, (key, label, limit) in zip(axes.ravel(), panels, strict=True):
        values = _column(table, key)
        ax.hist(values, bins=max(10, min(60, values.size // 5)), color="C0", alpha=0.8)
        if limit is not None:
            ax.axvline(limit, color="C3", lw=1.5, label=f"limit {limit:g}")
            ax.legend(fontsize=8)
        ax.set_xlabel(label)
        ax.set_ylabel("cases")
        ax.set_title(f"mean {np.mean(values):.3g}, 1-sigma {np.std(values):.3g}", fontsize=9)
        ax.grid(True, alpha=0.3)
    fig.suptitle(f"Monte Carlo: {table.num_rows} dispersed 6-DOF entries")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def write_reports(
    out: Path,
    table: Any,
    statistics: Mapping[str, Any],
    timing: Mapping[str, Any],
    campaign: Campaign,
) -> None:
    """cases.parquet, cases.csv, summary.json, footprint.png, histograms.png, sensitivity.md."""
    import pyarrow.csv as pacsv
    import pyarrow.parquet as pq

    pq.write_table(table, out / "cases.parquet")
    pacsv.write_csv(table, out / "cases.csv")
    summary = {
        "runs": campaign.runs,
        "seed": campaign.seed,
        "config_hash": campaign.run_config.hash(),
        "statistics": dict(statistics),
        "timing": dict(timing),
    }
    (out / "summary.json").write_text(json.dumps(summary, indent=2, allow_nan=True) + "\n")
    (out / "sensitivity.md").write_text(sensitivity_markdown(table))
    plot_footprint(table, out / "footprint.png", statistics)
    plot_histograms(table, out / "histograms.png")


def format_statistics(statistics: Mapping[str, Any]) -> str:
    s = statistics
    v = s["fraction_violating"]
    return "\n".join(
        [
            f"cases                       {s['cases']} ({s['cases_reaching_end_altitude']} reached 7 km)",
            f"down-range mean / 1-sigma   {s['downrange_mean_km']:+.3f} / {s['downrange_1sigma_km']:.3f} km",
            f"cross-range mean / 1-sigma  {s['crossrange_mean_km']:+.3f} / {s['crossrange_1sigma_km']:.3f} km",
            f"1-sigma (RMS) miss          {s['one_sigma_miss_km']:.3f} km  (68 %: {s['miss_p68_km']:.3f} km)",
            f"CEP50 / 99 % / worst        {s['cep50_km']:.3f} / {s['miss_p99_km']:.3f} / "
            f"{s['worst_case']['miss_km']:.3f} km (case {s['worst_case']['index']})",
            f"within {s['requirement_km']} km            {100 * s['fraction_within_requirement']:.1f} %",
            f"violating 4 g / 500 kW/m^2 / 15 kPa / any  {100 * v['peak_load_factor_g']:.1f} / "
            f"{100 * v['peak_heat_flux_kw_m2']:.1f} / {100 * v['peak_dynamic_pressure_kpa']:.1f} / "
            f"{100 * v['any']:.1f} %",
            f"peak g / heat flux / q max  {s['peak_load_factor_g_max']:.2f} g / "
            f"{s['peak_heat_flux_kw_m2_max']:.0f} kW/m^2 / {s['peak_dynamic_pressure_kpa_max']:.2f} kPa",
            f"propellant mean / 1-sigma / max  {s['propellant_kg']['mean']:.2f} / "
            f"{s['propellant_kg']['1sigma']:.2f} / {s['propellant_kg']['max']:.2f} kg",
        ]
    )


# --- `./acrv run --case DIR:INDEX` ------------------------------------------------------------


def parse_case_spec(spec: str) -> tuple[Path, int]:
    """'DIR:INDEX' -> (DIR, INDEX)."""
    directory, sep, index = spec.rpartition(":")
    if not sep or not directory or not index.isdigit():
        msg = f"--case {spec!r}: expected DIR:INDEX (a campaign directory and a case number)"
        raise CampaignError(msg)
    return Path(directory), int(index)


def case_inputs(spec: str) -> tuple[RunConfig, CaseDraw]:
    """The run configuration and the draw of one campaign case (for `./acrv run --case`)."""
    directory, index = parse_case_spec(spec)
    campaign = load_campaign_dir(directory)
    return campaign.run_config, campaign.draw(index)


def campaign_row(spec: str) -> dict[str, Any]:
    """The case-table row of DIR:INDEX (from DIR/cases.parquet, else the batch files)."""
    import pyarrow.compute as pc
    import pyarrow.parquet as pq

    directory, index = parse_case_spec(spec)
    path = directory / "cases.parquet"
    if path.exists():
        table = pq.read_table(path)
    else:
        table = read_cases(directory, load_campaign_dir(directory))
    rows = table.filter(pc.equal(table.column("index"), index)).to_pylist()
    if not rows:
        msg = f"case {index} is not in {directory}"
        raise CampaignError(msg)
    return dict(rows[0])


# --- CLI ------------------------------------------------------------------------------------------


def montecarlo_command(args: argparse.Namespace) -> int:
    """`./acrv montecarlo`: 0 done, 1 failed, 2 bad configuration, 130 interrupted."""
    out: Path = args.out
    try:
        if args.resume:
            if args.config is not None or args.set:
                msg = "--resume continues DIR/campaign.yaml as it is; drop --config/--set"
                raise CampaignError(msg)
            campaign = load_campaign_dir(out)
            given = {"runs": args.runs, "seed": args.seed, "batch_size": args.batch_size}
            saved = {
                "runs": campaign.runs,
                "seed": campaign.seed,
                "batch_size": campaign.batch_size,
            }
            clash = {k: (v, saved[k]) for k, v in given.items() if v is not None and v != saved[k]}
            if clash:
                msg = f"--resume: {clash} differ from the campaign in {out} (given, saved)"
                raise CampaignError(msg)
        else:
            if out.exists() and any(out.iterdir()):
                msg = (
                    f"output directory {out} exists and is not empty; use --resume or another --out"
                )
                raise CampaignError(msg)
            campaign = load_campaign(
                args.config, args.set, runs=args.runs, seed=args.seed, batch_size=args.batch_size
            )
        workers = args.workers if args.workers is not None else (os.cpu_count() or 1)
        if workers < 0:
            msg = f"--workers = {workers}: expected >= 0 (0 = in this process, no Dask)"
            raise CampaignError(msg)
        if args.scheduler is not None:
            check_scheduler(args.scheduler)
    except CampaignError as error:
        print_error(str(error))
        return 2
    where = args.scheduler or (
        f"local Dask cluster, {workers} workers" if workers else "this process"
    )
    print(
        f"acrv montecarlo: {campaign.runs} cases, seed {campaign.seed}, batches of "
        f"{campaign.batch_size} on {where}; output in {out}",
        file=sys.stderr,
        flush=True,
    )
    try:
        result = run_campaign(
            campaign,
            out,
            workers=workers,
            scheduler=args.scheduler,
            resume=args.resume,
            show_progress=not args.quiet,
        )
    except KeyboardInterrupt:
        print(
            f"\nacrv montecarlo: interrupted; finished batches are in {out / BATCH_DIR} "
            "(continue with --resume)",
            file=sys.stderr,
        )
        return 130
    print(format_statistics(result.statistics))
    t = result.timing
    print(
        f"wall {t['wall_time_s']:.1f} s, {t['vehicle_steps_per_s']:.3g} vehicle-steps/s, "
        f"worker peak RSS {t['max_worker_peak_rss_mb']:.0f} MB"
    )
    return 0


def register(subparsers: Any, handlers: dict[str, Any]) -> None:
    parser = subparsers.add_parser(
        "montecarlo",
        help="fly a dispersed Monte Carlo campaign (in-process engine on Dask)",
        description=__doc__.split("\n\n")[0] if __doc__ else None,
    )
    parser.add_argument("--runs", type=int, help="number of cases (default montecarlo.runs)")
    parser.add_argument("--seed", type=int, help="campaign seed (default montecarlo.seed)")
    parser.add_argument("--out", type=Path, required=True, help="campaign output directory")
    parser.add_argument(
        "--config", type=Path, help="campaign YAML (run config + montecarlo + dispersions)"
    )
    parser.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                        help="override one setting (repeatable; dispersions.*, montecarlo.*, run keys)")  # fmt: skip
    parser.add_argument("--batch-size", type=int, help="vehicles per Dask task")
    parser.add_argument("--workers", type=int,
                        help="local Dask worker processes (default: one per core; 0 = no Dask)")  # fmt: skip
    parser.add_argument(
        "--scheduler", metavar="ADDRESS", help="submit to this Dask scheduler instead"
    )
    parser.add_argument("--resume", action="store_true", help="continue the campaign in --out")
    parser.add_argument("--quiet", action="store_true", help="no progress bar")
    handlers["montecarlo"] = montecarlo_command
