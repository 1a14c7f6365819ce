"""Scenario loading, merging, overrides and validation messages."""

from __future__ import annotations

import math

import pytest
import yaml

from acrv_sim.config.scenario import (
    DEFAULT_SCENARIO_PATH,
    ScenarioError,
    inertia_problem,
    load_scenario,
    load_yaml_text,
    parse_overrides,
    resolve,
    scenario_hash,
    show,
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
        ({"vehicle": {"mass_kgg": 1.0}}, None, ["vehicle.mass_kgg: unknown key", "mass_kg"]),
        (None, {"vehicle.nope": "1"}, ["vehicle.nope: unknown key", "allowed"]),
        ({"vehicle": {"mass_kg": "heavy"}}, None, ["vehicle.mass_kg: 'heavy'", "a finite number"]),
        (None, {"vehicle.mass_kg": "-5"}, ["vehicle.mass_kg: -5", "> 0"]),
        ({"environment": {"atmosphere": "msis"}}, None, ["'msis'", "'us76', 'exponential'"]),
        (
            {"initial": {"attitude": "quaternion", "quaternion": [0.0, 0.0, 0.5, 0.5]}},
            None,
            ["initial.quaternion", "unit norm", "norm 0.707"],
        ),
        ({"initial": {"attitude": "quaternion"}}, None, ["initial.quaternion: None", "required"]),
        ({"rates": {"plant_hz": True}}, None, ["rates.plant_hz: True", "a finite number"]),
        (None, {"vehicle.mass_kg": ".nan"}, ["vehicle.mass_kg: nan", "not finite"]),
        (None, {"initial.latitude_deg": "91"}, ["initial.latitude_deg: 91", "[-90, 90]"]),
        (None, {"target.longitude_deg": "-1e3"}, ["target.longitude_deg: -1000", "[-360, 360]"]),
        (None, {"termination.max_time_s": "1e9"}, ["termination.max_time_s", "<= 86400"]),
        (
            {"vehicle": {"inertia_kg_m2": [[1.0, 0.5, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]]}},
            None,
            ["vehicle.inertia_kg_m2", "not symmetric"],
        ),
        (
            {"vehicle": {"delta_inertia_kg_m2": [[-9000.0, 0, 0], [0, 0, 0], [0, 0, 0]]}},
            None,
            ["vehicle.delta_inertia_kg_m2", "J0 + Delta J", "not positive definite"],
        ),
        (
            {"initial": {"state_frame": "eci", "position_eci_m": [1.0, 0.0, 0.0]}},
            None,
            ["initial.position_eci_m", "norm >= 6e+06"],
        ),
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


@pytest.mark.parametrize(
    ("text", "value"),
    [
        ("1e30", 1e30),
        ("1E-3", 1e-3),
        ("-2.5e+3", -2500.0),
        (".5", 0.5),
        ("5900", 5900),
        ("2.", 2.0),
    ],
)
def test_float_spellings_are_numbers(text: str, value: float) -> None:
    assert load_yaml_text(text) == value
    assert load_yaml_text(f"a: {text}") == {"a": value}


def test_user_yaml_refuses_anchors_and_aliases() -> None:
    for text in ("a: &x 1\nb: *x\n", "a: &x [1]\n", "*x"):
        with pytest.raises(yaml.YAMLError, match="anchors and aliases"):
            load_yaml_text(text)
    assert load_yaml_text("a: [1, 2]") == {"a": [1, 2]}


def test_inertia_matrix_checks() -> None:
    assert inertia_problem([[2.0, 0, 0], [0, 3.0, 0], [0, 0, 4.0]]) is None
    assert "not a finite" in str(inertia_problem([[math.nan, 0, 0], [0, 1, 0], [0, 0, 1]]))
    assert "not positive definite" in str(inertia_problem([[1, 0, 0], [0, 1, 0], [0, 0, 0]]))
    assert "triangle inequality" in str(inertia_problem([[1, 0, 0], [0, 1, 0], [0, 0, 3]]))


def test_echoed_values_are_bounded() -> None:
    assert "..." in show("x" * 10_000) and len(show("x" * 10_000)) <= 80
    nested: list = ["lol"] * 9
    for _ in range(30):  # a "billion laughs" structure (shared references, 9^30 leaves)
        nested = [nested] * 9
    assert len(show(nested)) <= 80
