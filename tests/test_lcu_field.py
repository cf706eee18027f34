"""Estimated LCU field: templates, interpolation, combination rules, gradient, cache."""

from __future__ import annotations

import math
import warnings
from dataclasses import replace

import numpy as np
import pytest

from cuf_gym import Robot, Workspace
from cuf_gym.lcu import LCUField, exact_lcu
from cuf_gym.lcu import _field_kernels as fk
from cuf_gym.lcu import templates as tpl
from cuf_gym.lcu.exact import exact_lcu_rays
from cuf_gym.lcu.templates import TemplateGrid, TemplateSpec, load_templates

U_MAX = 3.0  # a small cap keeps the reach, and so the template grids, small
GRID = TemplateGrid(dx=0.5, dy=0.5, n_theta=16, line_dy=0.25, line_n_theta=32, piece_lengths=(1.0, 3.0))


@pytest.fixture(scope="module")
def robot() -> Robot:
    return Robot(np.array([[-1.0, -1.0], [3.0, -1.0], [3.0, 1.0], [-1.0, 1.0]]), wheelbase=2.0)


@pytest.fixture(scope="module")
def cache(tmp_path_factory):
    return tmp_path_factory.mktemp("templates")


@pytest.fixture(scope="module")
def templates(robot, cache):
    return load_templates(TemplateSpec(robot, u_max=U_MAX, grid=GRID), cache=cache, progress=False)


def field_for(robot, templates, segments, **kw) -> LCUField:
    return LCUField(robot, Workspace(np.asarray(segments, dtype=float)), templates=templates, **kw)


def grid_nodes(templates, rng, n, x_half):
    """Random template grid nodes (x, y, theta) with |x| <= x_half, in the segment frame."""
    g = templates.grid
    ax = tpl.axes(g, templates.reach)
    xs = np.arange(-np.floor(x_half / g.dx), np.floor(x_half / g.dx) + 1) * g.dx
    ys, th = ax["y"], ax["theta"]
    return np.stack([rng.choice(xs, n), rng.choice(ys, n), rng.choice(th, n)], axis=1)


def exact(robot, segments, q, direction=1):
    ws = Workspace(np.asarray(segments, dtype=float))
    return exact_lcu(robot, ws, q, float(direction), u_max=U_MAX)


@pytest.mark.parametrize(
    "segments",
    [
        [[[-1.5, 0.0], [1.5, 0.0]]],  # one piece of 3.0
        [[[-1.0, 0.0], [1.0, 0.0]]],  # two pieces of 1.0 centred at -0.5 and 0.5
        [[[-20.0, 0.0], [20.0, 0.0]]],  # long: End / Line rule
    ],
    ids=["one-piece", "two-pieces", "long"],
)
@pytest.mark.parametrize("direction", [1, -1])
def test_exact_at_grid_nodes(robot, templates, segments, direction):
    """At grid nodes interpolation is exact, so the combination rules must reproduce the
    exact LCU: the Piece union-minimum for short segments and (5.1) for long ones."""
    rng = np.random.default_rng(3)
    q = grid_nodes(templates, rng, 300, 8.0)
    est = field_for(robot, templates, segments)(q, direction=direction)
    # within the bisection tolerance: grid nodes put robot vertices exactly on segment
    # endpoints, where touching tests of the union and of its pieces can round differently.
    # The reference is the exact LCU computed the way the templates are built
    # (exact_lcu_rays); exact_lcu's box bisection differs from it by more than the tolerance
    # where the sampled box is not monotone in u (a few % of grid nodes)
    ws = Workspace(np.asarray(segments, dtype=float))
    ref = exact_lcu_rays(robot, ws, q, float(direction), u_max=U_MAX)
    np.testing.assert_allclose(est, ref, atol=2e-3)
    assert np.mean(np.abs(est - exact(robot, segments, q, direction)) <= 2e-3) >= 0.95


def test_rotated_and_shifted_segment(robot, templates):
    """The segment frame is applied correctly: a segment moved rigidly with the robot
    gives the same estimate."""
    rng = np.random.default_rng(4)
    q = rng.uniform([-6, -5, -np.pi], [6, 5, np.pi], (200, 3))
    base = [[[-1.5, 0.0], [1.5, 0.0]]]
    ang, shift = 0.7, np.array([3.0, -2.0])
    rot = np.array([[np.cos(ang), -np.sin(ang)], [np.sin(ang), np.cos(ang)]])
    moved = (np.asarray(base) @ rot.T + shift).tolist()
    qm = np.c_[q[:, :2] @ rot.T + shift, q[:, 2] + ang]
    np.testing.assert_allclose(
        field_for(robot, templates, moved)(qm), field_for(robot, templates, base)(q), atol=1e-4
    )


def test_small_grid_accuracy_in_a_corridor(robot, templates):
    """Off the grid nodes, a coarse grid still tracks the exact LCU of a corridor made of
    many short segments (mean relative error under 15 % with this 0.5-unit grid)."""
    top = np.c_[np.linspace(12, -12, 17), 3.0 + 0.3 * np.sin(np.linspace(0, 5, 17))]
    bottom = np.array([[-12.0, -3.0], [12.0, -3.0]])
    segs = np.concatenate([np.stack([top[:-1], top[1:]], 1), bottom[None]])
    rng = np.random.default_rng(5)
    q = rng.uniform([-8, -2.5, -np.pi], [8, 2.5, np.pi], (600, 3))
    ex = exact(robot, segs, q)
    est = field_for(robot, templates, segs)(q)
    mask = (ex >= 0.05) & (ex < U_MAX)
    assert mask.sum() > 100
    rel = np.abs(est[mask] - ex[mask]) / ex[mask]
    assert rel.mean() < 0.08  # plain linear interpolation: 0.14
    # in collision the estimate stays at 0: zero-aware interpolation does not interpolate
    # up from a 0 node next to a positive one (plain linear interpolation: 5e-3)
    assert np.mean(est[ex == 0]) < 1e-4


def test_zero_aware_rule():
    """A 0 node next to a positive node ``b`` takes the extrapolation ``2 b - c`` of the
    positive side (``c`` the node beyond ``b``) only where that is negative."""
    assert fk._zero_aware(0.0, 1.0, math.nan, 3.0) == (-1.0, 1.0)
    assert fk._zero_aware(1.0, 0.0, 3.0, math.nan) == (1.0, -1.0)
    assert fk._zero_aware(0.0, 1.0, math.nan, 1.5) == (0.0, 1.0)  # 2b - c > 0: kept
    assert fk._zero_aware(0.0, 1.0, math.nan, math.nan) == (0.0, 1.0)  # no node beyond
    assert fk._zero_aware(0.5, 1.0, 7.0, 9.0) == (0.5, 1.0)  # no 0 node


def test_convexity_aware_rule():
    """Between nodes convex on both sides the value moves half-way from the chord to the
    larger one-sided extrapolation (clamped at 0); otherwise it is the zero-aware chord."""
    assert fk._interp4(0.0, 1.0, 2.0, 3.0, 0.25) == (1.25, 1.0)  # linear: the chord
    # kink: chord 0.75 (slope -0.5), right extrapolation 0.5 (slope 0) -> 0.625, -0.25
    assert fk._interp4(3.0, 1.0, 0.5, 0.5, 0.5) == (0.625, -0.25)
    assert fk._interp4(0.0, 2.0, 3.0, 3.5, 0.5) == (2.5, 1.0)  # concave: the chord
    assert fk._interp4(math.nan, 1.0, 0.5, 0.5, 0.5) == (0.75, -0.5)  # no node ahead
    # both extrapolations negative: half-way to 0
    assert fk._interp4(5.0, 1.0, 1.0, 5.0, 0.5) == (0.5, 0.0)
    assert fk._interp4(math.nan, 0.0, 1.0, 3.0, 0.5) == (0.0, 2.0)  # the zero-aware rule
    rng = np.random.default_rng(3)
    for vm, v0, v1, vp, w in rng.uniform(0.0, 3.0, (200, 5)) / [1, 1, 1, 1, 3]:
        assert fk._interp4(vm, v0, v1, vp, w)[0] <= v0 + (v1 - v0) * w + 1e-12  # only lowers


def test_segment_shorter_than_every_piece(robot, templates):
    """A segment shorter than the smallest piece (1.0) takes the larger of the two values
    of the pieces flush with its ends, each of which holds it (a lower bound each)."""
    half = 0.3
    rng = np.random.default_rng(12)
    q = rng.uniform([-5, -5, -np.pi], [5, 5, np.pi], (1000, 3))
    est = field_for(robot, templates, [[[-half, 0.0], [half, 0.0]]])(q)
    left = field_for(robot, templates, [[[-half, 0.0], [1.0 - half, 0.0]]])(q)
    right = field_for(robot, templates, [[[half - 1.0, 0.0], [half, 0.0]]])(q)
    # neither piece overlaps the robot, both are within reach
    free = (left > 0) & (right > 0) & (left < U_MAX) & (right < U_MAX)
    assert free.sum() > 300 and np.any(left[free] != right[free])
    np.testing.assert_allclose(est[free], np.maximum(left, right)[free], rtol=0, atol=1e-9)
    ex = exact(robot, [[[-half, 0.0], [half, 0.0]]], q)
    assert np.mean(np.abs(est - ex) / np.maximum(ex, 0.05)) < 0.05


def test_conservative_never_above_interpolated(robot, templates):
    segs = [[[-1.0, 0.0], [1.0, 0.0]], [[4.0, -3.0], [4.0, 3.0]]]
    rng = np.random.default_rng(6)
    q = rng.uniform([-6, -5, -np.pi], [6, 5, np.pi], (500, 3))
    lin = field_for(robot, templates, segs)(q)
    low = field_for(robot, templates, segs, conservative=True)(q)
    assert np.all(low <= lin + 1e-6)
    assert np.any(low < lin - 1e-3)


def test_gradient_matches_finite_differences(robot, templates):
    segs = [[[-6.0, -2.0], [6.0, -2.0]], [[6.0, 2.5], [-6.0, 2.5]]]
    f = field_for(robot, templates, segs)
    rng = np.random.default_rng(7)
    q = rng.uniform([-4, -1.5, -np.pi], [4, 1.5, np.pi], (300, 3))
    h = 1e-5
    grad = f.gradient(q)
    fd = np.stack(
        [(f(q + [h, 0, 0]) - f(q - [h, 0, 0])) / (2 * h), (f(q + [0, h, 0]) - f(q - [0, h, 0])) / (2 * h)], 1
    )
    close = np.all(np.abs(grad - fd) <= 1e-3 * (1 + np.abs(fd)), axis=1)
    # piecewise-linear interpolant: only points within h of a cell edge or a min/max switch differ
    assert close.mean() > 0.97
    assert np.any(np.abs(grad) > 0.05)  # the field is not flat here


def test_max_over_theta_matches_brute_force(robot, templates):
    segs = [[[-6.0, -2.0], [6.0, -2.0]], [[6.0, 2.5], [-6.0, 2.5]], [[1.0, 0.5], [2.0, 1.0]]]
    f = field_for(robot, templates, segs)
    rng = np.random.default_rng(8)
    xy = rng.uniform([-4, -1.5], [4, 2.0], (40, 2))
    value, theta_m = f.max_over_theta(xy)
    thetas = np.linspace(-np.pi, np.pi, 4096, endpoint=False)
    for i, p in enumerate(xy):
        brute = f(np.c_[np.tile(p, (len(thetas), 1)), thetas]).max()
        assert value[i] <= brute + 2e-3
        # exact zeros on overlapping headings leave narrow admissible windows at low values
        assert value[i] >= brute - 0.02 * max(brute, 0.25)
        assert f(np.r_[p, theta_m[i]]) == pytest.approx(value[i], abs=1e-9)


def test_features_agree_with_separate_calls(robot, templates):
    segs = [[[-6.0, -2.0], [6.0, -2.0]], [[6.0, 2.5], [-6.0, 2.5]]]
    f = field_for(robot, templates, segs)
    q = np.array([0.5, 0.3, 0.2])
    feats = f.features(q, n_scan=64, n_refine=12)
    assert feats[0] == pytest.approx(f(q))
    assert feats[1] == pytest.approx(f(q, direction=-1))
    np.testing.assert_allclose(feats[2:4], f.gradient(q))
    value, theta_m = f.max_over_theta(q[:2], n_scan=64)
    assert feats[4] == pytest.approx(value)
    assert feats[5] == pytest.approx(theta_m)


def test_far_from_every_segment_is_the_cap(robot, templates):
    f = field_for(robot, templates, [[[-1.0, 0.0], [1.0, 0.0]]])
    assert f(np.array([50.0, 50.0, 0.3])) == U_MAX


def test_cache_round_trip(robot, templates, cache, monkeypatch):
    def no_build(*args, **kwargs):
        raise AssertionError("templates were rebuilt although the cache is valid")

    monkeypatch.setattr(tpl, "build_templates", no_build)
    again = load_templates(TemplateSpec(robot, u_max=U_MAX, grid=GRID), cache=cache, reuse=False)
    assert again.key == templates.key
    for a, b in zip(
        [again.line, again.left, again.right, *again.pieces],
        [templates.line, templates.left, templates.right, *templates.pieces],
        strict=True,
    ):
        np.testing.assert_array_equal(a, b)


def _rebuild_counter(monkeypatch):
    calls = []
    real = tpl.build_templates

    def counting(*args, **kwargs):
        calls.append(1)
        return real(*args, **kwargs)

    monkeypatch.setattr(tpl, "build_templates", counting)
    return calls


def test_corrupt_cache_file_is_rebuilt(robot, templates, tmp_path, monkeypatch):
    path = tmp_path / f"{templates.key}.npz"
    path.write_bytes(b"this is not a zip archive")
    calls = _rebuild_counter(monkeypatch)
    with pytest.warns(UserWarning, match="unusable"):
        fresh = load_templates(
            TemplateSpec(robot, u_max=U_MAX, grid=GRID), cache=tmp_path, reuse=False, progress=False
        )
    assert calls == [1]
    np.testing.assert_array_equal(fresh.left, templates.left)
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # the rewritten file is valid now
        load_templates(TemplateSpec(robot, u_max=U_MAX, grid=GRID), cache=tmp_path, reuse=False)


def test_cache_of_another_robot_is_rejected(robot, templates, cache, tmp_path, monkeypatch):
    other = Robot(np.array([[-1.0, -1.0], [2.0, -1.0], [2.0, 1.0], [-1.0, 1.0]]), wheelbase=2.0)
    other_key = TemplateSpec(other, u_max=U_MAX, grid=GRID).key
    # a file of `robot` placed under `other`'s name must not be used for `other`
    (tmp_path / f"{other_key}.npz").write_bytes((cache / f"{templates.key}.npz").read_bytes())
    calls = _rebuild_counter(monkeypatch)
    with pytest.warns(UserWarning, match="another robot"):
        load_templates(
            TemplateSpec(other, u_max=U_MAX, grid=GRID), cache=tmp_path, reuse=False, progress=False
        )
    assert calls == [1]


def test_tampered_values_are_rejected(robot, templates, tmp_path, monkeypatch):
    arrays = {
        "key": np.array(templates.key),
        "line": templates.line,
        "left": templates.left,
        "right": -np.asarray(templates.right),
    }
    arrays.update({f"piece{j}": p for j, p in enumerate(templates.pieces)})
    np.savez(tmp_path / f"{templates.key}.npz", **arrays)
    calls = _rebuild_counter(monkeypatch)
    with pytest.warns(UserWarning, match="outside"):
        load_templates(
            TemplateSpec(robot, u_max=U_MAX, grid=GRID), cache=tmp_path, reuse=False, progress=False
        )
    assert calls == [1]


def test_bad_arguments(robot, templates):
    f = field_for(robot, templates, [[[-1.0, 0.0], [1.0, 0.0]]])
    with pytest.raises(ValueError, match="direction"):
        f(np.zeros(3), direction=0)
    with pytest.raises(ValueError, match="finite"):
        f(np.array([np.nan, 0.0, 0.0]))
    with pytest.raises(ValueError, match="templates were built"):
        LCUField(robot, Workspace([[[0.0, 0.0], [1.0, 0.0]]]), V=0.5, templates=templates)
    with pytest.raises(ValueError, match="increasing"):
        TemplateGrid(piece_lengths=(3.0, 1.0))


def test_lower_bound_pruning_changes_nothing(robot, templates):
    """Stopping the minimum over segments early (lower bounds by distance) must give the
    same values as visiting every near segment."""
    top = np.c_[np.linspace(12, -12, 25), 3.0 + 0.4 * np.cos(np.linspace(0, 7, 25))]
    segs = np.concatenate([np.stack([top[:-1], top[1:]], 1), [[[-12.0, -3.0], [12.0, -3.0]]]])
    f = field_for(robot, templates, segs)
    rng = np.random.default_rng(9)
    q = rng.uniform([-10, -4, -np.pi], [10, 4, np.pi], (2000, 3))
    pruned, grad = f.evaluate(q)
    unpruned = LCUField(
        robot, f.workspace, templates=replace(templates, lower_bound=np.zeros_like(templates.lower_bound))
    )
    full, full_grad = unpruned.evaluate(q)
    np.testing.assert_array_equal(pruned, full)
    np.testing.assert_array_equal(grad, full_grad)
    assert np.all(np.diff(templates.lower_bound, axis=1) >= 0)  # non-decreasing with distance


def test_shipped_templates_load_without_a_build(tmp_path, monkeypatch):
    """The shipped file is found under the default spec's key: a drift of the key (or of
    the file) would make every user rebuild for half an hour."""
    spec = TemplateSpec.default()
    assert spec.key == "37071cccab374e9c2a624ff5"
    assert (tpl._SHIPPED_DIR / f"{spec.key}.npz").is_file()

    def no_build(*args, **kwargs):
        raise AssertionError("the shipped templates were rebuilt")

    monkeypatch.setattr(tpl, "build_templates", no_build)
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # no "unusable" warning either
        shipped = load_templates(spec, cache=tmp_path / "empty", reuse=False)
    assert shipped.key == spec.key and shipped.u_max == 10.0
    assert not (tmp_path / "empty").exists()  # nothing written
    field = LCUField(Robot.default(), Workspace.thin_wall([-20.0, 0.0], [20.0, 0.0]), cache=tmp_path)
    assert field.templates.key == spec.key


def test_unwritable_cache_fails_before_the_build(robot, tmp_path, monkeypatch):
    """A cache folder that cannot be created is reported before any build starts."""
    blocker = tmp_path / "a_file"
    blocker.write_text("not a folder")

    def no_build(*args, **kwargs):
        raise AssertionError("a build started although its result could not be saved")

    monkeypatch.setattr(tpl, "build_templates", no_build)
    spec = TemplateSpec(robot, u_max=U_MAX, grid=replace(GRID, dx=0.75))  # not in any cache
    with pytest.raises(
        ValueError, match=r"cache folder .*a_file/sub cannot be created or written .*CUF_GYM_CACHE"
    ):
        load_templates(spec, cache=blocker / "sub", reuse=False)


def test_concurrent_builds_build_once(robot, templates, tmp_path, monkeypatch):
    """Two loaders of the same missing templates: one builds (under the file lock), the
    other waits and reads its file."""
    import threading
    import time

    calls = []
    arrays = {"line": np.asarray(templates.line), "left": np.asarray(templates.left),
              "right": np.asarray(templates.right)}  # fmt: skip
    arrays.update({f"piece{j}": np.asarray(p) for j, p in enumerate(templates.pieces)})

    def slow_build(spec, **kwargs):
        calls.append(spec.key)
        time.sleep(0.5)  # long enough for the other thread to reach the lock
        return dict(arrays)

    monkeypatch.setattr(tpl, "build_templates", slow_build)
    spec = TemplateSpec(robot, u_max=U_MAX, grid=GRID)
    results, errors = [], []

    def load():
        try:
            results.append(load_templates(spec, cache=tmp_path, reuse=False, progress=False))
        except Exception as exc:  # pragma: no cover - reported below
            errors.append(exc)

    threads = [threading.Thread(target=load) for _ in range(2)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert not errors and len(results) == 2
    assert calls == [spec.key]
    np.testing.assert_array_equal(results[0].left, results[1].left)


def test_template_spec_validates():
    robot = Robot.default()
    for bad in (dict(V=0.0), dict(V=-1.0), dict(T=np.nan), dict(u_max=0.0), dict(n_side=0)):
        (name,) = bad
        with pytest.raises(ValueError, match=f"^{name}"):
            TemplateSpec(robot, **bad)
