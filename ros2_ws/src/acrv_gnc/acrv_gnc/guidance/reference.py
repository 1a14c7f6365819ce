"""The precomputed minimum-heat-load reference entry (data file made by acrv_sim.models.trajectory_design).

File: ``acrv_gnc/guidance/data/reference_trajectory.npz`` (numpy only, ``allow_pickle=False``):

* histories against time (K samples, the design's 0.5 s grid plus the 7 km point): ``time_s``,
  ``altitude_m`` (geodetic), ``speed_relative_m_s``, ``flight_path_angle_rad``, ``heading_rad``,
  ``latitude_rad``/``longitude_rad`` (geodetic), ``range_to_go_m``, ``crossrange_m``,
  ``bank_angle_rad`` (signed, flown), ``bank_magnitude_rad`` (the smooth |sigma|(e) profile),
  ``drag_acceleration_m_s2``, ``load_factor``, ``heat_flux_w_m2``, ``dynamic_pressure_pa``,
  ``energy_j_kg``, ``lq_a`` (K, 4, 4), ``lq_b`` (K, 4), ``lq_gains`` (K, 4);
* the same quantities against the scheduling variable: ``by_energy_*`` on a strictly decreasing
  subsequence of the energy E = V^2/2 - mu/r (J/kg);
* ``metadata_json``: settings (entry state, target, limits, parameterisation), the LQ weights the
  stored gains were computed with, and the optimisation results (active constraints).
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

FloatArray = NDArray[np.float64]

DEFAULT_REFERENCE_PATH = Path(__file__).resolve().parent / "data" / "reference_trajectory.npz"
FORMAT_VERSION = 1

# Columns of the energy-indexed lookup table, in order.
_TABLE_COLUMNS = (
    "altitude_m",
    "speed_relative_m_s",
    "flight_path_angle_rad",
    "range_to_go_m",
    "bank_magnitude_rad",
    "drag_acceleration_m_s2",
    "time_s",
)
_REQUIRED = (
    "time_s",
    "altitude_m",
    "speed_relative_m_s",
    "flight_path_angle_rad",
    "heading_rad",
    "latitude_rad",
    "longitude_rad",
    "range_to_go_m",
    "bank_angle_rad",
    "bank_magnitude_rad",
    "drag_acceleration_m_s2",
    "energy_j_kg",
    "load_factor",
    "lq_a",
    "lq_b",
    "lq_gains",
    "energy_table_index",
)


@dataclass
class ReferenceAtEnergy:
    """Reference values interpolated at the vehicles' energies, shape (N,) (gains (N, 4))."""

    altitude_m: FloatArray
    speed_relative_m_s: FloatArray
    flight_path_angle_rad: FloatArray
    range_to_go_m: FloatArray
    bank_magnitude_rad: FloatArray
    drag_acceleration_m_s2: FloatArray
    time_s: FloatArray
    gains: FloatArray

    @property
    def state(self) -> FloatArray:
        """(N, 4) reference state (h, V, gamma, s)."""
        return np.stack(
            [
                self.altitude_m,
                self.speed_relative_m_s,
                self.flight_path_angle_rad,
                self.range_to_go_m,
            ],
            axis=-1,
        )


class ReferenceTrajectory:
    """Reference histories plus an energy-scheduled lookup (linear interpolation, end values held)."""

    def __init__(
        self, arrays: dict[str, FloatArray], metadata: dict[str, Any], path: Path | None = None
    ):
        missing = [k for k in _REQUIRED if k not in arrays]
        if missing:
            raise ValueError(f"reference trajectory {path}: missing arrays {missing}")
        version = metadata.get("format_version")
        if version != FORMAT_VERSION:
            raise ValueError(
                f"reference trajectory {path}: format_version {version!r}, this code reads {FORMAT_VERSION}"
            )
        self.arrays = arrays
        self.metadata = metadata
        self.path = path
        idx = np.asarray(arrays["energy_table_index"], dtype=np.intp)
        energy = np.asarray(arrays["energy_j_kg"])[idx]
        if np.any(np.diff(energy) >= 0.0):
            raise ValueError(
                f"reference trajectory {path}: energy table is not strictly decreasing"
            )
        self._table_index = idx
        # Increasing abscissa -E for the lookup.
        self._abscissa = -energy
        self._columns = np.column_stack([np.asarray(arrays[k])[idx] for k in _TABLE_COLUMNS])
        self.set_gains(np.asarray(arrays["lq_gains"]))

    @classmethod
    def load(cls, path: Path | str | None = None) -> ReferenceTrajectory:
        """Load the npz (default: the package's data/reference_trajectory.npz)."""
        p = Path(path) if path is not None else DEFAULT_REFERENCE_PATH
        if not p.exists():
            raise FileNotFoundError(
                f"reference trajectory {p} not found; make it with ./acrv design-trajectory"
            )
        with np.load(p, allow_pickle=False) as data:
            arrays = {k: np.asarray(data[k]) for k in data.files if k != "metadata_json"}
            metadata = json.loads(str(data["metadata_json"]))
        return cls(arrays, metadata, p)

    def __getattr__(self, name: str) -> FloatArray:
        arrays: dict[str, FloatArray] = self.__dict__.get("arrays", {})
        if name in arrays:
            return arrays[name]
        raise AttributeError(name)

    # -- settings carried in the metadata -----------------------------------------------------------
    @property
    def settings(self) -> dict[str, Any]:
        return dict(self.metadata["settings"])

    @property
    def target_latitude_rad(self) -> float:
        return float(np.radians(self.metadata["settings"]["target_latitude_deg"]))

    @property
    def target_longitude_rad(self) -> float:
        return float(np.radians(self.metadata["settings"]["target_longitude_deg"]))

    @property
    def gain_weights(self) -> dict[str, float]:
        """The LQ weights the stored gains were computed with."""
        return dict(self.metadata["guidance_weights"])

    def set_gains(self, gains_vs_time: ArrayLike) -> None:
        """Install LQ gains (K, 4) on the time samples (e.g. recomputed for other weights)."""
        g = np.asarray(gains_vs_time, dtype=float)
        if g.shape != (self.arrays["time_s"].size, 4):
            raise ValueError(
                f"gains must be (K, 4) = ({self.arrays['time_s'].size}, 4), got {g.shape}"
            )
        self._gains_table = g[self._table_index]
        self._lookup = np.column_stack([self._columns, self._gains_table])

    @property
    def peak_load_energy_j_kg(self) -> float:
        """Energy [J/kg] at the reference's peak load factor (end of the pre-peak phase)."""
        k = int(np.argmax(self.arrays["load_factor"]))
        return float(self.arrays["energy_j_kg"][k])

    @property
    def energy_range_j_kg(self) -> tuple[float, float]:
        """(entry, terminal) energy of the lookup table [J/kg]."""
        return float(-self._abscissa[0]), float(-self._abscissa[-1])

    def bank_cosine_schedule(self) -> tuple[FloatArray, FloatArray]:
        """(-E ascending (J/kg), cos of the reference bank magnitude there): the table at_energy
        interpolates, for onboard predictors."""
        return self._abscissa.copy(), np.cos(self._lookup[:, 4])

    def at_energy(self, energy_j_kg: ArrayLike) -> ReferenceAtEnergy:
        """Interpolate the table at energies (N,) [J/kg] (clamped to the table ends)."""
        x = -np.asarray(energy_j_kg, dtype=float)
        xp = self._abscissa
        j = np.clip(np.searchsorted(xp, x, side="right") - 1, 0, xp.size - 2)
        f = np.clip((x - xp[j]) / (xp[j + 1] - xp[j]), 0.0, 1.0)
        vals = self._lookup[j] + f[..., None] * (self._lookup[j + 1] - self._lookup[j])
        return ReferenceAtEnergy(
            altitude_m=vals[..., 0],
            speed_relative_m_s=vals[..., 1],
            flight_path_angle_rad=vals[..., 2],
            range_to_go_m=vals[..., 3],
            bank_magnitude_rad=vals[..., 4],
            drag_acceleration_m_s2=vals[..., 5],
            time_s=vals[..., 6],
            gains=vals[..., 7:11],
        )
