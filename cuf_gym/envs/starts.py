"""Start poses drawn from a generator: the ``starts="random"`` option of the envs.

Each draw picks a kind, then a pose of that kind that the robot can start from (its
polygon farther than the safety buffer ``margin`` plus ``_CLEARANCE`` from every wall, inside
the workspace bounds):

- ``"path"`` (probability 0.35): near the reference path, forward, at arc length
  ``s ~ U(0, 0.7 length)``, lateral offset ``U(-2, 2)`` unit, heading error
  ``U(-0.3, 0.3)`` rad;
- ``"wall"`` (0.3): near the walls, forward, offset ``U(-7, 7)``, heading error
  ``U(-0.5, 0.5)``, with an estimated forward LCU in ``[0.1, 0.4]`` (below the seed's
  ``LCU_min = 0.2`` part of the time, so recovery is needed);
- ``"backward"`` (0.2): near the path at ``s ~ U(0.3, 1) length``, heading along the
  path, driving backward toward the path start (direction ``-1``);
- ``"named"`` (0.15): one of the scenario's named starts with its direction (a
  ``"path"`` draw when the scenario has none).

A kind that finds no pose in ``_TRIES`` draws falls back to ``"path"``, then to the
scenario's start.
"""

from __future__ import annotations

import math
from typing import Literal

import numpy as np

from ..geometry.collision import clearance
from ..lcu.field import LCUField
from ..scenarios import Pose, Scenario

__all__ = ["KINDS", "StartKind", "draw_start"]

StartKind = Literal["path", "wall", "backward", "named"]
#: Kinds and their probabilities.
KINDS: dict[StartKind, float] = {"path": 0.35, "wall": 0.3, "backward": 0.2, "named": 0.15}
_CLEARANCE = 0.05  # [unit] beyond the collision margin
_TRIES = 200
#: Per kind: arc length range (fraction of the length), largest |lateral offset| [unit],
#: largest |heading error| [rad], direction of motion.
_SPECS: dict[str, tuple[tuple[float, float], float, float, int]] = {
    "path": ((0.0, 0.7), 2.0, 0.3, 1),
    "wall": ((0.0, 0.7), 7.0, 0.5, 1),
    "backward": ((0.3, 1.0), 2.0, 0.3, -1),
}


def _candidate(scenario: Scenario, rng: np.random.Generator, kind: StartKind) -> tuple[Pose, int]:
    (lo, hi), offset_max, dth_max, direction = _SPECS[kind]
    path = scenario.path
    s = rng.uniform(lo, hi) * path.length
    offset, dth = rng.uniform(-offset_max, offset_max), rng.uniform(-dth_max, dth_max)
    x, y, th = path.pose(s)
    pose = (float(x - offset * math.sin(th)), float(y + offset * math.cos(th)), float(th + dth))
    return pose, direction


def _acceptable(scenario: Scenario, pose: Pose, margin: float) -> bool:
    x0, y0, x1, y1 = scenario.workspace.bounds
    if not (x0 <= pose[0] <= x1 and y0 <= pose[1] <= y1):
        return False
    return clearance(scenario.robot, scenario.workspace, pose) > margin + _CLEARANCE


def draw_start(
    scenario: Scenario,
    rng: np.random.Generator,
    field: LCUField | None = None,
    margin: float = 0.2,
    kind: StartKind | None = None,
) -> tuple[Pose, int]:
    """A start pose ``(x, y, theta)`` [unit, unit, rad] (world frame) and its direction of
    motion (``+1``/``-1``), drawn from ``rng`` (see the module docstring).

    :param scenario: the scenario.
    :param rng: the generator every choice comes from (same state, same start).
    :param field: its estimated LCU field (``"wall"`` starts; built when ``None``).
    :param margin: the env's safety buffer [unit] (starts keep outside it).
    :param kind: draw this kind instead of a random one.
    """
    if kind is None:
        names = list(KINDS)
        kind = names[int(rng.choice(len(names), p=list(KINDS.values())))]
    if kind == "named":
        if scenario.starts:
            name = sorted(scenario.starts)[int(rng.integers(len(scenario.starts)))]
            pose = scenario.starts[name]
            if _acceptable(scenario, pose, margin):
                return pose, scenario.direction(name)
        kind = "path"
    for _ in range(_TRIES):
        pose, direction = _candidate(scenario, rng, kind)
        if not _acceptable(scenario, pose, margin):
            continue
        if kind == "wall":
            field = field if field is not None else LCUField(scenario.robot, scenario.workspace)
            if not 0.1 <= field.pair(*pose)[0] <= 0.4:
                continue
        return pose, direction
    if kind != "path":
        return draw_start(scenario, rng, field, margin, "path")
    return scenario.start, 1
