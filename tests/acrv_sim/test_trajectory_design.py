"""Trajectory design: the checked-in reference re-flown open loop, and the design functions."""

from __future__ import annotations

import math

import numpy as np
import pytest

from acrv_gnc.guidance import ReferenceTrajectory
from acrv_gnc.guidance.geometry import target_relations
from acrv_sim.models.point_mass import PointMassModel, simulate
from acrv_sim.models.trajectory_design import DesignSettings, _Problem, target_offset_from_entry


@pytest.fixture(scope="module")
def reference() -> ReferenceTrajectory:
    return ReferenceTrajectory.load()


def test_reference_reflown_open_loop_meets_constraints(reference: ReferenceTrajectory) -> None:
    s = DesignSettings(**reference.settings)
    r0, v0 = s.entry_state()
    t_ref, bank_ref = reference.time_s, reference.bank_angle_rad

    def law(t: float, r: np.ndarray, v: np.ndarray, _o: object) -> np.ndarray:
        return np.array([np.interp(t, t_ref, bank_ref)])

    tr = simulate(
        PointMassModel(), r0, v0, law, dt_s=s.dt_s, terminal_altitude_m=s.terminal_altitude_m
    )
    miss, _, _, _ = target_relations(
        tr.terminal_time_s,
        tr.terminal_position_eci,
        tr.terminal_velocity_eci,
        s.target_position_ecef(),
    )
    assert miss[0] < 500.0
    assert tr.peak_load_factor[0] <= s.max_load_factor * 1.002
    assert tr.peak_heat_flux_w_m2[0] <= s.max_heat_flux_w_m2
    assert tr.peak_dynamic_pressure_pa[0] <= s.max_dynamic_pressure_pa
    assert tr.heat_load_j_m2[0] / 1e6 == pytest.approx(
        reference.metadata["results"]["heat_load_mj_m2"], rel=1e-3
    )


def test_settings_validation() -> None:
    with pytest.raises(ValueError, match="same length"):
        DesignSettings(bank_initial_guess_deg=[60.0])
    with pytest.raises(ValueError, match="bank_max_deg"):
        DesignSettings(bank_min_deg=50.0, bank_max_deg=40.0)
    with pytest.raises(ValueError, match="reversal_count"):
        DesignSettings(reversal_count=3)
    with pytest.raises(ValueError, match="mission limit"):
        DesignSettings(max_load_factor=4.2)


def test_load_factor_design_limit_below_the_mission_limit(reference: ReferenceTrajectory) -> None:
    # the reference is designed with margin: its design limit (the active SLSQP constraint) sits
    # below the 4 g mission limit, and the settings YAML next to the data records both
    s = reference.settings
    assert s["mission_max_load_factor"] == 4.0
    assert s["max_load_factor"] <= s["mission_max_load_factor"] - 0.3
    res = reference.metadata["results"]
    assert res["peak_load_factor"] == pytest.approx(s["max_load_factor"], abs=5e-3)
    assert res["load_factor_margin_to_mission_limit_g"] >= 0.3


def test_target_offset_is_100_km_right_of_track() -> None:
    s = DesignSettings()
    lat, lon = target_offset_from_entry(s, 2450e3, 100e3)
    assert lat == pytest.approx(s.target_latitude_deg, abs=1e-3)
    assert lon == pytest.approx(s.target_longitude_deg, abs=1e-3)


def test_objective_and_constraints_on_a_tiny_case() -> None:
    # Coarse 2 s steps: more bank -> less heat load and more g, batched FD gradient consistent.
    s = DesignSettings(dt_s=2.0, bank_nodes_energy=[0.0, 1.0], bank_initial_guess_deg=[50.0, 50.0])
    p = _Problem(s)
    x = np.array([50.0, 50.0, 320.0, 400.0])
    m = p.metrics(np.vstack([x, x + np.array([15.0, 15.0, 0.0, 0.0])]))
    assert m["heat_load_mj_m2"][1] < m["heat_load_mj_m2"][0]
    assert m["peak_load_factor"][1] > m["peak_load_factor"][0]
    g = p.gradient(x, "heat_load_mj_m2")
    assert g.shape == (4,) and g[0] + g[1] < 0.0
    cons = {c["name"]: c for c in p.constraint_functions()}
    assert cons["load_factor"]["fun"](x) == pytest.approx(
        1.0 - m["peak_load_factor"][0] / s.max_load_factor
    )
    assert math.isfinite(cons["along_track_miss"]["fun"](x))


def test_scenario_file_is_the_design_mission() -> None:
    # nominal_entry.yaml (plant engineer's schema) carries the entry state and target designed for
    assert DesignSettings.from_scenario() == DesignSettings()
