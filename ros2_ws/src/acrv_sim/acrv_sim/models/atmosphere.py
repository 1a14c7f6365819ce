"""Atmosphere: U.S. Standard Atmosphere 1976 table (0-200 km) or exponential, batch-capable.

The table ``data/us76_table.csv`` (made offline by ``data/make_us76_table.py`` from the
``ussa1976`` package) is sampled every 200 m of geometric altitude; between samples ln(density),
ln(pressure), temperature and speed of sound are interpolated linearly, which reproduces the
ussa1976 values to 0.05 % (worst case, at layer breaks; checked on a 10 m grid). Outside the table the end intervals are extrapolated linearly (in the log for
density and pressure), i.e. exponentially with the local scale height.

The atmosphere co-rotates with the Earth; an optional constant wind is given in the local
geocentric north-east-down frame (default zero). Density can be multiplied per vehicle by an
altitude-dependent perturbation profile (:class:`DensityPerturbation`), the hook for dispersions.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path
from typing import NamedTuple

import numpy as np
from numpy.typing import ArrayLike, NDArray

FloatArray = NDArray[np.float64]

TABLE_PATH = Path(__file__).with_name("data") / "us76_table.csv"
SEA_LEVEL_DENSITY_KG_M3 = 1.225
DEFAULT_SCALE_HEIGHT_M = 7200.0


@dataclass(frozen=True)
class AtmosphereTable:
    """Uniform-altitude US76 table: columns sampled at altitude_start_m + k * altitude_step_m."""

    altitude_start_m: float
    altitude_step_m: float
    temperature_k: FloatArray
    log_pressure: FloatArray
    log_density: FloatArray
    speed_of_sound_m_s: FloatArray

    @property
    def altitude_m(self) -> FloatArray:
        return self.altitude_start_m + self.altitude_step_m * np.arange(
            self.log_density.size, dtype=np.float64
        )


@lru_cache(maxsize=1)
def us76_table() -> AtmosphereTable:
    """Load the checked-in US76 table (cached)."""
    data = np.loadtxt(TABLE_PATH, delimiter=",", comments="#")
    altitude = data[:, 0]
    step = float(altitude[1] - altitude[0])
    if not np.allclose(np.diff(altitude), step):
        raise ValueError(f"{TABLE_PATH}: altitude grid must be uniform")
    return AtmosphereTable(
        altitude_start_m=float(altitude[0]),
        altitude_step_m=step,
        temperature_k=data[:, 1].copy(),
        log_pressure=np.log(data[:, 2]),
        log_density=data[:, 3].copy(),
        speed_of_sound_m_s=data[:, 4].copy(),
    )


class AtmosphereState(NamedTuple):
    """Atmospheric properties at a set of altitudes (arrays of the altitude's shape)."""

    density_kg_m3: FloatArray
    pressure_pa: FloatArray
    temperature_k: FloatArray
    speed_of_sound_m_s: FloatArray


def _table_interpolate(
    table: AtmosphereTable, altitude_m: FloatArray
) -> tuple[NDArray[np.intp], FloatArray]:
    """Index of the left sample (clamped to the end intervals) and the (unclamped) fraction."""
    position = (altitude_m - table.altitude_start_m) / table.altitude_step_m
    index = np.clip(np.floor(position), 0, table.log_density.size - 2).astype(np.intp)
    return index, position - index


def us76(altitude_m: ArrayLike) -> AtmosphereState:
    """US Standard Atmosphere 1976 at geometric altitude [m] (any shape)."""
    table = us76_table()
    h = np.asarray(altitude_m, dtype=float)
    i, f = _table_interpolate(table, h)

    def lerp(column: FloatArray) -> FloatArray:
        return column[i] + f * (column[i + 1] - column[i])

    return AtmosphereState(
        density_kg_m3=np.exp(lerp(table.log_density)),
        pressure_pa=np.exp(lerp(table.log_pressure)),
        temperature_k=lerp(table.temperature_k),
        speed_of_sound_m_s=lerp(table.speed_of_sound_m_s),
    )


def exponential_density(
    altitude_m: ArrayLike,
    sea_level_density_kg_m3: float = SEA_LEVEL_DENSITY_KG_M3,
    scale_height_m: float = DEFAULT_SCALE_HEIGHT_M,
) -> FloatArray:
    """Exponential density model rho0 exp(-h / H) [kg/m^3]."""
    return sea_level_density_kg_m3 * np.exp(-np.asarray(altitude_m, dtype=float) / scale_height_m)


@dataclass(frozen=True)
class DensityPerturbation:
    """Per-vehicle multiplicative density profiles on a uniform altitude grid.

    ``factors[n, k]`` multiplies the density of vehicle n at altitude
    ``altitude_start_m + k * altitude_step_m``; linear interpolation in between, the end values
    are held outside the grid. A factor of 1 everywhere is the unperturbed atmosphere.
    """

    altitude_start_m: float
    altitude_step_m: float
    factors: FloatArray  # (N, K)

    def __post_init__(self) -> None:
        f = np.asarray(self.factors, dtype=float)
        if f.ndim != 2 or f.shape[1] < 2:
            raise ValueError(f"density perturbation factors must be (N, K>=2), got {f.shape}")
        if self.altitude_step_m <= 0.0:
            raise ValueError(f"altitude_step_m must be > 0, got {self.altitude_step_m}")
        if np.any(f <= 0.0):
            raise ValueError("density perturbation factors must be > 0")
        object.__setattr__(self, "factors", f)

    @classmethod
    def none(cls, batch_size: int) -> DensityPerturbation:
        """Unperturbed profiles (all ones) for batch_size vehicles."""
        return cls(0.0, 1.0e6, np.ones((batch_size, 2)))

    def factor(self, altitude_m: ArrayLike) -> FloatArray:
        """Density multiplier for each vehicle at altitude_m of shape (N,)."""
        h = np.asarray(altitude_m, dtype=float)
        k = self.factors.shape[1]
        position = np.clip((h - self.altitude_start_m) / self.altitude_step_m, 0.0, k - 1.0)
        i = np.minimum(np.floor(position).astype(np.intp), k - 2)
        f = position - i
        rows = np.arange(self.factors.shape[0])
        return self.factors[rows, i] + f * (self.factors[rows, i + 1] - self.factors[rows, i])


def density(
    altitude_m: ArrayLike,
    model: str = "us76",
    sea_level_density_kg_m3: float = SEA_LEVEL_DENSITY_KG_M3,
    scale_height_m: float = DEFAULT_SCALE_HEIGHT_M,
    perturbation: DensityPerturbation | None = None,
) -> FloatArray:
    """Density [kg/m^3] of the selected model ("us76" or "exponential"), optionally perturbed."""
    if model == "us76":
        rho = us76(altitude_m).density_kg_m3
    elif model == "exponential":
        rho = exponential_density(altitude_m, sea_level_density_kg_m3, scale_height_m)
    else:
        raise ValueError(f"atmosphere model must be 'us76' or 'exponential', got {model!r}")
    if perturbation is not None:
        rho = rho * perturbation.factor(altitude_m)
    return rho


def wind_eci(local_from_eci: ArrayLike, wind_ned_m_s: ArrayLike) -> FloatArray:
    """Constant local-NED wind [m/s] expressed in ECI, given the local-from-ECI matrix (N, 3, 3)."""
    return np.einsum("...ji,j->...i", np.asarray(local_from_eci), np.asarray(wind_ned_m_s))
