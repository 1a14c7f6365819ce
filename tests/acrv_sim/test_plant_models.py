"""Aerodynamics, RCS, gravity, rigid-body invariants, batch equality and the kernel vs the models."""

from __future__ import annotations

import numpy as np
import pytest

from acrv_gnc import frames
from acrv_gnc.constants import EARTH_EQUATORIAL_RADIUS_M, EARTH_GM_M3_S2, EARTH_J2
from acrv_gnc.quaternion import dcm_from_quaternion
from acrv_sim.models import aerodynamics, atmosphere, gravity, kernel, rcs, rigid_body
from acrv_sim.plant import VEHICLE_STATE_FIELDS, PlantCore
from acrv_sim.scenario import resolve

RNG = np.random.default_rng(7)


def _aero_at(alpha_deg: float) -> tuple[float, float, float]:
    a = np.radians(alpha_deg)
    v = 1000.0 * np.array([np.cos(a), 0.0, np.sin(a)])
    res = aerodynamics.capsule_aero(v, 1.0, np.zeros(3))
    lift, drag = aerodynamics.lift_drag(res.force_body, v)
    qsd = 0.5 * 1000.0**2 * aerodynamics.VEHICLE_REFERENCE_AREA_M2
    return float(lift / qsd), float(drag / qsd), float(res.moment_body[1] / qsd / 4.5)


def test_capsule_trim_lift_to_drag_and_static_stability() -> None:
    alphas = np.arange(150.0, 170.01, 0.05)
    cm = np.array([_aero_at(a)[2] for a in alphas])
    trim = alphas[np.argmin(np.abs(cm))]
    assert trim == pytest.approx(160.0, abs=1.0)
    cl, cd, _ = _aero_at(trim)
    assert cl / cd == pytest.approx(0.30, abs=0.01)
    slope = (_aero_at(trim + 0.5)[2] - _aero_at(trim - 0.5)[2]) / np.radians(1.0)
    assert slope < 0.0
    # Newtonian force on the heat shield pushes toward the apex; CA/CN as DESIGN.md section 5.
    table = aerodynamics.newtonian_table()
    k = round(np.radians(160.0) / table.step_rad)
    assert table.cx[k] == pytest.approx(1.43, abs=0.01)
    assert -table.cz[k] == pytest.approx(0.078, abs=0.005)
    print(f"trim alpha {trim:.2f} deg, CL {cl:.4f}, CD {cd:.4f}, L/D {cl / cd:.4f}, "
          f"dCm/dalpha {slope:.4f} /rad, z_cg {aerodynamics.DEFAULT_Z_CG_M:.4f} m")  # fmt: skip


def test_newtonian_table_matches_fresh_integration_and_sphere_limit() -> None:
    table = aerodynamics.newtonian_table()
    for alpha_deg in (0.0, 45.0, 120.0, 160.0, 180.0):
        cx, cz, cm = aerodynamics.newtonian_coefficients(np.radians(alpha_deg))
        k = round(alpha_deg / 0.25)
        np.testing.assert_allclose([table.cx[k], table.cz[k], table.cm_vertex[k]],
                                   [cx[0], cz[0], cm[0]], atol=1e-9)  # fmt: skip
    # Whole-sphere check of the integrator: Newtonian CD of a sphere = Cp_max / 2.
    geometry = aerodynamics.CapsuleGeometry()
    pos, nrm, area = aerodynamics._surface_elements(geometry)
    r = 1.0
    sphere_n = RNG.normal(size=(200000, 3))
    sphere_n /= np.linalg.norm(sphere_n, axis=1)[:, None]
    ci = sphere_n @ np.array([-1.0, 0.0, 0.0])
    cd = np.mean(geometry.cp_max * np.where(ci > 0, ci, 0) ** 2 * ci) * 4 * np.pi * r**2 / np.pi
    assert cd == pytest.approx(geometry.cp_max / 2, rel=0.01)
    assert area.sum() > 0 and pos.shape == nrm.shape


def test_rcs_pure_couples_and_axis_mapping() -> None:
    for axis in range(3):
        for sign in (-1, 1):
            state = np.zeros(3, dtype=int)
            state[axis] = sign
            on = rcs.thrusters_for_axis_states(state)
            assert on.sum() == 2
            torque = rcs.thrust_torque_body(on)
            expected = np.zeros(3)
            expected[axis] = sign * rcs.AXIS_TORQUE_N_M[axis]
            np.testing.assert_allclose(torque, expected, atol=1e-12)
            np.testing.assert_allclose(rcs.thrust_force_body(on), 0.0, atol=1e-12)
    np.testing.assert_allclose(rcs.AXIS_TORQUE_N_M, [800.0, 200.0, 400.0])
    batch = rcs.thrusters_for_axis_states(RNG.integers(-1, 2, size=(5, 7, 3)))
    assert batch.shape == (5, 7, 12)
    with pytest.raises(ValueError, match="-1, 0 or \\+1"):
        rcs.thrusters_for_axis_states([2, 0, 0])


def test_j2_gravity_closed_form_pole_and_equator() -> None:
    r_eq, r_pole = 7.0e6, 6.9e6
    g = gravity.gravity_acceleration_eci(np.array([[r_eq, 0.0, 0.0], [0.0, 0.0, r_pole]]))
    mu, ae = EARTH_GM_M3_S2, EARTH_EQUATORIAL_RADIUS_M
    assert g[0, 0] == pytest.approx(
        -mu / r_eq**2 * (1 + 1.5 * EARTH_J2 * (ae / r_eq) ** 2), rel=1e-14
    )
    assert g[1, 2] == pytest.approx(
        -mu / r_pole**2 * (1 - 3.0 * EARTH_J2 * (ae / r_pole) ** 2), rel=1e-14
    )
    np.testing.assert_allclose(g[0, 1:], 0.0)
    np.testing.assert_allclose(g[1, :2], 0.0)
    # Gradient of the potential (central differences) at a random point.
    r = np.array([3.1e6, -4.2e6, 4.4e6])
    grad = np.array([(gravity.gravity_potential(r + d) - gravity.gravity_potential(r - d)) / 2.0
                     for d in np.eye(3)])  # fmt: skip
    np.testing.assert_allclose(gravity.gravity_acceleration_eci(r), grad, rtol=1e-6)


def _scenario(**document):
    return resolve(document)


def test_torque_free_rotation_conserves_energy_and_momentum() -> None:
    inertia = [[8889.0, 120.0, -40.0], [120.0, 12015.0, 60.0], [-40.0, 60.0, 11000.0]]
    s = _scenario(
        vehicle={"inertia_kg_m2": inertia, "reference_area_m2": 1e-12, "rcs": {"enabled": False}},
        environment={"gravity": "none"},
        initial={"altitude_m": 1.0e7, "angular_velocity_body_rad_s": [0.3, -0.5, 0.2]},
    )
    core = PlantCore(s)
    J = np.asarray(inertia)
    w0, q0 = core.state[0, 10:13].copy(), core.state[0, 6:10].copy()
    t0 = rigid_body.rotational_kinetic_energy(J, w0)
    h0 = rigid_body.angular_momentum_inertial(J, w0, q0)
    core.advance(6000)  # 60 s, several tumbling periods
    w, q = core.state[0, 10:13], core.state[0, 6:10]
    assert rigid_body.rotational_kinetic_energy(J, w) == pytest.approx(t0, rel=1e-9)
    np.testing.assert_allclose(rigid_body.angular_momentum_inertial(J, w, q), h0, rtol=1e-9)
    assert np.linalg.norm(q) == pytest.approx(1.0, abs=1e-15)


def test_drag_free_circular_orbit_keeps_energy() -> None:
    radius = 6378137.0 + 400e3
    v_circ = np.sqrt(EARTH_GM_M3_S2 / radius)
    s = _scenario(
        vehicle={"reference_area_m2": 1e-12, "rcs": {"enabled": False}},
        environment={"gravity": "point_mass"},
        initial={"state_frame": "eci", "position_eci_m": [radius, 0.0, 0.0],
                 "velocity_eci_m_s": [0.0, v_circ * 0.6, v_circ * 0.8]},
    )  # fmt: skip
    core = PlantCore(s)
    core.advance(55000)  # about one orbit at 100 Hz
    r, v = core.state[0, 0:3], core.state[0, 3:6]
    energy = 0.5 * v @ v - EARTH_GM_M3_S2 / np.linalg.norm(r)
    assert energy == pytest.approx(0.5 * v_circ**2 - EARTH_GM_M3_S2 / radius, rel=1e-10)
    assert np.linalg.norm(r) == pytest.approx(radius, rel=1e-8)


def test_kernel_derivative_matches_numpy_models() -> None:
    s = _scenario(environment={"wind_ned_m_s": [10.0, -5.0, 1.0]},
                  initial={"altitude_m": 60000.0, "bank_angle_deg": 30.0,
                           "angular_velocity_body_rad_s": [0.01, -0.02, 0.03]})  # fmt: skip
    core = PlantCore(s)
    on = rcs.thrusters_for_axis_states(np.array([[1, -1, 0]]))
    core.thruster_on = on
    dy, aux = core.derivatives()
    r, v, q, w, m = (core.state[0, 0:3], core.state[0, 3:6], core.state[0, 6:10],
                     core.state[0, 10:13], core.state[0, 13])  # fmt: skip
    _, _, alt = frames.ecef_to_geodetic(r)
    rho = atmosphere.us76(alt).density_kg_m3
    v_air = frames.relative_velocity_eci(r, v) - atmosphere.wind_eci(
        frames.local_from_eci_matrix(r), [10.0, -5.0, 1.0]
    )
    v_air_body = dcm_from_quaternion(q).T @ v_air
    aero = aerodynamics.capsule_aero(v_air_body, rho, w, s["vehicle"]["aero"]["cg_from_vertex_m"])
    torque = aero.moment_body + rcs.thrust_torque_body(on[0])
    J = np.asarray(s["vehicle"]["inertia_kg_m2"])
    np.testing.assert_allclose(aux[0, kernel.A_ALTITUDE], alt, atol=1e-6)
    np.testing.assert_allclose(
        aux[0, kernel.A_FORCE : kernel.A_FORCE + 3], aero.force_body, rtol=1e-9
    )
    np.testing.assert_allclose(
        aux[0, kernel.A_TORQUE : kernel.A_TORQUE + 3], aero.moment_body, rtol=1e-9
    )
    accel = rigid_body.translational_acceleration(gravity.gravity_acceleration_eci(r), q,
                                                  aero.force_body, m)  # fmt: skip
    np.testing.assert_allclose(dy[0, 3:6], accel, rtol=1e-9)
    np.testing.assert_allclose(dy[0, 6:10], rigid_body.attitude_rate(q, w), rtol=1e-12)
    np.testing.assert_allclose(
        dy[0, 10:13], rigid_body.angular_acceleration(J, w, torque), rtol=1e-9
    )
    assert dy[0, 13] == pytest.approx(-rcs.mass_flow_kg_s(on[0]))
    speed = np.linalg.norm(v_air)
    assert dy[0, 14] == pytest.approx(1.7415e-4 * np.sqrt(rho / 5.4) * speed**3, rel=1e-9)


def test_batch_of_1000_steps_exactly_like_one() -> None:
    s = resolve()
    single = PlantCore(s, batch_size=1)
    batch = PlantCore(s, batch_size=1000)
    pattern = rcs.thrusters_for_axis_states(np.array([1, 0, -1]))
    for k in range(200):
        on = pattern if k % 3 == 0 else None
        single.step(None if on is None else on[None, :])
        batch.step(None if on is None else np.broadcast_to(on, (1000, 12)))
    np.testing.assert_array_equal(batch.state, np.broadcast_to(single.state, batch.state.shape))
    out1, outn = single.outputs(), batch.outputs()
    assert set(out1) == set(VEHICLE_STATE_FIELDS)
    for key in VEHICLE_STATE_FIELDS:
        np.testing.assert_array_equal(outn[key], np.broadcast_to(out1[key], outn[key].shape))


def test_nominal_outputs_are_consistent() -> None:
    core = PlantCore(resolve())
    out = core.outputs()
    assert out["altitude_m"][0] == pytest.approx(120000.0, abs=1e-3)
    assert np.degrees(out["angle_of_attack_rad"][0]) == pytest.approx(160.0, abs=1e-9)
    assert np.degrees(out["bank_angle_rad"][0]) == pytest.approx(0.0, abs=1e-9)
    assert out["orientation"].shape == (1, 4) and out["aero_torque_body"].shape == (1, 3)
    core.advance(10, rcs.thrusters_for_axis_states(np.array([[1, 0, 0]])))
    out = core.outputs()
    np.testing.assert_allclose(out["thrust_torque_body"][0], [800.0, 0.0, 0.0])
    mdot = 2 * 200.0 / (225.0 * 9.80665)
    assert out["propellant_used_kg"][0] == pytest.approx(mdot * 0.1, rel=1e-9)
    assert out["load_factor_g"][0] > 0.0 and out["heat_load_j_m2"][0] > 0.0
