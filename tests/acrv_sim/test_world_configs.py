"""The default run (config/nominal_entry.yaml + flight_software.yaml) flies the harder world and the
flight software's answers to it; config/earlier_world.yaml and the paper's configurations name
their world explicitly (so no change of a default moves them)."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
import yaml

from acrv_sim.config.run_config import load_run_config

CONFIG = Path(__file__).resolve().parents[2] / "ros2_ws" / "src" / "acrv_sim" / "config"
# MSC Internal Note 69-FM-137, Table I(d): Apollo trim total angle of attack [deg] versus Mach.
APOLLO_TRIM_DEG = {
    0.2: 170.95, 0.4: 167.63, 0.7: 165.01, 0.9: 160.33, 1.1: 155.72, 1.2: 155.37, 1.35: 154.73,
    1.65: 153.92, 2.0: 153.98, 2.4: 154.42, 3.0: 154.87, 4.0: 156.77, 10.0: 157.40, 20.5: 160.70,
}  # fmt: skip


def test_the_default_flies_the_harder_world() -> None:
    config = load_run_config()
    scenario = config.scenario
    assert scenario.vehicle.aero.model == "apollo"
    assert scenario.vehicle.propellant.model == "tanks"
    assert scenario.environment.atmosphere == "nrlmsis"
    assert scenario.environment.wind.model == "profile"
    guidance = config.fsw_config().guidance
    assert guidance.range_out_of_reach_max_bank_rad == pytest.approx(math.pi)
    mach = guidance.angle_of_attack_schedule_mach
    alpha = guidance.angle_of_attack_schedule_rad
    assert mach == tuple(APOLLO_TRIM_DEG)
    np.testing.assert_allclose(np.degrees(alpha), list(APOLLO_TRIM_DEG.values()), atol=1e-4)


@pytest.mark.parametrize(
    "name", ["paper_continuous", "paper_modulated", "paper_gnc", "earlier_world"]
)
def test_paper_configurations_name_the_papers_world(name: str) -> None:
    document = yaml.safe_load((CONFIG / f"{name}.yaml").read_text())
    assert document["vehicle"]["aero"]["model"] == "newtonian"
    assert document["vehicle"]["propellant"]["model"] == "fixed"
    assert document["environment"]["atmosphere"] == "us76"
    assert document["environment"]["wind"]["model"] == "constant"
    config = load_run_config(CONFIG / f"{name}.yaml")
    fsw = config.fsw_config()
    assert fsw.guidance.angle_of_attack_schedule_mach is None
    assert fsw.guidance.range_out_of_reach_max_bank_rad == 0.0
    assert fsw.guidance.range_out_of_reach_load_limit_g == 0.0
    assert not fsw.guidance.trim_aero_schedule_mach
    assert not fsw.guidance.predictor_flies_trim_aero
    # the predictor-corrector's earlier start and range-slope floor (the dataclass defaults)
    assert fsw.guidance.drag_sensing_load_factor == 0.05
    assert fsw.guidance.lq_activation_load_factor == 0.1
    assert fsw.guidance.predictor_min_range_slope_m == 100.0
    assert fsw.navigation.mode == "truth"
    assert not (fsw.itae.modulator_onset_limit or fsw.itae.axis_limits or fsw.itae.alpha_ramp_lead)
    assert fsw.attitude_controller.reference_acceleration_start_s == 0.0
    assert fsw.attitude_controller.reference_acceleration_torque_limit_n_m is None
    assert fsw.attitude_controller.reference_acceleration_time_constant_s == (0.0, 0.0, 0.0)
    assert fsw.reference.trim_offset_time_constant_s == 0.0
    assert fsw.reference.heading_rate_limit_rad_s == 0.0  # the paper's reference frame
    assert fsw.modulator.hysteresis_shift_n_m_s == (400.0, 100.0, 200.0)  # c = 0.5 s x E


# MSC Internal Note 69-FM-137, Table I(d) "Aerodynamics": Mach, trim CL, CD, L/D as printed.
APOLLO_TRIM_AERO = {
    0.2: (0.23170, 0.82584, 0.28057), 0.4: (0.23412, 0.85478, 0.27390),
    0.7: (0.25619, 0.98912, 0.25901), 0.9: (0.31180, 1.07015, 0.29136),
    1.1: (0.48050, 1.17974, 0.40729), 1.2: (0.46690, 1.16513, 0.40074),
    1.35: (0.54953, 1.28744, 0.42684), 1.65: (0.54084, 1.27440, 0.42439),
    2.0: (0.52572, 1.28613, 0.40876), 2.4: (0.49986, 1.25612, 0.39794),
    3.0: (0.47174, 1.23227, 0.38282), 4.0: (0.43414, 1.22682, 0.35387),
    10.0: (0.42155, 1.23698, 0.34079), 20.5: (0.37900, 1.30136, 0.29124),
}  # fmt: skip


def test_the_default_gives_the_glide_the_source_trim_aerodynamics() -> None:
    """The onboard trim L/D and CD of the final phase's glide are Table I(d)'s (the L/D also as
    CL / CD of the same row); the paper's configurations have none."""
    guidance = load_run_config().fsw_config().guidance
    assert guidance.trim_aero_schedule_mach == tuple(APOLLO_TRIM_AERO)
    cl, cd, ld = (np.array(column) for column in zip(*APOLLO_TRIM_AERO.values(), strict=True))
    np.testing.assert_allclose(guidance.trim_lift_to_drag_schedule, ld, rtol=0, atol=1e-12)
    np.testing.assert_allclose(guidance.trim_lift_to_drag_schedule, cl / cd, rtol=0, atol=1.5e-5)
    np.testing.assert_allclose(guidance.trim_drag_coefficient_schedule, cd, rtol=0, atol=1e-12)
    for name in ("paper_continuous", "paper_modulated", "paper_gnc"):
        paper = load_run_config(CONFIG / f"{name}.yaml").fsw_config().guidance
        assert paper.trim_aero_schedule_mach is None


def test_the_glide_climatology_is_the_nrlmsis_mean_at_the_target() -> None:
    """config/glide_climatology.yaml's glide correction is ln(rho / rho_US76) of the NRLMSIS 2.1
    year mean at the target (every 3 h of 2026; F10.7 = F10.7a = 150 sfu, Ap 4), recomputed here
    through pymsis against the plant's US76; the default run, the paper's configurations and the
    earlier world have none (the US76 shape)."""
    import pymsis

    from acrv_sim.models.atmosphere import us76

    guidance = load_run_config(CONFIG / "glide_climatology.yaml").fsw_config().guidance
    altitude = np.asarray(guidance.glide_density_altitude_m)
    np.testing.assert_array_equal(altitude, np.arange(0.0, 40001.0, 2000.0))
    target = yaml.safe_load((CONFIG / "nominal_entry.yaml").read_text())["target"]
    hours = np.arange(0, 365 * 24, 3).astype("timedelta64[h]")
    dates, heights = np.meshgrid(np.datetime64("2026-01-01T00:00") + hours, altitude, indexing="ij")
    n = dates.size
    out = pymsis.calculate(
        dates.ravel(), np.full(n, target["longitude_deg"]), np.full(n, target["latitude_deg"]),
        heights.ravel() / 1e3, f107s=np.full(n, 150.0), f107as=np.full(n, 150.0),
        aps=np.full((n, 7), 4.0), version=2.1,
    )  # fmt: skip
    mean_log_density = np.log(out[:, 0]).reshape(dates.shape).mean(axis=0)
    expected = mean_log_density - np.log(us76(altitude).density_kg_m3)
    np.testing.assert_allclose(guidance.glide_log_density_correction, expected, rtol=0, atol=6e-5)
    assert not load_run_config().fsw_config().guidance.glide_density_altitude_m
    for name in ("paper_continuous", "paper_modulated", "paper_gnc", "earlier_world"):
        other = load_run_config(CONFIG / f"{name}.yaml").fsw_config().guidance
        assert not other.glide_density_altitude_m and not other.glide_log_density_correction
