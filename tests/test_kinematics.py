"""Closed-form differential-drive kinematics vs numerical integration (docs/definitions.md §Kinematics)."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.integrate import solve_ivp

from cuf_gym.geometry import (
    Robot,
    arc_pose,
    command_bounds,
    integrate_arc,
    vw_to_wheels,
    wheels_to_vw,
    wrap_angle,
)


def _ode(v: float, w: float, q0, t: float) -> np.ndarray:
    sol = solve_ivp(
        lambda _t, q: [v * np.cos(q[2]), v * np.sin(q[2]), w],
        (0.0, t),
        np.asarray(q0, dtype=float),
        method="DOP853",
        rtol=1e-12,
        atol=1e-12,
    )
    assert sol.success
    return sol.y[:, -1]


def _rk4(v: float, w: float, q0, t: float, n: int = 4000) -> np.ndarray:
    q = np.asarray(q0, dtype=float).copy()
    h = t / n

    def f(q):
        return np.array([v * np.cos(q[2]), v * np.sin(q[2]), w])

    for _ in range(n):
        k1 = f(q)
        k2 = f(q + 0.5 * h * k1)
        k3 = f(q + 0.5 * h * k2)
        k4 = f(q + h * k3)
        q = q + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    return q


CASES = [
    # (v, w, t): arcs both turn directions, straight lines, forward and backward,
    # rotation in place, sweeps past a full turn.
    (1.0, 0.5, 2.0),
    (1.0, -0.5, 2.0),
    (-1.0, 0.5, 2.0),
    (-1.0, -0.8, 3.0),
    (2.0, 0.0, 1.5),
    (-2.0, 0.0, 1.5),
    (0.0, 1.3, 1.0),
    (0.7, 4.0, 2.5),  # 10 rad: more than a full turn
    (-0.3, -6.0, 1.2),
    (1.0, 1e-7, 5.0),
    (1.0, -1e-9, 5.0),
]


@pytest.mark.parametrize("v, w, t", CASES)
@pytest.mark.parametrize("q0", [(0.0, 0.0, 0.0), (3.0, -2.0, 2.5), (-10.0, 7.0, -1.9)])
def test_integrate_arc_matches_ode(v, w, t, q0):
    exact = integrate_arc(q0, v, w, t)
    ref = _ode(v, w, q0, t)
    np.testing.assert_allclose(exact, ref, atol=1e-9, rtol=0)


@pytest.mark.parametrize("v, w, t", CASES[:6])
def test_integrate_arc_matches_rk4(v, w, t):
    q0 = (1.0, 2.0, 0.4)
    np.testing.assert_allclose(integrate_arc(q0, v, w, t), _rk4(v, w, q0, t), atol=1e-10)


@settings(max_examples=200, deadline=None)
@given(
    q=st.tuples(*[st.floats(-50, 50)] * 2, st.floats(-7, 7)),
    # |v| below 1e-9 (e.g. 1e-158) only defeats the ODE reference's step-size control
    v=st.one_of(st.just(0.0), st.floats(1e-9, 3), st.floats(-3, -1e-9)),
    w=st.one_of(st.just(0.0), st.floats(-1e-6, 1e-6), st.floats(-5, 5)),
    t=st.floats(0, 3),
)
def test_integrate_arc_random_vs_ode(q, v, w, t):
    exact = integrate_arc(q, v, w, t)
    assert exact.shape == (3,)
    if t == 0:
        np.testing.assert_array_equal(exact, q)
        return
    np.testing.assert_allclose(exact, _ode(v, w, q, t), atol=1e-8, rtol=0)


def test_heading_not_wrapped():
    q = integrate_arc([0.0, 0.0, 0.0], 0.0, 2.0, 5.0)
    assert q[2] == pytest.approx(10.0)
    np.testing.assert_allclose(q[:2], 0.0, atol=0)


def test_w_near_zero_continuity():
    q0 = np.array([1.0, -2.0, 0.7])
    v, t = 1.3, 4.0
    straight = integrate_arc(q0, v, 0.0, t)
    np.testing.assert_allclose(
        straight, [1.0 + v * t * np.cos(0.7), -2.0 + v * t * np.sin(0.7), 0.7], atol=1e-13
    )
    ws = np.array([1e-15, 1e-12, 1e-9, 1e-6, 1e-4])
    for sign in (1.0, -1.0):
        q = integrate_arc(q0, v, sign * ws, t)
        dev = np.abs(q - straight).max(axis=-1)
        # Deviation of the arc from the line is O(v t^2 w) and nothing worse (no 0/0 blow-up).
        assert np.all(dev <= v * t * t * ws + 1e-13)
        # Continuity also holds for backward motion.
        qb = integrate_arc(q0, -v, sign * ws, t)
        assert np.all(np.abs(qb - integrate_arc(q0, -v, 0.0, t)).max(axis=-1) <= v * t * t * ws + 1e-13)
    # Tiny w vs the textbook radius form, where that form is still well conditioned.
    w = 1e-3
    r = v / w
    ref = [
        q0[0] + r * (np.sin(q0[2] + w * t) - np.sin(q0[2])),
        q0[1] - r * (np.cos(q0[2] + w * t) - np.cos(q0[2])),
        q0[2] + w * t,
    ]
    np.testing.assert_allclose(integrate_arc(q0, v, w, t), ref, atol=1e-9)


def test_backward_retraces_forward():
    q0 = np.array([2.0, 3.0, -0.4])
    for v, w in [(1.0, 0.3), (1.0, 0.0), (0.5, -2.0)]:
        q1 = integrate_arc(q0, v, w, 2.0)
        back = integrate_arc(q1, -v, -w, 2.0)
        np.testing.assert_allclose(back, q0, atol=1e-12)


def test_semigroup_and_broadcast():
    rng = np.random.default_rng(5)
    q0 = rng.uniform(-5, 5, size=(20, 3))
    v = rng.uniform(-2, 2, size=20)
    w = rng.uniform(-3, 3, size=20)
    w[:5] = 0.0
    a = integrate_arc(integrate_arc(q0, v, w, 0.7), v, w, 1.1)
    b = integrate_arc(q0, v, w, 1.8)
    assert b.shape == (20, 3)
    np.testing.assert_allclose(a, b, atol=1e-12)
    # Broadcasting over time samples: (S,) times from one pose.
    ts = np.linspace(0, 2, 11)
    traj = integrate_arc(q0[0], v[0], w[0], ts)
    assert traj.shape == (11, 3)
    np.testing.assert_allclose(traj[7], integrate_arc(q0[0], v[0], w[0], ts[7]))
    # Speed is |v| all along an arc: consecutive chord lengths <= |v| dt, close to it.
    steps = np.hypot(*np.diff(integrate_arc(q0[0], v[0], w[0], np.linspace(0, 2, 2001))[:, :2], axis=0).T)
    np.testing.assert_allclose(steps, abs(v[0]) * 1e-3, rtol=1e-6)


def test_wheel_conversions():
    B = 3.0
    v, w = wheels_to_vw(2.0, 1.0, B)
    assert v == pytest.approx(1.5) and w == pytest.approx(1.0 / 3.0)
    vr, vl = vw_to_wheels(1.0, 0.5, B)
    assert vr == pytest.approx(1.75) and vl == pytest.approx(0.25)
    rng = np.random.default_rng(1)
    vr0, vl0 = rng.uniform(-2, 2, size=(2, 50))
    vr1, vl1 = vw_to_wheels(*wheels_to_vw(vr0, vl0, B), B)
    np.testing.assert_allclose(vr1, vr0, atol=1e-14)
    np.testing.assert_allclose(vl1, vl0, atol=1e-14)
    # Equal wheels: straight; opposite wheels: turn in place (right faster -> turn left).
    assert wheels_to_vw(1.0, 1.0, B)[1] == 0.0
    v, w = wheels_to_vw(1.0, -1.0, B)
    assert v == 0.0 and w > 0


def test_wrap_angle_values():
    a = np.array([0.0, np.pi, -np.pi, 3 * np.pi, -3 * np.pi, 2 * np.pi, 7.0, -7.0, 1.0])
    out = wrap_angle(a)
    np.testing.assert_allclose(out[:6], [0.0, np.pi, np.pi, np.pi, np.pi, 0.0], atol=1e-12)
    np.testing.assert_allclose(out[6:], [7.0 - 2 * np.pi, -7.0 + 2 * np.pi, 1.0], atol=1e-12)


@settings(max_examples=300, deadline=None)
@given(st.floats(-1e4, 1e4))
def test_wrap_angle_property(a):
    out = float(wrap_angle(a))
    assert -np.pi < out <= np.pi
    k = (a - out) / (2 * np.pi)
    assert abs(k - round(k)) < 1e-9


def test_wrap_angle_just_above_pi():
    """The result must stay in (-pi, pi] also when rounding bites: ``np.mod(pi - a, 2 pi)``
    rounds up to exactly ``2 pi`` for ``a = nextafter(pi, 4)``."""
    a = np.nextafter(np.pi, 4.0)  # pi + 4.4e-16
    out = float(wrap_angle(a))
    assert -np.pi < out <= np.pi


def test_compiled_arc_is_the_numpy_arc():
    """The kernels' arc (``arc_pose``, compiled) and ``integrate_arc`` (NumPy) are one
    definition: equal to the last bit, straight lines and tiny turn rates included."""
    rng = np.random.default_rng(11)
    q = rng.uniform([-50, -50, -7], [50, 50, 7], (500, 3))
    v = rng.uniform(-3, 3, 500)
    w = np.concatenate([np.zeros(100), rng.uniform(-1e-9, 1e-9, 100), rng.uniform(-5, 5, 300)])
    t = rng.uniform(0, 3, 500)
    twin = np.array([arc_pose(*q[i], v[i], w[i], t[i]) for i in range(500)])
    np.testing.assert_array_equal(twin, integrate_arc(q, v, w, t))


@pytest.mark.parametrize("T", [0.1, 0.5, 2.0])
def test_command_bounds_by_brute_force(T):
    """The reachable interval is the hull of a dense scan of commands that satisfy the
    speed and acceleration limits."""
    robot = Robot.default()
    rng = np.random.default_rng(int(T * 10))
    scan_v = np.linspace(-robot.v_max, robot.v_max, 4001)
    scan_w = np.linspace(-robot.w_max, robot.w_max, 4001)
    for v_prev, w_prev in rng.uniform(-1.0, 1.0, (20, 2)):
        ok_v = scan_v[np.abs(scan_v - v_prev) <= robot.a_max * T + 1e-12]
        ok_w = scan_w[np.abs(scan_w - w_prev) <= robot.alpha_max * T + 1e-12]
        lo_v, hi_v, lo_w, hi_w = command_bounds(v_prev, w_prev, robot, T)
        step = 2.0 * robot.v_max / 4000
        assert lo_v == pytest.approx(ok_v.min(), abs=step) and hi_v == pytest.approx(ok_v.max(), abs=step)
        assert lo_w == pytest.approx(ok_w.min(), abs=step) and hi_w == pytest.approx(ok_w.max(), abs=step)
