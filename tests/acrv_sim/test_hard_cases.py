"""The hard dispersed cases of each world, flown in-process in one batch per world, against the
mission limits (docs/design.md, Mission limits) with margins; the tuned guidance values that keep
the earlier world's cases within 4 g, each moved to where it no longer protects, must let a hard
case exceed it.

Worlds: the default (the harder world with the INS/GNSS navigator; tests/data/hard_cases.csv) and
the earlier one (config/earlier_world.yaml: Newtonian aerodynamics, US76, no wind, truth
navigation; tests/data/hard_cases_earlier_world.csv). Each file says where its cases come from.

Margins: the load factor must stay MARGIN_G below 4 g, a regression band: the earlier world's
hardest passing case (seed 3, case 468) flies at 3.995 g, so a change that costs any hard case
more than 0.004 g of its margin shows here before a 1000-case campaign shows it. Landing: 7.6 km
(the requirement itself). Heat flux and dynamic pressure: their limits (500 kW/m^2, 15 kPa). The
attitude command |u_i| <= E_i (the paper's modulator condition) at every tick: a known failure is
a strict xfail per world, so it says when it holds.
"""

from __future__ import annotations

import csv
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import pytest

from acrv_gnc.modulator import ModulatorConfig
from acrv_sim.campaigns.campaign import load_campaign
from acrv_sim.campaigns.campaign_report import LIMITS, REQUIREMENT_KM
from acrv_sim.config.run_config import CONFIG_DIR
from acrv_sim.engines.montecarlo import fly_named_cases

DATA = Path(__file__).resolve().parents[1] / "data"
#: world -> (run configuration, None = the defaults; cases file; |u| <= E known broken: why)
WORLDS: dict[str, tuple[Path | None, Path, str]] = {
    "default": (
        None,
        DATA / "hard_cases.csv",
        "issue #28: dispersed cases still exceed E (15 of the 26 hard cases, up to 3.84 E on "
        "roll in seed 5 case 64 at the subsonic end, where its alpha departs from the trim): "
        "not yet shaped for every dispersed flight",
    ),
    "earlier": (
        CONFIG_DIR / "earlier_world.yaml",
        DATA / "hard_cases_earlier_world.csv",
        "issue #28: 1.2-1.7 E at each reversal's torque switch (no onset limit in that world)",
    ),
}
MARGIN_G = 0.004
LOAD_LIMIT_G = LIMITS["peak_load_factor_g"]

pytestmark = pytest.mark.slow


@dataclass(frozen=True)
class HardCase:
    world: str
    seed: int
    index: int
    expected: str
    why: str

    @property
    def key(self) -> tuple[int, int]:
        return (self.seed, self.index)

    @property
    def name(self) -> str:
        return f"{self.world}-seed{self.seed}-case{self.index}"


def hard_cases(world: str) -> list[HardCase]:
    with WORLDS[world][1].open() as stream:
        lines = [line for line in stream if not line.startswith("#")]
    return [
        HardCase(world, int(r["seed"]), int(r["index"]), r["expected"], r["why"])
        for r in csv.DictReader(lines)
    ]


CASES = [case for world in WORLDS for case in hard_cases(world)]


def fly(
    world: str, cases: list[tuple[int, int]], overrides: tuple[str, ...] = ()
) -> dict[tuple[int, int], Any]:
    """The cases flown together with the world's campaign defaults (and --set style overrides)."""
    config = WORLDS[world][0]
    campaign = load_campaign(config, list(overrides), runs=1, seed=0, batch_size=len(cases))
    rows = fly_named_cases(campaign, cases)
    return {(int(r["seed"]), int(r["index"])): r for r in rows}


_FLOWN: dict[str, dict[tuple[int, int], Any]] = {}


def flown(world: str) -> dict[tuple[int, int], Any]:
    """Every hard case of the world, flown once per test session in one batch."""
    if world not in _FLOWN:
        _FLOWN[world] = fly(world, [c.key for c in CASES if c.world == world])
    return _FLOWN[world]


def _params(requirement: str) -> list[Any]:
    out = []
    for case in CASES:
        marks = []
        if case.expected == requirement:
            marks.append(pytest.mark.xfail(strict=True, reason=f"known: {case.why}"))
        out.append(pytest.param(case, id=case.name, marks=marks))
    return out


@pytest.mark.parametrize("world", list(WORLDS))
def test_the_file_names_each_case_once_with_a_known_expectation(world: str) -> None:
    cases = hard_cases(world)
    keys = [c.key for c in cases]
    assert len(keys) == len(set(keys))
    assert {c.expected for c in cases} <= {"pass", "over_4g", "beyond_7.6km"}
    assert all(c.why for c in cases)


@pytest.mark.parametrize("case", _params("over_4g"))
def test_peak_load_factor_below_4_g_with_margin(case: HardCase) -> None:
    row = flown(case.world)[case.key]
    assert row["end_condition"] == "altitude"
    assert row["peak_load_factor_g"] <= LOAD_LIMIT_G - MARGIN_G, case.why


@pytest.mark.parametrize("case", _params("beyond_7.6km"))
def test_lands_within_the_requirement(case: HardCase) -> None:
    assert flown(case.world)[case.key]["miss_distance_km"] <= REQUIREMENT_KM, case.why


@pytest.mark.parametrize("case", [pytest.param(c, id=c.name) for c in CASES])
def test_heat_flux_and_dynamic_pressure_within_limits(case: HardCase) -> None:
    row = flown(case.world)[case.key]
    assert row["peak_heat_flux_kw_m2"] <= LIMITS["peak_heat_flux_kw_m2"]
    assert row["peak_dynamic_pressure_kpa"] <= LIMITS["peak_dynamic_pressure_kpa"]


@pytest.mark.parametrize(
    "world",
    [
        pytest.param(w, marks=[pytest.mark.xfail(strict=True, reason=why)] if why else [])
        for w, (_, _, why) in WORLDS.items()
    ],
)
def test_attitude_command_within_the_thruster_amplitude(world: str) -> None:
    E = ModulatorConfig().torque_amplitude_n_m
    over = {
        (key, axis): row[f"max_torque_command_{axis}_n_m"] / amplitude
        for key, row in flown(world).items()
        for axis, amplitude in zip("xyz", E, strict=True)
        if row[f"max_torque_command_{axis}_n_m"] > amplitude
    }
    assert not over, over


#: Tuned guidance values that keep the earlier world's hard cases within 4 g: (setting, tuned value, a value
#: where it no longer protects, the hard cases that must then exceed 4 g). The tuned value's
#: side is test_peak_load_factor_below_4_g_with_margin on the same cases.
#: Moved, measured on commit 32f7065: the layer barrier at 4.3 g: 4.02 / 4.05 g; the 3.6 g
#: load barrier's omega 0.14 rad/s: case 894 4.72 g; its n_max at 4.0 g: 4.12 / 4.17 g.
TUNED_VALUES = [
    ("guidance.layer_barrier_load_limit_g", 3.85, 4.3, [(2, 297), (1, 894)]),
    ("guidance.predictor_barrier_omega_rad_s", 0.07, 0.14, [(1, 894)]),
    ("guidance.predictor_load_limit_g", 3.6, 4.0, [(2, 297), (3, 468)]),
]


#: Tuned guidance values of the default world, each with a value on either side where it no
#: longer protects: (setting, tuned value, moved value, hard cases of the default world, the limit
#: every one of them must then break: "landing" = beyond 7.6 km, "load" = over 4 g). The tuned
#: side is the landing and load tests above on the same cases. Moved, measured on the default
#: world of 2026-12-24 (docs/guidance.md, shallow entries): the range-out-of-reach load limit
#: back at the 3.6 g barrier (0): 9256 11.95 km, 2905 8.56 km; at the 4 g mission limit itself:
#: seed 5 case 2 4.16 g, 1356 4.03 g; the prediction holding the sensed L/D and CD down to the
#: final-phase speed (predictor_flies_trim_aero false): seed 4 case 509 9.41 km, 1356 12.73 km.
DEFAULT_TUNED_VALUES = [
    (
        "guidance.range_out_of_reach_load_limit_g", 3.75, 0.0,
        [(20261223, 9256), (20261223, 2905)], "landing",
    ),
    (
        "guidance.range_out_of_reach_load_limit_g", 3.75, 4.0, [(5, 2), (20261223, 1356)],
        "load",
    ),
    (
        "guidance.predictor_flies_trim_aero", True, False, [(4, 509), (20261223, 1356)],
        "landing",
    ),
]  # fmt: skip


@pytest.mark.parametrize(
    ("key", "tuned", "moved", "cases", "limit"),
    [pytest.param(*t, id=f"{t[0]}={t[2]}") for t in DEFAULT_TUNED_VALUES],
)
def test_tuned_guidance_value_of_the_default_world_protects_its_limit(
    key: str, tuned: object, moved: object, cases: list[tuple[int, int]], limit: str
) -> None:
    section, name = key.split(".")
    defaults = load_campaign(None, [], runs=1, seed=0).run_config.fsw_config()
    default = getattr(getattr(defaults, section), name)
    assert default == tuned, f"{key} is {default}, the hard cases were checked at {tuned}"
    default_cases = {c.key: c for c in hard_cases("default")}
    assert all(default_cases[case].expected == "pass" for case in cases)
    value = str(moved).lower() if isinstance(moved, bool) else moved
    moved_flight = fly("default", cases, (f"flight_software.{key}={value}",))
    if limit == "landing":
        broken = {case: moved_flight[case]["miss_distance_km"] for case in cases}
        assert all(miss > REQUIREMENT_KM for miss in broken.values()), broken
    else:
        broken = {case: moved_flight[case]["peak_load_factor_g"] for case in cases}
        assert all(peak > LOAD_LIMIT_G for peak in broken.values()), broken


@pytest.mark.parametrize(
    ("key", "tuned", "moved", "cases"),
    [pytest.param(*t, id=f"{t[0]}={t[2]}") for t in TUNED_VALUES],
)
def test_tuned_guidance_value_protects_the_load_limit(
    key: str, tuned: float, moved: float, cases: list[tuple[int, int]]
) -> None:
    section, name = key.split(".")
    defaults = load_campaign(WORLDS["earlier"][0], [], runs=1, seed=0).run_config.fsw_config()
    default = getattr(getattr(defaults, section), name)
    assert default == tuned, f"{key} is {default}, the hard cases were checked at {tuned}"
    earlier = {c.key: c for c in hard_cases("earlier")}
    assert all(earlier[case].expected == "pass" for case in cases)
    moved_flight = fly("earlier", cases, (f"flight_software.{key}={moved}",))
    peaks = {case: moved_flight[case]["peak_load_factor_g"] for case in cases}
    assert all(peak > LOAD_LIMIT_G for peak in peaks.values()), peaks
