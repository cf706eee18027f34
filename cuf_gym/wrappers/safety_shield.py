"""A safety shield for any policy: actions pass only if a verified stop stays possible.

``mode="verified"`` (default). Each step the shield maps the policy's action to the
command the env will apply (the action map, then the acceleration limits from the last
command) and accepts it if that command, held for one period, **and the hardest braking
to a stop after it** are collision-free for the whole wheel-speed perturbation box
(``cu_robot``) from the sensed pose, with the robot grown by the sensing error (a
collision is touching): :class:`cuf_gym.command_check.CommandCheck`, the check the
robust follower uses. Otherwise it tries the same target curvature at lower speeds
(the fractions ``speeds`` of the target ``(v, w)``, fastest first) and takes the first
that verifies; otherwise the braking action (target ``(0, 0)``).

Invariant: every accepted command comes with a verified braking sequence, so the next
period's braking command is the first step of a sequence already verified: "a verified
stop always exists" (within the model: the perturbation box, the sensing bound and the
sampling of the box boundary). Turns in place are commands like the others: the check
sweeps the whole polygon through the rotation, so a long robot may not spin where its
nose would touch a wall. The shield never raises the speed ``|v|`` of the command the
action leads to, and it leaves a verified action unchanged (the same array).

``mode="safe_speed"``: the cheaper, unverified rule of the seed (6.21)-(6.24): the
target is scaled down (same curvature) so that its speed is at most ``V LCU(q) / (SF
LCU_req(kappa))`` with the estimated field's LCU at the sensed pose in the direction of
motion; a turn in place (``kappa`` infinite, ``LCU_req = 1 / cu_robot``) bounds the wheel
speed ``|w| B / 2`` the same way.

``info`` gains ``shield_intervened`` (the action was changed), ``shield_change`` (the
Euclidean norm of the action change), ``shield_unverified`` (not even braking verified:
the robot is already closer to a wall than the sensing margin, or the noise left the
model; the braking action is sent), ``shield_interventions`` and
``shield_unverified_steps`` (counts in the episode) and ``shield_seconds`` (the shield's
compute time this step). The wrapper works during training (``make_vec_env(...,
wrapper_class=SafetyShield)``) as at evaluation; with ``penalty > 0`` the reward is
lowered by ``penalty * shield_change``, which teaches a policy not to lean on the shield.
"""

from __future__ import annotations

import math
import time
from typing import Any, Literal, SupportsFloat

import gymnasium as gym
import numpy as np

from ..command_check import CommandCheck
from ..envs.base import RobotEnv
from ..envs.task import Task
from ..geometry.kinematics import limit_command
from ..safe_speed import required_lcu, safe_speed

__all__ = ["SafetyShield"]

#: Fractions of the target ``(v, w)`` tried after the action itself, fastest first.
DEFAULT_SPEEDS = (0.75, 0.5, 0.25, 0.1)
#: Largest action change [action units] that counts as none (float32 round-off of a
#: replacement that asks for the same command).
_SAME = 1e-6


class SafetyShield(gym.ActionWrapper):
    """Replaces unsafe actions of any policy (see the module docstring).

    :param env: a cuf_gym environment (wrapped or not).
    :param mode: ``"verified"`` (exact check of the command and its braking) or
        ``"safe_speed"`` (the seed's safe speed (6.24) on the estimated field).
    :param cu_robot: wheel-speed error bound the shield assumes; ``None``: the env's.
    :param sensing_margin: growth of the robot for the sensing error [unit]; ``None``:
        from the env's sensor-noise bounds (:attr:`Task.sensing_margin`).
    :param speeds: fractions of the target tried after the action, fastest first.
    :param safety_factor: ``SF > 1`` of (6.24) (``"safe_speed"`` mode).
    :param V: nominal speed of (6.24) [unit/s] (``"safe_speed"`` mode).
    :param penalty: reward lowered by ``penalty * shield_change`` (training).
    """

    def __init__(
        self,
        env: gym.Env,
        mode: Literal["verified", "safe_speed"] = "verified",
        cu_robot: float | None = None,
        sensing_margin: float | None = None,
        speeds: tuple[float, ...] = DEFAULT_SPEEDS,
        safety_factor: float = 1.5,
        V: float = 1.0,
        penalty: float = 0.0,
    ) -> None:
        super().__init__(env)
        base = env.unwrapped
        if not isinstance(base, RobotEnv):
            raise TypeError(f"SafetyShield needs a cuf_gym environment, got {type(env.unwrapped).__name__}")
        if mode not in ("verified", "safe_speed"):
            raise ValueError(f"mode must be 'verified' or 'safe_speed', got {mode!r}")
        for name, value in (("cu_robot", cu_robot), ("sensing_margin", sensing_margin)):
            if value is not None and not (math.isfinite(value) and value >= 0):
                raise ValueError(f"{name} must be a finite number >= 0 or None (the env's), got {value!r}")
        if not all(0.0 < f < 1.0 for f in speeds) or list(speeds) != sorted(speeds, reverse=True):
            raise ValueError(f"speeds must be fractions in (0, 1), fastest first, got {speeds!r}")
        if not (math.isfinite(safety_factor) and safety_factor > 1 and math.isfinite(V) and V > 0):
            raise ValueError(f"need safety_factor > 1 and V > 0, got {safety_factor!r} and {V!r}")
        if not (math.isfinite(penalty) and penalty >= 0):
            raise ValueError(f"penalty must be a finite number >= 0, got {penalty!r}")
        self._base: RobotEnv = base
        self.mode = mode
        self.cu_robot = cu_robot
        self.sensing_margin = sensing_margin
        self.speeds = tuple(float(f) for f in speeds)
        self.safety_factor = float(safety_factor)
        self.V = float(V)
        self.penalty = float(penalty)
        self._check: CommandCheck | None = None
        self._task: Task | None = None
        self.interventions = 0
        self.unverified = 0
        self._last: dict[str, Any] = {}

    def reset(self, **kwargs: Any) -> tuple[Any, dict[str, Any]]:
        obs, info = self.env.reset(**kwargs)
        self._task = self._base.task
        self._check = (
            None
            if self.mode == "safe_speed"
            else CommandCheck.for_task(self._task, self.cu_robot, self.sensing_margin)
        )
        self.interventions = self.unverified = 0
        info.update(
            shield_intervened=False,
            shield_change=0.0,
            shield_unverified=False,
            shield_interventions=0,
            shield_unverified_steps=0,
            shield_seconds=0.0,
        )
        return obs, info

    def step(self, action: Any) -> tuple[Any, SupportsFloat, bool, bool, dict[str, Any]]:
        t0 = time.perf_counter()
        safe = self.action(action)
        seconds = time.perf_counter() - t0
        obs, reward, terminated, truncated, info = self.env.step(safe)
        info.update(
            self._last,
            shield_interventions=self.interventions,
            shield_unverified_steps=self.unverified,
            shield_seconds=seconds,
        )
        if self.penalty > 0.0:
            reward = float(reward) - self.penalty * self._last["shield_change"]
        return obs, reward, terminated, truncated, info

    def action(self, action: Any) -> Any:
        """The shielded action: ``action`` itself when it verifies, else a slower one on
        the same target curvature, else braking."""
        if self._task is None:
            raise RuntimeError("call reset() before step(): the shield binds to the episode's task there")
        target = self._task.actions.to_vw(action)  # validates shape and finiteness
        if self.mode == "verified":
            chosen, unverified = self._verified(target)
        else:
            chosen, unverified = self._safe_speed(target), False
        safe = action if chosen is None else self._task.actions.from_vw(*chosen)
        change = float(np.linalg.norm(np.asarray(action, dtype=np.float64) - safe))
        if change <= _SAME:  # e.g. braking asked for braking: the action stands as given
            safe, change = action, 0.0
        self.interventions += change > 0.0
        self.unverified += unverified
        self._last = {
            "shield_intervened": change > 0.0,
            "shield_change": change,
            "shield_unverified": unverified,
        }
        return safe

    def _command(self, v: float, w: float) -> tuple[float, float]:
        """The command the env applies for the target ``(v, w)``: the acceleration limits
        from the last command."""
        base = self._base
        task = self._task
        assert task is not None
        v_prev, w_prev = base.command
        return limit_command(v, w, v_prev, w_prev, task.robot, task.T)

    def _verified(self, target: tuple[float, float]) -> tuple[tuple[float, float] | None, bool]:
        """``(None, False)`` if the target's command verifies; else the first slower
        target that does, or the braking target ``(0, 0)`` (with ``True`` when even
        braking does not verify)."""
        check = self._check
        assert check is not None
        q = self._base.sensed_pose
        margin = check.first_margin(q)
        if check.is_safe(q, *self._command(*target), margin):
            return None, False
        v, w = target
        for f in self.speeds:
            if check.is_safe(q, *self._command(f * v, f * w), margin):
                return (f * v, f * w), False
        return (0.0, 0.0), not check.is_safe(q, *self._command(0.0, 0.0), margin)

    def _safe_speed(self, target: tuple[float, float]) -> tuple[float, float] | None:
        """The target scaled so that its speed obeys (6.24) (``None``: it already does)."""
        task = self._task
        assert task is not None
        v, w = target
        robot, cu = task.robot, task.cu_robot if self.cu_robot is None else self.cu_robot
        q = self._base.sensed_pose
        moving = abs(v) > 1e-9
        if not moving and abs(w) < 1e-9:
            return None
        lcu = task.field(q, direction=1 if v >= 0.0 else -1)
        assert isinstance(lcu, float)  # one pose
        kappa = w / v if moving else math.inf
        allowed = safe_speed(lcu, required_lcu(kappa, robot.wheelbase, cu), self.V, self.safety_factor)
        speed = abs(v) if moving else 0.5 * robot.wheelbase * abs(w)
        if speed <= allowed:
            return None
        f = allowed / speed
        return f * v, f * w
