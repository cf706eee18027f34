"""Tests of cuf_gym.path.ReferencePath."""

import numpy as np
import pytest

from cuf_gym.geometry.kinematics import wrap_angle
from cuf_gym.path import ReferencePath
from tests.reference import projection as reference


@pytest.fixture(scope="module")
def wavy() -> ReferencePath:
    x = np.linspace(0.0, 40.0, 11)
    return ReferencePath.from_waypoints(np.stack([x, 5.0 * np.sin(x / 6.0)], axis=1))


def test_samples_are_by_arc_length(wavy: ReferencePath) -> None:
    steps = np.hypot(np.diff(wavy.x), np.diff(wavy.y))
    assert np.allclose(steps, np.diff(wavy.s), rtol=1e-4)
    assert np.all(np.diff(wavy.s) <= 0.02 + 1e-12)
    assert wavy.x[0] == pytest.approx(0.0) and wavy.x[-1] == pytest.approx(40.0)


def test_projection_matches_brute_force(wavy: ReferencePath) -> None:
    rng = np.random.default_rng(1)
    for p in rng.uniform([-5, -10], [45, 10], size=(40, 2)):
        proj = wavy.project(p)
        s_bf, d_bf = reference.dense_nearest(wavy, p)
        assert abs(proj.y_e) == pytest.approx(d_bf, abs=1e-3)
        assert np.hypot(*(proj.point - p)) == pytest.approx(d_bf, abs=1e-3)
        if d_bf < 3.0:  # unique nearest point near the path
            assert proj.s == pytest.approx(s_bf, abs=2e-2)
        assert proj.theta_R == pytest.approx(float(wavy.heading(proj.s)), abs=1e-9)
        assert proj.kappa_R == pytest.approx(float(wavy.curvature(proj.s)), abs=1e-9)


def test_hint_prevents_jump_on_u_path() -> None:
    # A U-turn: out along y = 0, back along y = 3 (branches 3 apart).
    t = np.linspace(-np.pi / 2, np.pi / 2, 15)
    arc = np.stack([20 + 1.5 * np.cos(t), 1.5 + 1.5 * np.sin(t)], axis=1)
    pts = np.vstack([[[0, 0], [10, 0]], arc, [[10, 3], [0, 3]]])
    path = ReferencePath.from_samples(
        np.vstack([np.interp(np.linspace(0, len(pts) - 1, 3000), np.arange(len(pts)), c) for c in pts.T]).T
    )
    p = np.array([5.0, 1.7])  # slightly closer to the return branch
    far = path.project(p)
    assert far.s > path.length / 2 and far.point[1] == pytest.approx(3.0, abs=1e-6)
    near = path.project(p, s_hint=5.0)
    assert near.s == pytest.approx(5.0, abs=0.05)
    assert near.y_e == pytest.approx(1.7, abs=1e-6)
    assert near.theta_R == pytest.approx(0.0, abs=1e-6)
    # Window limits where the answer can be.
    clipped = path.project(np.array([12.0, 0.0]), s_hint=5.0, window=2.0)
    assert clipped.s == pytest.approx(7.0, abs=1e-9)


def test_circle_arc_curvature_and_signs() -> None:
    R = 10.0
    t = np.linspace(0.0, np.pi, 40)
    path = ReferencePath.from_waypoints(np.stack([R * np.cos(t), R * np.sin(t)], axis=1))
    mid = path.curvature(np.linspace(2.0, path.length - 2.0, 50))
    assert np.allclose(mid, 1.0 / R, rtol=1e-3)  # counter-clockwise: positive
    assert path.length == pytest.approx(np.pi * R, rel=1e-4)
    # Inside the circle is on the left of a counter-clockwise path.
    s, y_e, theta_e, kappa = path.errors(np.array([0.0, 8.0, np.pi]))
    assert s == pytest.approx(path.length / 2, abs=1e-3)
    assert y_e == pytest.approx(2.0, abs=1e-3)
    assert theta_e == pytest.approx(0.0, abs=1e-3)
    assert kappa == pytest.approx(0.1, rel=1e-3)
    s, y_e, theta_e, _ = path.errors(np.array([0.0, 12.0, -np.pi / 2]))
    assert y_e == pytest.approx(-2.0, abs=1e-3)
    assert theta_e == pytest.approx(np.pi / 2, abs=1e-3)


def test_straight_errors_and_wrap() -> None:
    path = ReferencePath.from_waypoints(np.array([[0.0, 0.0], [50.0, 0.0]]))
    s, y_e, theta_e, kappa = path.errors(np.array([10.0, 10.0, np.pi / 2]))
    assert (s, y_e, theta_e, kappa) == pytest.approx((10.0, 10.0, np.pi / 2, 0.0))
    _, y_e, theta_e, _ = path.errors(np.array([20.0, -3.0, 3 * np.pi]))
    assert y_e == pytest.approx(-3.0) and theta_e == pytest.approx(np.pi)
    assert -np.pi < path.errors(np.array([20.0, 1.0, -np.pi]))[2] <= np.pi


def test_queries_clip_and_vectorize(wavy: ReferencePath) -> None:
    s = np.array([[-1.0, 0.0], [5.0, 1e9]])
    poses = wavy.pose(s)
    assert poses.shape == (2, 2, 3)
    assert np.allclose(poses[0, 0], poses[0, 1])
    assert np.allclose(poses[1, 1], wavy.pose(wavy.length))
    assert np.all(np.abs(wavy.heading(np.linspace(0, wavy.length, 99))) <= np.pi)
    samples = wavy.sample_every(1.0)
    assert samples.shape == (int(np.ceil(wavy.length)) + 1, 3)
    assert np.allclose(samples[-1], wavy.pose(wavy.length))


def test_reversed_consistency(wavy: ReferencePath) -> None:
    rev = wavy.reversed()
    assert rev.length == pytest.approx(wavy.length)
    s = np.linspace(0.0, wavy.length, 37)
    assert np.allclose(rev.point(wavy.length - s), wavy.point(s), atol=1e-9)
    assert np.allclose(wrap_angle(rev.heading(wavy.length - s) - wavy.heading(s) - np.pi), 0.0, atol=1e-9)
    assert np.allclose(rev.curvature(wavy.length - s), -wavy.curvature(s), atol=1e-9)
    p = np.array([17.0, 2.0])
    a, b = wavy.project(p), rev.project(p)
    assert a.s + b.s == pytest.approx(wavy.length, abs=1e-6)
    assert a.y_e == pytest.approx(-b.y_e, abs=1e-6)
    # The reversed path rebuilt from its stored waypoints is the same geometry.
    again = ReferencePath.from_dict(rev.to_dict())
    assert np.allclose(again.point(s), rev.point(s), atol=1e-6)
    _assert_same_geometry(rev.reversed(), wavy)


def _assert_same_geometry(a: ReferencePath, b: ReferencePath) -> None:
    """The samples themselves agree (``==`` compares the stored source dicts only)."""
    assert a.length == pytest.approx(b.length, abs=1e-9)
    for name in ("s", "x", "y", "kappa"):
        np.testing.assert_allclose(getattr(a, name), getattr(b, name), atol=1e-9, err_msg=name)
    np.testing.assert_allclose(wrap_angle(a.theta - b.theta), 0.0, atol=1e-9)


def test_dict_round_trip_and_samples(wavy: ReferencePath) -> None:
    back = ReferencePath.from_dict(wavy.to_dict())
    _assert_same_geometry(back, wavy)
    poly = ReferencePath.from_samples(wavy.point(np.linspace(0, wavy.length, 2000)))
    _assert_same_geometry(ReferencePath.from_dict(poly.to_dict()), poly)
    assert ReferencePath.from_dict(poly.to_dict()) == poly  # and the stored sources match
    s = np.linspace(1, 39, 20)
    assert np.allclose(poly.curvature(s), wavy.curvature(s), atol=5e-3)
    func = ReferencePath.from_function(lambda t: np.stack([t, 0.01 * t**2], axis=1), 0.0, 20.0)
    assert func.curvature(0.0) == pytest.approx(0.02, rel=2e-2)


@pytest.mark.parametrize(
    "bad",
    [
        np.zeros((1, 2)),
        np.array([[0.0, 0.0], [0.0, 0.0]]),
        np.array([[0.0, np.nan], [1.0, 1.0]]),
        np.zeros((3, 3)),
    ],
)
def test_bad_waypoints_raise(bad: np.ndarray) -> None:
    with pytest.raises(ValueError):
        ReferencePath.from_waypoints(bad)


def test_from_dict_rejects_garbage() -> None:
    for bad in ({}, {"type": "spiral"}, {"type": "waypoints"}, {"type": "samples", "xy": "abc"}):
        with pytest.raises(ValueError):
            ReferencePath.from_dict(bad)
