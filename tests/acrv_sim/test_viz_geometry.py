"""acrv_sim.recording.viz against geometry derived from first principles in this file.

The reference never imports acrv_gnc.frames or acrv_gnc.quaternion: the WGS-84 constants, the
ECI -> ECEF rotation, the geodetic <-> ECEF conversions, the NED axes, the quaternion -> matrix
formula and the paper Eq. 1 wind frame are typed here. The input states are made by the plant's
own output pass (PlantCore.outputs(), the VehicleState the bridge and viz.mcap decode), so the
product's geodetic fields go through the same code a run uses; the truth is what this file chose
when it built the state (a geodetic position, a geodetic-NED air velocity, an attitude).

Conventions read from the docs, numbers typed here:
* docs/conventions.md: ECEF = Rz(omega t) ECI, ECEF = ECI at t = 0 (no epoch angle), omega =
  7.292115e-5 rad/s (the WGS-84 / constants.py value, not 7.2921159e-5: over the t <= 2000 s used
  here the two differ by 2e-8 rad = 1e-6 deg, which the 1e-9 deg tolerance below would see).
* docs/conventions.md, acrv_gnc/quaternion.py docstring: q = (x, y, z, w), scalar last, the
  Hamilton body-to-inertial quaternion: R(q) maps body components to ECI components.
* Foxglove FrameTransform (docs.foxglove.dev/docs/sdk/schemas/frame-transform): the pose of the
  child frame in the parent, p_parent = R(rotation) p_child + translation, so the columns of
  R(rotation) are the child's axes in parent components. Quaternions are (x, y, z, w) Hamilton.
* viz.lift_direction_ned docstring: positive bank puts the lift to the right of the flight path
  (paper Eq. 1's sigma); conventions.md: Z_A of the wind frame is opposite the lift.

The foxglove message objects expose no fields to Python (only encode()), so the protobuf bytes
are read by a small wire-format reader (field numbers of the foxglove schemas, checked against the
SDK in test_the_protobuf_reader_reads_the_sdk_encoding).
"""

from __future__ import annotations

import math
import struct
from typing import Any

import numpy as np
import pytest

from acrv_sim.config.scenario import load_scenario
from acrv_sim.models.plant import PlantCore
from acrv_sim.recording import viz

# --- WGS-84 and Earth rotation, typed from the docs --------------------------------------------
A_M = 6378137.0
F = 1.0 / 298.257223563
E2 = F * (2.0 - F)
OMEGA_RAD_S = 7.292115e-5
DEG = math.pi / 180.0


def ecef_from_eci(t: float) -> np.ndarray:
    """Rz(omega t) as a passive rotation: components in ECI -> components in ECEF."""
    c, s = math.cos(OMEGA_RAD_S * t), math.sin(OMEGA_RAD_S * t)
    return np.array([[c, s, 0.0], [-s, c, 0.0], [0.0, 0.0, 1.0]])


def ecef_from_geodetic(lat: float, lon: float, h: float) -> np.ndarray:
    """Closed-form WGS-84 geodetic -> ECEF (the prime-vertical radius N)."""
    n = A_M / math.sqrt(1.0 - E2 * math.sin(lat) ** 2)
    return np.array(
        [
            (n + h) * math.cos(lat) * math.cos(lon),
            (n + h) * math.cos(lat) * math.sin(lon),
            (n * (1.0 - E2) + h) * math.sin(lat),
        ]
    )


def geodetic_from_ecef(r: np.ndarray) -> tuple[float, float, float]:
    """ECEF -> geodetic by the plain fixed-point iteration on latitude (not the product's
    Bowring passes): tan(lat) = z / (p (1 - e^2 N / (N + h))), iterated to convergence; the
    height by h = p cos(lat) + z sin(lat) - a sqrt(1 - e^2 sin^2 lat), well conditioned."""
    x, y, z = (float(c) for c in r)
    p = math.hypot(x, y)
    lat = math.atan2(z, p * (1.0 - E2))
    for _ in range(60):  # contraction factor ~ e^2 = 0.0067: 60 passes is far past convergence
        n = A_M / math.sqrt(1.0 - E2 * math.sin(lat) ** 2)
        h = p / math.cos(lat) - n
        new = math.atan2(z, p * (1.0 - E2 * n / (n + h)))
        if new == lat:
            break
        lat = new
    h = p * math.cos(lat) + z * math.sin(lat) - A_M * math.sqrt(1.0 - E2 * math.sin(lat) ** 2)
    return lat, math.atan2(y, x), h


def ned_axes_in_ecef(lat: float, lon: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The textbook north, east, down unit vectors of the geodetic NED frame, ECEF components."""
    sl, cl, so, co = math.sin(lat), math.cos(lat), math.sin(lon), math.cos(lon)
    north = np.array([-sl * co, -sl * so, cl])
    east = np.array([-so, co, 0.0])
    down = np.array([-cl * co, -cl * so, -sl])
    return north, east, down


def ned_from_ecef(lat: float, lon: float) -> np.ndarray:
    return np.vstack(ned_axes_in_ecef(lat, lon))


def rotation_from_quaternion(q: Any) -> np.ndarray:
    """Textbook Hamilton (x, y, z, w) unit quaternion -> rotation matrix R with v' = q v q*
    (for a parent-from-child / body-to-inertial quaternion: child components -> parent)."""
    x, y, z, w = (float(c) for c in q)
    n = math.sqrt(x * x + y * y + z * z + w * w)
    x, y, z, w = x / n, y / n, z / n, w / n
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
            [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
            [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
        ]
    )


def hamilton(p: np.ndarray, q: np.ndarray) -> np.ndarray:
    """Hamilton product p ⊗ q of (x, y, z, w) quaternions."""
    pv, pw, qv, qw = p[:3], p[3], q[:3], q[3]
    return np.append(pw * qv + qw * pv + np.cross(pv, qv), pw * qw - pv @ qv)


def quaternion_about(axis: np.ndarray, angle: float) -> np.ndarray:
    axis = np.asarray(axis, float) / np.linalg.norm(axis)
    return np.append(math.sin(angle / 2) * axis, math.cos(angle / 2))


def quaternion_turning(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """The shortest rotation taking direction a onto direction b (not antiparallel)."""
    a, b = a / np.linalg.norm(a), b / np.linalg.norm(b)
    return quaternion_about(np.cross(a, b), math.acos(float(np.clip(a @ b, -1.0, 1.0))))


def lift_paper_eq1(gamma: float, psi: float, sigma: float) -> np.ndarray:
    """Lift direction in the local NED frame: -Z_A of the wind frame, W = Rx(sigma) Ry(gamma)
    Rz(psi) (passive elementary rotations, heading psi from north toward east, gamma positive
    up), i.e. minus the third row of paper Eq. 1."""
    cs, ss, cg, sg, cp, sp = (math.cos(sigma), math.sin(sigma), math.cos(gamma), math.sin(gamma),
                              math.cos(psi), math.sin(psi))  # fmt: skip
    rz = np.array([[cp, sp, 0.0], [-sp, cp, 0.0], [0.0, 0.0, 1.0]])
    ry = np.array([[cg, 0.0, -sg], [0.0, 1.0, 0.0], [sg, 0.0, cg]])
    rx = np.array([[1.0, 0.0, 0.0], [0.0, cs, ss], [0.0, -ss, cs]])
    return -(rx @ ry @ rz)[2]


def ned_direction(gamma: float, psi: float) -> np.ndarray:
    return np.array([math.cos(gamma) * math.cos(psi), math.cos(gamma) * math.sin(psi), -math.sin(gamma)])  # fmt: skip


def wrap_deg(angle: float) -> float:
    return (angle + 180.0) % 360.0 - 180.0


# --- a protobuf wire-format reader of our own ---------------------------------------------------


def _varint(data: bytes, i: int) -> tuple[int, int]:
    value = shift = 0
    while True:
        byte = data[i]
        i += 1
        value |= (byte & 0x7F) << shift
        shift += 7
        if byte < 0x80:
            return value, i


def pb_fields(data: bytes) -> dict[int, list[Any]]:
    """field number -> values in order (doubles as float, LEN as bytes, varints as int)."""
    out: dict[int, list[Any]] = {}
    i = 0
    while i < len(data):
        key, i = _varint(data, i)
        field, wire = key >> 3, key & 7
        if wire == 0:
            value, i = _varint(data, i)
        elif wire == 1:
            (value,) = struct.unpack_from("<d", data, i)
            i += 8
        elif wire == 2:
            length, i = _varint(data, i)
            value = bytes(data[i : i + length])
            i += length
        elif wire == 5:
            (value,) = struct.unpack_from("<f", data, i)
            i += 4
        else:
            raise AssertionError(f"wire type {wire}")
        out.setdefault(field, []).append(value)
    return out


def _one(fields: dict[int, list[Any]], number: int, default: Any) -> Any:
    return fields.get(number, [default])[-1]  # proto3 leaves zero values out


def pb_doubles(data: bytes, count: int) -> np.ndarray:
    """Vector3 (x=1, y=2, z=3) or Quaternion (x=1, y=2, z=3, w=4) bytes as an array."""
    fields = pb_fields(data)
    return np.array([_one(fields, k, 0.0) for k in range(1, count + 1)])


def pb_text(fields: dict[int, list[Any]], number: int) -> str:
    return _one(fields, number, b"").decode()


# foxglove schema field numbers
FT_TIMESTAMP, FT_PARENT, FT_CHILD, FT_TRANSLATION, FT_ROTATION = 1, 2, 3, 4, 5
LF_LAT, LF_LON, LF_ALT, LF_TIMESTAMP, LF_FRAME = 1, 2, 3, 6, 7
SE_FRAME, SE_ID, SE_ARROWS, SE_CYLINDERS = 2, 3, 7, 10
POSE_POSITION, POSE_ORIENTATION = 1, 2
CYL_POSE, CYL_SIZE, CYL_BOTTOM, CYL_TOP = 1, 2, 3, 4


def decoded_transforms(message: Any) -> dict[tuple[str, str], tuple[np.ndarray, np.ndarray]]:
    """(parent, child) -> (translation, quaternion xyzw) of a foxglove.FrameTransforms."""
    out = {}
    for raw in pb_fields(message.encode()).get(1, []):
        f = pb_fields(raw)
        key = (pb_text(f, FT_PARENT), pb_text(f, FT_CHILD))
        out[key] = (
            pb_doubles(_one(f, FT_TRANSLATION, b""), 3),
            pb_doubles(_one(f, FT_ROTATION, b""), 4),
        )
    return out


def decoded_entities(message: Any) -> dict[str, dict[int, list[Any]]]:
    """id -> fields of each SceneEntity of a foxglove.SceneUpdate."""
    entities = [pb_fields(raw) for raw in pb_fields(message.encode()).get(2, [])]
    return {pb_text(e, SE_ID): e for e in entities}


def pose_of(fields: dict[int, list[Any]], number: int) -> tuple[np.ndarray, np.ndarray]:
    pose = pb_fields(_one(fields, number, b""))
    return (
        pb_doubles(_one(pose, POSE_POSITION, b""), 3),
        pb_doubles(_one(pose, POSE_ORIENTATION, b""), 4),
    )


def test_the_protobuf_reader_reads_the_sdk_encoding() -> None:
    """Guards the reader itself (a wrong field number would make every other test vacuous)."""
    from foxglove.messages import FrameTransform, FrameTransforms, LocationFix, Quaternion, Vector3

    ft = FrameTransform(
        parent_frame_id="p", child_frame_id="c",
        translation=Vector3(x=1.5, y=-2.5, z=3.5), rotation=Quaternion(x=0.1, y=0.0, z=0.3, w=0.4),
    )  # fmt: skip
    t, q = decoded_transforms(FrameTransforms(transforms=[ft]))[("p", "c")]
    np.testing.assert_array_equal(t, [1.5, -2.5, 3.5])
    np.testing.assert_array_equal(q, [0.1, 0.0, 0.3, 0.4])
    fix = pb_fields(LocationFix(latitude=1.25, longitude=-2.25, altitude=3.25).encode())
    assert [fix[LF_LAT][0], fix[LF_LON][0], fix[LF_ALT][0]] == [1.25, -2.25, 3.25]


# --- states made by the plant's own output pass -------------------------------------------------


@pytest.fixture(scope="module")
def core() -> PlantCore:
    return PlantCore(load_scenario())


#: (geodetic latitude deg, longitude deg, height m, time s, air-relative flight-path angle deg,
#:  heading deg, both in the geodetic NED frame): equator, 60 deg south, near the date line on
#:  either side, 120 km and 10 km, sim times giving omega t from 0 to 8.4 deg
PLACES = {
    "equator_120km": (0.0, 20.0, 120_000.0, 300.0, -1.5, 80.0),
    "south60_10km": (-60.0, -75.0, 10_000.0, 1234.5, -8.0, 200.0),
    "dateline_east": (15.0, 179.99, 120_000.0, 900.0, -2.0, 95.0),
    "dateline_west": (-33.0, -179.995, 60_000.0, 2000.25, -3.0, 270.0),
    "north45_t0": (45.0, 100.0, 80_000.0, 0.0, 0.5, 0.0),
}
SPEED_M_S = 7200.0


def make_state(
    core: PlantCore, place: tuple[float, ...], q: np.ndarray | None = None
) -> tuple[dict[str, Any], dict[str, Any]]:
    """(state as the viz functions get it, the truth it was built from). Without q, the body x
    axis points along the inertial velocity (turned by 30 deg about itself)."""
    lat_d, lon_d, h, t, gamma_d, psi_d = place
    lat, lon = lat_d * DEG, lon_d * DEG
    c_ie = ecef_from_eci(t).T  # ECI-from-ECEF
    r_ecef = ecef_from_geodetic(lat, lon, h)
    r_eci = c_ie @ r_ecef
    v_ned = SPEED_M_S * ned_direction(gamma_d * DEG, psi_d * DEG)  # air-relative, geodetic NED
    v_rel_eci = c_ie @ ned_from_ecef(lat, lon).T @ v_ned
    v_eci = v_rel_eci + np.cross([0.0, 0.0, OMEGA_RAD_S], r_eci)
    if q is None:
        along = quaternion_turning(np.array([1.0, 0.0, 0.0]), v_eci)
        q = hamilton(along, quaternion_about(np.array([1.0, 0.0, 0.0]), 30.0 * DEG))
    core.initial_time_s, core.step_index = t, 0
    core.state[0, 0:3], core.state[0, 3:6], core.state[0, 6:10] = r_eci, v_eci, q
    core.state[0, 10:13] = 0.0
    state = {name: values[0].copy() for name, values in core.outputs().items()}
    state["time_s"] = core.time_s
    ned_from_eci = ned_from_ecef(lat, lon) @ ecef_from_eci(t)
    truth = {
        "lat": lat, "lon": lon, "h": h, "t": t, "r_ecef": r_ecef, "r_eci": r_eci, "v_eci": v_eci,
        "v_ned": v_ned, "q": np.asarray(q, float), "ned_from_eci": ned_from_eci,
        "gamma": gamma_d * DEG, "psi": psi_d * DEG,
    }  # fmt: skip
    return state, truth


# --- 1. LocationFix -----------------------------------------------------------------------------

# Tolerances: the closed-form geodetic -> ECEF in double precision is good to ~1e-8 m at 6.5e6 m
# (a few ulps), i.e. ~1e-15 rad; the fixed-point inverse agrees with it to that level, and the
# product's three Bowring passes are exact to round-off at these heights (measured: 7e-15 deg,
# 2e-9 m). 1e-9 deg (0.1 mm on the ground) and 1e-6 m leave a factor > 100 over that, while a
# plausible bug is far outside: geocentric for geodetic latitude (0.19 deg at 45 deg), a missing
# or reversed Earth rotation (omega t up to 8.4 deg here), the 7.2921159e-5 rate (1e-6 deg at
# t = 2000 s), radians for degrees.
LAT_LON_TOL_DEG = 1e-9
ALT_TOL_M = 1e-6


@pytest.mark.parametrize("name", PLACES)
def test_location_fix_is_the_geodetic_position(core: PlantCore, name: str) -> None:
    # fails for: geocentric latitude, ECEF = Rz(-omega t) ECI or no Earth rotation, radians
    # instead of degrees, spherical-Earth altitude (|r| - a: kilometres off)
    state, truth = make_state(core, PLACES[name])
    # the reference's own inverse recovers the chosen geodetic point from the ECI position
    lat, lon, h = geodetic_from_ecef(ecef_from_eci(truth["t"]) @ truth["r_eci"])
    assert abs(lat - truth["lat"]) < 1e-14 and abs(lon - truth["lon"]) < 1e-14
    assert abs(h - truth["h"]) < 1e-7
    fix = pb_fields(viz.location(state).encode())
    fix_lat, fix_lon, fix_alt = (_one(fix, k, 0.0) for k in (LF_LAT, LF_LON, LF_ALT))
    assert abs(fix_lat - math.degrees(lat)) < LAT_LON_TOL_DEG
    assert abs(wrap_deg(fix_lon - math.degrees(lon))) < LAT_LON_TOL_DEG
    assert -180.0 <= fix_lon <= 180.0  # the Map panel wants a wrapped longitude
    assert abs(fix_alt - h) < ALT_TOL_M
    # stamped with the sim time
    stamp = pb_fields(_one(fix, LF_TIMESTAMP, b""))
    ns = _one(stamp, 1, 0) * 1_000_000_000 + _one(stamp, 2, 0)
    assert ns == round(truth["t"] * 1e9)


# --- 2. ECEF -> ned ------------------------------------------------------------------------------

# Rotation tolerance: a quaternion from a matrix and back is good to a few 1e-16; 1e-12 on unit
# vectors (6e-11 deg) is far above that and far below the bugs (transposed rotation: 90-180 deg;
# geocentric latitude: 3e-3 rad). Translation 1e-6 m: the same rotation of r as ours, round-off
# ~1e-9 m.
AXIS_TOL = 1e-12


@pytest.mark.parametrize("name", PLACES)
def test_ned_frame_sits_at_the_vehicle_with_textbook_axes(core: PlantCore, name: str) -> None:
    # fails for: the rotation given as ned-from-ECEF instead of ECEF-from-ned (child pose in
    # parent), a north-east-up or east-north-up frame, the translation left in ECI or not set
    state, truth = make_state(core, PLACES[name])
    frames = decoded_transforms(viz.transforms(state))
    translation, rotation = frames[("ecef", "ned")]
    np.testing.assert_allclose(translation, truth["r_ecef"], rtol=0, atol=1e-6)
    assert abs(np.linalg.norm(rotation) - 1.0) < 1e-12
    ecef_from_ned = rotation_from_quaternion(rotation)
    north, east, down = ned_axes_in_ecef(truth["lat"], truth["lon"])
    np.testing.assert_allclose(ecef_from_ned[:, 0], north, rtol=0, atol=AXIS_TOL)
    np.testing.assert_allclose(ecef_from_ned[:, 1], east, rtol=0, atol=AXIS_TOL)
    np.testing.assert_allclose(ecef_from_ned[:, 2], down, rtol=0, atol=AXIS_TOL)
    # down is the ellipsoid normal inward: it points at the Earth's side of the vehicle and,
    # off the equator, misses the centre by the geodetic-geocentric angle
    assert down @ truth["r_ecef"] < 0


# --- 3. ned -> body (and ned -> reference) ------------------------------------------------------


@pytest.mark.parametrize("name", PLACES)
def test_body_x_in_ned_is_along_the_velocity(core: PlantCore, name: str) -> None:
    # fails for: E = R(q)^T used where R(q) is meant (inertial-from-body vs body-from-inertial),
    # a scalar-first reading of (x, y, z, w), the ECEF rotation omitted from ned-from-ECI
    state, truth = make_state(core, PLACES[name])
    frames = decoded_transforms(viz.transforms(state))
    translation, rotation = frames[("ned", "body")]
    np.testing.assert_array_equal(translation, [0.0, 0.0, 0.0])
    ned_from_body = rotation_from_quaternion(rotation)
    v_inertial_ned = truth["ned_from_eci"] @ truth["v_eci"]
    np.testing.assert_allclose(
        ned_from_body[:, 0], v_inertial_ned / np.linalg.norm(v_inertial_ned), rtol=0, atol=1e-12
    )
    # and the whole attitude: ned-from-body = ned-from-ECI R(q)
    expected = truth["ned_from_eci"] @ rotation_from_quaternion(truth["q"])
    np.testing.assert_allclose(ned_from_body, expected, rtol=0, atol=1e-12)
    # no reference frame unless one is given
    assert set(frames) == {("ecef", "ned"), ("ned", "body")}


def test_a_roll_about_body_x_keeps_x_and_turns_y_onto_z(core: PlantCore) -> None:
    # fails for: the quaternion product taken in the wrong order (a roll about inertial x),
    # the transform's rotation inverted (the roll would turn y onto -z)
    place = PLACES["south60_10km"]
    state, truth = make_state(core, place)
    rolled_q = hamilton(truth["q"], quaternion_about(np.array([1.0, 0.0, 0.0]), 90.0 * DEG))
    rolled_state, _ = make_state(core, place, rolled_q)
    before = rotation_from_quaternion(decoded_transforms(viz.transforms(state))[("ned", "body")][1])
    after = rotation_from_quaternion(
        decoded_transforms(viz.transforms(rolled_state))[("ned", "body")][1]
    )
    np.testing.assert_allclose(after[:, 0], before[:, 0], rtol=0, atol=1e-12)
    np.testing.assert_allclose(after[:, 1], before[:, 2], rtol=0, atol=1e-12)
    np.testing.assert_allclose(after[:, 2], -before[:, 1], rtol=0, atol=1e-12)


def test_reference_frame_is_the_reference_attitude_in_ned(core: PlantCore) -> None:
    # fails for: the reference quaternion read with another convention than the plant's, or the
    # body attitude drawn in place of the reference
    state, truth = make_state(core, PLACES["dateline_east"])
    q_ref = quaternion_about(np.array([0.3, -0.5, 0.8]), 2.1)
    frames = decoded_transforms(viz.transforms(state, q_ref))
    translation, rotation = frames[("ned", "reference")]
    np.testing.assert_array_equal(translation, [0.0, 0.0, 0.0])
    expected = truth["ned_from_eci"] @ rotation_from_quaternion(q_ref)
    np.testing.assert_allclose(rotation_from_quaternion(rotation), expected, rtol=0, atol=1e-12)


# --- 4. lift_direction_ned ----------------------------------------------------------------------


@pytest.mark.parametrize("gamma_deg", [0.0, -2.0, -12.0, 5.0])
@pytest.mark.parametrize("psi_deg", [0.0, 37.0, 135.0, 250.0])
@pytest.mark.parametrize("bank_deg", [0.0, 60.0, 90.0, -90.0, -150.0, 180.0])
def test_lift_direction_is_paper_eq1(gamma_deg: float, psi_deg: float, bank_deg: float) -> None:
    # fails for: the bank sign reversed (lift to the left at +90 deg), lift-up taken as NED +z
    # (down), lift not made perpendicular to a climbing/descending velocity
    gamma, psi, sigma = gamma_deg * DEG, psi_deg * DEG, bank_deg * DEG
    u = ned_direction(gamma, psi)
    got = viz.lift_direction_ned(6543.0 * u, sigma)  # any speed: only the direction counts
    np.testing.assert_allclose(got, lift_paper_eq1(gamma, psi, sigma), rtol=0, atol=1e-12)
    assert abs(np.linalg.norm(got) - 1.0) < 1e-12 and abs(got @ u) < 1e-12
    right = np.cross([0.0, 0.0, 1.0], u)  # down x velocity: the horizontal right-hand side
    right /= np.linalg.norm(right)
    if bank_deg == 0.0:
        assert got[2] < -0.9  # up (negative down) for level-ish flight
    if bank_deg == 90.0:
        np.testing.assert_allclose(got, right, rtol=0, atol=1e-12)
    if bank_deg == -90.0:
        np.testing.assert_allclose(got, -right, rtol=0, atol=1e-12)


# --- 5. the capsule and its arrows ---------------------------------------------------------------


def arrow_direction(entity: dict[int, list[Any]]) -> np.ndarray:
    """The +x axis (ned) of an entity's only arrow: the arrow's pointing direction."""
    (arrow,) = entity[SE_ARROWS]
    position, orientation = pose_of(pb_fields(arrow), 1)
    np.testing.assert_array_equal(position, [0.0, 0.0, 0.0])  # from the centre of mass
    return rotation_from_quaternion(orientation)[:, 0]


@pytest.mark.parametrize("name", PLACES)
def test_velocity_arrow_is_the_air_relative_velocity_in_ned(core: PlantCore, name: str) -> None:
    # fails for: the inertial velocity drawn (v - omega x r forgotten: up to 3.7 deg off here),
    # omega x r added instead of subtracted, the arrow's quaternion inverted
    state, truth = make_state(core, PLACES[name])
    entities = decoded_entities(viz.capsule(state))
    velocity = entities["air_velocity"]
    assert pb_text(velocity, SE_FRAME) == "ned"
    expected = truth["v_ned"] / np.linalg.norm(truth["v_ned"])
    np.testing.assert_allclose(arrow_direction(velocity), expected, rtol=0, atol=1e-9)
    # the lift arrow: the state's bank angle applied to that velocity by paper Eq. 1
    lift = entities["lift"]
    assert pb_text(lift, SE_FRAME) == "ned"
    want = lift_paper_eq1(truth["gamma"], truth["psi"], float(state["bank_angle_rad"]))
    np.testing.assert_allclose(arrow_direction(lift), want, rtol=0, atol=1e-9)


def test_capsule_shape_is_along_body_x_narrowing_toward_the_apex(core: PlantCore) -> None:
    # fails for: the cylinders left along body z, the cone pointing the heat shield's way
    state, _ = make_state(core, PLACES["equator_120km"])
    capsule = decoded_entities(viz.capsule(state))["capsule"]
    assert pb_text(capsule, SE_FRAME) == "body"
    shield, cone = (pb_fields(raw) for raw in capsule[SE_CYLINDERS])
    for cylinder in (shield, cone):
        _, orientation = pose_of(cylinder, CYL_POSE)
        # a foxglove cylinder's axis is its local z (bottom face at -z, top at +z)
        np.testing.assert_allclose(
            rotation_from_quaternion(orientation)[:, 2], [1.0, 0.0, 0.0], rtol=0, atol=1e-12
        )
    cone_position, _ = pose_of(cone, CYL_POSE)
    assert cone_position[0] > 0.0  # the aft cone sits on the apex (+x) side of the shield
    assert _one(cone, CYL_TOP, 0.0) < _one(cone, CYL_BOTTOM, 0.0)  # narrowing toward +x
