"""Final phase on a steep flight path: the bank must not spin the wind frame (turn-rate bound).

Physics checked (3-DOF point mass, perfect attitude tracking, independent of the attitude loop):
the heading turns at psi_dot = L sin(sigma) / (V cos gamma), and lift-down drives the horizontal
speed through zero, where psi flips by 180 deg. The reference attitude of Eq. 1-4/40-43 is built
from (sigma, gamma, psi), so a flipping heading is a reference attitude that spins about the
vertical far faster than the RCS can roll (800 N m / 8889 kg m^2 = 5 deg/s^2): in the 6-DOF
Monte Carlo that gave 60-80 deg attitude errors in the last seconds before 7 km.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from acrv_gnc.guidance import GuidanceConfig, GuidanceCore, ReferenceTrajectory
from acrv_gnc.itae_filter import ItaeFilter
from acrv_sim.models.point_mass import fly_guidance_cases

#: the heading rate the attitude loop can follow (raw-command bound 3 deg/s, plus the ITAE lag)
MAX_HEADING_RATE_DEG_S = 8.0
#: the lift-up terminal glide is at gamma = -atan(D/L) = -73 deg; nowhere near the vertical
MIN_FLIGHT_PATH_DEG = -82.0


def _fly(config: GuidanceConfig) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    ref = ReferenceTrajectory.load()
    s = ref.settings
    keys = ("latitude_deg", "longitude_deg", "altitude_m", "speed_m_s")
    entry = {k: float(s[f"entry_{k}"]) for k in (*keys, "flight_path_angle_deg", "heading_deg")}
    result = fly_guidance_cases(entry, lambda n: GuidanceCore(config, ref, n), ItaeFilter)
    outs = result.guidance_outputs

    def history(name: str) -> np.ndarray:
        return np.stack([np.atleast_1d(getattr(g, name)) for g in outs])

    psi = history("heading_rad")
    gamma = history("flight_path_angle_rad")
    speed = history("speed_relative_m_s")
    final = speed < config.final_phase_speed_m_s
    return psi, gamma, final, result.terminal_range_to_go_m


@pytest.mark.parametrize("bounded", [True, False], ids=["default", "bound_off"])
def test_final_phase_keeps_the_heading_defined(bounded: bool) -> None:
    config = GuidanceConfig() if bounded else GuidanceConfig(final_phase_max_turn_rate_rad_s=0.0)
    psi, gamma, final, miss = _fly(config)
    # 1 Hz guidance samples: heading change per second, wrapped to (-180, 180]
    rate = np.degrees(np.abs(np.angle(np.exp(1j * np.diff(psi, axis=0)))))
    both = final[1:] & final[:-1]
    worst_rate = float(np.max(np.where(both, rate, 0.0)))
    steepest = float(np.degrees(np.min(np.where(final, gamma, 0.0))))
    if bounded:
        assert worst_rate < MAX_HEADING_RATE_DEG_S
        assert steepest > MIN_FLIGHT_PATH_DEG
        assert np.all(miss < 3.0e3)  # the final-phase bound of test_guidance_closed_loop
    else:
        # without the bound (the previous behaviour) some case dives through the vertical
        assert worst_rate > 90.0
        assert steepest < -88.0


def test_turn_rate_bound_config() -> None:
    """Default 3 deg/s; 0 disables; negative refused."""
    config = GuidanceConfig()
    assert config.final_phase_max_turn_rate_rad_s == pytest.approx(math.radians(3.0))
    with pytest.raises(ValueError, match="final_phase_max_turn_rate_rad_s"):
        GuidanceConfig(final_phase_max_turn_rate_rad_s=-1.0)
