"""Tests of cuf_gym.projection: Condition 6.2 (unique orthogonal projection on the path)."""

import math
import time
import warnings

import numpy as np
import pytest

from cuf_gym import Robot, Workspace, scenarios
from cuf_gym.path import ReferencePath
from cuf_gym.projection import projection_report, warn_if_not_unique

ROOM = Workspace.boundary([(-5, -20), (45, -20), (45, 20), (-5, 20)])


def _u_path(half_gap: float, length: float, ds: float = 0.02) -> ReferencePath:
    """Out along y = -half_gap from x = 0 to ``length``, a half circle, back along y = +half_gap."""
    leg = np.arange(0.0, length, ds)
    a = np.arange(-math.pi / 2, math.pi / 2, ds / half_gap)
    return ReferencePath.from_samples(
        np.vstack(
            [
                np.c_[leg, np.full_like(leg, -half_gap)],
                np.c_[length + half_gap * np.cos(a), half_gap * np.sin(a)],
                np.c_[leg[::-1], np.full_like(leg, half_gap)],
            ]
        )
    )


def test_straight_path_in_a_straight_corridor_is_unique() -> None:
    corridor = Workspace.boundary([(-10, -10), (70, -10), (70, 10), (-10, 10)])
    path = ReferencePath.from_waypoints([(0, 0), (60, 0)])
    report = projection_report(path, corridor, Robot.default())
    assert report.unique and report.fraction == 0.0 and report.intervals == ()
    assert report.positions.shape == (0, 2) and report.samples > 500
    assert report.reach == pytest.approx(Robot.default().characteristic_length + 5.0)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert warn_if_not_unique(path, corridor, Robot.default()) is report  # cached, no warning


def test_u_path_is_ambiguous_midway_between_its_legs() -> None:
    path = _u_path(4.0, 30.0)
    report = projection_report(path, ROOM, reach=10.0, spacing=0.25, tolerance=0.8)
    assert not report.unique and 0 < report.fraction < 1
    x, y = report.positions.T
    # beside the legs |d(leg 1) - d(leg 2)| = 2 |y| <= 0.8: exactly the grid rows |y| <= 0.4
    # (behind the start the two ends compete, and they differ by less than 2 |y|)
    legs = (x > 0.5) & (x < 29.5)
    assert np.all(np.abs(y[legs]) <= 0.4 + 1e-9)
    for row in (-0.25, 0.0, 0.25):  # every grid point of these rows along the legs is found
        found = np.sort(x[legs & np.isclose(y, row)])
        assert np.allclose(found, np.arange(0.75, 29.5, 0.25))
    # the competing projections lie on the two legs (AB and CD), the ends included
    first, last = report.intervals[0], report.intervals[-1]
    assert first[0] == pytest.approx(0.0) and first[1] == pytest.approx(30.0, abs=1.0)
    assert last[1] == pytest.approx(path.length) and last[0] == pytest.approx(path.length - 30.0, abs=1.0)
    lo, hi = report.arc_lengths.min(axis=1), report.arc_lengths.max(axis=1)
    assert np.all(hi - lo > report.separation)
    along = (lo <= 31.0) & (hi >= path.length - 31.0)
    assert along.mean() > 0.95  # all but the bend's centre pair a point of each leg


def test_far_second_leg_is_not_a_competitor() -> None:
    # legs 16 apart, a tolerance of 1: only the middle row |y| <= 0.5 is ambiguous, and
    # none of it within reach 7 (it is 7.5 or more from both legs)
    path = _u_path(8.0, 30.0)
    assert projection_report(path, ROOM, reach=7.0).unique
    assert not projection_report(path, ROOM, reach=8.5).unique


def _divided_u(divider_end: float) -> Workspace:
    """A U corridor of two 24-wide lanes around a thin wall along y = 0 from x = -10 to
    ``divider_end``; the bend of the path below is centred at (40, 0)."""
    outer = Workspace.boundary([(-10, -24), (70, -24), (70, 24), (-10, 24)])
    return outer + Workspace.thin_wall((-10, 0), (divider_end, 0))


def test_fig_6_5_divided_corridor() -> None:
    """Fig. 6.5: a divider that reaches the bend's centre gives a unique projection (a);
    one that stops short leaves free space between the legs that projects on both (b)."""
    robot = Robot.default()
    path = _u_path(12.0, 40.0)
    assert projection_report(path, _divided_u(40.0), robot).unique
    report = projection_report(path, _divided_u(26.0), robot)
    assert not report.unique
    x, y = report.positions.T
    assert np.all(x > 26.0) and np.all(x < 40.5) and np.all(np.abs(y) <= 0.5)
    (a, b), *bend, (c, d) = report.intervals
    L = path.length
    assert 26.0 < a < b <= 40.5 and L - 40.5 <= c < d < L - 26.0  # AB on leg 1, CD on leg 2
    # the bend's centre (40, 0) is 12 from every point of the bend: points of it compete
    assert all(40.0 < lo <= hi < 40.0 + 12 * math.pi for lo, hi in bend)
    assert (report.positions == [40.0, 0.0]).all(axis=1).any()
    with pytest.warns(UserWarning, match=r"Condition 6\.2.*intervals s in \[") as record:
        warn_if_not_unique(path, _divided_u(26.0), robot)
    assert f"[{a:.1f}, {b:.1f}]" in str(record[0].message) and record[0].filename == __file__


def test_empty_workspace_is_the_plane() -> None:
    path = _u_path(4.0, 30.0)
    report = projection_report(path, Workspace([]), reach=10.0)
    assert not report.unique and report.positions[:, 0].min() < -4.0  # beyond the ends too


def test_bad_input() -> None:
    path = ReferencePath.from_waypoints([(0, 0), (10, 0)])
    with pytest.raises(ValueError, match="give reach"):
        projection_report(path, ROOM)
    for bad in ({"reach": 0.0}, {"reach": 5.0, "spacing": -1.0}, {"reach": 5.0, "tolerance": math.nan}):
        with pytest.raises(ValueError):
            projection_report(path, ROOM, **bad)
    with pytest.raises(ValueError, match="headings"):
        projection_report(path, ROOM, Robot.default(), headings=0)
    with pytest.raises(TypeError):
        projection_report(path.x, ROOM, reach=5.0)  # type: ignore[arg-type]


@pytest.mark.parametrize("name", ["general", "passage90", "straight", "polynomial"])
def test_shipped_scenarios(name: str) -> None:
    sc = scenarios.load(name)
    projection_report(sc.path, sc.workspace, sc.robot, spacing=4.0)  # compiled kernels, outside the timing
    t = time.perf_counter()
    report = projection_report(sc.path, sc.workspace, sc.robot)
    elapsed = time.perf_counter() - t
    assert report.samples > 1000 and elapsed < 5.0  # measured 0.1-0.15 s; loose for a busy machine
    assert all(0.0 <= lo <= hi <= sc.path.length for lo, hi in report.intervals)
    if name in ("general", "passage90", "straight"):
        # the seed's Figs. 5.8 and 6.7 rely on Condition 6.2 for the general workspace
        assert report.unique, report.describe()
    else:  # the parabola's vertex (radius 4.5) is nearer than the reach 19.3: beyond its centre
        assert not report.unique and report.fraction < 0.03
