"""Scenario loading, merging, overrides and validation messages."""

from __future__ import annotations

import dataclasses
import math

import pytest
import yaml

from acrv_gnc.schedule import Rates
from acrv_sim.config.scenario import (
    DEFAULT_SCENARIO_PATH,
    SCHEMA,
    Scenario,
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
from acrv_sim.models.aerodynamics import trim_cg_z


def test_nominal_file_loads_with_entry_interface_and_target() -> None:
    s = load_scenario(DEFAULT_SCENARIO_PATH)
    assert s.initial.altitude_m == 120000.0
    assert s.initial.flight_path_angle_deg == -2.0
    assert s.vehicle.inertia_kg_m2[1][1] == 12015.0
    assert -90.0 <= s.target.latitude_deg <= 90.0


def test_overrides_merge_and_hash_changes() -> None:
    base = load_scenario()
    s = load_scenario(
        overrides=parse_overrides(["vehicle.mass_kg=5900", "vehicle.aero.model=constant"])
    )
    assert s.vehicle.mass_kg == 5900.0 and s.vehicle.aero.model == "constant"
    assert s.vehicle.inertia_kg_m2 == base.vehicle.inertia_kg_m2  # deep merge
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
    assert s.initial.quaternion == (0.0, 0.0, h, h)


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


def test_a_scenario_is_a_frozen_record_that_round_trips() -> None:
    s = load_scenario(overrides={"vehicle.mass_kg": "5900"})
    with pytest.raises(dataclasses.FrozenInstanceError):
        s.vehicle.mass_kg = 1.0  # type: ignore[misc]
    with pytest.raises(TypeError):
        s.vehicle.inertia_kg_m2[0][0] = 1.0  # type: ignore[index]  (tuples, not lists)
    # record -> plain dict -> YAML -> record gives the same record, and the same hash
    again = resolve(yaml.safe_load(to_yaml(s)))
    assert again == s and scenario_hash(again) == scenario_hash(s)
    # the rates section is the step protocol's own record
    assert isinstance(s.rates, Rates) and s.rates.control_period_steps == 2


def test_every_record_field_has_a_schema_rule_and_every_rule_a_field() -> None:
    def leaves(schema: dict, prefix: str = "") -> set[str]:
        out: set[str] = set()
        for key, node in schema.items():
            out |= leaves(node, f"{prefix}{key}.") if isinstance(node, dict) else {prefix + key}
        return out

    def record_leaves(value: object, prefix: str = "") -> set[str]:
        out: set[str] = set()
        for item in dataclasses.fields(value):  # type: ignore[arg-type]
            child = getattr(value, item.name)
            if dataclasses.is_dataclass(child):
                out |= record_leaves(child, f"{prefix}{item.name}.")
            else:
                out.add(prefix + item.name)
        return out

    assert leaves(SCHEMA) == record_leaves(Scenario())
    assert len(leaves(SCHEMA)) > 50


def test_default_centre_of_mass_trims_the_capsule_at_160_deg() -> None:
    """The scenario's default z_cg (typed in the config) is the Newtonian trim offset."""
    x, y, z = Scenario().vehicle.aero.cg_from_vertex_m
    assert y == 0.0
    assert z == pytest.approx(trim_cg_z(x, math.radians(160.0)), abs=1e-5)
