"""Matplotlib rendering of a :class:`~.base.RobotEnv` (imported only when rendering).

A frame shows the walls (free side hinted by a short tick on the left of ``P -> Q``),
the reference path, the goal pose, the trail of true positions, the robot polygon at its
true pose (and the observed pose as a dashed outline), and optionally the heat map of
the estimated LCU maximized over heading (``render_lcu=True``), computed once per
workspace on a coarse grid and cached. Matplotlib is imported inside the functions.
"""

from __future__ import annotations

import warnings
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

if TYPE_CHECKING:  # pragma: no cover - typing only
    from matplotlib.figure import Figure

__all__ = ["Renderer", "lcu_heat_map"]

#: Heat maps by (robot key, workspace bytes, V, T, grid): at most a few workspaces.
_HEAT_CACHE: dict[tuple, tuple[NDArray[np.float64], tuple[float, float, float, float]]] = {}
_HEAT_CACHE_SIZE = 8


def lcu_heat_map(field: Any, n: int = 64, n_scan: int = 32):
    """Maximum over heading of ``field`` on an ``n``-wide grid over the workspace bounds:
    ``(values (ny, nx), extent (xmin, xmax, ymin, ymax))``, cached per workspace."""
    ws = field.workspace
    key = (field.robot.geometry_key, ws.segments.tobytes(), field.V, field.T, n, n_scan)
    if key not in _HEAT_CACHE:
        x0, y0, x1, y1 = ws.bounds
        nx = n
        ny = max(2, int(round(n * (y1 - y0) / max(x1 - x0, 1e-9))))
        xs, ys = np.linspace(x0, x1, nx), np.linspace(y0, y1, ny)
        xy = np.stack(np.meshgrid(xs, ys), axis=-1).reshape(-1, 2)
        values, _ = field.max_over_theta(xy, n_scan=n_scan)
        if len(_HEAT_CACHE) >= _HEAT_CACHE_SIZE:
            _HEAT_CACHE.pop(next(iter(_HEAT_CACHE)))
        _HEAT_CACHE[key] = (np.asarray(values).reshape(ny, nx), (x0, x1, y0, y1))
    return _HEAT_CACHE[key]


class Renderer:
    """Draws frames of an env; one figure, rebuilt when the scenario changes.

    :param human: show the figure in an interactive matplotlib window (a no-op on a
        non-interactive backend such as Agg, so headless runs do not fail).
    :param size: frame size ``(width, height)`` [pixel].
    """

    def __init__(self, human: bool = False, size: tuple[int, int] = (480, 480)) -> None:
        self.human = human
        self.size = size
        self._fig: Figure | None = None
        self._scenario_id: int | None = None

    def _build(self, env: Any) -> None:
        from matplotlib.collections import LineCollection
        from matplotlib.figure import Figure
        from matplotlib.patches import Polygon

        dpi = 80
        w, h = self.size
        if self.human:
            import matplotlib.pyplot as plt

            fig = plt.figure(figsize=(w / dpi, h / dpi), dpi=dpi)
        else:
            from matplotlib.backends.backend_agg import FigureCanvasAgg

            fig = Figure(figsize=(w / dpi, h / dpi), dpi=dpi)
            FigureCanvasAgg(fig)
        ax = fig.add_axes((0.0, 0.0, 1.0, 0.94))
        sc = env.scenario
        x0, y0, x1, y1 = sc.workspace.bounds
        pad = 0.05 * max(x1 - x0, y1 - y0)
        ax.set_xlim(x0 - pad, x1 + pad)
        ax.set_ylim(y0 - pad, y1 + pad)
        ax.set_aspect("equal")
        ax.set_xticks([])
        ax.set_yticks([])
        if env.render_lcu:
            values, extent = lcu_heat_map(env.field)
            vmax = min(float(np.max(values)), 3.0) or 1.0
            ax.imshow(
                values,
                origin="lower",
                extent=extent,
                cmap="viridis",
                vmin=0.0,
                vmax=vmax,
                alpha=0.6,
                interpolation="bilinear",
            )
        segs = sc.workspace.segments
        ax.add_collection(LineCollection(segs, colors="k", linewidths=2.0))
        mid = segs.mean(axis=1)
        d = segs[:, 1] - segs[:, 0]
        normal = np.stack([-d[:, 1], d[:, 0]], axis=1) / np.hypot(d[:, 0], d[:, 1])[:, None]
        ticks = np.stack([mid, mid + 0.8 * normal], axis=1)
        ax.add_collection(LineCollection(ticks, colors="0.5", linewidths=1.0))  # type: ignore[arg-type]
        if env.TASK_PART == "path":
            ax.plot(sc.path.x, sc.path.y, "--", color="tab:blue", lw=1.0)
            goal = sc.path.end
        else:
            goal = np.asarray(env.goal)
        ax.plot([goal[0]], [goal[1]], "*", color="tab:red", ms=12)
        ax.arrow(goal[0], goal[1], 3 * np.cos(goal[2]), 3 * np.sin(goal[2]), color="tab:red", width=0.2)
        self._trail = ax.plot([], [], "-", color="tab:orange", lw=1.5)[0]
        self._robot = Polygon(np.zeros((3, 2)), closed=True, fc="tab:green", ec="k", alpha=0.8)
        self._observed = Polygon(np.zeros((3, 2)), closed=True, fill=False, ec="tab:purple", ls="--")
        ax.add_patch(self._robot)
        ax.add_patch(self._observed)
        self._text = fig.text(0.01, 0.97, "", fontsize=9, va="center")
        self._fig = fig
        self._scenario_id = id(sc)

    def draw(self, env: Any) -> NDArray[np.uint8]:
        """Update the figure to the env's state and return the ``(H, W, 3)`` frame."""
        if self._fig is None or self._scenario_id != id(env.scenario):
            self.close()
            self._build(env)
        robot, state = env.robot, env._render_state()
        self._robot.set_xy(robot.footprint(np.asarray(state["true_pose"])))
        self._observed.set_xy(robot.footprint(np.asarray(state["observed_pose"])))
        trail = np.asarray(state["trail"])
        self._trail.set_data(trail[:, 0], trail[:, 1])
        (f, b), (v, w) = state["lcu"], state["command"]
        self._text.set_text(
            f"{env.scenario.name}  t = {state['t']:5.1f} s  v = {v:+.2f}  w = {w:+.2f}  "
            f"LCU fwd/bwd = {f:.2f}/{b:.2f}"
        )
        assert self._fig is not None  # built above
        canvas = self._fig.canvas
        canvas.draw()
        frame = np.asarray(canvas.buffer_rgba())[..., :3].copy()  # type: ignore[attr-defined]  # Agg-based
        if self.human:
            import matplotlib.pyplot as plt

            with warnings.catch_warnings():
                warnings.simplefilter("ignore")  # non-interactive backend: nothing to show
                plt.pause(1e-3)
        return frame

    def close(self) -> None:
        """Release the figure."""
        if self._fig is not None and self.human:
            import matplotlib.pyplot as plt

            plt.close(self._fig)
        self._fig = None
