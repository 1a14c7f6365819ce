"""PlantCore.outputs() (one compiled pass, models.kernel.vehicle_outputs) vs the previous numpy
formulas (acrv_gnc.frames as it was, kept in support.numpy_regression), N = 1 and a dispersed batch."""

from __future__ import annotations

import numpy as np
import pytest

from acrv_gnc.constants import STANDARD_GRAVITY_M_S2
from acrv_sim.config.scenario import load_scenario
from acrv_sim.models import kernel
from acrv_sim.models.plant import VEHICLE_STATE_FIELDS, PlantCore
from support.numpy_regression import frames
from support.numpy_regression.quaternion import dcm_from_quaternion


def numpy_outputs(core: PlantCore) -> dict[str, np.ndarray]:
    """The PlantCore.outputs() of the commit before the compiled pass, verbatim."""
    _, aux = core.derivatives()
    t = core.time_s
    r = core.state[:, 0:3].copy()
    v = core.state[:, 3:6].copy()
    q = core.state[:, 6:10].copy()
    lat, lon, alt = frames.ecef_to_geodetic(frames.eci_to_ecef(r, t))
    speed, gamma, psi = frames.flight_path_state(r, v, t)
    body_from_eci = np.swapaxes(dcm_from_quaternion(q), -1, -2)
    alpha, beta, sigma = frames.aerodynamic_angles(body_from_eci, r, v, t)
    mass = core.state[:, 13].copy()
    aero_force = aux[:, kernel.A_FORCE : kernel.A_FORCE + 3]
    return {
        "position_eci": r,
        "velocity_eci": v,
        "orientation": q,
        "angular_velocity": core.state[:, 10:13].copy(),
        "mass_kg": mass,
        "latitude_rad": lat,
        "longitude_rad": lon,
        "altitude_m": alt,
        "geocentric_latitude_rad": frames.geocentric_latitude(r),
        "speed_relative_m_s": speed,
        "flight_path_angle_rad": gamma,
        "heading_rad": psi,
        "angle_of_attack_rad": alpha,
        "sideslip_rad": beta,
        "bank_angle_rad": sigma,
        "mach": aux[:, kernel.A_MACH].copy(),
        "dynamic_pressure_pa": aux[:, kernel.A_QBAR].copy(),
        "heat_flux_w_m2": aux[:, kernel.A_HEAT_FLUX].copy(),
        "heat_load_j_m2": core.state[:, 14].copy(),
        "load_factor_g": np.linalg.norm(aero_force, axis=1) / mass / STANDARD_GRAVITY_M_S2,
        "aero_torque_body": aux[:, kernel.A_TORQUE : kernel.A_TORQUE + 3].copy(),
        "thrust_torque_body": aux[:, kernel.A_THRUST_TORQUE : kernel.A_THRUST_TORQUE + 3].copy(),
        "propellant_used_kg": core.initial_mass_kg - mass,
    }


# Angles are O(1): compare those absolutely at 1e-14 (alpha near 180 deg, sideslip near 0).
ANGLE_ATOL = {"flight_path_angle_rad", "heading_rad", "angle_of_attack_rad", "sideslip_rad"}


def _check(core: PlantCore) -> None:
    fast, slow = core.outputs(), numpy_outputs(core)
    assert tuple(fast) == VEHICLE_STATE_FIELDS == tuple(slow)
    for name in VEHICLE_STATE_FIELDS:
        a, b = fast[name], slow[name]
        assert a.shape == b.shape and a.dtype == b.dtype, name
        assert a.flags.c_contiguous and a.flags.owndata, name
        atol = 1e-14 if name in ANGLE_ATOL | {"bank_angle_rad"} else 0.0
        np.testing.assert_allclose(a, b, rtol=1e-12, atol=atol, err_msg=name)


@pytest.mark.parametrize("batch", [1, 40])
def test_outputs_match_numpy_formulas(batch: int) -> None:
    core = PlantCore(load_scenario(), batch_size=batch)
    rng = np.random.default_rng(5)
    core.state[:, 10:13] += rng.normal(size=(batch, 3)) * 0.03
    core.params[:, kernel.P_AERO_FORCE_SCALE] *= rng.uniform(0.9, 1.1, batch)
    on = np.zeros((batch, 12), dtype=bool)
    on[:, [0, 1, 6, 7]] = True
    _check(core)
    for _ in range(6):
        core.advance(2500, on)  # through the entry, thrusters firing (torque, propellant)
        _check(core)
        on = ~on


def test_outputs_identical_vehicles_bit_identical_and_fresh() -> None:
    scenario = load_scenario()
    one, many = PlantCore(scenario, 1), PlantCore(scenario, 100)  # serial and parallel kernels
    one.advance(20000)
    many.advance(20000)
    a, b = one.outputs(), many.outputs()
    for name in VEHICLE_STATE_FIELDS:
        assert np.all(b[name] == a[name]), name
    # Every call returns new arrays: editing one result does not touch the next.
    a["altitude_m"][0] = -1.0
    assert one.outputs()["altitude_m"][0] != -1.0
