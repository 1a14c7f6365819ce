"""Regression tests: the compiled (numba) fast paths of frames and the flight-software cores
against the previous numpy code.

``support.numpy_regression`` holds the numpy implementations as they were before the kernels.
They show that compiling changed no number; they are not independent truth (they share the
product's quaternion helpers and configs). The laws themselves are checked against the paper
and against physics elsewhere (test_attitude_control.py, test_attitude_control_derivatives.py,
test_reference.py, test_modulator.py, test_frames.py).
Every check runs for one vehicle with unbatched shapes ((3,), (4,), scalar time) and for a random
batch, and compares types, shapes, dtypes and values (round-off: 1e-12 relative, matrices and
other unit-scale quantities 1e-12 absolute). N identical vehicles must match one bit for bit.
"""

from __future__ import annotations

from dataclasses import fields
from typing import Any

import numpy as np
import pytest

from acrv_gnc import attitude_control, frames, modulator, navigation, reference
from support.numpy_regression import attitude_control as attitude_previous
from support.numpy_regression import frames as frames_previous
from support.numpy_regression import modulator as modulator_previous
from support.numpy_regression import navigation as navigation_previous
from support.numpy_regression import reference as reference_previous

RTOL = 1e-12
SHAPES = [(), (64,), (3, 5)]


def _same(fast: Any, slow: Any, name: str, atol: float = 0.0) -> None:
    """Same type, shape and dtype, values equal to round-off."""
    assert type(fast) is type(slow), f"{name}: {type(fast)} vs {type(slow)}"
    assert np.shape(fast) == np.shape(slow), f"{name}: {np.shape(fast)} vs {np.shape(slow)}"
    assert np.asarray(fast).dtype == np.asarray(slow).dtype, name
    if np.asarray(slow).dtype.kind in "biu":
        np.testing.assert_array_equal(fast, slow, err_msg=name)
    else:
        np.testing.assert_allclose(fast, slow, rtol=RTOL, atol=atol, err_msg=name)


def _same_tuple(fast: Any, slow: Any, name: str, atol: float = 0.0) -> None:
    fast_t = fast if isinstance(fast, tuple) else (fast,)
    slow_t = slow if isinstance(slow, tuple) else (slow,)
    assert len(fast_t) == len(slow_t)
    for i, (a, b) in enumerate(zip(fast_t, slow_t, strict=True)):
        _same(a, b, f"{name}[{i}]", atol)


def _state(rng: np.random.Generator, shape: tuple[int, ...]) -> tuple[np.ndarray, ...]:
    """Entry-like ECI positions [m] and velocities [m/s] of the given batch shape."""
    direction = rng.normal(size=(*shape, 3))
    r = direction / np.linalg.norm(direction, axis=-1, keepdims=True)
    r = r * rng.uniform(6.36e6, 6.6e6, size=(*shape, 1))
    v = rng.normal(size=(*shape, 3)) * 4.5e3
    return r, v


@pytest.mark.parametrize("shape", SHAPES)
def test_frames_kernels_match_numpy(shape: tuple[int, ...]) -> None:
    rng = np.random.default_rng(11)
    r, v = _state(rng, shape)
    t = rng.uniform(0.0, 2000.0, size=shape)
    angles = [rng.uniform(-np.pi, np.pi, size=shape) for _ in range(5)]
    angles[1] = rng.uniform(-0.5, 0.5, size=shape)
    ref_, fast = frames_previous, frames
    _same_tuple(fast.ecef_to_geodetic(r), ref_.ecef_to_geodetic(r), "ecef_to_geodetic")
    _same_tuple(
        fast.geodetic_from_eci(r, t),
        ref_.ecef_to_geodetic(ref_.eci_to_ecef(r, t)),
        "geodetic_from_eci",
    )
    _same(fast.local_from_eci_matrix(r), ref_.local_from_eci_matrix(r), "local_from_eci", 1e-15)
    _same_tuple(
        fast.flight_path_state(r, v, t), ref_.flight_path_state(r, v, t), "flight_path", 1e-15
    )
    E = ref_.body_from_eci_matrix(*angles, r)
    _same(fast.body_from_eci_matrix(*angles, r, t), E, "body_from_eci", 1e-14)
    _same_tuple(
        fast.aerodynamic_angles(E, r, v, t),
        ref_.aerodynamic_angles(E, r, v, t),
        "aero_angles",
        1e-14,
    )


def test_frames_kernels_broadcast_and_special_points() -> None:
    rng = np.random.default_rng(12)
    r, v = _state(rng, ())
    t = np.linspace(0.0, 900.0, 7)
    ref_, fast = frames_previous, frames
    _same_tuple(
        fast.geodetic_from_eci(r, t), ref_.ecef_to_geodetic(ref_.eci_to_ecef(r, t)), "geo b"
    )
    alpha = np.linspace(2.5, 3.0, 7)
    _same(
        fast.body_from_eci_matrix(alpha, 0.0, 0.3, 0.1, 0.2, r),
        ref_.body_from_eci_matrix(alpha, 0.0, 0.3, 0.1, 0.2, r),
        "body_from_eci scalar angles",
        1e-14,
    )
    _same(
        fast.body_from_eci_matrix(2.8, 0.01, 0.3, 0.1, 0.2, r),
        ref_.body_from_eci_matrix(2.8, 0.01, 0.3, 0.1, 0.2, r),
        "body_from_eci floats",
        1e-14,
    )
    # Poles and the Earth's axis: the p = 0 branch of the local frame, lon = 0.
    for point in ([0.0, 0.0, 6.4e6], [0.0, 0.0, -6.4e6], [1.0, 0.0, 0.0]):
        p = np.array(point)
        _same_tuple(fast.ecef_to_geodetic(p), ref_.ecef_to_geodetic(p), f"geodetic {point}", 1e-9)
        _same(fast.local_from_eci_matrix(p), ref_.local_from_eci_matrix(p), f"local {point}", 1e-15)
    # Lists are accepted like arrays.
    _same_tuple(
        fast.flight_path_state(list(r), list(v)), ref_.flight_path_state(r, v), "lists", 1e-15
    )


def test_frames_batch_of_identical_vehicles_is_bit_identical() -> None:
    rng = np.random.default_rng(13)
    r, v = _state(rng, ())
    rb, vb = np.tile(r, (1000, 1)), np.tile(v, (1000, 1))
    E = frames.body_from_eci_matrix(2.8, 0.0, 0.4, -0.02, 1.1, r)
    one = (
        *frames.geodetic_from_eci(r, 12.5),
        *frames.flight_path_state(r, v),
        *frames.aerodynamic_angles(E, r, v),
    )
    many = (
        *frames.geodetic_from_eci(rb, np.full(1000, 12.5)),
        *frames.flight_path_state(rb, vb),
        *frames.aerodynamic_angles(np.tile(E, (1000, 1, 1)), rb, vb),
    )
    for a, b in zip(one, many, strict=True):
        assert np.all(b == a)


# --- flight-software cores ------------------------------------------------------------------


def _batched(x: np.ndarray, shape: tuple[int, ...]) -> Any:
    return np.broadcast_to(x, (*shape, *x.shape)).copy() if shape else x


def _compare_outputs(fast: Any, slow: Any, atol: dict[str, float] | None = None) -> None:
    for f in fields(slow):
        _same(getattr(fast, f.name), getattr(slow, f.name), f.name, (atol or {}).get(f.name, 0.0))


@pytest.mark.parametrize("shape", [(), (32,)])
@pytest.mark.parametrize("errors", [False, True])
def test_navigation_matches_numpy(shape: tuple[int, ...], errors: bool) -> None:
    def run(mod: Any) -> list[Any]:
        kwargs: dict[str, Any] = {}
        if errors:
            kwargs = {
                "position": mod.ChannelErrorConfig(bias=3.0, white_sigma=2.0),
                "velocity": mod.ChannelErrorConfig(gauss_markov_sigma=0.1, gauss_markov_tau_s=5.0),
                "attitude": mod.ChannelErrorConfig(white_sigma=1e-3),
                "angular_velocity": mod.ChannelErrorConfig(bias=1e-4),
                "delay_steps": 2,
                "seed": 7,
            }
        core = mod.NavigationCore(mod.NavigationConfig(**kwargs))
        rng = np.random.default_rng(21)
        r, v = _state(rng, ())
        q = rng.normal(size=4)
        q /= np.linalg.norm(q)
        w = rng.normal(size=3) * 0.01
        out = []
        for k in range(8):
            t = 0.02 * k
            out.append(
                core.step(
                    _batched(r + v * t, shape),
                    _batched(v, shape),
                    _batched(q, shape),
                    _batched(w, shape),
                    np.full(shape, t) if shape else t,
                )
            )
        return out

    for fast, slow in zip(run(navigation), run(navigation_previous), strict=True):
        _compare_outputs(fast, slow, {"flight_path_angle_rad": 1e-15, "heading_rad": 1e-15})


def test_navigation_validity_flags() -> None:
    core, previous = navigation.NavigationCore(), navigation_previous.NavigationCore()
    r = np.array([[7e6, 0.0, 0.0], [0.0, 0.0, 0.0], [np.nan, 0.0, 0.0], [7e6, 0.0, 0.0]])
    v = np.array([[0.0, 7e3, 0.0]] * 4)
    q = np.array([[0.0, 0.0, 0.0, 1.0]] * 3 + [[np.inf, 0.0, 0.0, 1.0]])
    w = np.zeros((4, 3))
    with np.errstate(invalid="ignore", divide="ignore"):
        fast, slow = core.step(r, v, q, w, 1.0), previous.step(r, v, q, w, 1.0)
    np.testing.assert_array_equal(fast.valid, [True, False, False, False])
    np.testing.assert_array_equal(fast.valid, slow.valid)


def _reference_run(mod: Any, shape: tuple[int, ...], measured: bool) -> list[Any]:
    rng = np.random.default_rng(31)
    r, v = _state(rng, shape)
    q_measured = rng.normal(size=(*shape, 4)) if measured else None
    gen = mod.ReferenceGenerator()
    out = []
    for k in range(120):
        # A bank reversal through 0 and 180 deg (q4 crosses zero for some vehicles).
        sigma = 3.5 * np.sin(0.05 * k) + (np.zeros(shape) if shape else 0.0)
        out.append(
            gen.step(
                np.radians(160.0) + 0.001 * k,
                0.002,
                sigma,
                r + v * 0.02 * k,
                v,
                0.02 * k,
                measured_orientation=q_measured,
            )
        )
    return out


@pytest.mark.parametrize("shape", [(), (40,)])
@pytest.mark.parametrize("measured", [False, True])
def test_reference_matches_numpy(shape: tuple[int, ...], measured: bool) -> None:
    fast_run = _reference_run(reference, shape, measured)
    slow_run = _reference_run(reference_previous, shape, measured)
    # The rate is a filtered difference of q_hat samples (gain 50/s, a T = 2): round-off of E
    # (1e-16) enters it amplified, so it is compared against its own scale.
    rate_scale = max(np.max(np.abs(s.orientation_rate)) for s in slow_run)
    w_scale = max(np.max(np.abs(s.angular_velocity)) for s in slow_run)
    for fast, slow in zip(fast_run, slow_run, strict=True):
        _compare_outputs(
            fast,
            slow,
            {
                "orientation": 1e-14,
                "body_from_eci": 1e-14,
                "orientation_rate": 1e-12 * rate_scale,
                "angular_velocity": 1e-12 * w_scale,
                "flight_path_angle_rad": 1e-15,
                "heading_rad": 1e-15,
            },
        )


def _attitude_run(mod: Any, shape: tuple[int, ...], config: dict[str, Any], extra: bool) -> Any:
    rng = np.random.default_rng(41)
    ctrl = mod.SlidingManifoldController(mod.AttitudeControlConfig(**config))
    q = rng.normal(size=(*shape, 4))
    q_hat = rng.normal(size=(*shape, 4))
    w = rng.normal(size=(*shape, 3)) * 0.05
    w_hat = rng.normal(size=(*shape, 3)) * 0.05
    out = []
    for k in range(40):
        kwargs = {}
        if extra:
            kwargs = {
                "reference_orientation_rate": rng.normal(size=(*shape, 4)) * 0.01,
                "reference_angular_acceleration": rng.normal(size=3) * 1e-3,
                "aerodynamic_torque_estimate": rng.normal(size=(*shape, 3)) * 50.0,
            }
        if k == 15 and shape:
            ctrl.reset(np.arange(shape[0]) % 3 == 0)
        if k == 30:
            ctrl.reset()
        t = 0.02 * k
        out.append(
            ctrl.step(
                np.full(shape, t) if shape else t,
                q + 0.01 * k,
                w - 0.001 * k,
                q_hat,
                w_hat,
                **kwargs,
            )
        )
    return out


@pytest.mark.parametrize("shape", [(), (25,)])
@pytest.mark.parametrize(
    "config",
    [
        {"reference_feedforward": False},  # the previous code is the paper's law (no feedforward)
        {
            "torque_limit_n_m": (300.0, 80.0, 120.0),
            "epsilon": 0.005,
            "reference_feedforward": False,
        },
    ],
)
@pytest.mark.parametrize("extra", [False, True])
def test_attitude_control_matches_numpy(
    shape: tuple[int, ...], config: dict[str, Any], extra: bool
) -> None:
    fast_run = _attitude_run(attitude_control, shape, config, extra)
    slow_run = _attitude_run(attitude_previous, shape, config, extra)
    for fast, slow in zip(fast_run, slow_run, strict=True):
        # s is a sum of O(1) terms that cancel near the manifold: compare at the scale of its
        # terms (H2 w ~ 100 x 0.1), u = s / eps and u* at theirs (the gyro/inertia terms).
        scale = {"sliding_surface": 1e-10, "torque": 1e-7, "torque_unsaturated": 1e-7}
        scale |= {"equivalent_torque": 1e-7, "equivalent_torque_eq39": 1e-7}
        scale |= {"quaternion_error": 1e-15, "angular_velocity_error": 1e-16}
        _compare_outputs(fast, slow, scale)


def test_attitude_control_rejects_zero_quaternion() -> None:
    ctrl = attitude_control.SlidingManifoldController(
        attitude_control.AttitudeControlConfig(reference_feedforward=False)
    )
    with pytest.raises(ValueError, match="zero-norm"):
        ctrl.step(0.0, np.zeros(4), np.zeros(3), np.array([0.0, 0.0, 0.0, 1.0]), np.zeros(3))


def _modulator_run(mod: Any, shape: tuple[int, ...], config: dict[str, Any]) -> list[Any]:
    rng = np.random.default_rng(51)
    core = mod.ThrusterModulator(mod.ModulatorConfig(**config))
    # About half the torque amplitude per axis, either sign, plus noise: limit cycles.
    amplitude = np.array([800.0, 200.0, 400.0])
    bias = rng.choice([-0.6, -0.4, 0.4, 0.6], size=(*shape, 3)) * amplitude
    out = []
    for _ in range(1500):
        u = bias + rng.normal(size=(*shape, 3)) * 0.3 * amplitude
        out.append(core.step(u))
    return out


@pytest.mark.parametrize("shape", [(), (30,)])
@pytest.mark.parametrize(
    "config", [{}, {"integral_limit_n_m_s": (700.0, 200.0, 400.0), "min_on_time_s": 0.05}]
)
def test_modulator_matches_numpy(shape: tuple[int, ...], config: dict[str, Any]) -> None:
    fast_run = _modulator_run(modulator, shape, config)
    slow_run = _modulator_run(modulator_previous, shape, config)
    assert np.sum(slow_run[-1].firing_count) > 10 * max(1, int(np.prod(shape)))
    for fast, slow in zip(fast_run, slow_run, strict=True):
        _compare_outputs(fast, slow)


def test_cores_batch_of_identical_vehicles_is_bit_identical() -> None:
    n = 1000
    rng = np.random.default_rng(61)
    r, v = _state(rng, ())
    q = np.array([0.1, -0.7, 0.2, 0.6])
    q /= np.linalg.norm(q)
    w = np.array([0.01, -0.02, 0.005])
    tile = lambda x: np.tile(x, (n, 1))  # noqa: E731

    nav1, navn = navigation.NavigationCore(), navigation.NavigationCore()
    ref1, refn = reference.ReferenceGenerator(), reference.ReferenceGenerator()
    att1 = attitude_control.SlidingManifoldController()
    attn = attitude_control.SlidingManifoldController()
    mod1, modn = modulator.ThrusterModulator(), modulator.ThrusterModulator()
    for k in range(10):
        t = 0.02 * k
        one = [nav1.step(r, v, q, w, t)]
        many = [navn.step(tile(r), tile(v), tile(q), tile(w), np.full(n, t))]
        one.append(ref1.step(2.8, 0.0, 0.5 + 0.1 * k, r, v, t, measured_orientation=q))
        many.append(refn.step(2.8, 0.0, np.full(n, 0.5 + 0.1 * k), tile(r), tile(v), t, tile(q)))
        one.append(att1.step(t, q, w, one[1].orientation, one[1].angular_velocity))
        many.append(
            attn.step(
                np.full(n, t), tile(q), tile(w), many[1].orientation, many[1].angular_velocity
            )
        )
        one.append(mod1.step(one[2].torque))
        many.append(modn.step(many[2].torque))
        for a, b in zip(one, many, strict=True):
            for f in fields(a):
                x, y = np.asarray(getattr(a, f.name)), np.asarray(getattr(b, f.name))
                assert np.all(y == x), f.name
