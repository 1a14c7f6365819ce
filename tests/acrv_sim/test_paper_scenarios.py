"""The paper's own 6-DOF cases as configurations (config/paper_continuous.yaml, paper_modulated.yaml).

Truths: the paper's printed initial conditions (Eq. 51-52, here multiplied out by hand) and its
Fig. 2 claim that C "recovers the off-nominal initial condition in about 50 s": the quaternion
error of the continuous-torque case is below 2e-3 from 50 s on (the issue's acceptance bound).
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import yaml

from acrv_sim.config.run_config import load_run_config
from acrv_sim.engines.inprocess import InProcessFlight
from acrv_sim.models.plant import initial_state_from_scenario

CONFIG = Path(__file__).resolve().parents[2] / "ros2_ws" / "src" / "acrv_sim" / "config"
CONTINUOUS = CONFIG / "paper_continuous.yaml"
MODULATED = CONFIG / "paper_modulated.yaml"


def _hamilton(p: np.ndarray, q: np.ndarray) -> np.ndarray:
    """p (x) q for (x, y, z, w) quaternions, written out."""
    px, py, pz, pw = p
    qx, qy, qz, qw = q
    return np.array(
        [
            pw * qx + qw * px + py * qz - pz * qy,
            pw * qy + qw * py + pz * qx - px * qz,
            pw * qz + qw * pz + px * qy - py * qx,
            pw * qw - px * qx - py * qy - pz * qz,
        ]
    )


@pytest.mark.parametrize("path", [CONTINUOUS, MODULATED])
def test_initial_mismatch_is_the_papers_eq_51_52(path: Path) -> None:
    q_hat0 = np.array([0.7272, 0.1207, -0.6426, -0.2091])
    q0 = np.array([0.7268, 0.14, -0.6274, -0.2419])
    q_hat0, q0 = q_hat0 / np.linalg.norm(q_hat0), q0 / np.linalg.norm(q0)
    conj = np.array([-q_hat0[0], -q_hat0[1], -q_hat0[2], q_hat0[3]])
    offset = _hamilton(conj, q0)  # q0 = q_hat0 (x) offset
    document = yaml.safe_load(path.read_text())
    np.testing.assert_allclose(document["initial"]["attitude_offset_quaternion"], offset, atol=1e-8)
    # The plant starts rotated by that offset from the entry attitude of the nominal scenario.
    config = load_run_config(path)
    nominal = load_run_config()
    _, _, q_start, w_start = initial_state_from_scenario(config.scenario)
    _, _, q_nominal, _ = initial_state_from_scenario(nominal.scenario)
    angle = 2.0 * math.acos(min(1.0, abs(float(np.dot(q_start, q_nominal)))))
    assert math.degrees(angle) == pytest.approx(4.70, abs=0.01)
    # ... about body axes (q0 = q_nominal (x) offset, not offset (x) q_nominal).
    expected = _hamilton(q_nominal, offset)
    assert abs(float(np.dot(q_start, expected))) == pytest.approx(1.0, abs=1e-12)
    # Eq. 52: w_hat0 - w0 = (0.0008, 0.001, -0.002) with w_hat0 = 0 (first H(s) sample).
    np.testing.assert_allclose(-w_start, [0.0008, 0.001, -0.002])
    # 2 % inertia uncertainty: J = 1.02 J0 on the diagonal.
    vehicle = config.scenario.vehicle
    J = np.asarray(vehicle.inertia_kg_m2) + np.asarray(vehicle.delta_inertia_kg_m2)
    np.testing.assert_allclose(np.diag(J), 1.02 * np.diag(vehicle.inertia_kg_m2), rtol=1e-4)


def _quaternion_error_history(config: Any) -> np.ndarray:
    rows: list[tuple[float, float]] = []

    def tick(k: int, truth: Any, nav: Any, command: Any, ref: Any, att: Any) -> None:
        e = np.asarray(att["quaternion_error"], dtype=float).reshape(4)
        rows.append((float(nav["time_s"]), float(np.linalg.norm(e[:3]))))

    InProcessFlight(config).fly(control_tick=tick)
    return np.asarray(rows)


def test_continuous_case_recovers_the_initial_mismatch_in_50_s() -> None:
    history = _quaternion_error_history(load_run_config(CONTINUOUS))
    t, error = history[:, 0], history[:, 1]
    assert error[0] > 0.02  # the Eq. 51 mismatch (about 0.03)
    # The paper's law: recovered within 50 s, until the first bank manoeuvre (about 220 s).
    window = (t >= 50.0) & (t <= 200.0)
    assert error[window].max() <= 2e-3
    # With this repository's feedforward and manoeuvre limits: for the whole flight after 50 s.
    ours = load_run_config(
        CONTINUOUS,
        [
            "flight_software.attitude_controller.reference_feedforward=true",
            "flight_software.itae.manoeuvre_limits=true",
        ],
    )
    history = _quaternion_error_history(ours)
    assert history[history[:, 0] >= 50.0, 1].max() <= 2e-3


def test_continuous_actuator_applies_the_commanded_torque() -> None:
    from acrv_sim.models.plant import PlantCore

    config = load_run_config(
        None,
        [
            "vehicle.rcs.actuator=continuous",
            "flight_software.modulator.continuous=true",
            "environment.gravity=none",
            "initial.altitude_m=1000000",  # no air: Euler's equation alone, w = M t / J
        ],
    )
    plant = PlantCore(config.scenario)
    for _ in range(100):  # 1 s at 100 Hz
        plant.step(np.ones((1, 12), dtype=bool), np.array([[100.0, 0.0, 0.0]]))
    w = plant.outputs()["angular_velocity"][0]
    np.testing.assert_allclose(w, [100.0 / 8889.0, 0.0, 0.0], rtol=1e-9, atol=1e-12)
    assert plant.outputs()["propellant_used_kg"][0] == 0.0  # the on-mask is ignored


def test_continuous_plant_needs_the_continuous_modulator() -> None:
    from acrv_sim.config.run_config import ConfigError

    with pytest.raises(ConfigError, match=r"modulator\.continuous"):
        load_run_config(None, ["vehicle.rcs.actuator=continuous"])
