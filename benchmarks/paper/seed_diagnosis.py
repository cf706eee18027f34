"""Why the seed's own follower collides in the seed's own sims 2-5 (docs/seed_diagnosis.md).

Run::

    python -m benchmarks.paper.seed_diagnosis [--seeds 0 1 2 3 4] [--held-out 5 6 7 8 9]
        [--refit [--fit-budget 500]] [--no-fit] [--json PATH] [--md PATH]

:class:`agents.SeedFollower` (the seed's Algorithm 6.2 with its recovery, Algorithm 6.1,
alone) collides in every run of sims 2-5 of ``benchmarks.paper.follower`` within a few
seconds. This script changes ONE candidate cause at a time against that baseline (the
``general`` scenario, ``V = 0.7``, Table 6.1 parameters, the sims' noise of
``benchmarks.paper.follower``) and runs sims 2-5 over the noise seeds:

(a) ``map``: the walls within :data:`NEAR_WALL` units of the robot at the start moved
    outward (to their closed side) by 1, 2 or 3 units (a polygon offset of those walls);
(b) ``heading search``: Step 2's ``theta_m`` searched over every heading (the baseline),
    over the half turn whose motion in the episode's direction approaches the path (the
    seed's "temporary path leading toward the current optimal path"), or within ``pi/2``
    of the path tangent on that side (the project's window, RobustFollower's);
(c) ``turn``: Step 2's turn in place (the baseline) or while creeping at the safe speed
    (6.24) of the turn's curvature, forward or backward (the seed: "traveling on a small-
    radius path or even a zero-radius path");
(d) ``axle``: the wheel axle moved forward within the robot's polygon by 2 units, or to
    the polygon's middle (4.66 units; the start poses are the axle's, as in the seed;
    ``l_c`` stays 14.32 as in Table 6.1). These robots need their own LCU templates,
    built once (about 2 CPU-minutes each) into the template cache;
(e) ``V``: the nominal speed 0.5 or 1.0 unit/s (baseline 0.7);
(f) ``field scale``: every LCU the follower reads multiplied by 0.5, 0.75 or 1.5 (the
    seed's LCU along the path is 0.3-1.0, ours 0.36-2.23), or capped at 1.0.

Per variant and sim: collisions and arrivals of the noise seeds, the first recovery's
start time, the recovery count, the arrival time and in which mode the robot was when
it collided, beside the seed's numbers (recoveries 3, 2, 3, 1; 75, 145, 165, 70 s).

Then (unless ``--no-fit``) the fitted map: the heights of the wall vertices
:data:`FIT_VERTICES` (x kept) fitted with ``scipy.optimize.differential_evolution`` (seed
0, at most ``--fit-budget`` evaluations, :func:`fit_map`) so that SeedFollower completes
sims 2-5 like the seed (:func:`seed_target`) while RobustFollower keeps its targets. The
result is stored in :data:`FITTED_DY`; ``--refit`` runs the fit again (about 6
CPU-minutes) and uses its result. The fitted map is a scenario of its own built here
(:func:`fitted_scenario`; the shipped ``general`` is not changed), checked on the tuning
and the held-out noise seeds for SeedFollower (sims 1-5) and RobustFollower (sims 1-5).

Writes ``benchmarks/results/seed_diagnosis.json`` (every episode's numbers) and
``docs/seed_diagnosis.md``. Runtime: about 30 s on one core, plus, the first time, the
two axle variants' template builds (about 2 CPU-minutes each, cached).
"""

from __future__ import annotations

import argparse
import json
import math
import time
import warnings
from collections import Counter
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field, replace
from functools import cache, partial
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
from numpy.typing import NDArray

import cuf_gym  # noqa: F401  (registers the environments)
from agents import Mode, RobustFollower, SeedFollower, run_episode
from agents.control_law import required_lcu, safe_speed
from benchmarks._common import RESULTS_DIR, environment
from benchmarks.paper.follower import Case, build_cases, reset_options
from cuf_gym import scenarios
from cuf_gym.geometry import wrap
from cuf_gym.geometry.robot import Robot
from cuf_gym.geometry.workspace import Workspace
from cuf_gym.lcu.field import LCUField
from cuf_gym.lcu.templates import TemplateSpec, load_templates
from cuf_gym.scenarios import Scenario

RESULTS_NAME = "seed_diagnosis"
DOC_PATH = Path(__file__).resolve().parents[2] / "docs" / "seed_diagnosis.md"
SIMS = ("sim2", "sim3", "sim4", "sim5")
#: The seed's reported numbers (§6.3): recoveries, time to the path end [s], first
#: recovery [s] where stated.
SEED_REPORTED: dict[str, dict[str, float | None]] = {
    "sim2": {"recoveries": 3, "time": 75.0, "first_recovery": 4.0},
    "sim3": {"recoveries": 2, "time": 145.0, "first_recovery": 1.0},
    "sim4": {"recoveries": 3, "time": 165.0, "first_recovery": None},
    "sim5": {"recoveries": 1, "time": 70.0, "first_recovery": None},
}
#: Walls (segments) within this distance [unit] of the robot at a start are "near" (a).
NEAR_WALL = 2.0
#: Table 6.1's characteristic length [unit], kept when the axle moves (d).
L_C = 14.32
#: The general map's start of each sim (sims 4 and 5 revisit sim 2).
START_OF = {"sim1": "sim1", "sim2": "sim2", "sim3": "sim3", "sim4": "sim2", "sim5": "sim2"}


# ---------------------------------------------------------------------- followers
def _side(agent: SeedFollower) -> float:
    """+1 or -1: the side of the path tangent whose headings, driven the episode's way,
    approach the path (``direction * sin(theta_e)`` of the opposite sign to ``y_e``)."""
    return -math.copysign(1.0, agent._y_e) * agent.direction


class HalfTowardPath(SeedFollower):
    """(b) ``theta_m`` over the half turn of headings whose motion in the episode's
    direction approaches the path: ``theta_R + side * [0, pi]`` (65 headings)."""

    name = "SeedFollower[half toward path]"

    def _headings(self) -> NDArray[np.float64]:
        assert self._s_hint is not None
        theta_r = float(self.scenario.path.heading(self._s_hint))
        return theta_r + _side(self) * np.linspace(0.0, np.pi, 65)


class WindowTowardPath(SeedFollower):
    """(b) ``theta_m`` within ``pi/2`` of the path tangent on the side that approaches the
    path (both sides within 1 unit of it): RobustFollower's search."""

    name = "SeedFollower[pi/2 window]"

    def _headings(self) -> NDArray[np.float64]:
        return RobustFollower._headings(self)


class CreepTurn(SeedFollower):
    """(c) Step 2's turn toward ``theta_m`` while creeping: the turn rate of the baseline
    (``err / T``) with the speed of (6.24) for the arc's curvature, in the episode's
    direction (``reverse``: against it); the speed solves ``v = safe_speed(LCU,
    LCU_req(w / v))`` by bisection (the turn in place is its limit ``v -> 0``)."""

    name = "SeedFollower[creeping turn]"
    reverse = False

    def _turn(self, q: NDArray[np.float64], y_e: float) -> tuple[float, float] | None:
        command = super()._turn(q, y_e)
        if command is None:
            return None
        w = command[1]
        sign = -self.direction if self.reverse else self.direction
        return sign * self._creep_speed(q, w, sign), w

    def _creep_speed(self, q: NDArray[np.float64], w: float, sign: int) -> float:
        p = self.params
        lcu = self.lcu if sign == self.direction else self._lcu_at(q, sign)

        def speed(v: float) -> float:
            kappa = math.inf if v <= 0.0 else abs(w) / v
            return float(
                safe_speed(
                    lcu,
                    required_lcu(kappa, self.robot.wheelbase, p.cu_robot),
                    self.task.lcu_V,
                    p.safety_factor,
                    p.V,
                )
            )

        lo, hi = 0.0, speed(math.inf)
        if hi <= 0.0 or w == 0.0:
            return hi
        for _ in range(40):  # speed(v) - v: positive at 0, not positive at speed(inf)
            mid = 0.5 * (lo + hi)
            lo, hi = (mid, hi) if speed(mid) > mid else (lo, mid)
        return lo


class CreepTurnReverse(CreepTurn):
    """(c) :class:`CreepTurn` creeping against the episode's direction."""

    name = "SeedFollower[creeping turn, reverse]"
    reverse = True


class ScaledField(SeedFollower):
    """(f) every LCU the follower reads (the threshold tests and the safe speed) is the
    field's times ``scale``, capped at ``cap``; the heading of maximum LCU and the
    gradient's direction do not change."""

    name = "SeedFollower[scaled field]"

    def __init__(
        self, env: gym.Env | None = None, *, scale: float = 1.0, cap: float = math.inf, **overrides: Any
    ) -> None:
        self.scale, self.cap = float(scale), float(cap)
        super().__init__(env, **overrides)

    def _scaled(self, lcu: float) -> float:
        return min(self.scale * lcu, self.cap)

    def _sense(self, q: NDArray[np.float64]) -> tuple[float, float, float, float, float]:
        s, y_e, theta_e, kappa_r, lcu = super()._sense(q)
        return s, y_e, theta_e, kappa_r, self._scaled(lcu)

    def _lcu_at(self, q: NDArray[np.float64], direction: int) -> float:
        return self._scaled(super()._lcu_at(q, direction))


# ---------------------------------------------------------------------- maps and robots
def _point_segment(p: NDArray[np.float64], a: NDArray[np.float64], b: NDArray[np.float64]) -> float:
    ab = b - a
    t = float(np.clip((p - a) @ ab / (ab @ ab), 0.0, 1.0))
    return float(np.hypot(*(p - a - t * ab)))


def polygon_segment_distance(
    poly: NDArray[np.float64], a: NDArray[np.float64], b: NDArray[np.float64]
) -> float:
    """Distance [unit] between a convex polygon's boundary ``(n, 2)`` and segment ``a b``
    (0 when they cross is not needed here: starts are collision-free)."""
    d = min(_point_segment(v, a, b) for v in poly)
    edges = zip(poly, np.roll(poly, -1, axis=0), strict=True)
    return min(d, *(_point_segment(e, p, q) for p, q in edges for e in (a, b)))


def near_walls(sc: Scenario, start: str, within: float = NEAR_WALL) -> list[int]:
    """Indices of the segments within ``within`` [unit] of the robot at ``start``."""
    poly = sc.robot.footprint(np.array(sc.starts[start]))
    segs = sc.workspace.segments
    return [k for k, (a, b) in enumerate(segs) if polygon_segment_distance(poly, a, b) <= within]


def offset_walls(workspace: Workspace, indices: Sequence[int], delta: float) -> Workspace:
    """``workspace`` with the segments ``indices`` moved ``delta`` [unit] to their closed
    side (the right of ``P -> Q``): a vertex between two moved segments goes to the
    corner of both offset lines, a vertex of one moved segment along its normal; every
    segment that shares a moved vertex follows it (the chain stays closed)."""
    segs = workspace.segments.copy()
    normals = {}
    for k in indices:
        d = segs[k, 1] - segs[k, 0]
        normals[k] = np.array([d[1], -d[0]]) / np.hypot(*d)
    moves: dict[tuple[float, float], list[NDArray[np.float64]]] = {}
    for k, n in normals.items():
        for end in (0, 1):
            moves.setdefault(tuple(segs[k, end].tolist()), []).append(n)
    shift = {}
    for key, ns in moves.items():
        if len(ns) == 1:
            shift[key] = delta * ns[0]
        else:  # the corner of the two offset lines
            n1, n2 = ns[0], ns[1]
            shift[key] = delta * (n1 + n2) / (1.0 + float(n1 @ n2))
    out = segs.copy()
    for k in range(len(segs)):
        for end in (0, 1):
            key = tuple(segs[k, end].tolist())
            if key in shift:
                out[k, end] = segs[k, end] + shift[key]
    return Workspace(out)


def with_workspace(sc: Scenario, workspace: Workspace, name: str) -> Scenario:
    """``sc`` with another workspace (validated: starts free, path inside)."""
    data = sc.to_dict() | {"name": name, "segments": workspace.to_list()}
    return Scenario.from_dict(data)


def shifted_robot(shift: float) -> Robot:
    """The default robot with its axle moved ``shift`` [unit] forward within its polygon
    (the polygon moved ``-shift`` along the body x axis)."""
    r = Robot.default()
    vertices = r.vertices - np.array([shift, 0.0])
    return Robot(vertices, r.wheelbase, r.v_max, r.w_max, a_max=r.a_max, alpha_max=r.alpha_max)


@cache
def general() -> Scenario:
    return scenarios.load("general")


# ---------------------------------------------------------------------- variants
AgentFactory = Callable[..., RobustFollower]


@dataclass(frozen=True)
class Variant:
    """One ablation: the baseline with one change.

    :param key: short identifier.
    :param cause: ``"baseline"`` or the candidate ``"a"`` ... ``"f"`` (module docstring).
    :param label: the table's text.
    :param agent: the follower's constructor ``(env, **params)``.
    :param overrides: follower parameters (beside each case's own).
    :param wall_offset: (a) the near walls moved out by this much [unit].
    :param axle_shift: (d) the axle moved forward by this much [unit].
    :param segments: a whole map's segments instead of ``general``'s (the fitted map).
    """

    key: str
    cause: str
    label: str
    agent: AgentFactory = SeedFollower
    overrides: dict[str, Any] = field(default_factory=dict)
    wall_offset: float = 0.0
    axle_shift: float = 0.0
    segments: tuple[tuple[tuple[float, float], tuple[float, float]], ...] | None = None


def build_variants() -> list[Variant]:
    """The baseline and the one-at-a-time variants of (a)-(f)."""
    return [
        Variant("baseline", "baseline", "baseline: SeedFollower, general, V = 0.7"),
        *(
            Variant(f"walls+{d:g}", "a", f"near walls moved out {d:g} unit{'s' * (d != 1)}", wall_offset=d)
            for d in (1.0, 2.0, 3.0)
        ),
        Variant("half", "b", "theta_m: half turn toward the path", HalfTowardPath),
        Variant("window", "b", "theta_m: pi/2 window toward the path", WindowTowardPath),
        Variant("creep", "c", "turn while creeping forward", CreepTurn),
        Variant("creep_rev", "c", "turn while creeping backward", CreepTurnReverse),
        Variant("axle+2", "d", "axle 2 units forward", overrides={"l_c": L_C}, axle_shift=2.0),
        Variant("axle_mid", "d", "axle at the polygon's middle", overrides={"l_c": L_C}, axle_shift=4.66),
        Variant("V0.5", "e", "V = 0.5 unit/s", overrides={"V": 0.5}),
        Variant("V1.0", "e", "V = 1.0 unit/s", overrides={"V": 1.0}),
        *(
            Variant(f"scale{c:g}", "f", f"field x {c:g}", partial(ScaledField, scale=c))
            for c in (0.5, 0.75, 1.5)
        ),
        Variant("cap1", "f", "field capped at 1.0", partial(ScaledField, cap=1.0)),
    ]


@cache
def _templates_for(shift: float) -> None:
    """Build (once, into the template cache) the templates of :func:`shifted_robot`, so
    the env finds them instead of starting a background build."""
    if shift:
        load_templates(TemplateSpec(shifted_robot(shift)), missing="build", progress=False)


def scenario_for(variant: Variant, sim: str) -> Scenario:
    """The map and robot of ``variant`` for ``sim`` (``general`` changed as named)."""
    return _scenario(variant.wall_offset, variant.axle_shift, variant.segments, START_OF[sim], variant.key)


@cache
def _scenario(offset: float, shift: float, segments: Any, start: str, key: str) -> Scenario:
    sc = general()
    if segments is not None:
        sc = with_workspace(sc, Workspace(np.array(segments, dtype=np.float64)), f"general[{key}]")
    if offset:
        sc = with_workspace(sc, offset_walls(sc.workspace, near_walls(sc, start), offset), f"general[{key}]")
    if shift:
        _templates_for(shift)
        sc = replace(sc, robot=shifted_robot(shift))
    # only the sim's own start is checked (a moved axle may put another start in a wall)
    pose = sc.starts[start]
    data = sc.to_dict() | {
        "name": f"general[{key}]",
        "start": list(pose),
        "starts": {start: list(pose)},
        "directions": {start: sc.direction(start)},
    }
    return Scenario.from_dict(data)


# ---------------------------------------------------------------------- running
def run_episode_summary(
    variant: Variant, case: Case, seed: int, agent: AgentFactory | None = None, env: gym.Env | None = None
) -> dict[str, Any]:
    """One episode of ``variant`` (or of ``agent`` on its map) on ``case``: what the tables
    need."""
    if env is None:
        env = make_env(variant, case)
    make = agent or variant.agent
    follower = make(env, **{**case.follower, **variant.overrides})
    ep = run_episode(
        env, follower, seed=seed, options=reset_options(case), record_state=("mode", "_theta_m", "_periods")
    )
    T = follower.T
    modes = [st["mode"] for st in ep.agent_state]
    rec = [k for k, m in enumerate(modes) if m is not Mode.FOLLOWING]
    # Step 2 starts: the period that picked theta_m; the turn it asks for from the pose then
    starts = [k for k, st in enumerate(ep.agent_state) if st["mode"] is Mode.TURNING and st["_periods"] == 1]
    turns = [abs(wrap(ep.agent_state[k]["_theta_m"] - ep.true_poses[k][2])) for k in starts]
    return {
        "seed": seed,
        "collided": ep.collided,
        "reached": ep.reached,
        "time": round(T * ep.steps, 2),
        "recoveries": int(follower.recovery_count),
        "first_recovery": round(T * rec[0], 2) if rec else None,
        "collision_mode": modes[-1].value if ep.collided and modes else None,
        "turns": [round(float(t), 3) for t in turns],
        "collision_turn": round(float(turns[-1]), 3) if ep.collided and modes[-1] is Mode.TURNING else None,
        "final_s": round(float(ep.infos[-1]["s"]), 2) if ep.infos else None,
    }


def make_env(variant: Variant, case: Case) -> gym.Env:
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", DeprecationWarning)
        return gym.make(
            "cuf_gym/PathFollowing-v0",
            scenario=scenario_for(variant, case.name),
            cu_robot=case.cu_robot,
            sensor_noise=case.sensor_noise,
            time_limit=case.time_limit,
        )


def run_variant(
    variant: Variant, sims: Sequence[str], seeds: Sequence[int], agent: AgentFactory | None = None
) -> dict[str, list[dict[str, Any]]]:
    """Episodes of ``variant`` per sim and seed (an error building the variant's map, e.g.
    a start in collision, is recorded instead)."""
    cases = build_cases()
    out: dict[str, list[dict[str, Any]]] = {}
    for sim in sims:
        try:
            env = make_env(variant, cases[sim])
        except ValueError as exc:
            out[sim] = [{"seed": s, "error": str(exc).split(": ", 1)[-1]} for s in seeds]
            continue
        out[sim] = [run_episode_summary(variant, cases[sim], s, agent, env) for s in seeds]
    return out


def good_run(run: dict[str, Any], sim: str) -> bool:
    """An arrival without collision, recoveries within 2 of the seed's and at most 1.5 x
    the seed's time."""
    seed = SEED_REPORTED[sim]
    return bool(
        run.get("reached")
        and abs(run["recoveries"] - float(seed["recoveries"] or 0)) <= 2
        and run["time"] <= 1.5 * float(seed["time"] or 0)
    )


def seed_target(runs: list[dict[str, Any]], sim: str) -> bool:
    """SeedFollower completes ``sim`` like the seed: no collision, and at least 3 of 5 runs
    (3/5 of the seeds) :func:`good_run`."""
    if any("error" in r for r in runs):
        return False
    return not any(r["collided"] for r in runs) and sum(good_run(r, sim) for r in runs) >= math.ceil(
        0.6 * len(runs)
    )


def _spread(values: list[float]) -> str:
    if not values:
        return "-"
    if len(values) == 1 or min(values) == max(values):
        return f"{values[0]:g}"
    return f"{float(np.median(values)):g} [{min(values):g}, {max(values):g}]"


def aggregate(runs: list[dict[str, Any]], sim: str) -> dict[str, Any]:
    if any("error" in r for r in runs):
        return {"n": len(runs), "error": runs[0]["error"]}
    return {
        "n": len(runs),
        "collided": sum(r["collided"] for r in runs),
        "reached": sum(r["reached"] for r in runs),
        "first_recovery": [r["first_recovery"] for r in runs if r["first_recovery"] is not None],
        "recoveries": [r["recoveries"] for r in runs],
        "arrival_time": [r["time"] for r in runs if r["reached"]],
        "collision_time": [r["time"] for r in runs if r["collided"]],
        "collision_modes": dict(Counter(r["collision_mode"] for r in runs if r["collided"])),
        "turns": sorted(t for r in runs for t in r["turns"]),
        "collision_turns": [r["collision_turn"] for r in runs if r["collision_turn"] is not None],
        "completed_turns": sorted(
            t for r in runs for t in r["turns"][: len(r["turns"]) - (r["collision_turn"] is not None)]
        ),
        "good_runs": sum(good_run(r, sim) for r in runs),
        "target": seed_target(runs, sim),
    }


def row(label: str, a: dict[str, Any]) -> list[str]:
    if "error" in a:
        return [label, "-", "-", "-", "-", "-", "-", f"not run: {a['error'].split(' (')[0]}"]
    modes = ", ".join(f"{m} {k}" for m, k in sorted(a["collision_modes"].items()))
    when = f" at {_spread(a['collision_time'])} s" if a["collided"] else ""
    turns = _spread([round(t, 2) for t in a["turns"]])
    return [
        label,
        f"{a['collided']} / {a['n']}",
        f"{a['reached']} / {a['n']}",
        _spread(a["first_recovery"]),
        _spread(a["recoveries"]),
        _spread(a["arrival_time"]),
        turns,
        (modes + when) if modes else "-",
    ]


HEADER = (
    "variant",
    "collides",
    "arrives",
    "first recovery [s]",
    "recoveries",
    "arrival [s]",
    "Step 2 turn [rad]",
    "collided while (at)",
)


def seed_row(sim: str) -> list[str]:
    r = SEED_REPORTED[sim]
    first = "-" if r["first_recovery"] is None else f"~{r['first_recovery']:g}"
    return [
        "**the seed (dissertation)**",
        "0 / 1",
        "1 / 1",
        first,
        f"{r['recoveries']:g}",
        f"{r['time']:g}",
        "-",
        "-",
    ]


def markdown(rows: list[list[str]], header: Sequence[str] = HEADER) -> str:
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    return "\n".join(lines + ["| " + " | ".join(r) + " |" for r in rows]) + "\n"


# ---------------------------------------------------------------------- the map fit
#: The free wall vertices of the fit: the top wall above the sim 2 start and the bottom
#: alcove's floor under the sim 3 start (``general``'s coordinates; the fit moves their y).
FIT_VERTICES: tuple[tuple[float, float], ...] = (
    (-4.0, 8.0),
    (-10.0, 12.95),
    (-15.0, 13.3),
    (-22.0, 13.5),
    (-29.0, 14.5),
    (-16.0, -5.0),
    (-12.0, -6.5),
    (0.0, -9.2),
    (5.0, -8.38),
    (10.0, -11.0),
    (14.0, -10.0),
    (2.0, 7.5),
    (7.0, 10.0),
    (13.0, 11.0),
    (19.0, -8.0),
    (24.0, -1.5),
    (30.0, -1.8),
)
#: Bounds of each vertex's move away from the path [unit] (negative: toward it).
FIT_BOUNDS = (-2.0, 3.0)
#: Evaluations of the fit (``--refit``; each runs sims 2-5 over the tuning seeds).
FIT_BUDGET = 500
#: The fit's result (``--refit`` with the defaults: seed 0, 476 evaluations, loss 1.55),
#: one move per :data:`FIT_VERTICES` [unit].
FIT_EVALUATIONS = 476
FITTED_DY: tuple[float, ...] = (
    1.812,
    -1.038,
    0.819,
    2.478,
    0.158,
    2.267,
    0.524,
    1.333,
    2.901,
    2.658,
    0.199,
    0.325,
    -1.678,
    2.346,
    1.726,
    2.436,
    0.202,
)


def moved_vertices(dy: Sequence[float] | NDArray[np.float64]) -> NDArray[np.float64]:
    """``general``'s segments with the vertices :data:`FIT_VERTICES` moved away from the
    path by ``dy`` [unit] (up for the top wall, down for the floor)."""
    segs = general().workspace.segments.copy()
    for (x, y), d in zip(FIT_VERTICES, dy, strict=True):
        away = 1.0 if y > 0 else -1.0
        hit = np.isclose(segs[..., 0], x) & np.isclose(segs[..., 1], y)
        segs[hit, 1] = y + away * d
    return segs


def fitted_scenario(dy: Sequence[float] | None = None) -> Scenario:
    """The fitted map as a scenario of its own (``general`` with the vertices moved by
    ``dy``, default :data:`FITTED_DY`; every start checked); the shipped ``general`` is
    not changed."""
    segs = moved_vertices(FITTED_DY if dy is None else dy).round(4)
    return with_workspace(general(), Workspace(segs), "general[fitted]")


def fitted_variant(dy: Sequence[float] | NDArray[np.float64], key: str = "fitted") -> Variant:
    segs = moved_vertices(dy)
    frozen = tuple((tuple(map(float, p)), tuple(map(float, q))) for p, q in segs.round(4))
    return Variant(key, "fit", "fitted map (free wall vertices)", segments=frozen)  # type: ignore[arg-type]


def fit_loss(runs: dict[str, list[dict[str, Any]]]) -> float:
    """0 when every sim meets :func:`seed_target` with every run good; collisions, missed
    arrivals, recovery counts and time beyond the seed's bounds add to it."""
    loss = 0.0
    for sim, rs in runs.items():
        seed = SEED_REPORTED[sim]
        if any("error" in r for r in rs):
            return 1e3
        for r in rs:
            if r["collided"]:
                loss += 10.0 + 5.0 * (1.0 - min(r["time"], 60.0) / 60.0)
            elif not r["reached"]:
                loss += 6.0
            else:
                loss += max(0.0, abs(r["recoveries"] - float(seed["recoveries"] or 0)) - 2.0)
                loss += max(0.0, r["time"] / float(seed["time"] or 1) - 1.5) * 4.0
                loss += 0.05 * abs(r["recoveries"] - float(seed["recoveries"] or 0))
    return loss


#: Sim 4 (twice the noise) is fitted over these noise seeds too (not the held-out ones).
EXTRA_SIM4_SEEDS = (10, 11, 12, 13, 14)
#: The follower's own targets on the fitted map are checked below this loss.
ROBUST_CHECK_BELOW = 3.0
#: Table 6.1's sim 1 (for the RobustFollower check): no recovery, 75 s.
SIM1_REPORTED = {"recoveries": 0, "time": 75.0}


def fit_runs(
    variant: Variant, seeds: Sequence[int], agent: AgentFactory | None = None
) -> dict[str, list[dict[str, Any]]]:
    """The fit's episodes: sims 2-5 over ``seeds``, sim 4 over :data:`EXTRA_SIM4_SEEDS` too."""
    runs = run_variant(variant, SIMS, seeds, agent)
    runs["sim4"] = runs["sim4"] + run_variant(variant, ("sim4",), EXTRA_SIM4_SEEDS, agent)["sim4"]
    return runs


def robust_penalty(runs: dict[str, list[dict[str, Any]]]) -> float:
    """RobustFollower on the fitted map: 10 per collision, 5 per run that does not arrive,
    0.5 per arrival beyond 1.5 x the seed's time or 2 recoveries off the seed's count."""
    out = 0.0
    for sim, rs in runs.items():
        ref = SIM1_REPORTED if sim == "sim1" else SEED_REPORTED[sim]
        for r in rs:
            if "error" in r or r["collided"]:
                out += 10.0
            elif not r["reached"]:
                out += 5.0
            else:
                out += 0.5 * (r["time"] > 1.5 * float(ref["time"] or 0))
                out += 0.5 * (abs(r["recoveries"] - float(ref["recoveries"] or 0)) > 2)
    return out


def fit_map(seeds: Sequence[int], budget: int, rng_seed: int = 0) -> dict[str, Any]:
    """Differential evolution over the vertex moves (at most ``budget`` evaluations): the
    loss :func:`fit_loss` of SeedFollower on :func:`fit_runs`, plus, for a map below
    :data:`ROBUST_CHECK_BELOW`, :func:`robust_penalty` of RobustFollower on sims 1-5."""
    from scipy.optimize import differential_evolution

    history: list[dict[str, Any]] = []

    def objective(dy: NDArray[np.float64]) -> float:
        if len(history) >= budget:
            return 1e3
        try:
            v = fitted_variant(dy)
            loss = fit_loss(fit_runs(v, seeds))
            if loss < ROBUST_CHECK_BELOW:
                loss += robust_penalty(run_variant(v, ("sim1", *SIMS), seeds, agent=RobustFollower))
        except ValueError:
            loss = 1e3
        history.append({"dy": [round(float(v), 3) for v in dy], "loss": round(loss, 4)})
        print(f"  fit eval {len(history)}: loss {loss:.3f} dy {np.round(dy, 2).tolist()}", flush=True)
        return loss

    n = len(FIT_VERTICES)
    popsize = 2  # x n parameters per generation
    maxiter = max(1, budget // (popsize * n) - 1)
    res = differential_evolution(
        objective,
        [FIT_BOUNDS] * n,
        popsize=popsize,
        maxiter=maxiter,
        seed=rng_seed,
        polish=False,
        init="latinhypercube",
        x0=np.zeros(n),
        tol=0.0,
        updating="immediate",
    )
    best = min(history, key=lambda h: h["loss"])
    return {
        "best_dy": best["dy"],
        "best_loss": best["loss"],
        "evaluations": len(history),
        "history": history,
        "message": str(res.message),
    }


# ---------------------------------------------------------------------- main
def start_readings(sc: Scenario | None = None) -> dict[str, Any]:
    """LCU at the sim 2 and 3 starts of ``sc`` (default ``general``), the heading Step 2
    picks there over all headings, the walls near them, and the forward LCU along the path
    every 0.5 unit (min, median, max)."""
    sc = sc or general()
    fld = LCUField(sc.robot, sc.workspace)  # the env's: V = 1, T = 0.5
    out: dict[str, Any] = {}
    for start, direction in (("sim2", 1), ("sim3", -1)):
        q = np.array(sc.starts[start])
        heads = np.linspace(-np.pi, np.pi, 128, endpoint=False)
        poses = np.column_stack([np.full_like(heads, q[0]), np.full_like(heads, q[1]), heads])
        lcu = np.asarray(fld(poses, direction=direction))
        out[start] = {
            "pose": q.tolist(),
            "lcu": round(float(fld(q, direction=direction)), 3),
            "theta_m_all": round(float(heads[np.argmax(lcu)]), 3),
            "turn_to_theta_m": round(float(wrap(heads[np.argmax(lcu)] - q[2])), 3),
            "lcu_at_theta_m": round(float(lcu.max()), 3),
            "near_walls": near_walls(sc, start),
        }
    along = np.asarray(fld(sc.path.sample_every(0.5)))
    out["path_lcu"] = [round(float(f(along)), 3) for f in (np.min, np.median, np.max)]
    return out


def main(argv: Sequence[str] | None = None) -> dict[str, Any]:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2, 3, 4], help="tuning noise seeds")
    parser.add_argument(
        "--held-out", type=int, nargs="+", default=[5, 6, 7, 8, 9], help="held-out noise seeds"
    )
    parser.add_argument(
        "--refit", action="store_true", help="run the map fit again (default: check the stored FITTED_DY)"
    )
    parser.add_argument("--fit-budget", type=int, default=FIT_BUDGET, help="map-fit evaluations at most")
    parser.add_argument("--no-fit", action="store_true", help="skip the fitted map")
    parser.add_argument("--json", type=Path, default=RESULTS_DIR / f"{RESULTS_NAME}.json")
    parser.add_argument("--md", type=Path, default=DOC_PATH)
    args = parser.parse_args(argv)
    t0 = time.perf_counter()
    results: dict[str, Any] = {
        "seeds": args.seeds,
        "held_out": args.held_out,
        "seed_reported": SEED_REPORTED,
        "start_readings": start_readings(),
        "variants": {},
    }
    variants = build_variants()
    for v in variants:
        runs = run_variant(v, SIMS, args.seeds)
        held = run_variant(v, SIMS, args.held_out)
        results["variants"][v.key] = {
            "cause": v.cause,
            "label": v.label,
            "runs": runs,
            "aggregate": {s: aggregate(r, s) for s, r in runs.items()},
            "held_out_runs": held,
            "held_out_aggregate": {s: aggregate(r, s) for s, r in held.items()},
        }
        print(
            f"{v.key}: "
            + "; ".join(
                f"{s} {a.get('collided', '-')} coll / {a.get('reached', '-')} arr"
                for s, a in results["variants"][v.key]["aggregate"].items()
            ),
            flush=True,
        )
    if not args.no_fit:
        if args.refit:
            fit = fit_map(args.seeds, args.fit_budget)
        else:  # the stored result of `--refit` (its loss recomputed)
            stored = fit_runs(fitted_variant(FITTED_DY), args.seeds)
            fit = {"best_dy": list(FITTED_DY), "seed_loss": round(fit_loss(stored), 4), "stored": True}
        fv = fitted_variant(fit["best_dy"])
        fit["segments"] = [list(map(list, s)) for s in fv.segments or ()]
        fit["vertices"] = [
            {"from": list(p), "dy_away": d} for p, d in zip(FIT_VERTICES, fit["best_dy"], strict=True)
        ]
        for label, seeds in (("tuning", args.seeds), ("held_out", args.held_out)):
            seed_runs = run_variant(fv, SIMS, seeds)
            robust_runs = run_variant(fv, ("sim1", *SIMS), seeds, agent=RobustFollower)
            robust_base = run_variant(variants[0], ("sim1", *SIMS), seeds, agent=RobustFollower)
            sim1 = run_variant(fv, ("sim1",), seeds)
            fit["readings"] = start_readings(fitted_scenario(fit["best_dy"]))
            fit[label] = {
                "seed_follower": {s: aggregate(r, s) for s, r in seed_runs.items()},
                "seed_follower_sim1": aggregate(sim1["sim1"], "sim2"),
                "robust": {s: _robust_aggregate(r) for s, r in robust_runs.items()},
                "robust_general": {s: _robust_aggregate(r) for s, r in robust_base.items()},
                "seed_follower_runs": seed_runs,
                "robust_runs": robust_runs,
            }
        results["fit"] = fit
    results["seconds"] = round(time.perf_counter() - t0, 1)
    args.json.parent.mkdir(parents=True, exist_ok=True)
    args.json.write_text(
        json.dumps(
            {"benchmark": RESULTS_NAME, **results, "environment": environment()}, indent=2, default=str
        )
    )
    args.md.parent.mkdir(parents=True, exist_ok=True)
    args.md.write_text(render_markdown(results, variants))
    print(args.json)
    print(args.md)
    return results


def _robust_aggregate(runs: list[dict[str, Any]]) -> dict[str, Any]:
    if any("error" in r for r in runs):
        return {"error": runs[0]["error"]}
    return {
        "n": len(runs),
        "collided": sum(r["collided"] for r in runs),
        "reached": sum(r["reached"] for r in runs),
        "recoveries": [r["recoveries"] for r in runs],
        "arrival_time": [r["time"] for r in runs if r["reached"]],
    }


def render_markdown(results: dict[str, Any], variants: Sequence[Variant]) -> str:
    """The document (filled in by :data:`DOC_TEMPLATE`'s parts)."""
    parts = [DOC_INTRO.format(seeds=_seeds(results["seeds"]), held=_seeds(results["held_out"]))]
    sr = results["start_readings"]
    fill = {f"{k}_{f}": v for k, r in sr.items() if isinstance(r, dict) for f, v in r.items()}
    parts.append(DOC_STARTS.format(path=sr["path_lcu"], **fill))
    for sim in SIMS:
        rows = [seed_row(sim)]
        for v in variants:
            a = results["variants"][v.key]["aggregate"][sim]
            rows.append(row(f"({v.cause}) {v.label}" if v.cause != "baseline" else v.label, a))
        parts.append(f"### {sim} (noise seeds {_seeds(results['seeds'])})\n\n" + markdown(rows))
    rows = []
    for v in variants:
        for sim in SIMS:
            a = results["variants"][v.key]["held_out_aggregate"][sim]
            rows.append(row(f"{v.key} {sim}", a))
    parts.append(DOC_HELD.format(held=_seeds(results["held_out"])) + markdown(rows))
    if "fit" in results:
        parts.append(_fit_markdown(results["fit"], results))
    parts.append(conclusion(results))
    return "\n".join(parts)


def totals(results: dict[str, Any], key: str, which: str = "aggregate") -> dict[str, Any]:
    """Sums over sims 2-5 of one variant: runs, collisions (in Step 2's turn), arrivals,
    sims meeting :func:`seed_target` (a variant that could not run counts none)."""
    aggs = [a for a in results["variants"][key][which].values() if "error" not in a]
    return {
        "runs": sum(a["n"] for a in aggs),
        "collided": sum(a["collided"] for a in aggs),
        "turning": sum(a["collision_modes"].get("turning", 0) for a in aggs),
        "reached": sum(a["reached"] for a in aggs),
        "targets": sum(bool(a["target"]) for a in aggs),
        "sims": len(aggs),
        "collision_turns": sorted(t for a in aggs for t in a["collision_turns"]),
        "completed_turns": sorted(t for a in aggs for t in a["completed_turns"]),
    }


def summary_rows(results: dict[str, Any], which: str = "aggregate") -> list[list[str]]:
    rows = []
    for key, v in results["variants"].items():
        t = totals(results, key, which)
        label = v["label"] if v["cause"] == "baseline" else f"({v['cause']}) {v['label']}"
        rows.append(
            [
                label,
                f"{t['collided']} / {t['runs']}",
                str(t["turning"]),
                _spread([round(x, 2) for x in t["collision_turns"]]),
                f"{max(t['completed_turns']):.2f}" if t["completed_turns"] else "-",
                f"{t['reached']} / {t['runs']}",
                f"{t['targets']} of {t['sims']}",
            ]
        )
    return rows


def conclusion(results: dict[str, Any]) -> str:
    """The summary table over sims 2-5 and the conclusion drawn from it."""
    seeds, held = _seeds(results["seeds"]), _seeds(results["held_out"])
    t = {k: totals(results, k) for k in results["variants"]}
    h = {k: totals(results, k, "held_out_aggregate") for k in results["variants"]}
    out = [
        f"## Summary over sims 2-5\n\nNoise seeds {seeds} (held-out {held} in brackets where they differ); "
        '"meeting the seed\'s numbers": no collision, and at least 3 of 5 runs arriving with recoveries '
        "within 2 of the seed's and in at most 1.5 x its time.\n"
    ]
    rows = summary_rows(results)
    for r, hr in zip(rows, summary_rows(results, "held_out_aggregate"), strict=True):
        for i in range(1, len(r)):
            if hr[i] != r[i]:
                r[i] += f" ({hr[i]})"
    out.append(markdown(rows, SUMMARY_HEADER))
    b, w, half = t["baseline"], t["window"], t["half"]
    walls = [t[k] for k in ("walls+1", "walls+2", "walls+3")]
    fit = results.get("fit", {})
    out.append(
        DOC_CONCLUSION.format(
            b_coll=b["collided"],
            b_runs=b["runs"],
            b_turn=b["turning"],
            w_coll=w["collided"],
            w_reach=w["reached"],
            w_runs=w["runs"],
            w_tgt=w["targets"],
            wh_coll=h["window"]["collided"],
            wh_reach=h["window"]["reached"],
            wh_tgt=h["window"]["targets"],
            half_coll=half["collided"],
            walls_coll=_and([x["collided"] for x in walls]),
            walls_reach=_and([x["reached"] for x in walls]),
            fit_text=_fit_conclusion(fit),
        )
    )
    return "\n".join(out)


def _fit_conclusion(fit: dict[str, Any]) -> str:
    if not fit:
        return "The map fit was not run."
    met = {
        k: sum(bool(a.get("target")) for a in fit[k]["seed_follower"].values())
        for k in ("tuning", "held_out")
    }
    coll = {
        k: sum(a.get("collided", 0) for a in fit[k]["seed_follower"].values()) for k in ("tuning", "held_out")
    }
    rob = {
        k: (
            sum(a.get("collided", 0) for a in fit[k]["robust"].values()),
            sum(a.get("reached", 0) for a in fit[k]["robust"].values()),
            sum(a.get("n", 0) for a in fit[k]["robust"].values()),
        )
        for k in ("tuning", "held_out")
    }
    r = fit.get("readings", {})
    return FIT_CONCLUSION.format(
        met_t=met["tuning"],
        met_h=met["held_out"],
        coll_t=coll["tuning"],
        coll_h=coll["held_out"],
        rc_t=rob["tuning"][0],
        rr_t=rob["tuning"][1],
        rn_t=rob["tuning"][2],
        rc_h=rob["held_out"][0],
        rr_h=rob["held_out"][1],
        rn_h=rob["held_out"][2],
        s2_lcu=r.get("sim2", {}).get("lcu"),
        s2_turn=r.get("sim2", {}).get("turn_to_theta_m"),
        s3_lcu=r.get("sim3", {}).get("lcu"),
        s3_turn=r.get("sim3", {}).get("turn_to_theta_m"),
        path=r.get("path_lcu"),
        s3_time=_range(fit, "sim3"),
        s4_time=_range(fit, "sim4"),
    )


def _range(fit: dict[str, Any], sim: str) -> str:
    """Arrival times of SeedFollower on the fitted map over both seed sets, ``lo-hi``."""
    t = [x for k in ("tuning", "held_out") for x in fit[k]["seed_follower"][sim]["arrival_time"]]
    return f"{min(t):g}-{max(t):g}" if t else "-"


def _and(values: Sequence[int]) -> str:
    return ", ".join(str(v) for v in values[:-1]) + f" and {values[-1]}"


def _seeds(seeds: Sequence[int]) -> str:
    return (
        f"{seeds[0]}-{seeds[-1]}" if list(seeds) == list(range(seeds[0], seeds[-1] + 1)) else str(list(seeds))
    )


def _fit_markdown(fit: dict[str, Any], results: dict[str, Any]) -> str:
    verts = ", ".join(f"({p['from'][0]:g}, {p['from'][1]:g}) {p['dy_away']:+.2f}" for p in fit["vertices"])
    r = fit["readings"]
    out = [
        DOC_FIT.format(
            n=len(fit["vertices"]),
            evals=fit.get("evaluations", FIT_EVALUATIONS),
            verts=verts,
            seeds=_seeds(results["seeds"]),
            s2_lcu=r["sim2"]["lcu"],
            s2_turn=r["sim2"]["turn_to_theta_m"],
            s3_lcu=r["sim3"]["lcu"],
            s3_turn=r["sim3"]["turn_to_theta_m"],
            path=r["path_lcu"],
            gen_path=results["start_readings"]["path_lcu"],
        )
    ]
    for label, title in (("tuning", "tuning seeds"), ("held_out", "held-out seeds")):
        f = fit[label]
        rows = [
            row(sim, a) + ["met" if a.get("target") else "missed"] for sim, a in f["seed_follower"].items()
        ]
        rows.append(row("sim1", f["seed_follower_sim1"]) + [""])
        out.append(
            f"SeedFollower on the fitted map, {title}:\n\n"
            + markdown(rows, (*HEADER[:-1], "collided while (at)", "seed target"))
        )
        rrows = []
        for sim, a in f["robust"].items():
            b = f["robust_general"][sim]
            rrows.append(
                [
                    sim,
                    f"{a.get('collided')} / {a.get('n')}",
                    f"{a.get('reached')} / {a.get('n')}",
                    _spread(a.get("recoveries", [])),
                    _spread(a.get("arrival_time", [])),
                    f"{b.get('reached')} / {b.get('n')}, {_spread(b.get('arrival_time', []))} s",
                ]
            )
        out.append(
            f"RobustFollower on the fitted map, {title}:\n\n"
            + markdown(
                rrows,
                ("sim", "collides", "arrives", "recoveries", "arrival [s]", "on general: arrives, arrival"),
            )
        )
    return "\n".join(out)


DOC_INTRO = """# Why the dissertation's own follower collides in its sims 2-5

`agents.SeedFollower` is the dissertation's path follower alone (Algorithm 6.2 with the
recovery of Algorithm 6.1, speed by (6.24) and its safety factor). On the `general` map it
reaches the end of sim 1 but collides in every run of sims 2-5 within a few seconds,
where the dissertation reports that all five finish. This page tests the candidate causes
one at a time. Run `python -m benchmarks.paper.seed_diagnosis` to regenerate it (results:
`benchmarks/results/seed_diagnosis.json`).

**Setup.** The sims of `benchmarks/paper/follower.py` (the `general` map, `V = 0.7`,
Table 6.1 parameters, wheel-speed noise `cu_robot` 0.2, sim 4 0.4, no pose noise). Each
variant below changes ONE thing of that baseline:

- (a) **map**: the walls within 2 units of the robot at the start moved outward by 1, 2
  or 3 units (sims 2, 4, 5: the top wall above the start and the top narrowing; sim 3:
  the bottom alcove's floor and the bottom narrowing);
- (b) **heading search of Step 2**: `theta_m` over all headings (baseline), over the half
  turn whose motion in the run's direction approaches the path ("a temporary path leading
  toward the current optimal path"), or within `pi/2` of the path tangent on that side;
- (c) **the turn of Step 2**: in place (baseline) or while creeping at the safe speed
  (6.24) of the turn's arc, forward or backward ("a small-radius path or even a
  zero-radius path");
- (d) **the axle's position** within the robot polygon: 2 units forward, or at the
  polygon's middle (the start poses stay the axle's; `l_c` stays 14.32);
- (e) **V**: 0.5 or 1.0 unit/s instead of 0.7;
- (f) **the field's scale**: the LCU the follower reads times 0.5, 0.75 or 1.5, or capped
  at 1.0 (the dissertation's field along the path is 0.3-1.0, ours 0.36-2.23).

Each table gives, over noise seeds {seeds}: how many runs collide and arrive at the path's
end, the first recovery's start, the recovery count and the arrival time (median [min,
max]), the size of the turns Step 2 asked for (`|theta_m - theta|` at each recovery), and
in which mode the robot was when it touched a wall (`turning` is Step 2, the turn toward
`theta_m`; `stabilizing` is Step 4; `following` is Algorithm 6.2's normal mode). The
held-out noise seeds {held} follow.
"""

DOC_STARTS = """## The starts

| start | pose | LCU | `theta_m` (all headings) | turn to it | LCU there | walls within 2 units |
|---|---|---|---|---|---|---|
| sim 2 (4, 5), forward | {sim2_pose} | {sim2_lcu} | {sim2_theta_m_all} | {sim2_turn_to_theta_m} \
| {sim2_lcu_at_theta_m} | segments {sim2_near_walls} |
| sim 3, backward | {sim3_pose} | {sim3_lcu} | {sim3_theta_m_all} | {sim3_turn_to_theta_m} \
| {sim3_lcu_at_theta_m} | segments {sim3_near_walls} |

Both starts read an LCU below `LCU_min = 0.2`, so recovery starts at t = 0 (the
dissertation's first recoveries come at about 4 s and 1 s). Over all headings, the heading
of maximum LCU at the start position lies almost behind the robot: Step 2 asks for a turn
in place of {sim2_turn_to_theta_m} rad (sim 2) or {sim3_turn_to_theta_m} rad (sim 3). The
forward LCU along the path (every 0.5 unit) ranges over {path} (min, median, max); the
dissertation's Fig. 5.4(b) stays within 0.3-1.0.

## One cause at a time
"""

DOC_HELD = """## Held-out noise seeds {held}

Every variant again, on noise seeds the fit below did not see.

"""

DOC_FIT = """## A fitted map

The dissertation gives no wall coordinates, so every vertex of `general` is a guess. The
heights of {n} wall vertices along the passage (the top wall above the sim 2 start and the
top narrowing; the left alcove's mouth; the bottom alcove's floor under the sim 3 start and
the bottom narrowing; x kept) were fitted with `scipy.optimize.differential_evolution`
(seed 0, {evals} evaluations, moves of -2 to +3 units away from the path) so that
SeedFollower completes sims 2-5 on the tuning seeds {seeds} (sim 4, with twice the
noise, also on 10-14): no collision, and at least 3 of 5 runs arriving with recoveries
within 2 of the dissertation's and in at most 1.5 x its time. A map close to that also had
RobustFollower's runs of sims 1-5 added to the loss (a collision or a run that does not
arrive costs as much as SeedFollower's). The fitted map is a scenario of its own built by
the script (`fitted_scenario()`); the shipped `general` map is unchanged.

Moves away from the path [unit]: {verts}.

Readings on the fitted map: sim 2 start LCU {s2_lcu} with `theta_m` {s2_turn} rad from the
heading; sim 3 start LCU {s3_lcu}, `theta_m` {s3_turn} rad away; forward LCU along the path
{path} (min, median, max; `general`: {gen_path}).
"""

DOC_CONCLUSION = """## Conclusion

**What makes it collide: Step 2's turn toward a `theta_m` searched over all headings.** In
the baseline all {b_coll} of {b_runs} runs collide, {b_turn} of them during Step 2's turn in
place, 1.5-3.5 s after a recovery that starts at t = 0, each turn asked for being 2.5-2.9
rad (the heading of maximum LCU lies almost behind the robot). Turning the 19-unit robot
that far swings its rear-left corner into the top wall above it (sim 2) or its nose into
the top wall across the passage (sim 3). The one single change that removes every
collision is (b), searching `theta_m` within `pi/2` of the path tangent on the side
toward the path: {w_coll} collisions,
{w_reach} of {w_runs} arrivals, {w_tgt} of 4 sims within the dissertation's numbers
(held-out seeds: {wh_coll} collisions, {wh_reach} of 20 arrivals, {wh_tgt} of 4 sims). It
still turns in place; its turns are just short. Reading the text's "toward the optimal
path" as the half turn on the path's side is not enough: that half still holds the
heading behind the robot, and {half_coll} of 20 runs collide.

**What does not matter.** Turning while creeping forward or backward at the safe speed
(c), the speed `V` (e), and a field scaled toward the dissertation's magnitude (f: x 0.5,
x 0.75, capped at 1.0) leave all 20 runs colliding in the same turn: none of them changes
which `theta_m` is picked or when the recovery starts. Moving the axle 2 units forward (d)
does not either. With the axle in the polygon's middle the swept radius shrinks from 14.3
to 9.7 units and the first turns are short, but no run arrives: the robot cycles through
recovery after recovery (4-13) until it hits a wall, most often again in a turn of about 3
rad, or the time limit; and the sim 3 start lies in a wall.

**What the map decides: when the first recovery comes, not whether it is safe.** Moving the
walls near the starts outward (a), or scaling the field up (f, x 1.5), lifts the start LCU
above 0.2: there is no recovery at t = 0, and most runs arrive ({walls_reach} of 20 for
offsets of 1, 2 and 3 units). The size of the offset hardly matters (1, 2 and 3 units give
the same counts on the tuning seeds): what matters is that the start no longer triggers
recovery. Almost every run that arrives does so without any recovery (the dissertation: 3,
2, 3, 1), and {walls_coll} of 20 still collide, each in Step 2's turn at the first
recovery that comes later (24-50 s, on the path, |y_e| <= 0.4, with a turn of 3.0-3.1 rad
again).

So the low LCU at the starts explains half of it. The start LCUs below `LCU_min` (a property of
our reconstructed walls) are why recovery starts at t = 0. But the collision is caused by
Step 2 turning toward a heading almost behind the robot, and on this map it comes back at
any later recovery. Turning a long robot in place is safe when the turn is short; here it
is long.

{fit_text}
"""

FIT_CONCLUSION = """**The fitted map.** A map does exist on which the dissertation's algorithm as written
meets the bounds: all 4 sims on the tuning seeds, {met_h} of 4 on the held-out seeds ({coll_h}
collision, in sim 4, again in Step 2's turn toward a heading behind the robot), with
RobustFollower still at {rc_t} collisions and {rr_t} of {rn_t} arrivals (held out: {rc_h},
{rr_h} of {rn_h}). But it gets there by making recoveries rare and their turns short, not by
reproducing the dissertation's runs. At the sim 2 start `theta_m` is {s2_turn} rad from the
heading (general: about -2.9). The sim 3 start reads LCU {s3_lcu}, so sim 3 has no recovery
at all and arrives in {s3_time} s (the dissertation: 2 recoveries and 145 s). Sim 4 arrives in
{s4_time} s, where the dissertation took 165 s. Along the path the field is {path}, farther from the
dissertation's 0.3-1.0 than `general`'s. So the fit reaches the stated targets on the tuning
seeds but not on all held-out seeds. It shows that the map can hide the Step 2 problem; it is
not a better reconstruction of the dissertation's workspace. On `general`, the reading of
Step 2 that makes the dissertation's algorithm work is the `pi/2` window toward the path, the
one RobustFollower uses."""

SUMMARY_HEADER = (
    "variant",
    "collides",
    "of which in Step 2's turn",
    "that turn's size [rad]",
    "largest Step 2 turn completed [rad]",
    "arrives",
    "sims meeting the seed's numbers",
)


if __name__ == "__main__":
    main()
