"""Checks and task defaults shared by the agents' parameter dataclasses."""

from __future__ import annotations

import math
from dataclasses import fields, replace
from typing import Any, TypeVar

from cuf_gym.envs.task import Task

__all__ = ["check_fraction", "check_positive", "fill_from_task"]

P = TypeVar("P")


def check_positive(params: Any, name: str) -> None:
    """``ValueError`` unless ``params.<name>`` is ``None`` or a finite number > 0."""
    value = getattr(params, name)
    if value is not None and not (isinstance(value, int | float) and math.isfinite(value) and value > 0):
        raise ValueError(f"{type(params).__name__}.{name} must be a finite number > 0, got {value!r}")


def check_fraction(params: Any, name: str) -> None:
    """``ValueError`` unless ``params.<name>`` is ``None`` or a finite number >= 0 (a
    fraction of the wheel speeds, such as ``cu_robot``)."""
    value = getattr(params, name)
    if value is not None and not (isinstance(value, int | float) and math.isfinite(value) and value >= 0):
        raise ValueError(
            f"{type(params).__name__}.{name} must be a finite fraction >= 0 (e.g. 0.2), got {value!r}; "
            "leave it None to use the env's"
        )


def fill_from_task(params: P, task: Task) -> P:
    """``params`` with the fields left ``None`` that a task defines filled from it:
    ``l_c`` (the robot's characteristic length [unit]) and ``cu_robot`` (the env's)."""
    defaults = {"l_c": task.robot.characteristic_length, "cu_robot": task.cu_robot}
    names = {f.name for f in fields(params)}  # type: ignore[arg-type]
    fill = {k: v for k, v in defaults.items() if k in names and getattr(params, k) is None}
    return replace(params, **fill) if fill else params  # type: ignore[type-var]
