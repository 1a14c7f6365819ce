"""3-DOF point-mass model: trim aero, energy balance, batch equality, Sutton-Graves, entry state."""

from __future__ import annotations

import math

import numpy as np
import pytest

from acrv_gnc.frames import flight_path_state
from acrv_sim.models.gravity import gravity_potential
from acrv_sim.models.point_mass import (
    PointMassModel,
    PointMassVehicle,
    entry_state_eci,
    simulate,
    trim_coefficients,
)


def _entry() -> tuple[np.ndarray, np.ndarray]:
    return entry_state_eci(
        math.radians(-5.0),
        math.radians(-160.0),
        120e3,
        7870.0,
        math.radians(-2.0),
        math.radians(60.0),
    )


def test_trim_coefficients_match_design_notes() -> None:
    cl, cd = trim_coefficients(math.radians(160.0))
    assert cl == pytest.approx(0.415, abs=0.003)
    assert cd == pytest.approx(1.369, abs=0.003)
    assert cl / cd == pytest.approx(0.303, abs=0.003)


def test_entry_state_round_trip() -> None:
    r, v = entry_state_eci(0.1, 0.2, 120e3, 7800.0, -0.03, 1.0, velocity_reference="relative")
    speed, gamma, psi = flight_path_state(r, v)
    assert speed == pytest.approx(7800.0)
    assert gamma == pytest.approx(-0.03, abs=1e-12)
    assert psi == pytest.approx(1.0, abs=1e-12)
    with pytest.raises(ValueError, match="velocity_reference"):
        entry_state_eci(0.1, 0.2, 120e3, 7800.0, -0.03, 1.0, velocity_reference="wind")


def test_vacuum_energy_conserved() -> None:
    # density 0 (scale ~0): inertial energy with the J2 potential is conserved by RK4 to ~1e-9
    model = PointMassModel(PointMassVehicle(density_scale=1e-30))
    r, v = _entry()
    r = np.asarray(r)[None]
    v = np.asarray(v)[None]
    e0 = 0.5 * np.sum(v**2) - gravity_potential(r)[0]
    for _ in range(100):
        r, v, _ = model.rk4_step(r, v, np.zeros(1), 1.0)
    e1 = 0.5 * np.sum(v**2) - gravity_potential(r)[0]
    assert abs(e1 - e0) / abs(e0) < 1e-9


def test_outputs_and_lift_direction() -> None:
    model = PointMassModel(batch_size=3)
    r, v = _entry()
    r = np.broadcast_to(r, (3, 3)) * (6378137.0 + 60e3) / np.linalg.norm(r)
    v = np.broadcast_to(v, (3, 3))
    _, out = model.evaluate(r, v, np.radians([0.0, 90.0, -90.0]))
    rho = out.density_kg_m3[0]
    assert out.heat_flux_w_m2[0] == pytest.approx(
        1.7415e-4 * math.sqrt(rho / 5.4) * out.speed_relative_m_s[0] ** 3
    )
    assert np.allclose(out.load_factor, out.load_factor[0])
    # +90 deg bank turns right, -90 deg left: lateral accelerations opposite
    lateral = out.aero_acceleration_eci[1] - out.aero_acceleration_eci[2]
    right = np.cross(v[0] - np.cross([0, 0, 7.292115e-5], r[0]), r[0])
    assert np.dot(lateral, right) > 0.0


def test_batch_equals_single_and_terminal_interpolation() -> None:
    r, v = _entry()
    law3 = lambda t, r, v, o: np.radians([40.0, 60.0, 40.0])  # noqa: E731
    tr = simulate(PointMassModel(batch_size=3), r, v, law3, dt_s=1.0)
    tr1 = simulate(
        PointMassModel(batch_size=1), r, v, lambda t, r, v, o: np.radians([40.0]), dt_s=1.0
    )
    assert tr.terminal_time_s[0] == tr.terminal_time_s[2]
    assert tr.terminal_time_s[0] == pytest.approx(tr1.terminal_time_s[0], abs=1e-9)
    assert tr.heat_load_j_m2[0] == pytest.approx(tr1.heat_load_j_m2[0], rel=1e-12)
    from acrv_gnc.frames import ecef_to_geodetic

    _, _, alt = ecef_to_geodetic(tr.terminal_position_eci)
    np.testing.assert_allclose(alt, 7000.0, atol=2.0)


def test_vehicle_validation() -> None:
    with pytest.raises(ValueError, match="density_scale"):
        PointMassModel(PointMassVehicle(density_scale=-1.0))
    with pytest.raises(ValueError, match="batch_size"):
        PointMassModel(batch_size=0)
