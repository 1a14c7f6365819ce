"""Physical constants and ACRV vehicle defaults (SI units, radians).

Earth model: WGS-84 ellipsoid (NIMA TR8350.2). The zonal coefficient J2 = 1.08262668e-3 is the
un-normalised EGM96 / WGS-84 value (J2 = -sqrt(5) * C20_bar, C20_bar = -4.84166854896e-4); the
NESC check cases use the rounded 1.0826267e-3, a 2e-11 difference far below any test tolerance.

Vehicle defaults are the paper's ACRV (Apollo-shaped capsule, 4.5 m diameter, 6000 kg, inertia of
paper Eq. 45, RCS torque levels of Eq. 53-55) and the numbers adopted, with their sources, in
docs/design.md (Vehicle and aerodynamics, Heating and load factor, RCS).
"""

from __future__ import annotations

import math

# --- Earth (WGS-84) -------------------------------------------------------------------------
EARTH_EQUATORIAL_RADIUS_M: float = 6378137.0
EARTH_FLATTENING: float = 1.0 / 298.257223563
EARTH_POLAR_RADIUS_M: float = EARTH_EQUATORIAL_RADIUS_M * (1.0 - EARTH_FLATTENING)
EARTH_ECCENTRICITY_SQ: float = EARTH_FLATTENING * (2.0 - EARTH_FLATTENING)
EARTH_SECOND_ECCENTRICITY_SQ: float = EARTH_ECCENTRICITY_SQ / (1.0 - EARTH_ECCENTRICITY_SQ)
EARTH_GM_M3_S2: float = 3.986004418e14
EARTH_J2: float = 1.08262668e-3
EARTH_ROTATION_RATE_RAD_S: float = 7.292115e-5
STANDARD_GRAVITY_M_S2: float = 9.80665

# --- ACRV vehicle defaults ------------------------------------------------------------------
VEHICLE_MASS_KG: float = 6000.0
VEHICLE_DIAMETER_M: float = 4.5
VEHICLE_REFERENCE_AREA_M2: float = math.pi * (VEHICLE_DIAMETER_M / 2.0) ** 2
VEHICLE_REFERENCE_LENGTH_M: float = VEHICLE_DIAMETER_M
HEAT_SHIELD_RADIUS_M: float = 1.2 * VEHICLE_DIAMETER_M  # 5.4 m, also the Sutton-Graves nose radius
SHOULDER_RADIUS_M: float = 0.05 * VEHICLE_DIAMETER_M  # 0.225 m toroid
AFT_CONE_HALF_ANGLE_RAD: float = math.radians(33.0)
NEWTONIAN_CP_MAX: float = 1.84
# Paper Eq. 45, body axes (x symmetry axis toward the apex).
INERTIA_NOMINAL_KG_M2: tuple[float, float, float] = (8889.0, 12015.0, 12015.0)
# Paper Eq. 53-55 torque amplitudes E_x, E_y, E_z.
RCS_AXIS_TORQUE_N_M: tuple[float, float, float] = (800.0, 200.0, 400.0)
RCS_ISP_S: float = 225.0
# Sutton-Graves stagnation-point convective heating constant for air (NASA TR R-376), SI units.
SUTTON_GRAVES_K: float = 1.7415e-4
