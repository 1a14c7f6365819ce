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
