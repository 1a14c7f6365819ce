"""The lockstep schedule (acrv_gnc.schedule) that the nodes, the plant node and the in-process
engine share: the end rule, the pipelining, the periods."""

from __future__ import annotations

import re
from typing import Any

import numpy as np
import pytest

from acrv_gnc.schedule import (
    EndCondition,
    Rates,
    applied_command_step,
    guidance_input_step,
    stamp_ns,
    step_time_s,
    time_through_stamp,
)

RATES = Rates()  # 100 Hz plant, 50 Hz control, 100 Hz modulator
END = EndCondition.of(altitude_m=7000.0, max_time_s=10.0, rates=RATES)


def test_periods_of_the_nominal_rates() -> None:
    assert RATES.control_period_steps == 2
    assert RATES.command_period_steps == 1
    assert END.max_steps == 1000
    assert step_time_s(150, RATES.plant_hz, 20.0) == pytest.approx(21.5, abs=1e-12)


def test_the_flight_ends_only_on_a_control_tick_at_or_below_the_end_altitude() -> None:
    assert END.reached(4, 7000.0) is True  # at the altitude counts
    assert END.reached(4, 7000.1) is False
    assert END.reached(5, 6000.0) is False  # not a control tick: the next one ends it
    assert END.reached(1000, 50_000.0) is True  # the time limit
    assert END.reached(998, 50_000.0) is False


def test_the_end_rule_per_vehicle() -> None:
    altitudes = np.array([6999.0, 7001.0, 7000.0])
    np.testing.assert_array_equal(END.reached(6, altitudes), [True, False, True])
    np.testing.assert_array_equal(END.reached(7, altitudes), [False, False, False])


def test_the_reference_uses_the_previous_control_ticks_guidance() -> None:
    assert [guidance_input_step(k, 2) for k in (0, 2, 4, 10)] == [0, 0, 2, 8]


def test_the_thrusters_act_on_their_own_step_or_one_frame_later() -> None:
    # the paper's chain: the command of step k acts at step k
    paper = Rates(actuation_delay_ticks=0)
    assert [applied_command_step(k, paper) for k in range(5)] == [0, 1, 2, 3, 4]
    # a flight computer's frame, the default (20 ms at 50 Hz control): two plant steps later,
    # nothing before
    assert [applied_command_step(k, RATES) for k in range(6)] == [None, None, 0, 1, 2, 3]
    slow = Rates(plant_hz=200.0, actuation_delay_ticks=1)  # 4 plant steps per control tick
    assert applied_command_step(3, slow) is None and applied_command_step(9, slow) == 5


def test_one_vehicle_and_a_batch_read_the_same_stamp_to_the_bit() -> None:
    """A node reads its time from a (sec, nanosec) header; one vehicle (a float or a 0-d array)
    and a batch take different code paths and must give the same bits, and the same as the
    stamp written by `stamp_ns` for a step."""
    rng = np.random.default_rng(3)
    times = np.concatenate(
        [rng.uniform(0.0, 2000.0, 2000), np.arange(0, 200_000, 7) / 100.0, [0.0, 1e-9, 0.5e-9]]
    )
    batch = time_through_stamp(times)
    for t, b in zip(times.tolist(), batch.tolist(), strict=True):
        assert time_through_stamp(t) == b
        assert time_through_stamp(np.asarray(t)) == b
    for step in range(0, 200_000, 7):
        ns = stamp_ns(step, 100.0)
        assert time_through_stamp(step / 100.0) == ns // 10**9 + (ns % 10**9) * 1e-9


@pytest.mark.parametrize(
    ("values", "fragment"),
    [
        ({"actuation_delay_ticks": 2}, "rates.actuation_delay_ticks = 2: must be 0"),
        ({"actuation_delay_ticks": True}, "rates.actuation_delay_ticks = True"),
        ({"plant_hz": 0.0}, "rates.plant_hz = 0.0: must be a finite rate > 0 Hz"),
        ({"plant_hz": float("nan")}, "rates.plant_hz = nan"),
        ({"guidance_hz": -1.0}, "rates.guidance_hz = -1.0"),
        ({"modulator_hz": 30.0}, "rates.modulator_hz = 30.0: must divide rates.plant_hz"),
        ({"navigation_hz": 25.0}, "must be equal (one control tick)"),
        ({"guidance_hz": 20.0}, "rates.guidance_hz = 20.0: must divide the control rate"),
    ],
)
def test_rates_refuse_a_protocol_that_cannot_run(values: dict[str, Any], fragment: str) -> None:
    """Rates check themselves wherever they are built (a scenario, a node's ROS parameters):
    plant 100 Hz, control 50 Hz; 30 Hz does not divide 100 Hz, 20 Hz guidance is 5 plant steps,
    not a whole number of 2-step control ticks."""
    with pytest.raises(ValueError, match=re.escape(fragment)):
        Rates(**values)


def test_the_default_and_the_papers_rates_are_accepted() -> None:
    assert Rates().control_period_steps == 2
    assert Rates(actuation_delay_ticks=0, guidance_hz=50.0).command_period_steps == 1
