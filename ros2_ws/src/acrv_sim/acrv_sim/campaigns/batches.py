"""One batch of a campaign (a Dask task: consecutive cases flown together by the in-process
engine, streaming statistics) and the batch files: DIR/batches/batch_NNNNN.parquet, each with a
sha256 of its values in its metadata (what --resume trusts), read back as the case table.
"""

from __future__ import annotations

import json
import math
import os
import sys
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from acrv_sim.analysis.navigation_consistency import NAVIGATION_KEYS
from acrv_sim.analysis.summary import SUMMARY_KEYS
from acrv_sim.campaigns.campaign import (
    Campaign,
    CampaignError,
    load_campaign_dir,
    parse_case_spec,
)
from acrv_sim.campaigns.dispersions import (
    DISPERSION_NAMES,
    draw_cases,
)

BATCH_DIR = "batches"
#: summary columns left out of the case table: they depend on the machine, not on the case
WALL_CLOCK_KEYS = ("wall_time_s", "real_time_factor")
RESULT_KEYS = (
    *(k for k in SUMMARY_KEYS if k not in (*WALL_CLOCK_KEYS, "seed")),
    "landing_latitude_deg",
    "landing_longitude_deg",
)
CASE_COLUMNS = ("index", "seed", "batch", *DISPERSION_NAMES, *RESULT_KEYS, *NAVIGATION_KEYS)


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
        for b in range(campaign.batch_count)
    ]
    table = pa.concat_tables(tables)
    return table.sort_by("index")


def write_case_files(out: Path, campaign: Campaign, parquet: Path, csv: Path) -> None:
    """The case table (`read_cases`) as one Parquet and one CSV file, streamed batch file by
    batch file (memory of one batch, whatever the number of cases); each written whole or not
    at all (temporary files, then renames)."""
    import pyarrow.csv as pacsv
    import pyarrow.parquet as pq

    temporary = [path.with_name(f".{path.name}.tmp") for path in (parquet, csv)]
    try:
        parquet_writer = csv_writer = None
        for number in range(campaign.batch_count):
            table = pq.read_table(batch_path(out, number)).replace_schema_metadata(None)
            table = table.sort_by("index")  # batches hold consecutive cases: in order overall
            if parquet_writer is None:
                parquet_writer = pq.ParquetWriter(temporary[0], table.schema)
                csv_writer = pacsv.CSVWriter(temporary[1], table.schema)
            parquet_writer.write_table(table)
            assert csv_writer is not None
            csv_writer.write_table(table)
        for writer in (parquet_writer, csv_writer):
            if writer is not None:
                writer.close()
        os.replace(temporary[0], parquet)
        os.replace(temporary[1], csv)
    finally:
        for path in temporary:
            path.unlink(missing_ok=True)


class CaseColumns:
    """The case table of a Parquet file read one column at a time (`column`, `num_rows`,
    `column_names` as a pyarrow Table has them): the statistics and figures hold only the
    columns they use."""

    def __init__(self, path: Path) -> None:
        import pyarrow.parquet as pq

        self._file = pq.ParquetFile(path)
        self.num_rows = self._file.metadata.num_rows
        self.column_names = list(self._file.schema_arrow.names)

    def column(self, name: str) -> Any:
        return self._file.read(columns=[name]).column(name)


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
