"""Static (SAT) and continuous swept-arc collision (docs/definitions.md §Collision).

The continuous test is checked against a dense time-stepped brute force. Brute force can
miss a short contact between two samples, the exact sweep cannot, so the comparison is:

* brute force finds a collision  =>  the exact sweep must report one;
* the exact sweep reports one that the brute force (2001 samples) misses  =>  a finer brute
  force (200001 samples) must find it, or the minimum robot-segment distance over the fine
  samples must be below ``speed_bound * dt / 2``: if a contact exists at some ``t*``, the
  nearest sample is within ``dt / 2`` of it and no body point moves faster than
  ``|v| + |w| l_c``, so a larger distance proves the reported contact false.
"""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from cuf_gym.geometry import (
    MAX_COORDINATE,
    Robot,
    Workspace,
    clearance,
    collides,
    integrate_arc,
    swept_collides,
)
from tests.reference import collision as reference

RECT = np.array([[-1.0, -1.0], [3.0, -1.0], [3.0, 1.0], [-1.0, 1.0]])


def _speed_bound(robot: Robot, v, w):
    return np.abs(v) + np.abs(w) * robot.characteristic_length


def _brute(robot, ws, q, v, w, T, n):
    """Sampled collision over ``n`` times in ``[0, T]`` with the static kernel."""
    q, v, w = np.atleast_2d(q), np.atleast_1d(v), np.atleast_1d(w)
    t = np.linspace(0.0, T, n)
    poses = integrate_arc(q[:, None, :], v[:, None], w[:, None], t[None, :])
    return collides(robot, ws, poses.reshape(-1, 3)).reshape(len(q), n).any(axis=1)


def _confirm_exact_hit(robot, ws, q, v, w, T) -> tuple[bool, str]:
    """An exact hit that the coarse brute force missed: finer brute force or a graze."""
    n = 200_001
    if _brute(robot, ws, q, v, w, T, n)[0]:
        return True, "fine brute force hit"
    t = np.linspace(0.0, T, n)
    poses = integrate_arc(q, v, w, t)
    dmin = float(reference.distance(robot.footprint(poses), ws.segments).min())
    bound = float(_speed_bound(robot, v, w)) * (T / (n - 1)) / 2 + 1e-9
    return dmin <= bound, f"min distance {dmin:.3g} vs bound {bound:.3g}"


def _check_against_brute(robot, ws, q, v, w, T, exact, brute):
    missed = np.nonzero(brute & ~exact)[0]
    assert missed.size == 0, (
        f"exact sweep misses {missed.size} brute-force collisions, e.g. "
        f"q={q[missed[0]].tolist()}, v={v[missed[0]]}, w={w[missed[0]]}, T={T}"
    )
    extra = np.nonzero(exact & ~brute)[0]
    for i in extra:
        ok, why = _confirm_exact_hit(robot, ws, q[i], v[i], w[i], T)
        assert ok, f"false positive: q={q[i].tolist()}, v={v[i]}, w={w[i]}, T={T}: {why}"
    return extra.size


# ----------------------------------------------------------------------------------------
# Static collision
# ----------------------------------------------------------------------------------------
@pytest.fixture(scope="module")
def rect():
    return Robot(RECT, wheelbase=2.0)


@pytest.mark.parametrize(
    "seg, hit",
    [
        ([[3.0, -0.5], [5.0, -0.5]], True),  # segment endpoint exactly on the front edge
        ([[3.0, 1.0], [5.0, 2.0]], True),  # endpoint exactly on a vertex
        ([[4.0, 0.0], [3.0, 1.0]], True),  # vertex of the robot touches the segment interior
        ([[0.0, 1.0], [1.0, 1.0]], True),  # collinear with an edge, overlapping
        ([[-3.0, 1.0], [5.0, 1.0]], True),  # collinear, covering an edge
        ([[-3.0, -1.0], [-1.0, -1.0]], True),  # collinear, touching a vertex end to end
        ([[0.0, 0.0], [0.5, 0.2]], True),  # strictly inside
        ([[-5.0, 0.0], [5.0, 0.0]], True),  # crossing through
        ([[3.0 + 1e-9, -0.5], [5.0, -0.5]], False),
        ([[0.0, 1.0 + 1e-9], [1.0, 1.0 + 1e-9]], False),
        ([[-3.0, -1.0], [-1.0 - 1e-9, -1.0]], False),
        ([[4.0 + 1e-9, 0.0], [3.0 + 1e-9, 1.0]], False),
    ],
)
def test_static_touching_and_containment(rect, seg, hit):
    seg = np.array(seg)
    assert collides(rect, Workspace(seg[None]), np.zeros(3)) is hit
    assert collides(rect, Workspace(seg[None, ::-1]), np.zeros(3)) is hit  # direction irrelevant
    # Same configuration shifted by integers (exact in floating point).
    assert collides(rect, Workspace(seg[None] + [7.0, -3.0]), np.array([7.0, -3.0, 0.0])) is hit


def test_static_batch_shapes(rect):
    ws = Workspace.thin_wall([-5.0, 0.0], [5.0, 0.0])
    qs = np.array([[0.0, 0.0, 0.0], [0.0, 3.0, 0.0], [0.0, -1.0, 0.0]])
    out = collides(rect, ws, qs)
    assert out.dtype == np.bool_ and out.shape == (3,)
    assert out.tolist() == [True, False, True]
    assert collides(rect, ws, qs[1]) is False
    assert collides(rect, Workspace(np.zeros((0, 2, 2))), qs).tolist() == [False] * 3


def test_static_matches_numpy_reference(default_robot, rect):
    rng = np.random.default_rng(11)
    segs = np.stack([rng.uniform(-15, 15, (6, 2)), rng.uniform(-15, 15, (6, 2))], axis=1)
    ws = Workspace(segs)
    for robot in (default_robot, rect):
        qs = np.column_stack([rng.uniform(-25, 25, (20000, 2)), rng.uniform(-4, 4, 20000)])
        got = collides(robot, ws, qs)
        ref = reference.overlap(robot.footprint(qs), ws.segments).any(axis=-1)
        assert 0.1 < ref.mean() < 0.9
        np.testing.assert_array_equal(got, ref)


@pytest.mark.parametrize(
    "bad",
    [
        np.zeros(4),
        np.zeros((2, 2)),
        np.zeros((3, 3, 3)),
        np.array([0.0, np.nan, 0.0]),
        np.array([np.inf, 0, 0]),
    ],
)
def test_bad_configurations_raise(rect, bad):
    ws = Workspace.thin_wall([-5.0, 0.0], [5.0, 0.0])
    with pytest.raises(ValueError):
        collides(rect, ws, bad)
    with pytest.raises(ValueError):
        swept_collides(rect, ws, bad, 1.0, 0.0, 1.0)


@pytest.mark.parametrize(
    "bad, match",
    [
        (
            [0.0, 2.0 * MAX_COORDINATE, 0.0],
            r"configuration = \[0.0, 2000000.0, 0.0\] is beyond MAX_COORDINATE",
        ),
        ([0.0, 0.0, -1e7], r"beyond MAX_COORDINATE = 1e\+06"),
        ([[0.0, 0.0, 0.0], [np.nan, 0.0, 0.0]], r"configuration 1 = \[nan, 0.0, 0.0\] is not finite"),
        ([[0.0, 0.0, 0.0], [-np.inf, 0.0, 0.0]], "configuration 1 .* not finite"),
    ],
)
def test_huge_or_nan_configurations_name_the_pose(rect, bad, match):
    """Every collision query rejects coordinates beyond the documented bound (and NaN),
    naming the offending configuration; a pose at the bound is still answered."""
    ws = Workspace.thin_wall([-5.0, 0.0], [5.0, 0.0])
    far = [MAX_COORDINATE, -MAX_COORDINATE, 0.0]
    assert not collides(rect, ws, far) and clearance(rect, ws, far) > 1e5
    with pytest.raises(ValueError, match=match):
        collides(rect, ws, bad)
    with pytest.raises(ValueError, match=match):
        swept_collides(rect, ws, bad, 1.0, 0.0, 1.0)
    if np.ndim(bad) == 1:
        with pytest.raises(ValueError, match=match):
            clearance(rect, ws, bad)


def test_flat_six_vector_is_not_two_configurations(rect):
    """A flat ``(6,)`` array is neither ``(3,)`` nor ``(K, 3)`` and must raise, not be
    read as two configurations of which only the first result is returned."""
    ws = Workspace.thin_wall([-5.0, 0.0], [5.0, 0.0])
    q6 = np.array([0.0, 20.0, 0.0, 0.0, 0.0, 0.0])  # second "pose" collides
    with pytest.raises(ValueError, match=r"shape \(3,\) or \(K, 3\).*got shape \(6,\)"):
        collides(rect, ws, q6)


def test_swept_bad_inputs(rect):
    ws = Workspace.thin_wall([-5.0, 0.0], [5.0, 0.0])
    q = np.array([0.0, 5.0, 0.0])
    for kw in [
        dict(v=np.nan, w=0.0, T=1.0),
        dict(v=1.0, w=np.inf, T=1.0),
        dict(v=1.0, w=0.0, T=-1.0),
        dict(v=1.0, w=0.0, T=np.nan),
    ]:
        with pytest.raises(ValueError):
            swept_collides(rect, ws, q, **kw)


# ----------------------------------------------------------------------------------------
# Continuous collision: hand-made cases
# ----------------------------------------------------------------------------------------
def test_tunnelling_through_thin_wall(rect):
    wall = Workspace.thin_wall([10.0, -5.0], [10.0, 5.0])
    q = np.zeros(3)
    for w in (0.0, 1e-3, -0.02):
        end = integrate_arc(q, 40.0, w, 1.0)
        assert not collides(rect, wall, q) and not collides(rect, wall, end)
        assert swept_collides(rect, wall, q, 40.0, w, 1.0)
    # Backward: starting beyond the wall facing away, driving in reverse through it.
    q2 = np.array([20.0, 0.0, 0.0])
    assert swept_collides(rect, wall, q2, -40.0, 0.0, 1.0)
    assert not swept_collides(rect, wall, q2, 40.0, 0.0, 1.0)
    assert not swept_collides(rect, wall, q2, -5.0, 0.0, 1.0)  # stops short (x=15-1=14 > 10)


def test_endpoint_hits_edge_only(rect):
    # A segment pointing at the middle of the front edge: no robot vertex ever crosses it,
    # only the segment endpoint touches the moving edge.
    ws = Workspace(np.array([[[5.0, 0.0], [20.0, 0.0]]]))
    q = np.zeros(3)
    assert not swept_collides(rect, ws, q, 1.9, 0.0, 1.0)  # front edge reaches x = 4.9
    assert swept_collides(rect, ws, q, 2.1, 0.0, 1.0)
    assert swept_collides(rect, ws, q, 2.0, 0.0, 1.0)  # touches exactly at t = T (closed)
    assert swept_collides(rect, ws, q, 2.2, 0.05, 1.0)  # on an arc


def test_touch_exactly_at_end_counts(rect):
    q = np.zeros(3)
    assert swept_collides(rect, Workspace.thin_wall([6.0, -5.0], [6.0, 5.0]), q, 3.0, 0.0, 1.0)
    assert not swept_collides(
        rect, Workspace.thin_wall([6.0 + 1e-9, -5.0], [6.0 + 1e-9, 5.0]), q, 3.0, 0.0, 1.0
    )


def test_initial_overlap_counts(rect):
    ws = Workspace(np.array([[[0.0, 0.0], [0.5, 0.2]]]))  # strictly inside the robot
    q = np.zeros(3)
    assert swept_collides(rect, ws, q, 0.0, 0.0, 0.0)
    assert swept_collides(rect, ws, q, 5.0, 0.0, 1.0)
    assert swept_collides(rect, ws, q, -3.0, 2.0, 1.0)


def test_rotation_in_place_direction(default_robot):
    # Short segment 12 units to the left of the axle: only the nose (l_c = 14.32) reaches it.
    ws = Workspace.thin_wall([-1.0, 12.0], [1.0, 12.0])
    q = np.zeros(3)
    T = 1.0
    assert not collides(default_robot, ws, q)
    assert swept_collides(default_robot, ws, q, 0.0, np.pi / 2, T)  # counter-clockwise: hit
    assert not swept_collides(default_robot, ws, q, 0.0, -np.pi / 2, T)  # clockwise quarter: no
    assert not swept_collides(default_robot, ws, q, 0.0, -1.4 * np.pi, T)
    assert swept_collides(default_robot, ws, q, 0.0, -1.6 * np.pi, T)  # around the long way
    assert swept_collides(default_robot, ws, q, 0.0, 2.5 * np.pi, T)  # more than a full turn
    assert not swept_collides(default_robot, ws, q, 0.0, 0.3, T)


def test_segment_inside_swept_annulus_only_at_end(rect):
    # Robot turning on a circle about the ICR (0, 10): the far vertex (3, -1) sweeps radius
    # hypot(3, 11). A segment just outside that circle is missed, just inside is hit.
    v, w = 10.0, 1.0  # radius 10
    r_far = np.hypot(3.0, 11.0)
    q = np.zeros(3)
    ang = 0.5
    for r, hit in [(r_far + 1e-6, False), (r_far - 1e-3, True)]:
        p = np.array([0.0, 10.0]) + r * np.array([np.sin(ang), -np.cos(ang)])
        tangent = np.array([np.cos(ang), np.sin(ang)])
        ws = Workspace.thin_wall(p - 0.01 * tangent, p + 0.01 * tangent)
        assert swept_collides(rect, ws, q, v, w, 1.0) is hit


@pytest.mark.parametrize("gap, hit", [(1e-7, False), (-1e-7, True), (1e-3, False), (-1e-3, True)])
def test_vertex_circle_tangent_to_long_segment(rect, gap, hit):
    """Only the far vertex's circle can reach a long segment tangent to it: a penetration
    of 1e-7 must be found (far below what time stepping resolves), a gap of 1e-7 not."""
    v, w = 10.0, 1.0  # ICR (0, 10); the vertex (3, -1) sweeps angles 0.266 .. 1.266 rad
    r = np.hypot(3.0, 11.0) + gap
    ang = 0.8
    p = np.array([0.0, 10.0]) + r * np.array([np.sin(ang), -np.cos(ang)])
    tangent = np.array([np.cos(ang), np.sin(ang)])
    ws = Workspace(np.array([[p - 4.0 * tangent, p + 4.0 * tangent]]))
    q = np.zeros(3)
    assert not collides(rect, ws, q) and not collides(rect, ws, integrate_arc(q, v, w, 1.0))
    assert swept_collides(rect, ws, q, v, w, 1.0) is hit
    assert swept_collides(rect, Workspace(ws.segments[:, ::-1]), q, v, w, 1.0) is hit


@pytest.mark.parametrize("w", [4e-3, 4e-5, -4e-3])
def test_small_turn_rate_is_an_arc_not_a_line(rect, w):
    """Fast motion with a small turn rate: the arc drifts sideways by ~ v T^2 w / 2 = 0.5
    unit and hits a short wall that the straight line passes 0.2 unit away."""
    T = 1.0
    v = 1.0 / (abs(w) * T * T)
    side = np.sign(w)
    end_line = integrate_arc(np.zeros(3), v, 0.0, T)
    end_arc = integrate_arc(np.zeros(3), v, w, T)
    assert abs(end_arc[1] - 0.5 * side) < 0.01
    # A short horizontal wall just outside the straight sweep, beside the final front corner.
    y = side * 1.2
    ws = Workspace.thin_wall([end_line[0] + 1.5, y], [end_line[0] + 2.5, y])
    assert not swept_collides(rect, ws, np.zeros(3), v, 0.0, T)
    assert swept_collides(rect, ws, np.zeros(3), v, w, T)
    assert _brute(rect, ws, np.zeros(3), v, w, T, 20001)[0]


# ----------------------------------------------------------------------------------------
# Continuous collision vs brute force: seeded batch
# ----------------------------------------------------------------------------------------
def _random_cases(rng, robot, segs, k, T):
    lc = robot.characteristic_length
    pick = rng.integers(0, len(segs), k)
    p, q = segs[pick, 0], segs[pick, 1]
    d = q - p
    n = np.stack([-d[:, 1], d[:, 0]], axis=1) / np.hypot(d[:, 0], d[:, 1])[:, None]
    s = rng.uniform(-0.2, 1.2, k)[:, None]
    off = rng.uniform(-(lc + 4.0), lc + 4.0, k)[:, None]
    xy = p + s * d + off * n
    qs = np.column_stack([xy, rng.uniform(-np.pi, np.pi, k)])
    v = rng.uniform(-4.0, 4.0, k) * rng.choice([1.0, 5.0], k) / T
    v[rng.random(k) < 0.08] = 0.0
    kind = rng.random(k)
    w = rng.uniform(-2.0, 2.0, k)
    w[kind < 0.2] = 0.0
    tiny = (kind >= 0.2) & (kind < 0.3)
    w[tiny] = rng.choice([-1.0, 1.0], tiny.sum()) * 10.0 ** rng.uniform(-11, -4, tiny.sum())
    big = kind >= 0.75
    w[big] = rng.uniform(-14.0, 14.0, big.sum()) / T
    return qs, v, w


@pytest.mark.parametrize("robot_name", ["default", "rect"])
def test_swept_vs_brute_force_batch(robot_name, default_robot, rect):
    robot = default_robot if robot_name == "default" else rect
    rng = np.random.default_rng(2024 if robot_name == "default" else 7)
    stats = dict(cases=0, hits=0, sweep_only=0, grazes=0)
    for T in (0.5, 1.0, 2.0):
        centre = rng.uniform(-12, 12, (3, 2))
        ang = rng.uniform(-np.pi, np.pi, 3)
        half = rng.uniform(0.25, 10.0, 3)[:, None]
        u = np.stack([np.cos(ang), np.sin(ang)], axis=1)
        segs = np.stack([centre - half * u, centre + half * u], axis=1)
        ws = Workspace(segs)
        qs, v, w = _random_cases(rng, robot, segs, 2000, T)
        # Keep mostly cases that start free (a start in collision is the easy part).
        start = collides(robot, ws, qs)
        keep = np.nonzero(~start | (rng.random(len(qs)) < 0.1))[0][:700]
        qs, v, w = qs[keep], v[keep], w[keep]
        exact = swept_collides(robot, ws, qs, v, w, T)
        brute = _brute(robot, ws, qs, v, w, T, 2001)
        stats["grazes"] += _check_against_brute(robot, ws, qs, v, w, T, exact, brute)
        # Against all segments iff against one of them.
        per_seg = np.column_stack(
            [swept_collides(robot, Workspace(segs[k : k + 1]), qs, v, w, T) for k in range(len(segs))]
        )
        np.testing.assert_array_equal(exact, per_seg.any(axis=1))
        start = collides(robot, ws, qs)
        end = collides(robot, ws, integrate_arc(qs, v, w, T))
        assert np.all(exact[start | end])
        stats["cases"] += len(qs)
        stats["hits"] += int(exact.sum())
        stats["sweep_only"] += int((exact & ~start & ~end).sum())
    # The sample is informative: plenty of hits, misses and collisions in mid-motion only.
    assert 0.15 * stats["cases"] < stats["hits"] < 0.85 * stats["cases"], stats
    assert stats["sweep_only"] > 0.03 * stats["cases"], stats
    assert stats["grazes"] < 0.02 * stats["cases"], stats


# ----------------------------------------------------------------------------------------
# Continuous collision vs brute force: hypothesis (numpy reference overlap)
# ----------------------------------------------------------------------------------------
@st.composite
def _sweep_case(draw):
    cx, cy = draw(st.floats(-10, 10)), draw(st.floats(-10, 10))
    ang = draw(st.floats(-np.pi, np.pi))
    half = draw(st.floats(0.2, 12.0))
    u = np.array([np.cos(ang), np.sin(ang)])
    seg = np.array([[cx, cy] - half * u, [cx, cy] + half * u])
    s = draw(st.floats(-0.3, 1.3))
    off = draw(st.floats(-20.0, 20.0))
    n = np.array([-u[1], u[0]])
    xy = seg[0] + s * (seg[1] - seg[0]) + off * n
    th = draw(st.floats(-np.pi, np.pi))
    v = draw(st.one_of(st.just(0.0), st.floats(-5.0, 5.0)))
    w = draw(
        st.one_of(
            st.just(0.0),
            st.floats(-1e-5, 1e-5),
            st.floats(-2.0, 2.0),
            st.floats(-15.0, 15.0),
        )
    )
    T = draw(st.sampled_from([0.25, 0.5, 1.0, 2.0]))
    return seg, np.array([xy[0], xy[1], th]), v, w, T


def _shrunk(robot: Robot, eps: float = 1e-9) -> Robot:
    """The robot scaled by ``1 - eps`` about its vertex centroid (a strict subset)."""
    c = robot.vertices.mean(axis=0)
    return Robot(c + (robot.vertices - c) * (1.0 - eps), robot.wheelbase)


@settings(max_examples=400, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(case=_sweep_case(), robot_name=st.sampled_from(["default", "rect"]))
def test_swept_vs_brute_force_hypothesis(case, robot_name, default_robot, rect):
    """Hypothesis steers toward exact touches, where two float evaluations of the same
    predicate may disagree; so a brute-force hit is binding only if the slightly shrunk
    robot also hits (a penetration, not a touch), and an exact hit that the brute force
    misses must be a confirmed graze."""
    seg, q, v, w, T = case
    robot = default_robot if robot_name == "default" else rect
    ws = Workspace(seg[None])
    t = np.linspace(0.0, T, 2001)
    poses = integrate_arc(q, v, w, t)
    brute = bool(reference.overlap(robot.footprint(poses), ws.segments).any())
    brute_strict = bool(reference.overlap(_shrunk(robot).footprint(poses), ws.segments).any())
    assert brute or not brute_strict
    # Reversing the segment's direction changes nothing (collision ignores the free side).
    for segs in (seg[None], seg[None, ::-1]):
        exact = swept_collides(robot, Workspace(segs), q, v, w, T)
        if brute_strict:
            assert exact, (q.tolist(), v, w, T)
        elif exact and not brute:
            ok, why = _confirm_exact_hit(robot, ws, q, v, w, T)
            assert ok, (q.tolist(), v, w, T, why)
