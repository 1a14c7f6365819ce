"""The harder world's nominal (config/real_world.yaml) flown in-process in the ins_gnss mode with
its navigation output smoothing (tau = 0.5 s, docs/navigation.md "Output smoothing"), against
the GNC requirement on the thrusters' authority (issue "GNC qualified"): the attitude law's
continuous torque command u within the thruster amplitude E = 800/200/400 N m (paper
Eq. 53-55) on every axis at every control tick of the flight. Also held: the published
navigation at the last tick is within the filter's own 3-sigma of the truth (the smoothing's
lag does not take the output outside what the filter claims).
"""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest

from acrv_sim.config.run_config import CONFIG_DIR, load_run_config
from acrv_sim.engines.inprocess import InProcessFlight

E_N_M = np.array([800.0, 200.0, 400.0])  # paper Eq. 53-55


@pytest.fixture(scope="module")
def flown() -> dict[str, Any]:
    config = load_run_config(
        CONFIG_DIR / "real_world.yaml", ["flight_software.navigation.mode=ins_gnss"]
    )
    assert config.flight_software["navigation"]["output_smoothing_time_s"] > 0.0
    flight = InProcessFlight(config)
    commands: list[np.ndarray] = []
    last: dict[str, Any] = {}

    def tick(k: int, truth: Any, nav: Any, command: Any, ref: Any, att: Any) -> None:
        commands.append(np.asarray(att["torque"], dtype=float).reshape(3))
        last.update(truth=truth, nav=nav)

    flight.fly(control_tick=tick)
    navigator = flight.navigation.navigator
    assert navigator is not None
    return {"commands": np.asarray(commands), "sigma": navigator.sigma()[0], **last}


def test_command_within_e_at_every_tick_of_the_flight(flown: dict[str, Any]) -> None:
    u = np.abs(flown["commands"])
    assert u.shape[0] > 25000  # every 50 Hz tick of a 9-minute flight, the first included
    assert np.all(u.max(axis=0) <= E_N_M), u.max(axis=0) / E_N_M


def test_published_navigation_within_the_filter_3_sigma_at_the_end(flown: dict[str, Any]) -> None:
    truth, nav, sigma = flown["truth"], flown["nav"], flown["sigma"]
    for key, block in (("position_eci", slice(0, 3)), ("velocity_eci", slice(3, 6))):
        error = np.asarray(truth[key], float).reshape(3) - np.asarray(nav[key], float).reshape(3)
        assert np.linalg.norm(error) <= 3.0 * np.linalg.norm(sigma[block]), key
