"""Checks and task defaults shared by the agents' parameter dataclasses."""

from __future__ import annotations

from dataclasses import fields, replace
from typing import Any, TypeVar

from cuf_gym.arguments import integer, positive
from cuf_gym.envs.config import check_cu_robot
from cuf_gym.envs.task import Task

__all__ = ["check_direction", "check_fraction", "check_positive", "fill_from_task"]

P = TypeVar("P")


def check_positive(params: Any, name: str) -> None:
    """Unless ``params.<name>`` is ``None``: ``TypeError`` if it is not a number (numpy
    scalars are; bools are not), ``ValueError`` unless finite and > 0; stored as a float."""
    value = getattr(params, name)
    if value is not None:
        object.__setattr__(params, name, positive(value, f"{type(params).__name__}.{name}"))


def check_fraction(params: Any, name: str) -> None:
    """Unless ``params.<name>`` is ``None`` (the env's): a control-uncertainty fraction of
    the wheel speeds in ``[0, 1)`` such as ``cu_robot``
    (:func:`~cuf_gym.envs.config.check_cu_robot`); stored as a float."""
    value = getattr(params, name)
    if value is not None:
        object.__setattr__(params, name, check_cu_robot(value, f"{type(params).__name__}.{name}"))


def check_direction(params: Any) -> None:
    """Unless ``params.direction`` is ``None`` (the env's): ``+1`` or ``-1`` (an integer, or
    a float that holds one), stored as an int; ``TypeError``/``ValueError`` otherwise."""
    value = params.direction
    if value is not None:
        direction = integer(value, f"{type(params).__name__}.direction")
        if direction not in (1, -1):
            raise ValueError(f"{type(params).__name__}.direction must be +1, -1 or None, got {value!r}")
        object.__setattr__(params, "direction", direction)


def fill_from_task(params: P, task: Task) -> P:
    """``params`` with the fields left ``None`` that a task defines filled from it:
    ``l_c`` (the robot's characteristic length [unit]) and ``cu_robot`` (the env's)."""
    defaults = {"l_c": task.robot.characteristic_length, "cu_robot": task.cu_robot}
    names = {f.name for f in fields(params)}  # type: ignore[arg-type]
    fill = {k: v for k, v in defaults.items() if k in names and getattr(params, k) is None}
    return replace(params, **fill) if fill else params  # type: ignore[type-var]
