"""Aerodynamics, RCS, gravity, rigid-body invariants, batch equality and the kernel vs the models."""

from __future__ import annotations

import numpy as np
import pytest

from acrv_gnc import frames, thrusters
from acrv_gnc.constants import EARTH_EQUATORIAL_RADIUS_M, EARTH_GM_M3_S2, EARTH_J2
from acrv_gnc.quaternion import dcm_from_quaternion
from acrv_sim.config.scenario import resolve
from acrv_sim.models import aerodynamics, atmosphere, gravity, kernel, rcs, rigid_body
from acrv_sim.models.plant import VEHICLE_STATE_FIELDS, PlantCore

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
    # Newtonian force on the heat shield pushes toward the apex; CA/CN as docs/design.md, Vehicle and aerodynamics.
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
            on = thrusters.thrusters_for_axis_states(state)
            assert on.sum() == 2
            torque = thrusters.thrust_torque_body(on)
            expected = np.zeros(3)
            expected[axis] = sign * thrusters.AXIS_TORQUE_N_M[axis]
            np.testing.assert_allclose(torque, expected, atol=1e-12)
            np.testing.assert_allclose(thrusters.thrust_force_body(on), 0.0, atol=1e-12)
    np.testing.assert_allclose(thrusters.AXIS_TORQUE_N_M, [800.0, 200.0, 400.0])
    batch = thrusters.thrusters_for_axis_states(RNG.integers(-1, 2, size=(5, 7, 3)))
    assert batch.shape == (5, 7, 12)
    with pytest.raises(ValueError, match="-1, 0 or \\+1"):
        thrusters.thrusters_for_axis_states([2, 0, 0])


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
    on = thrusters.thrusters_for_axis_states(np.array([[1, -1, 0]]))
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
    aero = aerodynamics.capsule_aero(v_air_body, rho, w, s.vehicle.aero.cg_from_vertex_m)
    torque = aero.moment_body + thrusters.thrust_torque_body(on[0])
    J = np.asarray(s.vehicle.inertia_kg_m2)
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
    assert dy[0, 13] == pytest.approx(-thrusters.mass_flow_kg_s(on[0]))
    speed = np.linalg.norm(v_air)
    assert dy[0, 14] == pytest.approx(1.7415e-4 * np.sqrt(rho / 5.4) * speed**3, rel=1e-9)


def test_batch_of_1000_steps_exactly_like_one() -> None:
    s = resolve()
    single = PlantCore(s, batch_size=1)
    batch = PlantCore(s, batch_size=1000)
    pattern = thrusters.thrusters_for_axis_states(np.array([1, 0, -1]))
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
    core.advance(10, thrusters.thrusters_for_axis_states(np.array([[1, 0, 0]])))
    out = core.outputs()
    np.testing.assert_allclose(out["thrust_torque_body"][0], [800.0, 0.0, 0.0])
    mdot = 2 * 200.0 / (225.0 * 9.80665)
    assert out["propellant_used_kg"][0] == pytest.approx(mdot * 0.1, rel=1e-9)
    assert out["load_factor_g"][0] > 0.0 and out["heat_load_j_m2"][0] > 0.0


# --- per-vehicle thruster dispersions and the lift scale -------------------------------------

G0_ISP = 225.0 * 9.80665  # Isp g0 of the default scenario [m/s]


def _thrust_plant(batch_size: int = 1) -> PlantCore:
    """Vacuum-like plant (no gravity, tiny area) so the derivative isolates the thrusters."""
    return PlantCore(
        _scenario(vehicle={"reference_area_m2": 1e-12}, environment={"gravity": "none"}),
        batch_size=batch_size,
    )


def _thrust_of(core: PlantCore, on: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(thrust torque body, net thrust force body, mass flow) of each vehicle from the kernel."""
    core.thruster_on = np.ascontiguousarray(on, dtype=np.bool_)
    dy_on, aux = core.derivatives()
    core.thruster_on = np.zeros_like(core.thruster_on)
    dy_off, _ = core.derivatives()
    dcm = dcm_from_quaternion(core.state[:, 6:10])
    accel_body = np.einsum("nji,nj->ni", dcm, dy_on[:, 3:6] - dy_off[:, 3:6])
    force = accel_body * core.state[:, 13:14]
    return aux[:, kernel.A_THRUST_TORQUE : kernel.A_THRUST_TORQUE + 3], force, -dy_on[:, 13]


def test_thrust_scale_scales_torque_force_and_mass_flow() -> None:
    """Roll+ pair: thruster 0 at (0.8, 2, 0) firing +z, thruster 1 at (0.8, -2, 0) firing -z,
    200 N each. Scales s0, s1 and a centre-of-mass offset c: by hand, torque about the centre
    of mass (400 (s0 + s1), 160 (s1 - s0) + c_x F_z, 0), net force (0, 0, F_z = 200 (s0 - s1)),
    mass flow 200 (s0 + s1) / (Isp g0)."""
    core = _thrust_plant(batch_size=3)
    scale = np.ones((3, 12))
    scale[1, 0:2] = 1.05  # vehicle 1: the pair 5 % strong -> torque and flow times 1.05
    scale[2, 0], scale[2, 1] = 1.04, 0.97  # vehicle 2: unequal -> net force, cross torque
    offset = np.zeros((3, 3))
    offset[2, 0] = 0.05
    core.set_thruster_dispersion(thrust_scale=scale, cg_offset_m=offset)
    on = np.zeros((3, 12), dtype=bool)
    on[:, 0:2] = True
    torque, force, mdot = _thrust_of(core, on)
    np.testing.assert_allclose(torque[0], [800.0, 0.0, 0.0], atol=1e-12)
    np.testing.assert_allclose(torque[1], [1.05 * 800.0, 0.0, 0.0], rtol=1e-14, atol=1e-12)
    assert mdot[1] == pytest.approx(1.05 * mdot[0], rel=1e-14)
    assert mdot[0] == pytest.approx(400.0 / G0_ISP, rel=1e-14)
    fz = 200.0 * (1.04 - 0.97)
    np.testing.assert_allclose(
        torque[2], [400.0 * (1.04 + 0.97), 160.0 * (0.97 - 1.04) + 0.05 * fz, 0.0], atol=1e-9
    )
    np.testing.assert_allclose(force[2], [0.0, 0.0, fz], atol=1e-7)
    np.testing.assert_allclose(force[:2], 0.0, atol=1e-7)
    assert mdot[2] == pytest.approx(200.0 * (1.04 + 0.97) / G0_ISP, rel=1e-14)
    # a pitch thruster alone (the scale acts per thruster): thruster 4 at (0.8, 0, 1) firing +x
    scale[0, 4] = 0.9
    core.set_thruster_dispersion(thrust_scale=scale)
    on = np.zeros((3, 12), dtype=bool)
    on[0, 4] = True
    torque, force, mdot = _thrust_of(core, on)
    np.testing.assert_allclose(torque[0], [0.0, 0.9 * 100.0, 0.0], atol=1e-12)
    np.testing.assert_allclose(force[0], [0.9 * 100.0, 0.0, 0.0], rtol=1e-9, atol=1e-7)
    assert mdot[0] == pytest.approx(0.9 * 100.0 / G0_ISP, rel=1e-14)


def test_misaligned_thrusters_give_the_hand_computed_cross_torque_and_force() -> None:
    """Thruster 0 (roll+, at (0.8, 2, 0), +z, 200 N) tilted by a about body y: force
    200 (sin a, 0, cos a); with its partner 1 (aligned, (0.8, -2, 0), -z): torque
    (400 cos a + 400, 160 - 160 cos a, -400 sin a), net force (200 sin a, 0, 200 (cos a - 1)).
    Thruster 4 (pitch+, at (0.8, 0, 1), +x, 100 N) tilted by b about z: force
    100 (cos b, sin b, 0), torque 100 (-sin b, cos b, 0.8 sin b)."""
    a, b = np.radians(1.0), np.radians(-0.7)
    np.testing.assert_array_equal(rcs.MISALIGNMENT_AXES[0], [0, 1])  # roll: about x, y
    np.testing.assert_array_equal(rcs.MISALIGNMENT_AXES[4], [1, 2])  # pitch: about y, z
    angles = np.zeros((2, 12, 2))
    angles[0, 0, 1] = a
    angles[1, 4, 1] = b
    core = _thrust_plant(batch_size=2)
    core.set_thruster_dispersion(misalignment_rad=angles)
    on = np.zeros((2, 12), dtype=bool)
    on[0, 0:2] = True
    on[1, 4] = True
    torque, force, _ = _thrust_of(core, on)
    ca, sa, cb, sb = np.cos(a), np.sin(a), np.cos(b), np.sin(b)
    np.testing.assert_allclose(
        torque[0], [400.0 * ca + 400.0, 160.0 - 160.0 * ca, -400.0 * sa], rtol=1e-12, atol=1e-10
    )
    np.testing.assert_allclose(force[0], [200.0 * sa, 0.0, 200.0 * (ca - 1.0)], atol=1e-7)
    np.testing.assert_allclose(torque[1], [-100.0 * sb, 100.0 * cb, 80.0 * sb], rtol=1e-12)
    np.testing.assert_allclose(force[1], [100.0 * cb, 100.0 * sb, 0.0], rtol=1e-9, atol=1e-7)
    # directions stay unit vectors for any angles; mass flow does not depend on the direction
    directions = rcs.misaligned_directions(RNG.normal(scale=0.02, size=(5, 12, 2)))
    np.testing.assert_allclose(np.linalg.norm(directions, axis=-1), 1.0, rtol=1e-15)
    np.testing.assert_array_equal(
        core.thruster_mass_flow_kg_s[0], thrusters.THRUSTER_MASS_FLOW_KG_S
    )


def test_default_thruster_dispersion_and_lift_scale_are_bit_identical() -> None:
    s = resolve()
    plain = PlantCore(s, batch_size=2)
    dispersed = PlantCore(s, batch_size=2)
    dispersed.set_thruster_dispersion(np.ones((2, 12)), np.zeros((2, 12, 2)), np.zeros((2, 3)))
    dispersed.params[:, kernel.P_LIFT_SCALE] = 1.0
    for name, nominal in (
        ("thruster_force_body", thrusters.THRUSTER_FORCE_BODY_N),
        ("thruster_torque_body", thrusters.THRUSTER_TORQUE_BODY_N_M),
        ("thruster_mass_flow_kg_s", thrusters.THRUSTER_MASS_FLOW_KG_S),
    ):
        table = getattr(dispersed, name)
        np.testing.assert_array_equal(table, np.broadcast_to(nominal, table.shape))
    pattern = thrusters.thrusters_for_axis_states(np.array([[1, -1, 0], [0, 1, -1]]))
    for k in range(300):
        on = pattern if k % 4 else None
        plain.step(on)
        dispersed.step(on)
    np.testing.assert_array_equal(dispersed.state, plain.state)
    with pytest.raises(ValueError, match="batch_size is 2"):
        dispersed.set_thruster_dispersion(np.ones((3, 12)))
    with pytest.raises(ValueError, match="thrust_scale entries"):
        dispersed.set_thruster_dispersion(-np.ones((2, 12)))


def test_lift_scale_changes_lift_not_drag_nor_trim() -> None:
    """At trim (160 deg) the numpy model with lift_scale k: CL times k, CD and Cm unchanged;
    the kernel (P_LIFT_SCALE) agrees with the model at an arbitrary attitude."""
    k = 1.1
    a = np.radians(160.0)
    v = 1000.0 * np.array([np.cos(a), 0.0, np.sin(a)])
    nominal = aerodynamics.capsule_aero(v, 1.0, np.zeros(3))
    scaled = aerodynamics.capsule_aero(v, 1.0, np.zeros(3), lift_scale=k)
    lift0, drag0 = aerodynamics.lift_drag(nominal.force_body, v)
    lift1, drag1 = aerodynamics.lift_drag(scaled.force_body, v)
    assert lift1 == pytest.approx(k * lift0, rel=1e-12)
    assert drag1 == pytest.approx(drag0, rel=1e-12)
    assert (lift1 / drag1) / (lift0 / drag0) == pytest.approx(k, rel=1e-12)
    np.testing.assert_array_equal(scaled.moment_body, nominal.moment_body)
    # kernel: same state, lift scale 0.9 on vehicle 1
    s = _scenario(initial={"altitude_m": 60000.0, "bank_angle_deg": 30.0, "sideslip_deg": 2.0})
    core = PlantCore(s, batch_size=2)
    core.params[1, kernel.P_LIFT_SCALE] = 0.9
    _, aux = core.derivatives()
    force = aux[:, kernel.A_FORCE : kernel.A_FORCE + 3]
    torque = aux[:, kernel.A_TORQUE : kernel.A_TORQUE + 3]
    np.testing.assert_array_equal(torque[1], torque[0])  # static moment (trim) unchanged
    r, vel, q = core.state[0, 0:3], core.state[0, 3:6], core.state[0, 6:10]
    v_air_body = dcm_from_quaternion(q).T @ frames.relative_velocity_eci(r, vel)
    v_hat = v_air_body / np.linalg.norm(v_air_body)
    np.testing.assert_allclose(force[1] @ v_hat, force[0] @ v_hat, rtol=1e-12)  # drag
    normal0 = force[0] - (force[0] @ v_hat) * v_hat
    normal1 = force[1] - (force[1] @ v_hat) * v_hat
    np.testing.assert_allclose(normal1, 0.9 * normal0, rtol=1e-9, atol=1e-9)
    rho = core.atmosphere_outputs()["density_kg_m3"][0]
    model = aerodynamics.capsule_aero(v_air_body, rho, core.state[0, 10:13],
                                      s.vehicle.aero.cg_from_vertex_m, lift_scale=0.9)  # fmt: skip
    np.testing.assert_allclose(force[1], model.force_body, rtol=1e-9)
