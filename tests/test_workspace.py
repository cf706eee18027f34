"""Workspace: validation, builders, transform and JSON files (docs/definitions.md §Workspace)."""

from __future__ import annotations

import json

import numpy as np
import pytest

from cuf_gym.geometry import MAX_COORDINATE, Workspace

SQUARE = np.array([[0.0, 0.0], [10.0, 0.0], [10.0, 10.0], [0.0, 10.0]])


def _left_normal(seg: np.ndarray) -> np.ndarray:
    d = seg[1] - seg[0]
    return np.array([-d[1], d[0]]) / np.hypot(*d)


def _free_point(seg: np.ndarray, eps: float = 0.1) -> np.ndarray:
    """A point just off the midpoint of a segment, on its free (left) side."""
    return 0.5 * (seg[0] + seg[1]) + eps * _left_normal(seg)


def _inside_square(p: np.ndarray) -> bool:
    return bool(0 < p[0] < 10 and 0 < p[1] < 10)


@pytest.mark.parametrize(
    "segs, match",
    [
        (np.array([[[0.0, 0.0], [1.0, 0.0]], [[2.0, 2.0], [2.0, 2.0]]]), "segment 1 has zero length"),
        (np.array([[[0.0, 0.0], [np.nan, 0.0]]]), r"segment = \[0.0, 0.0, nan, 0.0\] is not finite"),
        (np.array([[[0.0, 0.0], [np.inf, 0.0]]]), "not finite"),
        (np.zeros((3, 4)), "shape"),
        (np.zeros((2, 3, 2)), "shape"),
        (np.zeros((2, 2, 3)), "shape"),
        (np.zeros(4), "shape"),
    ],
)
def test_bad_segments_raise(segs, match):
    with pytest.raises(ValueError, match=match):
        Workspace(segs)


def test_empty_workspace_allowed():
    ws = Workspace(np.zeros((0, 2, 2)))
    assert len(ws) == 0
    assert len(Workspace([])) == 0


def test_empty_workspace_has_no_bounds():
    with pytest.raises(ValueError, match="empty workspace .* has no bounds; add segments"):
        _ = Workspace([]).bounds


@pytest.mark.parametrize("value", [MAX_COORDINATE * 1.5, -1e9, 1e300])
def test_huge_coordinates_raise(value):
    """Endpoints beyond ``MAX_COORDINATE`` are rejected with the segment and the bound;
    endpoints at the bound are accepted."""
    Workspace([[[0.0, 0.0], [MAX_COORDINATE, -MAX_COORDINATE]]])
    with pytest.raises(ValueError, match=r"segment 1 = .* beyond MAX_COORDINATE = 1e\+06"):
        Workspace([[[0.0, 0.0], [1.0, 0.0]], [[0.0, 0.0], [1.0, value]]])


def test_segments_read_only_and_copied():
    src = np.array([[[0.0, 0.0], [1.0, 0.0]]])
    ws = Workspace(src)
    src[0, 0, 0] = 7.0
    assert ws.segments[0, 0, 0] == 0.0
    with pytest.raises(ValueError):
        ws.segments[0, 0, 0] = 1.0


@pytest.mark.parametrize("orientation", ["ccw", "cw"])
def test_boundary_is_ccw_free_inside(orientation):
    poly = SQUARE if orientation == "ccw" else SQUARE[::-1]
    ws = Workspace.boundary(poly)
    assert len(ws) == 4
    # Closed chain.
    np.testing.assert_array_equal(ws.segments[:, 1], np.roll(ws.segments[:, 0], -1, axis=0))
    for seg in ws.segments:
        assert _inside_square(_free_point(seg)), seg
        assert not _inside_square(_free_point(seg, -0.1)), seg
    # Signed area of the chain is positive (counter-clockwise).
    p = ws.segments[:, 0]
    assert 0.5 * np.sum(p[:, 0] * np.roll(p[:, 1], -1) - np.roll(p[:, 0], -1) * p[:, 1]) == pytest.approx(100)


@pytest.mark.parametrize("orientation", ["ccw", "cw"])
def test_obstacle_is_cw_free_outside(orientation):
    poly = SQUARE if orientation == "ccw" else SQUARE[::-1]
    ws = Workspace.obstacle(poly)
    assert len(ws) == 4
    np.testing.assert_array_equal(ws.segments[:, 1], np.roll(ws.segments[:, 0], -1, axis=0))
    for seg in ws.segments:
        assert not _inside_square(_free_point(seg)), seg
        assert _inside_square(_free_point(seg, -0.1)), seg
    p = ws.segments[:, 0]
    assert 0.5 * np.sum(p[:, 0] * np.roll(p[:, 1], -1) - np.roll(p[:, 0], -1) * p[:, 1]) == pytest.approx(
        -100
    )


def test_boundary_bad_input():
    with pytest.raises(ValueError):
        Workspace.boundary(np.zeros((2, 2)))
    with pytest.raises(ValueError):
        Workspace.boundary(np.zeros((4, 3)))
    with pytest.raises(ValueError):  # repeated closing vertex -> zero-length segment
        Workspace.boundary(np.vstack([SQUARE, SQUARE[:1]]))


def test_thin_wall_both_directions():
    ws = Workspace.thin_wall([1.0, 2.0], [4.0, 6.0])
    assert len(ws) == 2
    np.testing.assert_array_equal(ws.segments[0], [[1.0, 2.0], [4.0, 6.0]])
    np.testing.assert_array_equal(ws.segments[1], [[4.0, 6.0], [1.0, 2.0]])
    n0, n1 = _left_normal(ws.segments[0]), _left_normal(ws.segments[1])
    np.testing.assert_allclose(n0, -n1)
    with pytest.raises(ValueError):
        Workspace.thin_wall([1.0, 1.0], [1.0, 1.0])


def test_polyline_and_add():
    pts = np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 2.0]])
    ws = Workspace.polyline(pts)
    np.testing.assert_array_equal(ws.segments, [[[0, 0], [1, 0]], [[1, 0], [1, 2]]])
    both = ws + Workspace.thin_wall([5.0, 5.0], [6.0, 5.0])
    assert len(both) == 4
    np.testing.assert_array_equal(both.segments[:2], ws.segments)
    assert both.bounds == (0.0, 0.0, 6.0, 5.0)
    with pytest.raises(ValueError):
        Workspace.polyline(pts[:1])


def test_transformed():
    ws = Workspace(np.array([[[1.0, 0.0], [2.0, 0.0]]]))
    t = ws.transformed(10.0, -1.0, np.pi / 2)
    np.testing.assert_allclose(t.segments, [[[10.0, 0.0], [10.0, 1.0]]], atol=1e-12)
    # Direction is kept: a rotation preserves the free side.
    b = Workspace.boundary(SQUARE).transformed(3.0, 4.0, 2.0)
    for seg in b.segments:
        c = np.array([5.0, 5.0])
        rot = np.array([[np.cos(2.0), -np.sin(2.0)], [np.sin(2.0), np.cos(2.0)]])
        centre = rot @ c + [3.0, 4.0]
        assert np.dot(_left_normal(seg), centre - 0.5 * (seg[0] + seg[1])) > 0
    # Inverse transform restores.
    back = Workspace(b.segments - [3.0, 4.0]).transformed(0.0, 0.0, -2.0)
    np.testing.assert_allclose(back.segments, Workspace.boundary(SQUARE).segments, atol=1e-12)


def test_equality():
    a = Workspace.boundary(SQUARE)
    assert a == Workspace.boundary(SQUARE.copy())
    assert a != Workspace.obstacle(SQUARE)
    assert a != Workspace.thin_wall([0.0, 0.0], [1.0, 0.0])


def test_save_load_round_trip(tmp_path):
    rng = np.random.default_rng(3)
    segs = rng.uniform(-50, 50, size=(7, 2, 2))
    ws = Workspace(segs)
    path = tmp_path / "sub" / "ws.json"
    ws.save(path)
    data = json.loads(path.read_text())
    assert data["format"] == "cuf_gym.workspace" and data["version"] == 1
    back = Workspace.load(path)
    assert back == ws  # bit-exact floats through JSON
    np.testing.assert_array_equal(back.segments, segs)
    # Overwrite works and leaves no temporary files behind.
    Workspace.boundary(SQUARE).save(path)
    assert Workspace.load(str(path)) == Workspace.boundary(SQUARE)
    assert [p.name for p in path.parent.iterdir()] == ["ws.json"]


GOOD = {"format": "cuf_gym.workspace", "version": 1, "segments": [[[0, 0], [1, 0]]]}


@pytest.mark.parametrize(
    "content",
    [
        "{not json",
        "",
        json.dumps([GOOD]),  # not an object
        json.dumps({**GOOD, "format": "cuf_gym.scenario"}),
        json.dumps({k: v for k, v in GOOD.items() if k != "format"}),
        json.dumps({**GOOD, "version": 2}),
        json.dumps({**GOOD, "version": "1"}),
        json.dumps({k: v for k, v in GOOD.items() if k != "version"}),
        json.dumps({k: v for k, v in GOOD.items() if k != "segments"}),
        json.dumps({**GOOD, "segments": [[0, 0], [1, 0]]}),  # bad shape
        json.dumps({**GOOD, "segments": [[[0, 0], [1]]]}),  # ragged
        json.dumps({**GOOD, "segments": [[[0, 0], [0, 0]]]}),  # zero length
        json.dumps({**GOOD, "segments": "abc"}),
        json.dumps({**GOOD, "segments": None}),
        json.dumps({**GOOD, "segments": {"a": 1}}),
        '{"format": "cuf_gym.workspace", "version": 1, "segments": [[[0, 0], [NaN, 1]]]}',
    ],
)
def test_malformed_file_raises_naming_file(tmp_path, content):
    path = tmp_path / "malformed_ws.json"
    path.write_text(content)
    with pytest.raises(ValueError, match="malformed_ws.json"):
        Workspace.load(path)


def test_non_utf8_file_raises_naming_file(tmp_path):
    """Binary garbage is 'not valid JSON' too: the error must name the file (not a bare
    ``UnicodeDecodeError`` from ``Path.read_text``)."""
    path = tmp_path / "binary_ws.json"
    path.write_bytes(b"\xff\xfe\x00garbage")
    with pytest.raises(ValueError, match="binary_ws.json"):
        Workspace.load(path)


def test_closed_side_is_inside_obstacles_and_outside_the_boundary():
    """Compared with the rectangles' own inequalities on random points (a convex and a
    reflex corner each), and for an open wall and a thin wall."""
    room = Workspace.boundary([[0, 0], [16, 0], [16, 10], [0, 10]])
    ell = Workspace.obstacle([[6, 2], [10, 2], [10, 6], [8, 6], [8, 4], [6, 4]])  # an L: one reflex corner
    ws = room + ell
    pts = np.random.default_rng(4).uniform([-4, -4], [20, 14], (4000, 2))
    x, y = pts.T
    in_ell = ((6 < x) & (x < 10) & (2 < y) & (y < 4)) | ((8 < x) & (x < 10) & (4 <= y) & (y < 6))
    outside = (x < 0) | (x > 16) | (y < 0) | (y > 10)
    np.testing.assert_array_equal(ws.closed_side(pts), in_ell | outside)
    wall = Workspace.polyline([[0.0, 0.0], [5.0, 0.0]])  # free side up (left of P -> Q)
    np.testing.assert_array_equal(wall.closed_side([[2, 1], [2, -1], [6, -1], [-1, -0.5]]), [0, 1, 0, 0])
    thin = Workspace.thin_wall([0.0, 0.0], [5.0, 0.0])
    assert not thin.closed_side([[2, 1], [2, -1], [6, 0]]).any()
    assert not Workspace([]).closed_side([[1.0, 2.0]]).any()
