"""Exact LCU / CCU (docs/definitions.md): definition, invariances, edge cases, sampling density."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import corridor

from cuf_gym.geometry import Robot, Workspace, collides, swept_collides
from cuf_gym.lcu.exact import DEFAULT_N_SIDE, exact_ccu, exact_lcu

TOL = 1e-3  # library default bisection tolerance
T = 0.5


@pytest.fixture(scope="module")
def narrow() -> Workspace:
    """Corridor of half width 4 for the small rectangle robot."""
    return corridor(half_width=4.0, x0=-30.0, x1=30.0)


@pytest.fixture(scope="module")
def centred_rect() -> Robot:
    """4 x 2 rectangle centred on the axle: symmetric front/back and left/right."""
    return Robot(np.array([[-2.0, -1.0], [2.0, -1.0], [2.0, 1.0], [-2.0, 1.0]]), wheelbase=2.0)


def _free_configs(robot, ws, rng, k, box):
    """``k`` seeded configurations inside ``box = (xmin, xmax, ymin, ymax)`` that start free."""
    out = []
    while len(out) < k:
        q = np.column_stack(
            [
                rng.uniform(box[0], box[1], 4 * k),
                rng.uniform(box[2], box[3], 4 * k),
                rng.uniform(-np.pi, np.pi, 4 * k),
            ]
        )
        out.extend(q[~collides(robot, ws, q)])
    return np.array(out[:k])


def _box_controls(robot, vr, vl, u, n_side, interior=0):
    """Controls ``(v, w)`` on the boundary of the perturbation box at ``u`` (``4 n_side``
    points, including the corners), plus ``interior`` seeded interior points."""
    s = np.linspace(-1.0, 1.0, n_side + 1)[:-1]
    one = np.ones_like(s)
    ab = np.concatenate(
        [
            np.column_stack([s, -one]),
            np.column_stack([one, s]),
            np.column_stack([-s, one]),
            np.column_stack([-one, -s]),
        ]
    )
    if interior:
        ab = np.vstack([ab, np.random.default_rng(0).uniform(-1, 1, (interior, 2))])
    r = vr + ab[:, 0] * abs(vr) * u
    left = vl + ab[:, 1] * abs(vl) * u
    return 0.5 * (r + left), (r - left) / robot.wheelbase


def _box_collides(robot, ws, q, vr, vl, u, n_side=512, interior=0):
    v, w = _box_controls(robot, vr, vl, u, n_side, interior)
    return bool(np.any(swept_collides(robot, ws, np.tile(q, (len(v), 1)), v, w, T)))


# ----------------------------------------------------------------------------------------
# Definition: safe just below the returned value, unsafe just above, monotone in u
# ----------------------------------------------------------------------------------------
@pytest.mark.parametrize(
    "robot_name, V", [("default", 1.0), ("default", -1.0), ("rect", 1.0), ("rect", -1.0)]
)
def test_definition_and_monotone(robot_name, V, default_robot, rect_robot, bend_ws, narrow):
    robot, ws, box = (
        (default_robot, bend_ws, (-30, 15, -6, 6))
        if robot_name == "default"
        else (rect_robot, narrow, (-20, 20, -3, 3))
    )
    rng = np.random.default_rng(17)
    qs = _free_configs(robot, ws, rng, 60, box)
    lcu = exact_lcu(robot, ws, qs, V, T)
    mid = np.nonzero((lcu > 0.02) & (lcu < 9.0))[0][:5]
    assert len(mid) >= 3, lcu
    for i in mid:
        q, u = qs[i], lcu[i]
        # Returned value is a safe lower bound: dense boundary (2048 controls, 16x the
        # library's) and interior points are all collision-free.
        assert not _box_collides(robot, ws, q, V, V, u, interior=200), (q, u)
        # Above u + 2 tol some control of the box collides.
        assert _box_collides(robot, ws, q, V, V, u + 2 * TOL), (q, u)
        # Monotone: safe on a grid below, unsafe on a grid above.
        grid = np.linspace(0.0, 2.0 * u + 0.5, 25)
        safe = np.array([not _box_collides(robot, ws, q, V, V, g, n_side=128) for g in grid])
        first_bad = np.argmin(safe)
        assert not safe[-1] and np.all(safe[:first_bad]) and not np.any(safe[first_bad:]), safe
        assert grid[first_bad - 1] <= u + 2 * TOL and grid[first_bad] > u - 1e-9


def test_ccu_definition_on_arc(default_robot, bend_ws):
    """CCU of a curved nominal (v_r != v_l) obeys the same definition."""
    rng = np.random.default_rng(23)
    qs = _free_configs(default_robot, bend_ws, rng, 40, (-30, 15, -6, 6))
    vr, vl = 1.2, 0.8
    ccu = exact_ccu(default_robot, bend_ws, qs, vr, vl, T)
    mid = np.nonzero((ccu > 0.02) & (ccu < 9.0))[0][:4]
    assert len(mid) >= 2, ccu
    for i in mid:
        assert not _box_collides(default_robot, bend_ws, qs[i], vr, vl, ccu[i], interior=200)
        assert _box_collides(default_robot, bend_ws, qs[i], vr, vl, ccu[i] + 2 * TOL)


# ----------------------------------------------------------------------------------------
# Exact identities and invariances
# ----------------------------------------------------------------------------------------
def test_min_over_single_segments(default_robot, rect_robot, bend_ws):
    rng = np.random.default_rng(5)
    for robot in (default_robot, rect_robot):
        qs = _free_configs(robot, bend_ws, rng, 30, (-30, 15, -6, 6))
        for V in (1.0, -1.0):
            full = exact_lcu(robot, bend_ws, qs, V, T)
            parts = np.array([exact_lcu(robot, Workspace(s[None]), qs, V, T) for s in bend_ws.segments])
            assert np.any(np.argmin(parts, axis=0) != 0)  # more than one segment matters
            # Same bisection midpoints on a monotone predicate: equal up to one bisection step.
            np.testing.assert_allclose(full, parts.min(axis=0), atol=TOL, rtol=0)


def _transform_q(qs, x, y, th):
    c, s = np.cos(th), np.sin(th)
    return np.column_stack([c * qs[:, 0] - s * qs[:, 1] + x, s * qs[:, 0] + c * qs[:, 1] + y, qs[:, 2] + th])


@pytest.mark.parametrize("motion", [(13.0, -7.0, 0.9), (-100.0, 250.0, -2.6), (0.0, 0.0, np.pi)])
def test_rigid_motion_invariance(default_robot, bend_ws, motion):
    rng = np.random.default_rng(31)
    qs = _free_configs(default_robot, bend_ws, rng, 25, (-30, 15, -6, 6))
    moved_ws = bend_ws.transformed(*motion)
    for V in (1.0, -1.0):
        a = exact_lcu(default_robot, bend_ws, qs, V, T)
        b = exact_lcu(default_robot, moved_ws, _transform_q(qs, *motion), V, T)
        assert np.any((a > 0) & (a < 10))
        np.testing.assert_allclose(b, a, atol=2 * TOL, rtol=0)


def _mirror_ws(ws: Workspace) -> Workspace:
    """Mirror about the x axis; swapping P and Q keeps the free side on the left."""
    segs = ws.segments.copy()
    segs[..., 1] *= -1.0
    return Workspace(segs[:, ::-1])


def _mirror_q(qs):
    return qs * np.array([1.0, -1.0, -1.0])


def test_mirror_symmetry(rect_robot, default_robot, narrow, bend_ws):
    # The corridor is its own mirror image (as a directed segment set).
    assert {tuple(s.ravel()) for s in _mirror_ws(narrow).segments} == {
        tuple(s.ravel()) for s in narrow.segments
    }
    rng = np.random.default_rng(41)
    qs = _free_configs(rect_robot, narrow, rng, 40, (-20, 20, -3, 3))
    for V in (1.0, -1.0):
        a = exact_lcu(rect_robot, narrow, qs, V, T)
        b = exact_lcu(rect_robot, narrow, _mirror_q(qs), V, T)
        assert np.sum((a > 0) & (a < 10)) >= 10
        np.testing.assert_allclose(b, a, atol=2 * TOL, rtol=0)
    # Any workspace: mirror the whole scene.
    qs = _free_configs(rect_robot, bend_ws, rng, 30, (-30, 15, -6, 6))
    a = exact_lcu(rect_robot, bend_ws, qs, 1.0, T)
    b = exact_lcu(rect_robot, _mirror_ws(bend_ws), _mirror_q(qs), 1.0, T)
    np.testing.assert_allclose(b, a, atol=2 * TOL, rtol=0)
    # The asymmetric default robot is not mirror-invariant (the check above can fail).
    qd = _free_configs(default_robot, bend_ws, rng, 30, (-30, 15, -6, 6))
    a = exact_lcu(default_robot, bend_ws, qd, 1.0, T)
    b = exact_lcu(default_robot, _mirror_ws(bend_ws), _mirror_q(qd), 1.0, T)
    assert np.max(np.abs(a - b)) > 0.05


def test_backward_equals_forward_of_flipped_symmetric_robot(centred_rect, narrow):
    rng = np.random.default_rng(43)
    qs = _free_configs(centred_rect, narrow, rng, 40, (-20, 20, -3, 3))
    flipped = qs + np.array([0.0, 0.0, np.pi])
    back = exact_lcu(centred_rect, narrow, qs, -1.0, T)
    fwd = exact_lcu(centred_rect, narrow, flipped, 1.0, T)
    assert np.sum((back > 0) & (back < 10)) >= 10
    np.testing.assert_allclose(back, fwd, atol=2 * TOL, rtol=0)


def test_speed_period_trade(default_robot, bend_ws):
    rng = np.random.default_rng(47)
    qs = _free_configs(default_robot, bend_ws, rng, 20, (-30, 15, -6, 6))
    for c in (0.5, 2.0):
        a = exact_lcu(default_robot, bend_ws, qs, c * 1.0, T)
        b = exact_lcu(default_robot, bend_ws, qs, 1.0, c * T)
        np.testing.assert_allclose(a, b, atol=2 * TOL, rtol=0)
    # Slower or shorter means larger (weakly) LCU.
    slow = exact_lcu(default_robot, bend_ws, qs, 0.5, T)
    fast = exact_lcu(default_robot, bend_ws, qs, 1.0, T)
    assert np.all(slow >= fast - 2 * TOL)


def test_ccu_of_straight_nominal_equals_lcu(default_robot, rect_robot, bend_ws):
    rng = np.random.default_rng(53)
    for robot in (default_robot, rect_robot):
        qs = _free_configs(robot, bend_ws, rng, 20, (-30, 15, -6, 6))
        for V in (1.0, -0.7):
            np.testing.assert_array_equal(
                exact_ccu(robot, bend_ws, qs, V, V, T), exact_lcu(robot, bend_ws, qs, V, T)
            )


# ----------------------------------------------------------------------------------------
# Zeros, cap, shapes, backward, options
# ----------------------------------------------------------------------------------------
def test_zero_in_collision_and_when_nominal_collides(rect_robot):
    wall = Workspace.thin_wall([5.0, -5.0], [5.0, 5.0])
    assert exact_lcu(rect_robot, wall, [4.0, 0.0, 0.0]) == 0.0  # overlapping
    assert exact_lcu(rect_robot, wall, [2.0, 0.0, 0.0]) == 0.0  # exactly touching (closed)
    q = np.array([1.7, 0.0, 0.0])  # front edge 0.3 from the wall, nominal moves 0.5
    assert not collides(rect_robot, wall, q)
    assert swept_collides(rect_robot, wall, q, 1.0, 0.0, T)
    assert exact_lcu(rect_robot, wall, q, 1.0, T) == 0.0
    assert exact_ccu(rect_robot, wall, q, 1.0, 1.0, T) == 0.0
    back = exact_lcu(rect_robot, wall, q, -1.0, T)  # backing away is fine
    assert back > 0.1
    # Parallel to the wall the nominal is safe: positive LCU.
    assert exact_lcu(rect_robot, wall, [3.0, 0.0, np.pi / 2], 1.0, T) > 0.0


def test_u_max_cap_in_open_space(default_robot):
    far = Workspace.thin_wall([500.0, 0.0], [500.0, 10.0])
    empty = Workspace(np.zeros((0, 2, 2)))
    q = np.array([0.0, 0.0, 0.3])
    for ws in (far, empty):
        assert exact_lcu(default_robot, ws, q) == 10.0
        assert exact_lcu(default_robot, ws, q, -1.0, u_max=3.5) == 3.5
        assert exact_ccu(default_robot, ws, q, 1.0, 0.2, T, u_max=2.0) == 2.0


def test_u_max_only_caps(default_robot, bend_ws):
    rng = np.random.default_rng(59)
    qs = _free_configs(default_robot, bend_ws, rng, 20, (-30, 15, -6, 6))
    full = exact_lcu(default_robot, bend_ws, qs)
    capped = exact_lcu(default_robot, bend_ws, qs, u_max=1.0)
    assert np.all(capped <= 1.0)
    low = full < 1.0 - 2 * TOL
    assert low.any() and (~low).any()
    np.testing.assert_allclose(capped[low], full[low], atol=2 * TOL)
    assert np.all(capped[~low] >= 1.0 - 2 * TOL)


def test_tol_option(default_robot, bend_ws):
    rng = np.random.default_rng(61)
    qs = _free_configs(default_robot, bend_ws, rng, 15, (-30, 15, -6, 6))
    fine = exact_lcu(default_robot, bend_ws, qs, tol=1e-5)
    coarse = exact_lcu(default_robot, bend_ws, qs, tol=0.05)
    assert np.all(coarse <= fine + 1e-9)  # both are lower bounds of the same value
    assert np.all(fine - coarse <= 0.05 + 1e-5)


def test_scalar_and_batch_shapes(default_robot, bend_ws):
    rng = np.random.default_rng(67)
    qs = _free_configs(default_robot, bend_ws, rng, 12, (-30, 15, -6, 6))
    one = exact_lcu(default_robot, bend_ws, qs[0])
    assert type(one) is float
    batch = exact_lcu(default_robot, bend_ws, qs)
    assert isinstance(batch, np.ndarray) and batch.shape == (12,) and batch.dtype == np.float64
    assert batch[0] == one
    assert exact_lcu(default_robot, bend_ws, qs[:1]).shape == (1,)
    np.testing.assert_array_equal(exact_lcu(default_robot, bend_ws, qs, parallel=True), batch)
    per_row = exact_ccu(default_robot, bend_ws, qs, np.full(12, 1.0), np.linspace(0.5, 1.5, 12), T)
    assert per_row.shape == (12,)
    assert per_row[3] == exact_ccu(default_robot, bend_ws, qs[3], 1.0, np.linspace(0.5, 1.5, 12)[3], T)
    assert exact_lcu(default_robot, bend_ws, np.zeros((0, 3))).shape == (0,)


def test_backward_differs_for_asymmetric_robot(default_robot, bend_ws):
    rng = np.random.default_rng(71)
    qs = _free_configs(default_robot, bend_ws, rng, 30, (-30, 15, -6, 6))
    fwd = exact_lcu(default_robot, bend_ws, qs, 1.0, T)
    back = exact_lcu(default_robot, bend_ws, qs, -1.0, T)
    assert np.all((back >= 0) & (back <= 10))
    assert np.max(np.abs(fwd - back)) > 0.1
    # Facing a wall: forward is 0, backward is positive.
    wall = Workspace.thin_wall([16.0, -20.0], [16.0, 20.0])
    assert exact_lcu(default_robot, wall, [1.5, 0.0, 0.0], 1.0) == 0.0
    assert exact_lcu(default_robot, wall, [1.5, 0.0, 0.0], -1.0) > 0.0


@pytest.mark.parametrize(
    "kwargs",
    [
        dict(q=[0.0, np.nan, 0.0]),
        dict(q=[0.0, 0.0, np.inf]),
        dict(q=[0.0, 0.0]),
        dict(q=[0.0, 0.0, 0.0, 0.0]),
        dict(q=np.zeros((2, 4))),
        dict(q=np.zeros((2, 3, 1))),
        dict(V=0.0),
        dict(V=np.nan),
        dict(V=np.inf),
        dict(T=0.0),
        dict(T=-0.5),
        dict(T=np.nan),
        dict(T=np.inf),
        dict(tol=0.0),
        dict(u_max=0.0),
        dict(u_max=np.nan),
        dict(n_side=0),
    ],
)
def test_bad_inputs_raise(default_robot, bend_ws, kwargs):
    args = dict(q=[0.0, 0.0, 0.0], V=1.0, T=0.5)
    args.update(kwargs)
    q, V, Tp = args.pop("q"), args.pop("V"), args.pop("T")
    with pytest.raises(ValueError):
        exact_lcu(default_robot, bend_ws, q, V, Tp, **args)


def test_ccu_bad_wheel_speeds(default_robot, bend_ws):
    with pytest.raises(ValueError):
        exact_ccu(default_robot, bend_ws, [0.0, 0.0, 0.0], np.nan, 1.0, T)
    with pytest.raises(ValueError):
        exact_ccu(default_robot, bend_ws, [0.0, 0.0, 0.0], 1.0, 1.0, 0.0)


@pytest.mark.parametrize("bad", [[2e6, 0.0, 0.0], [0.0, np.nan, 0.0], [[0.0, 0.0, 0.0], [0.0, -np.inf, 0.0]]])
def test_huge_or_nan_configurations_raise(default_robot, bend_ws, bad):
    """Exact LCU and CCU reject what the collision queries reject, before any bisection."""
    match = "beyond MAX_COORDINATE" if np.isfinite(bad).all() else "not finite"
    with pytest.raises(ValueError, match=match):
        exact_lcu(default_robot, bend_ws, bad)
    with pytest.raises(ValueError, match=match):
        exact_ccu(default_robot, bend_ws, bad, 1.0, 0.5)


def test_flat_six_vector_rejected(default_robot, bend_ws):
    """``q`` of shape ``(6,)`` must raise, not be read as two poses of which one is returned."""
    with pytest.raises(ValueError):
        exact_lcu(default_robot, bend_ws, np.zeros(6))


# ----------------------------------------------------------------------------------------
# Sampling density of the box boundary
# ----------------------------------------------------------------------------------------
def _density_configs(default_robot, rect_robot, bend_ws, narrow):
    rng = np.random.default_rng(2004)
    return [
        (default_robot, bend_ws, _free_configs(default_robot, bend_ws, rng, 20, (-30, 15, -6, 6)), 1.0),
        (default_robot, bend_ws, _free_configs(default_robot, bend_ws, rng, 10, (-30, 15, -6, 6)), -1.0),
        (rect_robot, narrow, _free_configs(rect_robot, narrow, rng, 10, (-20, 20, -3, 3)), 1.0),
        (rect_robot, narrow, _free_configs(rect_robot, narrow, rng, 10, (-20, 20, -3, 3)), -1.0),
    ]


def test_density(default_robot, rect_robot, bend_ws, narrow):
    """Doubling ``n_side`` changes no value by more than 1 % (or the bisection tolerance)."""
    worst = []
    n_mid = 0
    for robot, ws, qs, V in _density_configs(default_robot, rect_robot, bend_ws, narrow):
        a = exact_lcu(robot, ws, qs, V, T, n_side=DEFAULT_N_SIDE)
        b = exact_lcu(robot, ws, qs, V, T, n_side=2 * DEFAULT_N_SIDE)
        n_mid += int(np.sum((a > 0.05) & (a < 10)))
        # More samples can only find more collisions: b is (up to one step) below a.
        assert np.all(b <= a + 2e-3)
        allowed = np.maximum(0.01 * np.maximum(a, b), 2e-3)
        bad = np.abs(a - b) > allowed
        worst += [(float(a[i]), float(b[i]), qs[i].tolist(), V) for i in np.nonzero(bad)[0]]
    assert n_mid >= 25
    assert not worst, f"n_side {DEFAULT_N_SIDE} -> {2 * DEFAULT_N_SIDE} changes: {worst}"
