"""Check of the Pymunk substep collision detection against the exact swept-arc test.

:func:`compare_with_exact` draws random collision-free poses near the walls and random
noisy controls, and for each control period compares
:meth:`Simulation.advance <cuf_gym.envs.simulation.Simulation.advance>` (Pymunk, wall
capsules of radius ``margin``, adaptive substeps) with
:func:`~cuf_gym.geometry.collision.swept_collides` (exact continuous collision). The
substep rule guarantees that Pymunk misses nothing; it may report extra collisions
closer than ``margin`` to a wall, which are all explained when the exact test of the
robot inflated by ``margin`` (a mitred offset polygon, which contains the rounded one)
collides too.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numpy.typing import NDArray

from ..geometry.collision import collides, swept_collides
from ..geometry.robot import Robot
from ..geometry.workspace import Workspace
from .simulation import DEFAULT_MARGIN, Simulation

__all__ = ["CollisionCheck", "compare_with_exact"]


class CollisionCheck(NamedTuple):
    """Counts of :func:`compare_with_exact`.

    :ivar steps: control periods checked.
    :ivar exact: periods where the exact swept arc collides.
    :ivar pymunk: periods where Pymunk reports a collision.
    :ivar missed: exact collisions that Pymunk missed (must be 0).
    :ivar extra: Pymunk collisions without an exact one (within the margin).
    :ivar unexplained: extras where even the inflated robot does not collide (must be 0).
    """

    steps: int
    exact: int
    pymunk: int
    missed: int
    extra: int
    unexplained: int


def _sample_poses(
    rng: np.random.Generator, robot: Robot, workspace: Workspace, n: int, sim: Simulation
) -> NDArray[np.float64]:
    """``n`` poses with the axle centre within ``l_c + 1`` of a wall, on its free side, free
    of collision (Pymunk, i.e. also not within ``margin``), uniform heading."""
    segs = workspace.segments
    lengths = np.hypot(*(segs[:, 1] - segs[:, 0]).T)
    l_c = robot.characteristic_length
    out: list[tuple[float, float, float]] = []
    while len(out) < n:
        k = rng.choice(len(segs), size=4 * n, p=lengths / lengths.sum())
        t = rng.uniform(0.0, 1.0, 4 * n)
        d = rng.uniform(0.0, l_c + 1.0, 4 * n)
        th = rng.uniform(-np.pi, np.pi, 4 * n)
        p, q = segs[k, 0], segs[k, 1]
        tangent = (q - p) / lengths[k, None]
        xy = p + t[:, None] * (q - p) + d[:, None] * np.stack([-tangent[:, 1], tangent[:, 0]], axis=1)
        cand = np.column_stack([xy, th])
        cand = cand[~collides(robot, workspace, cand)]
        for x, y, a in cand.tolist():
            sim.set_pose(x, y, a)
            if not sim.in_collision():
                out.append((x, y, a))
                if len(out) == n:
                    break
    return np.array(out)


def compare_with_exact(
    robot: Robot,
    workspace: Workspace,
    n: int = 10_000,
    seed: int = 0,
    margin: float = DEFAULT_MARGIN,
    T: float = 0.5,
    cu_robot: float = 0.2,
) -> CollisionCheck:
    """Compare Pymunk and exact collision over ``n`` random control periods (module
    docstring). Commands are uniform in the robot's limits; each wheel speed is then
    multiplied by ``1 + U[-cu_robot, cu_robot]`` as in the environments."""
    rng = np.random.default_rng(seed)
    sim = Simulation(robot, workspace, margin)
    poses = _sample_poses(rng, robot, workspace, n, sim)
    v_c = rng.uniform(-robot.v_max, robot.v_max, n)
    w_c = rng.uniform(-robot.w_max, robot.w_max, n)
    half = 0.5 * robot.wheelbase * w_c
    e = 1.0 + rng.uniform(-cu_robot, cu_robot, (n, 2))
    vr, vl = (v_c + half) * e[:, 0], (v_c - half) * e[:, 1]
    v, w = 0.5 * (vr + vl), (vr - vl) / robot.wheelbase
    exact = np.asarray(swept_collides(robot, workspace, poses, v, w, T))
    inflated = np.asarray(swept_collides(robot.inflated(margin), workspace, poses, v, w, T))
    hits = np.empty(n, dtype=bool)
    for i, ((x, y, a), vi, wi) in enumerate(zip(poses.tolist(), v.tolist(), w.tolist(), strict=True)):
        sim.set_pose(x, y, a)
        hits[i] = sim.advance(vi, wi, T)[3]
    return CollisionCheck(
        steps=n,
        exact=int(exact.sum()),
        pymunk=int(hits.sum()),
        missed=int((exact & ~hits).sum()),
        extra=int((hits & ~exact).sum()),
        unexplained=int((hits & ~inflated).sum()),
    )
