"""LCUF-based robust path following (seed chapter 6, Algorithm 6.2; docs/following.md).

Every period:

1. sense the pose, project it on the path (errors ``y_e, theta_e, kappa_R``, (6.1));
2. estimate the LCU at the sensed pose for the direction of motion from the field;
3. below ``lcu_min``, recover (Algorithm 6.1): turn toward ``theta_m``, the heading of
   maximum LCU at the current position; pick a temporary target ``R_temp`` by the field
   gradient (6.25) or geometrically (6.26); stabilize to the line through ``R_temp`` with
   heading ``theta_m`` by (6.6) with the recovery gains, cycling the speed between ``-V``
   and ``+V``, until ``lcu_max`` is exceeded or the cycle budget is spent; repeat;
4. otherwise command the curvature of ``w = w_R + w_e`` (6.4), (6.6) at the safe speed
   (6.19)-(6.24), within the velocity and acceleration limits.

Additions to the seed. Under the acceleration limits the law (6.6) overshoots its heading
and the robot cannot stop at once, so turn rates are kept stoppable and the commanded
curvature is kept within the limits (by the speed, not by clipping ``v`` and ``w`` apart).
``verify_commands`` (on by default): before
a command is sent, it and the hardest braking after it are checked with the exact swept
collision of the whole perturbation box (``cu_robot``) and a robot grown by the sensing
error (:class:`cuf_gym.command_check.CommandCheck`); an unsafe command is replaced by the
nearest verified slower one within the acceleration limits, or by the hardest braking.
The seed's controller relies on the safety factor alone. A robot that the check keeps at
rest for ``stall_periods`` starts recovery even above ``lcu_min``. A recovering robot that
has stood still for ``stall_periods`` (its manoeuvre asks for what the check refuses, or
for nothing) **escapes**: of a 5 x 5 grid of commands reachable within the acceleration
limits, it takes the verified one whose predicted pose after one period has the highest
estimated LCU (a verified ascent of the field), until the manoeuvre moves it again.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from enum import Enum
from typing import Any, Literal

import numpy as np
from numpy.typing import NDArray

from cuf_gym.arguments import flag, integer, non_negative, number, positive, vector
from cuf_gym.command_check import CommandCheck
from cuf_gym.envs.task import Task
from cuf_gym.geometry import command_bounds, integrate_arc, wrap
from cuf_gym.geometry.limits import check_pose
from cuf_gym.lcu.field import LCUField
from cuf_gym.projection import warn_if_not_unique

from ._follower_kernels import (
    RECOVER,
    Law,
    end_cap,
    follow_cycle,
    law_vector,
    limited_candidates,
    sense,
)
from .base import ClassicalAgent
from .control_law import (
    commanded_curvature,
    follow_command,
    k2_from_sensing,
    required_lcu,
    safe_speed,
    stoppable_rate,
)
from .params import check_direction, check_fraction, check_positive, fill_from_task

__all__ = ["Mode", "RobustFollower", "RobustFollowerParams"]

#: Speed [unit/s] below which the robot counts as at rest (for the escape).
_REST_SPEED = 1e-3
#: |y_e| [unit] within which recovery searches theta_m on both sides of the path tangent
#: (the seed's sensing bound Dy = 1: nearer, the side of the path is not known).
_NEAR_PATH = 1.0


class Mode(Enum):
    """What the follower is doing this period."""

    FOLLOWING = "following"
    TURNING = "turning"  # Algorithm 6.1 step (1)
    STABILIZING = "stabilizing"  # Algorithm 6.1 step (3)


@dataclass(frozen=True)
class RobustFollowerParams:
    """Parameters; defaults are the seed's Table 6.1.

    :param k1: lateral gain of (6.6).
    :param k2: heading gain of (6.6); replaced by (6.16) when ``sensing`` is given.
    :param l_c: characteristic length of (6.6) [unit]; ``None``: the robot's (the distance
        from the axle centre to the farthest vertex; 14.32 for the seed's robot).
    :param k1_recov: lateral gain while recovering.
    :param k2_recov: heading gain while recovering.
    :param k3: temporary-target distance factor of (6.25)/(6.26).
    :param cu_robot: the robot's control uncertainty (fraction of the wheel speeds) that
        the safe speed and the command check assume; ``None``: the env's ``cu_robot``.
    :param lcu_min: LCU below which recovery starts.
    :param lcu_max: LCU above which recovery ends.
    :param safety_factor: ``SF > 1`` of (6.24).
    :param V: nominal speed magnitude [unit/s]: the cap of the safe speed (6.24), which
        scales the field's LCU by the speed it was computed for (the env's ``lcu_V``).
    :param direction: ``+1`` forward along the path, ``-1`` backward (toward its start,
        heading along the tangent); ``None`` takes the env's ``direction`` (default +1).
    :param recovery_target: ``"gradient"`` (6.25) or ``"geometric"`` (6.26).
    :param sensing: ``(Dy [unit], Dtheta [rad])`` bounds of the sensing error; when given,
        ``k2`` is set by (6.16).
    :param turn_tolerance: heading error to ``theta_m`` that ends the turn [rad].
    :param max_turn_periods: a turn that does not converge ends after this many periods.
    :param leg_periods: periods of each forward or backward leg while stabilizing, counted
        while the robot actually moves that way (under the acceleration limits a reversal
        takes several periods).
    :param recovery_cycles: forward-backward cycles before re-checking ``lcu_min``.
    :param verify_commands: check commands with the exact swept collision.
    :param sensing_margin: growth of the robot for the check [unit]; ``None`` derives it
        from the env's sensor-noise bounds (``hypot(dx, dy) + l_c dtheta``).
    :param end_speed: the speed magnitude [unit/s] to arrive with at the path's end (the
        seed's user-given final speed, e.g. 0 to stop there): the safe speed is capped so
        that the deceleration limit reaches it; ``None`` (default): no cap. The start
        speed is the env's initial command (``reset(options={"command": (v, w)})``).
    :param stall_periods: periods at rest with every moving command refused by the check
        after which recovery starts although the LCU is above ``lcu_min`` (a tight corner:
        the way on is blocked, the way out is the recovery's manoeuvre); while recovering,
        periods at rest after which the robot escapes (module docstring; only with
        ``verify_commands``). ``None``: neither.
    """

    k1: float = 10.0
    k2: float = 5.0
    l_c: float | None = None
    k1_recov: float = 2.0
    k2_recov: float = 1.0
    k3: float = 0.33
    cu_robot: float | None = None
    lcu_min: float = 0.2
    lcu_max: float = 1.0
    safety_factor: float = 1.5
    V: float = 1.0
    direction: int | None = None
    recovery_target: Literal["gradient", "geometric"] = "gradient"
    sensing: tuple[float, float] | None = None
    turn_tolerance: float = 0.1
    max_turn_periods: int = 40
    leg_periods: int = 4
    recovery_cycles: int = 2
    verify_commands: bool = True
    sensing_margin: float | None = None
    stall_periods: int | None = 4
    end_speed: float | None = None

    def __post_init__(self) -> None:
        for name in ("k1", "k2", "k1_recov", "k2_recov", "V", "l_c"):
            check_positive(self, name)
        check_fraction(self, "cu_robot")
        checked: dict[str, Any] = {
            "k3": non_negative(self.k3, "k3"),
            "lcu_min": positive(self.lcu_min, "lcu_min"),
            "lcu_max": positive(self.lcu_max, "lcu_max"),
            "safety_factor": number(self.safety_factor, "safety_factor", low=1.0, low_open=True),
            "turn_tolerance": positive(self.turn_tolerance, "turn_tolerance", "rad"),
            "verify_commands": flag(self.verify_commands, "verify_commands"),
        }
        for name in ("max_turn_periods", "leg_periods", "recovery_cycles"):
            checked[name] = integer(getattr(self, name), name, low=1)
        if self.sensing is not None:
            dy, dth = vector(self.sensing, "sensing", 2, "(Dy [unit], Dtheta [rad])").tolist()
            checked["sensing"] = (non_negative(dy, "sensing Dy", "unit"), non_negative(dth, "sensing Dtheta"))
        if self.sensing_margin is not None:
            checked["sensing_margin"] = non_negative(self.sensing_margin, "sensing_margin", "unit")
        if self.end_speed is not None:
            checked["end_speed"] = non_negative(self.end_speed, "end_speed", "unit/s")
        if self.stall_periods is not None:
            checked["stall_periods"] = integer(self.stall_periods, "stall_periods", low=1)
        for name, value in checked.items():
            object.__setattr__(self, name, value)
        if not self.lcu_min < self.lcu_max:
            raise ValueError(f"need 0 < lcu_min < lcu_max, got {self.lcu_min!r} and {self.lcu_max!r}")
        check_direction(self)
        if not isinstance(self.recovery_target, str) or self.recovery_target not in ("gradient", "geometric"):
            raise ValueError(
                f"recovery_target must be 'gradient' or 'geometric', got {self.recovery_target!r}"
            )


class RobustFollower(ClassicalAgent):
    """The seed's robust path follower as an agent.

    :param env: a ``cuf_gym/PathFollowing-v0`` environment.
    :param params: :class:`RobustFollowerParams` (defaults: Table 6.1).

    State for plots: :attr:`mode`, :attr:`recovery_count`, :attr:`lcu` (estimated LCU at
    the sensed pose last period), :attr:`target` (``R_temp`` while recovering),
    :attr:`escapes` (periods of this episode that took the escape command),
    :attr:`projection` (the Conditions 6.1/6.2 report of the task's path and walls:
    where the workspace's projection on the path is not unique, recovery may steer the
    robot toward the wrong stretch, and :meth:`reset` warns).
    """

    name = "RobustFollower"

    Params = RobustFollowerParams

    def _prepare(self, params: RobustFollowerParams, task: Task) -> RobustFollowerParams:
        params = fill_from_task(params, task)
        if params.sensing is not None:
            assert params.l_c is not None  # filled from the task
            params = replace(params, k2=k2_from_sensing(params.k1, params.l_c, *params.sensing))
        return params

    # -- episode state ---------------------------------------------------------------
    def reset(self, seed: int | None = None, task: Task | None = None) -> None:
        super().reset(seed, task)
        #: Conditions 6.1/6.2 for this task's path and walls (a ``UserWarning`` names the
        #: ambiguous stretches of the path; computed once per path and workspace).
        self.projection = warn_if_not_unique(self.task.path, self.task.workspace, self.robot, stacklevel=2)
        self.mode = Mode.FOLLOWING
        self.recovery_count = 0
        self.unverified_steps = 0
        self.escapes = 0
        self.lcu = math.nan
        self.target: NDArray[np.float64] | None = None
        self._theta_m = self._y_e = 0.0
        self._periods = self._moving = self._legs = self._stalled = self._at_rest = 0
        self._check: CommandCheck | None = None
        #: the check's kernel arguments as the compiled cycle takes them (set with the check)
        self._check_args: tuple[Any, ...] = ()
        #: rows ``(v, w)`` of the command check's candidates, filled every period
        self._candidates = np.empty((4, 2))
        #: the path and, for it, the path samples and the field arrays of the compiled
        #: sensing (:mod:`agents._follower_kernels`; for an :class:`~cuf_gym.lcu.LCUField`,
        #: bound again when the followed path changes, e.g. by replanning)
        self._sense_args: tuple[Any, NDArray[np.float64], tuple[Any, ...]] | None = None
        #: the constants of :func:`~agents._follower_kernels.follow_cycle`
        p, r = self.params, self.robot
        self._law = law_vector(
            lcu_min=p.lcu_min, direction=self.direction, k1=p.k1, k2=p.k2, l_c=p.l_c, wheelbase=r.wheelbase,
            cu_robot=p.cu_robot, lcu_V=self.task.lcu_V, safety_factor=p.safety_factor, V=p.V,
            alpha_max=self._stopping_alpha(), end_speed=-1.0 if p.end_speed is None else p.end_speed,
            a_max=r.a_max, dv=r.a_max * self.T, dw=r.alpha_max * self.T, v_max=r.v_max, w_max=r.w_max,
        )  # fmt: skip

    def _checker(self) -> CommandCheck:
        if self._check is None:
            p = self.params
            self._check = CommandCheck.for_task(self.task, p.cu_robot, p.sensing_margin)
            self._check_args = tuple(self._check.kernel_args())
        return self._check

    # -- control -----------------------------------------------------------------------
    def act(self, observation: Any) -> NDArray[np.float32]:
        q = self.sensed_pose(observation)
        args = self._bound() if self.mode is Mode.FOLLOWING and self.params.verify_commands else None
        if args is not None:  # a following period in one compiled call (the hot path)
            s, y_e, theta_e, kappa_r, row, asked = self._follow_cycle(q, args)
            if row != RECOVER:
                if row < 0:  # none verified: the braking
                    self.unverified_steps += 1
                    row = 3
                v, w = float(self._candidates[row, 0]), float(self._candidates[row, 1])
                return self._command(q, asked, v, w)
        else:
            s, y_e, theta_e, kappa_r, self.lcu = self._sense(q)
            self._s_hint, self._y_e = s, y_e
        command = None
        for _ in range(4):  # each handler either commands or moves to another mode
            if self.mode is Mode.FOLLOWING:
                command = self._follow(s, y_e, theta_e, kappa_r)
            elif self.mode is Mode.TURNING:
                command = self._turn(q, y_e)
            else:
                command = self._stabilize(q)
            if command is not None:
                break
        v, w = self._limit(*(command or (0.0, 0.0)), q)
        return self._command(q, command, v, w)

    def _command(
        self, q: NDArray[np.float64], command: tuple[float, float] | None, v: float, w: float
    ) -> NDArray[np.float32]:
        """The end of :meth:`act`: the stall and rest counts for the limited command ``(v,
        w)`` of the mode's ``command`` (``None``: the mode asked for nothing), the escape,
        and the action."""
        asked = command is not None and command != (0.0, 0.0)
        stalled = self.mode is Mode.FOLLOWING and asked and v == 0.0 and w == 0.0
        self._stalled = self._stalled + 1 if stalled else 0
        # periods the recovery's own (limited) command has kept the robot from moving
        resting = self.mode is not Mode.FOLLOWING and abs(v) < _REST_SPEED
        self._at_rest = self._at_rest + 1 if resting else 0
        p = self.params
        if p.verify_commands and p.stall_periods is not None and self._at_rest >= p.stall_periods:
            escape = self._escape(q)
            if escape is not None:
                v, w = escape
                self.escapes += 1
        self._v, self._w = v, w
        return self.to_action(v, w)

    def _bound(self) -> tuple[Any, NDArray[np.float64], tuple[Any, ...]] | None:
        """``(path, path samples, field arrays)`` of the compiled sensing for the followed
        path, bound once per path; ``None`` for a field that is not an
        :class:`~cuf_gym.lcu.LCUField` (then the field's own methods answer)."""
        field = self.field
        if type(field) is not LCUField:
            return None
        path = self.scenario.path
        if self._sense_args is None or self._sense_args[0] is not path:  # bound to this path
            self._sense_args = (path, path.samples, tuple(field.direction_args(self.direction)))
        return self._sense_args

    def _follow_cycle(
        self, q: NDArray[np.float64], args: tuple[Any, NDArray[np.float64], tuple[Any, ...]]
    ) -> tuple[float, float, float, float, int, tuple[float, float]]:
        """A following period by :func:`~agents._follower_kernels.follow_cycle`: the same
        sensing, command, limits and check as :meth:`_sense`, :meth:`_follow` and
        :meth:`_limit`, in one compiled call. Returns the path errors ``(s, y_e, theta_e,
        kappa_R)``, the verified row of the candidates (-1: none; ``RECOVER``: the period
        starts recovery, as :meth:`_follow` does, and the caller goes on) and the command
        before the limits."""
        path, samples, field_args = args
        x, y, th = q.tolist()
        check_pose(x, y, th)
        lo, hi = path.window(self._s_hint)
        check = self._checker()
        stalled = self._stall_limit_reached()
        s, y_e, theta_e, kappa_r, self.lcu, row, v, w = follow_cycle(
            x, y, th, lo, hi, path.length, self._law, self._v, self._w, stalled,
            check.first_margin((x, y, th)), self._candidates, samples, field_args, self._check_args,
        )  # fmt: skip
        self._s_hint, self._y_e = s, y_e
        if row == RECOVER:
            self._start_recovery()
        return s, y_e, theta_e, kappa_r, row, (v, w)

    def _sense(self, q: NDArray[np.float64]) -> tuple[float, float, float, float, float]:
        """The path errors ``(s, y_e, theta_e, kappa_R)`` of the sensed pose ``q`` (the
        projection windowed around the last ``s``) and the estimated LCU there in the
        direction of motion: for an :class:`~cuf_gym.lcu.LCUField`, the same values from
        one compiled call (:func:`agents._follower_kernels.sense`)."""
        args = self._bound()
        path = self.scenario.path
        if args is None:
            return (*path.errors(q, self._s_hint), self._lcu_at(q, self.direction))
        x, y, th = q.tolist()
        check_pose(x, y, th)
        lo, hi = path.window(self._s_hint)
        s, y_e, theta_e, kappa_r, lcu = sense(x, y, th, lo, hi, args[1], *args[2])
        return s, y_e, theta_e, kappa_r, lcu

    def _lcu_at(self, q: NDArray[np.float64], direction: int) -> float:
        """``float(self.field(q, direction=direction))``, by the scalar fast path of an
        :class:`~cuf_gym.lcu.LCUField` (the same value)."""
        field = self.field
        if type(field) is LCUField:
            return field._value(q[0], q[1], q[2], direction)
        return float(field(q, direction=direction))  # type: ignore[arg-type]

    def _speed(self, q: NDArray[np.float64], kappa: float, sign: int) -> float:
        """Signed safe speed (6.24) for curvature ``kappa`` moving in direction ``sign``."""
        p = self.params
        lcu = self.lcu if sign == self.direction else self._lcu_at(q, sign)
        lcu_req = required_lcu(kappa, self.robot.wheelbase, p.cu_robot)
        return sign * safe_speed(lcu, lcu_req, self.task.lcu_V, p.safety_factor, p.V)

    def _follow(self, s: float, y_e: float, theta_e: float, kappa_r: float) -> tuple[float, float] | None:
        """Algorithm 6.2 step 4: ``w = w_R + w_e`` (6.6) at the safe speed (6.24), no
        faster than ``end_speed`` allows at the path's end
        (:func:`~agents.control_law.follow_command`); recovery starts instead below
        ``lcu_min`` or after ``stall_periods`` at rest."""
        p, r = self.params, self.robot
        if self.lcu < p.lcu_min or self._stall_limit_reached():
            self._start_recovery()
            return None
        return follow_command(  # type: ignore[no-any-return]
            y_e, theta_e, kappa_r, self.lcu, self.direction, p.k1, p.k2, p.l_c, r.wheelbase,
            p.cu_robot, self.task.lcu_V, p.safety_factor, p.V, self._end_cap(s), self._stopping_alpha(),
        )  # fmt: skip

    def _stall_limit_reached(self) -> bool:
        """The check has kept the following robot at rest for ``stall_periods``."""
        stall = self.params.stall_periods
        return stall is not None and self._stalled >= stall

    def _start_recovery(self) -> None:
        """Leave following for Algorithm 6.1 step (1)."""
        self.mode = Mode.TURNING
        self.recovery_count += 1
        self._periods = self._stalled = 0

    def _end_cap(self, s: float) -> float:
        """Speed [unit/s] from which the deceleration limit still reaches ``end_speed`` at
        the path's end (``inf`` without an ``end_speed``;
        :func:`~agents._follower_kernels.end_cap`), the arc length left counted in the
        direction of motion."""
        end = self.params.end_speed
        left = self.scenario.path.length - s if self.direction > 0 else s
        return end_cap(-1.0 if end is None else end, self.robot.a_max, left)

    def _stoppable(self, rate: float, error: float) -> float:
        """:func:`~agents.control_law.stoppable_rate` for :meth:`_stopping_alpha`."""
        return stoppable_rate(rate, error, self._stopping_alpha())

    def _stopping_alpha(self) -> float:
        """The angular deceleration [rad/s^2] by which every turn toward a heading must be
        able to stop there (:func:`~agents.control_law.stoppable_rate`): the robot's
        ``alpha_max``."""
        return self.robot.alpha_max

    def _turn(self, q: NDArray[np.float64], y_e: float) -> tuple[float, float] | None:
        """Algorithm 6.1 (1): turn in place toward ``theta_m`` (found when the turn starts);
        then pick ``R_temp`` (2)."""
        if self._periods == 0:
            self._theta_m = self._best_heading(q)
        err = wrap(self._theta_m - q[2])
        self._periods += 1
        if abs(err) > self.params.turn_tolerance and self._periods <= self.params.max_turn_periods:
            return 0.0, self._stoppable(err / self.T, -err)
        self.target = self._temporary_target(q, y_e)
        self.mode = Mode.STABILIZING
        self._periods = self._moving = self._legs = 0
        return None

    def _best_heading(self, q: NDArray[np.float64]) -> float:
        """``theta_m``: the heading of :meth:`_headings` with the maximum estimated LCU at
        the current position."""
        headings = self._headings()
        poses = np.column_stack([np.full(len(headings), q[0]), np.full(len(headings), q[1]), headings])
        return wrap(float(headings[np.argmax(self.field(poses, direction=self.direction))]))

    def _headings(self) -> NDArray[np.float64]:
        """The headings searched for ``theta_m`` [rad]: 33 from the path tangent to
        ``pi/2`` on the side whose motion in the episode's direction approaches the path
        (``direction * sin(theta_e)`` of the opposite sign to ``y_e``); within
        ``_NEAR_PATH`` of the path, 65 within ``pi/2`` on both sides. The seed searches all
        headings; the window keeps recovery from turning a long robot around, and its side
        keeps the turn from undoing the approach: a heading on the other side takes the
        robot away from the path whenever it moves the episode's way (seed sim 3, backward
        from a bottom alcove, where the LCU peaks nose-up and recovery would otherwise
        turn the robot away from the path every time it is entered)."""
        assert self._s_hint is not None  # set by act()
        theta_r = float(self.scenario.path.heading(self._s_hint))
        if abs(self._y_e) <= _NEAR_PATH:  # near the path: either side
            return theta_r + np.linspace(-0.5 * np.pi, 0.5 * np.pi, 65)
        side = -math.copysign(1.0, self._y_e) * self.direction
        return theta_r + side * np.linspace(0.0, 0.5 * np.pi, 33)

    def _temporary_target(self, q: NDArray[np.float64], y_e: float) -> NDArray[np.float64]:
        """``R_temp`` by the gradient (6.25) or geometrically (6.26)."""
        p = self.params
        assert self._s_hint is not None  # set by act()
        theta_r = float(self.scenario.path.heading(self._s_hint))
        y_hat = np.array([-math.sin(theta_r), math.cos(theta_r)])
        g = self.field.gradient(q, direction=self.direction)
        norm = float(np.hypot(*g))
        if p.recovery_target == "gradient" and norm > 1e-9:
            g = g / norm
            return q[:2] - p.k3 * y_e * math.copysign(1.0, float(g @ y_hat)) * g
        return q[:2] - p.k3 * y_e * y_hat

    def _stabilize(self, q: NDArray[np.float64]) -> tuple[float, float] | None:
        """Algorithm 6.1 (3): (6.6) toward the line through ``R_temp`` at ``theta_m``,
        forward and backward legs of ``leg_periods`` each, until ``lcu_max`` or the cycle
        budget; then back to following, or to step (1) while below ``lcu_min``."""
        p = self.params
        leg = self._legs
        if self.lcu > p.lcu_max or leg >= 2 * p.recovery_cycles:
            self.target = None
            self._periods = 0
            self.mode = Mode.TURNING if self.lcu < p.lcu_min else Mode.FOLLOWING
            return None
        sign = self.direction if leg % 2 == 0 else -self.direction
        # a leg counts the periods actually moving its way; one that cannot move ends too
        self._periods += 1
        self._moving += self._v * sign > 0.0
        if self._moving >= p.leg_periods or self._periods >= 3 * p.leg_periods:
            self._legs += 1
            self._periods = self._moving = 0
        c, s = math.cos(self._theta_m), math.sin(self._theta_m)
        assert self.target is not None  # set by _turn() before stabilizing
        y_l = -(q[0] - self.target[0]) * s + (q[1] - self.target[1]) * c
        th_l = wrap(q[2] - self._theta_m)
        kappa = commanded_curvature(y_l, th_l, 0.0, sign, p.k1_recov, p.k2_recov, p.l_c)
        v = self._speed(q, kappa, sign)
        return v, kappa * v

    def _escape(self, q: NDArray[np.float64]) -> tuple[float, float] | None:
        """The verified command of a 5 x 5 grid over this period's reachable ``(v, w)``
        whose predicted pose (nominal arc, one period) has the highest estimated LCU in the
        episode's direction of motion (the LCU the recovery must raise); None when none
        moves and verifies."""
        v_lo, v_hi, w_lo, w_hi = command_bounds(self._v, self._w, self.robot, self.T)
        grid = [(float(v), float(w)) for v in np.linspace(v_lo, v_hi, 5) for w in np.linspace(w_lo, w_hi, 5)]
        check = self._checker()
        safe = [c for c in grid if abs(c[0]) >= _REST_SPEED and check.first_safe(q, [c]) is not None]
        if not safe:
            return None
        u = np.array(safe)
        ends = integrate_arc(np.broadcast_to(q, (len(u), 3)), u[:, 0], u[:, 1], self.T)
        lcu = np.asarray(self.field(ends, direction=self.direction), dtype=np.float64)
        return safe[int(np.argmax(lcu))]

    def _limit(self, v: float, w: float, q: NDArray[np.float64]) -> tuple[float, float]:
        """Velocity and acceleration limits (:func:`~agents._follower_kernels.keep_curvature`
        within the commands reachable from the last one, then clipped), then
        (optionally) the command check of the limited command, half of it, its turn alone
        and the hardest braking: the first verified, the braking when none is."""
        table, law = self._candidates, self._law  # the episode's limits: the law vector's
        dv, dw, v_max, w_max = law[Law.dv], law[Law.dw], law[Law.v_max], law[Law.w_max]
        limited_candidates(v, w, self._v, self._w, dv, dw, v_max, w_max, table)
        if not self.params.verify_commands:
            return float(table[0, 0]), float(table[0, 1])
        safe = self._checker().first_safe(q, table)
        if safe is None:
            self.unverified_steps += 1
            return float(table[3, 0]), float(table[3, 1])  # the braking
        return safe
