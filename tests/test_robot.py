"""Robot: validation, hull construction, default robot, serialization, footprint (docs/definitions.md)."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from cuf_gym.geometry import Robot

SQUARE_CCW = np.array([[0.0, 0.0], [2.0, 0.0], [2.0, 1.0], [0.0, 1.0]])


def _signed_area(v: np.ndarray) -> float:
    x, y = v[:, 0], v[:, 1]
    return 0.5 * float(np.sum(x * np.roll(y, -1) - np.roll(x, -1) * y))


def test_ccw_input_kept():
    r = Robot(SQUARE_CCW, wheelbase=1.0)
    np.testing.assert_array_equal(r.vertices, SQUARE_CCW)


def test_clockwise_input_reordered_to_ccw():
    cw = SQUARE_CCW[::-1].copy()
    r = Robot(cw, wheelbase=1.0)
    assert _signed_area(r.vertices) > 0
    # Same vertex set, now counter-clockwise: every consecutive turn is a left turn.
    assert sorted(map(tuple, r.vertices)) == sorted(map(tuple, SQUARE_CCW))
    e = np.roll(r.vertices, -1, axis=0) - r.vertices
    cross = e[:, 0] * np.roll(e, -1, axis=0)[:, 1] - e[:, 1] * np.roll(e, -1, axis=0)[:, 0]
    assert np.all(cross > 0)


def test_vertices_read_only():
    r = Robot(SQUARE_CCW, wheelbase=1.0)
    with pytest.raises(ValueError):
        r.vertices[0, 0] = 5.0


def test_reflex_vertex_named():
    # Dart: vertex 2 (1, 0.3) is reflex.
    dart = np.array([[0.0, 0.0], [2.0, 0.0], [1.0, 0.3], [2.0, 2.0], [0.0, 2.0]])
    with pytest.raises(ValueError, match=r"vertex 2 .*reflex"):
        Robot(dart, wheelbase=1.0)


def test_collinear_vertex_named():
    poly = np.array([[0.0, 0.0], [1.0, 0.0], [2.0, 0.0], [2.0, 1.0], [0.0, 1.0]])
    with pytest.raises(ValueError, match=r"vertex 1 .*collinear"):
        Robot(poly, wheelbase=1.0)


def test_duplicate_vertex_rejected():
    poly = np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 0.0], [0.0, 1.0]])
    with pytest.raises(ValueError, match="coincide"):
        Robot(poly, wheelbase=1.0)


def test_self_intersecting_star_rejected():
    # Pentagram: every turn is to the left, but it winds twice.
    ang = np.pi / 2 + np.arange(5) * 4 * np.pi / 5
    star = np.stack([np.cos(ang), np.sin(ang)], axis=1)
    with pytest.raises(ValueError, match="not strictly convex"):
        Robot(star, wheelbase=1.0)


@pytest.mark.parametrize(
    "verts",
    [
        np.array([[0.0, 0.0], [1.0, 0.0]]),  # 2 vertices
        np.zeros((0, 2)),
        np.array([[0.0, 0.0], [1.0, 0.0], [np.nan, 1.0]]),
        np.array([[0.0, 0.0], [1.0, 0.0], [np.inf, 1.0]]),
        np.array([[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]]),  # (M, 3)
        np.array([0.0, 0.0, 1.0, 0.0, 0.0, 1.0]),  # flat
        np.zeros((2, 3, 2)),
    ],
)
def test_bad_vertices_raise(verts):
    with pytest.raises(ValueError):
        Robot(verts, wheelbase=1.0)


@pytest.mark.parametrize("wb", [0.0, -1.0, np.nan, np.inf])
def test_bad_wheelbase_raises(wb):
    with pytest.raises(ValueError, match="wheelbase"):
        Robot(SQUARE_CCW, wheelbase=wb)


@pytest.mark.parametrize("name", ["v_max", "w_max", "a_max", "alpha_max"])
def test_bad_limits_raise(name):
    with pytest.raises(ValueError, match=name):
        Robot(SQUARE_CCW, wheelbase=1.0, **{name: 0.0})


def test_from_hull_of_nonconvex_points():
    pts = np.array(
        [
            [0.0, 0.0],
            [4.0, 0.0],
            [4.0, 3.0],
            [0.0, 3.0],  # hull corners
            [2.0, 0.0],  # collinear on an edge
            [1.0, 1.0],
            [2.0, 2.5],
            [3.5, 0.2],  # interior
            [2.0, 1.5],
        ]
    )
    with pytest.raises(ValueError):
        Robot(pts, wheelbase=1.0)  # as a polygon it is not convex
    r = Robot.from_hull(pts, wheelbase=1.5, v_max=2.0)
    assert sorted(map(tuple, r.vertices)) == [(0.0, 0.0), (0.0, 3.0), (4.0, 0.0), (4.0, 3.0)]
    assert _signed_area(r.vertices) == pytest.approx(12.0)
    assert r.wheelbase == 1.5 and r.v_max == 2.0


def test_from_hull_bad_points():
    with pytest.raises(ValueError):
        Robot.from_hull(np.array([[0.0, 0.0], [1.0, np.nan], [0.0, 1.0]]), wheelbase=1.0)
    with pytest.raises(ValueError):
        Robot.from_hull(np.zeros((4, 3)), wheelbase=1.0)


@pytest.mark.parametrize(
    "pts, match",
    [
        ([[0.0, 0.0], [1.0, 1.0], [3.0, 3.0], [-2.0, -2.0]], "collinear points"),
        ([[0.0, 0.0], [1.0, 1e-14], [2.0, 0.0]], "collinear points"),
        ([[0.0, 0.0], [1.0, 0.0], [1.0, 0.0], [0.0, 0.0]], "at least 3 distinct points, got 2"),
        ([[0.0, 0.0], [1.0, 0.0]], "at least 3 distinct points, got 2"),
        ([[5.0, 5.0]] * 4, "at least 3 distinct points, got 1"),
    ],
)
def test_from_hull_degenerate_points(pts, match):
    """A set whose hull has no area is a one-line ``ValueError`` that names the points
    (scipy's own error is a multi-line ``QhullError``)."""
    with pytest.raises(ValueError, match=match) as err:
        Robot.from_hull(np.array(pts), wheelbase=1.0)
    assert "\n" not in str(err.value) and "positive area" in str(err.value)


def test_default_robot():
    r = Robot.default()
    assert r.wheelbase == 3.0
    assert r.characteristic_length == pytest.approx(14.32, abs=1e-12)
    assert _signed_area(r.vertices) > 0
    v = {tuple(p) for p in r.vertices.round(9)}
    # Not symmetric about the body x axis (left/right) ...
    assert {(x, -y) for x, y in v} != v
    # ... nor front/back, nor under a half turn.
    assert {(-x, y) for x, y in v} != v
    assert {(-x, -y) for x, y in v} != v
    # The axle centre is inside the polygon.
    from cuf_gym.geometry import Workspace, collides

    dot = Workspace.thin_wall([-1e-3, 0.0], [1e-3, 0.0])
    assert collides(r, dot, np.zeros(3))


def test_characteristic_length_by_hand():
    r = Robot(np.array([[-1.0, -1.0], [3.0, -1.0], [3.0, 2.0], [-1.0, 1.0]]), wheelbase=1.0)
    assert r.characteristic_length == pytest.approx(math.hypot(3.0, 2.0))


def test_dict_round_trip():
    r = Robot(SQUARE_CCW - 0.5, wheelbase=0.7, v_max=1.5, w_max=0.5, a_max=0.3, alpha_max=0.4)
    d = r.to_dict()
    d2 = json.loads(json.dumps(d))  # JSON-ready
    r2 = Robot.from_dict(d2)
    assert r2 == r
    np.testing.assert_array_equal(r2.vertices, r.vertices)
    assert (r2.wheelbase, r2.v_max, r2.w_max, r2.a_max, r2.alpha_max) == (0.7, 1.5, 0.5, 0.3, 0.4)
    assert r2.geometry_key == r.geometry_key and hash(r2) == hash(r)
    assert Robot.from_dict(Robot.default().to_dict()) == Robot.default()
    assert Robot.default() != r


def test_from_dict_malformed():
    with pytest.raises(ValueError):
        Robot.from_dict({"vertices": SQUARE_CCW.tolist()})
    with pytest.raises(ValueError, match="unknown"):
        Robot.from_dict({"vertices": SQUARE_CCW.tolist(), "wheelbase": 1.0, "colour": "red"})
    with pytest.raises(ValueError):
        Robot.from_dict([1, 2, 3])  # type: ignore[arg-type]


def test_footprint_by_hand():
    r = Robot(np.array([[-1.0, -1.0], [3.0, -1.0], [3.0, 1.0], [-1.0, 1.0]]), wheelbase=2.0)
    fp = r.footprint([10.0, 5.0, np.pi / 2])
    # Rotation by +90 deg: (bx, by) -> (-by, bx), then shift by (10, 5).
    expected = np.array([[11.0, 4.0], [11.0, 8.0], [9.0, 8.0], [9.0, 4.0]])
    np.testing.assert_allclose(fp, expected, atol=1e-12)
    fp0 = r.footprint([0.0, 0.0, 0.0])
    np.testing.assert_allclose(fp0, r.vertices)
    th = 0.3
    fp1 = r.footprint([1.0, 2.0, th])
    c, s = math.cos(th), math.sin(th)
    np.testing.assert_allclose(fp1[1], [1.0 + 3.0 * c + 1.0 * s, 2.0 + 3.0 * s - 1.0 * c], atol=1e-12)


def test_footprint_broadcasts():
    r = Robot.default()
    qs = np.random.default_rng(0).uniform(-5, 5, size=(4, 6, 3))
    fp = r.footprint(qs)
    assert fp.shape == (4, 6, len(r.vertices), 2)
    np.testing.assert_allclose(fp[2, 3], r.footprint(qs[2, 3]))
    # Rigid motion: pairwise distances between vertices are preserved.
    d0 = np.linalg.norm(r.vertices[:, None] - r.vertices[None], axis=-1)
    d1 = np.linalg.norm(fp[1, 1][:, None] - fp[1, 1][None], axis=-1)
    np.testing.assert_allclose(d1, d0, atol=1e-12)


def test_inflated_pushes_every_edge_out_by_the_margin():
    square = Robot(np.array([[0.0, 0.0], [2.0, 0.0], [2.0, 1.0], [0.0, 1.0]]), wheelbase=1.0)
    np.testing.assert_allclose(
        square.inflated(0.1).vertices, [[-0.1, -0.1], [2.1, -0.1], [2.1, 1.1], [-0.1, 1.1]]
    )
    robot = Robot.default()
    grown = robot.inflated(0.3)
    # every edge of the grown polygon lies 0.3 outside the matching edge of the robot
    for a, b, ga in zip(robot.vertices, np.roll(robot.vertices, -1, axis=0), grown.vertices, strict=True):
        e = b - a
        n = np.array([e[1], -e[0]]) / np.hypot(*e)
        assert (ga - a) @ n == pytest.approx(0.3)
    assert grown.wheelbase == robot.wheelbase
    with pytest.raises(ValueError):
        robot.inflated(-1.0)


@pytest.mark.parametrize("e_p, e_th", [(0.0, 0.05), (0.1, 0.2), (0.0, 0.36), (0.3, 0.6), (0.05, 1.0)])
def test_error_hull_contains_the_robot_at_every_nearby_pose(e_p, e_th):
    """Body points of the default robot (vertices, edge points, interior points) under
    position errors up to e_p and heading errors up to e_th (the extremes included) stay
    inside the error hull; it is tighter than the uniform inflation by e_p + l_c e_th."""
    robot = Robot.default()
    hull = robot.error_hull(e_p, e_th)
    rng = np.random.default_rng(0)
    v = robot.vertices
    lam = rng.dirichlet(np.ones(len(v)), 2000)
    edge_t = rng.uniform(0, 1, (2000, 1))
    k = rng.integers(0, len(v), 2000)
    points = np.concatenate([v, lam @ v, v[k] + edge_t * (np.roll(v, -1, axis=0)[k] - v[k])])
    dth = rng.uniform(-e_th, e_th, len(points))
    dth[: len(v)] = e_th
    ang = rng.uniform(0, 2 * np.pi, len(points))
    rad = e_p * np.sqrt(rng.uniform(0, 1, len(points)))
    c, s = np.cos(dth), np.sin(dth)
    moved = np.stack([c * points[:, 0] - s * points[:, 1], s * points[:, 0] + c * points[:, 1]], axis=1)
    moved += np.stack([rad * np.cos(ang), rad * np.sin(ang)], axis=1)
    hv = hull.vertices
    edges = np.roll(hv, -1, axis=0) - hv
    # inside a counter-clockwise convex polygon: left of (or on) every edge
    cross = edges[None, :, 0] * (moved[:, None, 1] - hv[None, :, 1]) - edges[None, :, 1] * (
        moved[:, None, 0] - hv[None, :, 0]
    )
    assert np.all(cross >= -1e-9)
    uniform = robot.inflated(e_p + robot.characteristic_length * e_th)
    area = lambda p: 0.5 * abs(np.dot(p[:, 0], np.roll(p[:, 1], -1)) - np.dot(p[:, 1], np.roll(p[:, 0], -1)))  # noqa: E731
    assert area(hv) <= area(uniform.vertices) + 1e-9
