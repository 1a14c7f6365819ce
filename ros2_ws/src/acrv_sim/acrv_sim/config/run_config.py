"""The configuration of a run: the plant scenario plus the flight-software parameters.

A run configuration file is a scenario YAML (`acrv_sim.config.scenario`) with an optional
`flight_software:` section, one sub-section per core (`navigation`, `guidance`, `itae`,
`reference`, `attitude_controller`, `modulator`) holding that core's parameters. Defaults come from
`config/nominal_entry.yaml` and `config/flight_software.yaml`; `--set key=value` overrides one
setting (`vehicle.mass_kg=5900`, `flight_software.attitude_controller.epsilon=0.001`).

Values the two halves share have one source, the scenario: the rates (`rates.*`) set every
core's `rate_hz`; the seed sets the navigation error seed; the target is the guidance target.
Everything is validated before any process starts, and errors name the key and the value, on
one line with echoed values cut short (`acrv_sim.config.scenario.show`). User files and `--set` values
are read with `acrv_sim.config.scenario.UserYamlLoader` (no anchors/aliases; `1e30` is a number); every
number of the flight-software sections must be finite.
"""

from __future__ import annotations

import copy
import hashlib
import json
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from acrv_gnc.flight_software import FlightSoftwareConfig
from acrv_gnc.frames import geodetic_from_eci, great_circle_arrival_azimuth_rad
from acrv_gnc.graph import NODE_SECTIONS, RUN_GRAPH, SECTIONS
from acrv_gnc.params import (
    ParameterError,
    config_from_params,
    config_to_params,
    flatten_params,
    nest_params,
)
from acrv_gnc.schedule import Rates
from acrv_gnc.topics import USE_SIM_TIME
from acrv_sim.config.scenario import (
    DEFAULT_SCENARIO_PATH,
    Scenario,
    ScenarioError,
    cut,
    one_line,
    parse_overrides,
    parse_value,
    read_yaml_file,
    resolve,
    show,
)

CONFIG_DIR = DEFAULT_SCENARIO_PATH.parent
DEFAULT_FLIGHT_SOFTWARE_PATH = CONFIG_DIR / "flight_software.yaml"


class ConfigError(ValueError):
    """The run configuration is invalid; the message (one bounded line) names the key and value."""

    def __init__(self, message: str) -> None:
        super().__init__(one_line(message))


@dataclass(frozen=True)
class RunConfig:
    """A resolved, validated run configuration."""

    scenario: Scenario
    flight_software: dict[str, dict[str, Any]]  # section -> flat params (complete)

    @property
    def seed(self) -> int:
        return self.scenario.seed

    @property
    def rates(self) -> Rates:
        return self.scenario.rates

    @property
    def entry_rad(self) -> tuple[float, float]:
        """(latitude, longitude) of the configured entry point, geodetic, rad (an ECI initial
        state converted at its time)."""
        initial = self.scenario.initial
        if initial.state_frame == "eci" and initial.position_eci_m is not None:
            lat, lon, _ = geodetic_from_eci(np.asarray(initial.position_eci_m), initial.time_s)
            return float(lat), float(lon)
        return math.radians(initial.latitude_deg), math.radians(initial.longitude_deg)

    @property
    def approach_azimuth_rad(self) -> float:
        """Azimuth at the target of the great circle from the entry point (rad from north
        toward east): the axis the landing miss is resolved along (`miss_components`)."""
        return great_circle_arrival_azimuth_rad(*self.entry_rad, *self.target_rad)

    @property
    def target_rad(self) -> tuple[float, float]:
        """(latitude, longitude) of the target, geodetic, rad (the scenario gives degrees)."""
        return self.scenario.target.position_rad

    def fsw_config(self) -> FlightSoftwareConfig:
        sections = {
            name: config_from_params(section.config, self.flight_software[name])
            for name, section in SECTIONS.items()
        }
        return FlightSoftwareConfig(rates=self.rates, **sections)

    def document(self) -> dict[str, Any]:
        """The full configuration as one YAML-able document (what config.yaml holds)."""
        doc = self.scenario.to_dict()
        doc["flight_software"] = {k: nest_params(v) for k, v in self.flight_software.items()}
        return doc

    def to_yaml(self) -> str:
        return yaml.safe_dump(self.document(), sort_keys=True, default_flow_style=None)

    def hash(self) -> str:
        canonical = json.dumps(self.document(), sort_keys=True, separators=(",", ":"))
        return hashlib.sha256(canonical.encode()).hexdigest()


def _read_yaml(path: Path, what: str) -> dict[str, Any]:
    """A YAML file holding a mapping (see `acrv_sim.config.scenario.read_yaml_file`), or ConfigError."""
    try:
        return read_yaml_file(path, what)
    except ScenarioError as error:
        raise ConfigError(str(error)) from error


def _non_finite(value: Any) -> bool:
    if isinstance(value, float):
        return not math.isfinite(value)
    if isinstance(value, list | tuple):
        return any(_non_finite(v) for v in value)
    return False


def _check_finite(section: str, params: dict[str, Any]) -> None:
    for key, value in params.items():
        if _non_finite(value):
            msg = (
                f"flight_software.{section}.{cut(key)}: {show(value)}: expected finite numbers "
                "(no nan or inf)"
            )
            raise ConfigError(msg)


def _guidance_target_params(scenario: Scenario) -> dict[str, Any]:
    """The guidance's target parameters (rad), from the scenario's target."""
    latitude_rad, longitude_rad = scenario.target.position_rad
    return {"target_latitude_rad": latitude_rad, "target_longitude_rad": longitude_rad}


def resolve_run_config(
    document: dict[str, Any] | None = None,
    overrides: list[str] | None = None,
    seed: int | None = None,
) -> RunConfig:
    """Defaults <- document <- overrides <- seed, validated (raises ConfigError)."""
    base = _read_yaml(DEFAULT_SCENARIO_PATH, "default scenario")
    fsw_doc = _read_yaml(DEFAULT_FLIGHT_SOFTWARE_PATH, "default flight-software parameters")
    fsw_doc = fsw_doc.get("flight_software", fsw_doc)
    user = copy.deepcopy(document or {})
    user_fsw = user.pop("flight_software", None) or {}
    if not isinstance(user_fsw, dict):
        msg = (
            f"flight_software: {show(user_fsw)}: expected a mapping of sections {sorted(SECTIONS)}"
        )
        raise ConfigError(msg)
    try:
        pairs = parse_overrides(list(overrides or []))
    except ScenarioError as error:
        raise ConfigError(str(error)) from error
    scenario_overrides = {k: v for k, v in pairs.items() if not k.startswith("flight_software.")}
    fsw_overrides = {
        k.removeprefix("flight_software."): v
        for k, v in pairs.items()
        if k.startswith("flight_software.")
    }
    if seed is not None:
        scenario_overrides["seed"] = str(int(seed))
    merged = deep_merge(base, user)
    try:
        scenario = resolve(merged, scenario_overrides)
    except ScenarioError as error:
        raise ConfigError(str(error)) from error

    flat: dict[str, dict[str, Any]] = {name: {} for name in SECTIONS}
    for source, label in ((fsw_doc, "defaults"), (user_fsw, "flight_software")):
        for section, values in source.items():
            if section not in SECTIONS:
                msg = (
                    f"flight_software.{cut(section)}: unknown section; allowed: {sorted(SECTIONS)}"
                )
                raise ConfigError(msg)
            if not isinstance(values, dict):
                msg = (
                    f"flight_software.{section} ({label}): {show(values)}: expected a mapping "
                    "of parameters"
                )
                raise ConfigError(msg)
            flat[section].update(flatten_params(values))
    for dotted, text in fsw_overrides.items():
        section, _, key = dotted.partition(".")
        if section not in SECTIONS or not key:
            msg = f"--set flight_software.{cut(dotted)}: expected flight_software.<section>.<parameter>, sections {sorted(SECTIONS)}"
            raise ConfigError(msg)
        try:
            flat[section][key] = parse_value(f"flight_software.{dotted}", text)
        except ScenarioError as error:
            raise ConfigError(str(error)) from error
    for section, values in flat.items():
        _check_finite(section, values)

    rates = scenario.rates
    for section, spec in SECTIONS.items():
        if spec.rate_key is not None:
            flat[section]["rate_hz"] = float(getattr(rates, spec.rate_key))
    flat["navigation"]["seed"] = scenario.seed
    flat["guidance"].update(_guidance_target_params(scenario))

    complete: dict[str, dict[str, Any]] = {}
    for section, spec in SECTIONS.items():
        try:
            config = config_from_params(spec.config, flat[section])
        except (ParameterError, ValueError, TypeError) as error:
            msg = f"flight_software.{section}: {error}"
            raise ConfigError(msg) from error
        complete[section] = config_to_params(config)
        _check_finite(section, complete[section])
    continuous_plant = scenario.vehicle.rcs.continuous
    if continuous_plant != bool(complete["modulator"]["continuous"]):
        msg = (
            f"vehicle.rcs.actuator: {scenario.vehicle.rcs.actuator}: needs "
            f"flight_software.modulator.continuous: {str(continuous_plant).lower()} (the "
            "continuous actuator applies the commanded torque, the thrusters need pulses)"
        )
        raise ConfigError(msg)
    try:
        rates.control_period_steps  # noqa: B018 (validates the rate ratios)
    except ValueError as error:
        raise ConfigError(str(error)) from error
    return RunConfig(scenario=scenario, flight_software=complete)


def load_run_config(
    path: Path | None = None, overrides: list[str] | None = None, seed: int | None = None
) -> RunConfig:
    """Load a run configuration file (default: the nominal entry) and resolve it."""
    document = _read_yaml(path, "configuration file") if path is not None else {}
    return resolve_run_config(document, overrides, seed)


def deep_merge(base: dict[str, Any], update: Mapping[str, Any]) -> dict[str, Any]:
    """`base` with `update` merged into it key by key (sections recursively), both left alone:
    how a configuration file overrides the defaults (the campaign sections too)."""
    out = copy.deepcopy(base)
    for key, value in update.items():
        if isinstance(value, Mapping) and isinstance(out.get(key), dict):
            out[key] = deep_merge(out[key], value)
        else:
            out[key] = copy.deepcopy(value)
    return out


class _NoAliasDumper(yaml.SafeDumper):
    """rcl's parameter-file parser refuses YAML aliases; write repeated values out in full."""

    def ignore_aliases(self, data: Any) -> bool:
        return True


def dump_ros_parameters(params: dict[str, Any]) -> str:
    """A parameter dict as YAML that rcl (`--params-file`) accepts."""
    return yaml.dump(params, Dumper=_NoAliasDumper, sort_keys=False, default_flow_style=None)


def ros_parameters(
    config: RunConfig,
    *,
    scenario_file: Path,
    bag_path: Path,
    realtime_factor: float = 0.0,
    input_timeout_s: float = 10.0,
    startup_timeout_s: float | None = None,
    graph: Sequence[str] = RUN_GRAPH,
) -> dict[str, Any]:
    """The ROS 2 parameter file of a run (`--params-file`; `ros2 launch` takes it too).

    graph: the nodes of the run (what each lockstep node waits for before step 0);
    startup_timeout_s: how long each waits for step 0 (None: the nodes' default)."""
    rates = config_to_params(config.rates)
    common = {
        "use_sim_time": USE_SIM_TIME,
        "rates": rates,
        "initial_time_s": config.scenario.initial.time_s,
        "input_timeout_s": float(input_timeout_s),
        "wait_for_nodes": list(graph),
    }
    if startup_timeout_s is not None:
        common["startup_timeout_s"] = float(startup_timeout_s)
    params: dict[str, Any] = {
        "/acrv/plant": {
            "ros__parameters": {
                "use_sim_time": USE_SIM_TIME,
                "scenario_file": str(scenario_file),
                "realtime_factor": float(realtime_factor),
                "input_timeout_s": float(input_timeout_s),
                "wait_for_nodes": list(graph),
                **(
                    {}
                    if startup_timeout_s is None
                    else {"startup_timeout_s": common["startup_timeout_s"]}
                ),
            }
        },
        "/acrv/recorder": {
            "ros__parameters": {
                "bag_path": str(bag_path),
                # a progress line per simulated second, for the runner to show
                "progress_period_steps": max(1, round(config.rates.plant_hz)),
            }
        },
    }
    for node, sections in NODE_SECTIONS.items():
        node_params = dict(common)
        for section in sections:
            values = {k: v for k, v in config.flight_software[section].items() if v != []}
            node_params[section] = nest_params(values)
        params[f"/acrv/{node}"] = {"ros__parameters": node_params}
    if config.fsw_config().navigation.mode == "ins_gnss":  # the plant's sensor topics
        params["/acrv/plant"]["ros__parameters"]["sensors"] = True
        params["/acrv/recorder"]["ros__parameters"]["sensors"] = True
        gnss = config.scenario.sensors.gnss
        navigation = params["/acrv/navigation"]["ros__parameters"]
        navigation["gnss_rate_hz"] = float(gnss.rate_hz)
        navigation["gnss_latency_s"] = float(gnss.latency_s)
    return params
