"""Regenerate the shipped scenario files in ``cuf_gym/scenarios/data/``.

Run ``python -m cuf_gym.scenarios.build_data`` (add ``--stats`` to print the exact LCU
statistics quoted below; ~1 s of exact LCU). All scenarios use :meth:`Robot.default`
(pentagon, length 19.32 from x = -5 to the nose at x = 14.32, width 9, ``B = 3``).
Coordinates are rounded to 1e-6 and the paths are built from the rounded waypoints, so
the files are reproducible bit for bit.

Design (world frame, [unit], [rad]); LCU = exact LCU with ``V = 1, T = 0.5`` (forward;
backward ``V = -1`` where stated), measured with ``--stats``:

``passage90`` (docs/planners.md, the planners' 90-degree passage)
    Centre line: straight from (-25, 11) at -45 deg, a circular bend of radius 16 about
    (0, -14 + 16 sqrt 2) replacing the corner (0, -14) of the V, straight at +45 deg to
    (25, 11). The reference path is a spline through that line sampled every 2 units.
    Walls: the centre line offset by +-10.5 (corridor width 21; outer bend radius 26.5,
    inner 5.5), extended 8 units behind the start and 17 beyond the goal, closed by end
    caps; straight walls are single segments, bends polylines of ~1-unit pieces.
    Start (-25, 11, -pi/4), goal (25, 11, pi/4). Along the centre path every 1 unit:
    LCU min 1.51 (entering the bend), median 2.35, max 2.40.

``general`` (the seed's general workspace, Fig. 5.4/5.9/6.7-6.12)
    An irregular polygonal passage, x in [-37, 42], y in [-20, 24] (two side alcoves),
    main channel between a bottom wall near y = -2..-9 and a top wall near y = 7..15,
    with a top narrowing at x = -4..2 (y = 8, 7.5) and a bottom narrowing at x = 24..30
    (y = -1.5). Reference path: spline through (-30, 5), (-25, 5), (-17, 3.8),
    (-8, 1.5), (0, 0), (9, 0.5), (17, 2.5), (26, 4), left to right (length 57.0).
    Start = ``sim1`` = (-25, 5, -0.02) (on the path, s ~= 5); goal = path end.
    ``sim2`` = (-17, 8, -0.2): rear-left corner about 1 unit below the top wall, forward
    LCU 0.18 < LCU_min = 0.2 (recovery triggers at once). ``sim3`` = (9, -3, 0.25):
    rear-right corner near the bottom wall; backward run (``directions["sim3"] = -1``):
    the robot follows the same path with ``v < 0`` toward its start (right to left),
    heading aligned with the path tangent; backward LCU 0.12 (recovery triggers).
    Along the path every 0.5 unit: LCU min 0.36, median 1.37, max 2.23; sim1 1.84.

    What fixed which wall. The seed gives no wall coordinates: the outline follows the
    axes and shapes of its Figs. 5.4(a), 6.8-6.12 (x in [-30, 40], y in [-20, 30], two
    alcoves), the path and the starts are the seed's numbers (sim 1 at [-25, 5, -0.02],
    sim 2 at [-17, 8, -0.2], sim 3 at [9, -3, 0.25]), and the path length (57 unit) fits
    sim 1's 75 s at "almost constant 0.7 unit/s" (52.5 unit from its start). The top
    wall above the sim 2 start, the vertices (-22, 13.5) and (-15, 13.3) (0.5 unit higher
    than the first reconstruction) and (-10, 12.95) (0.15 higher), were refitted to the
    seed's sims 2, 4 and 5 as the verified follower drives them (``python -m
    benchmarks.paper.follower``, ``V = 0.7``): arrival within 1.5 x the seed's 75, 165 and
    70 s and recoveries within 2 of its 3, 3 and 1, over noise seeds 0-4 (tuned) and 5-9
    (held out: 104-106 s, 146-163 s, 96-104 s, one recovery each); raising (-10, 12.95)
    further puts the sim 2 start above LCU_min and then no recovery happens at all. The
    bottom alcove's floor under the sim 3 start, the vertices (10, -11), (14, -10) and
    (19, -8) (2.1, 2.5 and 1 unit lower than the first reconstruction), was refitted to
    the seed's sim 3: with the first floor the robot's right side lay 0.3-0.8 unit above
    it along its whole length, no heading that approaches the path backward (nose down)
    was reachable, and no follower left the alcove (0 of 5 seeds; the seed: 145 s, 2
    recoveries); now sim 3 reaches the end in 101-128 s with 1-3 recoveries over seeds
    0-9. The bump (5, -8.38) is kept: it sets the start's backward LCU 0.12. Still
    guesses: every other vertex; the start LCUs (the seed's first recoveries at about 4 s
    and 1 s suggest values just above 0.2, ours are below, so recovery starts at once);
    the field's magnitude (the seed's Fig. 5.9 peaks near 1.1 and its Fig. 5.4(b) stays in
    0.3-1.0, ours is about twice that: the seed's passage is narrower, but narrowing it
    here slows sims 2-5 further).

``straight`` (seed §6.1 reported result, docs/following.md)
    Path along the x axis from (-10, 0) to (90, 0); start (0, 10, pi/2), i.e.
    ``(y_e, theta_e) = (10, pi/2)``; goal (90, 0, 0). Walls: a rectangle
    [-70, 160] x [-60, 60] (60 units from the path; LCU is capped at 10 there). Robot:
    the default one with the §6.1 limits (``a_max`` 0.1 unit/s^2, ``alpha_max`` 10 rad/s^2:
    the seed ramps ``v`` at 0.1 unit/s^2 and states no angular acceleration limit).

``polynomial`` (seed §6.1 reported result, docs/following.md)
    Path y = x^2 / 9 for x in [-15, 15] (length 60.8, curvature up to 0.22 at the
    vertex), spline through points every unit of x. The seed names only "a polynomial
    path" and gives its Fig. 6.3(a) axes, x in [-15, 15] and y in [0, 25], which hold the
    whole 60-s run at up to 1 unit/s (about 50 units of travel); this parabola is the
    simplest polynomial that fills them with a path that long (the form stays a guess).
    Its 60-s run from the seed's start (``(y_e, theta_e) = (10, pi/2)``, built by
    ``benchmarks.paper.follower``) reaches the end in 59-59.5 s inside the seed's steady-
    state bounds. The scenario's own start is 2 units to the right of the path start,
    heading 0.2 below the path's; goal = path end. Walls: a rectangle [-75, 75] x
    [-60, 85] (60 units from the path). Robot as for ``straight``.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..geometry.robot import Robot
from ..geometry.workspace import Workspace
from ..path import ReferencePath
from . import DATA_DIR, Scenario, save

_ROUND = 6


def _r(a: ArrayLike) -> NDArray:
    return np.round(np.asarray(a, dtype=np.float64), _ROUND) + 0.0  # no negative zeros


def _v_line(radius: float, back: float, front: float, ds: float) -> tuple[NDArray, NDArray]:
    """passage90 centre line (points ~ds apart, left normals), extended ``back``/``front``."""
    corner = np.array([0.0, -14.0])
    d1 = np.array([1.0, -1.0]) / np.sqrt(2)
    d2 = np.array([1.0, 1.0]) / np.sqrt(2)
    p0 = np.array([-25.0, 11.0]) - back * d1
    p3 = np.array([25.0, 11.0]) + front * d2
    t1, t2 = corner - radius * d1, corner + radius * d2
    centre = corner + np.array([0.0, radius * np.sqrt(2)])

    def line(a: NDArray, b: NDArray, n_left: NDArray, last: bool) -> tuple[NDArray, NDArray]:
        n = max(int(np.ceil(np.hypot(*(b - a)) / ds)), 1)
        f = np.linspace(0.0, 1.0, n + 1)[:, None]
        f = f if last else f[:-1]
        return a + f * (b - a), np.tile(n_left, (len(f), 1))

    seg1, nrm1 = line(p0, t1, np.array([1.0, 1.0]) / np.sqrt(2), last=False)
    a0, a1 = np.arctan2(*(t1 - centre)[::-1]), np.arctan2(*(t2 - centre)[::-1])
    n_arc = max(int(np.ceil(radius * abs(a1 - a0) / min(ds, 1.0))), 1)
    ang = np.linspace(a0, a1, n_arc + 1)[:-1]
    arc = centre + radius * np.stack([np.cos(ang), np.sin(ang)], axis=1)
    nrm_arc = -np.stack([np.cos(ang), np.sin(ang)], axis=1)
    seg2, nrm2 = line(t2, p3, np.array([-1.0, 1.0]) / np.sqrt(2), last=True)
    return np.vstack([seg1, arc, seg2]), np.vstack([nrm1, nrm_arc, nrm2])


def passage90() -> Scenario:
    radius, half = 16.0, 10.5
    centre, _ = _v_line(radius, 0.0, 0.0, 2.0)
    path = ReferencePath.from_waypoints(_r(centre))
    wall, normal = _v_line(radius, 8.0, 17.0, 1.0)
    # Straight walls as single segments: keep only the arc samples and the line ends.
    right, left = wall - half * normal, wall + half * normal
    keep = np.ones(len(wall), dtype=bool)
    straight = np.all(np.abs(np.abs(normal) - 1 / np.sqrt(2)) < 1e-12, axis=1) & (
        np.abs(normal[:, 1] - 1 / np.sqrt(2)) < 1e-12
    )
    keep[1:-1] = ~(straight[1:-1] & straight[:-2] & straight[2:])
    polygon = np.vstack([right[keep], left[keep][::-1]])
    workspace = Workspace.boundary(_r(polygon))
    return Scenario(
        name="passage90",
        robot=Robot.default(),
        workspace=workspace,
        path=path,
        start=(-25.0, 11.0, float(_r(-np.pi / 4))),
        goal=(25.0, 11.0, float(_r(np.pi / 4))),
        description=(
            "Seed ch. 3 and 5: 90-degree V-shaped passage, width 21, centre-line "
            "bend radius 16 at the V corner (0, -14); start (-25, 11, -pi/4), goal "
            "(25, 11, pi/4); the path is the centre line (a planner's initial guess)."
        ),
    )


_GENERAL_BOTTOM = [
    (-37, -3), (-30, -2.5), (-25, -4), (-24, -17), (-17, -20), (-16, -5), (-12, -6.5),
    (-5, -9), (0, -9.2), (5, -8.38), (10, -11), (14, -10), (19, -8), (24, -1.5),
    (30, -1.8), (36, -5), (42, -5),
]  # fmt: skip
_GENERAL_TOP = [
    (-37, 14), (-29, 14.5), (-22, 13.5), (-15, 13.3), (-10, 12.95), (-4, 8.0), (2, 7.5),
    (7, 10), (13, 11), (19, 13), (21, 23), (28, 24), (27, 11.2), (34, 11.5), (42, 13),
]  # fmt: skip
_GENERAL_PATH = [(-30, 5), (-25, 5), (-17, 3.8), (-8, 1.5), (0, 0), (9, 0.5), (17, 2.5), (26, 4)]


def general() -> Scenario:
    polygon = np.array(_GENERAL_BOTTOM + _GENERAL_TOP[::-1], dtype=np.float64)
    path = ReferencePath.from_waypoints(np.array(_GENERAL_PATH, dtype=np.float64))
    goal = tuple(float(v) for v in _r(path.pose(path.length)))
    sim1 = (-25.0, 5.0, -0.02)
    return Scenario(
        name="general",
        robot=Robot.default(),
        workspace=Workspace.boundary(polygon),
        path=path,
        start=sim1,
        goal=goal,  # type: ignore[arg-type]
        description=(
            "Seed ch. 6 general workspace (Fig. 6.8-6.12): irregular polygonal passage with "
            "two side alcoves, a top narrowing at x = -4..2 and a bottom narrowing at "
            "x = 24..30; path left to right. sim1: near the path, forward. sim2: near the "
            "top wall, forward LCU < 0.2 (recovery). sim3: near the bottom wall, drives "
            "backward (v < 0) along the same path toward its start (directions: -1)."
        ),
        starts={"sim1": sim1, "sim2": (-17.0, 8.0, -0.2), "sim3": (9.0, -3.0, 0.25)},
        directions={"sim3": -1},
    )


def _sec61_robot() -> Robot:
    """The default robot with the limits of the seed's §6.1 simulations: ``v`` ramped at
    0.1 unit/s^2, ``v`` and ``w_e`` within [-1, 1] and no stated angular acceleration
    limit (10 rad/s^2 here: any turn rate is reached within one period)."""
    r = Robot.default()
    return Robot(r.vertices, r.wheelbase, r.v_max, r.w_max, a_max=0.1, alpha_max=10.0)


def straight() -> Scenario:
    path = ReferencePath.from_waypoints(np.array([[-10.0, 0.0], [90.0, 0.0]]))
    box = np.array([[-70.0, -60.0], [160.0, -60.0], [160.0, 60.0], [-70.0, 60.0]])
    return Scenario(
        name="straight",
        robot=_sec61_robot(),
        workspace=Workspace.boundary(box),
        path=path,
        start=(0.0, 10.0, float(_r(np.pi / 2))),
        goal=(90.0, 0.0, 0.0),
        description=(
            "Seed sec. 6.1: straight path along the x axis from (-10, 0) to (90, 0); start "
            "(y_e, theta_e) = (10, pi/2); walls 60 units away."
        ),
    )


def polynomial() -> Scenario:
    x = np.arange(-15.0, 15.0 + 1e-9, 1.0)
    pts = _r(np.stack([x, x * x / 9.0], axis=1))
    path = ReferencePath.from_waypoints(pts)
    box = np.array([[-75.0, -60.0], [75.0, -60.0], [75.0, 85.0], [-75.0, 85.0]])
    x0, y0, th0 = path.pose(0.0)
    start = tuple(float(v) for v in _r(np.array([x0 + 2.0 * np.sin(th0), y0 - 2.0 * np.cos(th0), th0 - 0.2])))
    goal = tuple(float(v) for v in _r(path.pose(path.length)))
    return Scenario(
        name="polynomial",
        robot=_sec61_robot(),
        workspace=Workspace.boundary(box),
        path=path,
        start=start,  # type: ignore[arg-type]
        goal=goal,  # type: ignore[arg-type]
        description=(
            "Seed sec. 6.1: parabolic path y = x^2 / 9, x in [-15, 15] (seed Fig. 6.3(a)'s axes); "
            "start 2 units right of the path start, heading 0.2 rad below it; walls far away."
        ),
    )


BUILDERS = {"general": general, "passage90": passage90, "polynomial": polynomial, "straight": straight}


def stats(scenario: Scenario) -> dict[str, float]:
    """Exact forward LCU (V = 1, T = 0.5) along the path (every 1 unit for passage90,
    0.5 otherwise) and at the named starts (backward for backward starts)."""
    from ..lcu.exact import exact_lcu

    ds = 1.0 if scenario.name == "passage90" else 0.5
    lcu = exact_lcu(scenario.robot, scenario.workspace, scenario.path.sample_every(ds))
    assert isinstance(lcu, np.ndarray)  # (K, 3) poses: one value per pose
    out = {"min": float(lcu.min()), "median": float(np.median(lcu)), "max": float(lcu.max())}
    for name, pose in scenario.starts.items():
        V = float(scenario.direction(name))
        out[name] = float(exact_lcu(scenario.robot, scenario.workspace, pose, V=V))
    return out


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=DATA_DIR, help="output folder")
    parser.add_argument("--stats", action="store_true", help="print exact LCU statistics")
    args = parser.parse_args(argv)
    for name, build in BUILDERS.items():
        scenario = build()
        scenario.check()
        target = args.out / f"{name}.json"
        save(scenario, target)
        target.chmod(0o644)  # the atomic writer's temp file is private (0600)
        line = f"{name}: {len(scenario.workspace)} segments, path length {scenario.path.length:.2f}"
        if args.stats:
            line += " " + ", ".join(f"{k}={v:.3f}" for k, v in stats(scenario).items())
        print(line)


if __name__ == "__main__":
    main()
