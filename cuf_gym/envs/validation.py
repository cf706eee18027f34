"""Check of the simulation's collision test against the exact swept-arc test.

:func:`compare_with_exact` draws random collision-free poses near the walls (many of them
within the broad phase's capsule radius) and random noisy controls, and for each control
period compares :meth:`Simulation.advance <cuf_gym.envs.simulation.Simulation.advance>`
(Pymunk's broad phase at adaptive substeps, then the exact test on the near substeps) with
:func:`~cuf_gym.geometry.collision.swept_collides` (the exact continuous test of the whole
period). The substep rule makes them agree: no collision missed, none extra.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numpy.typing import NDArray

from ..geometry.collision import collides, swept_collides
from ..geometry.robot import Robot
from ..geometry.workspace import Workspace
from .simulation import DEFAULT_SAFETY_BUFFER, Simulation

__all__ = ["CollisionCheck", "compare_with_exact"]


class CollisionCheck(NamedTuple):
    """Counts of :func:`compare_with_exact`.

    :ivar steps: control periods checked.
    :ivar exact: periods where the exact swept arc collides.
    :ivar simulated: periods where the simulation reports a collision.
    :ivar missed: exact collisions that the simulation missed (must be 0).
    :ivar extra: simulated collisions without an exact one (must be 0).
    :ivar near: periods with a near miss (a clearance below the safety buffer) and no
        collision.
    """

    steps: int
    exact: int
    simulated: int
    missed: int
    extra: int
    near: int


def _sample_poses(
    rng: np.random.Generator, robot: Robot, workspace: Workspace, n: int
) -> NDArray[np.float64]:
    """``n`` poses with the axle centre within ``l_c + 1`` of a wall, on its free side,
    free of collision (exact), uniform heading."""
    segs = workspace.segments
    lengths = np.hypot(*(segs[:, 1] - segs[:, 0]).T)
    l_c = robot.characteristic_length
    out: list[NDArray[np.float64]] = []
    count = 0
    while count < n:
        k = rng.choice(len(segs), size=4 * n, p=lengths / lengths.sum())
        t = rng.uniform(0.0, 1.0, 4 * n)
        d = rng.uniform(0.0, l_c + 1.0, 4 * n)
        th = rng.uniform(-np.pi, np.pi, 4 * n)
        p, q = segs[k, 0], segs[k, 1]
        tangent = (q - p) / lengths[k, None]
        xy = p + t[:, None] * (q - p) + d[:, None] * np.stack([-tangent[:, 1], tangent[:, 0]], axis=1)
        cand = np.column_stack([xy, th])
        cand = cand[~collides(robot, workspace, cand)]
        out.append(cand)
        count += len(cand)
    return np.concatenate(out)[:n]


def compare_with_exact(
    robot: Robot,
    workspace: Workspace,
    n: int = 10_000,
    seed: int = 0,
    safety_buffer: float = DEFAULT_SAFETY_BUFFER,
    T: float = 0.5,
    cu_robot: float = 0.2,
) -> CollisionCheck:
    """Compare the simulation's and the exact collision test over ``n`` random control
    periods (module docstring). Commands are uniform in the robot's limits; each wheel
    speed is then multiplied by ``1 + U[-cu_robot, cu_robot]`` as in the environments."""
    rng = np.random.default_rng(seed)
    sim = Simulation(robot, workspace, safety_buffer)
    poses = _sample_poses(rng, robot, workspace, n)
    v_c = rng.uniform(-robot.v_max, robot.v_max, n)
    w_c = rng.uniform(-robot.w_max, robot.w_max, n)
    half = 0.5 * robot.wheelbase * w_c
    e = 1.0 + rng.uniform(-cu_robot, cu_robot, (n, 2))
    vr, vl = (v_c + half) * e[:, 0], (v_c - half) * e[:, 1]
    v, w = 0.5 * (vr + vl), (vr - vl) / robot.wheelbase
    exact = np.asarray(swept_collides(robot, workspace, poses, v, w, T))
    hits = np.empty(n, dtype=bool)
    near = np.empty(n, dtype=bool)
    for i, ((x, y, a), vi, wi) in enumerate(zip(poses.tolist(), v.tolist(), w.tolist(), strict=True)):
        sim.set_pose(x, y, a)
        step = sim.advance(vi, wi, T)
        hits[i] = step.collided
        near[i] = not step.collided and step.clearance < safety_buffer
    return CollisionCheck(
        steps=n,
        exact=int(exact.sum()),
        simulated=int(hits.sum()),
        missed=int((exact & ~hits).sum()),
        extra=int((hits & ~exact).sum()),
        near=int(near.sum()),
    )
