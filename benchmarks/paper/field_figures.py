"""Figures of the estimated LCU field (seed Fig. 5.3, 5.4, 5.9 and 6.7).

Run::

    python benchmarks/paper/field_figures.py [--only fig5_3 fig5_9 ...] [--step 0.5] [--quiver-step 2]

Writes PNGs to ``benchmarks/paper/figures/`` and a ``field_figures.json`` with the numbers
quoted in the titles, the run times, versions and platform; prints the paths. Everything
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
  is collision-free), walls on top.
* ``fig6_7_general_gradient.png``: unit gradient of that maximum on a ``--quiver-step``
  grid, from ``LCUField.gradient`` at ``(x, y, theta_m)`` (envelope theorem; the
  finite-difference gradient of the fine map is compared in the JSON).

Runtime: well under a minute on 2 cores once the templates are cached.
"""

from __future__ import annotations

import argparse
import json
import platform
import time
from functools import lru_cache
from importlib import metadata
from pathlib import Path

import numpy as np

from cuf_gym import Robot, Workspace, plotting, scenarios
from cuf_gym.lcu import LCUField

FIG_DIR = Path(__file__).resolve().parent / "figures"
V = 1.0  # [unit/s]
T = 0.5  # [s]
FIGURES = ("fig5_3", "fig5_4", "fig5_9", "fig6_7")


def _lcu_levels(u_max: float) -> tuple[np.ndarray, object]:
    """Contour levels denser at small LCU (where the robot is at risk) and their norm."""
    from matplotlib.colors import BoundaryNorm

    levels = np.array([0, 0.05, 0.1, 0.15, 0.2, 0.3, 0.4, 0.5, 0.75, 1, 1.5, 2, 3, 5, u_max])
    return levels, BoundaryNorm(levels, 256)


def fig5_3(out_dir: Path) -> tuple[Path, dict]:
    """Max over heading of the template of one segment ``(-10, 0) -> (10, 0)``."""
    robot = Robot.default()
    ws = Workspace([[[-10.0, 0.0], [10.0, 0.0]]])
    field = LCUField(robot, ws, V, T)
    levels, norm = _lcu_levels(field.u_max)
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
            levels=levels,
            norm=norm,
            cmap="viridis",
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
    }
    return plotting.save_figure(fig, out_dir / "fig5_4_general_path.png"), stats


@lru_cache(maxsize=2)
def general_max_map(step: float):
    """``(scenario, field, xs, ys, values, theta_m, free)`` of the max map over ``general``
    (``values`` NaN outside the free space)."""
    sc = scenarios.load("general")
    field = LCUField(sc.robot, sc.workspace, V, T)
    xs, ys = plotting.grid_axes(sc.workspace.bounds, step)
    values, theta_m = plotting.max_field_on_grid(field, xs, ys)
    X, Y = np.meshgrid(xs, ys)
    free = plotting.free_mask(sc.workspace, np.stack([X, Y], -1))
    return sc, field, xs, ys, np.where(free, values, np.nan), theta_m, free


def fig5_9(out_dir: Path, step: float) -> tuple[Path, dict]:
    """Maximum estimated LCUF over heading on ``general``."""
    sc, field, xs, ys, values, _, free = general_max_map(step)
    levels, norm = _lcu_levels(field.u_max)
    fig, ax = plotting.new_figure(figsize=(12.0, 6.5))
    plotting.draw_field_map(
        ax,
        xs,
        ys,
        values,
        levels=levels,
        norm=norm,
        blocked=free & (values <= 0),
        label="max over heading of estimated LCU",
    )
    plotting.draw_workspace(ax, sc.workspace, color="white", linewidths=2.5)
    plotting.draw_workspace(ax, sc.workspace, linewidths=1.2)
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
        "median": float(np.median(inside)),
    }
    return plotting.save_figure(fig, out_dir / "fig5_9_general_max_field.png"), stats


def fig6_7(out_dir: Path, step: float, quiver_step: float) -> tuple[Path, dict]:
    """Unit gradient of the max-over-heading field on a coarse grid over ``general``."""
    sc, field, xs, ys, values, _, free = general_max_map(step)
    cx, cy = plotting.grid_axes(sc.workspace.bounds, quiver_step)
    cvalues, ctheta = plotting.max_field_on_grid(field, cx, cy)
    X, Y = np.meshgrid(cx, cy)
    cfree = plotting.free_mask(sc.workspace, np.stack([X, Y], -1))
    q = np.stack([X.ravel(), Y.ravel(), ctheta.ravel()], 1)
    grad = field.gradient(q).reshape(*X.shape, 2)
    active = cfree & (cvalues > 0) & (cvalues < field.u_max - 1e-6)
    gx, gy = np.where(active, grad[..., 0], np.nan), np.where(active, grad[..., 1], np.nan)

    # Finite differences of the fine map, sampled at the coarse nodes, for comparison.
    fy, fx = np.gradient(np.where(free, values, np.nan), ys, xs)
    ix = np.clip(np.searchsorted(xs, cx - 1e-9), 0, len(xs) - 1)
    iy = np.clip(np.searchsorted(ys, cy - 1e-9), 0, len(ys) - 1)
    fdx, fdy = fx[np.ix_(iy, ix)], fy[np.ix_(iy, ix)]
    cos = (gx * fdx + gy * fdy) / (np.hypot(gx, gy) * np.hypot(fdx, fdy))
    ok = np.isfinite(cos)

    levels, norm = _lcu_levels(field.u_max)
    fig, ax = plotting.new_figure(figsize=(12.0, 6.5))
    plotting.draw_field_map(
        ax,
        xs,
        ys,
        values,
        levels=levels,
        norm=norm,
        cmap="Greys_r",
        blocked=None,
        label="max over heading of estimated LCU",
    )
    plotting.draw_gradient(ax, cx, cy, gx, gy, color="tab:orange", scale=45, width=0.0022)
    plotting.draw_workspace(ax, sc.workspace, color="tab:red", linewidths=2.0)
    ax.set_title(
        f"Fig. 6.7: unit gradient of the maximum estimated LCUF over heading, 'general', "
        f"arrows every {quiver_step} unit (none where the field is 0 or capped)",
        fontsize="medium",
    )
    stats = {
        "quiver_step": quiver_step,
        "n_arrows": int(np.sum(np.isfinite(gx) & (np.hypot(gx, gy) > 0))),
        "envelope_vs_fd_cos_median": float(np.median(cos[ok])) if ok.any() else None,
        "envelope_vs_fd_fraction_cos_below_0.7": float(np.mean(cos[ok] < 0.7)) if ok.any() else None,
    }
    return plotting.save_figure(fig, out_dir / "fig6_7_general_gradient.png"), stats


def _environment() -> dict:
    versions = {}
    for pkg in ("cuf_gym", "numpy", "numba", "matplotlib"):
        try:
            versions[pkg] = metadata.version(pkg)
        except metadata.PackageNotFoundError:
            versions[pkg] = None
    return {"python": platform.python_version(), "platform": platform.platform(), "versions": versions}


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
    results: dict = {"V": V, "T": T, "figures": {}}
    for name in args.only:
        t0 = time.perf_counter()
        path, stats = makers[name]()
        seconds = time.perf_counter() - t0
        results["figures"][name] = {"file": path.name, "seconds": seconds, **stats}
        print(f"{path}  ({seconds:.1f} s)")
    results["environment"] = _environment()
    summary = args.out / "field_figures.json"
    summary.write_text(json.dumps(results, indent=2))
    print(summary)
    return results


if __name__ == "__main__":
    main()
