"""Figures of the estimated LCU field (seed Fig. 5.3, 5.4, 5.9 and 6.7).

Run::

    python -m benchmarks.paper.field_figures [--only fig5_3 fig5_9 ...] [--step 0.5] [--quiver-step 2]

Writes PNGs to ``benchmarks/paper/figures/`` and a ``field_figures.json`` with the numbers
quoted in the titles, diagnostics, the run times, versions and platform (``--only``
updates just those entries); prints the paths. Everything
is deterministic (no random draws), for ``Robot.default()``, ``V = 1`` unit/s,
``T = 0.5`` s, forward motion:

* ``fig5_3_line_template.png``: maximum over heading of the LCUF of ONE segment of length
  20 along the x axis (``-10 <= x <= 10``, free side ``y > 0``), (a) the seed's window
  ``x in [-30, 30]``, ``y in [0, 12]``; (b) both sides of the line, ``|y| <= 20``.
* ``fig5_4_general_path.png``: (a) the ``general`` workspace, its reference path and the
  robot every 10 s; (b) exact vs estimated LCU along the path every period
  (``ds = V T = 0.5`` unit), with the mean and 95th-percentile relative error.
* ``fig5_9_general_max_field.png``: maximum estimated LCUF over heading on a grid of
  ``--step`` unit over ``general`` (blank outside the free space, grey where no heading
  is collision-free, red dots where the estimate is positive but the robot at
  ``theta_m`` collides), walls on top.
* ``fig6_7_general_gradient.png``: unit gradient of that maximum on a ``--quiver-step``
  grid, by central differences of ``LCUField.max_over_theta`` (the fixed-heading
  ``LCUField.gradient`` at ``(x, y, theta_m)`` is compared in the JSON: on a corridor's
  plateau the best heading balances two walls and that gradient is one wall's slope); the
  JSON also records the share of arrows pointing toward the reference path (a positive
  component toward the position's orthogonal projection on it; the seed: every arrow
  points toward the optimal path).

The JSON of Fig. 5.4 also records the range of the exact and estimated LCU along the path
(the seed's Fig. 5.4(b) stays in 0.3-1.0), the path length and the duration at ``V``.

Runtime: about 10 s on 2 cores once the templates are cached.
"""

from __future__ import annotations

import argparse
import json
import time
from functools import lru_cache
from pathlib import Path

import numpy as np

from benchmarks._common import environment
from cuf_gym import Robot, Workspace, plotting, scenarios
from cuf_gym.geometry import collides
from cuf_gym.lcu import LCUField

FIG_DIR = Path(__file__).resolve().parent / "figures"
V = 1.0  # [unit/s]
T = 0.5  # [s]
FIGURES = ("fig5_3", "fig5_4", "fig5_9", "fig6_7")


def _lcu_levels(top: float, power: float = 2.0) -> dict:
    """Contour levels ``top * k^power`` (dense at small LCU, where the robot is at risk),
    their norm and colorbar ticks, as keyword arguments of ``draw_field_map``."""
    from matplotlib.colors import BoundaryNorm

    levels = top * np.linspace(0.0, 1.0, 21) ** power
    return {"levels": levels, "norm": BoundaryNorm(levels, 256), "ticks": levels[::2].round(3)}


def _map_top(values: np.ndarray) -> float:
    """Top of the colour scale of a map: its maximum rounded up to 0.5."""
    return float(np.ceil(np.nanmax(values) * 2.0 + 1e-9) / 2.0)


def fig5_3(out_dir: Path) -> tuple[Path, dict]:
    """Max over heading of the template of one segment ``(-10, 0) -> (10, 0)``."""
    robot = Robot.default()
    ws = Workspace([[[-10.0, 0.0], [10.0, 0.0]]])
    field = LCUField(robot, ws, V, T)
    scale = _lcu_levels(field.u_max)
    xs = np.arange(-30.0, 30.0 + 1e-9, 0.25)
    windows = {
        "(a) free side, y in [0, 12] (seed window)": np.arange(0.0, 12.0 + 1e-9, 0.1),
        "(b) both sides of the segment, |y| <= 20": np.arange(-20.0, 20.0 + 1e-9, 0.25),
    }
    fig, axes = plotting.new_figure(2, 1, figsize=(10.0, 9.5), height_ratios=[1.0, 2.2])
    stats = {}
    for ax, (title, ys) in zip(axes, windows.items(), strict=True):
        values, _ = plotting.max_field_on_grid(field, xs, ys)
        plotting.draw_field_map(
            ax,
            xs,
            ys,
            values,
            **scale,
            blocked=values <= 0,
            label="max over heading of LCU",
        )
        plotting.draw_workspace(ax, ws, free_side=True, color="red", linewidths=3)
        ax.set_xlim(xs[0], xs[-1])
        ax.set_ylim(ys[0], ys[-1])
        ax.set_title(title, fontsize="medium")
        stats[title] = {"min": float(values.min()), "max": float(values.max())}
    fig.suptitle(
        "Fig. 5.3: LCUF template of one segment (length 20, red; ticks: free side), "
        f"default robot, forward, V = {V} unit/s, T = {T} s"
    )
    return plotting.save_figure(fig, out_dir / "fig5_3_line_template.png"), stats


def fig5_4(out_dir: Path) -> tuple[Path, dict]:
    """Exact vs estimated LCU along ``general``'s reference path, every period."""
    sc = scenarios.load("general")
    field = LCUField(sc.robot, sc.workspace, V, T)
    res = plotting.lcu_along_path(sc.robot, sc.workspace, sc.path, V * T, field=field, V=V, T=T)
    t = res.s / V
    err = plotting.relative_error(res.exact, res.estimated)
    mean, p95 = float(np.nanmean(err)), float(np.nanpercentile(err, 95))

    fig, (ax_map, ax_lcu) = plotting.new_figure(1, 2, figsize=(14.0, 5.0), width_ratios=[1.2, 1.0])
    plotting.draw_workspace(ax_map, sc.workspace)
    plotting.draw_path(ax_map, sc.path)
    t_marks = np.arange(0.0, t[-1] + 1e-9, 10.0)
    plotting.draw_robot(ax_map, sc.robot, sc.path.pose(t_marks * V), label="robot every 10 s")
    for tm, (x, y, _) in zip(t_marks, sc.path.pose(t_marks * V), strict=True):
        ax_map.annotate(f"{tm:.0f} s", (x, y), textcoords="offset points", xytext=(3, 6), fontsize=8)
    ax_map.set_xlabel("x [unit]")
    ax_map.set_ylabel("y [unit]")
    ax_map.legend(loc="upper left", fontsize="small")
    ax_map.set_title("(a) workspace 'general', reference path, robot every 10 s", fontsize="medium")
    plotting.plot_lcu_along_path(ax_lcu, t, res.exact, res.estimated)
    ax_lcu.set_title(
        f"(b) LCU along the path every {V * T} unit; relative error: mean {mean:.1%}, p95 {p95:.1%}",
        fontsize="medium",
    )
    fig.suptitle(f"Fig. 5.4: exact vs estimated LCU, V = {V} unit/s, T = {T} s")
    i = int(np.nanargmax(err))
    estimated = np.full(len(t), np.nan) if res.estimated is None else res.estimated
    stats = {
        "n_poses": len(t),
        "rel_error_mean": mean,
        "rel_error_p95": p95,
        "rel_error_max": float(err[i]),
        "rel_error_max_at": {
            "t": float(t[i]),
            "pose": res.poses[i].tolist(),
            "exact": float(res.exact[i]),
            "estimated": float(res.estimated[i]),
        },
        "exact_min": float(res.exact.min()),
        "exact_min_t": float(t[int(np.argmin(res.exact))]),
        "exact_max": float(res.exact.max()),
        "exact_max_t": float(t[int(np.argmax(res.exact))]),
        "estimated_min": float(np.nanmin(estimated)),
        "estimated_max": float(np.nanmax(estimated)),
        "duration_s": float(t[-1]),
        "path_length": float(sc.path.length),
    }
    return plotting.save_figure(fig, out_dir / "fig5_4_general_path.png"), stats


@lru_cache(maxsize=2)
def general_max_map(step: float):
    """``(scenario, field, xs, ys, values, theta_m, free, hit)`` of the max map over
    ``general``: ``values`` NaN outside the free space, ``hit`` where the estimate is
    positive but the robot at ``theta_m`` collides (an over-estimate)."""
    sc = scenarios.load("general")
    field = LCUField(sc.robot, sc.workspace, V, T)
    xs, ys = plotting.grid_axes(sc.workspace.bounds, step)
    values, theta_m = plotting.max_field_on_grid(field, xs, ys)
    X, Y = np.meshgrid(xs, ys)
    free = plotting.free_mask(sc.workspace, np.stack([X, Y], -1))
    hit = (
        (values > 0)
        & free
        & collides(sc.robot, sc.workspace, np.stack([X, Y, theta_m], -1).reshape(-1, 3)).reshape(X.shape)
    )
    return sc, field, xs, ys, np.where(free, values, np.nan), theta_m, free, hit


def fig5_9(out_dir: Path, step: float) -> tuple[Path, dict]:
    """Maximum estimated LCUF over heading on ``general``."""
    sc, field, xs, ys, values, _, free, hit = general_max_map(step)
    fig, ax = plotting.new_figure(figsize=(12.0, 6.5))
    plotting.draw_field_map(
        ax,
        xs,
        ys,
        values,
        **_lcu_levels(_map_top(values)),
        blocked=free & (values <= 0),
        clip=sc.workspace,
        label="max over heading of estimated LCU",
    )
    X, Y = np.meshgrid(xs, ys)
    ax.plot(X[hit], Y[hit], "r.", ms=2.5, zorder=3, label="estimate > 0 but robot at theta_m collides")
    ax.legend(loc="lower left", fontsize="small")
    plotting.draw_workspace(ax, sc.workspace, linewidths=2.0)
    ax.set_title(
        f"Fig. 5.9: maximum estimated LCUF over heading, 'general', grid {step} unit, "
        f"forward, V = {V} unit/s, T = {T} s",
        fontsize="medium",
    )
    inside = values[free]
    stats = {
        "grid_step": step,
        "n_free": int(free.sum()),
        "blocked_fraction": float(np.mean(inside <= 0)),
        "at_cap_fraction": float(np.mean(inside >= field.u_max - 1e-6)),
        "max": float(np.max(inside)),
        "median_where_positive": float(np.median(inside[inside > 0])),
        "n_positive": int(np.sum(inside > 0)),
        "n_positive_but_colliding_at_theta_m": int(hit.sum()),
        "max_estimate_where_colliding": float(values[hit].max()) if hit.any() else 0.0,
    }
    return plotting.save_figure(fig, out_dir / "fig5_9_general_max_field.png"), stats


def fig6_7(out_dir: Path, step: float, quiver_step: float) -> tuple[Path, dict]:
    """Unit gradient of the max-over-heading field on a coarse grid over ``general``."""
    sc, field, xs, ys, values, *_ = general_max_map(step)
    cx, cy = plotting.grid_axes(sc.workspace.bounds, quiver_step)
    cvalues, ctheta = plotting.max_field_on_grid(field, cx, cy)
    X, Y = np.meshgrid(cx, cy)
    cfree = plotting.free_mask(sc.workspace, np.stack([X, Y], -1))
    active = cfree & (cvalues > 0) & (cvalues < field.u_max - 1e-6)
    gx, gy = plotting.max_field_gradient(field, cx, cy, h=0.25)
    gx, gy = np.where(active, gx, np.nan), np.where(active, gy, np.nan)
    norm = np.hypot(gx, gy)
    # The fixed-heading gradient at theta_m, for the record (see max_field_gradient).
    env = field.gradient(np.stack([X.ravel(), Y.ravel(), ctheta.ravel()], 1)).reshape(*X.shape, 2)
    cos = (gx * env[..., 0] + gy * env[..., 1]) / (norm * np.hypot(env[..., 0], env[..., 1]))
    ok = np.isfinite(cos)
    # The seed: "every gradient vector ... points toward the location of an optimal path".
    # Here: the arrow has a positive component toward the position's orthogonal projection
    # on the reference path (which is not necessarily the field's ridge).
    arrow = np.isfinite(gx) & (norm > 0)
    toward = []
    for i, j in zip(*np.nonzero(arrow), strict=True):
        to_path = sc.path.project((X[i, j], Y[i, j])).point - (X[i, j], Y[i, j])
        toward.append(bool(gx[i, j] * to_path[0] + gy[i, j] * to_path[1] > 0.0))

    fig, ax = plotting.new_figure(figsize=(12.5, 6.5))
    plotting.draw_field_map(
        ax,
        xs,
        ys,
        values,
        **_lcu_levels(_map_top(values)),
        cmap="Greys_r",
        clip=sc.workspace,
        label="max over heading of estimated LCU",
    )
    arrows = plotting.draw_gradient(
        ax, cx, cy, gx, gy, values=norm, cmap="plasma", clim=(0.0, 1.0), scale=45, width=0.0025
    )
    fig.colorbar(arrows, ax=ax, label="|gradient| [1/unit]", shrink=0.5, extend="max", location="bottom")
    plotting.draw_workspace(ax, sc.workspace, color="tab:red", linewidths=2.0)
    ax.set_title(
        "Fig. 6.7: unit gradient of the maximum estimated LCUF over heading (central differences, "
        f"h = 0.25 unit), 'general',\narrows every {quiver_step} unit where the field is positive and "
        "below the cap; background: the maximum (black = no collision-free heading)",
        fontsize="medium",
    )
    stats = {
        "quiver_step": quiver_step,
        "n_arrows": int(np.sum(arrow)),
        "toward_path_fraction": float(np.mean(toward)) if toward else None,
        "n_zero_gradient": int(np.sum(active & (norm == 0))),
        "fd_gradient_norm_median": float(np.nanmedian(norm)),
        "fixed_heading_gradient_norm_median": float(np.median(np.hypot(env[..., 0], env[..., 1])[ok])),
        "fixed_heading_vs_fd_cos_median": float(np.median(cos[ok])) if ok.any() else None,
        "fixed_heading_vs_fd_fraction_opposite": float(np.mean(cos[ok] < 0)) if ok.any() else None,
    }
    return plotting.save_figure(fig, out_dir / "fig6_7_general_gradient.png"), stats


def main(argv: list[str] | None = None) -> dict:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--only", nargs="+", choices=FIGURES, default=list(FIGURES), help="figures to make")
    parser.add_argument("--step", type=float, default=0.5, help="grid of the max map (Fig. 5.9) [unit]")
    parser.add_argument("--quiver-step", type=float, default=2.0, help="grid of the arrows (Fig. 6.7) [unit]")
    parser.add_argument("--out", type=Path, default=FIG_DIR, help="output folder")
    args = parser.parse_args(argv)
    makers = {
        "fig5_3": lambda: fig5_3(args.out),
        "fig5_4": lambda: fig5_4(args.out),
        "fig5_9": lambda: fig5_9(args.out, args.step),
        "fig6_7": lambda: fig6_7(args.out, args.step, args.quiver_step),
    }
    summary = args.out / "field_figures.json"
    previous = json.loads(summary.read_text()).get("figures", {}) if summary.exists() else {}
    results: dict = {"V": V, "T": T, "figures": {k: v for k, v in previous.items() if k in FIGURES}}
    for name in args.only:
        t0 = time.perf_counter()
        path, stats = makers[name]()
        seconds = time.perf_counter() - t0
        results["figures"][name] = {"file": path.name, "seconds": seconds, **stats}
        print(f"{path}  ({seconds:.1f} s)")
    results["environment"] = environment()
    summary.write_text(json.dumps(results, indent=2))
    print(summary)
    return results


if __name__ == "__main__":
    main()
