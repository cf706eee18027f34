"""LCUF templates of a single segment (seed chapter 5, docs/definitions.md §Estimated
field): build, cache, ship.

Segment frame: origin at the segment's midpoint, +X along ``P -> Q``, +Y toward the free
side. A template is a grid of exact LCU values of the robot at ``(x, y, theta)`` in that
frame, for one robot, one nominal speed ``V`` and one period ``T``:

* **Line** ``(y, theta)``: an infinite line (seed's Line sub-template).
* **Left End** ``(x - X_P, y, theta)``: the half-line that starts at ``P`` and runs through
  ``Q`` to infinity; **Right End** ``(x - X_Q, y, theta)``: the half-line that ends at
  ``Q``. Both extend beside, above and *behind* the supporting line (``y < 0``).
* **Pieces** ``(x, y, theta)``: whole segments of a few fixed lengths ``L_j``. The seed's
  max-of-end-templates rule (5.1) is exact only when the robot cannot reach both ends
  within one period (segments longer than ``2 R``, ``R`` the reach below); a shorter
  segment is the union of ``ceil(l / L_j)`` overlapping pieces, so its LCU is exactly
  the minimum over them (docs/definitions.md §LCU and CCU: LCU of a union is the
  minimum). This is how the field stays accurate on maps drawn with many short segments.

Every grid spans ``|y| <= R`` and ``R`` beyond each end, where ``R = l_c + (1 + u_max)
|V| T`` is the farthest any body point can move in one period under the largest
perturbation box: outside it the LCU is ``u_max``. Templates are built for forward
(``V``) and backward (``-V``) motion in one file.

Everything a template set depends on is one :class:`TemplateSpec` (robot, ``V``, ``T``,
``u_max``, exact-LCU options, grid); its :attr:`~TemplateSpec.key` names the file.

Cache: ``$CUF_GYM_CACHE`` or ``~/.cache/cuf_gym/templates``, one ``.npz`` per key (a hash of
the spec and the format version), written atomically, with the :func:`values_hash` of its
arrays stored beside them. A file that fails validation (unreadable, other key, wrong
shape, values out of range, values that do not match the stored hash) is rebuilt with a
warning. The
cache folder is created and checked for writing before a build starts, and a build holds
a file lock (``<key>.npz.lock``), so that two processes that need the same templates
build them once. Templates for ``TemplateSpec.default()`` (``Robot.default()`` at the
default options) ship in ``cuf_gym/lcu/data``.
"""

from __future__ import annotations

import functools
import hashlib
import json
import math
import os
import subprocess
import sys
import tempfile
import warnings
from collections.abc import Iterator, Mapping, Sequence
from dataclasses import asdict, dataclass, field, replace
from pathlib import Path

import numpy as np
from filelock import FileLock, Timeout
from numpy.typing import NDArray
from tqdm.auto import tqdm

from ..arguments import integer, positive
from ..executor import Executor, LocalExecutor
from ..geometry.robot import Robot
from ..geometry.workspace import Workspace
from . import _build_kernels as _bk
from .exact import DEFAULT_N_SIDE, box_params

__all__ = [
    "TemplateGrid",
    "TemplateSet",
    "TemplateSpec",
    "COARSE_GRID",
    "build_templates",
    "coarse_spec",
    "MAX_TEMPLATE_NODES",
    "spec_from_dict",
    "spec_to_dict",
    "start_background_build",
    "cache_dir",
    "load_templates",
    "shipped_templates_hash",
    "template_key",
    "template_nodes",
    "values_hash",
]

FORMAT_VERSION = 1
#: Bumped whenever the exact-LCU kernel changes its results, so old caches are rebuilt.
#: Not bumped for the ray-min build (:mod:`cuf_gym.lcu._build_kernels`): it computes the
#: same LCU as ``exact_lcu``'s bisection within ``tol`` at 96-98 % of the nodes of the
#: default robot (the rest where the sampled box is not monotone in ``u``), with the same
#: field accuracy; the shipped default templates are built by it too.
KERNEL_VERSION = 1
_SHIPPED_DIR = Path(__file__).with_name("data")
#: Entry of a template file that holds the :func:`values_hash` of its other entries.
HASH_ENTRY = "values_hash"
#: Templates already loaded in this process, by (key, cache directory); read-only arrays.
_MEMO: dict[tuple[str, str], TemplateSet] = {}
_HALF_LINE = 1.0e4
#: Distance bins of :func:`lower_bounds` [unit] (derived data: not part of the cache key).
LOWER_BOUND_STEP = 0.25  # [unit] length standing in for "infinite" in Line and End templates
#: Most grid nodes (both directions, every template) a :class:`TemplateSpec` may have: about
#: five times the 9.5 million of :meth:`TemplateSpec.default` (a build of minutes and a
#: few GB of memory). The count grows with the square of the reach ``l_c + (1 + u_max) V T``.
MAX_TEMPLATE_NODES = 50_000_000


@dataclass(frozen=True)
class TemplateGrid:
    """Grid spacing of the templates.

    :param dx: spacing along the segment in End and Piece templates [unit].
    :param dy: spacing across the segment in End and Piece templates [unit].
    :param n_theta: headings per turn in End and Piece templates.
    :param line_dy: spacing across the line in the Line template [unit].
    :param line_n_theta: headings per turn in the Line template.
    :param piece_lengths: lengths of the Piece templates [unit], increasing.
    """

    dx: float = 0.5
    dy: float = 0.25
    n_theta: int = 64
    line_dy: float = 0.0625
    line_n_theta: int = 256
    piece_lengths: tuple[float, ...] = (1.5, 4.5, 13.5)

    def __post_init__(self) -> None:
        for name in ("dx", "dy", "line_dy"):
            object.__setattr__(self, name, positive(getattr(self, name), f"TemplateGrid.{name}", "unit"))
        for name in ("n_theta", "line_n_theta"):
            object.__setattr__(self, name, integer(getattr(self, name), f"TemplateGrid.{name}", low=4))
        if isinstance(self.piece_lengths, str) or not isinstance(self.piece_lengths, Sequence):
            got = repr(self.piece_lengths)
            raise TypeError(f"TemplateGrid.piece_lengths must be a tuple of lengths [unit], got {got}")
        lengths = tuple(positive(v, "TemplateGrid.piece_lengths", "unit") for v in self.piece_lengths)
        if not lengths or any(b <= a for a, b in zip(lengths[:-1], lengths[1:], strict=True)):
            raise ValueError("piece_lengths must be a non-empty increasing tuple")
        object.__setattr__(self, "piece_lengths", lengths)


@dataclass(frozen=True)
class TemplateSpec:
    """Everything a template set depends on (and its cache key).

    :param robot: the robot.
    :param V: nominal speed magnitude [unit/s], ``> 0``; templates cover ``V`` and ``-V``.
    :param T: control period [s], ``> 0``.
    :param u_max: cap of the LCU values (docs/definitions.md §LCU and CCU).
    :param tol: bisection tolerance of the exact LCU.
    :param n_side: box-boundary controls per side of the exact LCU.
    :param grid: grid spacing.
    """

    robot: Robot
    V: float = 1.0
    T: float = 0.5
    u_max: float = 10.0
    tol: float = 1e-3
    n_side: int = DEFAULT_N_SIDE
    grid: TemplateGrid = field(default_factory=TemplateGrid)

    def __post_init__(self) -> None:
        """Check the values, and refuse a spec of more than :data:`MAX_TEMPLATE_NODES` grid
        nodes before anything is allocated."""
        if not isinstance(self.robot, Robot):
            raise TypeError(f"robot must be a Robot, got {type(self.robot).__name__}")
        if not isinstance(self.grid, TemplateGrid):
            raise TypeError(f"grid must be a TemplateGrid, got {type(self.grid).__name__}")
        for name, unit in (("V", "unit/s"), ("T", "s"), ("u_max", ""), ("tol", "")):
            object.__setattr__(self, name, positive(getattr(self, name), name, unit))
        object.__setattr__(self, "n_side", integer(self.n_side, "n_side", low=1))
        nodes = template_nodes(self.grid, self.reach)
        if nodes > MAX_TEMPLATE_NODES:
            raise ValueError(
                f"LCU templates for V={self.V:g} [unit/s], T={self.T:g} [s], u_max={self.u_max:g} would have "
                f"{nodes:.3g} grid nodes (reach l_c + (1 + u_max) V T = {self.reach:.4g} unit), above "
                f"MAX_TEMPLATE_NODES = {MAX_TEMPLATE_NODES:.3g}: lower V, T or u_max, use a smaller robot "
                "or a coarser grid"
            )

    @classmethod
    def default(cls) -> TemplateSpec:
        """The spec of the shipped templates: ``Robot.default()`` at the default options."""
        return cls(Robot.default())

    @property
    def reach(self) -> float:
        """:func:`reach_radius` of the spec [unit]."""
        return reach_radius(self.robot, self.V, self.T, self.u_max)

    @property
    def key(self) -> str:
        """:func:`template_key` of the spec: the name of its cache file."""
        return template_key(self)


@dataclass(frozen=True)
class TemplateSet:
    """Templates of one robot for one ``(V, T)``; arrays indexed ``[direction]`` with
    direction 0 = forward (``V``), 1 = backward (``-V``).

    Axes (see :func:`axes`): ``line[d, iy, it]`` over ``(y, theta)``; ``left[d, ix, iy, it]``
    and ``right[...]`` over ``(x - X_end, y, theta)``; ``pieces[j][d, ix, iy, it]`` over
    ``(x, y, theta)`` in the piece's frame. Spatial axes are multiples of the spacing
    covering ``[-R, R]`` (and ``L_j/2`` more along a piece); headings are
    ``-pi + k 2 pi / n``.

    ``coarse`` marks the quick stand-in (:data:`COARSE_GRID`) that :func:`load_templates`
    returns with ``missing="coarse"`` while the full templates are not yet built.

    ``packed[d]`` holds the 3-D templates of direction ``d`` back to back (Left End, Right
    End, Pieces; ``left``, ``right`` and ``pieces`` are views into it); ``packed_meta`` rows
    ``(offset, nx, x0, 0)`` locate each. ``lower_bound`` is :func:`lower_bounds`.
    """

    key: str
    V: float
    T: float
    u_max: float
    reach: float
    grid: TemplateGrid
    line: NDArray[np.float32]
    left: NDArray[np.float32]
    right: NDArray[np.float32]
    pieces: tuple[NDArray[np.float32], ...]
    lower_bound: NDArray[np.float64]
    packed: NDArray[np.float32]
    packed_meta: NDArray[np.float64]
    #: True for the coarse stand-in of :func:`load_templates` (``missing="coarse"``).
    coarse: bool = False


def reach_radius(robot: Robot, V: float, T: float, u_max: float) -> float:
    """Farthest distance [unit] a body point can move from the axle centre's start in one
    period under the box at ``u_max``: ``l_c + (1 + u_max) |V| T``."""
    return robot.characteristic_length + (1.0 + u_max) * abs(V) * T


def _half_count(half: float, step: float) -> int:
    """``n = ceil(half / step)`` of :func:`_axis` (its length is ``2 n + 1``)."""
    return int(math.ceil(half / step - 1e-9))


def _axis(half: float, step: float) -> NDArray[np.float64]:
    """Grid ``step * (-n..n)`` with ``n = ceil(half / step)``: covers ``[-half, half]`` and
    puts nodes on multiples of ``step`` from the template origin."""
    n = _half_count(half, step)
    return step * np.arange(-n, n + 1)  # type: ignore[return-value]  # float64; the stubs say floating[Any]


def template_key(spec: TemplateSpec) -> str:
    """Hash of everything the templates depend on (the spec, the format and kernel
    versions): 24 hex digits."""
    desc = {
        "format": FORMAT_VERSION,
        "kernel": KERNEL_VERSION,
        "robot": spec.robot.geometry_key,
        "V": float(spec.V),
        "T": float(spec.T),
        "u_max": float(spec.u_max),
        "tol": float(spec.tol),
        "n_side": int(spec.n_side),
        "grid": asdict(spec.grid),
    }
    return hashlib.sha256(json.dumps(desc, sort_keys=True).encode()).hexdigest()[:24]


def cache_dir() -> Path:
    """Directory of the on-disk template cache (``$CUF_GYM_CACHE`` overrides)."""
    env = os.environ.get("CUF_GYM_CACHE")
    if env:
        return Path(env)
    base = os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache"
    return Path(base) / "cuf_gym" / "templates"


def axes(grid: TemplateGrid, reach: float) -> dict[str, NDArray[np.float64]]:
    """Grid axes: ``line_y``, ``line_theta``, ``y``, ``theta``, ``end_x``, ``piece{j}_x``."""
    out = {
        "line_y": _axis(reach, grid.line_dy),
        "line_theta": -np.pi + 2 * np.pi / grid.line_n_theta * np.arange(grid.line_n_theta),
        "y": _axis(reach, grid.dy),
        "theta": -np.pi + 2 * np.pi / grid.n_theta * np.arange(grid.n_theta),
        "end_x": _axis(reach, grid.dx),
    }
    for j, length in enumerate(grid.piece_lengths):
        out[f"piece{j}_x"] = _axis(length / 2 + reach, grid.dx)
    return out  # type: ignore[return-value]  # float64; the stubs say floating[Any]


def _shapes(grid: TemplateGrid, reach: float) -> dict[str, tuple[int, ...]]:
    """The shape of each template array (the lengths of :func:`axes`, computed without them)."""

    def size(half: float, step: float) -> int:
        return 2 * _half_count(half, step) + 1

    ny, nt = size(reach, grid.dy), grid.n_theta
    shapes: dict[str, tuple[int, ...]] = {"line": (2, size(reach, grid.line_dy), grid.line_n_theta)}
    shapes["left"] = shapes["right"] = (2, size(reach, grid.dx), ny, nt)
    for j, length in enumerate(grid.piece_lengths):
        shapes[f"piece{j}"] = (2, size(length / 2 + reach, grid.dx), ny, nt)
    return shapes


def template_nodes(grid: TemplateGrid, reach: float) -> float:
    """Grid nodes of all the templates of ``grid`` at ``reach`` [unit] (both directions),
    counted without allocating them; ``inf`` beyond the float range."""
    try:
        return float(sum(math.prod(shape) for shape in _shapes(grid, reach).values()))
    except OverflowError:  # an infinite reach, or a count beyond the float range
        return math.inf


def _jobs(grid: TemplateGrid, reach: float) -> Iterator[tuple[str, Workspace, NDArray[np.float64]]]:
    """(name, workspace in the segment frame, grid configurations) for each template."""
    ax = axes(grid, reach)
    th_line, th, ys_line, ys, xs_end = (ax[k] for k in ("line_theta", "theta", "line_y", "y", "end_x"))
    y: NDArray[np.float64]  # 2-D here, 3-D below
    t: NDArray[np.float64]
    y, t = np.meshgrid(ys_line, th_line, indexing="ij")
    yield (
        "line",
        Workspace([[[-_HALF_LINE, 0.0], [_HALF_LINE, 0.0]]]),  # type: ignore[arg-type]
        np.stack([np.zeros(y.size), y.ravel(), t.ravel()], 1),
    )
    ends = {"left": [[0.0, 0.0], [_HALF_LINE, 0.0]], "right": [[-_HALF_LINE, 0.0], [0.0, 0.0]]}
    for name, seg in ends.items():
        x, y, t = np.meshgrid(xs_end, ys, th, indexing="ij")
        yield name, Workspace([seg]), np.stack([x.ravel(), y.ravel(), t.ravel()], 1)  # type: ignore[arg-type]
    for j, length in enumerate(grid.piece_lengths):
        x, y, t = np.meshgrid(ax[f"piece{j}_x"], ys, th, indexing="ij")
        seg = [[-length / 2, 0.0], [length / 2, 0.0]]
        yield f"piece{j}", Workspace([seg]), np.stack([x.ravel(), y.ravel(), t.ravel()], 1)  # type: ignore[arg-type]


def _line_lookup(grid: TemplateGrid) -> tuple[int, int] | None:
    """``(line_dy steps per dy, line headings per heading)`` when the 3-D grids' ``(y,
    theta)`` nodes are nodes of the Line template, else None."""
    ry, rt = grid.dy / grid.line_dy, grid.line_n_theta / grid.n_theta
    if abs(ry - round(ry)) > 1e-9 or abs(rt - round(rt)) > 1e-9:
        return None
    return round(ry), round(rt)


def _plan(
    name: str, spec: TemplateSpec, line3: NDArray[np.float64]
) -> tuple[NDArray[np.bool_], NDArray[np.float64]]:
    """Which nodes of the 3-D template ``name`` need an exact LCU, and the values of the
    others (``(nx, ny, nt)`` each), from the Line template's values ``line3`` at the
    template's ``(y, theta)`` nodes ``(ny, nt)``.

    The template's obstacle ``S`` is a part of the line, so its LCU is at least the
    line's: ``u_max`` where the line's is. During any control of the box at ``u`` every
    body point stays within ``rho(u) = l_c + (1 + u) |V| T`` of the axle centre's start;
    where the chord of that disk on the line, at ``u`` just above the line's value
    (``+ 2 tol``), lies inside ``S``, the robot meets ``S`` exactly when it meets the line
    up to that ``u``, so the value is the line's. Nodes farther than the reach from ``S``
    are ``u_max``."""
    grid, reach, u_max, tol = spec.grid, spec.reach, spec.u_max, spec.tol
    lc, VT = spec.robot.characteristic_length, abs(spec.V) * spec.T
    ax = axes(grid, reach)
    if name == "left":
        xs, a, b = ax["end_x"], 0.0, math.inf
    elif name == "right":
        xs, a, b = ax["end_x"], -math.inf, 0.0
    else:
        half = grid.piece_lengths[int(name[5:])] / 2
        xs, a, b = ax[f"{name}_x"], -half, half
    x = xs[:, None, None]
    y = ax["y"][None, :, None]
    u_line = line3[None]
    rho = lc + (1.0 + u_line + 2.0 * tol) * VT
    h = np.sqrt(np.maximum(rho**2 - y**2, 0.0))
    chord_inside = (rho < np.abs(y)) | ((x - h >= a) & (x + h <= b))
    dist = np.hypot(np.maximum(np.maximum(a - x, x - b), 0.0), y)  # axle centre to S
    shape = (len(xs), len(ax["y"]), grid.n_theta)
    values = np.broadcast_to(u_line, shape).copy()
    values[np.broadcast_to(dist > reach, shape)] = u_max
    todo = ~np.broadcast_to(chord_inside | (u_line >= u_max) | (dist > reach), shape)
    return todo, values


@dataclass(frozen=True)
class _Rows:
    """Exact LCU wanted at the ``todo`` nodes of the configurations ``qs`` (rows of
    ``row`` headings) against the obstacle ``ws`` at nominal speed ``speed``, written into
    ``out``, in chunks of ``rows_per_chunk`` rows."""

    ws: Workspace
    qs: NDArray[np.float64]
    todo: NDArray[np.bool_]
    speed: float
    row: int
    out: NDArray[np.float64]
    rows_per_chunk: int


#: One task of the build: (segment, configurations, todo, speed, row length).
_Chunk = tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.bool_], float, int]


class _Chunks(Sequence[_Chunk]):
    """The chunks of some :class:`_Rows`, built when asked for (an executor may hold
    only those in flight), and where each one's values go (:meth:`target`). Each
    ``_Rows`` takes its rows that have a ``todo`` node in a fixed shuffled order, so that
    the progress bar's rate (and its estimate) is the average one."""

    def __init__(self, jobs: list[_Rows]) -> None:
        self._jobs = jobs
        self._index: list[tuple[int, NDArray[np.intp]]] = []  # (job, node indices) per chunk
        for j, job in enumerate(jobs):
            n_rows = len(job.qs) // job.row
            rows = np.flatnonzero(job.todo.reshape(n_rows, job.row).any(axis=1))
            rows = rows[np.random.default_rng(0).permutation(len(rows))]
            heads = np.arange(job.row)
            for a in range(0, len(rows), job.rows_per_chunk):
                self._index.append((j, (rows[a : a + job.rows_per_chunk, None] * job.row + heads).ravel()))

    def __len__(self) -> int:
        return len(self._index)

    def __getitem__(self, i):  # type: ignore[override]  # ints only
        j, sel = self._index[i]
        job = self._jobs[j]
        seg = np.ascontiguousarray(job.ws.segments[0], dtype=np.float64)
        qs, todo = np.ascontiguousarray(job.qs[sel]), np.ascontiguousarray(job.todo[sel])
        return seg, qs, todo, float(job.speed), job.row

    def target(self, i: int) -> tuple[NDArray[np.float64], NDArray[np.intp]]:
        """The output array of chunk ``i`` and the indices of its nodes there."""
        j, sel = self._index[i]
        return self._jobs[j].out, sel


def _lcu_chunk(spec: TemplateSpec, chunk: _Chunk) -> NDArray[np.float64]:
    """One task of the build: :func:`~cuf_gym.lcu._build_kernels.lcu_rows` (Numba, the
    process's threads) at the chunk's ``todo`` nodes (0 at the others)."""
    seg, qs, todo, speed, row = chunk
    params = np.sort(box_params(int(spec.n_side)))  # by perimeter position: see lcu_cell
    part = np.zeros(len(qs))
    _bk.lcu_rows(
        spec.robot.vertices, seg, qs, todo, float(speed), float(spec.T), spec.robot.wheelbase,
        float(spec.u_max), float(spec.tol), params, row, part,
    )  # fmt: skip
    return part


def _exact_rows(spec: TemplateSpec, jobs: list[_Rows], executor: Executor, bar) -> None:
    """Exact LCU at the ``todo`` nodes of every job, their chunks handed to ``executor``
    together (in this process: one chunk after another, each on all cores; on Ray: one
    task each), each written into its job's ``out`` as it finishes."""
    chunks = _Chunks(jobs)
    for outcome in executor.imap(functools.partial(_lcu_chunk, spec), chunks):
        if outcome.value is None:
            raise RuntimeError(f"LCU template build: a chunk of exact-LCU rows failed: {outcome.error}")
        out, sel = chunks.target(outcome.index)
        keep = outcome.item[2]
        out[sel[keep]] = outcome.value[keep]
        bar.update(int(keep.sum()))


#: Counts of the last :func:`build_templates` of this process: ``exact`` LCU computations
#: and grid ``nodes`` (both directions).
LAST_BUILD: dict[str, int] = {}


def build_templates(
    spec: TemplateSpec, *, chunk: int = 20_000, progress: bool = True, executor: Executor | None = None
) -> dict[str, NDArray[np.float32]]:
    """Compute every template array of ``spec`` (progress bar); arrays indexed
    ``[direction, ...]`` as in :class:`TemplateSet`.

    The Line template first, every node by :func:`~cuf_gym.lcu._build_kernels.lcu_rows`
    (the exact LCU as a minimum over the sampled perturbation rays, seeded along each row
    of headings); then the 3-D templates, where the line's values settle every node that
    :func:`_plan` can (a far node, or one whose reachable part of the line lies inside the
    template's obstacle) and the rest are computed the same way. The exact values come
    in chunks of about ``chunk`` configurations, run by ``executor`` (default: in this
    process, one chunk after another, Numba on all cores; a
    :class:`~cuf_gym.executor.RayExecutor` runs each chunk as a Ray task): the arrays are
    the same, bit for bit, whichever runs them. The progress bar counts exact
    computations: its total is known once the Line template is done."""
    if executor is None:
        executor = LocalExecutor(1)
    grid, reach = spec.grid, spec.reach
    jobs = list(_jobs(grid, reach))
    shapes = _shapes(grid, reach)
    lookup = _line_lookup(grid)
    out: dict[str, NDArray[np.float32]] = {}
    n_line = 2 * len(jobs[0][2])
    rows_line = max(1, chunk // grid.line_n_theta)
    rows_3d = max(1, chunk // grid.n_theta)
    speeds = (spec.V, -spec.V)
    # until the Line template is done, the total is an upper estimate (three quarters of the
    # 3-D nodes, more than the build of any robot tried has needed), then the exact count
    n_3d = 2 * sum(len(q) for _, _, q in jobs[1:])
    with tqdm(total=n_line + (3 * n_3d) // 4, desc="LCU templates", unit="LCU", disable=not progress) as bar:
        name, ws, qs = jobs[0]
        line = np.empty((2, len(qs)))
        every = np.ones(len(qs), bool)
        n_th = grid.line_n_theta
        line_rows = [_Rows(ws, qs, every, v, n_th, line[d], rows_line) for d, v in enumerate(speeds)]
        _exact_rows(spec, line_rows, executor, bar)
        out["line"] = line.astype(np.float32).reshape(shapes["line"])
        line_arr = line.reshape(shapes["line"])
        ax = axes(grid, reach)
        line3 = np.full((2, len(ax["y"]), grid.n_theta), float(spec.u_max))
        if lookup is not None:
            iy = np.rint((ax["y"] - ax["line_y"][0]) / grid.line_dy).astype(int)
            inside = (iy >= 0) & (iy < line_arr.shape[1])
            for d in range(2):
                line3[d][inside] = line_arr[d][iy[inside]][:, :: lookup[1]]
        else:  # the Line template's values at the 3-D grid's (y, theta) nodes
            yy, tt = np.meshgrid(ax["y"], ax["theta"], indexing="ij")
            q3 = np.stack([np.zeros(yy.size), yy.ravel(), tt.ravel()], 1)
            flat = np.empty((2, len(q3)))
            every = np.ones(len(q3), bool)
            q3_rows = [_Rows(ws, q3, every, v, grid.n_theta, flat[d], rows_3d) for d, v in enumerate(speeds)]
            _exact_rows(spec, q3_rows, executor, bar)
            line3 = flat.reshape(2, len(ax["y"]), grid.n_theta)
        line3 = np.where(line3 >= spec.u_max, spec.u_max, line3)
        plans = {(name, d): _plan(name, spec, line3[d]) for name, _, _ in jobs[1:] for d in range(2)}
        bar.total = bar.n + sum(int(todo.sum()) for todo, _ in plans.values())
        bar.refresh()
        LAST_BUILD.update(exact=int(bar.total), nodes=n_line + n_3d)
        values = {name: np.empty((2, len(qs))) for name, _, qs in jobs[1:]}
        rows: list[_Rows] = []
        for name, ws, qs in jobs[1:]:
            for d, speed in enumerate(speeds):
                todo, base = plans[name, d]
                values[name][d] = base.ravel()
                rows.append(_Rows(ws, qs, todo.ravel(), speed, grid.n_theta, values[name][d], rows_3d))
        _exact_rows(spec, rows, executor, bar)
        for name, _, _ in jobs[1:]:
            out[name] = values[name].astype(np.float32).reshape(shapes[name])
    return out


def lower_bounds(arrays: dict, grid: TemplateGrid, reach: float) -> NDArray[np.float64]:
    """``lb[d, b]``: a lower bound of every value that a template of direction ``d`` can
    return (interpolated or conservative) at a configuration whose distance to the
    template's obstacle is at least ``b * LOWER_BOUND_STEP``.

    An interpolated value is a convex combination of the values at the corners of its grid
    cell, whose distances differ from the configuration's by at most the cell diagonal,
    so ``lb`` is the minimum over nodes farther than ``b * step - diagonal``. Used to stop
    the minimum over segments (5.3) early."""
    ax = axes(grid, reach)
    n_bins = int(math.ceil(reach / LOWER_BOUND_STEP)) + 1
    thresholds = LOWER_BOUND_STEP * np.arange(n_bins)
    diag = math.hypot(grid.dx, grid.dy)
    x, y = np.meshgrid(ax["end_x"], ax["y"], indexing="ij")
    nodes = [  # (distance of each spatial node to the obstacle, values, cell diagonal)
        (np.abs(ax["line_y"]), arrays["line"], grid.line_dy),
        (np.where(x >= 0, np.abs(y), np.hypot(x, y)), arrays["left"], diag),  # half-line x >= 0
        (np.where(x <= 0, np.abs(y), np.hypot(x, y)), arrays["right"], diag),  # half-line x <= 0
    ]
    for j, length in enumerate(grid.piece_lengths):
        x, y = np.meshgrid(ax[f"piece{j}_x"], ax["y"], indexing="ij")
        nodes.append((np.hypot(np.maximum(np.abs(x) - length / 2, 0), y), arrays[f"piece{j}"], diag))
    out = np.full((2, n_bins), np.inf)
    for dist, values, cell in nodes:
        order = np.argsort(-dist.ravel())  # farthest first: running minimum = suffix minimum
        far = -dist.ravel()[order]
        count = np.searchsorted(far, -(thresholds - cell), side="right")  # nodes at >= t - cell
        for d in range(2):
            suffix = np.minimum.accumulate(values[d].min(axis=-1).ravel()[order])
            bound = np.where(count > 0, suffix[np.maximum(count - 1, 0)], np.inf)
            out[d] = np.minimum(out[d], bound)
    return out


def values_hash(arrays: Mapping[str, np.ndarray]) -> str:
    """SHA-256 hex digest of the entries of a template file: the name, dtype, shape and
    values of each, in name order, the :data:`HASH_ENTRY` itself left out. It depends on the
    values only, not on the zip's compression, order or timestamps."""
    digest = hashlib.sha256()
    for name in sorted(arrays):
        if name == HASH_ENTRY:
            continue
        arr = np.ascontiguousarray(arrays[name])
        digest.update(f"{name}\0{arr.dtype.str}\0{arr.shape}\0".encode())
        digest.update(arr.tobytes())
    return digest.hexdigest()


@functools.lru_cache(maxsize=16)
def _file_values_hash(path: Path, mtime_ns: int, size: int) -> str:
    """:func:`values_hash` of the file at ``path`` (memoised by its modification time and size)."""
    return values_hash(_read(path))


def shipped_templates_hash() -> str:
    """SHA-256 hex digest of the values of the shipped template files (the ``.npz`` under
    ``cuf_gym/lcu/data``): each file's name and :func:`values_hash`, in name order. Stable
    across rewrites of the files that keep their values (compression, zip metadata)."""
    digest = hashlib.sha256()
    for path in sorted(_SHIPPED_DIR.glob("*.npz")):
        stat = path.stat()
        digest.update(f"{path.name}\0{_file_values_hash(path, stat.st_mtime_ns, stat.st_size)}\n".encode())
    return digest.hexdigest()


def _validate(arrays, key: str, grid: TemplateGrid, reach: float, u_max: float) -> str | None:
    """Why a loaded file cannot be used, or None."""
    if str(arrays.get("key", "")) != key:
        return "it was built for another robot, speed, period or grid"
    for name, shape in _shapes(grid, reach).items():
        arr = arrays.get(name)
        if arr is None:
            return f"array {name!r} is missing"
        if arr.shape != shape:
            return f"array {name!r} has shape {arr.shape}, expected {shape}"
        if not np.all(np.isfinite(arr)) or arr.min() < 0 or arr.max() > u_max * (1 + 1e-6):
            return f"array {name!r} has values outside [0, u_max]"
    stored = arrays.get(HASH_ENTRY)
    if stored is None:
        return f"it has no {HASH_ENTRY!r} entry (written before value hashes were stored)"
    if str(stored) != values_hash(arrays):
        return f"its values do not match the {HASH_ENTRY!r} stored with them (the file was altered)"
    return None


def _read(path: Path) -> dict:
    with np.load(path, allow_pickle=False) as data:
        return {k: data[k] for k in data.files}


def _write_atomic(path: Path, arrays: dict) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.stem}.", suffix=".tmp")
    os.close(fd)
    try:
        os.chmod(tmp, 0o644)
        with open(tmp, "wb") as fh:
            np.savez_compressed(fh, **arrays)
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def load_templates(
    spec: TemplateSpec,
    *,
    cache: Path | str | None = None,
    progress: bool = True,
    reuse: bool = True,
    missing: str = "build",
    executor: Executor | None = None,
) -> TemplateSet:
    """Templates of ``spec`` from the shipped data, the cache, or a fresh build (then cached).

    :param cache: cache directory (default :func:`cache_dir`). A corrupt or mismatched
        cache file is rebuilt with a warning. Before a build the folder is created and
        checked for writing (``ValueError`` if it cannot be), and the build holds a file
        lock, so that a second process waits for the first one's file instead of building.
    :param progress: show a progress bar while building.
    :param reuse: return the set already loaded in this process for the same key and
        cache directory instead of reading the file again.
    :param missing: what to do when the templates are neither shipped nor cached:
        ``"build"`` builds them now (all cores, about a minute at the default grid on two
        cores); ``"coarse"`` returns at once (seconds) the templates of :func:`coarse_spec`,
        flagged ``coarse=True`` and announced by a warning, and starts the full build in a
        background process (:func:`start_background_build`; ``cuf-gym templates --robot
        FILE`` builds them in the foreground), so that a later load finds them.
    :param executor: what runs a build's chunks (:func:`build_templates`; default: this
        process, on all cores).
    """
    if missing not in ("build", "coarse"):
        raise ValueError(f"missing must be 'build' or 'coarse', got {missing!r}")
    directory = Path(cache) if cache is not None else cache_dir()
    memo_key = (spec.key, str(directory))
    if reuse and memo_key in _MEMO:
        return _MEMO[memo_key]
    arrays = _first_valid(spec, [_SHIPPED_DIR / f"{spec.key}.npz", directory / f"{spec.key}.npz"])
    if arrays is None and missing == "coarse" and spec.grid != COARSE_GRID:
        quick = coarse_spec(spec)
        started = start_background_build(spec, directory)
        warnings.warn(
            f"LCU templates for this robot (key {spec.key}) are not built yet: using COARSE templates "
            f"(grid {quick.grid}; queried conservatively: far below the exact LCU near walls) while "
            + ("a background process builds the full ones" if started else "the full ones are built")
            + f" into {directory}; `cuf-gym templates --robot FILE` builds them in the foreground",
            stacklevel=2,
        )
        coarse_set = load_templates(quick, cache=directory, progress=False, reuse=reuse)
        return replace(coarse_set, coarse=True)
    if arrays is None:
        arrays = _build_once(spec, directory, progress, executor)
    _MEMO[memo_key] = _assemble(spec, arrays)
    return _MEMO[memo_key]


#: Grid of the quick stand-in templates (:func:`coarse_spec`): 1 unit in x and y, 16
#: headings (Line: 0.25 unit, 32 headings); a few seconds to build.
COARSE_GRID = TemplateGrid(dx=1.0, dy=1.0, n_theta=16, line_dy=0.25, line_n_theta=32)


def coarse_spec(spec: TemplateSpec) -> TemplateSpec:
    """``spec`` on :data:`COARSE_GRID` (same robot, speed, period and LCU options)."""
    return replace(spec, grid=replace(COARSE_GRID, piece_lengths=spec.grid.piece_lengths))


def spec_to_dict(spec: TemplateSpec) -> dict:
    """JSON-ready description of ``spec`` (inverse: :func:`spec_from_dict`)."""
    return {
        "robot": spec.robot.to_dict(),
        "V": spec.V,
        "T": spec.T,
        "u_max": spec.u_max,
        "tol": spec.tol,
        "n_side": spec.n_side,
        "grid": {**asdict(spec.grid), "piece_lengths": list(spec.grid.piece_lengths)},
    }


def spec_from_dict(data: dict) -> TemplateSpec:
    """Inverse of :func:`spec_to_dict`."""
    grid = dict(data["grid"])
    grid["piece_lengths"] = tuple(grid["piece_lengths"])
    fields = {k: data[k] for k in ("V", "T", "u_max", "tol", "n_side")}
    return TemplateSpec(Robot.from_dict(data["robot"]), grid=TemplateGrid(**grid), **fields)


#: Background builds started by this process, by (key, cache directory).
_BACKGROUND: dict[tuple[str, str], subprocess.Popen] = {}


def start_background_build(spec: TemplateSpec, cache: Path | str | None = None) -> bool:
    """Start building the templates of ``spec`` in a detached background process (all
    cores, its output in ``<cache>/<key>.log``) unless this process already started one
    or another process holds the build lock. Returns whether a process was started."""
    directory = Path(cache) if cache is not None else cache_dir()
    memo_key = (spec.key, str(directory))
    if memo_key in _BACKGROUND:
        return False
    _writable(directory)
    path = directory / f"{spec.key}.npz"
    try:
        with FileLock(f"{path}.lock", timeout=0):
            pass
    except Timeout:
        return False  # another process is building them
    code = (
        "import sys; from cuf_gym.lcu.templates import _build_from_json; "
        "_build_from_json(sys.argv[1], sys.argv[2])"
    )
    with open(directory / f"{spec.key}.log", "w") as log:
        _BACKGROUND[memo_key] = subprocess.Popen(
            [sys.executable, "-c", code, json.dumps(spec_to_dict(spec)), str(directory)],
            stdin=subprocess.DEVNULL,
            stdout=log,
            stderr=log,
            start_new_session=True,
        )
    return True


def _build_from_json(spec_json: str, cache: str) -> None:
    """Entry point of :func:`start_background_build`'s process."""
    spec = spec_from_dict(json.loads(spec_json))
    load_templates(spec, cache=cache, progress=False)
    print(f"built {Path(cache) / (spec.key + '.npz')}")


def _first_valid(spec: TemplateSpec, paths: list[Path], warn: bool = True) -> dict | None:
    """The arrays of the first of ``paths`` that exists and passes validation; a file that
    does not is reported with a warning (``warn``)."""
    for path in paths:
        if not path.exists():
            continue
        try:
            candidate = _read(path)
            problem = _validate(candidate, spec.key, spec.grid, spec.reach, spec.u_max)
        except Exception as exc:  # unreadable: truncated zip, bad header, ...
            problem = f"it cannot be read ({type(exc).__name__}: {exc})"
        if problem is None:
            return candidate
        if warn:
            warnings.warn(f"LCU template file {path} is unusable ({problem}); rebuilding", stacklevel=3)
    return None


def _writable(directory: Path) -> None:
    """Create ``directory`` and check that a file can be written there, else a one-line
    ``ValueError`` (before a build that would otherwise be lost)."""
    try:
        directory.mkdir(parents=True, exist_ok=True)
        fd, probe = tempfile.mkstemp(dir=directory, prefix=".probe.", suffix=".tmp")
        os.close(fd)
        os.unlink(probe)
    except OSError as exc:
        raise ValueError(
            f"LCU template cache folder {directory} cannot be created or written "
            f"({type(exc).__name__}: {exc.strerror or exc}); "
            "set CUF_GYM_CACHE or pass cache= a writable folder"
        ) from exc


def _build_once(
    spec: TemplateSpec, directory: Path, progress: bool, executor: Executor | None = None
) -> dict:
    """Build and cache the arrays of ``spec`` under a file lock; a process that waited for
    the lock uses the file that the holder wrote."""
    _writable(directory)
    path = directory / f"{spec.key}.npz"
    with FileLock(f"{path}.lock"):
        arrays = _first_valid(spec, [path], warn=False)  # built while this process waited
        if arrays is None:
            arrays = build_templates(spec, progress=progress, executor=executor)
            arrays["key"] = np.array(spec.key)
            arrays[HASH_ENTRY] = np.array(values_hash(arrays))
            _write_atomic(path, arrays)
    return arrays


def _assemble(spec: TemplateSpec, arrays: dict) -> TemplateSet:
    """The read-only :class:`TemplateSet` of validated ``arrays``: the 3-D templates packed
    back to back per direction, and the lower bounds."""
    grid, reach = spec.grid, spec.reach
    n_pieces = len(grid.piece_lengths)
    names3 = ["left", "right", *(f"piece{j}" for j in range(n_pieces))]
    sizes = [arrays[n][0].size for n in names3]
    offsets = np.concatenate([[0], np.cumsum(sizes)])
    packed = np.empty((2, offsets[-1]), dtype=np.float32)
    views = {}
    for name, a, b in zip(names3, offsets[:-1], offsets[1:], strict=True):
        packed[:, a:b] = np.asarray(arrays[name], dtype=np.float32).reshape(2, -1)
        views[name] = packed[:, a:b].reshape(arrays[name].shape)
    ax = axes(grid, reach)
    x0s = [ax["end_x"][0]] * 2 + [ax[f"piece{j}_x"][0] for j in range(n_pieces)]
    meta = np.array(
        [[a, arrays[n].shape[1], x0, 0.0] for n, a, x0 in zip(names3, offsets[:-1], x0s, strict=True)]
    )
    packed.setflags(write=False)
    line = np.ascontiguousarray(arrays["line"], dtype=np.float32)
    line.setflags(write=False)
    return TemplateSet(
        key=spec.key,
        V=float(spec.V),
        T=float(spec.T),
        u_max=float(spec.u_max),
        reach=reach,
        grid=grid,
        line=line,
        left=views["left"],
        right=views["right"],
        pieces=tuple(views[f"piece{j}"] for j in range(n_pieces)),
        lower_bound=lower_bounds(arrays, grid, reach),
        packed=packed,
        packed_meta=meta,
    )
