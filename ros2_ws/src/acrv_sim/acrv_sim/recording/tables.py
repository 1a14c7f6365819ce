"""A run directory's bag as pandas tables (the notebook API's `load_run`, `./acrv export`):
one DataFrame per topic, columns the message fields in SI units (a vector `<field>_x/_y/_z`,
quaternions `_x/_y/_z/_w`, a fixed array `<field>_0, _1, ...`), indexed by sim time `time_s`."""

from __future__ import annotations

import json
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

#: vector groups of the messages and their column suffixes
_QUATERNION_FIELDS = ("orientation",)


@dataclass
class Flight:
    """One flight: its summary (the summary.json of ./acrv run), one DataFrame per topic, and the
    run directory it came from (None for an in-process flight kept in memory)."""

    summary: dict[str, Any]
    topics: dict[str, Any] = field(default_factory=dict)  # topic -> pandas.DataFrame
    directory: Path | None = None


def table(columns: Mapping[str, Any]) -> Any:
    """A DataFrame of message columns (arrays of one row per message): vectors split into
    `_x/_y/_z` (`_w`), fixed arrays into `_0, _1, ...`, indexed by `time_s`."""
    import pandas as pd

    flat: dict[str, np.ndarray] = {}
    for name, values in columns.items():
        array = np.asarray(values)
        if array.ndim == 1:
            flat[name] = array
        elif array.ndim == 2 and array.shape[1] in (3, 4) and array.dtype.kind == "f":
            axes = "xyzw" if array.shape[1] == 4 or name in _QUATERNION_FIELDS else "xyz"
            for i in range(array.shape[1]):
                flat[f"{name}_{axes[i]}"] = array[:, i]
        else:
            for i in range(array.reshape(array.shape[0], -1).shape[1]):
                flat[f"{name}_{i}"] = array.reshape(array.shape[0], -1)[:, i]
    frame = pd.DataFrame(flat)
    if "time_s" in frame:
        frame = frame.set_index("time_s")
    return frame


def load_run(directory: str | Path) -> Flight:
    """A run directory of ./acrv run: summary.json and, if it has a bag, one DataFrame per
    step-chain and sensor topic (every message the recorder wrote)."""
    from acrv_sim.recording.bag import find_bag_dir
    from acrv_sim.recording.flight_log import RUN_TOPICS, load_flight_log

    path = Path(directory)
    summary_file = path / "summary.json"
    summary = json.loads(summary_file.read_text()) if summary_file.exists() else {}
    topics: dict[str, Any] = {}
    try:
        find_bag_dir(path)
    except FileNotFoundError:
        return Flight(summary=summary, topics=topics, directory=path)
    log = load_flight_log(path, RUN_TOPICS)
    for topic, columns in log.topics.items():
        if columns:
            topics[topic] = table(columns)
    return Flight(summary=summary, topics=topics, directory=path)


def export_run(
    directory: str | Path, fmt: str = "parquet", out: str | Path | None = None
) -> list[Path]:
    """Write each topic of a run's bag as one file (parquet or csv) into `out` (default
    DIR/export), named after the topic (/acrv/plant/state -> acrv_plant_state.parquet); the
    files written."""
    if fmt not in ("parquet", "csv"):
        raise ValueError(f"--format: {fmt}: expected parquet or csv")
    if not Path(directory).is_dir():
        raise FileNotFoundError(f"{directory}: not a directory (expected a ./acrv run directory)")
    flight = load_run(directory)
    if not flight.topics:
        raise FileNotFoundError(f"{directory}: no bag (an in-process run records none)")
    target = Path(out) if out is not None else Path(directory) / "export"
    target.mkdir(parents=True, exist_ok=True)
    written = []
    for topic, frame in flight.topics.items():
        path = target / f"{topic.strip('/').replace('/', '_')}.{fmt}"
        if fmt == "parquet":
            frame.to_parquet(path)
        else:
            frame.to_csv(path, float_format="%.17g")  # every double exactly
        written.append(path)
    return written
