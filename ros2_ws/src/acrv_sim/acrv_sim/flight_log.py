"""A recorded flight (bag) as numpy time series, and the run summary computed from it."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from acrv_gnc.nodes.cdr import codec_for
from acrv_gnc.nodes.conversions import message_class_for
from acrv_gnc.topics import (
    ATTITUDE_REFERENCE,
    GUIDANCE_COMMAND,
    NAV_STATE,
    PLANT_STATE,
    RCS_COMMAND,
    TOPIC_TYPES,
    TORQUE_COMMAND,
)
from acrv_sim.bag import find_bag_dir, read_raw
from acrv_sim.summary import FlightRecord

FLIGHT_TOPICS = (
    PLANT_STATE,
    NAV_STATE,
    GUIDANCE_COMMAND,
    ATTITUDE_REFERENCE,
    TORQUE_COMMAND,
    RCS_COMMAND,
)


@dataclass
class FlightLog:
    """Every field of every step-chain topic as arrays (one row per message, in step order)."""

    topics: dict[str, dict[str, np.ndarray]]
    counts: dict[str, int]

    def __getitem__(self, topic: str) -> dict[str, np.ndarray]:
        return self.topics[topic]


def load_flight_log(path: Path, topics: tuple[str, ...] = FLIGHT_TOPICS) -> FlightLog:
    """Decode the step-chain topics of a run directory or bag into column arrays."""
    bag_dir = find_bag_dir(path)
    raw = read_raw(bag_dir, topics)
    columns: dict[str, dict[str, np.ndarray]] = {}
    for topic in topics:
        cls = message_class_for(TOPIC_TYPES[topic])
        codec = codec_for(cls)
        rows = [codec.decode(data) for _, data in raw[topic]]
        rows.sort(key=lambda r: int(r["step"]))
        if not rows:
            columns[topic] = {}
            continue
        columns[topic] = {key: np.asarray([r[key] for r in rows]) for key in rows[0]}
    return FlightLog(topics=columns, counts={t: len(raw[t]) for t in topics})


def flight_record(log: FlightLog) -> FlightRecord:
    """The summary's view of a flight log (ends at the last plant state)."""
    state = log[PLANT_STATE]
    reference = log[ATTITUDE_REFERENCE]
    final_step = int(state["step"][-1])
    thrusters = log[RCS_COMMAND]
    guidance = log[GUIDANCE_COMMAND]

    def at_or_before(columns: dict[str, np.ndarray], key: str, default: Any) -> Any:
        if not columns:
            return default
        index = np.nonzero(columns["step"] <= final_step)[0]
        return columns[key][index[-1]] if index.size else default

    keep = reference["step"] <= final_step if reference else np.zeros(0, dtype=bool)
    return FlightRecord(
        state_step=state["step"].astype(np.int64),
        time_s=state["time_s"],
        latitude_rad=state["latitude_rad"],
        longitude_rad=state["longitude_rad"],
        altitude_m=state["altitude_m"],
        heading_rad=state["heading_rad"],
        load_factor_g=state["load_factor_g"],
        heat_flux_w_m2=state["heat_flux_w_m2"],
        heat_load_j_m2=state["heat_load_j_m2"],
        dynamic_pressure_pa=state["dynamic_pressure_pa"],
        orientation=state["orientation"],
        reference_step=reference["step"][keep].astype(np.int64)
        if reference
        else np.zeros(0, np.int64),
        reference_orientation=reference["orientation"][keep] if reference else np.zeros((0, 4)),
        propellant_used_kg=float(at_or_before(thrusters, "propellant_used_kg", 0.0)),
        thruster_firings=int(np.sum(at_or_before(thrusters, "firing_count", np.zeros(3)))),
        bank_reversals=int(at_or_before(guidance, "reversal_count", 0)),
    )
