"""Summary statistics that are not plain maxima: firings from the applied torque, saturation."""

from __future__ import annotations

import math

import numpy as np
import pytest

from acrv_sim.analysis.summary import StatisticsAccumulator, count_firings


def test_firings_count_off_to_on_transitions_of_the_applied_torque() -> None:
    # Roll couple 800 N m on for steps 1-3 and 6, pitch 200 N m on from step 0, yaw never; a
    # misaligned thruster's cross-axis torque of 15 N m on yaw is not a firing.
    torque = np.zeros((8, 3))
    torque[[1, 2, 3, 6], 0] = 800.0
    torque[0:5, 1] = -200.0
    torque[:, 2] = 15.0
    assert count_firings(torque) == 2 + 1
    assert count_firings(np.zeros((0, 3))) == 0
    assert count_firings(np.zeros((5, 3))) == 0  # RCS off: nothing fired


def command_statistics(
    u: np.ndarray, amplitude: tuple[float, float, float] | None, active: np.ndarray | None = None
) -> tuple[tuple[float, ...], tuple[float, ...]]:
    accumulator = StatisticsAccumulator(1, 7000.0, amplitude)
    rows = np.ones((u.shape[0], 1), dtype=bool) if active is None else active[:, None]
    accumulator.add_commands(u[:, None], rows)
    (stats,) = accumulator.statistics(0.0, 0, 0)
    return stats.torque_command_saturation_fraction, stats.max_torque_command_n_m


def test_saturation_share_and_largest_command_per_axis() -> None:
    u = np.array([[900.0, 10.0, -401.0], [100.0, -250.0, 0.0], [-799.0, 0.0, 0.0], [0, 0, 0]])
    share, peak = command_statistics(u, (800.0, 200.0, 400.0))
    assert share == pytest.approx((0.25, 0.25, 0.25))
    assert peak == pytest.approx((900.0, 250.0, 401.0))
    share, _ = command_statistics(u, None)
    assert all(math.isnan(x) for x in share)
    # only the ticks of the flight count; none at all: undefined
    share, peak = command_statistics(u, (800.0, 200.0, 400.0), np.array([1, 1, 0, 0], bool))
    assert share == pytest.approx((0.5, 0.5, 0.5)) and peak == pytest.approx((900.0, 250.0, 401.0))
    share, peak = command_statistics(np.zeros((0, 3)), (800.0, 200.0, 400.0))
    assert all(math.isnan(x) for x in (*share, *peak))


def _flight(steps: int, crossing_s: float) -> dict[str, np.ndarray]:
    """A descent at 100 m/s through 7 km at `crossing_s`, heading turning 0.01 rad/s across
    north, load factor peaking at step 3, at 10 Hz."""
    t = np.arange(steps) * 0.1
    return {
        "time_s": t,
        "altitude_m": 7000.0 - 100.0 * (t - crossing_s),
        "latitude_rad": 1e-4 * t,
        "longitude_rad": -2e-4 * t,
        "heading_rad": np.mod(-0.05 + 0.01 * t, 2 * np.pi),
        "load_factor_g": np.where(np.arange(steps) == 3, 4.5, 1.0),
        "heat_flux_w_m2": 1e3 * t,
        "dynamic_pressure_pa": 5e3 - t,
        "heat_load_j_m2": 10.0 * t,
    }


def test_landing_is_the_interpolated_end_altitude_crossing() -> None:
    flight = _flight(40, crossing_s=2.34)
    accumulator = StatisticsAccumulator(1, 7000.0)
    accumulator.add_states(
        flight["time_s"], {k: v[:, None] for k, v in flight.items()}, np.ones((40, 1), bool)
    )
    (stats,) = accumulator.statistics(0.0, 0, 0)
    assert stats.crossed
    assert stats.landing_time_s == pytest.approx(2.34, abs=1e-12)
    assert stats.landing_latitude_rad == pytest.approx(2.34e-4, rel=1e-12)
    assert stats.landing_longitude_rad == pytest.approx(-4.68e-4, rel=1e-12)
    # heading through sine and cosine: no jump where it wraps past north
    assert stats.landing_heading_rad == pytest.approx(-0.05 + 0.0234, abs=1e-6)
    assert stats.peak_load_factor_g == 4.5 and stats.sim_time_s == pytest.approx(3.9)
    assert stats.heat_load_j_m2 == pytest.approx(39.0)
    # a flight already below at its first state never crosses: it "lands" at its last state
    low = StatisticsAccumulator(1, 7000.0)
    below = _flight(10, crossing_s=-1.0)
    low.add_states(
        below["time_s"], {k: v[:, None] for k, v in below.items()}, np.ones((10, 1), bool)
    )
    (stats,) = low.statistics(0.0, 0, 0)
    assert not stats.crossed and stats.landing_time_s == pytest.approx(0.9)


def test_step_by_step_equals_whole_record_to_the_last_bit() -> None:
    """Two vehicles ending at different steps, fed one step at a time with the engine's `active`
    mask, against each flight fed whole: the same statistics, bit for bit."""
    a, b = _flight(60, crossing_s=2.34), _flight(60, crossing_s=4.71)
    ends = (30, 55)  # each vehicle's last step
    rng = np.random.default_rng(1)
    q = rng.normal(size=(60, 2, 4))
    q_ref = q + 0.01 * rng.normal(size=(60, 2, 4))
    u = 500.0 * rng.normal(size=(60, 2, 3))
    streamed = StatisticsAccumulator(2, 7000.0, (800.0, 200.0, 400.0), attitude_error_start_s=1.0)
    for k in range(60):
        active = np.array([k <= ends[0], k <= ends[1]])
        outputs = {key: np.array([a[key][k], b[key][k]])[None] for key in a if key != "time_s"}
        streamed.add_states(a["time_s"][k : k + 1], outputs, active[None])
        streamed.add_references(a["time_s"][k : k + 1], q_ref[k][None], q[k][None], active[None])
        streamed.add_commands(u[k][None], active[None])
    got = streamed.statistics([1.0, 2.0], [3, 4], [5, 6])
    for i, flight in enumerate((a, b)):
        rows = ends[i] + 1
        whole = StatisticsAccumulator(1, 7000.0, (800.0, 200.0, 400.0), attitude_error_start_s=1.0)
        whole.add_states(
            flight["time_s"][:rows],
            {k: v[:rows, None] for k, v in flight.items() if k != "time_s"},
            np.ones((rows, 1), bool),
        )
        on = np.ones((rows, 1), bool)
        whole.add_references(
            flight["time_s"][:rows], q_ref[:rows, i : i + 1], q[:rows, i : i + 1], on
        )
        whole.add_commands(u[:rows, i : i + 1], on)
        (expected,) = whole.statistics(1.0 + i, 3 + i, 5 + i)
        assert got[i] == expected


def _unit(lat: float, lon: float) -> np.ndarray:
    return np.array([math.cos(lat) * math.cos(lon), math.cos(lat) * math.sin(lon), math.sin(lat)])


def _arrival_azimuth_by_vectors(lat0: float, lon0: float, lat1: float, lon1: float) -> float:
    """Independent reference: the great circle's tangent at the second point, pointing away from
    the first (the component of -p0 orthogonal to p1), in that point's north/east."""
    p0, p1 = _unit(lat0, lon0), _unit(lat1, lon1)
    tangent = -(p0 - np.dot(p0, p1) * p1)
    north = np.array(
        [-math.sin(lat1) * math.cos(lon1), -math.sin(lat1) * math.sin(lon1), math.cos(lat1)]
    )
    east = np.array([-math.sin(lon1), math.cos(lon1), 0.0])
    return math.atan2(float(np.dot(tangent, east)), float(np.dot(tangent, north)))


def test_great_circle_arrival_azimuth_against_the_vector_construction() -> None:
    from acrv_gnc.frames import great_circle_arrival_azimuth_rad

    # along the equator from the west arrives heading east; up a meridian, heading north
    assert great_circle_arrival_azimuth_rad(0.0, -0.3, 0.0, 0.2) == pytest.approx(math.pi / 2)
    assert great_circle_arrival_azimuth_rad(-0.2, 0.5, 0.3, 0.5) == pytest.approx(0.0, abs=1e-12)
    assert abs(great_circle_arrival_azimuth_rad(0.3, 0.5, -0.2, 0.5)) == pytest.approx(math.pi)
    rng = np.random.default_rng(7)
    for _ in range(200):
        lat0, lat1 = rng.uniform(-1.4, 1.4, 2)
        lon0, lon1 = rng.uniform(-math.pi, math.pi, 2)
        got = great_circle_arrival_azimuth_rad(lat0, lon0, lat1, lon1)
        want = _arrival_azimuth_by_vectors(lat0, lon0, lat1, lon1)
        assert math.remainder(got - want, 2 * math.pi) == pytest.approx(0.0, abs=1e-9)


@pytest.mark.parametrize("azimuth_deg", [0.0, 73.0, -140.0])
def test_miss_resolved_along_and_across_the_given_azimuth(azimuth_deg: float) -> None:
    from acrv_gnc.frames import ecef_to_geodetic, geodetic_to_ecef, ned_from_ecef_matrix
    from acrv_sim.analysis.summary import miss_components

    lat, lon, alt = 0.11, -2.45, 7000.0
    azimuth = math.radians(azimuth_deg)
    # a point 4 km beyond the target along the azimuth and 1.5 km to its right, in the target's
    # tangent plane (north, east, down)
    along, right = 4000.0, 1500.0
    ned = np.array(
        [
            along * math.cos(azimuth) - right * math.sin(azimuth),
            along * math.sin(azimuth) + right * math.cos(azimuth),
            0.0,
        ]
    )
    point = geodetic_to_ecef(lat, lon, alt) + ned_from_ecef_matrix(lat, lon).T @ ned
    p_lat, p_lon, _ = ecef_to_geodetic(point)
    miss, got_along, got_right = miss_components(float(p_lat), float(p_lon), azimuth, lat, lon, alt)
    # the point sits 1.3 m above the 7 km surface there; the miss is projected on the target's plane
    assert got_along == pytest.approx(along, abs=5.0)
    assert got_right == pytest.approx(right, abs=5.0)
    assert miss == pytest.approx(math.hypot(along, right), abs=5.0)


def test_the_approach_azimuth_is_that_of_the_configured_entry_to_the_target() -> None:
    """The default entry (initial) and target: the down-range axis is the great circle's arrival
    azimuth, computed by the vector construction here."""
    from acrv_sim.config.run_config import load_run_config

    config = load_run_config()
    initial, target = config.scenario.initial, config.scenario.target
    want = _arrival_azimuth_by_vectors(
        math.radians(initial.latitude_deg), math.radians(initial.longitude_deg),
        math.radians(target.latitude_deg), math.radians(target.longitude_deg),
    )  # fmt: skip
    assert math.remainder(config.approach_azimuth_rad - want, 2 * math.pi) == pytest.approx(
        0.0, abs=1e-9
    )
