"""The plant kernel flies every model configuration bit for bit as the reference commit did.

A regression reference, not a physics check (the physics is checked against the numpy models,
the closed forms and the NESC cases elsewhere): tests/acrv_sim/data/plant_kernel_golden.npz holds
the states, derivatives, diagnostics, outputs and mass properties of a few RK4 steps of a
dispersed batch in each configuration of CASES, written by this module (``--write``) on commit
85f5e87 (main before the kernel's speed work). Speed work on models/kernel.py must leave every
bit of them unchanged, on the serial and on the parallel kernel alike.

    ./acrv env -- python tests/acrv_sim/test_plant_kernel_golden.py --write   # new reference
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest

from acrv_gnc.constants import EARTH_ROTATION_RATE_RAD_S
from acrv_sim.config.scenario import load_scenario
from acrv_sim.models import kernel
from acrv_sim.models.atmosphere import DensityPerturbation
from acrv_sim.models.plant import VEHICLE_STATE_FIELDS, PlantCore

GOLDEN = Path(__file__).resolve().parent / "data" / "plant_kernel_golden.npz"
BATCH = 7
#: the plant part of config/earlier_world.yaml over config/nominal_entry.yaml: the base of every
#: configuration below (the nominal entry of the commit the reference was written on)
EARLIER_WORLD = {
    "vehicle.aero.model": "newtonian",
    "vehicle.aero.cg_from_vertex_m": "[1.1925, 0.0, 0.1449]",
    "vehicle.propellant.model": "fixed",
    "environment.atmosphere": "us76",
    "environment.wind.model": "constant",
}
#: configuration name -> scenario overrides (over EARLIER_WORLD)
CASES: dict[str, dict[str, str]] = {
    "defaults": {},
    "constant_aero": {"vehicle.aero.model": "constant", "vehicle.aero.lift_coefficient": "0.4"},
    "apollo": {"vehicle.aero.model": "apollo"},
    "exponential": {"environment.atmosphere": "exponential"},
    "nrlmsis": {"environment.atmosphere": "nrlmsis"},
    "constant_wind": {"environment.wind_ned_m_s": "[12.0, -7.0, 1.5]"},
    "no_wind_model": {"environment.wind.model": "none", "environment.wind_ned_m_s": "[3, 4, 0]"},
    "wind_profile": {"environment.wind.model": "profile", "environment.wind_ned_m_s": "[2, 1, 0]"},
    "tanks": {"vehicle.propellant.model": "tanks"},
    "point_mass": {"environment.gravity": "point_mass"},
    "no_gravity": {"environment.gravity": "none"},
    "continuous": {"vehicle.rcs.actuator": "continuous"},
    "rcs_off": {"vehicle.rcs.enabled": "false"},
    # The plant part of the default nominal entry (config/nominal_entry.yaml).
    "real_world": {
        "vehicle.aero.model": "apollo",
        "vehicle.aero.cg_from_vertex_m": "[1.19513, 0.0, 0.16948]",
        "vehicle.propellant.model": "tanks",
        "environment.atmosphere": "nrlmsis",
        "environment.date_utc": "2026-06-21T22:00:00",
        "environment.wind.model": "profile",
    },
}
# Altitude [m] and scale of the air-relative speed of the batch's vehicles: above and inside the tables,
# down to the ground, hypersonic to subsonic (the database's Mach ends held).
ALTITUDES_M = (160e3, 120e3, 80e3, 55e3, 30e3, 12e3, 300.0)
SPEED_SCALES = (1.0, 1.0, 0.9, 0.6, 0.25, 0.06, 0.006)


def _core(name: str, serial: bool) -> PlantCore:
    """A dispersed batch of BATCH vehicles of configuration `name` (same draws every call)."""
    core = PlantCore(load_scenario(overrides={**EARLIER_WORLD, **CASES[name]}), BATCH)
    rng = np.random.default_rng(20261223)
    r = core.state[:, 0:3]
    radius = np.linalg.norm(r[0])
    base_alt = core.outputs()["altitude_m"][0]
    for n in range(BATCH):
        r[n] *= (radius + ALTITUDES_M[n] - base_alt) / radius
    rotation = np.cross([0.0, 0.0, EARTH_ROTATION_RATE_RAD_S], r)
    relative = core.state[:, 3:6] - rotation
    core.state[:, 3:6] = rotation + relative * np.array(SPEED_SCALES)[:, None]
    core.state[:, 10:13] += rng.normal(size=(BATCH, 3)) * 0.05
    q = core.state[:, 6:10] + rng.normal(size=(BATCH, 4)) * 0.2
    core.state[:, 6:10] = q / np.linalg.norm(q, axis=1, keepdims=True)
    core.state[:, 13] -= rng.uniform(0.0, 1.2, BATCH) * core.params[:, kernel.P_PROPELLANT_LOADED]
    core.state[-1, 13] = core.initial_mass_kg[-1] + 5.0  # heavier than loaded: held
    core.params[:, kernel.P_AERO_FORCE_SCALE] *= rng.uniform(0.9, 1.1, BATCH)
    core.params[:, kernel.P_LIFT_SCALE] = rng.uniform(0.8, 1.2, BATCH)
    core.params[0, kernel.P_LIFT_SCALE] = 1.0
    core.params[:, kernel.P_AERO_DB_DRAW : kernel.P_AERO_DB_DRAW + 4] = rng.normal(size=(BATCH, 4))
    core.set_thruster_dispersion(
        rng.uniform(0.95, 1.05, (BATCH, 12)),
        rng.normal(size=(BATCH, 12, 2)) * 0.01,
        rng.normal(size=(BATCH, 3)) * 0.01,
    )
    core.set_density_perturbation(
        DensityPerturbation(5000.0, 20000.0, rng.uniform(0.8, 1.2, (BATCH, 7)))
    )
    if serial:
        core._kernel = kernel.rk4_steps_serial
    else:
        core._kernel = kernel.rk4_steps_parallel
    return core


def fly(name: str, serial: bool = True) -> dict[str, np.ndarray]:
    """States after 1, 2, 3 and 13 steps with changing masks (or torques), and derivatives,
    diagnostics, outputs and mass properties at the end."""
    core = _core(name, serial)
    rng = np.random.default_rng(7)
    record: dict[str, np.ndarray] = {}
    for k in range(3):
        on = rng.uniform(size=(BATCH, 12)) < 0.4
        torque = rng.normal(size=(BATCH, 3)) * 300.0
        core.step(on, torque)
        record[f"state_{k + 1}"] = core.state.copy()
    core.advance(10, on, torque)
    record["state_13"] = core.state.copy()
    dy, aux = core.derivatives()
    record["derivative"], record["aux"] = dy, aux
    out = core.outputs()
    for field in VEHICLE_STATE_FIELDS:
        record[f"out_{field}"] = out[field]
    for key, value in core.mass_properties().items():
        record[f"mass_{key}"] = value
    return {f"{name}/{key}": value for key, value in record.items()}


@pytest.fixture(scope="module")
def golden() -> dict[str, np.ndarray]:
    with np.load(GOLDEN) as data:
        return dict(data)


@pytest.mark.parametrize("serial", [True, False], ids=["serial", "parallel"])
@pytest.mark.parametrize("name", list(CASES))
def test_kernel_flies_the_reference_bits(
    golden: dict[str, np.ndarray], name: str, serial: bool
) -> None:
    flown = fly(name, serial)
    assert sorted(flown) == sorted(k for k in golden if k.startswith(f"{name}/"))
    for key, value in flown.items():
        reference = golden[key]
        assert value.shape == reference.shape, key
        # Bit for bit (NaN-free: checked), not to round-off.
        assert np.all(np.isfinite(reference)), key
        assert value.tobytes() == reference.tobytes(), key


def test_the_reference_spans_the_models() -> None:
    """The batch reaches the branches: tanks both fed and empty, the database's Mach ends."""
    core = _core("real_world", serial=True)
    used = core.initial_mass_kg - core.state[:, 13]
    loaded = core.params[0, kernel.P_PROPELLANT_LOADED]
    assert np.any(used > loaded) and np.any((used > 0) & (used < loaded)) and np.any(used < 0)
    mach = core.outputs()["mach"]
    db_mach = core.aero_db_mach[:, kernel.DB_MACH]
    assert mach.min() < db_mach[0]
    assert mach.max() > db_mach[-1]


if __name__ == "__main__":
    if sys.argv[1:] != ["--write"]:
        sys.exit("usage: python tests/acrv_sim/test_plant_kernel_golden.py --write")
    arrays: dict[str, np.ndarray] = {}
    for case in CASES:
        arrays.update(fly(case))
        parallel = fly(case, serial=False)
        assert all(parallel[k].tobytes() == v.tobytes() for k, v in arrays.items() if k in parallel)
    GOLDEN.parent.mkdir(exist_ok=True)
    np.savez_compressed(GOLDEN, **arrays)  # type: ignore[arg-type]  # numpy stubs type **kwds as allow_pickle
    print(f"wrote {GOLDEN} ({len(arrays)} arrays)")
