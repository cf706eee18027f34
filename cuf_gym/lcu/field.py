"""Estimated LCU field over a workspace (seed chapter 5, docs/definitions.md §Estimated field).

For each segment the robot's configuration is expressed in the segment frame (origin at
the midpoint, +X along ``P -> Q``, +Y toward the free side) and looked up in the
templates of :mod:`cuf_gym.lcu.templates` by linear interpolation (5.2), zero- and
convexity-aware in heading and ``y`` (docs/definitions.md §Estimated field):

* a segment longer than ``2 R`` (``R`` the template reach) takes the maximum of its Left
  End and Right End sub-templates, each continued by the Line sub-template over the
  segment's interior (5.1). This is exact up to interpolation, because the robot cannot
  reach both ends within one period;
* a shorter segment is covered by ``ceil(l / L_j)`` overlapping Piece templates of the
  largest length ``L_j <= l``; its LCU is the minimum over the pieces, exact for a union
  of obstacles. A segment shorter than every piece lies inside each of the two smallest
  pieces flush with its ends, so each gives a lower bound of its LCU: it takes their
  maximum;
* the field is the minimum over segments (5.3); segments farther than ``R`` from the
  axle centre cost one distance test.

Poses are world-frame ``(x, y, theta)`` [unit, unit, rad]; values are dimensionless
fractions of the wheel speeds, capped at ``u_max``.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..arguments import flag, positive
from ..geometry.collision import as_configs
from ..geometry.limits import check_coordinates, check_pose
from ..geometry.robot import Robot
from ..geometry.workspace import Workspace
from . import _field_kernels as fk
from .templates import LOWER_BOUND_STEP, TemplateGrid, TemplateSet, TemplateSpec, axes, load_templates

__all__ = ["LCUField"]

#: ``(n_scan, n_refine)`` of the search over heading of the environments' observation,
#: the defaults of :meth:`LCUField.features`.
OBSERVATION_SEARCH = (16, 8)


def _segment_table(segments: NDArray[np.float64], templates: TemplateSet):
    """Per-segment rows for the kernel (see :mod:`cuf_gym.lcu._field_kernels`)."""
    lengths = np.asarray(templates.grid.piece_lengths)
    long_min = 2.0 * templates.reach
    centres: list[float]
    rows, starts, centres = [], [], []
    for (px, py), (qx, qy) in segments:
        length = math.hypot(qx - px, qy - py)
        tx, ty = (qx - px) / length, (qy - py) / length
        covered = length  # length of the templates' obstacle, centred on the segment
        if length >= long_min:
            kind, n, cs = -1, 0, []
        elif length < lengths[0]:
            # shorter than every piece: the two smallest pieces flush with either end
            # each hold it, so each gives a lower bound (their maximum is taken)
            kind, n, piece = 0, -2, lengths[0]
            cs = [(piece - length) / 2, -(piece - length) / 2]
            covered = 2 * piece - length
        else:
            kind = int(np.searchsorted(lengths, length, side="right") - 1)
            piece = lengths[kind]
            n = max(1, math.ceil(length / piece - 1e-9))
            cs = [0.0] if n == 1 else list(np.linspace(-(length - piece) / 2, (length - piece) / 2, n))
        starts.append(len(centres))
        centres.extend(cs)
        rows.append([(px + qx) / 2, (py + qy) / 2, tx, ty, length, math.atan2(ty, tx), kind, n, covered])
    return (
        np.asarray(rows, dtype=np.float64).reshape(-1, 9),
        np.asarray(starts, dtype=np.int64),
        np.asarray(centres + [0.0], dtype=np.float64),
    )


class LCUField:
    """Estimated LCU field of ``robot`` in ``workspace`` for nominal speed ``V`` and
    period ``T``.

    :param robot: the robot.
    :param workspace: the segments.
    :param V: nominal speed magnitude [unit/s]; forward uses ``V``, backward ``-V``.
    :param T: control period [s].
    :param conservative: use the minimum of the enclosing grid cell's values instead of
        linear interpolation, which bounds over-estimates (see
        ``benchmarks/field_accuracy.py``).
    :param templates: a prebuilt :class:`TemplateSet` (otherwise loaded or built, cached).
    :param grid: template grid when loading.
    :param cache: template cache directory.
    :param missing: when the templates are neither shipped nor cached: ``"coarse"``
        (default) uses quick coarse templates at once, with a warning, while the full ones
        build in a background process (``cuf-gym templates --robot FILE`` builds them in
        the foreground); ``"build"`` builds the full ones first (about a minute). See
        :func:`~cuf_gym.lcu.templates.load_templates`; :attr:`coarse` says which is used.
        Coarse templates are always queried as with ``conservative=True``.

    >>> from cuf_gym import scenarios
    >>> sc = scenarios.load("passage90")
    >>> field = LCUField(sc.robot, sc.workspace)
    >>> float(field(sc.start)) > 0
    True
    """

    def __init__(
        self,
        robot: Robot,
        workspace: Workspace,
        V: float = 1.0,
        T: float = 0.5,
        *,
        conservative: bool = False,
        templates: TemplateSet | None = None,
        grid: TemplateGrid | None = None,
        cache: str | Path | None = None,
        u_max: float = 10.0,
        missing: str = "coarse",
    ) -> None:
        if not isinstance(robot, Robot):
            raise TypeError(f"robot must be a Robot, got {type(robot).__name__}")
        if not isinstance(workspace, Workspace):
            raise TypeError(f"workspace must be a Workspace, got {type(workspace).__name__}")
        V, T, u_max = positive(V, "V", "unit/s"), positive(T, "T", "s"), positive(u_max, "u_max")
        conservative = flag(conservative, "conservative")
        if templates is None:
            if grid is not None and not isinstance(grid, TemplateGrid):
                raise TypeError(f"grid must be a TemplateGrid or None, got {type(grid).__name__}")
            spec = TemplateSpec(robot, V, T, u_max=u_max, grid=grid or TemplateGrid())
            templates = load_templates(spec, cache=cache, missing=missing)
        elif not isinstance(templates, TemplateSet):
            raise TypeError(f"templates must be a TemplateSet or None, got {type(templates).__name__}")
        elif not (math.isclose(templates.V, V) and math.isclose(templates.T, T)):
            raise ValueError(f"templates were built for V={templates.V}, T={templates.T}")
        self.robot = robot
        self.workspace = workspace
        self.templates = templates
        #: True while the field uses the coarse stand-in templates (see ``missing``).
        self.coarse = templates.coarse
        self.V = float(V)
        self.T = float(T)
        # coarse stand-in templates over-estimate near walls when interpolated (benchmarks/
        # perf_templates.py), so they are always queried conservatively
        self.conservative = bool(conservative) or templates.coarse
        self.u_max = templates.u_max
        g = templates.grid
        ax = axes(g, templates.reach)
        self._grid = fk.grid_vector(
            y0=ax["y"][0], dx=g.dx, dy=g.dy, n_theta=g.n_theta, line_dy=g.line_dy,
            line_n_theta=g.line_n_theta, u_max=templates.u_max, conservative=self.conservative,
            line_y0=ax["line_y"][0], reach=templates.reach, lb_step=LOWER_BOUND_STEP,
            lc=robot.characteristic_length, circle=fk.bounding_circle(robot.vertices),
            line_ny=templates.line.shape[1],
        )  # fmt: skip
        self._ny = len(ax["y"])
        self._seg, self._starts, self._centres = _segment_table(workspace.segments, templates)
        self._verts = np.ascontiguousarray(robot.vertices)
        # the kernels read the Line templates flat: (2, ny_line * n_theta_line)
        self._line = np.ascontiguousarray(templates.line.reshape(len(templates.line), -1))
        # the last call's results; their heading of the maximum hints the next search, as
        # the segments that decided its scanned headings (map indices, -1: none) do
        self._features_out = np.full(6, np.nan)
        self._observe_out = np.full(8, np.nan)
        self._deciders = np.full(OBSERVATION_SEARCH[0], -1, dtype=np.int64)
        self._kernel_args: fk.BothDirections | None = None
        self._direction_args: list[fk.OneDirection | None] = [None, None]

    def direction_args(self, direction: int = 1) -> fk.OneDirection:
        """What the compiled calls of one direction read of this field (+1 forward, -1
        backward; built once per direction): the hand-over to kernels of one direction,
        such as the robust follower's control cycle.

        :raises ValueError: ``direction`` is not +1 or -1."""
        if direction not in (1, -1):
            raise ValueError(f"direction must be +1 (forward) or -1 (backward), got {direction}")
        d = 0 if direction == 1 else 1
        args = self._direction_args[d]
        if args is None:
            t = self.templates
            args = self._direction_args[d] = fk.OneDirection(
                seg=self._seg,
                starts=self._starts,
                centres=self._centres,
                verts=self._verts,
                tpl3=t.packed[d],
                meta3=t.packed_meta,
                line=self._line[d],
                grid=self._grid,
                ny=self._ny,
                lb=t.lower_bound[d],
            )
        return args

    def evaluate(self, q: ArrayLike, direction: int = 1) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Estimated LCU ``(K,)`` and its gradient ``(K, 2)`` [1/unit] at ``q`` ``(K, 3)``."""
        qs, _ = as_configs(q)
        out = np.empty(len(qs))
        grad = np.empty((len(qs), 2))
        fk.field_batch(*self.direction_args(direction), qs, out, grad)  # type: ignore[call-arg]  # Numba dispatcher
        return out, grad

    def __call__(self, q: ArrayLike, direction: int = 1) -> float | NDArray[np.float64]:
        """Estimated LCU at ``q`` ``(3,)`` (a float) or ``(K, 3)`` (an array);
        ``direction=-1`` uses the backward templates."""
        single = np.ndim(q) == 1
        values, _ = self.evaluate(q, direction)
        return float(values[0]) if single else values

    def gradient(self, q: ArrayLike, direction: int = 1) -> NDArray[np.float64]:
        """``(dLCU/dx, dLCU/dy)`` [1/unit] at fixed heading: ``(2,)`` or ``(K, 2)``."""
        single = np.ndim(q) == 1
        _, grad = self.evaluate(q, direction)
        return grad[0] if single else grad

    def _value(self, x: float, y: float, theta: float, direction: int = 1) -> float:
        """``float(self((x, y, theta), direction))`` for one pose given as floats, from one
        compiled call without the array handling (for agents' control cycles)."""
        check_pose(x, y, theta)
        return fk.value_point(*self.direction_args(direction), float(x), float(y), float(theta))  # type: ignore[call-arg]

    def max_over_theta(
        self, xy: ArrayLike, direction: int = 1, n_scan: int | None = None, n_refine: int = 12
    ) -> tuple[float | NDArray[np.float64], float | NDArray[np.float64]]:
        """Maximum of the field over heading at positions ``xy`` ``(2,)`` or ``(K, 2)`` and
        the heading ``theta_m`` [rad] that attains it (recovery, Algorithm 6.1).

        Scans ``n_scan`` headings (default twice the template resolution) and refines the
        best by ``n_refine`` golden-section steps."""
        pts = np.asarray(xy, dtype=np.float64)
        single = pts.ndim == 1
        pts = np.ascontiguousarray(pts.reshape(-1, 2))
        check_coordinates(pts, "position")
        n = int(n_scan or 2 * self.templates.grid.n_theta)
        out = np.empty(len(pts))
        theta_m = np.empty(len(pts))
        fk.max_theta_batch(*self.direction_args(direction), pts, n, int(n_refine), out, theta_m)  # type: ignore[call-arg]
        if single:
            return float(out[0]), float(theta_m[0])
        return out, theta_m

    #: Names of the entries of :meth:`features`.
    FEATURES = ("lcu_forward", "lcu_backward", "grad_x", "grad_y", "max_over_theta", "theta_m")

    def kernel_args(self) -> fk.BothDirections:
        """What the compiled calls of both directions read of this field (built once): the
        hand-over to kernels that span several objects, such as the env's observation."""
        if self._kernel_args is None:
            t, lb = self.templates, self.templates.lower_bound
            self._kernel_args = fk.BothDirections(
                seg=self._seg, starts=self._starts, centres=self._centres, verts=self._verts, line=self._line,
                grid=self._grid, ny=self._ny, meta3=t.packed_meta, tpl_f=t.packed[0], lb_f=lb[0],
                tpl_b=t.packed[1], lb_b=lb[1],
            )  # fmt: skip
        return self._kernel_args

    def search_state(self) -> tuple[NDArray[np.float64], NDArray[np.int64]]:
        """The heading search's memory of the observation calls: their output ``(8,)``
        (entry 5, the last heading of the maximum [rad], hints the next search) and the
        segment that decided each scanned heading (map indices, -1: none). Any memory gives
        the same values; it only orders the search."""
        return self._observe_out, self._deciders

    def pair(self, x: float, y: float, theta: float) -> tuple[float, float]:
        """Forward and backward estimated LCU at one pose, as floats, in one compiled call."""
        check_pose(x, y, theta)
        return fk.pair_point(*self.kernel_args(), float(x), float(y), float(theta))  # type: ignore[call-arg]

    def features(
        self, q: ArrayLike, n_scan: int = OBSERVATION_SEARCH[0], n_refine: int = OBSERVATION_SEARCH[1]
    ) -> NDArray[np.float64]:
        """All field features at one pose ``q`` ``(3,)`` in one compiled call (for
        environments): ``[LCU forward, LCU backward, dLCU/dx, dLCU/dy (forward) [1/unit],
        forward maximum over heading, its heading theta_m [rad]]``. The maximum uses a
        coarser search (``n_scan`` headings, ``n_refine`` golden-section steps) than
        :meth:`max_over_theta`. Returns a new array."""
        x, y, th = (float(v) for v in q)  # type: ignore[union-attr, arg-type]
        check_pose(x, y, th)
        out = self._features_out
        args = self.kernel_args()
        fk.features_point(*args, x, y, th, int(n_scan), int(n_refine), out[5], self._deciders, out)  # type: ignore[call-arg]
        return out.copy()

    def _observation(
        self, sensed: tuple[float, float, float], true: tuple[float, float, float]
    ) -> list[float]:
        """For environments: :meth:`features` at the ``sensed`` pose (defaults
        ``n_scan``/``n_refine``) followed by :meth:`pair` at the ``true`` pose, the same
        values as a list of 8 floats, from one compiled call."""
        x, y, th = sensed
        xt, yt, tht = true
        check_pose(x, y, th)
        check_pose(xt, yt, tht)
        out = self._observe_out
        fk.observe_point(  # type: ignore[call-arg]
            *self.kernel_args(), x, y, th, xt, yt, tht, *OBSERVATION_SEARCH, out[5], self._deciders, out
        )
        return out.tolist()
