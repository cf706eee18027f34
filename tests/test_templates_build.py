"""Template build: the fast build against the exact LCU computed by bisection (exact_lcu),
its specialised sweep test against the general one, the coarse stand-in, the CLI."""

from __future__ import annotations

import json
import math
import warnings

import numpy as np
import pytest
from numba import njit

from cuf_gym import Robot, Workspace
from cuf_gym.cli import main as cli_main
from cuf_gym.geometry import _kernels as K
from cuf_gym.lcu import LCUField, exact_lcu
from cuf_gym.lcu import _build_kernels as bk
from cuf_gym.lcu import templates as tpl
from cuf_gym.lcu.templates import TemplateGrid, TemplateSpec

U_MAX = 3.0
GRID = TemplateGrid(dx=0.5, dy=0.5, n_theta=16, line_dy=0.25, line_n_theta=32, piece_lengths=(1.0, 3.0))


@pytest.fixture(scope="module")
def robot() -> Robot:
    """Asymmetric, with the axle near the back: ends and sides differ."""
    return Robot(np.array([[-1.0, -1.2], [3.0, -0.8], [3.5, 0.3], [-1.0, 1.0]]), wheelbase=2.0)


@pytest.fixture(scope="module")
def spec(robot) -> TemplateSpec:
    return TemplateSpec(robot, u_max=U_MAX, grid=GRID)


@pytest.fixture(scope="module")
def built(spec):
    return tpl.build_templates(spec, progress=False)


def _old_way(spec, name, idx, direction):
    """exact_lcu (bisection over boxes, the general kernel) at nodes ``idx`` of ``name``."""
    jobs = {n: (ws, qs) for n, ws, qs in tpl._jobs(spec.grid, spec.reach)}
    ws, qs = jobs[name]
    return exact_lcu(spec.robot, ws, qs[idx], direction * spec.V, spec.T, u_max=spec.u_max, parallel=True)


@pytest.mark.parametrize("name", ["line", "left", "right", "piece0", "piece1"])
@pytest.mark.parametrize("d", [0, 1])
def test_build_matches_exact_lcu(spec, built, name, d):
    """At random nodes the built values are the exact LCU within the bisection tolerance,
    except where the sampled box is not monotone in u; there the build finds the lower
    threshold, so it may be below the old value but above it only rarely and slightly."""
    values = built[name][d].ravel()
    rng = np.random.default_rng(7 + d)
    idx = rng.choice(values.size, min(values.size, 1500), replace=False)
    ref = _old_way(spec, name, idx, 1 if d == 0 else -1)
    diff = values[idx] - ref
    assert np.mean(np.abs(diff) <= 2.5e-3) >= 0.97
    assert np.mean(diff > 2.5e-3) <= 0.01
    assert np.max(np.abs(diff)) <= 0.1 * U_MAX
    if name == "line":
        np.testing.assert_allclose(values[idx], ref, atol=2.5e-3)


def test_settled_nodes_are_exact(spec, built):
    """Nodes settled from the Line template (u_max far away or where the reachable part of
    the line lies inside the obstacle) equal the exact LCU there."""
    jobs = {n: qs for n, _, qs in tpl._jobs(spec.grid, spec.reach)}
    ax = tpl.axes(spec.grid, spec.reach)
    iy = np.rint((ax["y"] - ax["line_y"][0]) / spec.grid.line_dy).astype(int)
    step = spec.grid.line_n_theta // spec.grid.n_theta
    for name in ("left", "piece1"):
        line3 = built["line"][0].astype(np.float64)[np.clip(iy, 0, built["line"].shape[1] - 1)][:, ::step]
        line3[(iy < 0) | (iy >= built["line"].shape[1])] = U_MAX
        todo, _ = tpl._plan(name, spec, line3)
        settled = np.flatnonzero(~todo.ravel())
        assert 0 < len(settled) < todo.size
        idx = np.random.default_rng(1).choice(settled, min(800, len(settled)), replace=False)
        ref = _old_way(spec, name, idx, 1)
        np.testing.assert_allclose(built[name][0].ravel()[idx], ref, atol=2.5e-3)
        assert len(jobs[name]) == todo.size


@njit
def _both(verts, xs, qs, vs, ws, T):
    n = qs.shape[0]
    out = np.zeros((n, 2), np.bool_)
    m = verts.shape[0]
    for i in range(n):
        x, y, th = qs[i, 0], qs[i, 1], qs[i, 2]
        poly = np.empty_like(verts)
        K.place(verts, x, y, th, poly)
        out[i, 0] = K.sweep_hits_segment(poly, x, y, th, vs[i], ws[i], T, xs[i, 0], 0.0, xs[i, 1], 0.0)
        edges = np.empty((m, 3))
        for a in range(m):
            b = a + 1 if a + 1 < m else 0
            edges[a, 0] = poly[b, 0] - poly[a, 0]
            edges[a, 1] = poly[b, 1] - poly[a, 1]
            edges[a, 2] = edges[a, 0] ** 2 + edges[a, 1] ** 2
        out[i, 1] = bk._sweep_hit(poly, edges, xs[i, 0], xs[i, 1], (True, True), x, y, th, vs[i], ws[i], T)
    return out


def test_axis_sweep_agrees_with_general_sweep():
    """The x-axis sweep test of the build kernels decides like the general one."""
    rng = np.random.default_rng(3)
    n = 200_000
    qs = np.stack([rng.uniform(-20, 20, n), rng.uniform(-20, 20, n), rng.uniform(-np.pi, np.pi, n)], 1)
    xs = np.sort(rng.uniform(-10, 10, (n, 2)), axis=1)
    xs[: n // 4, 1] = 1e4
    xs[n // 4 : n // 2, 0] = -1e4
    vs = rng.uniform(-11, 11, n)
    ws = rng.uniform(-8, 8, n) * (rng.random(n) < 0.95)
    out = _both(Robot.default().vertices, xs, qs, vs, ws, 0.5)
    assert 0.1 < out[:, 0].mean() < 0.9
    np.testing.assert_array_equal(out[:, 0], out[:, 1])


def test_in_arc_matches_atan2():
    rng = np.random.default_rng(4)
    for _ in range(20_000):
        a0, ai = rng.uniform(-np.pi, np.pi, 2)
        sweep = rng.uniform(-6.2, 6.2)
        rx, ry, ix, iy = math.cos(a0), math.sin(a0), 2 * math.cos(ai), 2 * math.sin(ai)
        ang = math.atan2(rx * iy - ry * ix, rx * ix + ry * iy)
        want = (
            (ang + (2 * math.pi if ang < 0 else 0)) <= sweep
            if sweep > 0
            else (ang - (2 * math.pi if ang > 0 else 0)) >= sweep
        )
        r1x, r1y = math.cos(a0 + sweep), math.sin(a0 + sweep)
        assert bk._in_arc(rx, ry, ix, iy, sweep, r1x, r1y) == want


def test_spec_round_trip(spec):
    again = tpl.spec_from_dict(json.loads(json.dumps(tpl.spec_to_dict(spec))))
    assert again == spec and again.key == spec.key


def test_coarse_stand_in(robot, tmp_path, monkeypatch):
    """missing='coarse' returns flagged coarse templates at once, with a warning, and asks
    for a background build of the full ones; the field says which it uses."""
    started = []
    monkeypatch.setattr(
        tpl, "start_background_build", lambda spec, cache=None: started.append(spec.key) or True
    )
    spec = TemplateSpec(robot, u_max=U_MAX, grid=GRID)
    with pytest.warns(UserWarning, match="COARSE"):
        coarse = tpl.load_templates(spec, cache=tmp_path, progress=False, missing="coarse")
    assert coarse.coarse and coarse.grid.dx == tpl.COARSE_GRID.dx and started == [spec.key]
    ws = Workspace([[[-10.0, -3.0], [10.0, -3.0]]])
    with pytest.warns(UserWarning, match="COARSE"):
        field = LCUField(robot, ws, u_max=U_MAX, grid=GRID, cache=tmp_path)
    assert field.coarse and field.conservative
    q = np.random.default_rng(5).uniform([-8.0, -1.5, -np.pi], [8.0, 3.0, np.pi], (400, 3))
    est, ex = field(q), exact_lcu(robot, ws, q, u_max=U_MAX)
    assert np.mean(est <= ex + 2e-3) >= 0.98  # conservative: (almost) never above the exact LCU
    assert np.mean(est) > 0.3 * np.mean(ex)
    full = tpl.load_templates(spec, cache=tmp_path, progress=False)  # builds now
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert not LCUField(robot, ws, u_max=U_MAX, grid=GRID, cache=tmp_path).coarse
    assert not full.coarse


def test_background_build_writes_the_file(robot, tmp_path):
    spec = tpl.coarse_spec(TemplateSpec(robot, u_max=1.0, grid=GRID))
    assert tpl.start_background_build(spec, tmp_path)
    assert not tpl.start_background_build(spec, tmp_path)  # once per process
    proc = tpl._BACKGROUND[spec.key, str(tmp_path)]
    assert proc.wait(timeout=300) == 0, (tmp_path / f"{spec.key}.log").read_text()
    assert (tmp_path / f"{spec.key}.npz").is_file()


def test_cli_templates(robot, tmp_path, capsys):
    path = tmp_path / "robot.json"
    path.write_text(json.dumps({"robot": robot.to_dict()}))
    assert cli_main(["templates", "--robot", str(path), "--u-max", "1", "--coarse", "--no-progress",
                     "--cache", str(tmp_path)]) == 0  # fmt: skip
    key = tpl.coarse_spec(TemplateSpec(robot, u_max=1.0)).key
    assert key in capsys.readouterr().out and (tmp_path / f"{key}.npz").is_file()
    path.write_text("{not json")
    assert cli_main(["templates", "--robot", str(path), "--cache", str(tmp_path)]) == 2


def test_grid_not_nested_in_the_line_grid(robot):
    """3-D nodes that are not Line nodes get their own line values: same results."""
    grid = TemplateGrid(dx=0.5, dy=0.3, n_theta=12, line_dy=0.25, line_n_theta=32, piece_lengths=(1.0,))
    spec = TemplateSpec(robot, u_max=1.0, grid=grid)
    assert tpl._line_lookup(grid) is None
    built = tpl.build_templates(spec, progress=False)
    idx = np.random.default_rng(2).choice(built["left"][0].size, 600, replace=False)
    ref = _old_way(spec, "left", idx, 1)
    assert np.mean(np.abs(built["left"][0].ravel()[idx] - ref) <= 2.5e-3) >= 0.97
