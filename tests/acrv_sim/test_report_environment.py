"""`./acrv report`'s environment figure: the wind and density it plots are the ones the run flew,
rebuilt from the run directory (scenario.yaml, dispersion.json of a `--case` run), checked
against the case's wind table and against NRLMSIS called directly through pymsis over US76."""

from __future__ import annotations

import datetime as dt
from pathlib import Path

import numpy as np
import pymsis
import pytest
import yaml

from acrv_gnc.topics import PLANT_STATE
from acrv_sim.campaigns.dispersions import (
    DEFAULT_CAMPAIGN_PATH,
    BatchDispersion,
    CaseDraw,
    case_wind_profile,
    dispersion_config,
    draw_case,
    write_case_file,
)
from acrv_sim.config.scenario import Scenario, load_scenario, to_yaml
from acrv_sim.models import atmosphere
from acrv_sim.recording.flight_log import FlightLog
from acrv_sim.recording.report import (
    ReportError,
    fig_environment,
    flown_environment,
    run_environment,
)

PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"
WORLD = {"environment.atmosphere": "nrlmsis", "environment.wind.model": "profile"}
FLIGHT_S = 240.0
#: NRLMSIS table against pymsis at the same track point (models.atmosphere: below 0.01 %)
TABLE_RTOL = 1e-4
#: at a table grid point only the float32 arithmetic of NRLMSIS (pymsis builds it in single
#: precision, eps 1.2e-7) and the millisecond dates differ: a few ulps of the density
SINGLE_PRECISION_RTOL = 1e-5


def a_case() -> CaseDraw:
    config = dispersion_config(yaml.safe_load(DEFAULT_CAMPAIGN_PATH.read_text())["dispersions"])
    draw = draw_case(config, 11, 4)
    # the case must disperse what the figure shows, or the checks below cannot fail
    assert draw.wind_normals and draw.small_density_factors and draw.environment
    return draw


def fly_in_process(scenario: Scenario, draw: CaseDraw | None) -> FlightLog:
    """A short open-loop in-process flight (PlantCore, no thrusters): its plant states as a log."""
    from acrv_sim.models.plant import PlantCore

    core = PlantCore(scenario, batch_size=1)
    if draw is not None:
        BatchDispersion([draw]).plant_setup(core)
    per_sample = round(scenario.rates.plant_hz)  # one sample a second
    rows: dict[str, list[float]] = {"time_s": [], "altitude_m": [], "mach": []}
    for _ in range(int(FLIGHT_S) + 1):
        outputs = core.outputs()
        rows["time_s"].append(float(core.time_s))
        rows["altitude_m"].append(float(outputs["altitude_m"][0]))
        rows["mach"].append(float(outputs["mach"][0]))
        core.advance(per_sample)
    columns = {name: np.asarray(values) for name, values in rows.items()}
    return FlightLog(topics={PLANT_STATE: columns}, counts={PLANT_STATE: len(rows["time_s"])})


def run_directory(tmp_path: Path, scenario: Scenario, draw: CaseDraw | None) -> Path:
    """What `./acrv run [--case]` leaves for the report: scenario.yaml (+ dispersion.json)."""
    run = tmp_path / "run"
    run.mkdir()
    (run / "scenario.yaml").write_text(to_yaml(scenario))
    if draw is not None:
        write_case_file(run / "dispersion.json", draw)
    return run


def msis_over_us76(scenario: Scenario, draw: CaseDraw, altitude_m: np.ndarray) -> np.ndarray:
    """The case's density over US76, from pymsis at the nominal track point of each altitude
    (the date and space weather of the case) times its small-scale factor."""
    env, nominal = draw.environment, scenario.environment
    lat, lon, time_s = atmosphere.reference_ground_track().at(altitude_m)
    start = nominal.entry_date_utc + dt.timedelta(
        days=env["environment_day_offset_days"], hours=env["environment_time_offset_h"]
    )
    dates = np.array([np.datetime64(start + dt.timedelta(seconds=float(s)), "ms") for s in time_s])
    n = altitude_m.size
    out = pymsis.calculate(
        dates,
        lon,
        lat,
        altitude_m / 1e3,
        f107s=np.full(n, env["environment_f107_sfu"]),
        f107as=np.full(n, env["environment_f107a_sfu"]),
        aps=np.full((n, 7), env["environment_ap"]),
        version=2.1,
    )
    small = np.asarray(draw.small_density_factors)
    factor = np.interp(altitude_m, draw.small_density_step_m * np.arange(small.size), small)
    return np.asarray(out[:, 0] * factor / atmosphere.us76(altitude_m).density_kg_m3)


@pytest.fixture(scope="module")
def case_run(
    tmp_path_factory: pytest.TempPathFactory,
) -> tuple[Scenario, CaseDraw, FlightLog, Path]:
    scenario = load_scenario(overrides=WORLD)
    draw = a_case()
    log = fly_in_process(scenario, draw)
    run = run_directory(tmp_path_factory.mktemp("env"), scenario, draw)
    return scenario, draw, log, run


def test_environment_figure_is_written_for_a_case_run(
    case_run: tuple[Scenario, CaseDraw, FlightLog, Path],
) -> None:
    import matplotlib

    matplotlib.use("Agg")
    _, _, log, run = case_run
    environment = run_environment(run, log)
    assert environment is not None and environment.case_file == "dispersion.json"
    path = fig_environment(log, environment, run / "environment.png")
    assert path.read_bytes()[:8] == PNG_SIGNATURE
    pixels = matplotlib.image.imread(path)
    assert pixels.shape[0] > 800 and np.mean(np.ptp(pixels[..., :3], axis=2) > 0.2) > 0.0005


def test_wind_along_the_trajectory_is_the_case_table(
    case_run: tuple[Scenario, CaseDraw, FlightLog, Path],
) -> None:
    scenario, draw, log, run = case_run
    environment = run_environment(run, log)
    assert environment is not None
    table = case_wind_profile(scenario, draw)  # (K, 2) north, east on the HWM14 1 km grid
    grid_m = 1e3 * np.arange(table.shape[0])
    np.testing.assert_array_equal(environment.profile_altitude_m, grid_m)
    np.testing.assert_array_equal(environment.profile_north_m_s, table[:, 0])
    np.testing.assert_array_equal(environment.profile_east_m_s, table[:, 1])
    h = log[PLANT_STATE]["altitude_m"]
    assert h.max() - h.min() > 20e3  # the run crosses many grid points
    for index in (0, h.size // 3, 2 * h.size // 3, h.size - 1):
        k = int(h[index] // 1e3)
        f = (h[index] - grid_m[k]) / 1e3
        north = table[k, 0] + f * (table[k + 1, 0] - table[k, 0])
        east = table[k, 1] + f * (table[k + 1, 1] - table[k, 1])
        assert environment.wind_north_m_s[index] == pytest.approx(north, rel=1e-12, abs=1e-12)
        assert environment.wind_east_m_s[index] == pytest.approx(east, rel=1e-12, abs=1e-12)
    # at a grid altitude the plotted wind is the table's row
    at_grid = flown_environment(scenario, BatchDispersion([draw]), [0.0, 0.0], [35e3, 80e3])
    np.testing.assert_allclose(at_grid.wind_north_m_s, table[[35, 80], 0], rtol=1e-12)
    np.testing.assert_allclose(at_grid.wind_east_m_s, table[[35, 80], 1], rtol=1e-12)


def test_density_ratio_is_nrlmsis_over_us76(
    case_run: tuple[Scenario, CaseDraw, FlightLog, Path],
) -> None:
    scenario, draw, log, run = case_run
    environment = run_environment(run, log)
    assert environment is not None
    h = log[PLANT_STATE]["altitude_m"]
    picks = np.array([0, h.size // 4, h.size // 2, 3 * h.size // 4, h.size - 1])
    expected = msis_over_us76(scenario, draw, h[picks])
    np.testing.assert_allclose(environment.density_ratio[picks], expected, rtol=TABLE_RTOL)
    assert np.ptp(expected) > 0.05  # NRLMSIS differs from US76 here: a ratio of 1 would fail
    grid = np.array([30e3, 60e3, 90e3])  # NRLMSIS and small-scale grid points
    at_grid = flown_environment(scenario, BatchDispersion([draw]), np.zeros(3), grid)
    np.testing.assert_allclose(
        at_grid.density_ratio, msis_over_us76(scenario, draw, grid), rtol=SINGLE_PRECISION_RTOL
    )


def test_us76_without_wind_plots_ratio_one_and_zero_wind(tmp_path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    scenario = load_scenario(
        overrides={"environment.wind.model": "none", "environment.atmosphere": "us76"}
    )
    log = fly_in_process(scenario, None)
    run = run_directory(tmp_path, scenario, None)
    environment = run_environment(run, log)
    assert environment is not None and environment.case_file is None
    assert environment.atmosphere == "us76" and environment.profile_altitude_m.size == 0
    assert np.all(environment.density_ratio == 1.0)
    assert np.all(environment.wind_north_m_s == 0.0) and np.all(environment.wind_east_m_s == 0.0)
    assert fig_environment(log, environment, tmp_path / "env.png").exists()
    assert fig_environment(log, None, tmp_path / "none.png").exists()  # no scenario: Mach only


@pytest.mark.parametrize("text", ["{not json", '{"values": {}}', "[1, 2]"])
def test_a_damaged_case_file_is_a_one_line_report_error(
    case_run: tuple[Scenario, CaseDraw, FlightLog, Path], tmp_path: Path, text: str
) -> None:
    scenario, _, log, _ = case_run
    run = run_directory(tmp_path, scenario, None)
    (run / "dispersion.json").write_text(text)
    with pytest.raises(ReportError, match=r"dispersion\.json") as error:
        run_environment(run, log)
    assert "\n" not in str(error.value)
