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
        "issue #28: dispersed cases still exceed E (14 of the 30 hard cases, up to 1.53 E on "
        "roll in 4548 at Mach 1.9, the final phase's first bank change; the others 1.01-1.44 E "
        "for a second or less, most near Mach 2): not yet shaped for every dispersed flight",
    ),
    "earlier": (
        CONFIG_DIR / "earlier_world.yaml",
        DATA / "hard_cases_earlier_world.csv",
        "issue #28: 1.2-1.7 E at each reversal's torque switch (no onset limit in that world)",
    ),
}
MARGIN_G = 0.004
#: The qualification's worst-miss goal (issue #28, docs/qualification.md): every case within 5 km.
WORST_MISS_GOAL_KM = 5.0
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


@pytest.mark.parametrize(
    "case", [p for p in _params("beyond_7.6km") if p.values[0].world == "default"]
)
def test_the_default_world_lands_within_the_worst_miss_goal(case: HardCase) -> None:
    assert flown(case.world)[case.key]["miss_distance_km"] <= WORST_MISS_GOAL_KM, case.why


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
#: longer protects: ({setting: (tuned value, moved value)}, hard cases of the default world, the
#: limit every one of them must then break: "landing" = beyond 7.6 km, "worst" = beyond the
#: qualification's 5 km worst-miss goal, "load" = over 4 g, "torque" = a command beyond E on
#: some axis). The tuned side is the landing, worst-miss and load tests above on the same cases
#: (for "torque", asserted here: each case within E with the defaults). Moved, measured on the default world of
#: 2026-12-24 (docs/guidance.md, shallow entries): the range-out-of-reach load limit back at the
#: 3.6 g barrier (0): 8652 4.016 g; at the 4 g mission limit itself: seed 11 case 194 4.040 g,
#: seed 5 case 2 4.145 g; at the 3.75 g it had until the second qualification: that
#: qualification's 4569, 4803, 4309, 7027 at 4.026, 4.033, 4.071, 4.066 g (3.96, 3.93, 3.95,
#: 3.99 g at 3.65); the predictor-corrector started at the earlier 0.05 g of sensed drag
#: and 0.1 g: seed 4 case 509 13.5 km, 3657 16.6 km (1356 2.1 km since the mode's 3.65 g);
#: the corrector's range-slope floor back at 100 m: 2850 1.18 E, 1356 1.13 E (0.96, 0.95 E with
#: the defaults); the reference frame's heading follower off (the paper's frame): seed 5 case 64
#: 5.93 E on roll (0.98 E with it); the pitch and yaw low-pass of the reference acceleration off:
#: 2550 1.43 E, 1356 1.19 E, seed 11 case 71 1.09 E (0.94, 0.95, 0.96 E with it).
#: (The prediction's trim
#: aerodynamics, predictor_flies_trim_aero, protects no limit of these cases since the early
#: start: off, 3657 lands at 4.58 km and 1356 at 2.71 km; it is the onboard model of the vehicle
#: flown, tests/acrv_gnc/test_predictor_corrector.py.)
DEFAULT_TUNED_VALUES: list[tuple[dict[str, tuple[object, object]], list[tuple[int, int]], str]] = [
    ({"guidance.range_out_of_reach_load_limit_g": (3.65, 0.0)}, [(20261223, 8652)], "load"),
    ({"guidance.range_out_of_reach_load_limit_g": (3.65, 4.0)}, [(11, 194), (5, 2)], "load"),
    (
        {"guidance.range_out_of_reach_load_limit_g": (3.65, 3.75)},
        [(20261224, 4569), (20261224, 4803), (20261224, 4309), (20261224, 7027)], "load",
    ),
    (
        {
            "guidance.drag_sensing_load_factor": (0.01, 0.05),
            "guidance.lq_activation_load_factor": (0.01, 0.1),
        },
        [(4, 509), (20261223, 3657)], "worst",
    ),
    (
        {"guidance.predictor_min_range_slope_m": (2000.0, 100.0)},
        [(20261223, 2850), (20261223, 1356)], "torque",
    ),
    (
        {
            "reference.heading_rate_limit_rad_s": (0.1, 0.0),
            "reference.heading_acceleration_limit_rad_s2": (0.02, 0.0),
        },
        [(5, 64)], "torque",
    ),
    (
        {"attitude_controller.reference_acceleration_time_constant_s": ((0.0, 0.1, 0.1), "[0,0,0]")},
        [(20261223, 2550), (20261223, 1356), (11, 71)], "torque",
    ),
]  # fmt: skip


@pytest.mark.parametrize(
    ("settings", "cases", "limit"),
    [
        pytest.param(*t, id=",".join(f"{k}={m}" for k, (_, m) in t[0].items()))
        for t in DEFAULT_TUNED_VALUES
    ],
)
def test_tuned_guidance_value_of_the_default_world_protects_its_limit(
    settings: dict[str, tuple[object, object]], cases: list[tuple[int, int]], limit: str
) -> None:
    defaults = load_campaign(None, [], runs=1, seed=0).run_config.fsw_config()
    default_cases = {c.key: c for c in hard_cases("default")}
    assert all(default_cases[case].expected == "pass" for case in cases)
    overrides = []
    for key, (tuned, moved) in settings.items():
        section, name = key.split(".")
        default = getattr(getattr(defaults, section), name)
        assert default == tuned, f"{key} is {default}, the hard cases were checked at {tuned}"
        value = str(moved).lower() if isinstance(moved, bool) else moved
        overrides.append(f"flight_software.{key}={value}")
    moved_flight = fly("default", cases, tuple(overrides))
    if limit == "load":
        broken = {case: moved_flight[case]["peak_load_factor_g"] for case in cases}
        assert all(peak > LOAD_LIMIT_G for peak in broken.values()), broken
    elif limit == "torque":
        E = ModulatorConfig().torque_amplitude_n_m

        def beyond_e(row: dict[str, Any]) -> float:
            return max(
                row[f"max_torque_command_{axis}_n_m"] / amplitude
                for axis, amplitude in zip("xyz", E, strict=True)
            )

        tuned_side = {case: beyond_e(flown("default")[case]) for case in cases}
        assert all(ratio <= 1.0 for ratio in tuned_side.values()), tuned_side
        broken = {case: beyond_e(moved_flight[case]) for case in cases}
        assert all(ratio > 1.0 for ratio in broken.values()), broken
    else:
        bound = REQUIREMENT_KM if limit == "landing" else WORST_MISS_GOAL_KM
        broken = {case: moved_flight[case]["miss_distance_km"] for case in cases}
        assert all(miss > bound for miss in broken.values()), broken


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
