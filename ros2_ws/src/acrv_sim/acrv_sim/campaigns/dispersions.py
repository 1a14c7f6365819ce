"""Monte Carlo dispersions: seeded per-case draws and their application to a batch of vehicles.

Every value lives in the ``dispersions:`` section of a campaign YAML (defaults, with sources, in
``config/montecarlo.yaml``); each leaf is the **1-sigma** of a zero-mean Gaussian in the unit its
name ends with (``_deg``, ``_m``, ``_m_s``, ``_deg_s``; ``_fraction`` = relative). Sources
(docs/design.md, Dispersions, unless noted):

=========================================  ==========================  ==========================
parameter                                  1 sigma (3 sigma)           source
=========================================  ==========================  ==========================
entry flight-path angle                    0.05 deg (0.15)             our assumption (LEO deorbit)
entry inertial speed                       3 m/s (9)                   our assumption
entry heading                              0.05 deg (0.15)             our assumption
entry position down-range / cross-range    1000 m / 300 m              our assumption
entry altitude                             100 m (300)                 our assumption
trim angle of attack (via z_cg)            0.667 deg (2)               Orion aero database
aerodynamic force scale                    1.67 % (5 %)                our assumption
L/D scale at fixed trim (lift only)        3.33 % (10 %)               Apollo/Orion aero database
                                                                       (L/D +-0.03 on 0.3, 3 s.)
centre of mass x / y (from the vertex)     10 mm / 5 mm (30 / 15)      our assumption
principal inertia Ixx, Iyy, Izz            2 % each                    paper ("2 % inertia ...")
density: 1-sigma profile                   3.5 % (30 km), 8.5 % (50),  NRLMSIS 2.1 vs US76 spread
                                           12 % (70), 10 % (80-110)
navigation biases (per ECI/body axis)      30 m, 0.05 m/s, 0.05 deg,   our assumption
                                           0.001 deg/s
RCS thrust scale, each of the 12 thrusters  1.67 % (5 %)               hydrazine thruster
                                                                       acceptance tolerance
RCS misalignment, 2 angles per thruster    0.333 deg (1 deg)           our assumption (mounting
                                                                       + thrust-vector offset)
environment (NRLMSIS / wind profile only)   date, time, F10.7, Ap,      docs/environment.md
                                           small-scale density, wind
=========================================  ==========================  ==========================

L/D scale: a lift-coefficient multiplier 1 + x (the force normal to the airflow; drag unchanged,
trim unchanged: ``models.aerodynamics.scale_lift``), on top of the force scale (lift and drag
together) and the trim-alpha dispersion (which in the Newtonian model also moves L/D:
+-2 deg trim <-> -+0.031 L/D). Thrusters (``models.rcs.thruster_tables``): thrust and mass flow
of thruster k times 1 + x_k (Isp unchanged); its force direction rotated by two angles about the
body axes perpendicular to it (``rcs.MISALIGNMENT_AXES``: x, y for the roll thrusters firing
along z, y, z for the others); torques about the vehicle's dispersed centre of mass.

Density: factor(h) = 1 + sigma(h) (sqrt(beta) b + sqrt(1 - beta) z(h)), b ~ N(0, 1) a bias
common to all altitudes, z(h) a unit-variance first-order Gauss-Markov process in altitude
(correlation length L: z_{k+1} = phi z_k + sqrt(1 - phi^2) n_k, phi = exp(-dh / L)), sigma(h)
interpolated linearly in the band table (held outside it), beta the bias share of the variance.
The total 1-sigma at every altitude is then exactly sigma(h). Factors are floored at 0.05.

Reproducibility: case i of a campaign with seed s draws from
``np.random.default_rng(np.random.SeedSequence([s, i]))`` alone (never one stream across the
batch): first one standard normal per scalar parameter (fixed order, drawn even when its sigma
is 0, so changing one sigma never changes another's draw), then the density bias, then the
density profile, then the appended parameters (APPENDED_PARAMETERS: L/D scale, 12 thrust
scales, 12 x 2 misalignment angles; added after the others so that the earlier draws keep their
values for a given seed). The same case is the same draw in any batch, any worker, any order.
The aerodynamic database's four group draws (CA, CN, Cm, damping; ``aero_database`` section,
multipliers of the database's Mach-dependent 1-sigma, used by ``vehicle.aero.model: apollo``
only) come from their own stream ``SeedSequence([s, i, 26001])`` (:func:`aero_database_draws`)
and are applied as ``params[:, P_AERO_DB_DRAW:+4]``. Conversely the ``aerodynamics`` group (trim,
force scale, L/D scale) is the Newtonian and constant models' uncertainty and is drawn but not
applied to the apollo database (:func:`newtonian_aero_dispersed`): nothing counts twice.

Environment (docs/environment.md): with ``environment.atmosphere: nrlmsis`` and/or
``environment.wind.model: profile`` a case also flies its own space weather, entry date and wind,
drawn from streams of their own so the draws above never move:
``SeedSequence([s, i, ATMOSPHERE_STREAM])`` (26002): day offset, time-of-day offset, F10.7a,
daily F10.7, Ap (:class:`EnvironmentModel`), then the small-scale density profile (the
DensityModel machinery with the smaller 1-sigma of ``dispersions.atmosphere_small_scale``,
which replaces the NRLMSIS-vs-US76 profile when NRLMSIS is flown);
``SeedSequence([s, i, WIND_STREAM])`` (26003): the (K, 2) standard normals of the wind
deviation profile (``models.wind``), applied to the HWM14 mean of the case's month.

Application: :func:`case_scenario` (entry state, aerodynamics, mass properties as an ordinary
validated scenario), :class:`BatchDispersion` (``plant_setup`` for PlantCore rows, the lift
scale ``params[:, P_LIFT_SCALE]``, thruster tables and density profiles, ``navigation_input``
for the per-vehicle navigation biases). The ROS nodes apply a
case file (:func:`write_case_file`) with the same functions.
"""

from __future__ import annotations

import datetime as dt
import itertools
import json
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from acrv_gnc.constants import EARTH_EQUATORIAL_RADIUS_M
from acrv_gnc.navigation import biased_truth
from acrv_sim.config.scenario import Scenario
from acrv_sim.models import kernel, rcs
from acrv_sim.models.aerodynamics import newtonian_table
from acrv_sim.models.atmosphere import AtmosphereTable, DensityPerturbation, nrlmsis_table
from acrv_sim.models.plant import PlantCore, initial_state_from_scenario, vehicle_parameter_row
from acrv_sim.models.wind import hwm14_climatology

FloatArray = NDArray[np.float64]
Values = dict[str, Any]

CONFIG_DIR = Path(__file__).resolve().parents[2] / "config"
DEFAULT_CAMPAIGN_PATH = CONFIG_DIR / "montecarlo.yaml"
DENSITY_FACTOR_FLOOR = 0.05
#: SeedSequence groups of the environment draws (never shift the case's main stream)
ATMOSPHERE_STREAM = 26002
#: F10.7 of the quiet Sun [sfu], the base level the active part adds to (docs/environment.md)
QUIET_SUN_F107_SFU = 67.0
WIND_STREAM = 26003
#: the environment draws of a case, in draw order (table columns)
ENVIRONMENT_NAMES = (
    "environment_day_offset_days",
    "environment_time_offset_h",
    "environment_f107a_sfu",
    "environment_f107_sfu",
    "environment_ap",
)
ENVIRONMENT_KEYS = (
    "day_offset_range_days",
    "time_offset_range_h",
    "f107a_range_sfu",
    "f107_daily_sigma_fraction",
    "ap_median",
    "ap_log_sigma",
)
#: altitudes [km] at which the drawn density factor is reported as a table column
DENSITY_REPORT_ALTITUDES_KM = (30.0, 50.0, 70.0, 90.0)


class DispersionError(ValueError):
    """A dispersion setting is invalid; the message names the key, the value and what is allowed."""


#: scalar parameters: (group, key) in draw order. The table column is f"{group}_{key}".
SCALAR_PARAMETERS: tuple[tuple[str, str], ...] = (
    ("entry", "flight_path_angle_deg"),
    ("entry", "speed_m_s"),
    ("entry", "heading_deg"),
    ("entry", "downrange_m"),
    ("entry", "crossrange_m"),
    ("entry", "altitude_m"),
    ("aerodynamics", "trim_alpha_deg"),
    ("aerodynamics", "force_scale_fraction"),
    ("mass_properties", "cg_x_m"),
    ("mass_properties", "cg_y_m"),
    ("mass_properties", "inertia_xx_fraction"),
    ("mass_properties", "inertia_yy_fraction"),
    ("mass_properties", "inertia_zz_fraction"),
    ("navigation", "position_bias_x_m"),
    ("navigation", "position_bias_y_m"),
    ("navigation", "position_bias_z_m"),
    ("navigation", "velocity_bias_x_m_s"),
    ("navigation", "velocity_bias_y_m_s"),
    ("navigation", "velocity_bias_z_m_s"),
    ("navigation", "attitude_bias_x_deg"),
    ("navigation", "attitude_bias_y_deg"),
    ("navigation", "attitude_bias_z_deg"),
    ("navigation", "rate_bias_x_deg_s"),
    ("navigation", "rate_bias_y_deg_s"),
    ("navigation", "rate_bias_z_deg_s"),
)
SCALAR_NAMES = tuple(f"{g}_{k}" for g, k in SCALAR_PARAMETERS)
DENSITY_KEYS = (
    "sigma_altitudes_km",
    "sigma_fractions",
    "bias_variance_fraction",
    "correlation_length_km",
    "grid_step_km",
    "grid_top_km",
)
#: names of the drawn density quantities in the case table
DENSITY_NAMES = (
    "atmosphere_density_bias_sigmas",
    *tuple(f"atmosphere_density_factor_{h:.0f}km" for h in DENSITY_REPORT_ALTITUDES_KM),
)
_AXIS_LETTERS = "xyz"
#: parameters drawn after the density profile: (group, key, table columns). The config leaf
#: f"{group}.{key}" is the 1-sigma of every column; per-thruster columns name the thruster index
#: and, for misalignment, the body axis of the rotation (rcs.MISALIGNMENT_AXES).
APPENDED_PARAMETERS: tuple[tuple[str, str, tuple[str, ...]], ...] = (
    ("aerodynamics", "lift_to_drag_scale_fraction", ("aerodynamics_lift_to_drag_scale_fraction",)),
    (
        "rcs",
        "thrust_scale_fraction",
        tuple(f"rcs_thruster_{k:02d}_thrust_scale_fraction" for k in range(12)),
    ),
    (
        "rcs",
        "misalignment_deg",
        tuple(
            f"rcs_thruster_{k:02d}_misalignment_{_AXIS_LETTERS[a]}_deg"
            for k in range(12)
            for a in rcs.MISALIGNMENT_AXES[k]
        ),
    ),
)
APPENDED_NAMES = tuple(name for _, _, names in APPENDED_PARAMETERS for name in names)
#: config 1-sigma key (f"{group}_{key}") of every appended column
APPENDED_SIGMA_KEYS = {
    name: f"{group}_{key}" for group, key, names in APPENDED_PARAMETERS for name in names
}
THRUST_SCALE_NAMES = APPENDED_PARAMETERS[1][2]
MISALIGNMENT_NAMES = APPENDED_PARAMETERS[2][2]
#: the aerodynamic database's coefficient groups (vehicle.aero.model: apollo; the other models
#: ignore them), in the order of kernel.P_AERO_DB_DRAW: one standard normal per group and case,
#: times the config value (a multiplier of the database's Mach-dependent 1-sigma, so 1.0 = the
#: database's uncertainty), from their own stream (:func:`aero_database_draws`)
AERO_DATABASE_GROUP = 26001
AERO_DATABASE_KEYS = ("ca_sigmas", "cn_sigmas", "cm_sigmas", "damping_sigmas")
AERO_DATABASE_NAMES = tuple(f"aero_database_{key}" for key in AERO_DATABASE_KEYS)
DISPERSION_NAMES = (
    SCALAR_NAMES + DENSITY_NAMES + APPENDED_NAMES + AERO_DATABASE_NAMES + ENVIRONMENT_NAMES
)


@dataclass(frozen=True)
class DensityModel:
    """Altitude-correlated density perturbation model (see the module docstring).

    sigma_altitudes_km / sigma_fractions: the 1-sigma band table (km, fraction of the density);
    bias_variance_fraction: share beta of the variance that is one bias for all altitudes;
    correlation_length_km: L of the Gauss-Markov process; grid_step_km / grid_top_km: the
    profile grid 0..top (the plant interpolates linearly and holds the end values).
    """

    sigma_altitudes_km: tuple[float, ...] = (30.0, 50.0, 70.0, 80.0, 110.0)
    sigma_fractions: tuple[float, ...] = (0.035, 0.085, 0.12, 0.10, 0.10)
    bias_variance_fraction: float = 0.5
    correlation_length_km: float = 10.0
    grid_step_km: float = 1.0
    grid_top_km: float = 150.0

    @property
    def grid_km(self) -> FloatArray:
        count = round(self.grid_top_km / self.grid_step_km) + 1
        return np.arange(count, dtype=np.float64) * float(self.grid_step_km)

    def sigma(self, altitude_km: FloatArray) -> FloatArray:
        """1-sigma relative density dispersion at altitude_km."""
        return np.asarray(
            np.interp(altitude_km, self.sigma_altitudes_km, self.sigma_fractions), dtype=np.float64
        )

    def factors(self, bias: float, profile: FloatArray) -> FloatArray:
        """Density factors on the grid from the standard normals (bias, profile[K])."""
        phi = math.exp(-self.grid_step_km / self.correlation_length_km)
        z = np.empty(profile.size)
        z[0] = profile[0]
        gain = math.sqrt(1.0 - phi * phi)
        for k in range(1, profile.size):
            z[k] = phi * z[k - 1] + gain * profile[k]
        beta = self.bias_variance_fraction
        x = math.sqrt(beta) * bias + math.sqrt(1.0 - beta) * z
        return np.maximum(1.0 + self.sigma(self.grid_km) * x, DENSITY_FACTOR_FLOOR)


@dataclass(frozen=True)
class EnvironmentModel:
    """Distributions of a case's entry date and space weather (docs/environment.md).

    day_offset_range_days / time_offset_range_h: (low, high) of uniform offsets added to the
    scenario's date_utc (whole days) and time of day (hours); f107a_range_sfu: (low, high) of a
    uniform 81-day mean F10.7; daily F10.7 = Fq + (F10.7a - Fq) (1 + f107_daily_sigma_fraction z)
    with Fq = QUIET_SUN_F107_SFU (the active part of the flux scatters, the quiet-Sun base does
    not), held to >= 50 sfu; daily Ap = ap_median exp(ap_log_sigma z) (lognormal), held to
    [0, 400]. A range (x, x) fixes the value. Sources of the defaults: docs/environment.md.
    """

    day_offset_range_days: tuple[float, float] = (-182.0, 183.0)
    time_offset_range_h: tuple[float, float] = (-12.0, 12.0)
    f107a_range_sfu: tuple[float, float] = (70.0, 200.0)
    f107_daily_sigma_fraction: float = 0.35
    ap_median: float = 10.0
    ap_log_sigma: float = 0.807

    def draw(self, rng: np.random.Generator) -> dict[str, float]:
        """One case's draw (ENVIRONMENT_NAMES), five variates from rng in a fixed order."""
        u_day, u_time, u_f107a = rng.random(3)
        z_f107, z_ap = rng.standard_normal(2)
        lo, hi = self.day_offset_range_days
        day = math.floor(lo + u_day * (hi - lo))
        lo_t, hi_t = self.time_offset_range_h
        lo_f, hi_f = self.f107a_range_sfu
        f107a = lo_f + u_f107a * (hi_f - lo_f)
        active = (f107a - QUIET_SUN_F107_SFU) * (1.0 + self.f107_daily_sigma_fraction * z_f107)
        return {
            "environment_day_offset_days": float(day),
            "environment_time_offset_h": float(lo_t + u_time * (hi_t - lo_t)),
            "environment_f107a_sfu": float(f107a),
            "environment_f107_sfu": float(max(QUIET_SUN_F107_SFU + active, 50.0)),
            "environment_ap": float(
                min(self.ap_median * math.exp(self.ap_log_sigma * z_ap), 400.0)
            ),
        }


#: small-scale density perturbations flown on top of NRLMSIS (docs/environment.md)
SMALL_SCALE_DENSITY = DensityModel(
    sigma_altitudes_km=(30.0, 50.0, 70.0, 80.0, 110.0),
    sigma_fractions=(0.02, 0.04, 0.06, 0.06, 0.06),
    bias_variance_fraction=0.0,
    correlation_length_km=5.0,
)


@dataclass(frozen=True)
class DispersionConfig:
    """1-sigma of every scalar parameter (by SCALAR_NAMES and the f"{group}_{key}" of the
    APPENDED_PARAMETERS), the density model, and the environment: space weather and date,
    small-scale density (flown with NRLMSIS), wind sigma scale (flown with the wind profile)."""

    sigmas: Mapping[str, float] = field(default_factory=dict)
    density: DensityModel = field(default_factory=DensityModel)
    enabled: bool = True
    environment: EnvironmentModel = field(default_factory=EnvironmentModel)
    small_scale_density: DensityModel = SMALL_SCALE_DENSITY
    wind_sigma_scale: float = 1.0

    def sigma(self, name: str) -> float:
        return float(self.sigmas.get(name, 0.0)) if self.enabled else 0.0


def _number(value: Any, where: str, *, positive: bool = False) -> float:
    ok = isinstance(value, int | float) and not isinstance(value, bool)
    if ok and math.isfinite(float(value)) and (float(value) > 0.0 if positive else value >= 0.0):
        return float(value)
    msg = f"{where} = {value!r}: expected a number {'> 0' if positive else '>= 0'}"
    raise DispersionError(msg)


def dispersion_config(section: Mapping[str, Any] | None) -> DispersionConfig:
    """Validate a ``dispersions:`` mapping (groups of 1-sigma values) into a DispersionConfig.

    Keys not given are 0 (not dispersed); ``enabled: false`` turns every dispersion off.
    """
    section = dict(section or {})
    enabled = section.pop("enabled", True)
    if not isinstance(enabled, bool):
        msg = f"dispersions.enabled = {enabled!r}: expected true or false"
        raise DispersionError(msg)
    groups: dict[str, set[str]] = {}
    for group, key in SCALAR_PARAMETERS:
        groups.setdefault(group, set()).add(key)
    for group, key, _ in APPENDED_PARAMETERS:
        groups.setdefault(group, set()).add(key)
    groups.setdefault("atmosphere", set()).update(DENSITY_KEYS)
    groups.setdefault("aero_database", set()).update(AERO_DATABASE_KEYS)
    groups["atmosphere_small_scale"] = set(DENSITY_KEYS)
    groups["space_weather"] = set(ENVIRONMENT_KEYS)
    groups["wind"] = {"sigma_scale"}
    sigmas: dict[str, float] = {}
    density_values: dict[str, Any] = {}
    small_values: dict[str, Any] = {}
    weather_values: dict[str, Any] = {}
    wind_scale = 1.0
    for group, values in section.items():
        if group not in groups:
            msg = f"dispersions.{group}: unknown group; allowed: {sorted(groups)} and 'enabled'"
            raise DispersionError(msg)
        if not isinstance(values, Mapping):
            msg = f"dispersions.{group} = {values!r}: expected a mapping of 1-sigma values"
            raise DispersionError(msg)
        for key, value in values.items():
            where = f"dispersions.{group}.{key}"
            if key not in groups[group]:
                msg = f"{where}: unknown key; allowed: {sorted(groups[group])}"
                raise DispersionError(msg)
            if group == "atmosphere":
                density_values[key] = value
            elif group == "atmosphere_small_scale":
                small_values[key] = value
            elif group == "space_weather":
                weather_values[key] = value
            elif group == "wind":
                wind_scale = _number(value, where)
            else:
                sigmas[f"{group}_{key}"] = _number(value, where)
    return DispersionConfig(
        sigmas=sigmas,
        density=_density_model(density_values),
        enabled=enabled,
        environment=_environment_model(weather_values),
        small_scale_density=_density_model(
            small_values, SMALL_SCALE_DENSITY, "dispersions.atmosphere_small_scale"
        ),
        wind_sigma_scale=wind_scale,
    )


def _range(value: Any, where: str, low: float, high: float) -> tuple[float, float]:
    ok = isinstance(value, list | tuple) and len(value) == 2
    ok = ok and all(isinstance(v, int | float) and not isinstance(v, bool) for v in value)
    if ok and all(math.isfinite(float(v)) for v in value):
        a, b = float(value[0]), float(value[1])
        if low <= a <= b <= high:
            return a, b
    msg = f"{where} = {value!r}: expected [low, high] with {low:g} <= low <= high <= {high:g}"
    raise DispersionError(msg)


def _environment_model(values: Mapping[str, Any]) -> EnvironmentModel:
    base = EnvironmentModel()
    where = "dispersions.space_weather"
    ap_median = _number(values.get("ap_median", base.ap_median), f"{where}.ap_median")
    if ap_median > 400.0:
        msg = f"{where}.ap_median = {ap_median}: expected a number in [0, 400]"
        raise DispersionError(msg)
    return EnvironmentModel(
        day_offset_range_days=_range(
            values.get("day_offset_range_days", base.day_offset_range_days),
            f"{where}.day_offset_range_days",
            -366.0,
            366.0,
        ),
        time_offset_range_h=_range(
            values.get("time_offset_range_h", base.time_offset_range_h),
            f"{where}.time_offset_range_h",
            -24.0,
            24.0,
        ),
        f107a_range_sfu=_range(
            values.get("f107a_range_sfu", base.f107a_range_sfu),
            f"{where}.f107a_range_sfu",
            50.0,
            400.0,
        ),
        f107_daily_sigma_fraction=_number(
            values.get("f107_daily_sigma_fraction", base.f107_daily_sigma_fraction),
            f"{where}.f107_daily_sigma_fraction",
        ),
        ap_median=ap_median,
        ap_log_sigma=_number(
            values.get("ap_log_sigma", base.ap_log_sigma), f"{where}.ap_log_sigma"
        ),
    )


def _density_model(
    values: Mapping[str, Any],
    base: DensityModel | None = None,
    where: str = "dispersions.atmosphere",
) -> DensityModel:
    base = DensityModel() if base is None else base
    altitudes = tuple(values.get("sigma_altitudes_km", base.sigma_altitudes_km))
    fractions = tuple(values.get("sigma_fractions", base.sigma_fractions))
    for i, a in enumerate(altitudes):
        _number(a, f"{where}.sigma_altitudes_km[{i}]")
    for i, s in enumerate(fractions):
        _number(s, f"{where}.sigma_fractions[{i}]")
    if len(altitudes) != len(fractions) or not altitudes:
        msg = (
            f"{where}: sigma_altitudes_km ({len(altitudes)} values) and sigma_fractions "
            f"({len(fractions)} values) must be non-empty and of equal length"
        )
        raise DispersionError(msg)
    if any(b <= a for a, b in itertools.pairwise(altitudes)):
        msg = f"{where}.sigma_altitudes_km = {list(altitudes)}: must increase strictly"
        raise DispersionError(msg)
    beta = _number(
        values.get("bias_variance_fraction", base.bias_variance_fraction),
        f"{where}.bias_variance_fraction",
    )
    if beta > 1.0:
        msg = f"{where}.bias_variance_fraction = {beta}: expected a number in [0, 1]"
        raise DispersionError(msg)
    model = DensityModel(
        sigma_altitudes_km=tuple(float(a) for a in altitudes),
        sigma_fractions=tuple(float(s) for s in fractions),
        bias_variance_fraction=beta,
        correlation_length_km=_number(
            values.get("correlation_length_km", base.correlation_length_km),
            f"{where}.correlation_length_km",
            positive=True,
        ),
        grid_step_km=_number(
            values.get("grid_step_km", base.grid_step_km), f"{where}.grid_step_km", positive=True
        ),
        grid_top_km=_number(
            values.get("grid_top_km", base.grid_top_km), f"{where}.grid_top_km", positive=True
        ),
    )
    if model.grid_km.size < 2:
        msg = f"{where}: grid_top_km / grid_step_km gives fewer than 2 grid points"
        raise DispersionError(msg)
    return model


@dataclass(frozen=True)
class CaseDraw:
    """The dispersed inputs of one case: deviations (by SCALAR_NAMES + APPENDED_NAMES), the
    density profile, and the environment: ``environment`` (ENVIRONMENT_NAMES; empty = the
    scenario's date and space weather), the small-scale density factors on
    ``small_density_step_m`` (empty = none) and the wind deviation normals (K x 2 flattened,
    times the sigma scale; empty = the mean wind)."""

    index: int
    seed: int
    values: dict[str, float]
    density_bias_sigmas: float
    density_start_m: float
    density_step_m: float
    density_factors: tuple[float, ...]
    environment: dict[str, float] = field(default_factory=dict)
    small_density_step_m: float = 1000.0
    small_density_factors: tuple[float, ...] = ()
    wind_normals: tuple[float, ...] = ()

    def table_row(self) -> dict[str, float]:
        """The case's dispersed inputs as table columns (DISPERSION_NAMES)."""
        factors = np.asarray(self.density_factors)
        grid_m = self.density_start_m + self.density_step_m * np.arange(factors.size)
        row = {name: float(self.values[name]) for name in SCALAR_NAMES}
        row["atmosphere_density_bias_sigmas"] = float(self.density_bias_sigmas)
        for h in DENSITY_REPORT_ALTITUDES_KM:
            row[f"atmosphere_density_factor_{h:.0f}km"] = float(np.interp(h * 1e3, grid_m, factors))
        row.update({name: float(self.values[name]) for name in APPENDED_NAMES})
        row.update({name: float(self.values[name]) for name in AERO_DATABASE_NAMES})
        row.update(
            {name: float(self.environment.get(name, math.nan)) for name in ENVIRONMENT_NAMES}
        )
        return row

    def to_json(self) -> str:
        return json.dumps(
            {
                "index": self.index,
                "seed": self.seed,
                "values": self.values,
                "density_bias_sigmas": self.density_bias_sigmas,
                "density_start_m": self.density_start_m,
                "density_step_m": self.density_step_m,
                "density_factors": list(self.density_factors),
                "environment": self.environment,
                "small_density_step_m": self.small_density_step_m,
                "small_density_factors": list(self.small_density_factors),
                "wind_normals": list(self.wind_normals),
            },
            indent=1,
        )

    @classmethod
    def from_json(cls, text: str) -> CaseDraw:
        doc = json.loads(text)
        missing = [name for name in SCALAR_NAMES if name not in doc.get("values", {})]
        if missing:
            msg = f"case draw: missing values {missing}"
            raise DispersionError(msg)
        # a case file written before the appended parameters existed flies them nominal
        values = dict.fromkeys(APPENDED_NAMES + AERO_DATABASE_NAMES, 0.0)
        values.update({k: float(v) for k, v in doc["values"].items()})
        return cls(
            index=int(doc["index"]),
            seed=int(doc["seed"]),
            values=values,
            density_bias_sigmas=float(doc["density_bias_sigmas"]),
            density_start_m=float(doc["density_start_m"]),
            density_step_m=float(doc["density_step_m"]),
            density_factors=tuple(float(x) for x in doc["density_factors"]),
            environment={k: float(v) for k, v in doc.get("environment", {}).items()},
            small_density_step_m=float(doc.get("small_density_step_m", 1000.0)),
            small_density_factors=tuple(float(x) for x in doc.get("small_density_factors", [])),
            wind_normals=tuple(float(x) for x in doc.get("wind_normals", [])),
        )


def case_rng(seed: int, index: int) -> np.random.Generator:
    """The random generator of case `index` of a campaign with `seed` (nothing else)."""
    return np.random.default_rng(np.random.SeedSequence([int(seed), int(index)]))


def aero_database_draws(config: DispersionConfig, seed: int, index: int) -> dict[str, float]:
    """The aerodynamic-database group draws of case `index` (AERO_DATABASE_NAMES, in units of
    the database's 1-sigma): one standard normal per group from
    ``SeedSequence([seed, index, AERO_DATABASE_GROUP])`` alone, so they never shift the other
    draws and are the same in any batch."""
    rng = np.random.default_rng(
        np.random.SeedSequence([int(seed), int(index), AERO_DATABASE_GROUP])
    )
    normals = rng.standard_normal(len(AERO_DATABASE_NAMES))
    return {
        name: float(z) * config.sigma(name)
        for name, z in zip(AERO_DATABASE_NAMES, normals, strict=True)
    }


def draw_case(config: DispersionConfig, seed: int, index: int) -> CaseDraw:
    """Draw case `index` of a campaign (reproducible from seed, index and the config alone)."""
    if seed < 0 or index < 0:
        msg = f"seed = {seed}, index = {index}: both must be >= 0"
        raise DispersionError(msg)
    rng = case_rng(seed, index)
    normals = rng.standard_normal(len(SCALAR_NAMES))
    bias = float(rng.standard_normal())
    grid = config.density.grid_km
    profile = rng.standard_normal(grid.size)
    appended = rng.standard_normal(len(APPENDED_NAMES))
    values = {
        name: float(z) * config.sigma(name) for name, z in zip(SCALAR_NAMES, normals, strict=True)
    }
    for name, z in zip(APPENDED_NAMES, appended, strict=True):
        values[name] = float(z) * config.sigma(APPENDED_SIGMA_KEYS[name])
    values.update(aero_database_draws(config, seed, index))
    if config.enabled:
        factors = config.density.factors(bias, profile)
    else:
        factors, bias = np.ones(grid.size), 0.0
    environment, small, wind = _draw_environment(config, seed, index)
    return CaseDraw(
        index=int(index),
        seed=int(seed),
        values=values,
        density_bias_sigmas=bias,
        density_start_m=0.0,
        density_step_m=config.density.grid_step_km * 1e3,
        density_factors=tuple(float(f) for f in factors),
        environment=environment,
        small_density_step_m=config.small_scale_density.grid_step_km * 1e3,
        small_density_factors=tuple(float(f) for f in small),
        wind_normals=tuple(float(x) for x in wind.ravel()),
    )


def _draw_environment(
    config: DispersionConfig, seed: int, index: int
) -> tuple[dict[str, float], FloatArray, FloatArray]:
    """(date and space weather, small-scale density factors, scaled wind normals (K, 2)) of a
    case, from the atmosphere and wind streams of its own (nothing when dispersions are off)."""
    if not config.enabled:
        return {}, np.empty(0), np.empty(0)
    rng = np.random.default_rng(np.random.SeedSequence([int(seed), int(index), ATMOSPHERE_STREAM]))
    environment = config.environment.draw(rng)
    small = config.small_scale_density
    small_bias = float(rng.standard_normal())
    small_factors = small.factors(small_bias, rng.standard_normal(small.grid_km.size))
    wind_rng = np.random.default_rng(np.random.SeedSequence([int(seed), int(index), WIND_STREAM]))
    levels = hwm14_climatology().altitude_km.size
    wind = wind_rng.standard_normal((levels, 2)) * config.wind_sigma_scale
    return environment, small_factors, wind


def case_date_utc(scenario: Scenario, draw: CaseDraw) -> dt.datetime:
    """The case's entry date: the scenario's date_utc plus its drawn day and time offsets."""
    env = draw.environment
    return scenario.environment.entry_date_utc + dt.timedelta(
        days=env.get("environment_day_offset_days", 0.0),
        hours=env.get("environment_time_offset_h", 0.0),
    )


def case_atmosphere(scenario: Scenario, draw: CaseDraw) -> AtmosphereTable:
    """The case's NRLMSIS table: its date and space weather (the scenario's where not drawn)."""
    env, nominal = draw.environment, scenario.environment
    return nrlmsis_table(
        case_date_utc(scenario, draw),
        env.get("environment_f107_sfu", nominal.f107_sfu),
        env.get("environment_f107a_sfu", nominal.f107a_sfu),
        env.get("environment_ap", nominal.ap),
    )


def case_wind_profile(scenario: Scenario, draw: CaseDraw) -> FloatArray:
    """(K, 2) (north, east) wind [m/s] of the case on the HWM14 table grid: the mean of the
    month of its date plus its deviation profile."""
    climate = hwm14_climatology()
    month = case_date_utc(scenario, draw).month
    if not draw.wind_normals:
        return climate.profile(month)
    return climate.profile(month, np.reshape(draw.wind_normals, (-1, 2)))


def draw_cases(config: DispersionConfig, seed: int, indices: Sequence[int]) -> list[CaseDraw]:
    return [draw_case(config, seed, i) for i in indices]


# --- application ---------------------------------------------------------------------------


def _trim_coefficients(alpha_rad: float) -> tuple[float, float, float]:
    """(cx, cz, cm_vertex) of the plant's Newtonian table at total angle of attack alpha_rad."""
    table = newtonian_table()
    grid = np.arange(table.cx.size) * table.step_rad
    return tuple(
        float(np.interp(alpha_rad, grid, c)) for c in (table.cx, table.cz, table.cm_vertex)
    )  # type: ignore[return-value]


def _trim_z(x_cg_m: float, alpha_rad: float, diameter_m: float) -> float:
    """z_cg [m] for Cm = 0 about the centre of mass at alpha_rad (as aerodynamics.trim_cg_z)."""
    fx, fz, my = _trim_coefficients(alpha_rad)
    return (my * diameter_m + x_cg_m * fz) / fx


def case_scenario(scenario: Scenario, draw: CaseDraw) -> Scenario:
    """The scenario of one dispersed vehicle: entry state, aerodynamics and mass properties.

    Entry position: the down-range / cross-range offsets (m, along / right of the entry heading)
    move latitude/longitude on a sphere of radius a + h (below 0.5 % error for km offsets).
    Trim: z_cg moves by the difference of the table trim z at (x_cg + dx, alpha0 + dalpha) and
    at (x_cg, alpha0), alpha0 = the scenario's initial angle of attack (160 deg). The trim and
    force-scale draws are the Newtonian and constant models' uncertainty: with
    vehicle.aero.model apollo they are not applied (the database's own groups carry trim, lift
    and drag; :func:`newtonian_aero_dispersed`). The initial attitude is rebuilt from the
    dispersed flight-path angle and heading (aerodynamic attitude).
    """
    v = draw.values
    newtonian = newtonian_aero_dispersed(scenario)
    init = scenario.initial
    if init.state_frame != "geodetic":
        msg = (
            f"initial.state_frame = {init.state_frame!r}: entry-state dispersions need "
            "'geodetic' (latitude/longitude/altitude, speed, flight-path angle, heading)"
        )
        raise DispersionError(msg)
    psi = math.radians(init.heading_deg)
    north = v["entry_downrange_m"] * math.cos(psi) - v["entry_crossrange_m"] * math.sin(psi)
    east = v["entry_downrange_m"] * math.sin(psi) + v["entry_crossrange_m"] * math.cos(psi)
    radius = EARTH_EQUATORIAL_RADIUS_M + init.altitude_m
    lat = math.radians(init.latitude_deg)
    dispersed_initial = replace(
        init,
        latitude_deg=init.latitude_deg + math.degrees(north / radius),
        longitude_deg=init.longitude_deg + math.degrees(east / (radius * math.cos(lat))),
        altitude_m=init.altitude_m + v["entry_altitude_m"],
        speed_m_s=init.speed_m_s + v["entry_speed_m_s"],
        flight_path_angle_deg=init.flight_path_angle_deg + v["entry_flight_path_angle_deg"],
        heading_deg=init.heading_deg + v["entry_heading_deg"],
    )

    vehicle = scenario.vehicle
    aero = vehicle.aero
    x0, y0, z0 = aero.cg_from_vertex_m
    x1 = x0 + v["mass_properties_cg_x_m"]
    alpha0 = math.radians(init.angle_of_attack_deg)
    alpha1 = alpha0 + (math.radians(v["aerodynamics_trim_alpha_deg"]) if newtonian else 0.0)
    length = float(vehicle.reference_length_m)
    dz = _trim_z(x1, alpha1, length) - _trim_z(x0, alpha0, length)
    dispersed_aero = replace(
        aero,
        cg_from_vertex_m=(x1, y0 + v["mass_properties_cg_y_m"], z0 + dz),
        force_scale=aero.force_scale
        * (1.0 + (v["aerodynamics_force_scale_fraction"] if newtonian else 0.0)),
    )
    inertia = vehicle.total_inertia_kg_m2
    scale = np.array(
        [
            v["mass_properties_inertia_xx_fraction"],
            v["mass_properties_inertia_yy_fraction"],
            v["mass_properties_inertia_zz_fraction"],
        ]
    )
    delta = np.asarray(vehicle.delta_inertia_kg_m2, dtype=float) + np.diag(np.diag(inertia) * scale)
    dispersed_vehicle = replace(
        vehicle,
        aero=dispersed_aero,
        delta_inertia_kg_m2=tuple(tuple(row) for row in delta.tolist()),
    )
    return replace(scenario, initial=dispersed_initial, vehicle=dispersed_vehicle)


def navigation_bias_vector(draw: CaseDraw) -> FloatArray:
    """(12,) navigation bias: position m, velocity m/s (ECI), attitude rad, rate rad/s (body)."""
    v = draw.values
    axes = ("x", "y", "z")
    return np.concatenate(
        [
            [v[f"navigation_position_bias_{a}_m"] for a in axes],
            [v[f"navigation_velocity_bias_{a}_m_s"] for a in axes],
            np.radians([v[f"navigation_attitude_bias_{a}_deg"] for a in axes]),
            np.radians([v[f"navigation_rate_bias_{a}_deg_s"] for a in axes]),
        ]
    )


def newtonian_aero_dispersed(scenario: Scenario) -> bool:
    """Whether the ``aerodynamics`` group (trim, force scale, L/D scale) applies to the
    scenario's aerodynamic model: the Newtonian and constant models, not the apollo database,
    whose ``aero_database`` groups disperse the same quantities (not counted twice)."""
    return scenario.vehicle.aero.model != "apollo"


def lift_scale(draw: CaseDraw, scenario: Scenario) -> float:
    """Lift-coefficient multiplier of the case (L/D scale at fixed trim, drag unchanged); 1 for
    the apollo database (:func:`newtonian_aero_dispersed`)."""
    if not newtonian_aero_dispersed(scenario):
        return 1.0
    return 1.0 + draw.values.get("aerodynamics_lift_to_drag_scale_fraction", 0.0)


def aero_database_row(draw: CaseDraw) -> FloatArray:
    """(4,) the case's database group draws for kernel.P_AERO_DB_DRAW (0 if the case has none)."""
    return np.array([draw.values.get(name, 0.0) for name in AERO_DATABASE_NAMES])


def thrust_scale(draw: CaseDraw) -> FloatArray:
    """(12,) thrust multipliers of the case's thrusters."""
    return 1.0 + np.array([draw.values.get(name, 0.0) for name in THRUST_SCALE_NAMES])


def misalignment_rad(draw: CaseDraw) -> FloatArray:
    """(12, 2) misalignment angles [rad] of the case's thrusters (about rcs.MISALIGNMENT_AXES)."""
    degrees = [draw.values.get(name, 0.0) for name in MISALIGNMENT_NAMES]
    return np.radians(np.reshape(degrees, (rcs.NUMBER_OF_THRUSTERS, 2)))


@dataclass
class BatchDispersion:
    """The cases of one batch (vehicle i = draws[i]) applied to the engine's plant and FSW."""

    draws: Sequence[CaseDraw]
    _bias: FloatArray = field(init=False, repr=False)

    def __post_init__(self) -> None:
        if not self.draws:
            msg = "BatchDispersion: no cases"
            raise DispersionError(msg)
        self._bias = np.stack([navigation_bias_vector(d) for d in self.draws])

    def plant_setup(self, plant: PlantCore) -> None:
        """Edit PlantCore rows per case: the case index, initial state, parameter row (with the
        lift scale), thruster tables (thrust scale, misalignment, torque about the dispersed
        centre of mass) and density profile."""
        if plant.batch_size != len(self.draws):
            msg = f"plant batch_size {plant.batch_size} != {len(self.draws)} cases"
            raise DispersionError(msg)
        starts = {d.density_start_m for d in self.draws}
        steps = {d.density_step_m for d in self.draws}
        sizes = {len(d.density_factors) for d in self.draws}
        if len(starts) != 1 or len(steps) != 1 or len(sizes) != 1:
            msg = "cases of one batch must share the density grid (same dispersion config)"
            raise DispersionError(msg)
        plant.case_indices = np.array([d.index for d in self.draws], dtype=np.int64)
        plant.case_seeds = np.array([d.seed for d in self.draws], dtype=np.int64)
        cg_offsets = np.zeros((len(self.draws), 3))
        for i, draw in enumerate(self.draws):
            scenario = case_scenario(plant.scenario, draw)
            r, v, q, w = initial_state_from_scenario(scenario)
            plant.state[i, 0:3] = r
            plant.state[i, 3:6] = v
            plant.state[i, 6:10] = q
            plant.state[i, 10:13] = w
            plant.params[i] = vehicle_parameter_row(scenario)
            plant.params[i, kernel.P_LIFT_SCALE] = lift_scale(draw, plant.scenario)
            plant.params[i, kernel.P_AERO_DB_DRAW : kernel.P_AERO_DB_DRAW + 4] = aero_database_row(
                draw
            )
            cg = scenario.vehicle.aero.cg_from_vertex_m
            cg_offsets[i] = np.subtract(cg, plant.scenario.vehicle.aero.cg_from_vertex_m)
        plant.set_thruster_dispersion(
            np.stack([thrust_scale(d) for d in self.draws]),
            np.stack([misalignment_rad(d) for d in self.draws]),
            cg_offsets,
        )
        env = plant.scenario.environment
        if env.atmosphere == "nrlmsis":
            plant.set_environment_atmosphere(
                [case_atmosphere(plant.scenario, d) for d in self.draws]
            )
            plant.set_density_perturbation(self._small_scale_density())
        else:
            plant.set_density_perturbation(
                DensityPerturbation(
                    starts.pop(),
                    steps.pop(),
                    np.array([d.density_factors for d in self.draws], dtype=float),
                )
            )
        if env.wind.model == "profile":
            plant.set_wind_profile(
                np.stack([case_wind_profile(plant.scenario, d) for d in self.draws]),
                0.0,
                hwm14_climatology().step_m,
            )

    def _small_scale_density(self) -> DensityPerturbation:
        """The small-scale density profiles flown on top of NRLMSIS (ones where not drawn)."""
        sizes = {len(d.small_density_factors) for d in self.draws}
        steps = {d.small_density_step_m for d in self.draws}
        if len(sizes) != 1 or len(steps) != 1:
            msg = "cases of one batch must share the small-scale density grid"
            raise DispersionError(msg)
        if sizes == {0}:
            return DensityPerturbation.none(len(self.draws))
        factors = np.array([d.small_density_factors for d in self.draws], dtype=float)
        return DensityPerturbation(0.0, steps.pop(), factors)

    def navigation_input(self, truth: Values) -> Values:
        """Truth with each vehicle's constant navigation biases (what the navigation sees);
        `acrv_gnc.navigation.biased_truth`, the function the navigation node applies too."""
        return biased_truth(truth, self._bias)


def write_case_file(path: Path, draw: CaseDraw) -> Path:
    """Write one case draw (JSON) for the ROS nodes' ``dispersion_file`` parameter."""
    path.write_text(draw.to_json())
    return path


def load_case_file(path: Path | str) -> BatchDispersion:
    """The one-vehicle BatchDispersion of a case file (plant and navigation nodes)."""
    try:
        text = Path(path).read_text()
    except OSError as error:
        msg = f"dispersion_file {path}: cannot read ({error})"
        raise DispersionError(msg) from error
    return BatchDispersion([CaseDraw.from_json(text)])
