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
from dataclasses import dataclass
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
from acrv_sim.recording.tables import Flight, load_run, table
from acrv_sim.recording.tables import export_run as export_run  # the notebook's export


@dataclass
class Campaign:
    """A Monte Carlo campaign: one row per case (DataFrame), its statistics, its directory."""

    cases: Any
    statistics: dict[str, Any]
    directory: Path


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
        from acrv_sim.commands.run import fly_run

        directory = Path(out) if out is not None else Path(tempfile.mkdtemp(prefix="acrv_")) / "run"
        code = fly_run(
            directory,
            config=Path(config) if config is not None else None,
            overrides=_overrides(overrides),
            seed=seed,
        )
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
    from acrv_sim.engines.montecarlo import run_campaign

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
