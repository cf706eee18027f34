"""The seed's robust path-following simulations (seed §6.1 and §6.3, docs/following.md).

Run::

    python -m benchmarks.paper.follower [--cases straight polynomial sim1 ...] [--seed 0] [--seeds 5]
        [--out DIR]

Runs three followers on each case below over ``--seeds`` noise seeds (default 5, from
``--seed``): :class:`agents.RobustFollower` (the verified follower), :class:`agents.SeedFollower`
(the seed's Algorithm 6.2 alone: safe speed (6.24) by the safety factor, recovery by
Algorithm 6.1, no command check or other addition of the project) and
:class:`agents.ConventionalFollower` (law (6.6) at constant speed ``V``, same gains). It
draws one figure per case like the seed's Fig. 6.2-6.3 and 6.8-6.12 (the verified
follower, first seed) and prints ONE table: per case and follower the outcomes over the
seeds, median [min, max] of the time, recoveries and first recovery, the union of the
steady-state error ranges, beside the seed's reported numbers, and whether the
target holds for the verified follower (every seed reaches the end without a collision,
in at most 1.5 x the seed's time, with recoveries within +-2 of the seed's). Writes
``<out>/follower_<case>.png``, ``<out>/follower_table.md`` (``--out`` defaults to
``benchmarks/paper/figures``) and the JSON ``benchmarks/results/paper_follower.json``
(``--json PATH`` writes it elsewhere), every episode's numbers included. Runtime: about a
minute for the seven cases and five seeds once the LCU templates are loaded.

Cases (``general`` uses the Table 6.1 defaults of :class:`agents.RobustFollowerParams`):

* ``straight`` (§6.1, Fig. 6.2): the ``straight`` scenario's start ``(y_e, theta_e) =
  (10, pi/2)``; ``l_c = 10``, ``k1 = 10``, ``k2`` by (6.16) from the sensing bounds
  ``(Dy, Dtheta) = (1, 0.1)`` (10.00; the seed: "calculated from (6.16) to be 10"); 50 s.
* ``polynomial`` (§6.1, Fig. 6.3): the seed starts this one at ``(y_e, theta_e) = (10,
  pi/2)`` too (the scenario's own start is a milder ``(-2, -0.2)``), so the start is built
  like the straight one: 10 units left of the path point at ``s = 10``, heading
  ``theta_R + pi/2``; ``k1 = 20`` and ``k2 = 10`` given directly, as the seed ("k2 is
  still 10"; (6.16) would ask for ``k2 > 20``); 60 s.
* ``sim1`` ... ``sim5`` (§6.3, Fig. 6.8-6.12) in ``general``: sim1 from the named start
  ``sim1`` (near the path), sim2 from ``sim2`` ``(-17, 8, -0.2)`` (near the top wall),
  sim3 backward from ``sim3`` ``(9, -3, 0.25)``, sim4 = sim2 with ``cu_robot = 0.4`` for
  the env and the follower, sim5 = sim2 with ``k2 = 7.5, k2_recov = 1.5``; all with
  ``V = 0.7`` unit/s (:data:`SEC63_V`: sim 1's "almost constant 0.7 unit/s"; the seed
  never states V).

Noise. §6.1 has sensing uncertainty only: the env's wheel-speed noise is off
(``cu_robot = 0``; the follower keeps its Table 6.1 bound 0.2, which only enters the safe
speed (6.24), and the walls are 60 units away) and the pose noise is uniform in
``(dx, dy, dtheta) = (0.7, 0.7, 0.1)``, so the sensed lateral error is off by at most
``0.7 |sin theta_R| + 0.7 |cos theta_R| <= 0.99 <= Dy = 1`` (0.7 on the straight path)
and the sensed heading by at most ``Dtheta = 0.1``. §6.3: wheel-speed noise ``cu_robot``
(0.2, sim4 0.4) and no pose noise, as in the seed: "the control uncertainty is introduced
by corrupting the control command ... with uniformly distributed random numbers generated
from the interval [-CU_robot, CU_robot]", ``CU_robot`` being "the maximum overall control
uncertainty ... due to both sensory and control uncertainties".

Episode length. §6.1 cases run for the seed's fixed durations (50 s, 60 s) unless the
path end is reached first. In ``general`` the seed's times (75, 75, 145, 165, 70 s) are
the times it took to reach the path end, so the episodes run until the end is reached
(or a collision) with the env's default limit ``4 length / v_max + 60`` = 288 s, and the
table reports the time taken.

Steady state. The error bounds are over ``t >= t_ss``: the seed's stated settling time
where it gives one (sim2 35 s, sim3 87 s, sim4 20 s, sim5 27 s), otherwise the last 40 %
of the run (``t_ss = 0.6 t_end``: straight, polynomial, sim1). Errors ``(y_e, theta_e)``
are those of the true pose (every period, the start included), the projection hinted by
the previous one as in the env. The column "in seed's bounds from" is the first time from
which both errors stay inside the seed's reported bounds to the end ("-": they end
outside).

Figures: (a) workspace, path and trajectory (axle centre; recovery periods in orange),
robot outlines every 10 s and at the end, temporary targets ``R_temp``; (b) ``y_e`` and
``theta_e`` vs time with the seed's steady-state bounds (dotted) from ``t_ss``;
(c) commands ``v`` and ``w_e = w - w_R``, ``w_R = kappa_R v cos(theta_e) / (1 - kappa_R
y_e)`` (6.4) at the true pose where the command was issued; (d) the follower's estimated
LCU (at the sensed pose) and the estimate at the true pose, ``LCU_min`` and ``LCU_max``.
Recovery periods (mode not ``following``) are shaded in (b)-(d).
"""

from __future__ import annotations

import argparse
import json
import math
import time
from collections.abc import Sequence
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np

import cuf_gym  # noqa: F401  (registers the environments)
from agents import ConventionalFollower, Episode, Mode, RobustFollower, SeedFollower, run_episode
from agents.control_law import reference_curvature
from benchmarks._common import environment, save_results
from cuf_gym import plotting, scenarios

FIG_DIR = Path(__file__).resolve().parent / "figures"
RESULTS_NAME = "paper_follower"
RECORD = ("mode", "lcu", "recovery_count", "target")
OUTLINE_EVERY = 10.0  # [s] robot outlines in panel (a)
STEADY_FRACTION = 0.4  # last fraction of the run taken as steady state without a seed time
RECOVERY_COLOR = "tab:orange"
MAX_STARTS = 6  # recovery start times listed in the table (all of them in the JSON)


@dataclass(frozen=True)
class Case:
    """One simulation of the seed.

    :param name: case key (``--cases``).
    :param title: figure title.
    :param scenario: scenario name.
    :param start: reset option ``start`` (a named start or a pose), ``None`` = scenario start.
    :param time_limit: episode limit [s]; ``None`` = the env's default.
    :param cu_robot: the env's wheel-speed noise bound (fraction).
    :param sensor_noise: the env's pose noise bounds ``(dx, dy, dtheta)`` [unit, unit, rad].
    :param follower: keyword overrides of :class:`agents.RobustFollowerParams`.
    :param settle: the seed's settling time [s] for the steady-state bounds, or ``None``.
    :param seed_result: the seed's reported numbers (seed §6.1/§6.3).
    :param frame_motion: panel (a) frames the motion, not the whole workspace (far walls).
    """

    name: str
    title: str
    scenario: str
    start: str | tuple[float, float, float] | None
    time_limit: float | None
    cu_robot: float
    sensor_noise: tuple[float, float, float]
    follower: dict[str, Any] = field(default_factory=dict)
    settle: float | None = None
    seed_result: dict[str, Any] = field(default_factory=dict)
    frame_motion: bool = False


def offset_start(scenario: str, s: float, y_e: float, theta_e: float) -> tuple[float, float, float]:
    """The pose with path errors ``(y_e, theta_e)`` [unit, rad] at arc length ``s`` [unit]."""
    x, y, th = scenarios.load(scenario).path.pose(s)
    return (float(x - y_e * math.sin(th)), float(y + y_e * math.cos(th)), float(th + theta_e))


SEC61_NOISE = (0.7, 0.7, 0.1)
SEC63_NOISE = (0.0, 0.0, 0.0)
#: Nominal speed of the §6.3 cases [unit/s]: sim 1 runs at "almost constant 0.7 unit/s"
#: (the seed never states V; the safe speed (6.24) is capped at V where the LCU is high).
SEC63_V = 0.7


def build_cases() -> dict[str, Case]:
    """The seven cases of the module docstring."""
    cases = [
        Case(
            "straight", "Sec. 6.1 straight path (Fig. 6.2)", "straight", None, 50.0, 0.0, SEC61_NOISE,
            {"l_c": 10.0, "k1": 10.0, "sensing": (1.0, 0.1)},
            seed_result={"y_e": [-0.3, 0.3], "theta_e": [-0.13, 0.13], "time": 50.0},
            frame_motion=True,
        ),
        Case(
            "polynomial", "Sec. 6.1 polynomial path (Fig. 6.3)", "polynomial",
            offset_start("polynomial", 10.0, 10.0, 0.5 * math.pi), 60.0, 0.0, SEC61_NOISE,
            {"l_c": 10.0, "k1": 20.0, "k2": 10.0},
            seed_result={"y_e": [-1.3, 1.3], "theta_e": [-0.23, 0.23], "time": 60.0},
            frame_motion=True,
        ),
        Case(
            "sim1", "Sec. 6.3 sim 1: near the path (Fig. 6.8)", "general", "sim1", None, 0.2, SEC63_NOISE,
            {"V": SEC63_V},
            seed_result={"y_e": [-0.4, 0.5], "theta_e": [-0.035, 0.018], "recoveries": 0, "time": 75.0,
                         "v": 0.7},
        ),
        Case(
            "sim2", "Sec. 6.3 sim 2: near obstacles (Fig. 6.9)", "general", "sim2", None, 0.2,
            SEC63_NOISE, {"V": SEC63_V}, settle=35.0,
            seed_result={"y_e": [-2.0, 2.0], "theta_e": [-0.12, 0.12], "recoveries": 3, "time": 75.0,
                         "recovery_starts": [4.0, 25.0, 34.0]},
        ),
        Case(
            "sim3", "Sec. 6.3 sim 3: backward (Fig. 6.10)", "general", "sim3", None, 0.2, SEC63_NOISE,
            {"V": SEC63_V}, settle=87.0,
            seed_result={"y_e": [-1.0, 1.0], "theta_e": [-0.17, 0.17], "recoveries": 2, "time": 145.0,
                         "recovery_starts": [1.0, 65.0]},
        ),
        Case(
            "sim4", "Sec. 6.3 sim 4: sim 2 with CU_robot = 0.4 (Fig. 6.11)", "general", "sim2", None,
            0.4, SEC63_NOISE, {"cu_robot": 0.4, "V": SEC63_V}, settle=20.0,
            seed_result={"y_e": [-2.5, 2.5], "theta_e": [-0.26, 0.26], "recoveries": 3, "time": 165.0},
        ),
        Case(
            "sim5", "Sec. 6.3 sim 5: sim 2 with k2 = 7.5, k2_recov = 1.5 (Fig. 6.12)", "general",
            "sim2", None, 0.2, SEC63_NOISE, {"k2": 7.5, "k2_recov": 1.5, "V": SEC63_V}, settle=27.0,
            seed_result={"y_e": [-2.0, 2.0], "theta_e": [-0.12, 0.12], "recoveries": 1, "time": 70.0},
        ),
    ]  # fmt: skip
    return {c.name: c for c in cases}


# ---------------------------------------------------------------------- running
def make_env(case: Case, max_time: float | None):
    limit = case.time_limit
    if max_time is not None:
        limit = max_time if limit is None else min(limit, max_time)
    return gym.make(
        "cuf_gym/PathFollowing-v0",
        scenario=case.scenario,
        cu_robot=case.cu_robot,
        sensor_noise=case.sensor_noise,
        time_limit=limit,
    )


def reset_options(case: Case) -> dict[str, Any]:
    return {} if case.start is None else {"start": case.start}


#: The agents of every case, by table label: the verified follower, the seed's algorithm
#: alone (:class:`agents.SeedFollower`) and the conventional follower.
AGENTS = ("RobustFollower", "SeedFollower", "ConventionalFollower")


def run_follower(
    case: Case, seed: int, max_time: float | None, cls: type[RobustFollower] = RobustFollower
) -> tuple[Episode, RobustFollower]:
    """``cls`` (:class:`RobustFollower` or :class:`SeedFollower`) with the case's parameters."""
    env = make_env(case, max_time)
    agent = cls(env, **case.follower)
    return run_episode(env, agent, seed=seed, options=reset_options(case), record_state=RECORD), agent


def run_conventional(case: Case, robust: RobustFollower, seed: int, max_time: float | None) -> Episode:
    """Law (6.6) at the constant speed ``V`` with the robust follower's resolved gains."""
    p = robust.params
    env = make_env(case, max_time)
    agent = ConventionalFollower(env, k1=p.k1, k2=p.k2, l_c=p.l_c, V=p.V)
    return run_episode(env, agent, seed=seed, options=reset_options(case))


def path_errors(case: Case, poses: np.ndarray) -> np.ndarray:
    """``(s, y_e, theta_e, kappa_R)`` ``(K+1, 4)`` of the true poses, each projection
    hinted by the previous ``s`` (as the env does)."""
    path = scenarios.load(case.scenario).path
    out, hint = np.empty((len(poses), 4)), None
    for k, q in enumerate(poses):
        out[k] = path.errors(q, hint)
        hint = out[k, 0]
    return out


def recovering(ep: Episode) -> np.ndarray:
    """Per step: whether the follower was recovering (mode not ``following``)."""
    return np.array([st["mode"] is not Mode.FOLLOWING for st in ep.agent_state], dtype=bool)


def intervals(mask: np.ndarray, T: float) -> list[tuple[float, float]]:
    """Time intervals ``[k T, (k+1) T)`` merged over the runs of ``True`` in ``mask``."""
    spans, k = [], 0
    while k < len(mask):
        if mask[k]:
            j = k
            while j < len(mask) and mask[j]:
                j += 1
            spans.append((k * T, j * T))
            k = j
        else:
            k += 1
    return spans


def _rounded(values: Sequence[float] | None, digits: int = 3) -> list[float] | None:
    return None if values is None else [round(float(v), digits) for v in values]


def within_bounds_from(case: Case, t: np.ndarray, ye: np.ndarray, te: np.ndarray) -> float | None:
    """First time [s] from which ``y_e`` and ``theta_e`` stay inside the seed's reported
    steady-state bounds to the end of the run (``None`` if they end outside)."""
    lo_y, hi_y = case.seed_result["y_e"]
    lo_t, hi_t = case.seed_result["theta_e"]
    inside = (ye >= lo_y) & (ye <= hi_y) & (te >= lo_t) & (te <= hi_t)
    if not inside[-1]:
        return None
    outside = np.flatnonzero(~inside)
    return float(t[outside[-1] + 1]) if len(outside) else 0.0


def summarize(
    case: Case, ep: Episode, T: float, robust: RobustFollower | None, label: str | None = None
) -> dict[str, Any]:
    """The table's numbers of one episode (see the module docstring for steady state);
    ``label`` names the agent in the table (default its class)."""
    err = path_errors(case, ep.true_poses)
    t = T * np.arange(len(err))
    t_end = float(t[-1])
    t_ss = case.settle if case.settle is not None else (1.0 - STEADY_FRACTION) * t_end
    ss = t >= t_ss - 1e-9
    ye, te = err[ss, 1], err[ss, 2]
    v = np.array([info["command"][0] for info in ep.infos]) if ep.infos else np.zeros(0)
    out: dict[str, Any] = {
        "agent": label or (type(robust).__name__ if robust is not None else "ConventionalFollower"),
        "time": t_end,
        "reached": ep.reached,
        "collided": ep.collided,
        "truncated": ep.truncated,
        "steady_from": round(float(t_ss), 2),
        "y_e_range": _rounded([ye.min(), ye.max()]) if ss.any() else None,
        "theta_e_range": _rounded([te.min(), te.max()], 4) if ss.any() else None,
        "abs_y_e_max": round(float(np.abs(ye).max()), 3) if ss.any() else None,
        "within_seed_bounds_from": within_bounds_from(case, t, err[:, 1], err[:, 2]),
        "abs_theta_e_max": round(float(np.abs(te).max()), 4) if ss.any() else None,
        "mean_speed": round(float(np.abs(v).mean()), 3) if len(v) else None,
        "final_s": round(float(err[-1, 0]), 2),
        "act_ms_mean": round(1e3 * float(ep.act_seconds.mean()), 4) if ep.steps else None,
        "act_ms_max": round(1e3 * float(ep.act_seconds.max()), 4) if ep.steps else None,
    }
    if robust is not None:
        spans = intervals(recovering(ep), T)
        out.update(
            recoveries=int(ep.agent_state[-1]["recovery_count"]) if ep.agent_state else 0,
            recovery_spans=[[round(a, 2), round(b, 2)] for a, b in spans],
            recovery_time=round(sum(b - a for a, b in spans), 2),
            unverified_steps=int(robust.unverified_steps),
            params=asdict(robust.params),
        )
    return out


def k2_note(case: Case, robust: RobustFollower) -> str:
    p = robust.params
    if p.sensing is not None:
        dy, dth = p.sensing
        return (
            f"k2 = {p.k2:.4g} by (6.16) from (Dy, Dtheta) = ({dy:g}, {dth:g}), k1 = {p.k1:g}, l_c = {p.l_c:g}"
        )
    src = "given" if "k2" in case.follower else "Table 6.1 default"
    return f"k2 = {p.k2:g} ({src}), k1 = {p.k1:g}, l_c = {p.l_c:g}"


# ---------------------------------------------------------------------- figure
def _shade(ax, spans: list[tuple[float, float]]) -> None:
    for a, b in spans:
        ax.axvspan(a, b, color=RECOVERY_COLOR, alpha=0.18, lw=0, zorder=0)


def figure(case: Case, ep: Episode, robust: RobustFollower, summary: dict[str, Any], path_out: Path) -> Path:
    """Panels (a)-(d) of one case (see the module docstring)."""
    T, p = robust.T, robust.params
    sc = scenarios.load(case.scenario)
    err = path_errors(case, ep.true_poses)
    t = T * np.arange(len(err))
    tc = t[:-1]  # command k is issued at t_k from the pose k
    cmd = np.array([info["command"] for info in ep.infos]).reshape(-1, 2)
    v, w = cmd[:, 0], cmd[:, 1]
    _, ye_c, te_c, ka_c = err[:-1].T
    w_r = v * np.array([reference_curvature(*e) for e in zip(ka_c, ye_c, te_c, strict=True)])
    rec = recovering(ep)
    spans = intervals(rec, T)
    seed = case.seed_result

    fig, axes = plotting.new_figure(3, 2, figsize=(12.0, 11.0), height_ratios=[1.6, 1.0, 1.0])
    for ax in axes[0]:  # panel (a) spans the top row
        ax.remove()
    ax_a = fig.add_subplot(axes[1, 0].get_gridspec()[0, :])
    (ax_y, ax_t), (ax_c, ax_d) = axes[1], axes[2]
    ends = "reached the end" if ep.reached else ("COLLIDED" if ep.collided else "time limit")
    rec_txt = f", {summary['recoveries']} recoveries" if "recoveries" in summary else ""
    fig.suptitle(f"{case.title}: RobustFollower, {t[-1]:.1f} s, {ends}{rec_txt} (seed {ep.seed})")

    # (a) workspace, path, trajectory, outlines
    plotting.draw_workspace(ax_a, sc.workspace)
    plotting.draw_path(ax_a, sc.path)
    xy = ep.true_poses[:, :2]
    ax_a.plot(xy[:, 0], xy[:, 1], "-", color="tab:blue", lw=1.4, label="trajectory (axle centre)", zorder=6)
    if rec.any():
        seg = np.append(rec, False) | np.insert(rec, 0, False)  # both ends of a recovering step
        rec_xy = np.where(seg[:, None], xy, np.nan)
        ax_a.plot(rec_xy[:, 0], rec_xy[:, 1], "-", color=RECOVERY_COLOR, lw=2.6, label="recovering", zorder=6)
        targets = np.array([st["target"] for st in ep.agent_state if st["target"] is not None])
        if len(targets):
            ax_a.plot(targets[:, 0], targets[:, 1], "x", color="tab:purple", ms=6, label="R_temp", zorder=8)
    every = max(1, round(OUTLINE_EVERY / T))
    plotting.draw_robot(ax_a, sc.robot, ep.true_poses[:-1:every], color="tab:red", linewidths=0.9,
                        label=f"robot every {OUTLINE_EVERY:g} s")  # fmt: skip
    plotting.draw_robot(ax_a, sc.robot, ep.true_poses[0], color="tab:gray", linewidths=1.6, label="initial")
    plotting.draw_robot(ax_a, sc.robot, ep.true_poses[-1], color="black", linewidths=1.6, label="final")
    if not case.frame_motion:
        x0, y0, x1, y1 = sc.workspace.bounds
        pad = 2.0
    else:  # walls far away: frame the motion
        foot = sc.robot.footprint(ep.true_poses[::every]).reshape(-1, 2)
        pts = np.vstack([foot, xy, np.column_stack([sc.path.x, sc.path.y])])
        (x0, y0), (x1, y1) = pts.min(0), pts.max(0)
        pad = 3.0
    ax_a.set_xlim(x0 - pad, x1 + pad)
    ax_a.set_ylim(y0 - pad, y1 + pad)
    ax_a.set_xlabel("x [unit]")
    ax_a.set_ylabel("y [unit]")
    ax_a.set_title("(a) robot motion")
    ax_a.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize="small")

    # (b) errors
    t_ss = summary["steady_from"]
    for ax, col, key, label, unit in (
        (ax_y, 1, "y_e", "y_e", "unit"),
        (ax_t, 2, "theta_e", "theta_e", "rad"),
    ):
        _shade(ax, spans)
        ax.plot(t, err[:, col], "-", color="tab:blue", lw=1.3)
        ax.axhline(0.0, color="0.5", lw=0.7)
        if key in seed and t_ss < t[-1]:
            lo, hi = seed[key]
            ax.hlines([lo, hi], t_ss, t[-1], colors="tab:green", linestyles=":", lw=1.5,
                      label=f"seed's steady-state bounds [{lo:g}, {hi:g}]")  # fmt: skip
        ax.axvline(t_ss, color="tab:green", lw=0.8, ls="--", label=f"steady state from {t_ss:g} s")
        rng = summary[f"{key}_range"]
        got = f"ours [{rng[0]:.3g}, {rng[1]:.3g}]" if rng else "ours n/a"
        ax.set_title(f"(b) {label} [{unit}]: {got}")
        ax.set_xlabel("time t [s]")
        ax.set_ylabel(f"{label} [{unit}]")
        ax.grid(True, alpha=0.3)
        ax.legend(loc="best", fontsize="small")
        if key == "theta_e":  # the initial pi/2 of Sec. 6.1 would hide the steady state: zoom
            late = err[t >= t_ss - 1e-9, 2]
            if case.frame_motion and len(late):
                bound = max(float(np.abs(late).max()), seed.get("theta_e", [0, 0])[1]) * 3.0
                ax.set_ylim(-bound, bound)
                ax.set_title(ax.get_title() + " (zoomed)")

    # (c) controls
    _shade(ax_c, spans)
    ax_c.step(tc, v, where="post", color="tab:blue", lw=1.3, label="v [unit/s]")
    ax_c.step(tc, w - w_r, where="post", color="tab:red", lw=1.1, label="w_e = w - w_R [rad/s]")
    ax_c.axhline(0.0, color="0.5", lw=0.7)
    ax_c.set_title(f"(c) commands (mean |v| = {summary['mean_speed']})")
    ax_c.set_xlabel("time t [s]")
    ax_c.set_ylabel("v, w_e")
    ax_c.grid(True, alpha=0.3)
    ax_c.legend(loc="best", fontsize="small")

    # (d) estimated LCU
    _shade(ax_d, spans)
    lcu = np.array([st["lcu"] for st in ep.agent_state])
    lcu_true = ep.series("lcu_true")
    ax_d.plot(tc, lcu, "-", color="tab:blue", lw=1.3, alpha=0.8, label="estimated LCU (sensed pose)")
    ax_d.plot(t[1:], lcu_true, "-", color="black", lw=0.9, label="estimated LCU (true pose)")
    ax_d.axhline(p.lcu_min, color="tab:red", ls="--", lw=1.0, label=f"LCU_min = {p.lcu_min:g}")
    ax_d.axhline(p.lcu_max, color="tab:green", ls="--", lw=1.0, label=f"LCU_max = {p.lcu_max:g}")
    if spans:
        ax_d.fill([], [], color=RECOVERY_COLOR, alpha=0.3, label="recovering")
    top = float(np.nanmax(np.concatenate([lcu, lcu_true, [p.lcu_max]])))
    ax_d.set_ylim(0.0, 1.08 * top)
    ax_d.set_title("(d) estimated LCU")
    ax_d.set_xlabel("time t [s]")
    ax_d.set_ylabel("LCU")
    ax_d.grid(True, alpha=0.3)
    ax_d.legend(loc="best", fontsize="small")
    return plotting.save_figure(fig, path_out)


# ---------------------------------------------------------------------- table
def _fmt_range(r: list[float] | None) -> str:
    return "n/a" if r is None else f"[{r[0]:.3g}, {r[1]:.3g}]"


def _end(s: dict[str, Any]) -> str:
    return "collision" if s["collided"] else ("reached" if s["reached"] else "time limit")


def seed_text(case: Case) -> str:
    r = case.seed_result
    parts = [f"y_e {_fmt_range(r.get('y_e'))}", f"theta_e {_fmt_range(r.get('theta_e'))}"]
    if case.settle is not None:
        parts[-1] += f" after {case.settle:g} s"
    if "recoveries" in r:
        starts = r.get("recovery_starts")
        parts.append(
            f"{r['recoveries']} rec." + (f" (t ~ {', '.join(f'{s:g}' for s in starts)})" if starts else "")
        )
    parts.append(f"{r['time']:g} s")
    if "v" in r:
        parts.append(f"v ~ {r['v']:g}")
    return "; ".join(parts)


HEADER = (
    "case", "agent", "end (of n seeds)", "time [s]", "recoveries", "first recovery [s]", "y_e range",
    "theta_e range", "in seed's bounds from [s]", "mean speed", "seed reported", "target",
)  # fmt: skip


def _spread(values: list[float]) -> str:
    """``median [min, max]`` of ``values`` ("-" when empty)."""
    if not values:
        return "-"
    if len(values) == 1:
        return f"{values[0]:g}"
    return f"{float(np.median(values)):g} [{min(values):g}, {max(values):g}]"


def _union(ranges: list[list[float] | None]) -> list[float] | None:
    got = [r for r in ranges if r is not None]
    return [min(r[0] for r in got), max(r[1] for r in got)] if got else None


def aggregate(case: Case, runs: list[dict[str, Any]]) -> dict[str, Any]:
    """Counts and spreads of one agent's episodes of a case (one per noise seed), and for
    the verified follower whether the target holds: every seed reaches the end, no
    collision, at most 1.5 times the seed's time, recoveries within 2 of the seed's."""
    out: dict[str, Any] = {
        "n": len(runs),
        "reached": sum(r["reached"] for r in runs),
        "collided": sum(r["collided"] for r in runs),
        "time": [r["time"] for r in runs],
        "y_e_range": _union([r["y_e_range"] for r in runs]),
        "theta_e_range": _union([r["theta_e_range"] for r in runs]),
        "within_seed_bounds_from": [r["within_seed_bounds_from"] for r in runs],
        "mean_speed": [r["mean_speed"] for r in runs if r["mean_speed"] is not None],
    }
    if runs and "recoveries" in runs[0]:
        out["recoveries"] = [r["recoveries"] for r in runs]
        out["first_recovery"] = [r["recovery_spans"][0][0] for r in runs if r["recovery_spans"]]
    seed = case.seed_result
    if "recoveries" in out and "recoveries" in seed:
        out["target"] = bool(
            out["reached"] == len(runs)
            and out["collided"] == 0
            and max(out["time"]) <= 1.5 * seed["time"]
            and all(abs(k - seed["recoveries"]) <= 2 for k in out["recoveries"])
        )
    return out


def _ends(a: dict[str, Any]) -> str:
    timeouts = a["n"] - a["reached"] - a["collided"]
    parts = [f"{a['reached']} reached"]
    parts += [f"{a['collided']} collided"] if a["collided"] else []
    parts += [f"{timeouts} time limit"] if timeouts else []
    return ", ".join(parts) + f" (n = {a['n']})"


def table_rows(results: dict[str, dict[str, Any]], cases: dict[str, Case]) -> list[list[str]]:
    rows = []
    for name, res in results.items():
        for agent in AGENTS:
            a = res["aggregate"][agent]
            bounds_from = [b for b in a["within_seed_bounds_from"] if b is not None]
            target = a.get("target")
            rows.append([
                name, agent, _ends(a), _spread(a["time"]), _spread(a.get("recoveries", [])),
                _spread(a.get("first_recovery", [])), _fmt_range(a["y_e_range"]),
                _fmt_range(a["theta_e_range"]),
                f"{_spread(bounds_from)} ({len(bounds_from)} of {a['n']})" if bounds_from else "-",
                _spread(a["mean_speed"]), seed_text(cases[name]) if agent == AGENTS[0] else "",
                "" if agent != AGENTS[0] or target is None else ("met" if target else "missed"),
            ])  # fmt: skip
    return rows


def markdown_table(rows: list[list[str]]) -> str:
    lines = ["| " + " | ".join(HEADER) + " |", "|" + "---|" * len(HEADER)]
    lines += ["| " + " | ".join(r) + " |" for r in rows]
    return "\n".join(lines) + "\n"


def text_table(rows: list[list[str]]) -> str:
    widths = [max(len(h), *(len(r[i]) for r in rows)) for i, h in enumerate(HEADER)]
    fmt = "  ".join(f"{{:<{w}}}" for w in widths)
    return "\n".join(
        [fmt.format(*HEADER), fmt.format(*("-" * w for w in widths))] + [fmt.format(*r) for r in rows]
    )


def write_json(results: dict[str, Any], json_path: Path | None) -> Path:
    if json_path is None:
        return save_results(RESULTS_NAME, results)
    json_path.parent.mkdir(parents=True, exist_ok=True)
    payload = {"benchmark": RESULTS_NAME, **results, "environment": environment()}
    json_path.write_text(json.dumps(payload, indent=2, default=str))
    return json_path


# ---------------------------------------------------------------------- main
def main(argv: Sequence[str] | None = None) -> dict[str, Any]:
    all_cases = build_cases()
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--cases", nargs="+", choices=list(all_cases), default=list(all_cases))
    parser.add_argument("--seed", type=int, default=0, help="first episode seed (env noise)")
    parser.add_argument("--seeds", type=int, default=5, help="noise seeds per case and agent (default 5)")
    parser.add_argument("--out", type=Path, default=FIG_DIR, help="folder of the figures and the table")
    parser.add_argument("--json", type=Path, default=None,
                        help=f"JSON path (default benchmarks/results/{RESULTS_NAME}.json)")  # fmt: skip
    parser.add_argument("--max-time", type=float, default=None,
                        help="cap every episode at this many seconds (smoke tests)")  # fmt: skip
    args = parser.parse_args(argv)

    t_start = time.perf_counter()
    seeds = list(range(args.seed, args.seed + args.seeds))
    results: dict[str, dict[str, Any]] = {}
    figures = []
    for name in args.cases:
        case = all_cases[name]
        t0 = time.perf_counter()
        runs: dict[str, list[dict[str, Any]]] = {agent: [] for agent in AGENTS}
        first: tuple[Episode, RobustFollower, dict[str, Any]] | None = None
        for seed in seeds:
            ep, agent = run_follower(case, seed, args.max_time)
            summary = summarize(case, ep, agent.T, agent)
            runs["RobustFollower"].append(summary)
            first = first or (ep, agent, summary)
            seed_ep, seed_agent = run_follower(case, seed, args.max_time, SeedFollower)
            runs["SeedFollower"].append(summarize(case, seed_ep, agent.T, seed_agent))
            conv = run_conventional(case, agent, seed, args.max_time)
            runs["ConventionalFollower"].append(summarize(case, conv, agent.T, None))
        assert first is not None
        ep, agent, summary = first
        res = {
            **runs,
            "seeds": seeds,
            "aggregate": {k: aggregate(case, v) for k, v in runs.items()},
            "gains": k2_note(case, agent),
            "setup": {
                "scenario": case.scenario,
                "start": case.start,
                "start_pose": ep.true_poses[0].round(4).tolist(),
                "time_limit": case.time_limit,
                "cu_robot": case.cu_robot,
                "sensor_noise": case.sensor_noise,
                "follower_overrides": case.follower,
            },
            "seed_reported": case.seed_result | ({"settle": case.settle} if case.settle is not None else {}),
        }
        fig_path = figure(case, ep, agent, summary, args.out / f"follower_{name}.png")
        res["figure"] = str(fig_path)
        res["seconds"] = round(time.perf_counter() - t0, 2)
        results[name] = res
        figures.append(fig_path)
        print(f"{name}: {res['gains']}; {len(seeds)} seeds, {res['seconds']} s", flush=True)

    rows = table_rows(results, all_cases)
    print()
    print(text_table(rows))
    md = args.out / "follower_table.md"
    md.parent.mkdir(parents=True, exist_ok=True)
    defs = (
        f"Noise seeds {seeds[0]}-{seeds[-1]} (figures: seed {seeds[0]}). Spreads are median [min, max] "
        f"over the seeds. Steady state: t >= t_ss, the seed's settling time where it states one, "
        f"else the last {STEADY_FRACTION:.0%} of the run. Errors of the true pose. "
        "RobustFollower: the verified follower (the seed's Algorithm 6.2 and the project's additions, "
        "docs/following.md). SeedFollower: the seed's Algorithm 6.2 alone (speed by the safety factor, "
        "no command check, no escape, no turn-rate limit). ConventionalFollower: law (6.6) at constant "
        "speed V, same gains. Target (verified follower): every seed reaches the end, no "
        "collision, at most 1.5 x the seed's time, recoveries within +-2 of the seed's.\n\n"
    )
    md.write_text(f"# Robust path following vs the seed (`benchmarks/paper/follower.py`)\n\n{defs}"
                  + markdown_table(rows))  # fmt: skip
    payload = {
        "seeds": seeds,
        "steady_state": f"t >= seed's settling time, else t >= {1 - STEADY_FRACTION:g} t_end",
        "cases": results,
        "seconds": round(time.perf_counter() - t_start, 2),
    }
    json_path = write_json(payload, args.json)
    print()
    for p in [*figures, md, json_path]:
        print(p)
    return payload


if __name__ == "__main__":
    main()
