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


# --- the derived outputs from their definitions (nothing of the plant's frames or kernel) ------

WGS84_A_M = 6378137.0
WGS84_F = 1.0 / 298.257223563
EARTH_RATE_RAD_S = 7.292115e-5
SUTTON_GRAVES_K = 1.7415e-4  # kg^0.5 / m (W/m^2 with rho in kg/m^3, v in m/s, Rn in m)


def geodetic(ecef: np.ndarray) -> tuple[float, float, float]:
    """WGS-84 latitude, longitude (rad) and height (m), by fixed-point iteration on latitude."""
    x, y, z = ecef
    e2 = WGS84_F * (2.0 - WGS84_F)
    p = np.hypot(x, y)
    lat = np.arctan2(z, p * (1.0 - e2))
    for _ in range(20):
        n = WGS84_A_M / np.sqrt(1.0 - e2 * np.sin(lat) ** 2)
        h = p / np.cos(lat) - n
        lat = np.arctan2(z, p * (1.0 - e2 * n / (n + h)))
    n = WGS84_A_M / np.sqrt(1.0 - e2 * np.sin(lat) ** 2)
    return float(lat), float(np.arctan2(y, x)), float(p / np.cos(lat) - n)


@pytest.mark.parametrize(
    ("altitude_km", "speed_m_s", "gamma_deg", "heading_deg", "t_s"),
    [
        (120.0, 7870.0, -2.0, 60.0, 0.0),
        (62.0, 6900.0, -1.2, 75.0, 300.0),
        (28.0, 1800.0, -9.0, 130.0, 520.0),
    ],
)
def test_derived_outputs_follow_their_definitions(
    altitude_km: float, speed_m_s: float, gamma_deg: float, heading_deg: float, t_s: float
) -> None:
    """Geodetic position, relative speed, flight-path angle, heading, Mach, dynamic pressure and
    the Sutton-Graves heat flux of a state, recomputed here from their definitions (US76 density
    and speed of sound as the atmosphere model gives them at the height found here)."""
    from acrv_sim.models.atmosphere import us76

    core = PlantCore(
        load_scenario(
            overrides={
                "initial.altitude_m": altitude_km * 1e3,
                "initial.speed_m_s": speed_m_s,
                "initial.flight_path_angle_deg": gamma_deg,
                "initial.heading_deg": heading_deg,
                "initial.time_s": t_s,
                "environment.atmosphere": "us76",  # the model this test recomputes
                "environment.wind.model": "none",  # relative speed = Earth-relative speed
            }
        ),
        batch_size=1,
    )
    out = {key: np.asarray(value)[0] for key, value in core.outputs().items()}
    r, v = core.state[0, 0:3], core.state[0, 3:6]
    theta = EARTH_RATE_RAD_S * core.time_s
    ecef = np.array(
        [
            np.cos(theta) * r[0] + np.sin(theta) * r[1],
            -np.sin(theta) * r[0] + np.cos(theta) * r[1],
            r[2],
        ]
    )
    lat, lon, height = geodetic(ecef)
    assert out["latitude_rad"] == pytest.approx(lat, abs=1e-12)
    assert np.cos(out["longitude_rad"] - lon) == pytest.approx(1.0, abs=1e-15)
    assert out["altitude_m"] == pytest.approx(height, abs=1e-6)
    assert out["altitude_m"] == pytest.approx(altitude_km * 1e3, abs=1e-3)  # the scenario's
    v_rel = v - np.cross([0.0, 0.0, EARTH_RATE_RAD_S], r)
    speed = np.linalg.norm(v_rel)
    up = r / np.linalg.norm(r)
    east = np.cross([0.0, 0.0, 1.0], up)
    east /= np.linalg.norm(east)
    north = np.cross(up, east)
    assert out["speed_relative_m_s"] == pytest.approx(speed, rel=1e-13)
    assert out["flight_path_angle_rad"] == pytest.approx(np.arcsin(v_rel @ up / speed), abs=1e-13)
    heading = np.arctan2(v_rel @ east, v_rel @ north)
    assert np.cos(out["heading_rad"] - heading) == pytest.approx(1.0, abs=1e-14)
    air = us76(np.array([height]))
    rho, sound = float(air.density_kg_m3[0]), float(air.speed_of_sound_m_s[0])
    assert out["mach"] == pytest.approx(speed / sound, rel=1e-9)
    assert out["dynamic_pressure_pa"] == pytest.approx(0.5 * rho * speed**2, rel=1e-9)
    nose_radius_m = 5.4  # the heat shield's sphere radius (scenario default)
    flux = SUTTON_GRAVES_K * np.sqrt(rho / nose_radius_m) * speed**3
    assert out["heat_flux_w_m2"] == pytest.approx(flux, rel=1e-9)
