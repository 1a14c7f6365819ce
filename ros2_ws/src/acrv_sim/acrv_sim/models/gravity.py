"""Gravity: point mass plus the J2 zonal term in ECI (Z toward the north pole), batch-capable.

a = -GM r / |r|^3 [1 + 3/2 J2 (a_e/|r|)^2 (1 - 5 z^2/|r|^2)]   (x, y components)
a_z = -GM z / |r|^3 [1 + 3/2 J2 (a_e/|r|)^2 (3 - 5 z^2/|r|^2)]
(the gradient of U = GM/r [1 - J2 (a_e/r)^2 P2(z/r)]). The J2 axis is the ECI Z axis, which is
the Earth's rotation axis, so no Earth rotation angle is needed.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from acrv_gnc.constants import EARTH_EQUATORIAL_RADIUS_M, EARTH_GM_M3_S2, EARTH_J2


def gravity_acceleration_eci(
    r_eci: ArrayLike,
    gm: float = EARTH_GM_M3_S2,
    j2: float = EARTH_J2,
    equatorial_radius_m: float = EARTH_EQUATORIAL_RADIUS_M,
) -> NDArray[np.float64]:
    """Gravitational acceleration [m/s^2] at ECI position r_eci [m], shape (3,) or (N, 3)."""
    r = np.asarray(r_eci, dtype=float)
    r2 = np.einsum("...i,...i->...", r, r)
    radius = np.sqrt(r2)
    z2_over_r2 = r[..., 2] ** 2 / r2
    j2_term = 1.5 * j2 * equatorial_radius_m**2 / r2
    base = -gm / (r2 * radius)
    out = np.empty_like(r)
    horizontal = base * (1.0 + j2_term * (1.0 - 5.0 * z2_over_r2))
    out[..., 0] = horizontal * r[..., 0]
    out[..., 1] = horizontal * r[..., 1]
    out[..., 2] = base * (1.0 + j2_term * (3.0 - 5.0 * z2_over_r2)) * r[..., 2]
    return out


def gravity_potential(
    r_eci: ArrayLike,
    gm: float = EARTH_GM_M3_S2,
    j2: float = EARTH_J2,
    equatorial_radius_m: float = EARTH_EQUATORIAL_RADIUS_M,
) -> NDArray[np.float64]:
    """Gravitational potential U [m^2/s^2] (positive, a = grad U), for energy checks."""
    r = np.asarray(r_eci, dtype=float)
    radius = np.linalg.norm(r, axis=-1)
    sin_phi = r[..., 2] / radius
    p2 = 0.5 * (3.0 * sin_phi**2 - 1.0)
    return gm / radius * (1.0 - j2 * (equatorial_radius_m / radius) ** 2 * p2)
