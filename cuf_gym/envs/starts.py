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

:func:`keyed_start` is the same draw for a sweep of episodes (the benchmark): the
generator is keyed by the episode (so every episode has a stream of its own, the same on
every machine) and the kind is stratified by the episode's index in its cell
(:data:`STRATIFIED_KINDS` in turn, from a phase of the cell's own), so any three
consecutive indices hold every kind. It reports the kind it actually drew (a fallback's
kind, or ``"scenario"`` for the scenario's start).
"""

from __future__ import annotations

import hashlib
import json
import math
from typing import Literal

import numpy as np

from ..geometry.collision import clearance
from ..lcu.field import LCUField
from ..scenarios import Pose, Scenario

__all__ = [
    "DRAWN_KINDS",
    "KINDS",
    "STRATIFIED_KINDS",
    "DrawnKind",
    "StartKind",
    "draw_start",
    "keyed_generator",
    "keyed_start",
]

StartKind = Literal["path", "wall", "backward", "named"]
#: The kind a draw ended with: a :data:`StartKind`, or ``"scenario"`` (the scenario's start,
#: when no kind found a pose).
DrawnKind = Literal["path", "wall", "backward", "named", "scenario"]
DRAWN_KINDS: tuple[DrawnKind, ...] = ("path", "wall", "backward", "named", "scenario")
#: The kinds of :func:`keyed_start`, in turn.
STRATIFIED_KINDS: tuple[StartKind, ...] = ("path", "wall", "backward")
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
    pose, direction, _ = _draw(scenario, rng, field, margin, kind)
    return pose, direction


def _draw(
    scenario: Scenario,
    rng: np.random.Generator,
    field: LCUField | None,
    margin: float,
    kind: StartKind | None,
) -> tuple[Pose, int, DrawnKind]:
    """:func:`draw_start`, and the kind the pose is of."""
    if kind is None:
        names = list(KINDS)
        kind = names[int(rng.choice(len(names), p=list(KINDS.values())))]
    if kind == "named":
        if scenario.starts:
            name = sorted(scenario.starts)[int(rng.integers(len(scenario.starts)))]
            pose = scenario.starts[name]
            if _acceptable(scenario, pose, margin):
                return pose, scenario.direction(name), "named"
        kind = "path"
    for _ in range(_TRIES):
        pose, direction = _candidate(scenario, rng, kind)
        if not _acceptable(scenario, pose, margin):
            continue
        if kind == "wall":
            field = field if field is not None else LCUField(scenario.robot, scenario.workspace)
            if not 0.1 <= field.pair(*pose)[0] <= 0.4:
                continue
        return pose, direction, kind
    if kind != "path":
        return _draw(scenario, rng, field, margin, "path")
    return scenario.start, 1, "scenario"


def keyed_generator(*key: str | int | float) -> np.random.Generator:
    """A generator of its own for ``key`` (strings and numbers): seeded with the SHA-256 of
    the key's JSON text, so equal keys give the same stream on every machine and different
    keys (``("general", 0, 0.1)`` and ``("general", 0, 0.2)``) unrelated streams.

    :raises TypeError: a part of ``key`` is not a string or a number.
    """
    for part in key:
        if isinstance(part, bool) or not isinstance(part, str | int | float):
            raise TypeError(f"key parts must be strings or numbers, got {type(part).__name__} {part!r}")
    digest = hashlib.sha256(json.dumps(list(key)).encode()).digest()
    return np.random.default_rng(int.from_bytes(digest[:16], "little"))


def keyed_start(
    scenario: Scenario,
    cell: tuple[str | int | float, ...],
    index: int,
    field: LCUField | None = None,
    margin: float = 0.2,
) -> tuple[Pose, int, DrawnKind]:
    """The start of episode ``index`` of the cell ``cell`` of a sweep: :func:`draw_start`
    of the kind ``STRATIFIED_KINDS[(index + phase) % 3]`` from :func:`keyed_generator` of
    ``(*cell, index)``. The phase (0, 1 or 2) is drawn from the generator of
    ``("phase", *cell)``: episodes ``i, i + 1, i + 2`` of a cell hold every kind, and
    cells of fewer than 3 episodes start their cycles at different kinds, so that together
    they hold every kind too.

    :param scenario: the scenario.
    :param cell: what the starts are for (e.g. scenario label and noise level).
    :param index: the episode's index in the cell (``>= 0``, e.g. its seed).
    :param field: its estimated LCU field (``"wall"`` starts; built when ``None``).
    :param margin: the env's safety buffer [unit] (starts keep outside it).
    :returns: the pose ``(x, y, theta)`` [unit, unit, rad] (world frame), the direction of
        motion (``+1``/``-1``) and the kind drawn (the stratified kind, or its fallback).
    :raises TypeError: ``index`` is not an integer, or a part of ``cell`` not a string or
        a number.
    :raises ValueError: ``index < 0``.
    """
    if isinstance(index, bool) or not isinstance(index, int | np.integer):
        raise TypeError(f"index must be an integer, got {type(index).__name__}")
    if index < 0:
        raise ValueError(f"index must be >= 0, got {index}")
    phase = int(keyed_generator("phase", *cell).integers(len(STRATIFIED_KINDS)))
    kind = STRATIFIED_KINDS[(int(index) + phase) % len(STRATIFIED_KINDS)]
    return _draw(scenario, keyed_generator(*cell, int(index)), field, margin, kind)
