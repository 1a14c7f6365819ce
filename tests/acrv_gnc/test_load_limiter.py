"""The guidance's onboard load predictor against the 3-DOF simulator and the US76 table.

Independent truths: acrv_sim.models.point_mass (J2 gravity, rotating US76 atmosphere from the
ussa1976-generated table, trim aerodynamics, RK4) flies the same constant bank from the same
state; the predictor must find the same peak load factor within a stated band. The band,
-1 % to +3 % (the predictor may err on the safe side; measured +0.6 to +2 %), is what the onboard model leaves out
(J2, the Earth's rotation beyond the Coriolis turn, a spherical Earth); a wrong sign or a
missing term of the planar equations moves the peak by far more (without the Coriolis turn the
predicted peaks are 14-40 % high; a constant 7 km scale height instead of the US76 shape moved
the nominal peak by 14 %).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from acrv_gnc.constants import STANDARD_GRAVITY_M_S2
from acrv_gnc.frames import flight_path_state
from acrv_gnc.guidance.load_limiter import SensedState, minimum_lift_up, standard_log_density
from acrv_sim.models.atmosphere import us76
from acrv_sim.models.point_mass import PointMassModel, entry_state_eci, simulate
from support.entry import fly_constant_bank


def test_onboard_density_shape_is_the_us76_table() -> None:
    sea_level = float(np.log(us76(np.array([0.0])).density_kg_m3[0]))
    for altitude in (20e3, 35e3, 50e3, 60e3, 70e3, 80e3):
        table = float(np.log(us76(np.array([altitude])).density_kg_m3[0])) - sea_level
        assert standard_log_density(altitude) == pytest.approx(table, abs=2e-3)


def _state_and_truth(bank_deg: float, start_load_g: float) -> tuple[dict[str, float], float]:
    """Fly the nominal entry at a constant bank; the state where the load first reaches
    start_load_g, and the true peak load factor over the predictor's 200 s horizon from there."""
    bank = math.radians(bank_deg)
    flight = fly_constant_bank(bank_deg, terminal_altitude_m=30e3, max_time_s=800.0)
    load = flight.load_factor[:, 0]
    i = int(np.argmax(load >= start_load_g))
    r, v = flight.position_eci[i, 0], flight.velocity_eci[i, 0]
    speed, gamma, heading = (float(x) for x in flight_path_state(r, v))
    radius = float(np.linalg.norm(r))
    lift_to_drag = 0.4154 / 1.3697  # the trim CL / CD of the point-mass vehicle
    state = {
        "radius": radius,
        "altitude": float(flight.altitude_m[i, 0]),
        "speed": speed,
        "gamma": gamma,
        "drag": float(load[i]) * STANDARD_GRAVITY_M_S2 / math.sqrt(1.0 + lift_to_drag**2),
        "lift_to_drag": lift_to_drag,
        "latitude": math.asin(r[2] / radius),
        "heading": heading,
        "u": math.cos(bank),
    }  # fmt: skip
    return state, _peak_ahead(load[i:])


def _peak_ahead(load: np.ndarray, horizon_s: float = 200.0, dt_s: float = 0.5) -> float:
    """The largest load factor of the next horizon_s of a 0.5 s series (the predictor's span)."""
    return float(load[: round(horizon_s / dt_s) + 1].max())


def _limited_cos_bank(state: dict[str, float], limit_g: float) -> float:
    s = {k: np.array([v]) for k, v in state.items()}
    schedule = (np.array([-1e9, 1e9]), np.array([state["u"], state["u"]]))  # constant bank
    return float(
        minimum_lift_up(
            SensedState(
                s["radius"], s["altitude"], s["speed"], s["gamma"], s["drag"], s["lift_to_drag"],
                s["latitude"], s["heading"],
            ),
            s["u"], s["u"], s["u"], np.array([True]), schedule,
            cos_bank_limits=(-0.5, math.cos(math.radians(15.0))), load_limit_g=limit_g,
            response_time_s=1e-3,
        )[0]
    )  # fmt: skip


@pytest.mark.parametrize("bank_deg", [30.0, 60.0, 80.0])
@pytest.mark.parametrize("start_load_g", [0.2, 1.0])
def test_predicted_peak_matches_the_point_mass_flight(bank_deg: float, start_load_g: float) -> None:
    state, peak = _state_and_truth(bank_deg, start_load_g)
    # The limiter keeps the guidance's bank exactly when the predicted peak is under the limit:
    # 3 % above the true peak it must not act, 1 % below it must lift up.
    assert _limited_cos_bank(state, 1.03 * peak) == pytest.approx(state["u"])
    assert _limited_cos_bank(state, 0.99 * peak) > state["u"] + 1e-3


def test_lift_up_found_by_the_limiter_keeps_the_point_mass_under_the_limit() -> None:
    state, peak = _state_and_truth(80.0, start_load_g=0.5)
    limit = peak - 0.4
    u_safe = _limited_cos_bank(state, limit)
    assert state["u"] < u_safe < math.cos(math.radians(15.0))
    # Fly the point-mass model from the nominal entry with that cos(bank) from the same point.
    r0, v0 = entry_state_eci(
        math.radians(-5.0), math.radians(-160.0), 120e3, 7870.0, math.radians(-2.0),
        math.radians(60.0),
    )  # fmt: skip
    bank_before, bank_after = math.radians(80.0), math.acos(u_safe)

    def law(t: float, r: np.ndarray, v: np.ndarray, out: object) -> np.ndarray:
        sensed = out is not None and out.load_factor[0] >= 0.5  # type: ignore[attr-defined]
        law.switched = law.switched or sensed  # type: ignore[attr-defined]
        return np.array([bank_after if law.switched else bank_before])  # type: ignore[attr-defined]

    law.switched = False  # type: ignore[attr-defined]
    flight = simulate(PointMassModel(), r0, v0, law, dt_s=0.5, terminal_altitude_m=30e3,
                      max_time_s=800.0)  # fmt: skip
    start = int(np.argmax(flight.load_factor[:, 0] >= 0.5))
    assert _peak_ahead(flight.load_factor[start:, 0]) <= limit * 1.01
