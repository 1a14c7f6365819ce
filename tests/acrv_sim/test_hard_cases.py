"""The hard dispersed cases of the earlier world (config/earlier_world.yaml: Newtonian aerodynamics,
US76, no wind, truth navigation; tests/data/hard_cases_earlier_world.csv), flown in-process in one
batch, against
the mission limits (docs/design.md, Mission limits) with margins; the tuned guidance values that
keep them within 4 g, each moved to where it no longer protects, must let a hard case exceed it.

Margins: the load factor must stay MARGIN_G below 4 g, a regression band: the hardest passing
case (seed 3, case 468) flies at 3.995 g, so a change that costs any hard case more than
0.004 g of its margin shows here before a 1000-case campaign shows it. Landing: 7.6 km (the
requirement itself; the cases near it, seed 4 case 525 at 6.0 km, keep 1.6 km). Heat flux and
dynamic pressure: their limits (500 kW/m^2, 15 kPa; the hard cases peak below 445 kW/m^2 and
11 kPa). The attitude command |u_i| <= E_i (the paper's modulator condition) is broken in every
case with the default bank manoeuvre limits (issue #28: 1.2-1.7 E at each reversal's torque
switch; itae.modulator_onset_limit is the fix on trial), so it is a strict xfail: it says when
it holds.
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
from acrv_sim.campaigns.montecarlo import fly_named_cases
from acrv_sim.config.run_config import CONFIG_DIR

CASES_FILE = Path(__file__).resolve().parents[1] / "data" / "hard_cases_earlier_world.csv"
WORLD = CONFIG_DIR / "earlier_world.yaml"
MARGIN_G = 0.004
LOAD_LIMIT_G = LIMITS["peak_load_factor_g"]

pytestmark = pytest.mark.slow


@dataclass(frozen=True)
class HardCase:
    seed: int
    index: int
    expected: str
    why: str

    @property
    def name(self) -> str:
        return f"seed{self.seed}-case{self.index}"


def hard_cases() -> list[HardCase]:
    with CASES_FILE.open() as stream:
        lines = [line for line in stream if not line.startswith("#")]
    return [
        HardCase(int(r["seed"]), int(r["index"]), r["expected"], r["why"])
        for r in csv.DictReader(lines)
    ]


CASES = hard_cases()


def fly(
    cases: list[tuple[int, int]], overrides: tuple[str, ...] = ()
) -> dict[tuple[int, int], Any]:
    """The cases flown together with the campaign defaults (and --set style overrides)."""
    campaign = load_campaign(WORLD, list(overrides), runs=1, seed=0, batch_size=len(cases))
    rows = fly_named_cases(campaign, cases)
    return {(int(r["seed"]), int(r["index"])): r for r in rows}


@pytest.fixture(scope="module")
def flown() -> dict[tuple[int, int], Any]:
    return fly([(c.seed, c.index) for c in CASES])


def _params(requirement: str) -> list[Any]:
    out = []
    for case in CASES:
        marks = []
        if case.expected == requirement:
            marks.append(pytest.mark.xfail(strict=True, reason=f"known: {case.why}"))
        out.append(pytest.param(case, id=case.name, marks=marks))
    return out


def test_the_file_names_each_case_once_with_a_known_expectation() -> None:
    keys = [(c.seed, c.index) for c in CASES]
    assert len(keys) == len(set(keys))
    assert {c.expected for c in CASES} <= {"pass", "over_4g", "beyond_7.6km"}
    assert all(c.why for c in CASES)


@pytest.mark.parametrize("case", _params("over_4g"))
def test_peak_load_factor_below_4_g_with_margin(case: HardCase, flown: Any) -> None:
    row = flown[(case.seed, case.index)]
    assert row["end_condition"] == "altitude"
    assert row["peak_load_factor_g"] <= LOAD_LIMIT_G - MARGIN_G, case.why


@pytest.mark.parametrize("case", _params("beyond_7.6km"))
def test_lands_within_the_requirement(case: HardCase, flown: Any) -> None:
    assert flown[(case.seed, case.index)]["miss_distance_km"] <= REQUIREMENT_KM, case.why


@pytest.mark.parametrize("case", [pytest.param(c, id=c.name) for c in CASES])
def test_heat_flux_and_dynamic_pressure_within_limits(case: HardCase, flown: Any) -> None:
    row = flown[(case.seed, case.index)]
    assert row["peak_heat_flux_kw_m2"] <= LIMITS["peak_heat_flux_kw_m2"]
    assert row["peak_dynamic_pressure_kpa"] <= LIMITS["peak_dynamic_pressure_kpa"]


@pytest.mark.xfail(strict=True, reason="issue #28: |u| > E at each reversal's torque switch")
def test_attitude_command_within_the_thruster_amplitude(flown: Any) -> None:
    E = ModulatorConfig().torque_amplitude_n_m
    over = {
        (key, axis): row[f"max_torque_command_{axis}_n_m"] / amplitude
        for key, row in flown.items()
        for axis, amplitude in zip("xyz", E, strict=True)
        if row[f"max_torque_command_{axis}_n_m"] > amplitude
    }
    assert not over, over


#: Tuned guidance values that keep the hard cases within 4 g: (setting, tuned value, a value
#: where it no longer protects, the hard cases that must then exceed 4 g). The tuned value's
#: side is test_peak_load_factor_below_4_g_with_margin on the same cases.
#: Moved, measured on commit 32f7065: the layer barrier at 4.3 g: 4.02 / 4.05 g; the 3.6 g
#: load barrier's omega 0.14 rad/s: case 894 4.72 g; its n_max at 4.0 g: 4.12 / 4.17 g.
TUNED_VALUES = [
    ("guidance.layer_barrier_load_limit_g", 3.85, 4.3, [(2, 297), (1, 894)]),
    ("guidance.predictor_barrier_omega_rad_s", 0.07, 0.14, [(1, 894)]),
    ("guidance.predictor_load_limit_g", 3.6, 4.0, [(2, 297), (3, 468)]),
]


@pytest.mark.parametrize(
    ("key", "tuned", "moved", "cases"),
    [pytest.param(*t, id=f"{t[0]}={t[2]}") for t in TUNED_VALUES],
)
def test_tuned_guidance_value_protects_the_load_limit(
    key: str, tuned: float, moved: float, cases: list[tuple[int, int]]
) -> None:
    section, name = key.split(".")
    defaults = load_campaign(WORLD, [], runs=1, seed=0).run_config.fsw_config()
    default = getattr(getattr(defaults, section), name)
    assert default == tuned, f"{key} is {default}, the hard cases were checked at {tuned}"
    assert all(
        next(c for c in CASES if (c.seed, c.index) == case).expected == "pass" for case in cases
    )
    flown = fly(cases, (f"flight_software.{key}={moved}",))
    peaks = {case: flown[case]["peak_load_factor_g"] for case in cases}
    assert all(peak > LOAD_LIMIT_G for peak in peaks.values()), peaks
