"""The map between the envs' normalized actions and velocity commands."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..arguments import positive
from ..geometry.robot import Robot

__all__ = ["ActionMap"]


@dataclass(frozen=True)
class ActionMap:
    """Actions in ``Box(-1, 1, (2,))`` to target commands ``(v, w)`` and back.

    :param robot: the robot (its ``v_max`` [unit/s], ``w_max`` [rad/s], wheelbase ``B``).
    :param mode: ``"vw"``: ``(v, w) = (a0 v_max, a1 w_max)``; ``"wheels"``: the target
        wheel speeds are ``(v_r, v_l) = (a0, a1) wheel_max``, converted to ``(v, w)`` and
        clipped to ``|v| <= v_max``, ``|w| <= w_max``.
    :param wheel_max: wheel speed of a unit action in ``"wheels"`` mode [unit/s].
    """

    robot: Robot
    mode: Literal["vw", "wheels"] = "vw"
    wheel_max: float = 1.0

    def __post_init__(self) -> None:
        if not isinstance(self.robot, Robot):
            raise TypeError(f"robot must be a Robot, got {type(self.robot).__name__}")
        if not isinstance(self.mode, str) or self.mode not in ("vw", "wheels"):
            raise ValueError(f"action_mode must be 'vw' or 'wheels', got {self.mode!r}")
        object.__setattr__(self, "wheel_max", positive(self.wheel_max, "wheel_max", "unit/s"))

    def to_vw(self, action: ArrayLike) -> tuple[float, float]:
        """The target ``(v, w)`` [unit/s, rad/s] of ``action`` (clipped to ``[-1, 1]``).

        :raises ValueError: ``action`` not of shape ``(2,)`` or not finite.
        """
        try:
            if type(action) is np.ndarray and action.shape == (2,):
                a0, a1 = action.tolist()  # floats in one call (the hot path)
            else:
                a0, a1 = action  # type: ignore[misc, str-unpack]
            a0, a1 = float(a0), float(a1)  # type: ignore[arg-type]
        except (TypeError, ValueError):
            raise ValueError(f"action must have shape (2,), got {np.shape(action)}") from None
        if not (math.isfinite(a0) and math.isfinite(a1)):
            raise ValueError(f"action must be finite, got {action!r}")
        a0 = -1.0 if a0 < -1.0 else (1.0 if a0 > 1.0 else a0)
        a1 = -1.0 if a1 < -1.0 else (1.0 if a1 > 1.0 else a1)
        r = self.robot
        if self.mode == "vw":
            return a0 * r.v_max, a1 * r.w_max
        v = 0.5 * (a0 + a1) * self.wheel_max
        w = (a0 - a1) * self.wheel_max / r.wheelbase
        return min(max(v, -r.v_max), r.v_max), min(max(w, -r.w_max), r.w_max)

    def from_vw(self, v: float, w: float) -> NDArray[np.float32]:
        """The action that requests ``(v, w)`` [unit/s, rad/s], clipped to ``[-1, 1]``
        (the inverse of :meth:`to_vw` inside the limits)."""
        r = self.robot
        if self.mode == "vw":
            a0, a1 = v / r.v_max, w / r.w_max
        else:
            half = 0.5 * r.wheelbase * w
            a0, a1 = (v + half) / self.wheel_max, (v - half) / self.wheel_max
        # min(max(a, -1), 1) written as conditionals (the same values): agents call this
        # at every step
        a0 = -1.0 if -1.0 > a0 else (1.0 if 1.0 < a0 else a0)
        a1 = -1.0 if -1.0 > a1 else (1.0 if 1.0 < a1 else a1)
        return np.array((a0, a1), dtype=np.float32)
