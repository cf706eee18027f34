"""The seed's Algorithm 6.2 (with its recovery, Algorithm 6.1) as written, without the
project's additions: the baseline row of the seed's chapter-6 reproduction
(docs/following.md, "The seed's algorithm alone").

:class:`SeedFollower` is :class:`~agents.robust_follower.RobustFollower` with

- no command check (``verify_commands=False``): the speed comes from the safety factor of
  (6.24) alone, and so no escape from a pinned recovery either;
- no stall-triggered recovery (``stall_periods=None``): recovery starts below
  ``lcu_min`` only (Algorithm 6.2 step 2);
- no stoppable turn-rate limit: the law (6.6) and the recovery's turn ask for their turn
  rate as they are, within the acceleration limits;
- ``theta_m`` searched over all headings (Algorithm 6.1 step 2: "locates the angle
  theta_m yielding the maximum LCU"), not within ``pi/2`` of the path tangent.

What it keeps of the reconstruction: the curvature kept within the velocity and
acceleration limits by the speed (6.17), which the seed requires, and the parametrization
of the recovery's cycling speed (``leg_periods``, ``recovery_cycles``) and of the end of a
turn that does not converge (``max_turn_periods``), which the seed leaves open.
"""

from __future__ import annotations

import math
from typing import Any

import gymnasium as gym
import numpy as np
from numpy.typing import NDArray

from .robust_follower import RobustFollower, RobustFollowerParams

__all__ = ["SeedFollower"]

#: Headings searched for ``theta_m`` over the whole turn.
_HEADINGS = 128


class SeedFollower(RobustFollower):
    """The seed's robust path follower alone (module docstring).

    :param env: a ``cuf_gym/PathFollowing-v0`` environment.
    :param params: :class:`RobustFollowerParams` (defaults: Table 6.1); ``verify_commands``
        and ``stall_periods`` are set to ``False`` and ``None`` unless given as keywords.
    """

    name = "SeedFollower"

    def __init__(
        self, env: gym.Env | None = None, params: RobustFollowerParams | None = None, **overrides: Any
    ) -> None:
        super().__init__(env, params, **{"verify_commands": False, "stall_periods": None, **overrides})

    def _stopping_alpha(self) -> float:
        """No stopping-distance limit: the turn rate as the law asks for it (``inf``)."""
        return math.inf

    def _headings(self) -> NDArray[np.float64]:
        """Every heading, ``2 pi / 128`` apart [rad] (Algorithm 6.1 step 2)."""
        return np.linspace(-np.pi, np.pi, _HEADINGS, endpoint=False)
