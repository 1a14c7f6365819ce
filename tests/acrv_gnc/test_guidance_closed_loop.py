"""Closed loop: guidance core + ITAE filter (50 Hz) + 3-DOF point mass, all dispersions in ONE batch.

Both vertical-plane laws fly the same cases against the mission requirements (docs/design.md, Mission limits: miss
7.6 km, 4 g, 500 kW/m^2, 15 kPa), except the load factor of the paper's Ref. 3 LQ law: it exceeds
4 g on the shallow entry (4.16 g), which is why the predictor-corrector is the default, and is
held to a regression band instead. Regression bands name their worst case and margin.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from acrv_gnc.guidance import GuidanceConfig, GuidanceCore, ReferenceTrajectory
from acrv_gnc.itae_filter import ItaeFilter
from acrv_sim.models.point_mass import GUIDANCE_DISPERSION_CASES, GuidedFlight, fly_guidance_cases

# mission requirements
MISS_REQUIREMENT_M = 7.6e3
HEAT_FLUX_LIMIT_W_M2 = 500e3
DYNAMIC_PRESSURE_LIMIT_PA = 15e3
MISSION_LOAD_LIMIT_G = 4.0
# regression bands (worst case today, margin)
NOMINAL_MISS_M = 1.0e3  # goal; achieved 0.65 km (3.5 g design-limit reference)
LQ_LOAD_BAND_G = 4.25  # LQ: worst case 4.16 g (shallow entry, gamma +0.15 deg), margin 0.09 g
#: miss at 7 km with the final phase: predictor-corrector worst 0.48 km (margin 0.52 km), LQ worst
#: 1.82 km (density -20 %, margin 0.18 km)
FINAL_PHASE_MISS_BAND_M = {"predictor_corrector": 1.0e3, "lq": 2.0e3}
# The paper's Ref. 3 trajectory control, as config/paper_gnc.yaml selects it.
LQ_CONFIG = GuidanceConfig(
    vertical_guidance="lq",
    reversal_max_load_factor=3.5,
    reversal_shortest_roll=False,
    max_bank_rad=math.radians(120.0),
    final_phase_gain=2.0,
)
CONFIGS = {"predictor_corrector": GuidanceConfig(), "lq": LQ_CONFIG}


def _wrap(angle: np.ndarray) -> np.ndarray:
    return np.pi - np.mod(np.pi - angle, 2.0 * np.pi)


@pytest.fixture(scope="module", params=list(CONFIGS))
def flight(
    request: pytest.FixtureRequest,
) -> tuple[GuidedFlight, ReferenceTrajectory, GuidanceConfig]:
    ref = ReferenceTrajectory.load()
    s = ref.settings
    entry = {
        k: float(s[f"entry_{k}"])
        for k in (
            "latitude_deg",
            "longitude_deg",
            "altitude_m",
            "speed_m_s",
            "flight_path_angle_deg",
            "heading_deg",
        )
    }
    config = CONFIGS[request.param]
    result = fly_guidance_cases(entry, lambda n: GuidanceCore(config, ref, n), ItaeFilter)
    return result, ref, config


def test_all_cases_reach_7_km_inside_requirements(
    flight: tuple[GuidedFlight, ReferenceTrajectory, GuidanceConfig],
) -> None:
    result, _, cfg = flight
    tr = result.trajectory
    assert np.all(np.isfinite(tr.terminal_time_s))
    assert np.all(result.terminal_range_to_go_m < MISS_REQUIREMENT_M)
    assert np.all(tr.peak_heat_flux_w_m2 < HEAT_FLUX_LIMIT_W_M2)
    assert np.all(tr.peak_dynamic_pressure_pa < DYNAMIC_PRESSURE_LIMIT_PA)
    if cfg.vertical_guidance == "lq":
        assert np.all(tr.peak_load_factor < LQ_LOAD_BAND_G)  # a regression band, see above
    else:
        assert np.all(tr.peak_load_factor < MISSION_LOAD_LIMIT_G)


def test_nominal(flight: tuple[GuidedFlight, ReferenceTrajectory, GuidanceConfig]) -> None:
    result, _, _cfg = flight
    tr = result.trajectory
    assert result.terminal_range_to_go_m[0] < NOMINAL_MISS_M
    assert tr.peak_load_factor[0] < 3.6  # 3.53 g: the 3.5 g design limit plus tracking
    assert tr.peak_heat_flux_w_m2[0] < 500e3
    assert tr.peak_dynamic_pressure_pa[0] < 15e3


def test_reversals_happen_and_stop_before_final_phase(
    flight: tuple[GuidedFlight, ReferenceTrajectory, GuidanceConfig],
) -> None:
    result, _, cfg = flight
    tr = result.trajectory
    assert np.all(result.reversal_count >= 1)
    for i in range(len(GUIDANCE_DISPERSION_CASES)):
        times = np.asarray(result.reversal_times_s[i])
        assert times.size == result.reversal_count[i]
        assert np.all(np.diff(times) >= cfg.reversal_min_interval_s)
        # speed at each reversal above the final-phase speed, and none in the last 60 s
        k = np.searchsorted(tr.time_s, times)
        assert np.all(tr.speed_relative_m_s[k, i] >= cfg.reversal_min_speed_m_s)
        assert np.all(tr.speed_relative_m_s[k, i] >= cfg.final_phase_speed_m_s)
        assert times.max() < tr.terminal_time_s[i] - 60.0


def test_reversal_takes_about_12_s_through_the_filter(
    flight: tuple[GuidedFlight, ReferenceTrajectory, GuidanceConfig],
) -> None:
    result, _, _cfg = flight
    tr = result.trajectory
    t_rev = result.reversal_times_s[0][0]
    k0 = np.searchsorted(tr.time_s, t_rev)
    bank = tr.bank_angle_rad[:, 0]
    start, end = (
        bank[k0],
        result.bank_angle_raw_rad[np.searchsorted(result.guidance_time_s, t_rev), 0],
    )
    frac = (bank[k0:] - start) / (end - start)
    t10 = tr.time_s[k0 + np.argmax(frac >= 0.1)]
    t90 = tr.time_s[k0 + np.argmax(frac >= 0.9)]
    assert 8.0 < t90 - t10 < 16.0


def test_batch_equals_single_closed_loop(
    flight: tuple[GuidedFlight, ReferenceTrajectory, GuidanceConfig],
) -> None:
    result, ref, cfg = flight
    s = ref.settings
    entry = {
        k: float(s[f"entry_{k}"])
        for k in (
            "latitude_deg",
            "longitude_deg",
            "altitude_m",
            "speed_m_s",
            "flight_path_angle_deg",
            "heading_deg",
        )
    }
    single = fly_guidance_cases(
        entry,
        lambda n: GuidanceCore(cfg, ref, n),
        ItaeFilter,
        cases=GUIDANCE_DISPERSION_CASES[:1],
    )
    assert single.terminal_range_to_go_m[0] == pytest.approx(
        result.terminal_range_to_go_m[0], abs=1.0
    )
    assert single.reversal_times_s[0] == result.reversal_times_s[0]


def test_final_phase_steers_to_the_target(
    flight: tuple[GuidedFlight, ReferenceTrajectory, GuidanceConfig],
) -> None:
    result, _, cfg = flight
    final = [
        np.asarray(g.speed_relative_m_s) < cfg.final_phase_speed_m_s
        for g in result.guidance_outputs
    ]
    raw = result.bank_angle_raw_rad
    in_final = np.stack(final)
    # the bank the final phase gives the lift (the raw command plus the lift-roll offset it
    # compensates) never wraps through +-180 deg and stays within its limit (the raw command is
    # an unwrapped angle: compared modulo a turn)
    lift_bank = raw + np.stack([g.lift_roll_offset_rad for g in result.guidance_outputs])
    assert np.all(np.abs(_wrap(lift_bank[in_final])) <= cfg.final_phase_max_bank_rad + 1e-9)
    # rate-limited: no step of the raw command larger than the rate limit allows
    step = np.abs(np.diff(raw, axis=0))[in_final[1:] & in_final[:-1]]
    assert np.all(step <= cfg.final_phase_max_bank_rate_rad_s / cfg.guidance_rate_hz + 1e-9)
    # every case within its regression band at 7 km altitude (the requirement, 7.6 km, is
    # asserted in test_all_cases_reach_7_km_inside_requirements)
    assert np.all(result.terminal_range_to_go_m < FINAL_PHASE_MISS_BAND_M[cfg.vertical_guidance])
