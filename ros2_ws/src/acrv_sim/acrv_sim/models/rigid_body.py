"""Rigid-body equations of the capsule (paper Eq. 5, 11-12) and translational motion in ECI.

* Rotation (Eq. 5): J w' + S(w) J w = M_t + M_a, J = J0 + Delta J, w body rates w.r.t. inertial
  in body axes, S(w) v = w x v (Eq. 6 with its third row corrected). J0 of Eq. 45.
* Attitude (Eq. 11-12): dq/dt = 1/2 Omega(q) w, q = (x, y, z, w) Hamilton body -> ECI.
* Translation: dr/dt = v, dv/dt = g(r) + R(q) (F_aero + F_thrust) / m, in ECI.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from acrv_gnc.constants import INERTIA_NOMINAL_KG_M2
from acrv_gnc.quaternion import dcm_from_quaternion, quaternion_derivative, skew

FloatArray = NDArray[np.float64]

INERTIA_NOMINAL: FloatArray = np.diag(INERTIA_NOMINAL_KG_M2)  # paper Eq. 45 [kg m^2]


def inertia_matrix(delta_inertia: ArrayLike | None = None) -> FloatArray:
    """J = J0 + Delta J [kg m^2] (paper Eq. 5, J0 of Eq. 45); Delta J (3, 3) or (N, 3, 3)."""
    if delta_inertia is None:
        return INERTIA_NOMINAL.copy()
    return INERTIA_NOMINAL + np.asarray(delta_inertia, dtype=float)


def angular_acceleration(
    inertia: ArrayLike, angular_velocity_body: ArrayLike, torque_body: ArrayLike
) -> FloatArray:
    """w' = J^-1 (M - S(w) J w) [rad/s^2] (paper Eq. 5), shapes (3,)/(N, 3), J (3, 3)/(N, 3, 3)."""
    J = np.asarray(inertia, dtype=float)
    w = np.asarray(angular_velocity_body, dtype=float)
    jw = np.einsum("...ij,...j->...i", J, w)
    rhs = np.asarray(torque_body, dtype=float) - np.einsum("...ij,...j->...i", skew(w), jw)
    return np.linalg.solve(J, rhs[..., None])[..., 0]


def attitude_rate(q: ArrayLike, angular_velocity_body: ArrayLike) -> FloatArray:
    """dq/dt = 1/2 Omega(q) w (paper Eq. 11-12), shape (..., 4)."""
    return quaternion_derivative(q, angular_velocity_body)


def translational_acceleration(
    gravity_eci: ArrayLike, q: ArrayLike, force_body: ArrayLike, mass_kg: ArrayLike
) -> FloatArray:
    """dv/dt = g + R(q) F_body / m [m/s^2] in ECI."""
    f_eci = np.einsum("...ij,...j->...i", dcm_from_quaternion(q), np.asarray(force_body))
    return np.asarray(gravity_eci) + f_eci / np.asarray(mass_kg, dtype=float)[..., None]


def rotational_kinetic_energy(inertia: ArrayLike, angular_velocity_body: ArrayLike) -> FloatArray:
    """T = 1/2 w . J w [J]."""
    w = np.asarray(angular_velocity_body, dtype=float)
    return 0.5 * np.einsum("...i,...ij,...j->...", w, np.asarray(inertia), w)


def angular_momentum_inertial(
    inertia: ArrayLike, angular_velocity_body: ArrayLike, q: ArrayLike
) -> FloatArray:
    """H = R(q) J w [kg m^2/s] in inertial axes (conserved without torque)."""
    h_body = np.einsum("...ij,...j->...i", np.asarray(inertia), np.asarray(angular_velocity_body))
    return np.einsum("...ij,...j->...i", dcm_from_quaternion(q), h_body)
