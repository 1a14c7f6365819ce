"""YAML scenarios for the plant: defaults (the paper's ACRV, docs/design.md entry interface),
deep-merged with a file and with dotted ``key=value`` overrides, validated against an explicit schema.

    scenario = load_scenario("config/nominal_entry.yaml", overrides={"vehicle.mass_kg": "5900"})
    scenario.vehicle.mass_kg  -> 5900.0
    scenario_hash(scenario), to_yaml(scenario), scenario.to_dict()

A scenario is a frozen :class:`Scenario` record of sections (:class:`Vehicle`,
:class:`Environment`, :class:`InitialState`, the step protocol's `Rates`, :class:`Termination`,
:class:`Target`); each leaf field carries its schema rule (type, default, range, doc), so keys,
defaults and rules are written once. Degrees only where a key ends in ``_deg``.
Errors raise :class:`ScenarioError` naming the key, the value and what is allowed, on one line
(``key: value: expected ...``; echoed values are cut to ``MAX_ECHO`` characters).

Every number must be finite and in its range; the inertia matrix (and J0 + Delta J) must be
symmetric positive definite with principal moments satisfying the triangle inequality. User YAML
(files and ``--set`` values) is read by :func:`load_yaml_text` / :func:`read_yaml_file`: a safe
loader without anchors or aliases (no "billion laughs"), which also reads the YAML 1.2 float
spellings PyYAML's YAML 1.1 resolver leaves as strings (``1e30``, ``1E-3``, ``-2.5e+3``).
"""

from __future__ import annotations

import datetime as dt
import hashlib
import json
import math
import re
import reprlib
import sys
from dataclasses import dataclass, field, fields, is_dataclass
from pathlib import Path
from typing import Any, get_type_hints

import numpy as np
import yaml

from acrv_gnc import sensor_specs
from acrv_gnc.constants import (
    HEAT_SHIELD_RADIUS_M,
    INERTIA_NOMINAL_KG_M2,
    RCS_ISP_S,
    VEHICLE_DIAMETER_M,
    VEHICLE_MASS_KG,
    VEHICLE_REFERENCE_AREA_M2,
)
from acrv_gnc.schedule import Rates

DEFAULT_SCENARIO_PATH = Path(__file__).resolve().parents[2] / "config" / "nominal_entry.yaml"


#: longest echo of a user value in an error message
MAX_ECHO = 80
#: longest error message (one line)
MAX_MESSAGE = 600
#: largest configuration file read (a configuration is a few kB)
MAX_CONFIG_BYTES = 1 << 20

_REPR = reprlib.Repr()
_REPR.maxlevel = 3
_REPR.maxlist = _REPR.maxtuple = _REPR.maxdict = _REPR.maxset = 6
_REPR.maxstring = _REPR.maxother = _REPR.maxlong = MAX_ECHO


def show(value: Any, limit: int = MAX_ECHO) -> str:
    """A bounded one-line repr of a user value for error messages (cut with '...')."""
    text = " ".join(_REPR.repr(value).split())
    return text if len(text) <= limit else text[: limit - 3] + "..."


def cut(text: str, limit: int = MAX_ECHO) -> str:
    """`text` (a key, a file name) cut to `limit` characters with '...'."""
    text = " ".join(str(text).split())
    return text if len(text) <= limit else text[: limit - 3] + "..."


def one_line(text: str, limit: int = MAX_MESSAGE) -> str:
    """An error message on one line, at most `limit` characters."""
    text = " ".join(str(text).split())
    return text if len(text) <= limit else text[: limit - 3] + "..."


class ScenarioError(ValueError):
    """A scenario key, type or value is not allowed (the message is one bounded line)."""

    def __init__(self, message: str) -> None:
        super().__init__(one_line(message))


# -- user YAML -------------------------------------------------------------------------------

#: YAML 1.2 core-schema floats; PyYAML (YAML 1.1) needs a dot and a signed exponent
_FLOAT_12 = re.compile(r"^[-+]?(?:\.[0-9]+|[0-9]+(?:\.[0-9]*)?)(?:[eE][-+]?[0-9]+)?$")


class UserYamlLoader(yaml.SafeLoader):
    """yaml.SafeLoader for user input: refuses anchors and aliases; reads 1e30 as a float."""

    def compose_node(self, parent: Any, index: Any) -> Any:
        event = self.peek_event()
        if isinstance(event, yaml.AliasEvent) or getattr(event, "anchor", None) is not None:
            raise yaml.composer.ComposerError(
                None,
                None,
                "YAML anchors and aliases (&name, *name) are not allowed in configuration input",
                event.start_mark,
            )
        return super().compose_node(parent, index)


UserYamlLoader.add_implicit_resolver("tag:yaml.org,2002:float", _FLOAT_12, list("-+.0123456789"))
# dates and times stay text (environment.date_utc checks them, one line when bad)
UserYamlLoader.add_constructor(
    "tag:yaml.org,2002:timestamp", lambda loader, node: loader.construct_scalar(node)
)


def yaml_problem(error: Exception) -> str:
    """A YAML error as one short line: the problem and where."""
    if isinstance(error, yaml.MarkedYAMLError):
        where = error.problem_mark or error.context_mark
        text = " ".join(p for p in (error.context, error.problem) if p) or type(error).__name__
        if where is not None:
            text += f" (line {where.line + 1}, column {where.column + 1})"
        return text
    return str(error) or type(error).__name__


def load_yaml_text(text: str) -> Any:
    """Parse user YAML text (UserYamlLoader); raises yaml.YAMLError or RecursionError.

    A scalar a constructor cannot convert (an integer of more digits than Python converts, a
    date like 2020-13-45) is a yaml.YAMLError too."""
    try:
        return yaml.load(text, Loader=UserYamlLoader)  # a SafeLoader subclass
    except ValueError as error:
        if "integer string conversion" in str(error):
            limit = sys.get_int_max_str_digits()
            msg = f"an integer of more than {limit} digits"
        else:
            msg = f"a value that cannot be converted ({cut(str(error))})"
        raise yaml.YAMLError(msg) from error


def read_yaml_file(path: str | Path, what: str = "configuration file") -> dict[str, Any]:
    """A user YAML file that must hold a mapping; ScenarioError (one line, names the file)."""
    path = Path(path)
    try:
        with open(path, "rb") as stream:
            data = stream.read(MAX_CONFIG_BYTES + 1)
    except FileNotFoundError as error:
        raise ScenarioError(f"{what} {path}: not found") from error
    except IsADirectoryError as error:
        raise ScenarioError(f"{what} {path}: is a directory, expected a YAML file") from error
    except OSError as error:
        raise ScenarioError(f"{what} {path}: cannot be read ({error.strerror})") from error
    if len(data) > MAX_CONFIG_BYTES:
        msg = f"{what} {path}: larger than {MAX_CONFIG_BYTES} bytes; expected a small YAML file"
        raise ScenarioError(msg)
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError as error:
        msg = (
            f"{what} {path}: not a UTF-8 text file (byte 0x{data[error.start]:02x} at offset "
            f"{error.start}); expected a YAML mapping"
        )
        raise ScenarioError(msg) from error
    try:
        document = load_yaml_text(text)
    except yaml.YAMLError as error:
        raise ScenarioError(f"{what} {path}: not valid YAML: {yaml_problem(error)}") from error
    except RecursionError as error:
        raise ScenarioError(f"{what} {path}: nested too deeply to be a configuration") from error
    if not isinstance(document, dict):
        got = "an empty file" if document is None else f"{type(document).__name__} {show(document)}"
        msg = (
            f"{what} {path}: {got}: expected a mapping of keys (a YAML document like 'key: value')"
        )
        raise ScenarioError(msg)
    return document


def parse_date_utc(text: str) -> dt.datetime:
    """ISO 8601 date and time in UTC ('2026-06-21T22:00:00', optional 'Z' or offset) as a naive
    UTC datetime; ValueError if it is none."""
    value = dt.datetime.fromisoformat(text.removesuffix("Z"))
    if value.tzinfo is not None:
        value = value.astimezone(dt.UTC).replace(tzinfo=None)
    return value


@dataclass(frozen=True)
class Field:
    """One leaf of the schema: kind in {"float", "int", "str", "bool", "vector", "matrix3",
    "points"}. A vector of length None takes 1 to max_length numbers; "points" is a list of 1 to
    max_length 3-vectors; a vector's minimum applies to each entry."""

    kind: str
    default: Any
    choices: tuple[str, ...] | None = None
    length: int | None = None
    nullable: bool = False
    minimum: float | None = None
    exclusive_minimum: bool = False
    unit_norm: bool = False
    doc: str = ""
    maximum: float | None = None
    min_norm: float | None = None  # vectors: smallest allowed Euclidean norm
    inertia: bool = False  # matrix3: symmetric positive definite, triangle inequality
    max_length: int | None = None  # vectors of length None and points: most entries


def _f(
    default: float,
    minimum: float | None = None,
    strict: bool = False,
    doc: str = "",
    maximum: float | None = None,
) -> Field:
    return Field(
        "float", default, minimum=minimum, exclusive_minimum=strict, doc=doc, maximum=maximum
    )


def _angle(default: float, limit: float = 360.0, doc: str = "") -> Field:
    return _f(default, -limit, doc=doc, maximum=limit)


def _v(default: list[float] | None, length: int | None = 3, **kw: Any) -> Field:
    return Field("vector", default, length=length, **kw)


def _rate(default: float, minimum: float, strict: bool) -> Field:
    return _f(default, minimum, strict, maximum=MAX_RATE_HZ)


#: ranges (beyond "finite"): geodetic altitudes, ECI radius, rates, flight time
MIN_ALTITUDE_M = -1.0e4
MAX_ALTITUDE_M = 1.0e8
MIN_RADIUS_M = 6.0e6
MAX_RATE_HZ = 1.0e4
MAX_FLIGHT_TIME_S = 86400.0
#: upper bounds of physical quantities, far beyond any entry vehicle or planet we model (they
#: refuse typing slips such as a mass of 1e30 kg, not unusual vehicles): a 1000 t vehicle, 100 m,
#: 1e4 m^2, aerodynamic coefficients of 10, Isp of an ion engine, 100 km/s, a density 1000 times
#: sea level's, a year of sim time before entry
MAX_MASS_KG = 1.0e6
MAX_LENGTH_M = 100.0
MAX_AREA_M2 = 1.0e4
MAX_COEFFICIENT = 10.0
MAX_ISP_S = 1.0e4
MAX_SPEED_M_S = 1.0e5
MAX_DENSITY_KG_M3 = 1.0e3
MAX_EPOCH_S = 3.2e7
#: space weather (NRLMSIS inputs): F10.7 in solar flux units from a deep solar minimum to beyond
#: the largest daily values observed; Ap on its own scale (0-400)
MIN_F107_SFU = 50.0
MAX_F107_SFU = 400.0
MAX_AP = 400.0
#: entry date of the nominal scenario (docs/environment.md): northern summer, local solar time
#: about 11 h at the entry point
DEFAULT_DATE_UTC = "2026-06-21T22:00:00"
#: years NRLMSIS 2.1 is used for here (its data span the space age; beyond, an extrapolation)
MIN_YEAR = 1950
MAX_YEAR = 2100

_INERTIA = tuple(
    tuple(INERTIA_NOMINAL_KG_M2[i] if i == j else 0.0 for j in range(3)) for i in range(3)
)
_ZERO3 = (0.0, 0.0, 0.0)
#: the default centre of mass (m, from the heat-shield vertex along body x; body z): x = 0.265 D,
#: z the offset that trims the Newtonian capsule at alpha = 160 deg (acrv_sim.models.aerodynamics
#: .trim_cg_z gives 0.144905; tests/acrv_sim/test_scenario.py checks the two agree to 1e-5 m)
DEFAULT_CG_X_FROM_VERTEX_M = 0.265 * VEHICLE_DIAMETER_M
DEFAULT_CG_Z_M = 0.1449

#: a 3-vector, a quaternion (x, y, z, w) and a 3x3 matrix as a record holds them (frozen)
Vector = tuple[float, ...]
Matrix3 = tuple[tuple[float, ...], ...]
#: a list of 3-vectors (points in body axes) as a record holds it (frozen)
Points = tuple[tuple[float, ...], ...]

#: Apollo CM RCS specification propellant loads [lb] of its four tanks, in the order fuel (MMH)
#: A, oxidizer (N2O4) A, fuel B, oxidizer B: CSM/LM Spacecraft Operational Data Book, Vol. III,
#: SNA-8-D-027(III) Rev 2, Table 3.3-14 (docs/mass_properties.md); 245.0 lb = 111.13 kg in all
APOLLO_CM_RCS_TANK_LOADS_LB = (44.2, 78.3, 44.2, 78.3)
POUND_KG = 0.45359237
#: our tank centres [m] from the heat-shield vertex, body axes: the aft compartment of the
#: Apollo layout (just inside the heat shield, near the rim), fuel tanks diametrically opposite
#: each other and so are the oxidizer tanks, at 45 deg between the thruster stations
#: (docs/mass_properties.md, Tank model)
DEFAULT_TANK_POSITIONS_M = (
    (0.52, 1.2, 1.2),
    (0.52, -1.2, 1.2),
    (0.52, -1.2, -1.2),
    (0.52, 1.2, -1.2),
)
MAX_TANKS = 8


def _frozen(value: Any) -> Any:
    """Lists (vectors, matrices) as tuples, recursively, so a record cannot be edited."""
    return tuple(_frozen(v) for v in value) if isinstance(value, list | tuple) else value


def _plain(value: Any) -> Any:
    """A record as nested dicts and lists (the YAML / JSON form)."""
    if is_dataclass(value) and not isinstance(value, type):
        return {f.name: _plain(getattr(value, f.name)) for f in fields(value)}
    if isinstance(value, list | tuple):
        return [_plain(v) for v in value]
    return value


def _leaf_field(spec: Field) -> Any:
    """A record field whose value, default and validation rule are the schema leaf `spec`."""
    return field(default=_frozen(spec.default), metadata={"schema": spec})


def _section_field(record: type, schema: dict[str, Field] | None = None) -> Any:
    """A record field holding a nested section (its own record type); `schema` gives the rules
    when the record type carries none (the step protocol's Rates, from acrv_gnc)."""
    return field(default_factory=record, metadata={"section": schema} if schema else {})


@dataclass(frozen=True)
class Aerodynamics:
    """The capsule's aerodynamic model (`vehicle.aero`)."""

    model: str = _leaf_field(
        Field(
            "str",
            "newtonian",
            choices=("newtonian", "constant", "apollo"),
            doc="apollo: the Mach-alpha database of docs/aerodynamics.md (its centre of mass: "
            "acrv_sim.models.aero_database.APOLLO_CG_FROM_VERTEX_M)",
        )
    )
    cg_from_vertex_m: Vector = _leaf_field(_v([DEFAULT_CG_X_FROM_VERTEX_M, 0.0, DEFAULT_CG_Z_M]))
    force_scale: float = _leaf_field(
        _f(1.0, 0.0, False, "multiplier on force and static moment", 100.0)
    )
    drag_coefficient: float = _leaf_field(_f(1.3697, 0.0, maximum=MAX_COEFFICIENT))
    lift_coefficient: float = _leaf_field(_f(0.0, -MAX_COEFFICIENT, maximum=MAX_COEFFICIENT))
    damping_lengths_m: Vector = _leaf_field(_v([VEHICLE_DIAMETER_M] * 3))
    damping_derivatives: Vector = _leaf_field(_v([0.0, -0.1, -0.1], doc="Clp, Cmq, Cnr per rad"))


@dataclass(frozen=True)
class ReactionControl:
    """The reaction control system (`vehicle.rcs`)."""

    enabled: bool = _leaf_field(Field("bool", True))
    isp_s: float = _leaf_field(_f(RCS_ISP_S, 0.0, True, maximum=MAX_ISP_S))
    actuator: str = _leaf_field(
        Field(
            "str",
            "thrusters",
            choices=("thrusters", "continuous"),
            doc="continuous: an ideal torque actuator (paper Figs. 2-4); needs "
            "flight_software.modulator.continuous",
        )
    )

    @property
    def continuous(self) -> bool:
        """True for the ideal torque actuator (the commanded torque applied as it is)."""
        return self.actuator == "continuous"


@dataclass(frozen=True)
class Propellant:
    """The RCS propellant tanks (`vehicle.propellant`, docs/mass_properties.md): point masses at
    the tank centres (the liquid does not turn with the tanks), every tank drained in proportion
    to its load. model "tanks": the centre of mass and the inertia follow the propellant;
    "fixed": constant mass properties (the loaded vehicle's)."""

    model: str = _leaf_field(
        Field(
            "str",
            "fixed",
            choices=("fixed", "tanks"),
            doc="tanks: centre of mass and inertia follow the RCS propellant",
        )
    )
    loaded_kg: float = _leaf_field(
        _f(
            sum(APOLLO_CM_RCS_TANK_LOADS_LB) * POUND_KG,
            0.0,
            True,
            "RCS propellant in the tanks at entry (part of vehicle.mass_kg)",
            MAX_MASS_KG,
        )
    )
    tank_positions_m: Points = _leaf_field(
        Field(
            "points",
            DEFAULT_TANK_POSITIONS_M,
            max_length=MAX_TANKS,
            maximum=MAX_LENGTH_M,
            doc="tank centres from the heat-shield vertex, body axes",
        )
    )
    tank_load_shares: Vector = _leaf_field(
        _v(
            list(APOLLO_CM_RCS_TANK_LOADS_LB),
            length=None,
            max_length=MAX_TANKS,
            minimum=0.0,
            exclusive_minimum=True,
            doc="relative loads of the tanks (normalised by their sum)",
        )
    )

    @property
    def follows_propellant(self) -> bool:
        """True when the centre of mass and the inertia follow the propellant (model tanks)."""
        return self.model == "tanks"

    @property
    def tank_masses_kg(self) -> np.ndarray:
        """Loaded propellant mass of each tank [kg]: loaded_kg split by the load shares."""
        shares = np.asarray(self.tank_load_shares, dtype=float)
        return float(self.loaded_kg) * shares / shares.sum()

    @property
    def centroid_m(self) -> np.ndarray:
        """Centre of the loaded propellant [m] from the heat-shield vertex (stays put as the
        tanks drain in proportion to their loads)."""
        masses = self.tank_masses_kg
        return np.asarray(masses @ np.asarray(self.tank_positions_m, dtype=float) / masses.sum())

    def inertia_about_kg_m2(self, point_m: np.ndarray) -> np.ndarray:
        """Inertia tensor [kg m^2] of the loaded propellant about point_m (body axes): point
        masses m_k at the tank centres, sum m_k (|d_k|^2 I - d_k d_k^T), d_k = r_k - point."""
        d = np.asarray(self.tank_positions_m, dtype=float) - np.asarray(point_m, dtype=float)
        m = self.tank_masses_kg
        return np.asarray(
            np.eye(3) * float(m @ np.sum(d * d, axis=1)) - np.einsum("k,ki,kj->ij", m, d, d)
        )


@dataclass(frozen=True)
class Vehicle:
    """Mass properties, geometry, aerodynamics and RCS of the vehicle (`vehicle`)."""

    name: str = _leaf_field(Field("str", "acrv"))
    mass_kg: float = _leaf_field(_f(VEHICLE_MASS_KG, 0.0, True, "initial mass", MAX_MASS_KG))
    inertia_kg_m2: Matrix3 = _leaf_field(
        Field("matrix3", _INERTIA, inertia=True, doc="J0, paper Eq. 45")
    )
    delta_inertia_kg_m2: Matrix3 = _leaf_field(
        Field("matrix3", (_ZERO3, _ZERO3, _ZERO3), doc="Delta J")
    )
    reference_area_m2: float = _leaf_field(
        _f(VEHICLE_REFERENCE_AREA_M2, 0.0, True, maximum=MAX_AREA_M2)
    )
    reference_length_m: float = _leaf_field(_f(VEHICLE_DIAMETER_M, 0.0, True, maximum=MAX_LENGTH_M))
    nose_radius_m: float = _leaf_field(
        _f(HEAT_SHIELD_RADIUS_M, 0.0, True, "Sutton-Graves Rn", MAX_LENGTH_M)
    )
    aero: Aerodynamics = _section_field(Aerodynamics)
    rcs: ReactionControl = _section_field(ReactionControl)
    propellant: Propellant = _section_field(Propellant)

    @property
    def total_inertia_kg_m2(self) -> np.ndarray:
        """J0 + Delta J (kg m^2), the inertia the plant flies (paper Eq. 45)."""
        return np.asarray(self.inertia_kg_m2, dtype=float) + np.asarray(
            self.delta_inertia_kg_m2, dtype=float
        )

    @property
    def dry_mass_properties(self) -> tuple[float, np.ndarray, np.ndarray]:
        """(mass kg, centre of mass m from the heat-shield vertex, inertia kg m^2 about it) of
        the vehicle without its RCS propellant: the loaded vehicle (mass_kg,
        aero.cg_from_vertex_m, J0 + Delta J) minus the propellant's point masses."""
        prop = self.propellant
        loaded_mass, propellant_mass = float(self.mass_kg), float(prop.loaded_kg)
        cg_loaded = np.asarray(self.aero.cg_from_vertex_m, dtype=float)
        mass = loaded_mass - propellant_mass
        cg = (loaded_mass * cg_loaded - propellant_mass * prop.centroid_m) / mass
        about_loaded_cg = self.total_inertia_kg_m2 - prop.inertia_about_kg_m2(cg_loaded)
        s = cg - cg_loaded  # parallel axes: from the loaded centre of mass to the dry one
        inertia = about_loaded_cg - mass * (np.eye(3) * float(s @ s) - np.outer(s, s))
        return mass, cg, inertia


@dataclass(frozen=True)
class Wind:
    """The wind model (`environment.wind`; docs/environment.md, Wind)."""

    model: str = _leaf_field(
        Field(
            "str",
            "constant",
            choices=("none", "constant", "profile"),
            doc="constant: environment.wind_ned_m_s; profile: the HWM14 landing-region mean of "
            "the month of environment.date_utc plus environment.wind_ned_m_s",
        )
    )


@dataclass(frozen=True)
class Environment:
    """Gravity, atmosphere and wind models (`environment`)."""

    gravity: str = _leaf_field(Field("str", "j2", choices=("j2", "point_mass", "none")))
    atmosphere: str = _leaf_field(Field("str", "us76", choices=("us76", "exponential", "nrlmsis")))
    sea_level_density_kg_m3: float = _leaf_field(_f(1.225, 0.0, True, maximum=MAX_DENSITY_KG_M3))
    scale_height_m: float = _leaf_field(_f(7200.0, 0.0, True, maximum=MAX_ALTITUDE_M))
    wind_ned_m_s: Vector = _leaf_field(_v([0.0, 0.0, 0.0]))
    date_utc: str = _leaf_field(
        Field("str", DEFAULT_DATE_UTC, doc="UTC date and time of the entry (initial.time_s = 0)")
    )
    f107_sfu: float = _leaf_field(
        _f(150.0, MIN_F107_SFU, doc="F10.7 of the previous day", maximum=MAX_F107_SFU)
    )
    f107a_sfu: float = _leaf_field(
        _f(150.0, MIN_F107_SFU, doc="F10.7, 81-day mean", maximum=MAX_F107_SFU)
    )
    ap: float = _leaf_field(_f(4.0, 0.0, doc="daily Ap", maximum=MAX_AP))
    wind: Wind = _section_field(Wind)

    @property
    def entry_date_utc(self) -> dt.datetime:
        """date_utc parsed (naive UTC datetime)."""
        return parse_date_utc(self.date_utc)


@dataclass(frozen=True)
class InitialState:
    """The entry state (`initial`): geodetic (degrees, metres, m/s) or ECI, and the attitude,
    aerodynamic (angle of attack, sideslip, bank) or a quaternion (x, y, z, w)."""

    state_frame: str = _leaf_field(Field("str", "geodetic", choices=("geodetic", "eci")))
    time_s: float = _leaf_field(_f(0.0, 0.0, maximum=MAX_EPOCH_S))
    altitude_m: float = _leaf_field(_f(120000.0, MIN_ALTITUDE_M, maximum=MAX_ALTITUDE_M))
    latitude_deg: float = _leaf_field(_angle(-5.0, 90.0))
    longitude_deg: float = _leaf_field(_angle(-160.0))
    speed_m_s: float = _leaf_field(_f(7870.0, 0.0, maximum=MAX_SPEED_M_S))
    flight_path_angle_deg: float = _leaf_field(_angle(-2.0, 90.0))
    heading_deg: float = _leaf_field(_angle(60.0))
    velocity_reference: str = _leaf_field(
        Field("str", "inertial", choices=("inertial", "relative"))
    )
    position_eci_m: Vector | None = _leaf_field(_v(None, nullable=True, min_norm=MIN_RADIUS_M))
    velocity_eci_m_s: Vector | None = _leaf_field(_v(None, nullable=True))
    attitude: str = _leaf_field(Field("str", "aerodynamic", choices=("aerodynamic", "quaternion")))
    angle_of_attack_deg: float = _leaf_field(_angle(160.0))
    sideslip_deg: float = _leaf_field(_angle(0.0, 90.0))
    bank_angle_deg: float = _leaf_field(_angle(0.0))
    quaternion: Vector | None = _leaf_field(
        _v(None, length=4, nullable=True, unit_norm=True, doc="x, y, z, w")
    )
    angular_velocity_body_rad_s: Vector = _leaf_field(_v([0.0, 0.0, 0.0]))
    attitude_offset_quaternion: Vector | None = _leaf_field(
        _v(
            None,
            length=4,
            nullable=True,
            unit_norm=True,
            doc="x, y, z, w: body-axis rotation applied to the initial attitude, q0 = q (x) "
            "offset (an initial attitude mismatch, e.g. paper Eq. 51)",
        )
    )


@dataclass(frozen=True)
class Termination:
    """When the flight ends (`termination`): drogue altitude or a time limit."""

    altitude_m: float = _leaf_field(
        _f(7000.0, MIN_ALTITUDE_M, doc="drogue opening", maximum=MAX_ALTITUDE_M)
    )
    max_time_s: float = _leaf_field(_f(2000.0, 0.0, True, maximum=MAX_FLIGHT_TIME_S))


@dataclass(frozen=True)
class Target:
    """The landing target (`target`), geodetic degrees."""

    latitude_deg: float = _leaf_field(_angle(0.0, 90.0))
    longitude_deg: float = _leaf_field(_angle(0.0))

    @property
    def position_rad(self) -> tuple[float, float]:
        """(latitude, longitude) of the target, rad: the one place the degrees are converted."""
        return math.radians(self.latitude_deg), math.radians(self.longitude_deg)


def _sigma(default: float, maximum: float, doc: str = "") -> Field:
    return _f(default, 0.0, doc=doc, maximum=maximum)


@dataclass(frozen=True)
class ImuSettings:
    """IMU error parameters (`sensors.imu`), 1 sigma per axis, SI (defaults: the HG1700,
    acrv_gnc.sensor_specs, docs/navigation.md)."""

    gyro_bias_rad_s: float = _leaf_field(_sigma(sensor_specs.GYRO_BIAS_RAD_S, 1.0))
    gyro_bias_instability_rad_s: float = _leaf_field(
        _sigma(sensor_specs.GYRO_BIAS_INSTABILITY_RAD_S, 1.0)
    )
    gyro_random_walk_rad_sqrt_s: float = _leaf_field(_sigma(sensor_specs.GYRO_ARW_RAD_SQRT_S, 1.0))
    gyro_scale_factor: float = _leaf_field(_sigma(sensor_specs.GYRO_SCALE_FACTOR, 0.1))
    gyro_misalignment_rad: float = _leaf_field(_sigma(sensor_specs.MISALIGNMENT_RAD, 0.1))
    gyro_quantum_rad: float = _leaf_field(_sigma(sensor_specs.GYRO_QUANTUM_RAD, 0.1, "0: none"))
    accel_bias_m_s2: float = _leaf_field(_sigma(sensor_specs.ACCEL_BIAS_M_S2, 10.0))
    accel_bias_instability_m_s2: float = _leaf_field(
        _sigma(sensor_specs.ACCEL_BIAS_INSTABILITY_M_S2, 10.0)
    )
    accel_random_walk_m_s_sqrt_s: float = _leaf_field(
        _sigma(sensor_specs.ACCEL_VRW_M_S_SQRT_S, 10.0)
    )
    accel_scale_factor: float = _leaf_field(_sigma(sensor_specs.ACCEL_SCALE_FACTOR, 0.1))
    accel_misalignment_rad: float = _leaf_field(_sigma(sensor_specs.MISALIGNMENT_RAD, 0.1))
    accel_quantum_m_s: float = _leaf_field(_sigma(sensor_specs.ACCEL_QUANTUM_M_S, 1.0, "0: none"))
    bias_correlation_time_s: float = _leaf_field(
        _f(sensor_specs.BIAS_CORRELATION_TIME_S, 0.0, True, maximum=MAX_FLIGHT_TIME_S)
    )


@dataclass(frozen=True)
class GnssSettings:
    """The GNSS receiver (`sensors.gnss`): rate, noise (1 sigma per axis), latency, the plasma
    blackout band and the reacquisition time (docs/navigation.md)."""

    rate_hz: float = _leaf_field(_f(sensor_specs.GNSS_RATE_HZ, 0.0, True, maximum=100.0))
    position_sigma_m: float = _leaf_field(_sigma(sensor_specs.GNSS_POSITION_SIGMA_M, 1.0e4))
    velocity_sigma_m_s: float = _leaf_field(_sigma(sensor_specs.GNSS_VELOCITY_SIGMA_M_S, 1.0e3))
    latency_s: float = _leaf_field(_sigma(sensor_specs.GNSS_LATENCY_S, 10.0))
    blackout_max_altitude_m: float = _leaf_field(
        _f(85000.0, MIN_ALTITUDE_M, doc="top of the blackout band", maximum=MAX_ALTITUDE_M)
    )
    blackout_min_speed_m_s: float = _leaf_field(
        _f(5000.0, 0.0, doc="speed relative to the air above which the band blacks out",
           maximum=MAX_SPEED_M_S)
    )  # fmt: skip
    reacquisition_s: float = _leaf_field(_sigma(10.0, MAX_FLIGHT_TIME_S))


@dataclass(frozen=True)
class InitialNavigationError:
    """1-sigma error of the pre-entry state uplinked to the navigation (`sensors.initial_error`,
    per ECI axis; attitude per body axis; our assumption, docs/navigation.md)."""

    position_m: float = _leaf_field(_sigma(100.0, 1.0e6))
    velocity_m_s: float = _leaf_field(_sigma(0.1, 1.0e3))
    attitude_rad: float = _leaf_field(_sigma(1.0e-3, 1.0))


@dataclass(frozen=True)
class Sensors:
    """The plant's IMU and GNSS receiver (`sensors`); flown when
    flight_software.navigation.mode is ins_gnss."""

    imu: ImuSettings = _section_field(ImuSettings)
    gnss: GnssSettings = _section_field(GnssSettings)
    initial_error: InitialNavigationError = _section_field(InitialNavigationError)


#: the rules of the `rates` section (its record is the step protocol's `acrv_gnc.schedule.Rates`)
RATES_SCHEMA: dict[str, Field] = {
    name: _rate(getattr(Rates(), name), 0.0, True)
    for name in (
        "plant_hz",
        "navigation_hz",
        "reference_hz",
        "attitude_hz",
        "modulator_hz",
        "guidance_hz",
    )
} | {
    "actuation_delay_ticks": Field(
        "int",
        Rates().actuation_delay_ticks,
        minimum=0,
        maximum=1,
        doc="1: a flight computer's one-frame output delay (20 ms); 0: the paper's chain",
    )
}


@dataclass(frozen=True)
class Scenario:
    """A resolved, validated scenario: what the plant flies and where to. Frozen; build one with
    :func:`resolve` / :func:`load_scenario`, derive one with `dataclasses.replace`, serialise it
    with :meth:`to_dict` (plain lists and dicts, what YAML and the hash see)."""

    name: str = _leaf_field(Field("str", "nominal_entry"))
    description: str = _leaf_field(
        Field("str", "ACRV nominal entry (paper vehicle, docs/design.md)")
    )
    seed: int = _leaf_field(Field("int", 0, minimum=0, maximum=2**63 - 1))
    vehicle: Vehicle = _section_field(Vehicle)
    environment: Environment = _section_field(Environment)
    initial: InitialState = _section_field(InitialState)
    rates: Rates = _section_field(Rates, RATES_SCHEMA)
    termination: Termination = _section_field(Termination)
    target: Target = _section_field(Target)
    sensors: Sensors = _section_field(Sensors)

    def to_dict(self) -> dict[str, Any]:
        """The scenario as nested dicts of plain values (lists for vectors and matrices)."""
        plain = _plain(self)
        assert isinstance(plain, dict)
        return plain


def _schema_of(record: type) -> dict[str, Any]:
    """The validation schema of a record type: key -> Field, or a nested dict for a section."""
    hints = get_type_hints(record)
    out: dict[str, Any] = {}
    for item in fields(record):
        if "schema" in item.metadata:
            out[item.name] = item.metadata["schema"]
        elif "section" in item.metadata:
            out[item.name] = item.metadata["section"]
        else:
            out[item.name] = _schema_of(hints[item.name])
    return out


def _record(record: type, values: dict[str, Any]) -> Any:
    """`record` built from validated nested dicts (sections recursively, vectors as tuples)."""
    hints = get_type_hints(record)
    kwargs: dict[str, Any] = {}
    for item in fields(record):
        kind, value = hints[item.name], values[item.name]
        section = isinstance(kind, type) and is_dataclass(kind)
        kwargs[item.name] = _record(kind, value) if section else _frozen(value)
    return record(**kwargs)


#: the scenario's validation schema, read off the records (one place for keys, defaults, rules)
SCHEMA: dict[str, Any] = _schema_of(Scenario)


def _defaults(schema: dict[str, Any]) -> dict[str, Any]:
    return {
        k: _defaults(v) if isinstance(v, dict) else _plain(v.default) for k, v in schema.items()
    }


def default_scenario() -> Scenario:
    """The built-in defaults (not merged with any file)."""
    return Scenario()


def _allowed(field: Field) -> str:
    if field.choices:
        return "one of " + ", ".join(repr(c) for c in field.choices)
    text = {
        "float": "a finite number",
        "int": "an integer",
        "str": "a string",
        "bool": "true or false",
        "vector": f"a list of {field.length or f'1 to {field.max_length}'} finite numbers",
        "matrix3": "a 3x3 list of lists of finite numbers",
        "points": f"a list of 1 to {field.max_length} lists of 3 finite numbers",
    }[field.kind]
    if field.kind == "vector" and field.minimum is not None:
        text += f" each {'>' if field.exclusive_minimum else '>='} {field.minimum:g}"
    elif field.kind == "points" and field.maximum is not None:
        text += f" with every |coordinate| <= {field.maximum:g}"
    elif field.minimum is not None and field.maximum is not None and not field.exclusive_minimum:
        text += f" in [{field.minimum:g}, {field.maximum:g}]"
    else:
        if field.minimum is not None:
            text += f" {'>' if field.exclusive_minimum else '>='} {field.minimum:g}"
        if field.maximum is not None:
            text += f"{' and' if field.minimum is not None else ''} <= {field.maximum:g}"
    if field.unit_norm:
        text += " with unit norm"
    if field.min_norm is not None:
        text += f" with norm >= {field.min_norm:g}"
    if field.inertia:
        text += (
            ", symmetric positive definite, principal moments satisfying the triangle inequality"
        )
    if field.nullable:
        text += " (or null)"
    return text


def _number(value: Any) -> bool:
    return isinstance(value, int | float) and not isinstance(value, bool)


def _finite(value: Any) -> bool:
    return _number(value) and math.isfinite(float(value))


def inertia_problem(matrix: Any) -> str | None:
    """Why a 3x3 matrix is not a rigid body's inertia (None if it is one)."""
    j = np.asarray(matrix, dtype=np.float64)
    if j.shape != (3, 3) or not np.all(np.isfinite(j)):
        return "not a finite 3x3 matrix"
    scale = float(np.max(np.abs(j)))
    if scale == 0.0:
        return "all zero"
    asymmetry = float(np.max(np.abs(j - j.T)))
    if asymmetry > 1e-9 * scale:
        return f"not symmetric (|J - J^T| = {asymmetry:.3g})"
    moments = np.linalg.eigvalsh(0.5 * (j + j.T))
    if moments[0] <= 1e-12 * scale:
        return f"not positive definite (principal moments {show(moments.tolist())})"
    if moments[2] > moments[0] + moments[1] + 1e-9 * scale:
        return (
            f"principal moments {show(moments.tolist())} violate the triangle inequality "
            "(no rigid body has them)"
        )
    return None


def _check_leaf(key: str, field: Field, value: Any) -> Any:
    def fail(reason: str = "") -> ScenarioError:
        extra = f" ({reason})" if reason else ""
        return ScenarioError(f"{key}: {show(value)}{extra}: expected {_allowed(field)}")

    if value is None:
        if field.nullable:
            return None
        raise fail()
    if field.kind == "float":
        if not _number(value):
            raise fail()
        if not math.isfinite(float(value)):
            raise fail("not finite")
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
        if not isinstance(value, list | tuple):
            raise fail()
        if field.length is None:
            if not 1 <= len(value) <= (field.max_length or 0):
                raise fail()
        elif len(value) != field.length:
            raise fail()
        if not all(_number(x) for x in value):
            raise fail()
        if not all(_finite(x) for x in value):
            raise fail("not finite")
        value = [float(x) for x in value]
        if field.minimum is not None:
            low = min(value)
            if low < field.minimum or (field.exclusive_minimum and low == field.minimum):
                raise fail()
        norm = math.sqrt(sum(x * x for x in value))
        if field.unit_norm and abs(norm - 1.0) > 1e-6:
            raise fail(f"norm {norm:.9g}")
        if field.min_norm is not None and norm < field.min_norm:
            raise fail(f"norm {norm:.6g}")
    elif field.kind == "matrix3":
        ok = isinstance(value, list | tuple) and len(value) == 3
        ok = ok and all(isinstance(r, list | tuple) and len(r) == 3 for r in value)
        if not ok or not all(_number(x) for r in value for x in r):
            raise fail()
        if not all(_finite(x) for r in value for x in r):
            raise fail("not finite")
        value = [[float(x) for x in r] for r in value]
        if field.inertia:
            problem = inertia_problem(value)
            if problem is not None:
                raise fail(problem)
    elif field.kind == "points":
        ok = isinstance(value, list | tuple) and 1 <= len(value) <= (field.max_length or 0)
        ok = ok and all(isinstance(r, list | tuple) and len(r) == 3 for r in value)
        if not ok or not all(_number(x) for r in value for x in r):
            raise fail()
        if not all(_finite(x) for r in value for x in r):
            raise fail("not finite")
        value = [[float(x) for x in r] for r in value]
        if field.maximum is not None and max(abs(x) for r in value for x in r) > field.maximum:
            raise fail()
    if field.kind in ("float", "int"):
        if field.minimum is not None:
            below = value <= field.minimum if field.exclusive_minimum else value < field.minimum
            if below:
                raise fail()
        if field.maximum is not None and value > field.maximum:
            raise fail()
    return value


def _merge(
    schema: dict[str, Any], base: dict[str, Any], update: dict[str, Any], prefix: str
) -> None:
    if not isinstance(update, dict):
        where = prefix.rstrip(".") or "<root>"
        raise ScenarioError(f"{cut(where)}: {show(update)}: expected a mapping of keys")
    for key, value in update.items():
        dotted = f"{prefix}{key}"
        if not isinstance(key, str) or key not in schema:
            allowed = ", ".join(sorted(schema))
            raise ScenarioError(
                f"{cut(dotted)}: unknown key (value {show(value)}); allowed: {allowed}"
            )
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
            raise ScenarioError(f"{cut(dotted)}: unknown key (in {cut(scope)}); allowed: {allowed}")
        node = node[part]
    if isinstance(node, dict):
        raise ScenarioError(f"{cut(dotted)}: a section, not a value; set one of its keys")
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


def _check_consistency(scenario: Scenario) -> None:
    init = scenario.initial
    if init.state_frame == "eci":
        for key in ("position_eci_m", "velocity_eci_m_s"):
            if getattr(init, key) is None:
                raise ScenarioError(
                    f"initial.{key}: None: required (a list of 3 numbers) when "
                    "initial.state_frame = 'eci'"
                )
    if init.attitude == "quaternion" and init.quaternion is None:
        raise ScenarioError(
            "initial.quaternion: None: required (4 numbers x, y, z, w with unit norm) when "
            "initial.attitude = 'quaternion'"
        )
    date_text = scenario.environment.date_utc
    try:
        date = parse_date_utc(date_text)
    except ValueError:
        date = None
    if date is None or not MIN_YEAR <= date.year <= MAX_YEAR:
        raise ScenarioError(
            f"environment.date_utc: {show(date_text)}: expected an ISO 8601 UTC date and time "
            f"such as '{DEFAULT_DATE_UTC}', year {MIN_YEAR}-{MAX_YEAR}"
        )
    vehicle = scenario.vehicle
    problem = inertia_problem(vehicle.total_inertia_kg_m2)
    if problem is not None:
        raise ScenarioError(
            f"vehicle.delta_inertia_kg_m2: {show(_plain(vehicle.delta_inertia_kg_m2))}: expected "
            f"J0 + Delta J (vehicle.inertia_kg_m2 + vehicle.delta_inertia_kg_m2) to be an "
            f"inertia matrix; it is {problem}"
        )
    _check_propellant(vehicle)


def _check_propellant(vehicle: Vehicle) -> None:
    """The tank model (model tanks): one load share per tank, propellant lighter than the
    vehicle, and a dry vehicle that is a rigid body."""
    prop = vehicle.propellant
    if not prop.follows_propellant:
        return
    shares, tanks = len(prop.tank_load_shares), len(prop.tank_positions_m)
    if shares != tanks:
        raise ScenarioError(
            f"vehicle.propellant.tank_load_shares: {show(list(prop.tank_load_shares))}: expected "
            f"one share per tank of vehicle.propellant.tank_positions_m ({tanks} tanks)"
        )
    if prop.loaded_kg >= vehicle.mass_kg:
        raise ScenarioError(
            f"vehicle.propellant.loaded_kg: {show(prop.loaded_kg)}: expected less than "
            f"vehicle.mass_kg ({vehicle.mass_kg:g} kg, which includes the propellant)"
        )
    problem = inertia_problem(vehicle.dry_mass_properties[2])
    if problem is not None:
        raise ScenarioError(
            f"vehicle.propellant.tank_positions_m: {show(_plain(prop.tank_positions_m))}: "
            f"expected tanks whose point masses taken from the loaded vehicle (mass_kg, "
            f"aero.cg_from_vertex_m, inertia) leave a rigid body; the dry inertia is {problem}"
        )


def parse_value(dotted: str, text: Any) -> Any:
    """A ``--set`` value (YAML text, user loader) -> Python value; ScenarioError if not YAML."""
    if not isinstance(text, str):
        return text
    try:
        return load_yaml_text(text)
    except yaml.YAMLError as error:
        raise ScenarioError(
            f"{dotted}: {show(text)}: not a YAML value ({yaml_problem(error)})"
        ) from error
    except RecursionError as error:
        raise ScenarioError(f"{dotted}: {show(text)}: nested too deeply") from error


def resolve(
    document: dict[str, Any] | None = None, overrides: dict[str, str] | None = None
) -> Scenario:
    """Defaults deep-merged with ``document`` and then with dotted string overrides (YAML-parsed),
    validated, as a frozen :class:`Scenario`."""
    values = _defaults(SCHEMA)
    if document is not None:
        _merge(SCHEMA, values, document, "")
    for dotted, text in (overrides or {}).items():
        _leaf(dotted)
        _merge(SCHEMA, values, _nest(dotted, parse_value(dotted, text)), "")
    try:
        scenario: Scenario = _record(Scenario, values)
    except ValueError as error:  # a record's own check (the step protocol's Rates)
        raise ScenarioError(str(error)) from error
    _check_consistency(scenario)
    return scenario


def load_scenario(
    path: str | Path | None = None, overrides: dict[str, str] | None = None
) -> Scenario:
    """Load a YAML scenario file (default config/nominal_entry.yaml) and resolve it."""
    file_path = Path(path) if path is not None else DEFAULT_SCENARIO_PATH
    return resolve(read_yaml_file(file_path, "scenario file"), overrides)


def parse_overrides(items: list[str]) -> dict[str, str]:
    """Turn ``["vehicle.mass_kg=5900", ...]`` (a runner's --set flags) into an overrides dict."""
    out: dict[str, str] = {}
    for item in items:
        if "=" not in item:
            raise ScenarioError(f"--set {show(item)}: expected dotted.key=value")
        key, value = item.split("=", 1)
        key = key.strip()
        if not key:
            raise ScenarioError(f"--set {show(item)}: empty key; expected dotted.key=value")
        out[key] = value.strip()
    return out


def to_yaml(scenario: Scenario) -> str:
    """Canonical YAML of a resolved scenario (sorted keys)."""
    return yaml.safe_dump(scenario.to_dict(), sort_keys=True, default_flow_style=None)


def scenario_hash(scenario: Scenario) -> str:
    """sha256 (hex) of the canonical JSON of the resolved scenario."""
    canonical = json.dumps(scenario.to_dict(), sort_keys=True, separators=(",", ":"))
    return hashlib.sha256(canonical.encode("utf-8")).hexdigest()
