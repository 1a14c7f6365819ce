"""The reference frame's heading follower (acrv_gnc.reference, module docstring): near the
vertical a swinging heading no longer spins the frame about the velocity, the frame's velocity
axis stays the navigated one, level flight and a settled heading give the paper's frame, and the
scalar follower is the bank-manoeuvre limiter's."""

from __future__ import annotations

import math

import numpy as np
import pytest

from acrv_gnc.bank_manoeuvre import BankManoeuvreLimiter, follow_scalar
from acrv_gnc.constants import EARTH_ROTATION_RATE_RAD_S
from acrv_gnc.reference import ReferenceConfig, ReferenceGenerator

RADIUS_M = 6378137.0 + 10000.0
SPEED_M_S = 135.0
RATE_LIMIT, ACCELERATION_LIMIT = 0.1, 0.02
DT = 0.02
BANK = math.radians(-60.0)


def descent(gamma_rad: float, heading_rad: float) -> tuple[np.ndarray, np.ndarray]:
    """(r, v) in ECI over the equator at x: relative velocity at (gamma, psi) in (east, north,
    up) = (y, z, x), plus the Earth's rotation."""
    r = np.array([RADIUS_M, 0.0, 0.0])
    up, east, north = np.eye(3)[0], np.eye(3)[1], np.eye(3)[2]
    horizontal = math.cos(heading_rad) * north + math.sin(heading_rad) * east
    v_rel = SPEED_M_S * (math.cos(gamma_rad) * horizontal + math.sin(gamma_rad) * up)
    return r, v_rel + np.cross([0.0, 0.0, EARTH_ROTATION_RATE_RAD_S], r)


def fly(config: ReferenceConfig, gamma_rad: float, headings: np.ndarray, alpha: float = 2.8):
    gen = ReferenceGenerator(config)
    out = []
    for psi in headings:
        r, v = descent(gamma_rad, float(psi))
        out.append(gen.step(alpha, 0.0, BANK, r, v, 0.0))
    return out


FOLLOWER = ReferenceConfig(
    heading_rate_limit_rad_s=RATE_LIMIT, heading_acceleration_limit_rad_s2=ACCELERATION_LIMIT
)
#: the heading of a near-vertical descent swinging by 220 deg at 40 deg/s (seed 5 case 64)
SWING_RATE = math.radians(40.0)
SWING = math.radians(140.0) - SWING_RATE * DT * np.arange(int(5.5 / DT))


def test_near_the_vertical_a_swinging_heading_spins_only_the_papers_frame() -> None:
    gamma = math.radians(-89.5)
    paper = fly(ReferenceConfig(), gamma, SWING)
    followed = fly(FOLLOWER, gamma, SWING)
    rate = lambda outs: max(np.linalg.norm(o.angular_velocity) for o in outs[5:])  # noqa: E731
    assert rate(paper) > 0.9 * SWING_RATE  # the frame turns about the vertical at psi_dot
    # the follower's rate, plus the turn of the velocity itself, cos(gamma) psi_dot
    assert rate(followed) <= RATE_LIMIT + math.cos(gamma) * SWING_RATE + 1e-3


def test_the_frames_velocity_axis_is_the_navigated_velocity() -> None:
    # alpha = 180 deg, beta = 0: body -x along the relative velocity (Eq. 4), whatever the twist
    for gamma_deg in (-89.5, -80.0, -45.0):
        gamma = math.radians(gamma_deg)
        for psi, out in zip(SWING, fly(FOLLOWER, gamma, SWING, alpha=math.pi), strict=True):
            r, v = descent(gamma, float(psi))
            v_rel = v - np.cross([0.0, 0.0, EARTH_ROTATION_RATE_RAD_S], r)
            body_x_eci = out.body_from_eci[0]
            np.testing.assert_allclose(body_x_eci, -v_rel / np.linalg.norm(v_rel), atol=1e-9)


def test_level_flight_gives_the_papers_frame() -> None:
    for paper, followed in zip(
        fly(ReferenceConfig(), 0.0, SWING), fly(FOLLOWER, 0.0, SWING), strict=True
    ):
        np.testing.assert_allclose(followed.body_from_eci, paper.body_from_eci, atol=1e-12)


def test_a_settled_heading_gives_the_papers_frame_again() -> None:
    gamma = math.radians(-88.0)
    headings = np.concatenate([SWING, np.full(int(60.0 / DT), SWING[-1])])
    paper = fly(ReferenceConfig(), gamma, headings)
    followed = fly(FOLLOWER, gamma, headings)
    mid = len(SWING)
    twist = np.linalg.norm(followed[mid].body_from_eci - paper[mid].body_from_eci)
    assert twist > 0.5  # lagging by tens of degrees at the end of the swing
    np.testing.assert_allclose(followed[-1].body_from_eci, paper[-1].body_from_eci, atol=1e-9)


def test_the_scalar_follower_is_the_bank_manoeuvre_limiters() -> None:
    rng = np.random.default_rng(3)
    targets = np.cumsum(rng.normal(0.0, 0.05, 400)) + np.where(np.arange(400) > 200, 2.0, 0.0)
    rates = np.gradient(targets, DT)
    limiter = BankManoeuvreLimiter(RATE_LIMIT, ACCELERATION_LIMIT, DT)
    angle, rate = float(targets[0]), float(np.clip(rates[0], -RATE_LIMIT, RATE_LIMIT))
    for target, target_rate in zip(targets, rates, strict=True):
        expected = limiter.step(target, target_rate)
        assert expected.bank_angle == pytest.approx(angle, abs=1e-12)
        assert expected.bank_angle_rate == pytest.approx(rate, abs=1e-12)
        new_angle, new_rate = follow_scalar(
            angle, rate, target - angle, target_rate, RATE_LIMIT, ACCELERATION_LIMIT, DT
        )
        assert abs(new_rate) <= RATE_LIMIT + 1e-12
        assert abs(new_rate - rate) <= ACCELERATION_LIMIT * DT + 1e-12
        angle, rate = new_angle, new_rate


@pytest.mark.parametrize(
    ("rate", "acceleration"), [(0.1, 0.0), (0.0, 0.02), (-0.1, 0.02), (float("nan"), 0.02)]
)
def test_the_follower_takes_both_limits_or_none(rate: float, acceleration: float) -> None:
    with pytest.raises(ValueError, match="heading_"):
        ReferenceConfig(
            heading_rate_limit_rad_s=rate, heading_acceleration_limit_rad_s2=acceleration
        )
