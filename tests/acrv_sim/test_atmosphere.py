"""Atmosphere table against published US Standard Atmosphere 1976 values (not our own table).

Below 86 km the reference is also recomputed from the standard's defining equations (geopotential
layers, lapse rates, hydrostatic pressure) as a second, independent check.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from acrv_sim.models import atmosphere

# Published U.S. Standard Atmosphere 1976 (NOAA-S/T 76-1562): layer bases of the lower
# atmosphere at geopotential heights 0, 11, 20, 32, 47, 51, 71 km' and 84.852 km' (= 86 km
# geometric), and the Table I values at 100, 120, 150 km geometric.
# key: geopotential km' (lower) or geometric km (upper); value: (T K, p Pa, rho kg/m^3).
R0 = 6356766.0
LOWER_PUBLISHED = {
    0.0: (288.15, 101325.0, 1.2250),
    11.0: (216.65, 22632.06, 0.36392),
    20.0: (216.65, 5474.889, 0.088035),
    32.0: (228.65, 868.0187, 0.013225),
    47.0: (270.65, 110.9063, 0.0014275),
    51.0: (270.65, 66.93887, 0.00086160),
    71.0: (214.65, 3.956420, 0.000064211),
    84.852: (186.87, 0.3733836, 6.958e-6),
}
US76_PUBLISHED = {R0 * h * 1e3 / (R0 - h * 1e3): v for h, v in LOWER_PUBLISHED.items()}
US76_PUBLISHED.update(
    {
        100000.0: (195.08, 3.2011e-2, 5.604e-7),
        120000.0: (360.00, 2.5382e-3, 2.222e-8),
        150000.0: (634.39, 4.5422e-4, 2.076e-9),
    }
)
# ussa1976 0.3.4 (which generated the table) solves the >86 km diffusion equations slightly
# differently from the 1976 tables: +0.8 %/+1.3 % (density/pressure) at 120 km and
# +1.6 %/+2.5 % at 150 km. Those two altitudes get the looser bound below; everything else 1 %.
TOLERANCE = {120000.0: (0.01, 0.015, 0.01), 150000.0: (0.01, 0.03, 0.02)}

# Defining constants of US76 below 86 km.
R_STAR = 8.31432
M0 = 28.9644e-3
G0 = 9.80665
LAYERS = [  # base geopotential height m', base temperature K, lapse K/m'
    (0.0, 288.15, -0.0065),
    (11000.0, 216.65, 0.0),
    (20000.0, 216.65, 0.001),
    (32000.0, 228.65, 0.0028),
    (47000.0, 270.65, 0.0),
    (51000.0, 270.65, -0.0028),
    (71000.0, 214.65, -0.002),
    (84852.0, 186.946, 0.0),
]


def _us76_lower(z_m: float) -> tuple[float, float, float]:
    """US76 defining equations (molecular temperature, pressure, density) below 86 km."""
    h = R0 * z_m / (R0 + z_m)
    p = 101325.0
    for k, (hb, tb, lapse) in enumerate(LAYERS):
        h_top = LAYERS[k + 1][0] if k + 1 < len(LAYERS) else math.inf
        dh = min(h, h_top) - hb
        if lapse == 0.0:
            p_next = p * math.exp(-G0 * M0 * dh / (R_STAR * tb))
        else:
            p_next = p * (tb / (tb + lapse * dh)) ** (G0 * M0 / (R_STAR * lapse))
        if h <= h_top:
            t_m = tb + lapse * dh
            return t_m, p_next, p_next * M0 / (R_STAR * t_m)
        p = p_next
    raise AssertionError("unreachable")


@pytest.mark.parametrize("altitude_m", sorted(US76_PUBLISHED))
def test_us76_against_published_tables(altitude_m: float) -> None:
    temperature, pressure, density = US76_PUBLISHED[altitude_m]
    tol_t, tol_p, tol_rho = TOLERANCE.get(round(altitude_m, 3), (0.01, 0.01, 0.01))
    state = atmosphere.us76(np.array([altitude_m]))
    assert state.temperature_k[0] == pytest.approx(temperature, rel=tol_t)
    assert state.pressure_pa[0] == pytest.approx(pressure, rel=tol_p)
    assert state.density_kg_m3[0] == pytest.approx(density, rel=tol_rho)


def test_us76_against_defining_equations() -> None:
    """Every 50 m from 0 to 80 km (between the table's nodes too): the table's interpolation is
    within 0.05 % of the defining equations, as docs/plant.md states."""
    for altitude_m in np.linspace(0.0, 80000.0, 1601):
        t_m, p, rho = _us76_lower(float(altitude_m))
        state = atmosphere.us76(altitude_m)
        assert float(state.pressure_pa) == pytest.approx(p, rel=5e-4)
        assert float(state.density_kg_m3) == pytest.approx(rho, rel=5e-4)
        assert float(state.temperature_k) == pytest.approx(t_m, rel=5e-4)  # T = T_M below 80 km
        assert float(state.speed_of_sound_m_s) == pytest.approx(
            math.sqrt(1.4 * R_STAR * t_m / M0), rel=5e-4
        )


def test_exponential_and_perturbation_hook() -> None:
    h = np.array([0.0, 7200.0, 14400.0])
    np.testing.assert_allclose(
        atmosphere.density(h, "exponential"), 1.225 * np.exp(-h / 7200.0), rtol=1e-14
    )
    pert = atmosphere.DensityPerturbation(
        0.0, 50000.0, np.array([[1.0, 1.1, 1.2], [1.0, 1.0, 1.0]])
    )
    np.testing.assert_allclose(pert.factor(np.array([75000.0, 75000.0])), [1.15, 1.0])
    np.testing.assert_allclose(pert.factor(np.array([-10.0, 2e5])), [1.0, 1.0])
    rho = atmosphere.density(np.array([75000.0, 75000.0]), perturbation=pert)
    assert rho[0] / rho[1] == pytest.approx(1.15)
    with pytest.raises(ValueError, match="must be 'us76' or 'exponential'"):
        atmosphere.density(h, "msis")
