"""The guidance's load limits leave room for what the navigation does not know.

The guidance senses the load factor from the accelerometer (the navigation's specific force,
averaged over its 1 s period), so an accelerometer error is a load-factor error the guidance
cannot see. Its 1-sigma at load factor n, from the IMU the navigation flies (the HG1700's 1 mg
turn-on bias and 0.065 ft/s/sqrt(h) velocity random walk, our 100 ug / 300 s bias instability
and 300 ppm scale factor; docs/navigation.md), is the filter's prior, the largest its covariance
holds over a flight (GNSS updates only shrink it; the instability's random walk grows it by
2 sigma^2 t / tau):

    sigma_n = sqrt(b^2 + b_i^2 (1 + 2 t / tau) + (s n g0)^2 + VRW^2 / T) / g0

(misalignment turns the measured force and changes its magnitude only to second order). Each
load limit of the default guidance must sit at least 3 sigma_n(4 g) below the 4 g requirement.
"""

from __future__ import annotations

import math

import pytest

from acrv_gnc import sensor_specs as spec
from acrv_sim.campaigns.campaign_report import LIMITS
from acrv_sim.config.run_config import load_run_config

G0_M_S2 = 9.80665
FLIGHT_S = 600.0  # entry interface to 7 km, with margin (the nominal flies 575 s)
LOAD_LIMIT_G = LIMITS["peak_load_factor_g"]


def load_factor_sigma_g(load_factor_g: float, averaging_s: float) -> float:
    bias2 = spec.ACCEL_BIAS_M_S2**2 + spec.ACCEL_BIAS_INSTABILITY_M_S2**2 * (
        1.0 + 2.0 * FLIGHT_S / spec.BIAS_CORRELATION_TIME_S
    )
    scale2 = (spec.ACCEL_SCALE_FACTOR * load_factor_g * G0_M_S2) ** 2
    noise2 = spec.ACCEL_VRW_M_S_SQRT_S**2 / averaging_s
    return math.sqrt(bias2 + scale2 + noise2) / G0_M_S2


def test_the_navigations_load_factor_uncertainty_at_4_g() -> None:
    # 1 mg of bias and 1.2 mg of scale factor at 4 g: 1.6 mg, 4.8 mg at 3 sigma
    assert load_factor_sigma_g(4.0, 1.0) == pytest.approx(1.6e-3, abs=0.1e-3)


@pytest.mark.parametrize(
    "key",
    ["predictor_load_limit_g", "layer_barrier_load_limit_g", "range_out_of_reach_load_limit_g"],
)
def test_each_load_limit_sits_three_sigma_below_the_requirement(key: str) -> None:
    guidance = load_run_config(None, []).fsw_config().guidance
    limit = getattr(guidance, key)
    assert 0.0 < limit <= LOAD_LIMIT_G - 3.0 * load_factor_sigma_g(LOAD_LIMIT_G, 1.0)
