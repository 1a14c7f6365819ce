"""Summary statistics that are not plain maxima: firings from the applied torque, saturation."""

from __future__ import annotations

import math

import numpy as np
import pytest

from acrv_sim.summary import count_firings, torque_command_statistics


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


def test_saturation_share_and_largest_command_per_axis() -> None:
    u = np.array([[900.0, 10.0, -401.0], [100.0, -250.0, 0.0], [-799.0, 0.0, 0.0], [0, 0, 0]])
    share, peak = torque_command_statistics(u, (800.0, 200.0, 400.0))
    assert share == pytest.approx((0.25, 0.25, 0.25))
    assert peak == pytest.approx((900.0, 250.0, 401.0))
    share, _ = torque_command_statistics(u, None)
    assert all(math.isnan(x) for x in share)
