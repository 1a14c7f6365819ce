"""A Monte Carlo campaign flown (`./acrv montecarlo`, acrv_sim.commands.montecarlo, says what it
writes): one Dask task = one batch of consecutive case indices flown together by the in-process
engine in streaming mode (per-vehicle running statistics, no history: memory O(batch), not
O(steps)), on a local or given Dask cluster or in this process. Case i's draw depends only on
(seed, i), so results do not depend on batch size, worker or order. Each finished batch is
written as it arrives (DIR/batches/, skipped on resume); the case tables and reports at the end.
"""

from __future__ import annotations

import functools
import itertools
import math
import resource
import sys
import time
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from acrv_sim.campaigns.batches import (
    BATCH_DIR,
    RESULT_KEYS,
    BatchOutput,
    BatchTask,
    CaseColumns,
    finished_batches,
    read_cases,
    write_batch,
    write_case_files,
)
from acrv_sim.campaigns.campaign import (
    Campaign,
    CampaignError,
    resolve_campaign,
    write_campaign_file,
)
from acrv_sim.campaigns.campaign_report import (
    campaign_statistics,
    write_reports,
)
from acrv_sim.campaigns.dispersions import CaseDraw, draw_case, draw_cases
from acrv_sim.config.scenario import cut
from acrv_sim.terminal import ProgressLine

# --- one batch (a Dask task) ------------------------------------------------------------------


def fly_batch(task: BatchTask) -> BatchOutput:
    """Fly the cases of one batch together (in-process engine, streaming) -> table rows.

    serial_kernel: use the serial plant kernel (one thread per worker, as the Dask workers are
    set up); the numba-parallel kernel only pays off with idle cores.
    """
    from acrv_sim.models import plant as plant_module

    if task.serial_kernel:
        plant_module.PARALLEL_THRESHOLD = sys.maxsize
    campaign = resolve_campaign(yaml.safe_load(task.campaign_yaml))
    draws = draw_cases(campaign.dispersions, campaign.seed, task.indices)
    rows, result = _fly_draws(campaign, draws, task.batch)
    return BatchOutput(
        batch=task.batch,
        rows=rows,
        wall_time_s=result.wall_time_s,
        steps=result.steps,
        vehicle_steps=int(np.sum(result.final_step + 1)),
        peak_rss_mb=resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0,
    )


def fly_named_cases(campaign: Campaign, cases: Sequence[tuple[int, int]]) -> list[dict[str, Any]]:
    """Fly cases of any campaign seeds together in one batch: [(seed, case index)] -> table rows
    (CASE_COLUMNS, batch 0), in the order given. Case (s, i) is drawn as campaign seed s draws
    its case i (`draw_case`), so it flies as it did in that campaign with the same run
    configuration; ``campaign`` gives the run configuration and the dispersion settings."""
    draws = [draw_case(campaign.dispersions, seed, index) for seed, index in cases]
    rows, _ = _fly_draws(campaign, draws, 0)
    return rows


def _fly_draws(
    campaign: Campaign, draws: Sequence[CaseDraw], batch: int
) -> tuple[list[dict[str, Any]], Any]:
    """The draws flown together by the in-process engine (streaming) -> (rows, its result)."""
    from acrv_sim.engines.inprocess import InProcessFlight

    result = InProcessFlight.of_cases(campaign.run_config, draws).fly_streaming()
    rows = []
    for draw, summary, stats, navigation in zip(
        draws, result.summaries, result.statistics, result.navigation, strict=True
    ):
        row: dict[str, Any] = {"index": draw.index, "seed": draw.seed, "batch": batch}
        row.update(draw.table_row())
        row.update({k: summary[k] for k in RESULT_KEYS if k in summary})
        row["landing_latitude_deg"] = math.degrees(stats.landing_latitude_rad)
        row["landing_longitude_deg"] = math.degrees(stats.landing_longitude_rad)
        row.update(navigation)
        rows.append(row)
    return rows, result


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


#: The largest greeting a Dask scheduler sends on a new connection (its handshake, ~100 bytes).
MAX_DASK_GREETING_BYTES = 1 << 16


def check_scheduler(address: str, timeout_s: float = 5.0) -> None:
    """Refuse a --scheduler address that is malformed, where nothing accepts a connection, or
    (tcp://) where what answers is not a Dask scheduler (CampaignError), before the campaign
    writes anything.

    A Dask listener greets each new connection with its handshake in Dask's TCP framing: a
    little-endian uint64 byte count, then that many bytes starting with the uint64 frame count
    and the frames' lengths. Anything else (silence, an HTTP reply, a length of exabytes that
    Dask's own client would try to allocate) is not a scheduler."""
    import socket
    from urllib.parse import urlsplit

    allowed = "expected the address of a running Dask scheduler, e.g. tcp://host:8786"
    try:
        parts = urlsplit(address if "://" in address else f"tcp://{address}")
        host, port = parts.hostname, parts.port
    except ValueError:
        raise CampaignError(f"--scheduler: {cut(address)}: {allowed}") from None
    if parts.scheme not in ("tcp", "tls") or not host or port is None:
        raise CampaignError(f"--scheduler: {cut(address)}: {allowed}")
    try:
        connection = socket.create_connection((host, port), timeout=timeout_s)
    except OSError as error:
        reason = error.strerror or type(error).__name__
        raise CampaignError(
            f"--scheduler: {cut(address)}: cannot connect ({reason}); {allowed}"
        ) from None
    with connection:
        if parts.scheme == "tls":
            return  # the greeting is inside TLS; Dask's client checks it
        problem = _dask_greeting_problem(connection)
    if problem is not None:
        raise CampaignError(
            f"--scheduler: {cut(address)}: not a Dask scheduler ({problem}); {allowed}"
        )


def _read_exactly(connection: Any, n: int) -> bytes:
    data = b""
    while len(data) < n:
        chunk = connection.recv(n - len(data))
        if not chunk:
            break
        data += chunk
    return data


def _dask_greeting_problem(connection: Any) -> str | None:
    """None if `connection` starts with a Dask handshake frame (see `check_scheduler`)."""
    import struct

    try:
        head = _read_exactly(connection, 8)
        if len(head) < 8:
            return "it closed the connection without a greeting"
        (size,) = struct.unpack("<Q", head)
        if not 16 <= size <= MAX_DASK_GREETING_BYTES:
            return f"its first message announces {size} bytes"
        body = _read_exactly(connection, size)
    except TimeoutError:
        return "it sent no greeting"
    except OSError as error:
        return error.strerror or type(error).__name__
    if len(body) < size:
        return "it closed the connection within its greeting"
    (frames,) = struct.unpack_from("<Q", body)
    if not 1 <= frames <= 64 or 8 * (frames + 1) > size:
        return f"its greeting announces {frames} frames"
    lengths = struct.unpack_from(f"<{frames}Q", body, 8)
    if 8 * (frames + 1) + sum(lengths) != size:
        return "its greeting's frame lengths do not add up"
    return None


#: Batches submitted to Dask ahead of the ones running, per worker thread: enough to keep every
#: worker busy, few enough that the client and the scheduler hold O(workers) tasks, not O(cases).
TASKS_AHEAD_PER_THREAD = 2


def _execute(
    tasks: Iterator[BatchTask],
    on_done: Callable[[BatchOutput], None],
    *,
    workers: int,
    scheduler: str | None,
) -> None:
    """Run the tasks here (workers = 0), on a local Dask cluster, or on a Dask scheduler; the
    tasks are generated as the earlier ones finish (memory independent of the campaign size)."""
    if scheduler is None and workers == 0:
        for task in tasks:
            on_done(fly_batch(task))
        return
    first = next(tasks, None)
    if first is None:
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
        threads = max(sum(client.nthreads().values()), 1)

        def submit(task: BatchTask) -> Any:
            key = f"acrv-batch-{task.batch}-{task.indices[0]}"
            return client.submit(fly_batch, task, key=key, pure=False)

        pending = [first, *itertools.islice(tasks, threads * (1 + TASKS_AHEAD_PER_THREAD) - 1)]
        running = as_completed([submit(task) for task in pending])
        for future in running:
            on_done(future.result())
            future.release()
            following = next(tasks, None)
            if following is not None:
                running.add(submit(following))
    finally:
        client.close()
        if cluster is not None:
            cluster.close()


CASES_PARQUET = "cases.parquet"
CASES_CSV = "cases.csv"


@dataclass(frozen=True)
class CampaignResult:
    out: Path
    campaign: Campaign
    statistics: dict[str, Any]
    timing: dict[str, Any]

    @functools.cached_property
    def table(self) -> Any:
        """The case table (pyarrow), read from the campaign directory when first asked for."""
        return read_cases(self.out, self.campaign)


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
    tasks = (
        BatchTask(text, number, tuple(indices), serial_kernel=serial)
        for number, indices in enumerate(campaign.batches())
        if number not in done
    )
    done_cases = sum(len(campaign.batch_indices(b)) for b in done)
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
    if report:
        write_case_files(out, campaign, out / CASES_PARQUET, out / CASES_CSV)
        statistics = campaign_statistics(CaseColumns(out / CASES_PARQUET))
        write_reports(out, CaseColumns(out / CASES_PARQUET), statistics, timing, campaign)
    else:
        statistics = campaign_statistics(read_cases(out, campaign))
    return CampaignResult(out, campaign, statistics, timing)
