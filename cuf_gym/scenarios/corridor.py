"""Random corridor scenarios, fully determined by a seed.

Centre line: starts at the origin heading along ``+x``; ``n_bends`` circular bends at
roughly even spacing along ``length``, each turning by ``U(0.3, 0.9)`` rad with a random
sign on a radius ``U(1, 2) * (width / 2 + 4)`` (so that the offset walls never fold),
joined by straight pieces. The reference path is a cubic spline through the centre line
sampled every 2 units. Walls are the offsets of the path by ``+-width / 2``, extended
8 units behind the start and 17 units beyond the end (the robot's nose is 14.32 ahead
of its axle), closed by end caps into one counter-clockwise boundary, and drawn as
polylines whose segment lengths are drawn from ``U(0.3, 1.7) * wall_segment_length``
(many of them shorter than the robot, like walls of a real map). The robot sits at
every path pose sampled every 1 unit without collision, else the corridor is re-drawn
from the same generator (at most 20 tries, then ``RuntimeError``).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from ..arguments import integer, positive
from ..geometry.collision import collides
from ..geometry.robot import Robot
from ..geometry.workspace import Workspace
from ..path import ReferencePath
from . import Scenario

__all__ = ["MAX_BENDS", "MAX_LENGTH", "MAX_WALL_SEGMENTS", "random_corridor"]

_BACK_EXTENSION = 8.0
_FRONT_EXTENSION = 17.0
_MAX_TRIES = 20
#: Largest ``length`` and ``width`` [unit] of :func:`random_corridor` (the centre line is
#: drawn every 0.1 unit: 10^5 points at this length).
MAX_LENGTH = 10_000.0
#: Most bends of :func:`random_corridor`.
MAX_BENDS = 1000
#: Most segments per wall that :func:`random_corridor` may draw (each at least ``0.3
#: wall_segment_length`` long).
MAX_WALL_SEGMENTS = 100_000


def _centre_line(rng: np.random.Generator, length: float, width: float, n_bends: int) -> NDArray:
    """Centre-line points every 0.1 unit [unit]."""
    ds = 0.1
    n = int(np.ceil(length / ds))
    kappa = np.zeros(n)
    if n_bends > 0:
        slots = length / (n_bends + 1)
        r_min = width / 2 + 4.0
        for k in range(n_bends):
            turn = rng.uniform(0.3, 0.9) * rng.choice([-1.0, 1.0])
            radius = rng.uniform(1.0, 2.0) * r_min
            arc = radius * abs(turn)
            centre = slots * (k + 1) + rng.uniform(-0.25, 0.25) * slots
            i0 = int(max(0.0, centre - arc / 2) / ds)
            i1 = min(n, int((centre + arc / 2) / ds))
            kappa[i0:i1] = np.sign(turn) / radius
    theta = np.concatenate([[0.0], np.cumsum(kappa * ds)])
    steps = ds * np.stack([np.cos(theta[:-1]), np.sin(theta[:-1])], axis=1)
    return np.concatenate([[[0.0, 0.0]], np.cumsum(steps, axis=0)])


def _wall(rng: np.random.Generator, path: ReferencePath, offset: float, seg_len: float) -> NDArray:
    """Offset polyline of the (extended) path at lateral ``offset`` [unit], points ``(K, 2)``."""
    s_lo, s_hi = -_BACK_EXTENSION, path.length + _FRONT_EXTENSION
    stations = [s_lo]
    while stations[-1] < s_hi:
        stations.append(stations[-1] + rng.uniform(0.3, 1.7) * seg_len)
    s = np.clip(np.array(stations), s_lo, s_hi)
    s = np.unique(s)
    q = path.pose(s)
    # Beyond the ends, continue straight along the end headings.
    before, after = s < 0, s > path.length
    q[before, 0] += s[before] * np.cos(q[before, 2])
    q[before, 1] += s[before] * np.sin(q[before, 2])
    extra = s[after] - path.length
    q[after, 0] += extra * np.cos(q[after, 2])
    q[after, 1] += extra * np.sin(q[after, 2])
    return q[:, :2] + offset * np.stack([-np.sin(q[:, 2]), np.cos(q[:, 2])], axis=1)


def random_corridor(
    seed: int,
    *,
    length: float = 80.0,
    width: float = 22.0,
    n_bends: int = 3,
    wall_segment_length: float = 2.0,
    robot: Robot | None = None,
) -> Scenario:
    """A random corridor scenario (see the module docstring), determined by ``seed``.

    :param seed: seed of ``numpy.random.default_rng``.
    :param length: centre-line length [unit].
    :param width: corridor width [unit] (wall to wall; the default robot is ~8.5 wide).
    :param n_bends: number of circular bends.
    :param wall_segment_length: mean wall segment length [unit].
    :param robot: the robot (default :meth:`Robot.default`).
    :returns: a :class:`Scenario` named ``corridor-<seed>``, start at the path start,
        goal at the path end.
    """
    seed = integer(seed, "seed", low=0)
    length = positive(length, "length", "unit", high=MAX_LENGTH)
    width = positive(width, "width", "unit", high=MAX_LENGTH)
    n_bends = integer(n_bends, "n_bends", low=0, high=MAX_BENDS)
    wall_segment_length = positive(wall_segment_length, "wall_segment_length", "unit")
    stations = (length + _BACK_EXTENSION + _FRONT_EXTENSION) / (0.3 * wall_segment_length)
    if stations > MAX_WALL_SEGMENTS:
        raise ValueError(
            f"wall_segment_length={wall_segment_length:g} [unit] along {length:g} unit would draw up to "
            f"{stations:.3g} segments per wall, above MAX_WALL_SEGMENTS = {MAX_WALL_SEGMENTS}"
        )
    if robot is not None and not isinstance(robot, Robot):
        raise TypeError(f"robot must be a Robot or None, got {type(robot).__name__}")
    robot = Robot.default() if robot is None else robot
    rng = np.random.default_rng(seed)
    for _ in range(_MAX_TRIES):
        centre = _centre_line(rng, length, width, n_bends)
        waypoints = centre[:: max(1, int(round(2.0 / 0.1)))]
        if np.hypot(*(waypoints[-1] - centre[-1])) > 1e-9:
            waypoints = np.vstack([waypoints, centre[-1]])
        path = ReferencePath.from_waypoints(np.round(waypoints, 6))
        right = _wall(rng, path, -width / 2, wall_segment_length)
        left = _wall(rng, path, width / 2, wall_segment_length)
        workspace = Workspace.boundary(np.vstack([right, left[::-1]]))
        poses = path.sample_every(1.0)
        if np.any(collides(robot, workspace, poses)):
            continue
        start, goal = path.pose(0.0), path.pose(path.length)
        return Scenario(
            name=f"corridor-{seed}",
            robot=robot,
            workspace=workspace,
            path=path,
            start=tuple(start),
            goal=tuple(goal),
            description=(
                f"random corridor: seed={seed}, length={length}, width={width}, "
                f"n_bends={n_bends}, wall_segment_length={wall_segment_length}"
            ),
        )
    raise RuntimeError(
        f"random_corridor(seed={seed}): no collision-free corridor in {_MAX_TRIES} draws "
        f"(width={width} may be too narrow for the robot)"
    )
