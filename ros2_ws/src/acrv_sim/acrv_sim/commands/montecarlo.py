"""`./acrv montecarlo`: dispersed full 6-DOF closed-loop entries at scale, on Dask.

    ./acrv montecarlo --runs 1000 --seed 1 --out runs/mc1000 [--workers 2] [--batch-size 100]
    ./acrv montecarlo ... --scheduler tcp://host:8786      # an existing Dask cluster
    ./acrv montecarlo --out runs/mc1000 --resume            # continue an interrupted campaign
    ./acrv run --case runs/mc1000:17                        # re-fly case 17 through ROS 2
    ./acrv montecarlo --cases 20261223:4548,4:509 --out D   # named cases of any seeds, together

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
the wall-clock columns), summary.json (statistics, with each limit's count, fraction and 95 %
upper probability bound), footprint.png, histograms.png, sensitivity.md, probabilities.md (those
bounds as a table), and DIR/campaign.yaml (the resolved campaign, the input of --resume / --case).

``--cases SEED:INDEX,...`` flies only the named cases (case i of campaign seed s, drawn as that
campaign drew it) together in this process, with the campaign's configuration and ``--set``
overrides, prints a line per case and writes DIR/cases.csv and DIR/cases.parquet (the table's
columns, the rows in the order named): the hard cases of tests/data/hard_cases.csv, re-flown.
"""

from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path
from typing import Any

from acrv_gnc.modulator import ModulatorConfig
from acrv_sim.campaigns.batches import BATCH_DIR, CASE_COLUMNS
from acrv_sim.campaigns.campaign import (
    Campaign,
    CampaignError,
    CampaignLock,
    load_campaign,
    load_campaign_dir,
)
from acrv_sim.campaigns.campaign_report import format_statistics
from acrv_sim.commands.shell import EXIT_INTERRUPTED, EXIT_OK, EXIT_USAGE
from acrv_sim.engines.montecarlo import check_scheduler, fly_named_cases, run_campaign
from acrv_sim.errors import print_error


def parse_named_cases(text: str) -> list[tuple[int, int]]:
    """'SEED:INDEX,SEED:INDEX,...' -> [(seed, index)], each seed and index an integer >= 0, no
    case twice; CampaignError (one line) otherwise."""
    cases: list[tuple[int, int]] = []
    for item in text.split(","):
        seed, colon, index = item.strip().partition(":")
        if not (colon and seed.isdigit() and index.isdigit()):
            msg = f"--cases: {item.strip()!r}: expected SEED:INDEX (integers >= 0), comma-separated"
            raise CampaignError(msg)
        case = (int(seed), int(index))
        if case in cases:
            msg = f"--cases: {item.strip()!r}: named twice"
            raise CampaignError(msg)
        cases.append(case)
    return cases


def montecarlo_command(args: argparse.Namespace) -> int:
    """`./acrv montecarlo`: 0 done, 1 failed, 2 bad configuration, 130 interrupted."""
    out: Path = args.out
    if args.cases is not None:
        return _named_cases_command(args)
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
        created = not out.exists()
        out.mkdir(parents=True, exist_ok=True)
        try:
            lock = CampaignLock(out)
        except CampaignError:
            if created:
                out.rmdir()
            raise
    except (CampaignError, OSError) as error:
        return _refused(out, error)
    try:
        return _fly(args, campaign, out, workers)
    finally:
        lock.release()


def _refused(out: Path, error: CampaignError | OSError) -> int:
    """One line for a refused campaign input, or for an --out that cannot be written: exit 2."""
    if isinstance(error, CampaignError):
        print_error(str(error))
    else:
        print_error(f"--out: {out}: {error.strerror or error}: expected a writable directory")
    return EXIT_USAGE


def _fly(args: argparse.Namespace, campaign: Campaign, out: Path, workers: int) -> int:
    """The campaign of `montecarlo_command`, its directory locked."""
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
        return EXIT_INTERRUPTED
    print(format_statistics(result.statistics))
    t = result.timing
    print(
        f"wall {t['wall_time_s']:.1f} s, {t['vehicle_steps_per_s']:.3g} vehicle-steps/s, "
        f"worker peak RSS {t['max_worker_peak_rss_mb']:.0f} MB"
    )
    return EXIT_OK


def _named_cases_command(args: argparse.Namespace) -> int:
    """`./acrv montecarlo --cases ...`: 0 done, 2 bad input, 130 interrupted."""
    out: Path = args.out
    try:
        if args.resume or args.scheduler is not None or args.runs is not None:
            msg = "--cases flies the named cases in this process; drop --resume/--scheduler/--runs"
            raise CampaignError(msg)
        cases = parse_named_cases(args.cases)
        if out.exists() and any(out.iterdir()):
            msg = f"output directory {out} exists and is not empty; use another --out"
            raise CampaignError(msg)
        campaign = load_campaign(args.config, args.set, runs=1, seed=0, batch_size=len(cases))
        out.mkdir(parents=True, exist_ok=True)
    except (CampaignError, OSError) as error:
        return _refused(out, error)
    try:
        rows = fly_named_cases(campaign, cases)
    except KeyboardInterrupt:
        print("\nacrv montecarlo: interrupted; nothing written", file=sys.stderr)
        return EXIT_INTERRUPTED
    _write_named_case_table(out, rows)
    amplitude = ModulatorConfig().torque_amplitude_n_m
    print(f"{'case':>16} {'miss km':>8} {'peak g':>7} {'kW/m^2':>7} {'kPa':>6} {'max |u|/E':>9}")
    for row in rows:
        ratio = max(
            row[f"max_torque_command_{axis}_n_m"] / e
            for axis, e in zip("xyz", amplitude, strict=True)
        )
        print(
            f"{row['seed']:>10}:{row['index']:<5} {row['miss_distance_km']:8.2f} "
            f"{row['peak_load_factor_g']:7.3f} {row['peak_heat_flux_kw_m2']:7.0f} "
            f"{row['peak_dynamic_pressure_kpa']:6.1f} {ratio:9.2f}"
        )
    return EXIT_OK


def _write_named_case_table(out: Path, rows: list[dict[str, Any]]) -> None:
    """DIR/cases.parquet and DIR/cases.csv of the named cases (CASE_COLUMNS, in the order named),
    each written whole or not at all."""
    import pyarrow as pa
    import pyarrow.csv as pacsv
    import pyarrow.parquet as pq

    table = pa.table({name: [row[name] for row in rows] for name in CASE_COLUMNS})
    for name, write in (("cases.parquet", pq.write_table), ("cases.csv", pacsv.write_csv)):
        temporary = out / f".{name}.tmp"
        try:
            write(table, temporary)
            os.replace(temporary, out / name)
        finally:
            temporary.unlink(missing_ok=True)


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
    parser.add_argument("--cases", metavar="SEED:INDEX,...",
                        help="fly only these cases of any campaign seeds, together, in this process")  # fmt: skip
    parser.add_argument("--quiet", action="store_true", help="no progress bar")
    handlers["montecarlo"] = montecarlo_command
