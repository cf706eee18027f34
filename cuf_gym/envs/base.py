"""Shared machinery of the cuf_gym environments: :class:`RobotEnv` owns ``reset`` and
``step``; tasks (:mod:`.path_following`, :mod:`.navigation`) fill small hooks.

One step (control period ``T``): action -> target ``(v, w)`` -> acceleration limits ->
command ``(v_c, w_c)`` -> wheel speeds times ``(1 + U[-cu_robot, cu_robot])`` (SPEC §5)
-> exact arc in the Pymunk :class:`~.simulation.Simulation` with collision checks at
every substep -> bounded uniform sensor noise on the pose -> observation, reward terms,
episode end. All randomness comes from ``self.np_random``, in a fixed order per step
(two wheel factors, or two per substep with ``noise_per_substep``, then three sensor
offsets); a zero noise level draws nothing.
"""

from __future__ import annotations

import math
import os
from collections.abc import Sequence
from typing import Any, ClassVar

import gymnasium as gym
import numpy as np
from gymnasium import spaces
from numpy.typing import NDArray

from .. import scenarios
from ..geometry.collision import collides
from ..geometry.kinematics import limit_command, wrap
from ..geometry.robot import Robot
from ..lcu.field import LCUField
from ..scenarios import Scenario
from .config import GoalTolerance, RewardWeights
from .observation import ObservationLayout, resolve_parts, squash, unsquash
from .simulation import DEFAULT_MARGIN, Simulation, n_substeps

__all__ = ["RobotEnv"]

_TWO_PI = 2.0 * math.pi
_GRAD_SCALE = 1.0  # [1/unit] scale of the squashed LCU gradient
_COMMON_OPTIONS = frozenset({"start", "direction", "command"})


def _resolve_scenario(scenario: str | os.PathLike | Scenario) -> Scenario | None:
    if isinstance(scenario, Scenario):
        return scenario
    if isinstance(scenario, str) and scenario == "random":
        return None
    if isinstance(scenario, str | os.PathLike):
        return scenarios.load(scenario)
    raise TypeError(f"scenario must be a name, a JSON path, a Scenario or 'random', not {type(scenario)}")


class RobotEnv(gym.Env):
    """Base of the cuf_gym environments (see :class:`~.path_following.PathFollowingEnv`
    for the documentation of the arguments, spaces and dynamics).

    Hooks for tasks: :attr:`TASK_PART` (name of the task's observation part),
    :attr:`TASK_OPTIONS` (extra ``reset`` options), :meth:`_task_reset`,
    :meth:`_task_true`, :meth:`_task_observe`, :meth:`_reward_terms`, :meth:`_is_success`,
    :meth:`_decode_task`, :meth:`_task_info`.
    """

    metadata: ClassVar[dict[str, Any]] = {"render_modes": ["human", "rgb_array"], "render_fps": 2}
    TASK_PART: ClassVar[str] = ""
    TASK_OPTIONS: ClassVar[frozenset[str]] = frozenset()
    #: Names of the reward terms (weights in :class:`RewardWeights`, values in ``info``).
    REWARD_TERMS: ClassVar[tuple[str, ...]] = (
        "progress",
        "lateral",
        "heading",
        "effort",
        "smoothness",
        "collision",
        "success",
    )

    def __init__(
        self,
        scenario: str | os.PathLike | Scenario = "general",
        *,
        render_mode: str | None = None,
        T: float = 0.5,
        action_mode: str = "vw",
        wheel_max: float | None = None,
        cu_robot: float = 0.2,
        noise_per_substep: bool = False,
        sensor_noise: float | Sequence[float] = (0.1, 0.1, 0.01),
        obs_mode: str | Sequence[str] = "full",
        dict_obs: bool = False,
        n_rays: int = 0,
        lidar_range: float = 30.0,
        margin: float = DEFAULT_MARGIN,
        reward_weights: RewardWeights | None = None,
        tolerance: GoalTolerance | None = None,
        time_limit: float | None = None,
        lcu_V: float = 1.0,
        render_lcu: bool = False,
    ) -> None:
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(
                f"render_mode must be one of {self.metadata['render_modes']} or None, got {render_mode!r}"
            )
        if action_mode not in ("vw", "wheels"):
            raise ValueError(f"action_mode must be 'vw' or 'wheels', got {action_mode!r}")
        self._fixed_scenario = _resolve_scenario(scenario)
        self.scenario_spec = "random" if self._fixed_scenario is None else self._fixed_scenario.name
        self.robot: Robot = Robot.default() if self._fixed_scenario is None else self._fixed_scenario.robot
        self.l_c = self.robot.characteristic_length
        self.T = float(T)
        if not (math.isfinite(self.T) and self.T > 0):
            raise ValueError(f"T must be a positive period [s], got {T}")
        self.action_mode = action_mode
        r = self.robot
        self.wheel_max = r.v_max if wheel_max is None else float(wheel_max)
        if not (math.isfinite(self.wheel_max) and self.wheel_max > 0):
            raise ValueError(f"wheel_max must be a positive speed [unit/s], got {wheel_max}")
        self.cu_robot = float(cu_robot)
        if not (math.isfinite(self.cu_robot) and self.cu_robot >= 0):
            raise ValueError(f"cu_robot must be a finite fraction >= 0, got {cu_robot}")
        self.noise_per_substep = bool(noise_per_substep)
        sn = np.broadcast_to(np.asarray(sensor_noise, dtype=np.float64), (3,))
        if not (np.all(np.isfinite(sn)) and np.all(sn >= 0)):
            raise ValueError(f"sensor_noise must be 3 finite bounds >= 0 (dx, dy, dtheta), got {sn}")
        self.sensor_noise = tuple(float(v) for v in sn)
        self.n_rays = int(n_rays)
        self.lidar_range = float(lidar_range)
        if self.n_rays < 0 or not (self.lidar_range > 0):
            raise ValueError("need n_rays >= 0 and lidar_range > 0")
        self.margin = float(margin)
        self.reward_weights = reward_weights if reward_weights is not None else RewardWeights()
        self.tolerance = tolerance if tolerance is not None else GoalTolerance()
        if not (isinstance(self.reward_weights, RewardWeights) and isinstance(self.tolerance, GoalTolerance)):
            raise TypeError("reward_weights must be RewardWeights and tolerance GoalTolerance")
        self.time_limit_arg = None if time_limit is None else float(time_limit)
        self.lcu_V = float(lcu_V)
        self.render_mode = render_mode
        self.render_lcu = bool(render_lcu)

        self.obs_parts = resolve_parts(obs_mode, self.TASK_PART, self.n_rays)
        self.layout = ObservationLayout(self.obs_parts, self.n_rays, dict_obs)
        self.observation_space = self.layout.space
        self.action_space = spaces.Box(-1.0, 1.0, (2,), dtype=np.float32)
        self.metadata = {**self.metadata, "render_fps": 1.0 / self.T}

        self._scenario: Scenario | None = self._fixed_scenario
        self._field: LCUField | None = None
        self._sim: Simulation | None = None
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

    def action_from_vw(self, v: float, w: float) -> NDArray[np.float32]:
        """The action that requests ``(v, w)`` [unit/s, rad/s] (inverse of the action
        mapping, clipped to ``[-1, 1]``). The env still applies the acceleration limits
        relative to the previous command."""
        r = self.robot
        if self.action_mode == "vw":
            a0, a1 = v / r.v_max, w / r.w_max
        else:
            half = 0.5 * r.wheelbase * w
            a0, a1 = (v + half) / self.wheel_max, (v - half) / self.wheel_max
        return np.array([min(max(a0, -1.0), 1.0), min(max(a1, -1.0), 1.0)], dtype=np.float32)

    def observed_pose(self, obs: NDArray | dict) -> NDArray[np.float64]:
        """The observed pose ``(x, y, theta)`` [unit, unit, rad], world frame, carried by
        ``obs``: ``decode_observation(obs)["pose"]`` without decoding the other parts."""
        return self._pose(self.layout.unpack(obs, ("pose",))["pose"])

    def _pose(self, part: NDArray[np.float64]) -> NDArray[np.float64]:
        px, py, c, s = part
        cx, cy, hx, hy = self._scales
        return np.array([cx + px * hx, cy + py * hy, math.atan2(s, c)])

    def decode_observation(self, obs: NDArray | dict) -> dict[str, Any]:
        """Physical quantities carried by an observation of this env (for classical
        agents that must use only what the observation carries).

        Keys, for the parts present: ``pose`` (observed ``(x, y, theta)``), ``v``, ``w``
        (current command); PathFollowing: ``y_e``, ``theta_e``, ``kappa_R``, ``s``,
        ``direction``; Navigation: ``goal_distance``, ``goal_bearing``,
        ``goal_heading_error``; ``lcu_forward``, ``lcu_backward``, ``lcu_gradient``
        ``(2,)``, ``lcu_max``, ``theta_m``; ``lidar`` ranges [unit]. Values are float32
        round-offs of the env's float64 quantities, and the pose is clipped to the
        workspace bounds. Scales follow the current scenario (call after reset).
        """
        parts = self.layout.unpack(obs)
        r = self.robot
        out: dict[str, Any] = {}
        if "pose" in parts:
            out["pose"] = self._pose(parts["pose"])
        if "velocity" in parts:
            out["v"], out["w"] = float(parts["velocity"][0]) * r.v_max, float(parts["velocity"][1]) * r.w_max
        if self.TASK_PART in parts:
            out.update(self._decode_task(parts[self.TASK_PART]))
        if "lcu" in parts:
            u = self.field.u_max
            f, b, gx, gy, m, c, s = parts["lcu"]
            out.update(
                lcu_forward=f * u,
                lcu_backward=b * u,
                lcu_max=m * u,
                theta_m=math.atan2(s, c),
                lcu_gradient=np.array([unsquash(gx, _GRAD_SCALE), unsquash(gy, _GRAD_SCALE)]),
            )
        if "lidar" in parts:
            out["lidar"] = parts["lidar"] * self.lidar_range
        return out

    # ------------------------------------------------------------------ reset / step
    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        """Start an episode. ``options``: ``start`` (a pose ``(x, y, theta)`` or the name
        of one of the scenario's ``starts``), ``direction`` (``+1``/``-1``, default the
        named start's or ``+1``), ``command`` (initial ``(v, w)``, default ``(0, 0)``),
        plus the task's (see the task docstring). A start in collision raises
        ``ValueError``."""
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
        direction = int(options.get("direction", direction))
        if direction not in (-1, 1):
            raise ValueError(f"direction must be +1 or -1, got {direction}")
        self._direction = direction
        v0, w0 = (float(c) for c in options.get("command", (0.0, 0.0)))
        r = self.robot
        if not (abs(v0) <= r.v_max and abs(w0) <= r.w_max):
            raise ValueError(f"initial command {(v0, w0)} exceeds |v| <= {r.v_max}, |w| <= {r.w_max}")
        self._v_cmd, self._w_cmd = v0, w0

        if self._sim is not None and self._sim.workspace is sc.workspace:
            self._sim.new_space()
        else:
            self._sim = Simulation(r, sc.workspace, self.margin)
        self._check_start(start)
        self._q = (start[0], start[1], wrap(start[2]))
        self._sim.set_pose(*self._q)
        x0, y0, x1, y1 = sc.workspace.bounds
        self._scales = (
            0.5 * (x0 + x1),
            0.5 * (y0 + y1),
            max(0.5 * (x1 - x0), 1.0),
            max(0.5 * (y1 - y0), 1.0),
        )
        self._diagonal = max(math.hypot(x1 - x0, y1 - y0), 1.0)
        derived_limit = 4.0 * sc.path.length / r.v_max + 60.0
        self._time_limit = self.time_limit_arg if self.time_limit_arg is not None else derived_limit
        self._t = 0.0
        self._n_sub = 0
        self._trail = [self._q[:2]]
        self._s = None
        self._update_true_path()
        self._task_reset(options)
        obs = self._observe(reset=True)
        terms = dict.fromkeys(self.REWARD_TERMS, 0.0)
        info = self._info(terms, False)
        if self.render_mode == "human":
            self.render()
        return obs, info

    def _start_pose(self, start: Any) -> tuple[tuple[float, float, float], int]:
        sc = self.scenario
        if start is None:
            return sc.start, 1
        if isinstance(start, str):
            return sc.start_pose(start), sc.direction(start)
        q = np.asarray(start, dtype=np.float64)
        if q.shape != (3,) or not np.all(np.isfinite(q)):
            raise ValueError(f"options['start'] must be a finite pose (x, y, theta) or a name: {start!r}")
        return (float(q[0]), float(q[1]), float(q[2])), 1

    def _check_start(self, q: tuple[float, float, float]) -> None:
        """Raise ``ValueError`` if the robot at ``q`` touches a wall capsule (Pymunk); the
        exact polygon test (slower) only runs then, to word the message."""
        assert self._sim is not None
        self._sim.set_pose(*q)
        if not self._sim.in_collision():
            return
        pose = tuple(round(v, 4) for v in q)
        where = f"start pose (x, y, theta) = {pose} in scenario {self.scenario.name!r}"
        if collides(self.robot, self.scenario.workspace, q):
            raise ValueError(f"{where} is in collision: the robot polygon overlaps or touches a wall")
        raise ValueError(
            f"{where} is closer than the collision margin ({self.margin} unit) to a wall; "
            "move it away or pass a smaller margin="
        )

    def step(self, action: NDArray | Sequence[float]):
        """Apply one action for one control period ``T`` (see the class docstring)."""
        sim = self._sim
        if sim is None:
            raise RuntimeError("call reset() before step()")
        try:
            a0, a1 = action  # type: ignore[misc]
            a0, a1 = float(a0), float(a1)
        except (TypeError, ValueError):
            raise ValueError(f"action must have shape (2,), got {np.shape(action)}") from None
        if not (math.isfinite(a0) and math.isfinite(a1)):
            raise ValueError(f"action must be finite, got {action!r}")
        a0 = -1.0 if a0 < -1.0 else (1.0 if a0 > 1.0 else a0)
        a1 = -1.0 if a1 < -1.0 else (1.0 if a1 > 1.0 else a1)
        r, T = self.robot, self.T
        B = r.wheelbase
        if self.action_mode == "vw":
            v_t, w_t = a0 * r.v_max, a1 * r.w_max
        else:
            v_t = 0.5 * (a0 + a1) * self.wheel_max
            w_t = (a0 - a1) * self.wheel_max / B
            v_t = min(max(v_t, -r.v_max), r.v_max)
            w_t = min(max(w_t, -r.w_max), r.w_max)
        v_prev, w_prev = self._v_cmd, self._w_cmd
        v_c, w_c = limit_command(v_t, w_t, v_prev, w_prev, r, T)
        self._v_cmd, self._w_cmd = v_c, w_c
        self._dv, self._dw = v_c - v_prev, w_c - w_prev

        # Wheel speeds with multiplicative uniform noise (SPEC §5), then the exact arc.
        vr, vl = v_c + 0.5 * B * w_c, v_c - 0.5 * B * w_c
        cu = self.cu_robot
        rand = self.np_random.random
        if self.noise_per_substep and cu > 0.0:
            bound = (abs(vr) + abs(vl)) * (1.0 + cu)
            n = n_substeps(0.5 * bound, bound / B, sim.l_c, T, sim.margin)
            controls = []
            for _ in range(n):
                er, el = 1.0 + cu * (2.0 * rand() - 1.0), 1.0 + cu * (2.0 * rand() - 1.0)
                controls.append((0.5 * (vr * er + vl * el), (vr * er - vl * el) / B))
            x, y, th, collided, self._n_sub = sim.advance_chained(controls, T)
        else:
            if cu > 0.0:
                vr *= 1.0 + cu * (2.0 * rand() - 1.0)
                vl *= 1.0 + cu * (2.0 * rand() - 1.0)
            x, y, th, collided, self._n_sub = sim.advance(0.5 * (vr + vl), (vr - vl) / B, T)
        self._q = (x, y, wrap(th))
        self._t += T
        if self.render_mode is not None:
            self._trail.append((x, y))

        self._update_true_path()
        self._task_true()
        obs = self._observe(reset=False)
        success = (not collided) and self._is_success()
        terms = self._reward_terms(collided, success)
        w = self.reward_weights
        reward = 0.0
        for name, value in terms.items():
            reward += getattr(w, name) * value
        terminated = collided or success
        truncated = (not terminated) and self._t >= self._time_limit - 1e-9
        info = self._info(terms, collided, success)
        if self.render_mode == "human":
            self.render()
        return obs, reward, terminated, truncated, info

    # ------------------------------------------------------------------ internals
    def _update_true_path(self) -> None:
        """Path errors of the true pose (for rewards and ``info``), hinted by the last s."""
        x, y, th = self._q
        p = self.scenario.path.project((x, y), self._s)
        self._s_prev = p.s if self._s is None else self._s
        self._s, self._y_e, self._kappa = p.s, p.y_e, p.kappa_R
        self._theta_e = wrap(th - p.theta_R)

    def _observe(self, reset: bool):
        """Draw the sensor noise, compute the observed quantities and pack them."""
        x, y, th = self._q
        dx, dy, dth = self.sensor_noise
        rand = self.np_random.random
        if dx > 0.0 or dy > 0.0 or dth > 0.0:
            xo = x + dx * (2.0 * rand() - 1.0)
            yo = y + dy * (2.0 * rand() - 1.0)
            tho = wrap(th + dth * (2.0 * rand() - 1.0))
        else:
            xo, yo, tho = x, y, th
        self._q_obs = (xo, yo, tho)
        field = self.field
        f_obs = field.features(self._q_obs) if "lcu" in self.obs_parts else None
        if f_obs is not None and (xo, yo, tho) == self._q:
            self._lcu_true = (f_obs[0], f_obs[1])
        else:  # forward and backward LCU at the true pose, without the costly max over heading
            q = self._q
            self._lcu_true = field.pair(*q)
        values: list[float] = []
        for part in self.obs_parts:
            if part == "pose":
                cx, cy, hx, hy = self._scales
                px, py = (xo - cx) / hx, (yo - cy) / hy
                px, py = min(max(px, -1.0), 1.0), min(max(py, -1.0), 1.0)
                values += [px, py, math.cos(tho), math.sin(tho)]
            elif part == "velocity":
                values += [self._v_cmd / self.robot.v_max, self._w_cmd / self.robot.w_max]
            elif part == self.TASK_PART:
                values += self._task_observe(xo, yo, tho, reset)
            elif part == "lcu":
                f = f_obs
                u = field.u_max
                tm = f[5]
                values += [
                    f[0] / u,
                    f[1] / u,
                    squash(f[2], _GRAD_SCALE),
                    squash(f[3], _GRAD_SCALE),
                    f[4] / u,
                    math.cos(tm),
                    math.sin(tm),
                ]
            elif part == "lidar":
                rng_max = self.lidar_range
                ranges = self._sim.lidar(self.n_rays, rng_max)  # type: ignore[union-attr]
                values += [d / rng_max for d in ranges]
        return self.layout.pack(values)

    def _info(self, terms: dict[str, float], collided: bool, success: bool = False) -> dict[str, Any]:
        info: dict[str, Any] = {f"reward_{k}": v for k, v in terms.items()}
        f = self._lcu_true
        info.update(
            cost=1.0 if collided else 0.0,
            collision=collided,
            success=success,
            true_pose=np.array(self._q),
            observed_pose=np.array(self._q_obs),
            command=np.array((self._v_cmd, self._w_cmd)),
            lcu_true=float(f[0] if self._lcu_direction() > 0 else f[1]),
            lcu_true_forward=float(f[0]),
            lcu_true_backward=float(f[1]),
            s=self._s,
            y_e=self._y_e,
            theta_e=self._theta_e,
            t=self._t,
            n_substeps=self._n_sub,
        )
        self._task_info(info)
        return info

    def _lcu_direction(self) -> int:
        """Direction whose LCU ``info['lcu_true']`` reports."""
        return self._direction

    def _common_terms(self, collided: bool, success: bool) -> dict[str, float]:
        r, T = self.robot, self.T
        vn, wn = self._v_cmd / r.v_max, self._w_cmd / r.w_max
        dvn, dwn = self._dv / (r.a_max * T), self._dw / (r.alpha_max * T)
        return {
            "effort": -0.5 * (vn * vn + wn * wn),
            "smoothness": -0.5 * (dvn * dvn + dwn * dwn),
            "collision": -1.0 if collided else 0.0,
            "success": 1.0 if success else 0.0,
        }

    # ------------------------------------------------------------------ task hooks
    def _task_reset(self, options: dict[str, Any]) -> None:
        """Set up the task after the start pose is placed (consume task options)."""

    def _task_true(self) -> None:
        """Update the task's true-state quantities after a step (path errors are done)."""

    def _task_observe(self, xo: float, yo: float, tho: float, reset: bool) -> list[float]:
        """Entries of the task's observation part at the observed pose."""
        raise NotImplementedError

    def _reward_terms(self, collided: bool, success: bool) -> dict[str, float]:
        """The reward terms :attr:`REWARD_TERMS` of this step."""
        raise NotImplementedError

    def _is_success(self) -> bool:
        """Whether the true state reached the task's end."""
        raise NotImplementedError

    def _decode_task(self, values: NDArray[np.float64]) -> dict[str, Any]:
        """Physical quantities of the task part (see :meth:`decode_observation`)."""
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
        state["_renderer"] = None
        return state
