"""Scenario loading, merging, overrides and validation messages."""

from __future__ import annotations

import math

import pytest
import yaml

from acrv_sim.scenario import (
    DEFAULT_SCENARIO_PATH,
    ScenarioError,
    load_scenario,
    parse_overrides,
    resolve,
    scenario_hash,
    to_yaml,
)


def test_nominal_file_loads_with_entry_interface_and_target() -> None:
    s = load_scenario(DEFAULT_SCENARIO_PATH)
    assert s["initial"]["altitude_m"] == 120000.0
    assert s["initial"]["flight_path_angle_deg"] == -2.0
    assert s["vehicle"]["inertia_kg_m2"][1][1] == 12015.0
    assert "latitude_deg" in s["target"]


def test_overrides_merge_and_hash_changes() -> None:
    base = load_scenario()
    s = load_scenario(
        overrides=parse_overrides(["vehicle.mass_kg=5900", "vehicle.aero.model=constant"])
    )
    assert s["vehicle"]["mass_kg"] == 5900.0 and s["vehicle"]["aero"]["model"] == "constant"
    assert s["vehicle"]["inertia_kg_m2"] == base["vehicle"]["inertia_kg_m2"]  # deep merge
    assert scenario_hash(s) != scenario_hash(base)
    assert scenario_hash(resolve(yaml.safe_load(to_yaml(s)))) == scenario_hash(s)


@pytest.mark.parametrize(
    ("document", "overrides", "fragments"),
    [
        ({"vehicle": {"mass_kgg": 1.0}}, None, ["unknown key 'vehicle.mass_kgg'", "mass_kg"]),
        (None, {"vehicle.nope": "1"}, ["unknown key 'vehicle.nope'", "allowed"]),
        ({"vehicle": {"mass_kg": "heavy"}}, None, ["vehicle.mass_kg = 'heavy'", "a number"]),
        (None, {"vehicle.mass_kg": "-5"}, ["vehicle.mass_kg = -5", "> 0"]),
        ({"environment": {"atmosphere": "msis"}}, None, ["'msis'", "'us76', 'exponential'"]),
        (
            {"initial": {"attitude": "quaternion", "quaternion": [0.0, 0.0, 0.5, 0.5]}},
            None,
            ["initial.quaternion", "unit norm", "norm 0.707"],
        ),
        ({"initial": {"attitude": "quaternion"}}, None, ["initial.quaternion = None", "required"]),
        ({"rates": {"plant_hz": True}}, None, ["rates.plant_hz = True", "a number"]),
    ],
)
def test_validation_messages(document, overrides, fragments) -> None:
    with pytest.raises(ScenarioError) as info:
        resolve(document, overrides)
    for fragment in fragments:
        assert fragment in str(info.value)


def test_unit_quaternion_is_accepted() -> None:
    h = math.sqrt(0.5)
    s = resolve({"initial": {"attitude": "quaternion", "quaternion": [0.0, 0.0, h, h]}})
    assert s["initial"]["quaternion"] == [0.0, 0.0, h, h]
