"""The attitude law's derived quantities against their definitions, with nothing shared with the
product but the controller under test.

* u* (AttitudeControlOutput.equivalent_torque) is *defined* as the torque that keeps the sliding
  variable still along the plant (ds/dt = 0, the paper's Eq. 21). Checked by integrating a rigid
  body (J0 w' + w x J0 w = u, q' = 1/2 q (x) (w, 0), written out here) a millisecond forward and
  backward under u* and taking the central difference of the controller's own s: it must vanish;
  under u* + du it must equal the change that Euler's equation predicts, -H2 J0^-1 du.
* Eq. 39 (the closed form of u* on the manifold of the reduced system, quaternion term dropped),
  with the signs of its e^{C_w t} terms corrected: with H1' = 0 and the state on the manifold it
  must be the torque that keeps s still, by the same finite differences. The printed signs fail.

The reference is a rotation about a fixed axis at a rate growing linearly in time, so q_hat,
w_hat, dq_hat/dt and dw_hat/dt are exact closed forms.
"""

from __future__ import annotations

import numpy as np
import pytest

from acrv_gnc.attitude_control import AttitudeControlConfig, SlidingManifoldController

#: paper Eq. 45 (kg m^2), typed here
J0 = np.diag([8889.0, 12015.0, 12015.0])
#: paper Eq. 48 (the controller's defaults, typed here)
H2 = np.diag([100.0, 50.0, 50.0])
C_W = -0.1  # Eq. 50, 1/s
AXIS = np.array([0.3, -0.5, 0.8]) / np.linalg.norm([0.3, -0.5, 0.8])
RATE0, RATE_SLOPE = 0.01, 0.002  # rad/s, rad/s^2
Q_AXIS = np.array([0.1, 0.7, -0.2, 0.6]) / np.linalg.norm([0.1, 0.7, -0.2, 0.6])
H = 1e-3  # s, half-width of the central difference
#: |ds/dt| that a torque error of 1 N m on every axis makes (Euler's equation: -H2 J0^-1 du)
UNIT = float(np.abs(H2 @ np.linalg.solve(J0, np.ones(3))).max())


def hamilton(p: np.ndarray, q: np.ndarray) -> np.ndarray:
    """p (x) q for quaternions stored (x, y, z, w)."""
    pv, pw, qv, qw = p[:3], p[3], q[:3], q[3]
    return np.concatenate([pw * qv + qw * pv + np.cross(pv, qv), [pw * qw - pv @ qv]])


def rotation(vector: np.ndarray) -> np.ndarray:
    """The quaternion of a rotation vector (rad)."""
    angle = np.linalg.norm(vector)
    return np.concatenate([np.sin(angle / 2) * vector / angle, [np.cos(angle / 2)]])


def reference(t: float) -> dict[str, np.ndarray]:
    """q_hat = q_a (x) (n sin(theta/2), cos(theta/2)), theta = r0 t + a t^2 / 2: body rate n (r0
    + a t), exactly."""
    theta = RATE0 * t + 0.5 * RATE_SLOPE * t * t
    q_hat = hamilton(Q_AXIS, np.concatenate([AXIS * np.sin(theta / 2), [np.cos(theta / 2)]]))
    w_hat = AXIS * (RATE0 + RATE_SLOPE * t)
    return {
        "q_hat": q_hat,
        "w_hat": w_hat,
        "q_hat_dot": 0.5 * hamilton(q_hat, np.concatenate([w_hat, [0.0]])),
        "w_hat_dot": AXIS * RATE_SLOPE,
    }


def rigid_body(q: np.ndarray, w: np.ndarray, torque: np.ndarray, dt: float, steps: int = 20):
    """RK4 of J0 w' = u - w x J0 w, q' = 1/2 q (x) (w, 0) over dt (negative: backwards)."""

    def f(y: np.ndarray) -> np.ndarray:
        qq, ww = y[:4], y[4:]
        w_dot = np.linalg.solve(J0, torque - np.cross(ww, J0 @ ww))
        return np.concatenate([0.5 * hamilton(qq, np.concatenate([ww, [0.0]])), w_dot])

    y = np.concatenate([q, w])
    h = dt / steps
    for _ in range(steps):
        k1 = f(y)
        k2 = f(y + 0.5 * h * k1)
        k3 = f(y + 0.5 * h * k2)
        k4 = f(y + h * k3)
        y = y + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    return y[:4], y[4:]


def evaluate(controller: SlidingManifoldController, t: float, q: np.ndarray, w: np.ndarray):
    ref = reference(t)
    return controller.step(
        t,
        q,
        w,
        ref["q_hat"],
        ref["w_hat"],
        reference_orientation_rate=ref["q_hat_dot"],
        reference_angular_acceleration=ref["w_hat_dot"],
    )


def surface_rate(controller, t, q, w, torque) -> np.ndarray:
    """ds/dt at t under a constant torque, by central differences along the rigid body."""
    q_plus, w_plus = rigid_body(q, w, torque, H)
    q_minus, w_minus = rigid_body(q, w, torque, -H)
    s_plus = np.asarray(evaluate(controller, t + H, q_plus, w_plus).sliding_surface)
    s_minus = np.asarray(evaluate(controller, t - H, q_minus, w_minus).sliding_surface)
    return (s_plus - s_minus) / (2 * H)


def latched_controller(config: AttitudeControlConfig) -> SlidingManifoldController:
    """A controller that latched x0 at t = 0 on an attitude 3 deg off the reference and a rate
    error, so s carries its e^{Ct} terms at later times."""
    controller = SlidingManifoldController(config)
    ref = reference(0.0)
    q0 = hamilton(ref["q_hat"], rotation(np.deg2rad(3.0) * np.array([0.6, 0.0, 0.8])))
    evaluate(controller, 0.0, q0, ref["w_hat"] + np.array([0.004, -0.002, 0.003]))
    return controller


def test_equivalent_control_holds_the_sliding_surface_still() -> None:
    controller = latched_controller(AttitudeControlConfig())
    t = 4.0
    ref = reference(t)
    q = hamilton(ref["q_hat"], rotation(np.deg2rad(2.0) * np.array([0.2, 1.0, -0.4])))
    w = ref["w_hat"] + np.array([-0.003, 0.001, 0.002])
    out = evaluate(controller, t, q, w)
    u_star = np.asarray(out.equivalent_torque)
    still = surface_rate(controller, t, q, w, u_star)
    push = np.array([40.0, -25.0, 30.0])  # N m
    pushed = surface_rate(controller, t, q, w, u_star + push)
    predicted = -H2 @ np.linalg.solve(J0, push)  # s = ... + H2 (w_hat - w ...): ds/dt -= H2 w'
    assert np.abs(still).max() < 1e-3 * UNIT  # a u* wrong by 1 mN m would show
    np.testing.assert_allclose(pushed, predicted, atol=1e-3 * UNIT)


@pytest.mark.parametrize("sign", [1.0, -1.0], ids=["corrected", "as_printed"])
def test_eq39_is_the_equivalent_control_on_the_reduced_manifold(sign: float) -> None:
    """H1' = 0: s = H2 (w_hat - w - e^{C_w t} (w_hat0 - w0)). On s = 0 the torque keeping s still
    is Eq. 39; the printed signs of its e^{C_w t} terms give another torque."""
    config = AttitudeControlConfig(h1_prime=(0.0, 0.0, 0.0), reference_feedforward=False)
    controller = SlidingManifoldController(config)
    ref0 = reference(0.0)
    w0 = ref0["w_hat"] + np.array([0.004, -0.002, 0.003])
    evaluate(controller, 0.0, ref0["q_hat"], w0)
    t = 5.0
    ref = reference(t)
    decay = np.exp(C_W * t) * (ref0["w_hat"] - w0)
    w_on_manifold = ref["w_hat"] - decay
    q = ref["q_hat"]
    out = evaluate(controller, t, q, w_on_manifold)
    assert np.abs(np.asarray(out.sliding_surface)).max() < 1e-12
    eq39 = np.asarray(out.equivalent_torque_eq39)
    if sign < 0:
        # the printed form: e^{C_w t} terms with the opposite sign
        w_printed = ref["w_hat"] + decay
        eq39 = J0 @ (ref["w_hat_dot"] + C_W * np.exp(C_W * t) * (ref0["w_hat"] - w0)) + np.cross(
            w_printed, J0 @ w_printed
        )
    rate = surface_rate(controller, t, q, w_on_manifold, eq39)
    if sign > 0:
        assert np.abs(rate).max() < 1e-3 * UNIT
    else:
        assert np.abs(rate).max() > UNIT
