"""Figure helpers shared by the CLI (``cuf-gym demo``), the benchmark's figures
(:mod:`agents.bench.figures`) and ``benchmarks/paper``.

Matplotlib is imported inside the functions only, so ``import cuf_gym`` never pulls it in,
and figures are plain :class:`matplotlib.figure.Figure` objects (no pyplot state, no GUI
backend: :func:`new_figure` works headless). Drawing helpers take an ``Axes`` and return
what they drew; data helpers (:func:`lcu_along_path`, :func:`max_field_on_grid`,
:func:`free_mask`) return plain arrays.

Units: positions [unit], headings [rad], LCU dimensionless (fraction of the wheel speeds,
capped at ``u_max``), time [s].
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .geometry.robot import Robot
from .geometry.workspace import Workspace
from .path import ReferencePath

if TYPE_CHECKING:  # pragma: no cover - typing only
    from matplotlib.artist import Artist
    from matplotlib.axes import Axes
    from matplotlib.figure import Figure

    from .lcu.field import LCUField

__all__ = [
    "PathLCU",
    "draw_field_map",
    "draw_gradient",
    "draw_path",
    "draw_robot",
    "draw_workspace",
    "free_mask",
    "grid_axes",
    "lcu_along_path",
    "max_field_gradient",
    "max_field_on_grid",
    "new_figure",
    "plot_lcu_along_path",
    "relative_error",
    "save_figure",
]

#: Colours used throughout (walls, exact LCU, estimated LCU, robot outlines).
WALL_COLOR = "black"
EXACT_COLOR = "tab:blue"
ESTIMATE_COLOR = "tab:orange"
ROBOT_COLOR = "tab:red"


# ---------------------------------------------------------------------- figures
def new_figure(
    nrows: int = 1,
    ncols: int = 1,
    *,
    figsize: tuple[float, float] = (8.0, 5.0),
    squeeze: bool = True,
    **kw: Any,
):
    """A headless figure and its axes (``plt.subplots``-like, without pyplot); ``figsize``
    in inches, ``kw`` to ``Figure.subplots`` (``sharex``, ``sharey``, ...).

    :returns: ``(fig, axes)``; with ``squeeze`` ``axes`` is one ``Axes`` for a 1 x 1 grid and
        a 1-d array for one row or column, else always an ``(nrows, ncols)`` array.
    """
    from matplotlib.figure import Figure

    fig = Figure(figsize=figsize, layout="constrained")
    axes = fig.subplots(nrows, ncols, squeeze=squeeze, **kw)
    return fig, axes


def save_figure(fig: Figure, path: str | Path, dpi: int = 150) -> Path:
    """Write ``fig`` as an image (format from the suffix), creating parent folders."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=dpi)
    return path


# ---------------------------------------------------------------------- drawing
def draw_workspace(
    ax: Axes, workspace: Workspace, *, free_side: bool = False, color: str = WALL_COLOR, **style: Any
):
    """Draw the segments as walls; ``free_side=True`` adds short ticks toward each
    segment's free side (its left of ``P -> Q``). Sets an equal aspect ratio.

    :returns: the ``LineCollection`` of the walls.
    """
    from matplotlib.collections import LineCollection

    style = {"linewidths": 2.0, "colors": color, "zorder": 5, "capstyle": "round", **style}
    walls = LineCollection(workspace.segments, **style)  # type: ignore[arg-type]  # stubs: no arrays
    ax.add_collection(walls)
    if free_side and len(workspace):
        p, q = workspace.segments[:, 0], workspace.segments[:, 1]
        mid, d = (p + q) / 2, q - p
        normal = np.stack([-d[:, 1], d[:, 0]], 1) / np.hypot(d[:, 0], d[:, 1])[:, None]
        ticks = np.stack([mid, mid + 0.8 * normal], 1)
        ax.add_collection(LineCollection(ticks, colors=color, linewidths=1.0, zorder=5))  # type: ignore[arg-type]
    ax.set_aspect("equal")
    ax.autoscale_view()
    return walls


def draw_robot(
    ax: Axes, robot: Robot, q: ArrayLike, *, heading: bool = True, label: str | None = None, **style: Any
):
    """Draw the robot's outline at pose ``q`` ``(3,)`` or poses ``(K, 3)``, with a dot at
    the axle centre and (``heading=True``) a line toward the body's +x axis.

    ``style`` goes to the ``PolyCollection`` (default: red outline, light fill).

    :returns: the ``PolyCollection`` of the outlines.
    """
    from matplotlib.collections import PolyCollection

    qs = np.asarray(q, dtype=np.float64).reshape(-1, 3)
    color = style.pop("color", ROBOT_COLOR)
    style = {"edgecolors": color, "facecolors": "none", "linewidths": 1.2, "zorder": 6, **style}
    polys = PolyCollection(robot.footprint(qs), label=label, **style)  # type: ignore[arg-type]
    ax.add_collection(polys)
    ax.plot(qs[:, 0], qs[:, 1], ".", color=color, ms=4, zorder=7)
    if heading:
        reach = 0.5 * float(np.max(robot.vertices[:, 0]))
        tips = qs[:, :2] + reach * np.stack([np.cos(qs[:, 2]), np.sin(qs[:, 2])], 1)
        for (x0, y0), (x1, y1) in zip(qs[:, :2], tips, strict=True):
            ax.plot([x0, x1], [y0, y1], "-", color=color, lw=0.8, zorder=7)
    ax.autoscale_view()
    return polys


def draw_path(ax: Axes, path: ReferencePath, *, ends: bool = True, **style: Any):
    """Draw the reference path (dashed by default) and mark its start (o) and end (x).

    :returns: the ``Line2D`` of the path.
    """
    style = {"color": "tab:green", "ls": "--", "lw": 1.5, "label": "reference path", "zorder": 4, **style}
    (line,) = ax.plot(path.x, path.y, **style)
    if ends:
        ax.plot(path.x[0], path.y[0], "o", color=style["color"], ms=6, zorder=4)
        ax.plot(path.x[-1], path.y[-1], "x", color=style["color"], ms=8, mew=2, zorder=4)
    return line


def plot_lcu_along_path(
    ax: Axes,
    t: ArrayLike,
    exact: ArrayLike | None = None,
    estimated: ArrayLike | None = None,
    *,
    xlabel: str = "time t [s]",
    legend: bool = True,
):
    """Exact (solid) and estimated (dashed) LCU against time or arc length ``t``.

    :returns: the list of drawn ``Line2D``.
    """
    lines = []
    if exact is not None:
        lines += ax.plot(t, exact, "-", color=EXACT_COLOR, lw=1.6, label="exact LCU")
    if estimated is not None:
        lines += ax.plot(t, estimated, "--", color=ESTIMATE_COLOR, lw=1.6, label="estimated LCU (templates)")
    ax.set_xlabel(xlabel)
    ax.set_ylabel("LCU [fraction of wheel speed]")
    ax.set_ylim(bottom=0.0)
    ax.grid(True, alpha=0.3)
    if legend and lines:
        ax.legend(loc="best", fontsize="small")
    return lines


def draw_field_map(
    ax: Axes,
    xs: ArrayLike,
    ys: ArrayLike,
    values: ArrayLike,
    *,
    levels: ArrayLike | int = 20,
    cmap: str = "viridis",
    label: str = "LCU",
    colorbar: bool = True,
    blocked: ArrayLike | None = None,
    blocked_label: str | None = "no collision-free heading",
    clip: Workspace | None = None,
    ticks: ArrayLike | None = None,
    **contour_kw: Any,
):
    """Filled contours of a field ``values[iy, ix]`` over the grid ``xs`` ``(nx,)``,
    ``ys`` ``(ny,)``; NaN (e.g. outside the free space) is left blank. ``blocked``
    ``(ny, nx)`` bool cells are shaded grey on top (e.g. the robot collides at every
    heading there). Sets an equal aspect ratio.

    :returns: the ``QuadContourSet`` (for a shared colorbar).
    """
    xs, ys, vals = np.asarray(xs), np.asarray(ys), np.ma.masked_invalid(np.asarray(values, dtype=float))
    cs = ax.contourf(xs, ys, vals, levels=levels, cmap=cmap, zorder=1, **contour_kw)
    artists: list[Artist] = [cs]
    if blocked is not None and np.any(blocked):
        from matplotlib.colors import ListedColormap

        shade = np.ma.masked_where(~np.asarray(blocked, dtype=bool), np.ones_like(vals, dtype=float))
        artists.append(
            ax.pcolormesh(xs, ys, shade, cmap=ListedColormap(["0.6"]), shading="nearest", zorder=2)
        )
        if blocked_label:
            ax.fill([], [], color="0.6", label=blocked_label)  # a legend entry (ax.legend() again adds more)
            ax.legend(loc="lower left", fontsize="small")
    if clip is not None:
        clip_path = _free_space_patch(clip, ax)
        if clip_path is not None:
            for artist in artists:
                artist.set_clip_path(clip_path)
    if colorbar:
        ax.figure.colorbar(cs, ax=ax, label=label, shrink=0.9, ticks=ticks)
    ax.set_aspect("equal")
    ax.set_xlabel("x [unit]")
    ax.set_ylabel("y [unit]")
    return cs


def draw_gradient(
    ax: Axes,
    xs: ArrayLike,
    ys: ArrayLike,
    gx: ArrayLike,
    gy: ArrayLike,
    *,
    unit: bool = True,
    values: ArrayLike | None = None,
    cmap: str = "viridis",
    **style: Any,
):
    """Quiver of a gradient field ``(gx, gy)[iy, ix]`` over the grid ``xs``, ``ys``;
    ``unit=True`` draws unit arrows (direction only). Zero or NaN vectors are skipped;
    ``values`` ``(ny, nx)`` colour the arrows through ``cmap``; ``style`` goes to ``quiver``.

    :returns: the ``Quiver``.
    """
    X, Y = np.meshgrid(np.asarray(xs, dtype=float), np.asarray(ys, dtype=float))
    U, W = np.asarray(gx, dtype=float), np.asarray(gy, dtype=float)
    norm = np.hypot(U, W)
    keep = np.isfinite(norm) & (norm > 1e-12)
    if unit:
        safe = np.where(keep, norm, 1.0)
        U, W = U / safe, W / safe
    style = {"angles": "xy", "pivot": "mid", "zorder": 3, **style}
    args = [X[keep], Y[keep], U[keep], W[keep]]
    if values is not None:
        args.append(np.asarray(values, dtype=float)[keep])
        style.setdefault("cmap", cmap)
    q = ax.quiver(*args, **style)
    ax.set_aspect("equal")
    ax.set_xlabel("x [unit]")
    ax.set_ylabel("y [unit]")
    return q


# ---------------------------------------------------------------------- data
@dataclass(frozen=True)
class PathLCU:
    """LCU along a path sampled every ``ds``: ``s`` ``(K,)`` [unit], ``poses`` ``(K, 3)``,
    ``exact`` ``(K,)`` and ``estimated`` ``(K,)`` (or ``None`` without a field)."""

    s: NDArray[np.float64]
    poses: NDArray[np.float64]
    exact: NDArray[np.float64]
    estimated: NDArray[np.float64] | None


def lcu_along_path(
    robot: Robot,
    workspace: Workspace,
    path: ReferencePath,
    ds: float = 0.5,
    *,
    field: LCUField | None = None,
    V: float = 1.0,
    T: float = 0.5,
    direction: int = 1,
) -> PathLCU:
    """Exact LCU (and the estimate of ``field``) at the path poses ``s = 0, ds, ...,
    length`` (the poses of :meth:`ReferencePath.sample_every`), heading along the
    tangent; ``direction=-1`` uses ``-V`` and the backward templates.

    ``ds = V T`` (one control period, 0.5 unit at ``V = 1``, ``T = 0.5``) is the seed's
    sampling of Fig. 5.4.
    """
    from .lcu.exact import exact_lcu

    poses = path.sample_every(ds)
    s = np.minimum(ds * np.arange(len(poses)), path.length)
    s[-1] = path.length
    exact = np.asarray(exact_lcu(robot, workspace, poses, direction * V, T, parallel=True), dtype=float)
    estimated = None if field is None else np.asarray(field(poses, direction=direction), dtype=float)
    return PathLCU(s=s, poses=poses, exact=exact, estimated=estimated)


def relative_error(exact: ArrayLike, estimated: ArrayLike, floor: float = 1e-3) -> NDArray[np.float64]:
    """``|estimated - exact| / exact`` where ``exact > floor`` (NaN elsewhere)."""
    exact = np.asarray(exact, dtype=float)
    estimated = np.asarray(estimated, dtype=float)
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.where(exact > floor, np.abs(estimated - exact) / exact, np.nan)


def grid_axes(bounds: tuple[float, float, float, float], step: float, margin: float = 0.0):
    """Axes ``(xs, ys)`` covering ``bounds = (xmin, ymin, xmax, ymax)`` grown by
    ``margin``, spaced ``step`` [unit]."""
    xmin, ymin, xmax, ymax = bounds
    xs = np.arange(xmin - margin, xmax + margin + 0.5 * step, step)
    ys = np.arange(ymin - margin, ymax + margin + 0.5 * step, step)
    return xs, ys


def max_field_on_grid(
    field: LCUField, xs: ArrayLike, ys: ArrayLike, direction: int = 1
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Maximum over heading of the estimated field and its ``theta_m`` on the grid,
    both ``(ny, nx)`` (rows follow ``ys``)."""
    X, Y = np.meshgrid(np.asarray(xs, dtype=float), np.asarray(ys, dtype=float))
    values, theta_m = field.max_over_theta(np.stack([X.ravel(), Y.ravel()], 1), direction=direction)
    return np.asarray(values).reshape(X.shape), np.asarray(theta_m).reshape(X.shape)


def max_field_gradient(
    field: LCUField, xs: ArrayLike, ys: ArrayLike, h: float = 0.25, direction: int = 1
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Gradient ``(d/dx, d/dy)`` [1/unit] of the maximum over heading on the grid, both
    ``(ny, nx)``, by central differences of step ``h`` [unit] of
    :meth:`LCUField.max_over_theta`.

    Finite differences, not ``field.gradient`` at ``theta_m``: where the best heading
    balances two walls (the plateau of a corridor) the maximum is attained where two
    segments' LCU are equal, and the fixed-heading gradient there is one wall's one-sided
    slope (pointing to the other wall), not the gradient of the maximum."""
    X, Y = np.meshgrid(np.asarray(xs, dtype=float), np.asarray(ys, dtype=float))
    pts = np.stack([X.ravel(), Y.ravel()], 1)

    def mx(offset) -> NDArray[np.float64]:
        return np.asarray(field.max_over_theta(pts + offset, direction=direction)[0]).reshape(X.shape)

    gx = (mx([h, 0.0]) - mx([-h, 0.0])) / (2 * h)
    gy = (mx([0.0, h]) - mx([0.0, -h])) / (2 * h)
    return gx, gy


def _signed_area(loop: NDArray[np.float64]) -> float:
    """Signed area of a polygon ``(n, 2)``: positive when counter-clockwise."""
    x, y = loop[:, 0], loop[:, 1]
    return 0.5 * float(np.sum(x * np.roll(y, -1) - np.roll(x, -1) * y))


def _closed_loops(segments: NDArray[np.float64], tol: float = 1e-9) -> list[NDArray[np.float64]]:
    """Vertex lists of the closed chains ``P0 -> P1 -> ... -> P0`` among consecutive
    segments (a segment whose ``Q`` is the next one's ``P``)."""
    loops, start = [], 0
    for k in range(len(segments)):
        closes = np.allclose(segments[k, 1], segments[start, 0], atol=tol)
        joins = k + 1 < len(segments) and np.allclose(segments[k, 1], segments[k + 1, 0], atol=tol)
        if closes and k > start:
            loops.append(segments[start : k + 1, 0])
            start = k + 1
        elif not joins:
            start = k + 1
    return loops


def _free_space_patch(workspace: Workspace, ax: Axes):
    """A patch (in data coordinates of ``ax``) of the free space of the closed chains:
    counter-clockwise boundaries minus clockwise obstacles (nonzero winding), or None."""
    from matplotlib.patches import PathPatch
    from matplotlib.path import Path as MplPath

    loops = _closed_loops(workspace.segments)
    if not loops:
        return None
    if all(_signed_area(lp) < 0 for lp in loops):  # obstacles only: free space is unbounded
        big = 1e6
        loops = [np.array([[-big, -big], [big, -big], [big, big], [-big, big]]), *loops]
    path = MplPath.make_compound_path(*(MplPath(np.vstack([lp, lp[:1]]), closed=True) for lp in loops))
    return PathPatch(path, transform=ax.transData, facecolor="none", edgecolor="none")


def free_mask(workspace: Workspace, xy: ArrayLike) -> NDArray[np.bool_]:
    """Whether each point ``xy`` ``(..., 2)`` lies in the free space delimited by the
    workspace's closed chains of segments: inside every counter-clockwise chain (a
    boundary, free side inside) and outside every clockwise one (an obstacle). Open
    chains are ignored, so a workspace with no closed chain is free everywhere."""
    from matplotlib.path import Path as MplPath

    pts = np.asarray(xy, dtype=float)
    flat = pts.reshape(-1, 2)
    free = np.ones(len(flat), dtype=bool)
    for loop in _closed_loops(workspace.segments):
        inside = MplPath(loop).contains_points(flat)
        free &= inside if _signed_area(loop) > 0 else ~inside
    return free.reshape(pts.shape[:-1])
