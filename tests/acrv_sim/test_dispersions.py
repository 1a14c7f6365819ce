"""Dispersions: reproducible per-case draws, statistics, application; streaming = full record."""

from __future__ import annotations

import json
import math
from typing import Any

import numpy as np
import pytest
import yaml

from acrv_gnc import thrusters
from acrv_gnc.constants import RCS_ISP_S, STANDARD_GRAVITY_M_S2
from acrv_sim.analysis.summary import summarise
from acrv_sim.campaigns.dispersions import (
    APPENDED_NAMES,
    DEFAULT_CAMPAIGN_PATH,
    DISPERSION_NAMES,
    MISALIGNMENT_NAMES,
    SCALAR_NAMES,
    THRUST_SCALE_NAMES,
    BatchDispersion,
    CaseDraw,
    DispersionError,
    _trim_coefficients,
    case_scenario,
    dispersion_config,
    draw_case,
    draw_cases,
    lift_scale,
    load_case_file,
    write_case_file,
)
from acrv_sim.config.run_config import CONFIG_DIR, load_run_config
from acrv_sim.engines.inprocess import InProcessFlight
from acrv_sim.models import kernel
from acrv_sim.models.sensors import case_draws

#: summary fields that depend on the wall clock or the engine label, not on the flight
CLOCK_KEYS = ("wall_time_s", "real_time_factor", "engine")


def default_config() -> Any:
    return dispersion_config(yaml.safe_load(DEFAULT_CAMPAIGN_PATH.read_text())["dispersions"])


def assert_summaries_equal(a: dict[str, Any], b: dict[str, Any], rel: float) -> None:
    for key, value in a.items():
        if key in CLOCK_KEYS:
            continue
        other = b[key]
        if isinstance(value, float):
            if math.isnan(value):
                assert math.isnan(other), key
            else:
                assert other == pytest.approx(value, rel=rel, abs=1e-300), key
        else:
            assert other == value, key


def test_draw_depends_only_on_seed_and_index() -> None:
    config = default_config()
    a = draw_case(config, 7, 3)
    assert draw_case(config, 7, 3) == a
    assert draw_cases(config, 7, [5, 4, 3])[2] == a  # same draw in any batch, any order
    assert draw_case(config, 8, 3).values != a.values
    assert draw_case(config, 7, 4).values != a.values
    assert a.values["entry_flight_path_angle_deg"] != 0.0


def test_one_sigma_does_not_change_other_draws() -> None:
    doc = yaml.safe_load(DEFAULT_CAMPAIGN_PATH.read_text())["dispersions"]
    base = draw_case(dispersion_config(doc), 1, 0)
    doc["entry"]["speed_m_s"] = 0.0
    changed = draw_case(dispersion_config(doc), 1, 0)
    assert changed.values["entry_speed_m_s"] == 0.0
    for name in SCALAR_NAMES:
        if name != "entry_speed_m_s":
            assert changed.values[name] == base.values[name]
    assert changed.density_factors == base.density_factors


def test_draw_statistics_match_the_sigmas() -> None:
    config = default_config()
    draws = draw_cases(config, 11, range(3000))
    for name in ("entry_flight_path_angle_deg", "aerodynamics_trim_alpha_deg", "cg_y"):
        key = name if name in SCALAR_NAMES else "mass_properties_cg_y_m"
        values = np.array([d.values[key] for d in draws])
        assert np.std(values) == pytest.approx(config.sigma(key), rel=0.06)
        assert abs(np.mean(values)) < 4 * config.sigma(key) / math.sqrt(values.size)
    factors = np.array([d.density_factors for d in draws])  # grid 0, 1, ... 150 km
    for altitude_km, sigma in ((30, 0.035), (50, 0.085), (70, 0.12), (95, 0.10)):
        assert np.std(factors[:, altitude_km]) == pytest.approx(sigma, rel=0.07)
        assert np.mean(factors[:, altitude_km]) == pytest.approx(1.0, abs=4 * sigma / 50)
    # correlation in altitude: bias share 0.5 + Gauss-Markov exp(-dh / 10 km)
    x = (factors - 1.0) / config.density.sigma(config.density.grid_km)
    for dh_km in (1, 10, 40):
        rho = np.corrcoef(x[:, 60], x[:, 60 + dh_km])[0, 1]
        expected = 0.5 + 0.5 * math.exp(-dh_km / 10.0)
        assert rho == pytest.approx(expected, abs=0.04)


def test_configuration_errors_name_the_key() -> None:
    with pytest.raises(DispersionError, match=r"dispersions\.entry\.speed_m_s = -1"):
        dispersion_config({"entry": {"speed_m_s": -1}})
    with pytest.raises(DispersionError, match=r"dispersions\.entry\.sped: unknown key"):
        dispersion_config({"entry": {"sped": 1.0}})
    with pytest.raises(DispersionError, match=r"dispersions\.weather: unknown group"):
        dispersion_config({"weather": {"x": 1.0}})
    with pytest.raises(DispersionError, match="equal length"):
        dispersion_config({"atmosphere": {"sigma_fractions": [0.1]}})
    with pytest.raises(DispersionError, match=r"bias_variance_fraction = 2"):
        dispersion_config({"atmosphere": {"bias_variance_fraction": 2.0}})


def test_disabled_dispersions_fly_the_nominal_vehicle() -> None:
    config = dispersion_config({"enabled": False, "entry": {"speed_m_s": 5.0}})
    draw = draw_case(config, 1, 0)
    assert all(v == 0.0 for v in draw.values.values())
    scenario = load_run_config().scenario
    dispersed = case_scenario(scenario, draw)
    assert dispersed.initial == scenario.initial
    assert dispersed.vehicle.aero.cg_from_vertex_m == pytest.approx(
        scenario.vehicle.aero.cg_from_vertex_m, abs=1e-15
    )


EARLIER_WORLD = CONFIG_DIR / "earlier_world.yaml"


def test_newtonian_aero_dispersions_leave_the_apollo_database_alone() -> None:
    # The aerodynamics group (trim via z_cg, force scale, L/D scale) is the Newtonian model's
    # uncertainty; the apollo database carries its own groups (aero_database), so a case of the
    # harder world applies none of the three, and one of the earlier world applies all three.
    v = dict.fromkeys(SCALAR_NAMES, 0.0)
    v.update(
        aerodynamics_trim_alpha_deg=2.0,
        aerodynamics_force_scale_fraction=0.05,
        aerodynamics_lift_to_drag_scale_fraction=0.1,
    )
    base = draw_case(default_config(), 2, 5)
    draw = CaseDraw(**{**base.__dict__, "values": v})
    apollo = load_run_config().scenario  # the default: the apollo database
    assert apollo.vehicle.aero.model == "apollo"
    out = case_scenario(apollo, draw)
    assert out.vehicle.aero.cg_from_vertex_m == pytest.approx(apollo.vehicle.aero.cg_from_vertex_m)
    assert out.vehicle.aero.force_scale == apollo.vehicle.aero.force_scale
    assert lift_scale(draw, apollo) == 1.0
    newtonian = load_run_config(EARLIER_WORLD).scenario
    assert newtonian.vehicle.aero.model == "newtonian"
    out = case_scenario(newtonian, draw)
    assert out.vehicle.aero.cg_from_vertex_m[2] != pytest.approx(
        newtonian.vehicle.aero.cg_from_vertex_m[2]
    )
    assert out.vehicle.aero.force_scale == pytest.approx(1.05 * newtonian.vehicle.aero.force_scale)
    assert lift_scale(draw, newtonian) == pytest.approx(1.1)


def test_case_scenario_applies_trim_inertia_and_entry_offsets() -> None:
    scenario = load_run_config(EARLIER_WORLD).scenario
    draw = draw_case(default_config(), 2, 5)
    v = dict.fromkeys(SCALAR_NAMES, 0.0)
    v.update(
        aerodynamics_trim_alpha_deg=2.0,
        mass_properties_cg_x_m=0.02,
        mass_properties_inertia_yy_fraction=0.02,
        entry_downrange_m=3000.0,
        entry_crossrange_m=-1000.0,
        entry_speed_m_s=9.0,
    )
    draw = CaseDraw(**{**draw.__dict__, "values": v})
    out = case_scenario(scenario, draw)
    x, _, z = out.vehicle.aero.cg_from_vertex_m
    # the moment about the new centre of mass vanishes at 162 deg (up to the nominal residual)
    length = scenario.vehicle.reference_length_m

    def moment(alpha_deg: float, x_cg: float, z_cg: float) -> float:
        fx, fz, my = _trim_coefficients(math.radians(alpha_deg))
        return my * length - (z_cg * fx - x_cg * fz)

    x0, _, z0 = scenario.vehicle.aero.cg_from_vertex_m
    assert x == pytest.approx(x0 + 0.02)
    # the scenario's (tiny) offset from exact trim is kept: residual / cx is unchanged
    residual = moment(162.0, x, z) / _trim_coefficients(math.radians(162.0))[0]
    nominal = moment(160.0, x0, z0) / _trim_coefficients(math.radians(160.0))[0]
    assert residual == pytest.approx(nominal, abs=1e-12)
    assert abs(nominal) < 1e-5
    j = np.asarray(out.vehicle.delta_inertia_kg_m2)
    assert j[1, 1] == pytest.approx(0.02 * scenario.vehicle.inertia_kg_m2[1][1])
    assert j[0, 0] == 0.0 and j[2, 2] == 0.0
    init, init0 = out.initial, scenario.initial
    dn = math.radians(init.latitude_deg - init0.latitude_deg) * 6.498e6
    de = (
        math.radians(init.longitude_deg - init0.longitude_deg)
        * 6.498e6
        * math.cos(math.radians(init0.latitude_deg))
    )
    psi = math.radians(init0.heading_deg)
    assert dn * math.cos(psi) + de * math.sin(psi) == pytest.approx(3000.0, rel=1e-3)
    assert -dn * math.sin(psi) + de * math.cos(psi) == pytest.approx(-1000.0, rel=1e-3)
    assert init.speed_m_s == init0.speed_m_s + 9.0


def test_case_file_round_trip(tmp_path: Any) -> None:
    draw = draw_case(default_config(), 4, 2)
    path = write_case_file(tmp_path / "case.json", draw)
    assert load_case_file(path).draws[0] == draw
    with pytest.raises(DispersionError, match="cannot read"):
        load_case_file(tmp_path / "missing.json")


def test_plant_rows_and_navigation_biases() -> None:
    config = load_run_config()
    draws = draw_cases(default_config(), 3, range(3))
    batch = BatchDispersion(draws)
    flight = InProcessFlight(config, 3, plant_setup=batch.plant_setup)
    state = flight.plant.state
    assert not np.allclose(state[0, 0:6], state[1, 0:6])
    assert flight.plant.atmosphere_outputs()["density_kg_m3"].std() > 0.0
    single = BatchDispersion([draws[1]])
    one = InProcessFlight(config, 1, plant_setup=single.plant_setup).plant
    np.testing.assert_array_equal(one.state[0], state[1])
    np.testing.assert_array_equal(one.params[0], flight.plant.params[1])
    truth = {
        "position_eci": state[:, 0:3],
        "velocity_eci": state[:, 3:6],
        "orientation": state[:, 6:10],
        "angular_velocity": state[:, 10:13],
    }
    biased = batch.navigation_input(truth)
    dr = biased["position_eci"] - truth["position_eci"]
    assert dr[2, 0] == pytest.approx(draws[2].values["navigation_position_bias_x_m"], abs=1e-6)
    angle = 2 * np.arccos(np.abs(np.sum(biased["orientation"] * truth["orientation"], axis=1)))
    expected = np.radians(
        [
            math.sqrt(sum(d.values[f"navigation_attitude_bias_{a}_deg"] ** 2 for a in "xyz"))
            for d in draws
        ]
    )
    np.testing.assert_allclose(angle, expected, rtol=1e-6)
    row = single.navigation_input({k: v[1] for k, v in truth.items()})
    np.testing.assert_array_equal(row["position_eci"], biased["position_eci"][1])


def test_streaming_summary_equals_flight_summary_of_the_full_record() -> None:
    """Landing interpolation at 100 km, peaks, heat load, attitude error after 60 s."""
    config = load_run_config(None, ["termination.altitude_m=100000", "termination.max_time_s=150"])
    draws = draw_cases(default_config(), 5, range(3))
    batch = BatchDispersion(draws)

    def flight() -> InProcessFlight:
        return InProcessFlight(
            config, 3, plant_setup=batch.plant_setup, navigation_input=batch.navigation_input
        )

    full = flight().fly()
    streamed = flight().fly_streaming()
    np.testing.assert_array_equal(full.final_step, streamed.final_step)
    for i in range(3):
        reference = summarise(full.records[i], config, wall_time_s=1.0, engine="inprocess")
        assert reference["end_condition"] == "altitude"
        assert not math.isnan(reference["max_attitude_error_deg"])
        assert_summaries_equal(reference, streamed.summaries[i], rel=1e-15)
    # the same with a vehicle that never crosses (time limit) and no attitude-error window
    config = load_run_config(None, ["termination.max_time_s=20"])
    full = InProcessFlight(config, 1).fly()
    streamed = InProcessFlight(config, 1).fly_streaming()
    reference = summarise(full.records[0], config, wall_time_s=1.0, engine="inprocess")
    assert reference["end_condition"] == "time_limit"
    assert_summaries_equal(reference, streamed.summaries[0], rel=1e-15)


def test_a_dispersed_vehicle_flies_the_sensors_of_its_own_case() -> None:
    """Vehicle i of a BatchDispersion flies the sensor errors and noise streams of its draw's
    (campaign seed, case index) (the reproducibility requirement), alone or in any batch, with
    cases of other seeds beside it, whatever the run configuration's own seed, without the
    caller naming the cases again: the reference is case_draws of that one case."""
    config = load_run_config(None, ["flight_software.navigation.mode=ins_gnss"])
    assert config.seed == 0
    draws = draw_cases(default_config(), 9, range(3))
    other = draw_cases(default_config(), 11, [2])
    # case (9, 2) as row 2 of a batch of 3, row 0 of the batch (2, 1), alone, and beside (11, 2)
    for cases, row in ((draws, 2), (draws[:0:-1], 0), ([draws[2]], 0), ([*other, draws[2]], 1)):
        reference = case_draws(config.scenario.sensors, 9, np.array([2]))
        flight = InProcessFlight(config, len(cases), plant_setup=BatchDispersion(cases).plant_setup)
        label = f"row {row} of cases {[d.index for d in cases]}"
        assert flight.sensors is not None
        got = flight.sensors.draws
        for name in ("gyro_bias", "accel_bias", "gyro_matrix", "accel_matrix", "initial_error"):
            assert np.array_equal(getattr(got, name)[row], getattr(reference, name)[0]), label
        for rngs, ref in ((got.imu_rngs, reference.imu_rngs), (got.gnss_rngs, reference.gnss_rngs)):
            assert np.array_equal(rngs[row].standard_normal(8), ref[0].standard_normal(8)), label


def test_a_batch_flies_like_single_runs() -> None:
    """N dispersed vehicles in one batch = N one-vehicle runs (relative 1e-9), 150 s of flight."""
    config = load_run_config(None, ["termination.max_time_s=150"])
    draws = draw_cases(default_config(), 9, range(3))
    batch = BatchDispersion(draws)
    together = InProcessFlight(
        config, 3, plant_setup=batch.plant_setup, navigation_input=batch.navigation_input
    ).fly_streaming()
    for i, draw in enumerate(draws):
        one = BatchDispersion([draw])
        alone = InProcessFlight(
            config, 1, plant_setup=one.plant_setup, navigation_input=one.navigation_input
        ).fly_streaming()
        assert_summaries_equal(alone.summaries[0], together.summaries[i], rel=1e-9)
    assert len({s["miss_distance_km"] for s in together.summaries}) == 3


# --- L/D scale and thruster dispersions --------------------------------------------------------


def test_existing_draws_keep_their_values_for_a_seed() -> None:
    """Golden values of the draws made before the L/D and thruster dispersions were appended
    (computed with the previous dispersions.py, seed 1): they must not move."""
    config = default_config()
    golden = {
        0: (0.017279209603239302, -0.0027111624789659685, -1.8890132459676727,
            0.801221020638956, 0.8443483799342053),
        151: (0.09149749726488349, 0.0013817209336016538, 2.6335057769159333,
              1.19391051294756, 1.15715038423955),
    }  # fmt: skip
    for index, expected in golden.items():
        draw = draw_case(config, 1, index)
        got = (
            draw.values["entry_flight_path_angle_deg"],
            draw.values["navigation_rate_bias_z_deg_s"],
            draw.density_bias_sigmas,
            draw.density_factors[70],
            draw.density_factors[-1],
        )
        assert got == expected
    # turning the new dispersions off changes no other draw (they come last)
    doc = yaml.safe_load(DEFAULT_CAMPAIGN_PATH.read_text())["dispersions"]
    doc["rcs"] = {"thrust_scale_fraction": 0.0, "misalignment_deg": 0.0}
    doc["aerodynamics"]["lift_to_drag_scale_fraction"] = 0.0
    off, on = draw_case(dispersion_config(doc), 1, 151), draw_case(config, 1, 151)
    assert all(off.values[name] == 0.0 for name in APPENDED_NAMES)
    assert all(off.values[name] == on.values[name] for name in SCALAR_NAMES)
    assert off.density_factors == on.density_factors


def test_new_draws_have_the_configured_sigmas() -> None:
    """3000 cases. Tolerances: the std of n Gaussian samples has relative standard error
    1/sqrt(2n) (1.3 % for n = 3000, 0.4 % for the 36000 pooled thrust scales, 0.3 % for the
    72000 misalignment angles); the bounds are about 4.5 of those. Independence: correlation
    between thrusters below 0.08 (standard error 1/sqrt(3000) = 0.018)."""
    config = default_config()
    assert config.sigma("aerodynamics_lift_to_drag_scale_fraction") == 0.0333
    assert config.sigma("rcs_thrust_scale_fraction") == 0.0167
    assert config.sigma("rcs_misalignment_deg") == 0.333
    draws = draw_cases(config, 11, range(3000))
    lift = np.array([d.values["aerodynamics_lift_to_drag_scale_fraction"] for d in draws])
    thrust = np.array([[d.values[n] for n in THRUST_SCALE_NAMES] for d in draws])
    tilt = np.array([[d.values[n] for n in MISALIGNMENT_NAMES] for d in draws])
    assert thrust.shape == (3000, 12) and tilt.shape == (3000, 24)
    for values, sigma, rel in ((lift, 0.0333, 0.06), (thrust, 0.0167, 0.02), (tilt, 0.333, 0.015)):
        assert np.std(values) == pytest.approx(sigma, rel=rel)
        assert abs(np.mean(values)) < 4.5 * sigma / math.sqrt(values.size)
    for block in (thrust, tilt):
        corr = np.corrcoef(block.T)
        assert np.max(np.abs(corr - np.eye(corr.shape[0]))) < 0.08
    # no correlation with the earlier draws either (e.g. the trim alpha)
    trim = np.array([d.values["aerodynamics_trim_alpha_deg"] for d in draws])
    assert abs(np.corrcoef(trim, lift)[0, 1]) < 0.08


def test_new_draws_reach_the_table_the_case_file_and_the_plant(tmp_path: Any) -> None:
    config = load_run_config(EARLIER_WORLD)  # the L/D scale is the Newtonian model's
    draws = draw_cases(default_config(), 3, range(2))
    for draw in draws:
        row = draw.table_row()
        assert list(row) == list(DISPERSION_NAMES)
        assert row["rcs_thruster_00_misalignment_x_deg"] == draw.values[MISALIGNMENT_NAMES[0]]
        path = write_case_file(tmp_path / f"case{draw.index}.json", draw)
        assert load_case_file(path).draws[0] == draw
    # a case file of the previous format (no appended values) flies them nominal
    doc = json.loads(draws[0].to_json())
    doc["values"] = {k: v for k, v in doc["values"].items() if k in SCALAR_NAMES}
    old = CaseDraw.from_json(json.dumps(doc))
    assert all(old.values[name] == 0.0 for name in APPENDED_NAMES)
    plant = InProcessFlight(config, 2, plant_setup=BatchDispersion(draws).plant_setup).plant
    for i, draw in enumerate(draws):
        v = draw.values
        assert (
            plant.params[i, kernel.P_LIFT_SCALE]
            == 1.0 + v["aerodynamics_lift_to_drag_scale_fraction"]
        )
        scale = 1.0 + np.array([v[n] for n in THRUST_SCALE_NAMES])
        np.testing.assert_allclose(
            plant.thruster_mass_flow_kg_s[i],
            thrusters.THRUSTER_THRUST_N / (RCS_ISP_S * STANDARD_GRAVITY_M_S2) * scale,
            rtol=1e-15,
        )
        # thruster 0 (roll, +z): tilted by the drawn angles about x and y
        ax, ay = np.radians(
            [v["rcs_thruster_00_misalignment_x_deg"], v["rcs_thruster_00_misalignment_y_deg"]]
        )
        theta = math.hypot(ax, ay)
        direction = np.array(
            [math.sin(theta) * ay / theta, -math.sin(theta) * ax / theta, math.cos(theta)]
        )
        force = plant.thruster_force_body[i, 0]
        np.testing.assert_allclose(force, 200.0 * scale[0] * direction, rtol=1e-12, atol=1e-12)
        # torque about the dispersed centre of mass (nozzle positions are about the nominal one)
        dispersed = case_scenario(plant.scenario, draw).vehicle.aero.cg_from_vertex_m
        offset = np.subtract(dispersed, plant.scenario.vehicle.aero.cg_from_vertex_m)
        assert np.abs(offset).max() > 0.0
        np.testing.assert_allclose(
            plant.thruster_torque_body[i, 0],
            np.cross(thrusters.THRUSTER_POSITION_BODY_M[0] - offset, force),
            rtol=1e-12,
        )


def test_disabled_dispersions_fly_bit_identical_to_the_undispersed_vehicle() -> None:
    # truth navigation: a campaign case's sensors draw their errors from its (seed, index) even
    # with the dispersions off (tests/acrv_sim/test_navigation_sensors.py), a single run from its seed
    config = load_run_config(
        None, ["termination.max_time_s=20", "flight_software.navigation.mode=truth"]
    )
    draw = draw_case(dispersion_config({"enabled": False}), 1, 0)
    dispersed = InProcessFlight(config, 1, plant_setup=BatchDispersion([draw]).plant_setup)
    plain = InProcessFlight(config, 1)
    np.testing.assert_array_equal(dispersed.plant.params, plain.plant.params)
    a, b = dispersed.fly_streaming(), plain.fly_streaming()
    np.testing.assert_array_equal(dispersed.plant.state, plain.plant.state)
    assert_summaries_equal(a.summaries[0], b.summaries[0], rel=0.0)


def test_rcs_group_is_validated() -> None:
    with pytest.raises(DispersionError, match=r"dispersions\.rcs\.misalignment_deg = -1"):
        dispersion_config({"rcs": {"misalignment_deg": -1}})
    with pytest.raises(DispersionError, match=r"dispersions\.rcs\.thrust: unknown key"):
        dispersion_config({"rcs": {"thrust": 0.01}})
