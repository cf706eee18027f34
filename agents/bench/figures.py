"""The benchmark's figures, small multiples by agent family (:func:`families`).

- :func:`outcomes_figure` (``success_vs_time.png``): one panel per family, each agent a
  point at its mean time to the goal [s] (successful episodes) and its success rate with
  the Wilson 95 % interval; an agent that ever collided is drawn red and labelled with
  its collision rate, an arrow runs from a policy to its shielded copy.
- :func:`trajectory_figure` (``trajectories_<scenario>.png``): one panel per family on
  the map, the true trajectories [unit] of its agents, the robot's footprint at every
  start (grey) and at the end of every failed episode (the agent's colour), the end of
  every episode marked (o reached, x collision, square timeout).

Matplotlib through :mod:`cuf_gym.plotting` (headless, imported when a figure is drawn).
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np

from cuf_gym import plotting

from .episode import load_scenario
from .registry import NAVIGATION, SHIELD_SUFFIX

__all__ = ["CLASSICAL", "PLANNERS", "families", "outcomes_figure", "trajectory_figure"]

Record = dict[str, Any]

#: Family of the path followers that are not learned policies (shielded or not).
CLASSICAL = "classical followers"
#: Family of the agents that plan on ``Navigation-v1``.
PLANNERS = "planners (Navigation-v1)"
#: The agents' colours within a panel (no red: red marks collisions).
_COLORS = ("tab:blue", "tab:orange", "tab:green", "tab:purple", "tab:brown", "tab:cyan", "tab:olive")
#: Edge colour of the marker of an agent that collided (outcomes figure).
_COLLIDED_COLOR = "tab:red"


def families(records: list[Record], policies: frozenset[str] | None = None) -> dict[str, list[str]]:
    """The agents of ``records`` by family, in order of first appearance: the classical
    followers, the planners (agents run on ``Navigation-v1``), then one family per policy
    of ``policies`` holding it and its shielded copy (``P+shield``). Default
    ``policies``: the shipped ones (:func:`agents.rl.shipped_policy_names`). Families
    without agents are left out."""
    if policies is None:
        from agents.rl import shipped_policy_names

        policies = frozenset(shipped_policy_names())
    out: dict[str, list[str]] = {CLASSICAL: [], PLANNERS: []}
    for r in records:
        agent, base = r["agent"], r["agent"].removesuffix(SHIELD_SUFFIX)
        family = base if base in policies else PLANNERS if r["env_id"] == NAVIGATION else CLASSICAL
        members = out.setdefault(family, [])
        if agent not in members:
            members.append(agent)
    return {name: agents for name, agents in out.items() if agents}


def _grid(n: int) -> tuple[int, int]:
    """Rows and columns of ``n`` panels: at most three columns."""
    cols = min(n, 3)
    return math.ceil(n / cols), cols


def _panels(n: int, panel: tuple[float, float], **kw: Any) -> tuple[Any, list[Any]]:
    """A figure of ``n`` panels of ``panel`` inches (width, height), the unused ones of the
    last row hidden; returns the figure and the ``n`` used axes."""
    rows, cols = _grid(n)
    size = (panel[0] * cols, panel[1] * rows)
    fig, axes = plotting.new_figure(rows, cols, figsize=size, squeeze=False, **kw)
    flat = list(axes.ravel())
    for ax in flat[n:]:
        ax.set_visible(False)
    return fig, flat[:n]


def outcomes_figure(records: list[Record], path: Path, policies: frozenset[str] | None = None) -> Path:
    """Success rate against mean time to the goal per agent, one panel per family (see the
    module docstring), all episodes of ``records`` pooled; written to ``path``."""
    from .report import wilson_ci  # here: the report module imports this one

    groups = families(records, policies)
    fig, axes = _panels(len(groups), (4.6, 3.4), sharex=True, sharey=True)
    for ax, (family, members) in zip(axes, groups.items(), strict=True):
        points: dict[str, tuple[float, float]] = {}
        for i, agent in enumerate(members):
            rows = [r for r in records if r["agent"] == agent]
            n = len(rows)
            k = sum(bool(r["success"]) for r in rows)
            collided = sum(bool(r["collision"]) for r in rows) / n
            times = [float(r["time_s"]) for r in rows if r["success"]]
            label = f"{agent}: {k / n:.0%}, collision {collided:.0%}"
            if not times:
                ax.plot([], [], " ", label=label + ", no success")
                continue
            t, p = float(np.mean(times)), k / n
            lo, hi = wilson_ci(k, n)
            shielded = agent.endswith(SHIELD_SUFFIX)
            ax.errorbar(
                [t],
                [p],
                yerr=[[p - lo], [hi - p]],
                fmt="s" if shielded else "o",
                ms=(9 if shielded else 6) + (2 if collided else 0),
                mfc="none" if shielded else _COLORS[i % len(_COLORS)],
                color=_COLORS[i % len(_COLORS)],
                mec=_COLLIDED_COLOR if collided else _COLORS[i % len(_COLORS)],
                mew=2.5 if collided else 1.2,
                capsize=3,
                label=label + f", {t:.0f} s",
            )
            points[agent] = (t, p)
        for agent, start in points.items():
            end = points.get(agent + SHIELD_SUFFIX)
            if end is not None:
                arrow = {"arrowstyle": "->", "color": "0.5", "lw": 0.8, "shrinkA": 6, "shrinkB": 6}
                ax.annotate("", end, start, arrowprops=arrow)
        ax.set_title(family, fontsize="medium")
        ax.set_ylim(-0.02, 1.05)
        ax.yaxis.set_major_formatter("{x:.0%}")
        ax.set_xlabel("mean time to goal [s] (successes)")
        ax.set_ylabel("success (95 % interval)")
        ax.grid(alpha=0.3)
        ax.legend(fontsize="x-small", loc="lower left")
        ax.label_outer()
    fig.suptitle(
        f"{len(records)} episodes pooled. Legend: success, collision, mean time. Red edge: collided; "
        "square: behind the shield (arrow: from the policy to it)",
        fontsize="small",
    )
    return plotting.save_figure(fig, path)


def trajectory_figure(
    records: list[Record], scenario: str, path: Path, policies: frozenset[str] | None = None
) -> Path:
    """The true trajectories of ``records`` (all of one scenario) on its map, one panel per
    family (see the module docstring); written to ``path``."""
    sc = load_scenario(scenario)
    x0, y0, x1, y1 = sc.workspace.bounds
    aspect = min(max((y1 - y0) / (x1 - x0), 0.35), 1.2)
    groups = families(records, policies)
    fig, axes = _panels(len(groups), (5.2, 5.2 * aspect + 1.2))
    starts = np.unique(np.array([r["start"] for r in records], dtype=np.float64), axis=0)
    for ax, (family, members) in zip(axes, groups.items(), strict=True):
        plotting.draw_workspace(ax, sc.workspace)
        plotting.draw_path(ax, sc.path, color="0.6", label=None, lw=1.0)
        plotting.draw_robot(ax, sc.robot, starts, heading=False, color="0.45", linewidths=0.7)
        for i, agent in enumerate(members):
            color = _COLORS[i % len(_COLORS)]
            style = "--" if agent.endswith(SHIELD_SUFFIX) else "-"
            for j, r in enumerate(r for r in records if r["agent"] == agent):
                poses = np.asarray(r["trajectory"], dtype=np.float64)
                label = None if j else agent
                ax.plot(poses[:, 0], poses[:, 1], style, color=color, lw=0.9, alpha=0.8, label=label)
                end = "x" if r["collision"] else ("o" if r["success"] else "s")
                ax.plot(*poses[-1, :2], end, color=color, ms=6, mfc="none", zorder=8)
                if not r["success"]:
                    plotting.draw_robot(ax, sc.robot, poses[-1], heading=False, color=color, linewidths=1.0)
        ax.set_title(family, fontsize="medium")
        ax.set_xlabel("x [unit]")
        ax.set_ylabel("y [unit]")
        ax.legend(fontsize="x-small", loc="upper center", bbox_to_anchor=(0.5, -0.2), ncols=2, frameon=False)
    fig.suptitle(
        f"{scenario}: true trajectories; grey footprints: starts, coloured: where an episode failed "
        "(end: o reached, x collision, square timeout)",
        fontsize="small",
    )
    return plotting.save_figure(fig, path)
