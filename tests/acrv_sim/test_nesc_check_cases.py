"""NASA NESC 6-DOF atmospheric check cases (NASA/TM-2015-218675) through the plant core.

Each case is configured through the scenario API (sphere: constant CD; brick: damping derivatives
only) and run by PlantCore from the CSV initial conditions. Two checks per quantity, at every
sample of the 30 s:

- inside the envelope of the reference simulators (min..max of the references at that time),
  widened only by a numerical floor (about 1 mm of position, `QUANTITIES`) and, where a case
  says why, by a stated allowance (`CASE_ALLOWANCES`);
- close to the references' median: within their largest spread (or the floor where there is a
  single reference).

The floors are tight enough that a 1e-5 change of GM or a 1 % change of J2 is refused
(`test_the_comparison_refuses_a_gravity_error`). ``pytest -s`` prints the worst error per
quantity.
"""

from __future__ import annotations

import csv
from pathlib import Path

import numpy as np
import pytest

from acrv_gnc import frames
from acrv_gnc.quaternion import dcm_from_quaternion, quaternion_from_dcm
from acrv_sim.config.scenario import resolve
from acrv_sim.models.plant import PlantCore

NESC_DIR = Path(__file__).resolve().parents[1] / "data" / "nesc"
SPHERE_MASS_KG = 14.5939029372
SPHERE_INERTIA = 4.880944613990913
SPHERE_AREA = 0.018241465452480003
BRICK_MASS_KG = 2.267961895
BRICK_INERTIA = (0.002568217, 0.008421012, 0.009754656)
FT = 0.3048

CASES = {
    "01": ("Atmos_01_DroppedSphere", "sphere", 0.0, 9144.0, (0.0, 0.0, 0.0), None),
    "02": ("Atmos_02_TumblingBrickNoDamping", "brick", None, 9144.0, (0, 0, 0), None),
    "03": ("Atmos_03_TumblingBrickWithDamping", "brick_damped", None, 9144.0, (0, 0, 0), None),
    "06": ("Atmos_06_SphereWithDrag", "sphere", 0.1, 9144.0, (0.0, 0.0, 0.0), None),
    "09": ("Atmos_09_EastwardCannonball", "sphere", 0.1, 0.0, (0.0, 1000 * FT, -1000 * FT), None),
    "10": ("Atmos_10_NorthwardCannonball", "sphere", 0.1, 0.0, (1000 * FT, 0.0, -1000 * FT), None),
}  # fmt: skip

# name: (CSV columns, numerical floor). Angles are compared modulo 2 pi. Floors: 1 mm of
# position (latitude/longitude 2e-10 rad = 1.3 mm), 0.1 mm/s, 2e-5 rad and 5e-6 rad/s of attitude
# (the brick cases integrate a tumbling body 30 s), 2e-5 kg/m^3 of density (0.0016 % at sea level:
# our tabulated US76 sits up to 1.3e-5 outside the references' atmospheres).
QUANTITIES = {
    "ecef_position_m": (["gePosition_m_X", "gePosition_m_Y", "gePosition_m_Z"], 1e-3),
    "ned_velocity_m_s": (["feVelocity_m_s_X", "feVelocity_m_s_Y", "feVelocity_m_s_Z"], 1e-4),
    "altitude_m": (["altitudeMsl_m"], 1e-3),
    "latitude_rad": (["latitude_rad"], 2e-10),
    "longitude_rad": (["longitude_rad"], 2e-10),
    "euler_rad": (["eulerAngle_rad_Yaw", "eulerAngle_rad_Pitch", "eulerAngle_rad_Roll"], 2e-5),
    "body_rate_rad_s": (
        [
            "bodyAngularRateWrtEi_rad_s_Roll",
            "bodyAngularRateWrtEi_rad_s_Pitch",
            "bodyAngularRateWrtEi_rad_s_Yaw",
        ],
        5e-6,
    ),
    "density_kg_m3": (["airDensity_kg_m3"], 2e-5),
}
#: case -> quantity -> allowance beyond the envelope, with its cause. The cannonballs (09, 10)
#: fly 30 s through sea-level air at up to 430 m/s, drag D/m up to 14 m/s^2: our density's
#: 1.3e-5 kg/m^3 (1e-5 relative) outside the references' envelope is worth up to
#: D/m x 1e-5 x t^2 / 2 = 6 cm of position and 4 mm/s of velocity over the flight; seen: 1.7 cm,
#: 0.6 mm/s, 2e-9 rad of longitude (1.3 cm).
_DRAG_ALLOWANCE = {
    "ecef_position_m": 0.02,
    "altitude_m": 0.02,
    "ned_velocity_m_s": 1e-3,
    "latitude_rad": 3e-9,
    "longitude_rad": 3e-9,
}
CASE_ALLOWANCES: dict[str, dict[str, float]] = {"09": _DRAG_ALLOWANCE, "10": _DRAG_ALLOWANCE}
SAMPLE_TIMES = np.round(np.arange(0.0, 30.0 + 1e-9, 0.1), 10)


def _load_references(folder: str) -> list[dict[str, np.ndarray]]:
    refs = []
    for path in sorted((NESC_DIR / folder).glob("*_si_units.csv")):
        with open(path, newline="") as stream:
            rows = list(csv.DictReader(stream))
        cols = {k: np.array([float(r[k]) for r in rows]) for k in rows[0]}
        refs.append({k: np.interp(SAMPLE_TIMES, cols["time"], v) for k, v in cols.items()})
    return refs


def _scenario_document(kind: str, cd: float | None, altitude: float, v_ned) -> dict:
    """Sphere/brick vehicle at (lat 0, lon 0) through the scenario API (attitude set later)."""
    v_ned = np.asarray(v_ned, dtype=float)
    speed = float(np.linalg.norm(v_ned))
    gamma = np.degrees(np.arctan2(-v_ned[2], np.hypot(v_ned[0], v_ned[1]))) if speed else 0.0
    heading = np.degrees(np.arctan2(v_ned[1], v_ned[0])) if speed else 0.0
    if kind == "sphere":
        vehicle = {
            "mass_kg": SPHERE_MASS_KG,
            "inertia_kg_m2": np.diag([SPHERE_INERTIA] * 3).tolist(),
            "reference_area_m2": SPHERE_AREA,
            "aero": {"model": "constant", "drag_coefficient": cd, "lift_coefficient": 0.0,
                     "damping_derivatives": [0.0, 0.0, 0.0]},
        }  # fmt: skip
    else:
        damped = kind == "brick_damped"
        vehicle = {
            "mass_kg": BRICK_MASS_KG,
            "inertia_kg_m2": np.diag(BRICK_INERTIA).tolist(),
            "reference_area_m2": 0.02064512,
            "aero": {
                "model": "constant",
                "drag_coefficient": 0.0,
                "lift_coefficient": 0.0,
                "damping_lengths_m": [0.1016, 0.2032, 0.1016],  # b, cbar, b
                "damping_derivatives": [-1.0, -1.0, -1.0] if damped else [0.0, 0.0, 0.0],
            },
        }
    vehicle["rcs"] = {"enabled": False}
    document = {
        "vehicle": vehicle,
        "environment": {"gravity": "j2", "atmosphere": "us76"},
        "initial": {
            "state_frame": "geodetic",
            "altitude_m": altitude,
            "latitude_deg": 0.0,
            "longitude_deg": 0.0,
            "speed_m_s": speed,
            "flight_path_angle_deg": float(gamma),
            "heading_deg": float(heading),
            "velocity_reference": "relative",
            "attitude": "quaternion",
            "quaternion": [0.0, 0.0, 0.0, 1.0],
        },
        "rates": {"plant_hz": 100.0},
    }
    return document


def _euler_ned(out: dict[str, np.ndarray], t: float) -> np.ndarray:
    r_ecef = frames.eci_to_ecef(out["position_eci"], t)
    lat, lon, _ = frames.ecef_to_geodetic(r_ecef)
    ned_from_body = (
        frames.ned_from_ecef_matrix(lat, lon)
        @ frames.eci_to_ecef_matrix(t)
        @ dcm_from_quaternion(out["orientation"])
    )
    b = np.swapaxes(ned_from_body, -1, -2)  # body_from_ned, 3-2-1 sequence
    yaw = np.arctan2(b[..., 0, 1], b[..., 0, 0])
    pitch = -np.arcsin(np.clip(b[..., 0, 2], -1.0, 1.0))
    roll = np.arctan2(b[..., 1, 2], b[..., 2, 2])
    return np.stack([yaw, pitch, roll], axis=-1)[0]


def _simulate(scenario: dict) -> dict[str, np.ndarray]:
    core = PlantCore(scenario, batch_size=1)
    steps_per_sample = 10
    series: dict[str, list[np.ndarray]] = {k: [] for k in QUANTITIES}
    for k in range(SAMPLE_TIMES.size):
        if k:
            core.advance(steps_per_sample)
        t = core.time_s
        out = core.outputs()
        r_ecef = frames.eci_to_ecef(out["position_eci"], t)[0]
        series["ecef_position_m"].append(r_ecef)
        series["ned_velocity_m_s"].append(
            frames.velocity_ned(out["position_eci"], out["velocity_eci"], t)[0]
        )
        series["altitude_m"].append(out["altitude_m"])
        series["latitude_rad"].append(out["latitude_rad"])
        series["longitude_rad"].append(out["longitude_rad"])
        series["euler_rad"].append(_euler_ned(out, t))
        series["body_rate_rad_s"].append(out["angular_velocity"][0])
        series["density_kg_m3"].append(core.atmosphere_outputs()["density_kg_m3"])
    return {k: np.array(v).reshape(SAMPLE_TIMES.size, -1) for k, v in series.items()}


def _wrap(x: np.ndarray) -> np.ndarray:
    return (x + np.pi) % (2 * np.pi) - np.pi


def _initial_attitude(ref: dict[str, np.ndarray]) -> tuple[list[float], list[float]]:
    """Quaternion (body -> ECI) and body rates from the first CSV row (Euler angles vs NED)."""
    yaw, pitch, roll = (float(ref[f"eulerAngle_rad_{k}"][0]) for k in ("Yaw", "Pitch", "Roll"))
    c, s_ = np.cos, np.sin
    r3 = np.array([[c(yaw), s_(yaw), 0], [-s_(yaw), c(yaw), 0], [0, 0, 1]])
    r2 = np.array([[c(pitch), 0, -s_(pitch)], [0, 1, 0], [s_(pitch), 0, c(pitch)]])
    r1 = np.array([[1, 0, 0], [0, c(roll), s_(roll)], [0, -s_(roll), c(roll)]])
    body_from_ned = r1 @ r2 @ r3
    eci_from_ned = np.array([[0.0, 0.0, -1.0], [0.0, 1.0, 0.0], [1.0, 0.0, 0.0]])  # (0, 0), t = 0
    q = quaternion_from_dcm(eci_from_ned @ body_from_ned.T)
    rates = [float(ref[f"bodyAngularRateWrtEi_rad_s_{k}"][0]) for k in ("Roll", "Pitch", "Yaw")]
    return (q / np.linalg.norm(q)).tolist(), rates


def _compare(
    name: str, ours: np.ndarray, refs: list[dict[str, np.ndarray]]
) -> tuple[float, float, float, int]:
    """(worst distance outside the reference envelope, worst |ours - median|, largest spread,
    number of references) of one quantity over the 30 s."""
    columns, _ = QUANTITIES[name]
    have = [r for r in refs if all(c in r for c in columns)]
    ref = np.stack([np.column_stack([r[c] for c in columns]) for r in have])  # (S, T, C)
    median = np.median(ref, axis=0)
    deviation = ref - median
    error = ours - median
    if name == "euler_rad":
        deviation, error = _wrap(deviation), _wrap(error)
        # Near pitch = +-90 deg yaw and roll are ill-defined: compare pitch only there.
        gimbal = np.abs(np.cos(median[:, 1])) < 0.05
        error[gimbal, 0] = 0.0
        error[gimbal, 2] = 0.0
    excess = np.maximum(error - deviation.max(axis=0), deviation.min(axis=0) - error)
    worst_excess = float(np.max(np.maximum(excess, 0.0)))
    worst = float(np.max(np.abs(error)))
    spread = float(np.max(deviation.max(axis=0) - deviation.min(axis=0)))
    return worst_excess, worst, spread, len(have)


def _fly_case(case: str) -> tuple[dict[str, np.ndarray], list[dict[str, np.ndarray]]]:
    folder, kind, cd, altitude, v_ned, _ = CASES[case]
    refs = _load_references(folder)
    document = _scenario_document(kind, cd, altitude, v_ned)
    q0, w0 = _initial_attitude(refs[0])
    document["initial"]["quaternion"] = q0
    document["initial"]["angular_velocity_body_rad_s"] = w0
    return _simulate(resolve(document)), refs


@pytest.mark.parametrize("case", sorted(CASES))
def test_nesc_case(case: str) -> None:
    kind = CASES[case][1]
    ours, refs = _fly_case(case)
    failures = []
    for name, (_, floor) in QUANTITIES.items():
        if name == "density_kg_m3" and kind != "sphere":
            continue
        allowed = floor + CASE_ALLOWANCES.get(case, {}).get(name, 0.0)
        worst_excess, worst, spread, count = _compare(name, ours[name], refs)
        print(
            f"NESC {case} {name:17s} worst |ours - median| {worst:.3e}  spread {spread:.3e}"
            f"  outside envelope {worst_excess:.3e} (allowed {allowed:.0e}, {count} refs)"
        )
        if worst_excess > allowed:
            failures.append(f"{name}: {worst_excess:.3e} outside the reference envelope")
        if worst > max(spread, allowed):
            failures.append(f"{name}: {worst:.3e} from the median, spread {spread:.3e}")
    assert not failures, f"NESC case {case}: " + "; ".join(failures)


@pytest.mark.parametrize(
    ("what", "extra_acceleration_m_s2"),
    [
        ("GM + 1e-5", 1e-5 * 9.814),  # the point-mass pull at the equator's surface
        ("J2 + 1 %", 0.01 * 1.5 * 1.08262668e-3 * 9.814),  # J2's extra pull there, x 1 %
    ],
)
def test_the_comparison_refuses_a_gravity_error(what: str, extra_acceleration_m_s2: float) -> None:
    """Case 01 (a sphere dropped from 9144 m, no drag) flown with gravity stronger by
    `extra_acceleration_m_s2` falls a t^2 / 2 further (4 cm after 30 s for GM + 1e-5): the
    altitude check must refuse it, while the true flight passes."""
    ours, refs = _fly_case("01")
    floor = QUANTITIES["altitude_m"][1]
    assert _compare("altitude_m", ours["altitude_m"], refs)[0] <= floor
    mutated = ours["altitude_m"] - 0.5 * extra_acceleration_m_s2 * SAMPLE_TIMES[:, None] ** 2
    assert _compare("altitude_m", mutated, refs)[0] > floor, what
