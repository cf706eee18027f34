"""One benchmark episode ``(agent, scenario, cu_robot, seed)`` -> one flat JSON record.

The episode runs through :func:`agents.rollout.run_episode` from a start that depends on
the scenario, the seed and ``cu_robot`` only (the same for every agent, :func:`start_for`;
another start per noise level, the kind stratified by the seed); the record holds the
outcome and the metrics below, all from the **true** poses (world frame):

- ``start`` ``[x, y, theta]`` [unit, unit, rad], ``direction`` (``+1``/``-1``) and
  ``start_kind`` (``"path"``, ``"wall"``, ``"backward"``, or a fallback's kind, see
  :func:`cuf_gym.envs.starts.keyed_start`);

- ``success``, ``collision``, ``timeout`` (truncated: time limit or step limit), ``steps``,
  ``time_s`` [s];
- ``path_length`` [unit]: sum of the distances between consecutive true positions;
- ``mean_abs_y_e``, ``max_abs_y_e`` [unit]: ``|y_e|`` of ``info`` (true lateral error
  against the scenario's reference path; Navigation too, as a diagnostic) over the steps;
- ``min_clearance`` [unit]: smallest :func:`cuf_gym.geometry.clearance` over the poses;
- ``min_exact_lcu`` [-]: smallest :func:`cuf_gym.lcu.exact_lcu` (``V = +-lcu_V``, the
  env's ``T``) over the poses, in the episode's direction along the path at every pose
  (Navigation: the sign of the command applied from that pose, forward at ``v = 0``), so
  a pose where the robot drives the other way or stands (a recovery, a turn in place, a
  stop before a wall) reads the LCU of a motion it does not make, and a 0 there is no
  near-collision; over every
  ``lcu_stride``-th pose from the start and the last pose (``BenchConfig.lcu_stride``,
  default 1: every pose; about 1.4 ms a pose);
- ``effort`` [-]: mean over the steps of ``(v / v_max)^2 + (w / w_max)^2`` of the command;
- ``act_us`` [us]: median agent compute time per step (``Episode.act_seconds``; the
  median, because a process's first episode also pays Numba's one-off kernel loading);
- shielded agents only (``None`` otherwise): ``shield_us`` [us] median shield time per
  step (``info["shield_seconds"]``), ``shield_interventions`` (steps with
  ``info["shield_intervened"]``), ``shield_mean_change`` (mean ``info["shield_change"]``
  over those steps, ``None`` without one);
- ``t_opt_s`` [s] and ``barn`` (:func:`barn_score`);
- ``trajectory``: every :data:`TRAJECTORY_STRIDE`-th true pose and the last, rounded to 3
  decimals, ``[[x, y, theta], ...]``;
- ``wall_s`` [s]: wall time of the whole record (episode and metrics);
- the navigation fields of :mod:`.navigation` (the first plan of a planner agent, the
  shortest-path length to the goal), ``None`` where they do not apply.

Same key, same record, except the wall-clock fields :data:`TIMING_FIELDS`.
:data:`RECORD_FIELDS` lists every field and the JSON types it holds (:func:`record_problem`).
"""

from __future__ import annotations

import functools
import json
import math
import time
from collections.abc import Mapping
from typing import Any, NamedTuple

import gymnasium as gym
import numpy as np
from numpy.typing import NDArray

from cuf_gym import scenarios
from cuf_gym.envs.base import RobotEnv
from cuf_gym.envs.simulation import DEFAULT_SAFETY_BUFFER
from cuf_gym.envs.starts import DRAWN_KINDS, DrawnKind, keyed_start
from cuf_gym.geometry import clearance
from cuf_gym.lcu import exact_lcu
from cuf_gym.lcu.field import LCUField
from cuf_gym.scenarios import Pose, Scenario

from ..base import Agent
from ..planning.follow import PlanThenFollow
from ..rollout import Episode, run_episode
from .config import CORRIDOR_PREFIX
from .navigation import NAVIGATION_FIELDS, plan_fields, reference_length
from .registry import NAVIGATION, AgentSpec, agent_specs, shield_wrapper

__all__ = [
    "GROUP_CORRIDORS",
    "GROUP_MAPS",
    "RECORD_FIELDS",
    "TIMING_FIELDS",
    "TRAJECTORY_STRIDE",
    "EpisodeKey",
    "barn_score",
    "load_scenario",
    "optimal_time",
    "record_problem",
    "run_record",
    "scenario_group",
    "start_for",
]

#: Record fields that are wall-clock measurements (not reproducible).
TIMING_FIELDS = ("act_us", "shield_us", "wall_s", "planning_s")
#: Every how many true poses the record's trajectory keeps one.
TRAJECTORY_STRIDE = 4
#: Scenario groups of the report.
GROUP_MAPS = "shipped maps"
GROUP_CORRIDORS = "held-out corridors"

Cache = dict[tuple[str, str, float, str], tuple[gym.Env, Agent]]

_NUMBER = (int, float)
_OPTIONAL_NUMBER = (int, float, type(None))
#: Every field of a record and the Python types of its JSON value (``int`` and ``float``
#: for a number; ``bool`` only where listed).
RECORD_FIELDS: dict[str, tuple[type, ...]] = {
    "agent": (str,),
    "scenario": (str,),
    "cu_robot": _NUMBER,
    "seed": (int,),
    "group": (str,),
    "env_id": (str,),
    "start": (list,),
    "direction": (int,),
    "start_kind": (str,),
    "success": (bool,),
    "collision": (bool,),
    "timeout": (bool,),
    "steps": (int,),
    "time_s": _NUMBER,
    "path_length": _NUMBER,
    "mean_abs_y_e": _NUMBER,
    "max_abs_y_e": _NUMBER,
    "min_clearance": _NUMBER,
    "min_exact_lcu": _NUMBER,
    "effort": _NUMBER,
    "act_us": _NUMBER,
    "shield_us": _OPTIONAL_NUMBER,
    "shield_interventions": (int, type(None)),
    "shield_mean_change": _OPTIONAL_NUMBER,
    "t_opt_s": _NUMBER,
    "barn": _NUMBER,
    "trajectory": (list,),
    "wall_s": _NUMBER,
    **NAVIGATION_FIELDS,
}


class EpisodeKey(NamedTuple):
    """The cell of one episode; its record carries these four fields."""

    agent: str
    scenario: str
    cu_robot: float
    seed: int


def scenario_group(label: str) -> str:
    """:data:`GROUP_CORRIDORS` for ``corridor-<seed>``, else :data:`GROUP_MAPS`."""
    return GROUP_CORRIDORS if label.startswith(CORRIDOR_PREFIX) else GROUP_MAPS


@functools.cache
def load_scenario(label: str) -> Scenario:
    """The scenario of a label: ``corridor-<seed>`` is :func:`cuf_gym.scenarios.random_corridor`
    of that seed, anything else a shipped name or JSON file (:func:`cuf_gym.scenarios.load`)."""
    if label.startswith(CORRIDOR_PREFIX):
        return scenarios.random_corridor(int(label[len(CORRIDOR_PREFIX) :]))
    return scenarios.load(label)


@functools.cache
def _start_field(label: str) -> LCUField:
    sc = load_scenario(label)
    return LCUField(sc.robot, sc.workspace)


@functools.cache
def start_for(label: str, seed: int, cu_robot: float) -> tuple[Pose, int, DrawnKind]:
    """The start pose ``(x, y, theta)`` [unit, unit, rad] (world frame), direction of motion
    (``+1``/``-1``) and start kind of the episodes ``(label, cu_robot, seed)``, for every
    agent: :func:`cuf_gym.envs.starts.keyed_start` of the cell ``(label, cu_robot)`` with
    index ``seed`` (so any 3 consecutive seeds start near the path, near a wall and
    backward, in an order of the cell's own, and each noise level has starts of its own),
    on the field of the default nominal speed and period, outside the default safety
    buffer."""
    cell = (label, float(cu_robot))
    return keyed_start(load_scenario(label), cell, int(seed), _start_field(label), DEFAULT_SAFETY_BUFFER)


def record_problem(record: Any) -> str | None:
    """What is wrong with ``record`` as a record of :func:`run_record` (not a JSON object,
    missing fields, a value of the wrong type, an unknown start kind or direction), or
    ``None`` when nothing is. Extra fields are allowed."""
    if not isinstance(record, dict):
        return f"not a JSON object but {type(record).__name__}"
    missing = [name for name in RECORD_FIELDS if name not in record]
    if missing:
        return f"missing fields {', '.join(missing)}"
    for name, types in RECORD_FIELDS.items():
        value = record[name]
        if (isinstance(value, bool) and bool not in types) or not isinstance(value, types):
            wanted = " or ".join("null" if t is type(None) else t.__name__ for t in types)
            return f"field {name!r} is {type(value).__name__} {value!r}, expected {wanted}"
    if record["start_kind"] not in DRAWN_KINDS:
        return f"field 'start_kind' is {record['start_kind']!r}, expected one of {', '.join(DRAWN_KINDS)}"
    if record["direction"] not in (1, -1):
        return f"field 'direction' is {record['direction']!r}, expected 1 or -1"
    return None


def optimal_time(scenario: Scenario, start: Pose, direction: int, env_id: str, v_max: float) -> float:
    """The BARN optimal time [s]: PathFollowing, the arc length from the start's projection
    on the path to the path's end in the direction of motion (to ``s = 0`` backward), at
    ``v_max`` [unit/s]; Navigation, the straight-line distance from start to goal at
    ``v_max``."""
    if env_id == NAVIGATION:
        gx, gy, _ = scenario.goal
        return math.hypot(gx - start[0], gy - start[1]) / v_max
    s0 = scenario.path.project(start[:2]).s
    return (scenario.path.length - s0 if direction > 0 else s0) / v_max


def barn_score(success: bool, t: float, t_opt: float) -> float:
    """BARN-style score ``success * t_opt / clip(t, 2 t_opt, 8 t_opt)`` in ``[0, 0.5]``
    (times [s]); 0 for ``t_opt <= 0`` (a start at the end has no time to score)."""
    if not success or t_opt <= 0.0:
        return 0.0
    return t_opt / min(max(t, 2.0 * t_opt), 8.0 * t_opt)


def _spec(agent: str, specs: Mapping[str, AgentSpec] | None) -> AgentSpec:
    """The spec of ``agent`` in ``specs`` (default: the registry)."""
    specs = agent_specs() if specs is None else specs
    if agent not in specs:
        raise KeyError(f"unknown agent {agent!r}; known: {sorted(specs)}")
    return specs[agent]


def _build(key: EpisodeKey, env_kwargs: Mapping[str, Any], spec: AgentSpec) -> tuple[gym.Env, Agent]:
    kwargs = {**env_kwargs, **spec.env_kwargs, "cu_robot": key.cu_robot}
    env = gym.make(spec.env_id, scenario=load_scenario(key.scenario), **kwargs)
    if spec.shield:
        env = shield_wrapper()(env)
    return env, spec.make(env)


def _min_exact_lcu(env: gym.Env, poses: NDArray[np.float64], signs: NDArray[np.int_]) -> float:
    """Smallest exact LCU over ``poses`` ``(K, 3)``, each in its direction ``signs`` ``(K,)``."""
    base = env.unwrapped
    assert isinstance(base, RobotEnv)
    sc = base.scenario
    return min(
        float(np.min(exact_lcu(sc.robot, sc.workspace, poses[signs == d], V=d * base.lcu_V, T=base.T)))
        for d in (1, -1)
        if np.any(signs == d)
    )


def _shield_fields(ep: Episode) -> dict[str, Any]:
    intervened = [i for i in ep.infos if i.get("shield_intervened", False)]
    changes = [float(i["shield_change"]) for i in intervened]
    return {
        "shield_us": 1e6 * float(np.median([i["shield_seconds"] for i in ep.infos])),
        "shield_interventions": len(intervened),
        "shield_mean_change": float(np.mean(changes)) if changes else None,
    }


def _every(n: int, stride: int) -> NDArray[np.int_]:
    """Indices ``0, stride, 2 stride, ...`` of ``n`` items, and the last."""
    idx = np.arange(0, n, stride)
    return idx if idx[-1] == n - 1 else np.append(idx, n - 1)


def run_record(
    key: EpisodeKey,
    env_kwargs: Mapping[str, Any],
    cache: Cache | None = None,
    lcu_stride: int = 1,
    specs: Mapping[str, AgentSpec] | None = None,
) -> dict[str, Any]:
    """Run the episode ``key`` and return its record (see the module docstring).

    :param env_kwargs: the config's env keyword arguments (the agent's own override them).
    :param lcu_stride: exact LCU at every ``lcu_stride``-th pose and the last.
    :param cache: ``(env, agent)`` per agent, scenario, ``cu_robot`` and ``env_kwargs``,
        reused across calls (episodes reset both); ``None`` builds them for this call.
    :param specs: the agents by name (default :func:`~.registry.agent_specs`).
    :raises KeyError: ``key.agent`` is not in ``specs``.
    """
    t0 = time.perf_counter()
    spec = _spec(key.agent, specs)
    slot = (key.agent, key.scenario, key.cu_robot, json.dumps(dict(env_kwargs), sort_keys=True))
    if cache is not None and slot in cache:
        env, agent = cache[slot]
    else:
        env, agent = _build(key, env_kwargs, spec)
        if cache is not None:
            cache[slot] = (env, agent)
    navigation = spec.env_id == NAVIGATION
    start, direction, kind = start_for(key.scenario, key.seed, key.cu_robot)
    if spec.forward:
        direction = 1
    options: dict[str, Any] = {"start": start} if navigation else {"start": start, "direction": direction}
    planner = isinstance(agent, PlanThenFollow)
    ep = run_episode(env, agent, seed=key.seed, options=options, record_state=("plan",) if planner else ())

    base = env.unwrapped
    assert isinstance(base, RobotEnv)
    robot, sc = base.robot, base.scenario
    poses = ep.true_poses
    commands = np.array([i["command"] for i in ep.infos])
    abs_y_e = np.abs(ep.series("y_e"))
    t = float(ep.infos[-1]["t"])
    t_opt = optimal_time(sc, start, direction, spec.env_id, robot.v_max)
    if navigation:  # the command applied from each pose (the last pose: the last command)
        signs = np.where(np.append(commands[:, 0], commands[-1, 0]) >= 0.0, 1, -1)
    else:
        signs = np.full(len(poses), direction)
    sampled = _every(len(poses), lcu_stride)
    record: dict[str, Any] = {
        **key._asdict(),
        "group": scenario_group(key.scenario),
        "env_id": spec.env_id,
        "start": [round(v, 6) for v in start],
        "direction": direction,
        "start_kind": kind,
        "success": ep.reached,
        "collision": ep.collided,
        "timeout": ep.truncated and not ep.terminated,
        "steps": ep.steps,
        "time_s": t,
        "path_length": float(np.sum(np.hypot(*np.diff(poses[:, :2], axis=0).T))),
        "mean_abs_y_e": float(abs_y_e.mean()),
        "max_abs_y_e": float(abs_y_e.max()),
        "min_clearance": min(clearance(robot, sc.workspace, q) for q in poses),
        "min_exact_lcu": _min_exact_lcu(env, poses[sampled], signs[sampled]),
        "effort": float(np.mean((commands[:, 0] / robot.v_max) ** 2 + (commands[:, 1] / robot.w_max) ** 2)),
        "act_us": 1e6 * float(np.median(ep.act_seconds)),
        "shield_us": None,
        "shield_interventions": None,
        "shield_mean_change": None,
        "t_opt_s": t_opt,
        "barn": barn_score(ep.reached, t, t_opt),
        "trajectory": np.round(poses[_every(len(poses), TRAJECTORY_STRIDE)], 3).tolist(),
    }
    if spec.shield:
        record.update(_shield_fields(ep))
    record.update(plan_fields(ep if planner else None, getattr(agent, "replans", None)))
    goal = tuple(base.goal) if navigation else sc.goal  # type: ignore[attr-defined]
    to_goal = navigation or spec.forward
    record["reference_length"] = reference_length(key.scenario, start, goal) if to_goal else None
    record["wall_s"] = time.perf_counter() - t0
    return record
