"""The notebook API: the same code as ./acrv, with every time series as a pandas DataFrame.

    from acrv_sim import api

    flight = api.fly(overrides={"termination.max_time_s": 300})       # in-process, seconds
    flight.summary["peak_load_factor_g"]
    state = flight.topics["/acrv/plant/state"]                          # indexed by sim time, s
    state[["altitude_m", "load_factor_g"]].plot()
    run = api.load_run("runs/nominal")                                  # any ./acrv run directory
    cases = api.campaign(runs=20, seed=1).cases                         # a Monte Carlo campaign

Columns are the message fields in SI units, named as in acrv_msgs (`altitude_m`,
`bank_angle_rad`, ...); a vector field becomes `<field>_x/_y/_z` (quaternions `_x/_y/_z/_w`), a
fixed array `<field>_0, _1, ...`; the index is `time_s`, the sim time of the header stamp.
`fly(engine="inprocess")` gives the tasks' values at every control tick (50 Hz; the plant state
sampled there too), `fly(engine="ros")` and `load_run` what the bag recorded, at every rate.
In the ins_gnss navigation mode both also give the sensor topics (`/acrv/sensors/imu` at every
plant step, `/acrv/sensors/gnss/fix` and `/acrv/sensors/gnss/velocity` at each release, indexed
by the fix's epoch) with the values the navigation reads from them
(`acrv_gnc.sensor_messages`: `angular_velocity_x/_y/_z` rad/s, `linear_acceleration_x/_y/_z`
m/s^2, `latitude_deg`, `longitude_deg`, `altitude_m`, `status` (0 fix, -1 none),
`position_variance_m2`, `velocity_ecef_m_s_x/_y/_z`, `velocity_variance_m2_s2`).
The summary is the one `./acrv run` writes (`acrv_sim.analysis.summary.summarise`).
"""

from __future__ import annotations

import json
import tempfile
import time
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from acrv_gnc.topics import (
    ATTITUDE_REFERENCE,
    GNSS_FIX,
    GNSS_VELOCITY,
    GUIDANCE_COMMAND,
    IMU,
    NAV_STATE,
    PLANT_STATE,
    TORQUE_COMMAND,
)

#: vector groups of the messages and their column suffixes
_QUATERNION_FIELDS = ("orientation",)


@dataclass
class Flight:
    """One flight: its summary (the summary.json of ./acrv run), one DataFrame per topic, and the
    run directory it came from (None for an in-process flight kept in memory)."""

    summary: dict[str, Any]
    topics: dict[str, Any] = field(default_factory=dict)  # topic -> pandas.DataFrame
    directory: Path | None = None


@dataclass
class Campaign:
    """A Monte Carlo campaign: one row per case (DataFrame), its statistics, its directory."""

    cases: Any
    statistics: dict[str, Any]
    directory: Path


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


def _overrides(overrides: Mapping[str, Any] | list[str] | None) -> list[str]:
    if overrides is None:
        return []
    if isinstance(overrides, list):
        return list(overrides)
    return [f"{key}={json.dumps(value) if not isinstance(value, str) else value}"
            for key, value in overrides.items()]  # fmt: skip


def fly(
    config: str | Path | None = None,
    overrides: Mapping[str, Any] | list[str] | None = None,
    engine: str = "inprocess",
    seed: int | None = None,
    out: str | Path | None = None,
) -> Flight:
    """Fly one entry: `config` a run configuration file (default the nominal entry), `overrides`
    {dotted key: value} or ["key=value", ...] as --set, `seed` as --seed. engine="ros" starts the
    six nodes and the recorder exactly as `./acrv run` does (in `out`, default a temporary
    directory) and loads the bag; "inprocess" flies in this process and keeps its values."""
    if engine == "ros":
        from acrv_sim import cli

        directory = Path(out) if out is not None else Path(tempfile.mkdtemp(prefix="acrv_")) / "run"
        argv = ["run", "--quiet", "--out", str(directory)]
        argv += ["--config", str(config)] if config is not None else []
        argv += ["--seed", str(seed)] if seed is not None else []
        for item in _overrides(overrides):
            argv += ["--set", item]
        code = cli.main(argv)
        if code != 0:
            raise RuntimeError(f"./acrv run failed (exit {code}); see {directory}/logs")
        return load_run(directory)
    if engine != "inprocess":
        raise ValueError(f"engine: {engine!r}: expected 'inprocess' or 'ros'")
    from acrv_sim.analysis.summary import summarise
    from acrv_sim.config.run_config import load_run_config
    from acrv_sim.engines.inprocess import InProcessFlight

    run_config = load_run_config(
        Path(config) if config is not None else None, _overrides(overrides), seed
    )
    ticks: dict[str, list[dict[str, Any]]] = {
        PLANT_STATE: [],
        NAV_STATE: [],
        GUIDANCE_COMMAND: [],
        ATTITUDE_REFERENCE: [],
        TORQUE_COMMAND: [],
    }
    plant_hz = run_config.rates.plant_hz
    initial_time_s = run_config.scenario.initial.time_s

    def control_tick(
        k: int,
        truth: dict[str, Any],
        nav: dict[str, Any],
        command: dict[str, Any],
        reference: dict[str, Any],
        torque: dict[str, Any],
    ) -> None:
        time_s = initial_time_s + k / plant_hz
        values = {PLANT_STATE: {key: np.asarray(v)[0] for key, v in truth.items()}}
        values |= {NAV_STATE: nav, GUIDANCE_COMMAND: command}
        values |= {ATTITUDE_REFERENCE: reference, TORQUE_COMMAND: torque}
        for topic, row in values.items():
            ticks[topic].append({"step": k, **row, "time_s": time_s})

    sensor_rows: dict[str, list[dict[str, Any]]] = {IMU: [], GNSS_FIX: [], GNSS_VELOCITY: []}

    def sensor_step(k: int, t: float, sensors: Any) -> None:
        from acrv_gnc.sensor_messages import sensor_topic_values

        sample = sensors.last_imu
        imu, fix, velocity = sensor_topic_values(
            t, sample.delta_theta_rad, sample.delta_v_m_s, sample.dt_s, sensors.last_fix
        )
        for topic, row in ((IMU, imu), (GNSS_FIX, fix), (GNSS_VELOCITY, velocity)):
            if row is not None:
                sensor_rows[topic].append(row)

    started = time.monotonic()
    result = InProcessFlight(run_config).fly(control_tick=control_tick, sensor_step=sensor_step)
    summary = summarise(
        result.records[0], run_config, wall_time_s=time.monotonic() - started, engine="inprocess"
    )
    topics = {}
    for topic, rows in ticks.items():
        keys = [key for key in rows[0] if np.ndim(rows[0][key]) <= 1]
        topics[topic] = table({key: np.stack([np.asarray(r[key]) for r in rows]) for key in keys})
    for topic, rows in sensor_rows.items():  # as the bag's flight log decodes them
        if rows:
            topics[topic] = table({key: np.asarray([r[key] for r in rows]) for key in rows[0]})
    return Flight(summary=summary, topics=topics, directory=None)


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


def campaign(
    runs: int = 20,
    seed: int = 1,
    overrides: Mapping[str, Any] | list[str] | None = None,
    config: str | Path | None = None,
    workers: int = 0,
    out: str | Path | None = None,
) -> Campaign:
    """A Monte Carlo campaign as `./acrv montecarlo` flies it (workers=0: in this process, no
    Dask), written to `out` (default a temporary directory); the case table as a DataFrame."""
    from acrv_sim.campaigns.campaign import load_campaign
    from acrv_sim.campaigns.montecarlo import run_campaign

    directory = Path(out) if out is not None else Path(tempfile.mkdtemp(prefix="acrv_mc_"))
    definition = load_campaign(
        Path(config) if config is not None else None,
        _overrides(overrides),
        runs=runs,
        seed=seed,
        batch_size=None,
    )
    result = run_campaign(definition, directory, workers=workers, show_progress=False)
    return Campaign(
        cases=result.table.to_pandas(), statistics=result.statistics, directory=directory
    )


def export_command(args: Any) -> int:
    """`./acrv export DIR --format parquet|csv [--out DIR2]`: 0 written, 2 bad input."""
    from acrv_sim.errors import print_error
    from acrv_sim.files import check_writable
    from acrv_sim.recording.flight_log import BagReadError

    try:
        if args.out is not None:
            check_writable(args.out)
        written = export_run(args.directory, args.format, args.out)
    except (FileNotFoundError, BagReadError, ValueError) as error:
        print_error(str(error))
        return 2
    for path in written:
        print(path)
    return 0


def register(subparsers: Any, handlers: dict[str, Any]) -> None:
    parser = subparsers.add_parser(
        "export",
        help="write each topic of a run's bag as a parquet or csv table (pandas, PlotJuggler)",
        description=(
            "One file per step-chain topic of a ./acrv run directory: columns are the message "
            "fields in SI units (vectors split into _x/_y/_z), indexed by sim time (time_s)."
        ),
    )
    parser.add_argument("directory", type=Path, help="a run directory (or its bag)")
    parser.add_argument("--format", choices=("parquet", "csv"), default="parquet")
    parser.add_argument("--out", type=Path, help="output directory (default DIR/export)")
    handlers["export"] = export_command
