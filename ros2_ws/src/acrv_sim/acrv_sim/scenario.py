"""YAML scenarios for the plant: defaults (the paper's ACRV, DESIGN.md section 5 entry interface),
deep-merged with a file and with dotted ``key=value`` overrides, validated against an explicit schema.

    scenario = load_scenario("config/nominal_entry.yaml", overrides={"vehicle.mass_kg": "5900"})
    scenario["vehicle"]["mass_kg"]  -> 5900.0
    scenario_hash(scenario), to_yaml(scenario)

A scenario is a plain nested dict of validated values (degrees only where a key ends in ``_deg``).
Errors raise :class:`ScenarioError` naming the key, the value and what is allowed.
"""

from __future__ import annotations

import copy
import hashlib
import json
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import yaml

from acrv_gnc.constants import (
    HEAT_SHIELD_RADIUS_M,
    INERTIA_NOMINAL_KG_M2,
    RCS_ISP_S,
    VEHICLE_DIAMETER_M,
    VEHICLE_MASS_KG,
    VEHICLE_REFERENCE_AREA_M2,
)
from acrv_sim.models.aerodynamics import DEFAULT_X_CG_FROM_VERTEX_M, DEFAULT_Z_CG_M

DEFAULT_SCENARIO_PATH = Path(__file__).resolve().parents[1] / "config" / "nominal_entry.yaml"


class ScenarioError(ValueError):
    """A scenario key, type or value is not allowed."""


@dataclass(frozen=True)
class Field:
    """One leaf of the schema: kind in {"float", "int", "str", "bool", "vector", "matrix3"}."""

    kind: str
    default: Any
    choices: tuple[str, ...] | None = None
    length: int | None = None
    nullable: bool = False
    minimum: float | None = None
    exclusive_minimum: bool = False
    unit_norm: bool = False
    doc: str = ""


def _f(default: float, minimum: float | None = None, strict: bool = False, doc: str = "") -> Field:
    return Field("float", default, minimum=minimum, exclusive_minimum=strict, doc=doc)


def _v(default: list[float] | None, length: int = 3, **kw: Any) -> Field:
    return Field("vector", default, length=length, **kw)


_INERTIA = [[INERTIA_NOMINAL_KG_M2[i] if i == j else 0.0 for j in range(3)] for i in range(3)]

SCHEMA: dict[str, Any] = {
    "name": Field("str", "nominal_entry"),
    "description": Field("str", "ACRV nominal entry (paper vehicle, DESIGN.md section 5)"),
    "seed": Field("int", 0, minimum=0),
    "vehicle": {
        "name": Field("str", "acrv"),
        "mass_kg": _f(VEHICLE_MASS_KG, 0.0, True, "initial mass"),
        "inertia_kg_m2": Field("matrix3", _INERTIA, doc="J0, paper Eq. 45"),
        "delta_inertia_kg_m2": Field("matrix3", [[0.0] * 3 for _ in range(3)], doc="Delta J"),
        "reference_area_m2": _f(VEHICLE_REFERENCE_AREA_M2, 0.0, True),
        "reference_length_m": _f(VEHICLE_DIAMETER_M, 0.0, True),
        "nose_radius_m": _f(HEAT_SHIELD_RADIUS_M, 0.0, True, "Sutton-Graves Rn"),
        "aero": {
            "model": Field("str", "newtonian", choices=("newtonian", "constant")),
            "cg_from_vertex_m": _v([DEFAULT_X_CG_FROM_VERTEX_M, 0.0, round(DEFAULT_Z_CG_M, 5)]),
            "force_scale": _f(1.0, 0.0, False, "multiplier on force and static moment"),
            "drag_coefficient": _f(1.3697, 0.0),
            "lift_coefficient": _f(0.0),
            "damping_lengths_m": _v([VEHICLE_DIAMETER_M] * 3),
            "damping_derivatives": _v([0.0, -0.1, -0.1], doc="Clp, Cmq, Cnr per rad"),
        },
        "rcs": {
            "enabled": Field("bool", True),
            "isp_s": _f(RCS_ISP_S, 0.0, True),
        },
    },
    "environment": {
        "gravity": Field("str", "j2", choices=("j2", "point_mass", "none")),
        "atmosphere": Field("str", "us76", choices=("us76", "exponential")),
        "sea_level_density_kg_m3": _f(1.225, 0.0, True),
        "scale_height_m": _f(7200.0, 0.0, True),
        "wind_ned_m_s": _v([0.0, 0.0, 0.0]),
    },
    "initial": {
        "state_frame": Field("str", "geodetic", choices=("geodetic", "eci")),
        "time_s": _f(0.0, 0.0),
        "altitude_m": _f(120000.0),
        "latitude_deg": _f(-5.0),
        "longitude_deg": _f(-160.0),
        "speed_m_s": _f(7870.0, 0.0),
        "flight_path_angle_deg": _f(-2.0),
        "heading_deg": _f(60.0),
        "velocity_reference": Field("str", "inertial", choices=("inertial", "relative")),
        "position_eci_m": _v(None, nullable=True),
        "velocity_eci_m_s": _v(None, nullable=True),
        "attitude": Field("str", "aerodynamic", choices=("aerodynamic", "quaternion")),
        "angle_of_attack_deg": _f(160.0),
        "sideslip_deg": _f(0.0),
        "bank_angle_deg": _f(0.0),
        "quaternion": _v(None, length=4, nullable=True, unit_norm=True, doc="x, y, z, w"),
        "angular_velocity_body_rad_s": _v([0.0, 0.0, 0.0]),
    },
    "rates": {
        "plant_hz": _f(100.0, 0.0, True),
        "navigation_hz": _f(50.0, 0.0, True),
        "reference_hz": _f(50.0, 0.0, True),
        "attitude_hz": _f(50.0, 0.0, True),
        "modulator_hz": _f(100.0, 0.0, True),
        "guidance_hz": _f(1.0, 0.0, True),
    },
    "termination": {
        "altitude_m": _f(7000.0, doc="drogue opening"),
        "max_time_s": _f(2000.0, 0.0, True),
    },
    "target": {
        "latitude_deg": _f(0.0),
        "longitude_deg": _f(0.0),
    },
}


def _defaults(schema: dict[str, Any]) -> dict[str, Any]:
    return {
        k: _defaults(v) if isinstance(v, dict) else copy.deepcopy(v.default)
        for k, v in schema.items()
    }


def default_scenario() -> dict[str, Any]:
    """The built-in defaults as a resolved scenario dict (not merged with any file)."""
    return _defaults(SCHEMA)


def _allowed(field: Field) -> str:
    if field.choices:
        return "one of " + ", ".join(repr(c) for c in field.choices)
    text = {
        "float": "a number",
        "int": "an integer",
        "str": "a string",
        "bool": "true or false",
        "vector": f"a list of {field.length} numbers",
        "matrix3": "a 3x3 list of lists of numbers",
    }[field.kind]
    if field.minimum is not None:
        text += f" {'>' if field.exclusive_minimum else '>='} {field.minimum:g}"
    if field.unit_norm:
        text += " with unit norm"
    if field.nullable:
        text += " (or null)"
    return text


def _number(value: Any) -> bool:
    return isinstance(value, int | float) and not isinstance(value, bool)


def _check_leaf(key: str, field: Field, value: Any) -> Any:
    def fail(reason: str = "") -> ScenarioError:
        extra = f" ({reason})" if reason else ""
        return ScenarioError(f"{key} = {value!r}{extra}: expected {_allowed(field)}")

    if value is None:
        if field.nullable:
            return None
        raise fail()
    if field.kind == "float":
        if not _number(value) or not math.isfinite(float(value)):
            raise fail()
        value = float(value)
    elif field.kind == "int":
        if not isinstance(value, int) or isinstance(value, bool):
            raise fail()
    elif field.kind == "str":
        if not isinstance(value, str):
            raise fail()
        if field.choices and value not in field.choices:
            raise fail()
    elif field.kind == "bool":
        if not isinstance(value, bool):
            raise fail()
    elif field.kind == "vector":
        if not isinstance(value, list | tuple) or len(value) != field.length:
            raise fail()
        if not all(_number(x) and math.isfinite(float(x)) for x in value):
            raise fail()
        value = [float(x) for x in value]
        if field.unit_norm:
            norm = math.sqrt(sum(x * x for x in value))
            if abs(norm - 1.0) > 1e-6:
                raise fail(f"norm {norm:.9g}")
    elif field.kind == "matrix3":
        ok = isinstance(value, list | tuple) and len(value) == 3
        ok = ok and all(isinstance(r, list | tuple) and len(r) == 3 for r in value)
        if not ok or not all(_number(x) for r in value for x in r):
            raise fail()
        value = [[float(x) for x in r] for r in value]
    if field.minimum is not None and field.kind in ("float", "int"):
        below = value <= field.minimum if field.exclusive_minimum else value < field.minimum
        if below:
            raise fail()
    return value


def _merge(
    schema: dict[str, Any], base: dict[str, Any], update: dict[str, Any], prefix: str
) -> None:
    if not isinstance(update, dict):
        raise ScenarioError(f"{prefix or '<root>'} = {update!r}: expected a mapping")
    for key, value in update.items():
        dotted = f"{prefix}{key}"
        if key not in schema:
            allowed = ", ".join(sorted(schema))
            raise ScenarioError(f"unknown key {dotted!r} (value {value!r}); allowed: {allowed}")
        node = schema[key]
        if isinstance(node, dict):
            _merge(node, base[key], value, dotted + ".")
        else:
            base[key] = _check_leaf(dotted, node, value)


def _leaf(dotted: str) -> Field:
    node: Any = SCHEMA
    parts = dotted.split(".")
    for i, part in enumerate(parts):
        if not isinstance(node, dict) or part not in node:
            scope = ".".join(parts[:i]) or "<root>"
            allowed = ", ".join(sorted(node)) if isinstance(node, dict) else "(a leaf)"
            raise ScenarioError(f"unknown key {dotted!r} (in {scope}); allowed: {allowed}")
        node = node[part]
    if isinstance(node, dict):
        raise ScenarioError(f"{dotted!r} is a section, not a value; set one of its keys")
    return node


def _nest(dotted: str, value: Any) -> dict[str, Any]:
    out: dict[str, Any] = {}
    cursor = out
    parts = dotted.split(".")
    for part in parts[:-1]:
        cursor[part] = {}
        cursor = cursor[part]
    cursor[parts[-1]] = value
    return out


def _check_consistency(s: dict[str, Any]) -> None:
    init = s["initial"]
    if init["state_frame"] == "eci":
        for key in ("position_eci_m", "velocity_eci_m_s"):
            if init[key] is None:
                raise ScenarioError(
                    f"initial.{key} = None: required (a list of 3 numbers) when "
                    "initial.state_frame = 'eci'"
                )
    if init["attitude"] == "quaternion" and init["quaternion"] is None:
        raise ScenarioError(
            "initial.quaternion = None: required (4 numbers x, y, z, w with unit norm) when "
            "initial.attitude = 'quaternion'"
        )
    if not -90.0 <= init["latitude_deg"] <= 90.0:
        raise ScenarioError(
            f"initial.latitude_deg = {init['latitude_deg']!r}: expected a number in [-90, 90]"
        )


def resolve(
    document: dict[str, Any] | None = None, overrides: dict[str, str] | None = None
) -> dict[str, Any]:
    """Defaults deep-merged with ``document`` and then with dotted string overrides (YAML-parsed)."""
    scenario = default_scenario()
    if document:
        _merge(SCHEMA, scenario, document, "")
    for dotted, text in (overrides or {}).items():
        _leaf(dotted)
        try:
            value = yaml.safe_load(text) if isinstance(text, str) else text
        except yaml.YAMLError as exc:
            raise ScenarioError(f"{dotted} = {text!r}: not a YAML value ({exc})") from exc
        _merge(SCHEMA, scenario, _nest(dotted, value), "")
    _check_consistency(scenario)
    return scenario


def load_scenario(
    path: str | Path | None = None, overrides: dict[str, str] | None = None
) -> dict[str, Any]:
    """Load a YAML scenario file (default config/nominal_entry.yaml) and resolve it."""
    file_path = Path(path) if path is not None else DEFAULT_SCENARIO_PATH
    with open(file_path, encoding="utf-8") as stream:
        document = yaml.safe_load(stream) or {}
    return resolve(document, overrides)


def parse_overrides(items: list[str]) -> dict[str, str]:
    """Turn ``["vehicle.mass_kg=5900", ...]`` (a runner's --set flags) into an overrides dict."""
    out: dict[str, str] = {}
    for item in items:
        if "=" not in item:
            raise ScenarioError(f"override {item!r}: expected dotted.key=value")
        key, value = item.split("=", 1)
        out[key.strip()] = value.strip()
    return out


def to_yaml(scenario: dict[str, Any]) -> str:
    """Canonical YAML of a resolved scenario (sorted keys)."""
    return yaml.safe_dump(scenario, sort_keys=True, default_flow_style=None)


def scenario_hash(scenario: dict[str, Any]) -> str:
    """sha256 (hex) of the canonical JSON of the resolved scenario."""
    canonical = json.dumps(scenario, sort_keys=True, separators=(",", ":"))
    return hashlib.sha256(canonical.encode("utf-8")).hexdigest()
