"""One in-process flight of a run configuration with the attitude law's command at every control
tick: the fixture body of the flown-requirement tests."""

from __future__ import annotations

from typing import Any

import numpy as np

from acrv_sim.analysis.summary import flight_summary
from acrv_sim.config.run_config import RunConfig
from acrv_sim.engines.inprocess import InProcessFlight


def fly_with_commands(config: RunConfig) -> dict[str, Any]:
    """summary (flight_summary of the record), commands (ticks, 3) [N m] of the attitude law
    before the modulator, propellant [kg] the plant lost (truth, not the modulator's count);
    truth and nav, the last control tick's true and navigated state; sigma, the navigation
    filter's 1-sigma at the end (None with truth navigation)."""
    commands: list[np.ndarray] = []
    last: dict[str, Any] = {}

    def tick(k: int, truth: Any, nav: Any, command: Any, ref: Any, att: Any) -> None:
        commands.append(np.asarray(att["torque"], dtype=float).reshape(3))
        last.update(truth=truth, nav=nav)

    flight = InProcessFlight(config)
    result = flight.fly(control_tick=tick)
    navigator = flight.navigation.navigator
    target_latitude_rad, target_longitude_rad = config.target_rad
    summary = flight_summary(
        result.records[0],
        target_latitude_rad=target_latitude_rad,
        target_longitude_rad=target_longitude_rad,
        approach_azimuth_rad=config.approach_azimuth_rad,
        end_altitude_m=config.scenario.termination.altitude_m,
        wall_time_s=result.wall_time_s,
        engine="inprocess",
        seed=config.seed,
        config_hash=config.hash(),
    )
    mass = float(config.scenario.vehicle.mass_kg)
    propellant = mass - float(np.asarray(result.final_outputs[0]["mass_kg"]).reshape(-1)[0])
    return {
        "summary": summary,
        "commands": np.asarray(commands),
        "propellant": propellant,
        "sigma": None if navigator is None else navigator.sigma()[0],
        **last,
    }
