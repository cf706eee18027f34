"""Shared machinery of the cuf_gym environments: :class:`RobotEnv` owns ``reset`` and
``step``; tasks (:mod:`.path_following`, :mod:`.navigation`) fill small hooks.

One step (control period ``T``): action -> target ``(v, w)`` -> acceleration limits -> command
``(v_c, w_c)`` -> wheel speeds times ``(1 + U[-cu_robot, cu_robot])`` (docs/following.md) -> exact
arc in the :class:`~.simulation.Simulation` (collision means touching: Pymunk's broad phase at every
substep, the exact swept-arc test near the walls) -> bounded uniform sensor noise on the pose ->
observation, reward terms, episode end. All randomness comes from ``self.np_random``, in a fixed
order per step (two wheel factors, or two per substep with ``noise_per_substep``, then three sensor
offsets); a zero noise level draws nothing. At reset: the corridor (``scenario="random"``),
then the start (``starts="random"``), then the sensor offsets.

What a model-based agent may know is published at every reset as :attr:`RobotEnv.task`
(:class:`~.task.Task`): agents bind to it, not to the env.
"""

from __future__ import annotations

import math
import os
from collections.abc import Sequence
from operator import is_
from typing import Any, ClassVar, Literal

import gymnasium as gym
import numpy as np
from gymnasium import spaces
from numpy.typing import NDArray

from .. import scenarios
from ..arguments import flag, integer, non_negative, positive, vector
from ..geometry.kinematics import limit_command, wrap
from ..geometry.limits import MAX_COORDINATE
from ..geometry.robot import Robot
from ..lcu.field import OBSERVATION_SEARCH, LCUField
from ..lcu.templates import TemplateSpec
from ..scenarios import Pose, Scenario
from ._observe_kernel import ObservedState, observe
from .actions import ActionMap
from .config import MAX_RAYS, GoalTolerance, RewardWeights, check_cu_robot, check_sensor_noise
from .observation import ObservationCodec, ObservationLayout, resolve_parts
from .simulation import DEFAULT_SAFETY_BUFFER, Simulation, n_substeps
from .starts import draw_start
from .task import Task

__all__ = ["RobotEnv"]

_COMMON_OPTIONS = frozenset({"start", "direction", "command"})
_NONE = np.empty(0)  # no lidar ranges, no field profile


def _resolve_scenario(scenario: str | os.PathLike | Scenario) -> Scenario | None:
    """The env's fixed scenario (``None`` for ``"random"``); a name is always a shipped
    scenario's (:func:`cuf_gym.scenarios.load`)."""
    if isinstance(scenario, Scenario):
        return scenario
    if isinstance(scenario, str) and scenario == "random":
        return None
    if isinstance(scenario, str | os.PathLike):
        return scenarios.load(scenario)
    got = f"{type(scenario).__name__} {scenario!r}"
    raise TypeError(f"scenario must be a name, a JSON path, a Scenario or 'random', got {got}")


class RobotEnv(gym.Env):
    """Base of the cuf_gym environments (see :class:`~.path_following.PathFollowingEnv`
    for the documentation of the arguments, spaces and dynamics).

    Hooks for tasks: :attr:`TASK_PART` (name of the task's observation part),
    :attr:`TASK_OPTIONS` (extra ``reset`` options), :meth:`_task_reset`,
    :meth:`_task_true`, :meth:`_reward_terms`,
    :meth:`_is_success`, :meth:`_episode_progress`, :meth:`_task_info`.
    """

    metadata: dict[str, Any] = {"render_modes": ["human", "rgb_array"], "render_fps": 2}
    TASK_PART: ClassVar[str] = ""
    TASK_OPTIONS: ClassVar[frozenset[str]] = frozenset()
    #: Names of the reward terms (weights in :class:`RewardWeights`, values in ``info``).
    REWARD_TERMS: ClassVar[tuple[str, ...]] = (
        "progress",
        "time",
        "lateral",
        "heading",
        "effort",
        "smoothness",
        "collision",
        "success",
    )
    #: The keys of ``info`` (a task adds :attr:`TASK_INFO_KEYS`).
    COMMON_INFO_KEYS: ClassVar[tuple[str, ...]] = (
        *(f"reward_{name}" for name in REWARD_TERMS),
        "cost", "collision", "near_miss", "clearance", "success", "true_pose", "observed_pose", "command",
        "lcu_true", "lcu_true_forward", "lcu_true_backward", "s", "y_e", "theta_e", "t", "n_substeps",
    )  # fmt: skip
    TASK_INFO_KEYS: ClassVar[tuple[str, ...]] = ()

    @classmethod
    def info_key_names(cls) -> tuple[str, ...]:
        """Every key of this env's ``info`` (the choices of ``info_keys``)."""
        return cls.COMMON_INFO_KEYS + cls.TASK_INFO_KEYS

    def __init__(
        self,
        scenario: str | os.PathLike | Scenario = "general",
        *,
        render_mode: str | None = None,
        T: float = 0.5,
        action_mode: Literal["vw", "wheels"] = "vw",
        wheel_max: float | None = None,
        cu_robot: float = 0.2,
        noise_per_substep: bool = False,
        sensor_noise: float | Sequence[float] = (0.1, 0.1, 0.01),
        obs_mode: str | Sequence[str] = "full",
        dict_obs: bool = False,
        n_rays: int = 0,
        lidar_range: float = 30.0,
        safety_buffer: float = DEFAULT_SAFETY_BUFFER,
        reward_weights: RewardWeights | None = None,
        tolerance: GoalTolerance | None = None,
        time_limit: float | None = None,
        lcu_V: float = 1.0,
        starts: Literal["scenario", "random"] = "scenario",
        render_lcu: bool = False,
        obs_version: int = 1,
        info_keys: Sequence[str] | None = None,
    ) -> None:
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(
                f"render_mode must be one of {self.metadata['render_modes']} or None, got {render_mode!r}"
            )
        self._fixed_scenario = _resolve_scenario(scenario)
        self.scenario_spec = "random" if self._fixed_scenario is None else self._fixed_scenario.name
        self.robot: Robot = Robot.default() if self._fixed_scenario is None else self._fixed_scenario.robot
        self.l_c = self.robot.characteristic_length
        self.T = positive(T, "T", "s")
        r = self.robot
        self.actions = ActionMap(r, action_mode, r.v_max if wheel_max is None else wheel_max)
        self.cu_robot = check_cu_robot(cu_robot)
        self.noise_per_substep = flag(noise_per_substep, "noise_per_substep")
        self.sensor_noise = check_sensor_noise(sensor_noise, self.l_c)
        self.n_rays = integer(n_rays, "n_rays", low=0, high=MAX_RAYS)
        self.lidar_range = positive(lidar_range, "lidar_range", "unit", high=MAX_COORDINATE)
        self.safety_buffer = non_negative(safety_buffer, "safety_buffer", "unit", high=self.l_c)
        self.reward_weights = reward_weights if reward_weights is not None else RewardWeights()
        self.tolerance = tolerance if tolerance is not None else GoalTolerance()
        if not (isinstance(self.reward_weights, RewardWeights) and isinstance(self.tolerance, GoalTolerance)):
            raise TypeError("reward_weights must be RewardWeights and tolerance GoalTolerance")
        self.time_limit_arg = None if time_limit is None else positive(time_limit, "time_limit", "s")
        self.lcu_V = positive(lcu_V, "lcu_V", "unit/s")
        try:  # the field's templates (built at the first reset) must be of a size that can be built
            TemplateSpec(r, self.lcu_V, self.T)
        except ValueError as exc:
            raise ValueError(f"T={T!r} [s] with lcu_V={lcu_V!r} [unit/s]: {exc}") from None
        if starts not in ("scenario", "random"):
            raise ValueError(f"starts must be 'scenario' or 'random', got {starts!r}")
        if not (isinstance(obs_mode, str) or (
            isinstance(obs_mode, Sequence) and all(isinstance(part, str) for part in obs_mode)
        )):  # fmt: skip
            raise TypeError(f"obs_mode must be a preset name or a sequence of part names, got {obs_mode!r}")
        dict_obs = flag(dict_obs, "dict_obs")
        obs_version = integer(obs_version, "obs_version")
        self.starts = starts
        self.render_mode = render_mode
        self.render_lcu = flag(render_lcu, "render_lcu")

        #: The ``info`` keys of every reset and step (``None``: all).
        self._info_keys = None if info_keys is None else self._check_info_keys(info_keys)
        #: Version of the ``obs_mode`` presets (the registered id's ``-vN``).
        self.obs_version = obs_version
        self.obs_parts = resolve_parts(obs_mode, self.TASK_PART, self.n_rays, obs_version)
        #: ``info`` key of each reward term.
        self._reward_keys = {name: f"reward_{name}" for name in self.REWARD_TERMS}
        self.layout = ObservationLayout(self.obs_parts, self.n_rays, dict_obs)
        self.observation_space = self.layout.space
        self.action_space = spaces.Box(-1.0, 1.0, (2,), dtype=np.float32)
        self.metadata = {**self.metadata, "render_fps": 1.0 / self.T}

        self._scenario: Scenario | None = self._fixed_scenario
        self._field: LCUField | None = None
        self._task: Task | None = None
        self._task_inputs: tuple[tuple, tuple] | None = None  # what the task was made of (_make_task)
        self._weights: tuple[RewardWeights, tuple[str, ...], tuple[float, ...]] | None = None
        self._sim: Simulation | None = None
        # the last start found clear of the obstacles' insides: (workspace, robot, pose)
        self._free_start: tuple[Any, Any, tuple[float, ...]] | None = None
        self._ended: str | None = None
        self._renderer = None
        self._trail: list[tuple[float, float]] = []

    # ------------------------------------------------------------------ public state
    @property
    def scenario(self) -> Scenario:
        """The current scenario (map, path, start, goal). With ``scenario="random"`` it
        is drawn at every reset, so read it after :meth:`reset`."""
        if self._scenario is None:
            raise RuntimeError("scenario='random' draws its corridor at reset(): call reset() first")
        return self._scenario

    @property
    def task(self) -> Task:
        """What a model-based agent may know of the current episode (:class:`~.task.Task`:
        robot, map, path, period, noise bounds, safety buffer, time limit, the observation codec
        and the estimated field); a new one at every reset."""
        if self._task is None:
            raise RuntimeError("the task is set by reset(): call reset() first")
        return self._task

    @property
    def field(self) -> LCUField:
        """The estimated LCU field of the current workspace (nominal speed ``lcu_V``,
        period ``T``); built on first use (templates are memoized per process)."""
        if self._field is None:
            self._field = LCUField(self.robot, self.scenario.workspace, V=self.lcu_V, T=self.T)
        return self._field

    @property
    def direction(self) -> int:
        """Direction of motion of the episode: ``+1`` forward, ``-1`` backward."""
        return self._direction

    @property
    def true_pose(self) -> tuple[float, float, float]:
        """The true pose ``(x, y, theta)`` (privileged; agents should use observations)."""
        return self._q

    @property
    def sensed_pose(self) -> tuple[float, float, float]:
        """The pose the robot's sensors gave at the last reset or step ``(x, y, theta)``
        [unit, unit, rad], world frame (what the observation carries, unrounded)."""
        return self._q_obs

    @property
    def command(self) -> tuple[float, float]:
        """The command ``(v, w)`` [unit/s, rad/s] applied in the last period (the initial
        command after reset): the acceleration limits of the next one start from it."""
        return self._v_cmd, self._w_cmd

    def action_from_vw(self, v: float, w: float) -> NDArray[np.float32]:
        """The action that requests ``(v, w)`` [unit/s, rad/s] (``task.actions.from_vw``).
        The env still applies the acceleration limits relative to the previous command."""
        return self.actions.from_vw(v, w)

    def observed_pose(self, obs: NDArray | dict) -> NDArray[np.float64]:
        """The observed pose ``(x, y, theta)`` [unit, unit, rad], world frame, carried by
        ``obs`` (``task.codec.pose``)."""
        return self.task.codec.pose(obs)

    def decode_observation(self, obs: NDArray | dict) -> dict[str, Any]:
        """Physical quantities carried by an observation of this env's current episode
        (``task.codec.decode``; see :meth:`~.observation.ObservationCodec.decode`)."""
        return self.task.codec.decode(obs)

    # ------------------------------------------------------------------ reset / step
    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        """Start an episode. ``options``: ``start`` (a pose ``(x, y, theta)`` or the name
        of one of the scenario's ``starts``; default the scenario's start, or a random one
        with ``starts="random"``), ``direction`` (``+1``/``-1``, default the start's),
        ``command`` (initial ``(v, w)``, default ``(0, 0)``), plus the task's (see the task
        docstring). A start in collision or outside the map raises ``ValueError``."""
        super().reset(seed=seed)
        options = dict(options or {})
        unknown = set(options) - _COMMON_OPTIONS - self.TASK_OPTIONS
        if unknown:
            known = sorted(_COMMON_OPTIONS | self.TASK_OPTIONS)
            raise ValueError(f"unknown reset options {sorted(unknown)}; known: {known}")
        if self._fixed_scenario is None:
            seed_corridor = int(self.np_random.integers(2**31 - 1))
            self._scenario = scenarios.random_corridor(seed_corridor, robot=self.robot)
            self._field = None
        sc = self.scenario
        start, direction = self._start_pose(options.get("start"))
        if "direction" in options:
            direction = integer(options["direction"], "options['direction']")
        if direction not in (-1, 1):
            raise ValueError(f"options['direction'] must be +1 or -1, got {direction}")
        self._direction = direction
        v0, w0 = (0.0, 0.0)
        if "command" in options:
            v0, w0 = vector(options["command"], "options['command']", 2, "(v, w) [unit/s, rad/s]").tolist()
        r = self.robot
        if not (abs(v0) <= r.v_max and abs(w0) <= r.w_max):
            raise ValueError(
                f"options['command'] {(v0, w0)} exceeds |v| <= {r.v_max} [unit/s], |w| <= {r.w_max} [rad/s]"
            )
        self._v_cmd, self._w_cmd = v0, w0

        if self._sim is None or self._sim.workspace is not sc.workspace:
            bounds = sc.workspace.bounds  # first: an empty workspace raises ValueError here
            self._sim = Simulation(r, sc.workspace, self.safety_buffer)
            #: The workspace bounds ``(x_min, y_min, x_max, y_max)`` [unit], world frame.
            self._bounds = bounds
        self._check_start(start)
        self._q = (start[0], start[1], wrap(start[2]))
        self._sim.set_pose(*self._q)
        derived_limit = 4.0 * sc.path.length / r.v_max + 60.0
        self._time_limit = self.time_limit_arg if self.time_limit_arg is not None else derived_limit
        self._t = 0.0
        self._n_sub = 0
        self._clearance = math.inf
        self._ended = None
        self._trail = [self._q[:2]]
        self._s: float | None = None  # arc length of the true position's projection [unit]
        self._s_obs: float | None = None  # that of the sensed position
        self._task_reset(options)
        self._task = self._make_task()
        self._sense()
        obs = self._observe()
        info = self._info(dict.fromkeys(self.REWARD_TERMS, 0.0), False)
        if self.render_mode == "human":
            self.render()
        return obs, info

    def _make_task(self) -> Task:
        """The task of this reset; the last one while all it is made of is the same (a
        frozen value: comparing costs less than building a task and its codec)."""
        sc, goal, field = self.scenario, self._episode_goal(), self.field
        objects = (sc, self.layout, self.robot, self.actions, field)  # the same objects
        values = (self._bounds, self.l_c, self._time_limit, self.lidar_range, self.T, self.cu_robot,
                  self.sensor_noise, self.safety_buffer, self.lcu_V, self._direction, goal)  # fmt: skip
        kept = self._task_inputs  # set with self._task
        if kept is not None and all(map(is_, objects, kept[0])) and values == kept[1]:
            return self._task  # type: ignore[return-value]
        self._task_inputs = (objects, values)
        ahead = "lcu_ahead" in self.obs_parts
        self._profile_step, self._profile = self._lcu_profile(field) if ahead else (1.0, _NONE)
        codec = ObservationCodec(
            self.layout,
            self._bounds,
            self.robot.v_max,
            self.robot.w_max,
            self.l_c,
            sc.path.length,
            self._time_limit,
            self.lidar_range,
        )
        return Task(
            scenario=sc,
            T=self.T,
            cu_robot=self.cu_robot,
            sensor_noise=self.sensor_noise,
            safety_buffer=self.safety_buffer,
            lcu_V=self.lcu_V,
            direction=self._direction,
            time_limit=self._time_limit,
            actions=self.actions,
            codec=codec,
            goal=goal,
            _field=field,
        )

    def _lcu_profile(self, field: LCUField) -> tuple[float, NDArray[np.float64]]:
        """The estimated LCU along the reference path in the episode's direction (at the
        path's poses, heading ``theta_R``), every ``v_max T`` [unit] of arc length from 0:
        that spacing and the values (the ``lcu_ahead`` part)."""
        path = self.scenario.path
        step = self.robot.v_max * self.T
        s = np.linspace(0.0, path.length, max(2, math.ceil(path.length / step) + 1))
        values, _ = field.evaluate(path.pose(s), self._direction)
        return float(s[1] - s[0]), values

    def _start_pose(self, start: Any) -> tuple[Pose, int]:
        sc = self.scenario
        if start is None:
            if self.starts == "random":
                return draw_start(sc, self.np_random, self.field, self.safety_buffer)
            return sc.start, 1
        if isinstance(start, str):
            return sc.start_pose(start), sc.direction(start)
        x, y, th = vector(start, "options['start']", 3, "(a pose (x, y, theta) or a start's name)").tolist()
        return (x, y, th), 1

    def _check_start(self, q: Pose) -> None:
        """Raise ``ValueError`` if the start is outside the workspace bounds, the robot
        there touches or overlaps a wall (exact test), or it is clear of the walls but
        inside an obstacle (a vertex on their closed side:
        :meth:`~cuf_gym.geometry.Workspace.closed_side`, the planners' rule). A start
        within the safety buffer is allowed."""
        assert self._sim is not None
        x0, y0, x1, y1 = self._bounds
        if not (x0 <= q[0] <= x1 and y0 <= q[1] <= y1):
            where = self._where(q)
            raise ValueError(
                f"{where} is outside the map: x must lie in [{x0:g}, {x1:g}] and y in [{y0:g}, {y1:g}]"
            )
        self._sim.set_pose(*q)
        if self._sim.in_collision():
            where = self._where(q)
            raise ValueError(f"{where} is in collision: the robot polygon overlaps or touches a wall")
        ws, last = self.scenario.workspace, self._free_start
        if last is not None and last[0] is ws and last[1] is self.robot and last[2] == tuple(q):
            return  # the same start on the same map as the last reset's (a fixed start): known free
        if ws.closed_side(self.robot.footprint(q)[:1])[0]:  # clear: one vertex tells
            raise ValueError(
                f"{self._where(q)} is inside an obstacle (on the closed side of the walls): pick a start in "
                "free space"
            )
        self._free_start = (ws, self.robot, tuple(q))

    def _where(self, q: Pose) -> str:
        """The start pose ``q`` (rounded) and the scenario, for error messages."""
        pose = tuple(round(v, 4) for v in q)
        return f"start pose (x, y, theta) = {pose} in scenario {self.scenario.name!r}"

    def step(self, action: NDArray | Sequence[float]):
        """Apply one action for one control period ``T`` (see the class docstring).

        :raises RuntimeError: before :meth:`reset`, or after the episode ended.
        :raises ValueError: an action that is not 2 finite numbers.
        """
        if self._sim is None:
            raise RuntimeError("call reset() before step()")
        if self._ended is not None:
            raise RuntimeError(f"the episode has ended ({self._ended}): call reset() before step() again")
        v_t, w_t = self.actions.to_vw(action)
        v_prev, w_prev = self._v_cmd, self._w_cmd
        T = self.T
        v_c, w_c = limit_command(v_t, w_t, v_prev, w_prev, self.robot, T)
        self._v_cmd, self._w_cmd = v_c, w_c
        self._dv, self._dw = v_c - v_prev, w_c - w_prev
        # the sensor noise is drawn with the motion noise, in one call to the generator
        dx, dy, dth = self.sensor_noise
        x, y, th, collided, sensing = self._move(v_c, w_c, 3 if dx > 0.0 or dy > 0.0 or dth > 0.0 else 0)
        self._q = (x, y, wrap(th))
        self._t = t = self._t + T
        if self.render_mode is not None:
            self._trail.append((x, y))

        self._sense(sensing or None)
        obs = self._observe()
        self._task_true()
        success = (not collided) and self._is_success()
        terms = self._reward_terms(collided, success)
        reward = 0.0
        for weight, value in zip(self._weights_of(terms), terms.values(), strict=True):
            reward += weight * value
        terminated = collided or success
        truncated = (not terminated) and t >= self._time_limit - 1e-9
        if terminated or truncated:
            self._ended = "collision" if collided else ("goal reached" if success else "time limit")
        info = self._info(terms, collided, success)
        if self.render_mode == "human":
            self.render()
        return obs, reward, terminated, truncated, info

    def _weights_of(self, terms: dict[str, float]) -> tuple[float, ...]:
        """The weights of ``reward_weights`` for the reward ``terms``, in their order
        (kept while the weights object and the terms' names are the same)."""
        names = tuple(terms)
        w = self.reward_weights
        kept = self._weights
        if kept is None or kept[0] is not w or kept[1] != names:
            kept = self._weights = (w, names, tuple(getattr(w, name) for name in names))
        return kept[2]

    def _move(self, v_c: float, w_c: float, extra: int = 0) -> tuple[float, float, float, bool, list[float]]:
        """Wheel speeds of the command with multiplicative uniform noise, then the exact
        arc in the simulation: the end pose, whether it collided, and ``extra`` more
        uniforms in ``[0, 1)`` drawn after the noise's in the same call to the generator
        (for the caller's next draws; none when the motion has no noise)."""
        sim, r, T = self._sim, self.robot, self.T
        assert sim is not None
        B = r.wheelbase
        vr, vl = v_c + 0.5 * B * w_c, v_c - 0.5 * B * w_c
        cu = self.cu_robot
        # draws taken k at a time (random(k)): the same stream as k random() calls
        rand = self.np_random.random
        draws: list[float] = []
        if self.noise_per_substep and cu > 0.0:
            bound = (abs(vr) + abs(vl)) * (1.0 + cu)
            n = n_substeps(0.5 * bound, bound / B, sim.l_c, T, sim.radius)
            draws = rand(2 * n + extra).tolist()
            controls = []
            for k in range(0, 2 * n, 2):
                er, el = 1.0 + cu * (2.0 * draws[k] - 1.0), 1.0 + cu * (2.0 * draws[k + 1] - 1.0)
                controls.append((0.5 * (vr * er + vl * el), (vr * er - vl * el) / B))
            step = sim.advance_chained(controls, T)
        else:
            if cu > 0.0:
                draws = rand(2 + extra).tolist()
                vr *= 1.0 + cu * (2.0 * draws[0] - 1.0)
                vl *= 1.0 + cu * (2.0 * draws[1] - 1.0)
            step = sim.advance(0.5 * (vr + vl), (vr - vl) / B, T)
        self._n_sub, self._clearance = step.substeps, step.clearance
        return step.x, step.y, step.theta, step.collided, draws[len(draws) - extra :] if draws else []

    # ------------------------------------------------------------------ internals
    def _sense(self, draws: Sequence[float] | None = None) -> None:
        """Draw the sensor noise: the sensed pose of this reset or step (``draws``: its
        three uniforms in ``[0, 1)`` when the caller drew them, see :meth:`_move`)."""
        x, y, th = self._q
        dx, dy, dth = self.sensor_noise
        if dx > 0.0 or dy > 0.0 or dth > 0.0:
            # the stream of 3 random() calls
            ux, uy, uth = self.np_random.random(3).tolist() if draws is None else draws
            xo = x + dx * (2.0 * ux - 1.0)
            yo = y + dy * (2.0 * uy - 1.0)
            tho = wrap(th + dth * (2.0 * uth - 1.0))
        else:
            xo, yo, tho = x, y, th
        self._q_obs = (xo, yo, tho)

    def _observe(self):
        """The observation of the current true and sensed pose, from one compiled call
        (:func:`~._observe_kernel.observe`, at reset and at every step alike): it also
        projects both positions on the path (the true one's errors for rewards and
        ``info``, each hinted by its own last ``s``) and sets the estimated LCU at the true
        pose."""
        path, field, sim = self.scenario.path, self.field, self._sim
        assert sim is not None
        lidar = np.array(sim.lidar(self.n_rays, self.lidar_range)) if self.n_rays else _NONE
        f, deciders = field.search_state()
        obs = np.empty(self.layout.size, dtype=np.float32)
        gx, gy, gth = self.task.goal
        state = ObservedState(
            *self._q, *self._q_obs, *path.window(self._s), *path.window(self._s_obs), self._v_cmd,
            self._w_cmd, self._time_limit - self._t, float(self._direction), self.cu_robot, gx, gy, gth,
        )  # fmt: skip
        s, y_e, theta_r, kappa, s_o, _, _, _ = observe(
            self.task.codec.kernel_args(), path.samples, lidar, self._profile, self._profile_step,
            *OBSERVATION_SEARCH, deciders, f, obs, *state, *field.kernel_args(),
        )  # fmt: skip
        self._s_prev = s if self._s is None else self._s
        self._s, self._y_e, self._kappa, self._s_obs = s, y_e, kappa, s_o
        self._theta_e = wrap(self._q[2] - wrap(theta_r))
        self._lcu_true = (float(f[6]), float(f[7]))
        return self.layout.pack(obs)

    def _info(self, terms: dict[str, float], collided: bool, success: bool = False) -> dict[str, Any]:
        keys = self._reward_keys
        info: dict[str, Any] = {keys[k]: v for k, v in terms.items()}
        near = self._clearance < self.safety_buffer
        lcu_forward, lcu_backward = self._lcu_true
        info["cost"] = 1.0 if collided or near else 0.0
        info["collision"] = collided
        info["near_miss"] = (not collided) and near
        info["clearance"] = self._clearance
        info["success"] = success
        info["true_pose"] = np.array(self._q)
        info["observed_pose"] = np.array(self._q_obs)
        info["command"] = np.array((self._v_cmd, self._w_cmd))
        info["lcu_true"] = lcu_forward if self._lcu_direction() > 0 else lcu_backward
        info["lcu_true_forward"] = lcu_forward
        info["lcu_true_backward"] = lcu_backward
        info["s"] = self._s
        info["y_e"] = self._y_e
        info["theta_e"] = self._theta_e
        info["t"] = self._t
        info["n_substeps"] = self._n_sub
        self._task_info(info)
        lean = self._info_keys
        return info if lean is None else {k: info[k] for k in lean}

    @classmethod
    def _check_info_keys(cls, info_keys: Sequence[str]) -> tuple[str, ...]:
        """``info_keys`` as a tuple, or ``ValueError``/``TypeError`` naming what is wrong."""
        if isinstance(info_keys, str) or not all(isinstance(k, str) for k in info_keys):
            raise TypeError(f"info_keys must be a sequence of key names, got {info_keys!r}")
        known = cls.info_key_names()
        unknown = [k for k in info_keys if k not in known]
        if unknown:
            raise ValueError(f"unknown info_keys {unknown}; known: {list(known)}")
        return tuple(info_keys)

    def _lcu_direction(self) -> int:
        """Direction whose LCU ``info['lcu_true']`` reports."""
        return self._direction

    def _common_terms(self, collided: bool, success: bool) -> dict[str, float]:
        """The reward terms every task shares (see the task docstring): ``time`` (-1 a
        period; a collision also charges the periods left to the time limit), ``effort``,
        ``smoothness``, ``collision`` (minus the progress of a whole episode) and
        ``success``."""
        r, T = self.robot, self.T
        vn, wn = self._v_cmd / r.v_max, self._w_cmd / r.w_max
        dvn, dwn = self._dv / (r.a_max * T), self._dw / (r.alpha_max * T)
        left = max(0.0, math.ceil((self._time_limit - self._t) / T - 1e-9)) if collided else 0.0
        return {
            "time": -1.0 - left,
            "effort": -0.5 * (vn * vn + wn * wn),
            "smoothness": -0.5 * (dvn * dvn + dwn * dwn),
            "collision": -self._episode_progress() if collided else 0.0,
            "success": 1.0 if success else 0.0,
        }

    # ------------------------------------------------------------------ task hooks
    def _task_reset(self, options: dict[str, Any]) -> None:
        """Set up the task after the start pose is placed (consume task options)."""

    def _task_true(self) -> None:
        """Update the task's true-state quantities after a step (path errors are done)."""

    def _episode_goal(self) -> Pose:
        """The goal pose of the episode (after :meth:`_task_reset`)."""
        return self.scenario.goal

    def _episode_progress(self) -> float:
        """The ``progress`` reward of a whole episode at this reset (in periods at
        ``v_max``): what a collision costs."""
        raise NotImplementedError

    def _reward_terms(self, collided: bool, success: bool) -> dict[str, float]:
        """The reward terms :attr:`REWARD_TERMS` of this step."""
        raise NotImplementedError

    def _is_success(self) -> bool:
        """Whether the true state reached the task's end."""
        raise NotImplementedError

    def _task_info(self, info: dict[str, Any]) -> None:
        """Add task-specific entries to ``info``."""

    # ------------------------------------------------------------------ rendering, pickling
    def render(self):
        """``rgb_array``: an ``(H, W, 3)`` uint8 frame; ``human``: draw in a matplotlib
        window (nothing shown on a headless backend); ``None`` otherwise."""
        if self.render_mode is None:
            gym.logger.warn("render() called without a render_mode; pass render_mode='rgb_array' or 'human'")
            return None
        if self._sim is None:
            raise RuntimeError("call reset() before render()")
        if self._renderer is None:
            from .rendering import Renderer

            self._renderer = Renderer(human=self.render_mode == "human")
        frame = self._renderer.draw(self)
        return frame if self.render_mode == "rgb_array" else None

    def _render_state(self) -> dict[str, Any]:
        """What the renderer draws (see :mod:`.rendering`)."""
        return {
            "true_pose": self._q,
            "observed_pose": self._q_obs,
            "trail": self._trail,
            "lcu": (float(self._lcu_true[0]), float(self._lcu_true[1])),
            "t": self._t,
            "command": (self._v_cmd, self._w_cmd),
        }

    def close(self) -> None:
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None

    def __getstate__(self) -> dict[str, Any]:
        state = self.__dict__.copy()
        state["_field"] = None  # rebuilt on use from memoized templates
        state["_task_inputs"] = None  # holds the field too: the next reset makes a new task
        state["_renderer"] = None
        return state

