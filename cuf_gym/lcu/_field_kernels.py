"""Compiled (Numba) evaluation of the estimated LCU field from templates.

Layout of the arrays (built by :class:`cuf_gym.lcu.field.LCUField`):

* ``seg`` ``(N, 9)``: per segment ``mid_x, mid_y, t_x, t_y, length, phi, kind, n_pieces,
  covered`` with ``t`` the unit direction ``P -> Q`` and ``phi`` its angle; ``kind`` is
  ``-1`` for a long segment (Line/End rule (5.1)) or the index ``j`` of the Piece template
  used to cover a short one; ``n_pieces`` pieces of length ``L_j`` centred at
  ``centres[start:]`` whose minimum is the value, or ``-2``: two pieces that each hold the
  segment, whose maximum is the value; ``covered`` the length of the interval the pieces
  cover (centred on the segment), from which distances to the templates' obstacle count.
* ``starts`` ``(N,)`` index of the segment's first piece centre in ``centres``.
* ``tpl3`` flat float32 array of all 3-D templates for one direction, ``meta3`` ``(P, 4)``
  rows ``offset, nx, x0`` (and unused) per 3-D template: row 0 Left End, row 1 Right End,
  rows 2.. Pieces; all 3-D templates share ``ny, y0 = -R, dy, n_theta``.
* ``line`` the Line template ``(ny_line, n_theta_line)`` float32, flattened (C order).
* ``grid`` float64 ``(GRID_SIZE,)`` built by :func:`grid_vector`, read through the named
  indices ``G_*`` below: ``y0`` and ``line_y0`` are the first grid ``y`` of the 3-D and
  Line templates, ``reach`` the distance beyond which a segment cannot matter.
* ``verts`` ``(M, 2)`` the robot polygon (body frame): a pose that overlaps a segment gets
  exactly 0, as the exact LCU does, instead of an interpolated value.
* ``lb`` ``(n_bins,)``: a lower bound of every template value at distance ``>= b lb_step``
  from the template's obstacle (:func:`cuf_gym.lcu.templates.lower_bounds`).
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
from numba import njit

from .._jit import kernel
from ..geometry._kernels import poly_seg_overlap

TWO_PI = 2.0 * math.pi

# Indices of the ``grid`` vector (compile-time constants in the kernels).
G_Y0 = 0  #: first grid y of the 3-D templates [unit]
G_DX = 1  #: x spacing of the 3-D templates [unit]
G_DY = 2  #: y spacing of the 3-D templates [unit]
G_N_THETA = 3  #: headings per turn of the 3-D templates
G_LINE_DY = 4  #: y spacing of the Line template [unit]
G_LINE_N_THETA = 5  #: headings per turn of the Line template
G_U_MAX = 6  #: cap of the values
G_CONSERVATIVE = 7  #: > 0: the minimum of the cell's corners instead of interpolation
G_LINE_Y0 = 8  #: first grid y of the Line template [unit]
G_REACH = 9  #: distance beyond which a segment cannot matter [unit]
G_LB_STEP = 10  #: distance bin of the lower bounds [unit]
G_LC = 11  #: the robot's characteristic length [unit]
G_CX = 12  #: centre x of the robot's bounding circle (body frame) [unit]
G_CY = 13  #: centre y of the robot's bounding circle (body frame) [unit]
G_CR = 14  #: radius of the robot's bounding circle [unit]
G_LINE_NY = 15  #: rows (y) of the Line template
GRID_SIZE = 16


def grid_vector(
    *,
    y0: float,
    dx: float,
    dy: float,
    n_theta: int,
    line_dy: float,
    line_n_theta: int,
    u_max: float,
    conservative: bool,
    line_y0: float,
    reach: float,
    lb_step: float,
    lc: float,
    circle: tuple[float, float, float],
    line_ny: int,
) -> np.ndarray:
    """The ``grid`` vector of the kernels, each entry at its ``G_*`` index; ``circle`` is
    :func:`bounding_circle`."""
    out = np.empty(GRID_SIZE)
    out[G_Y0], out[G_DX], out[G_DY], out[G_N_THETA] = y0, dx, dy, n_theta
    out[G_LINE_DY], out[G_LINE_N_THETA], out[G_U_MAX] = line_dy, line_n_theta, u_max
    out[G_CONSERVATIVE], out[G_LINE_Y0], out[G_REACH] = float(conservative), line_y0, reach
    out[G_LB_STEP], out[G_LC] = lb_step, lc
    out[G_CX], out[G_CY], out[G_CR] = circle
    out[G_LINE_NY] = line_ny
    return out


def bounding_circle(verts: np.ndarray) -> tuple[float, float, float]:
    """Centre (body frame) and radius of a circle that holds the robot polygon ``verts``
    ``(M, 2)``, 1e-3 unit wider: the centre of its bounding box and the farthest vertex from
    it [unit]."""
    v = np.asarray(verts, dtype=np.float64)
    cx = 0.5 * (v[:, 0].max() + v[:, 0].min())
    cy = 0.5 * (v[:, 1].max() + v[:, 1].min())
    r = max(math.hypot(px - cx, py - cy) for px, py in v.tolist())
    return float(cx), float(cy), r + 1e-3


@kernel(inline=True)
def _theta_index(th, n):
    f = (th + math.pi) / TWO_PI * n
    f = f - n * math.floor(f / n)
    i0 = int(f)
    if i0 >= n:
        i0 = n - 1
    i1 = i0 + 1
    if i1 == n:
        i1 = 0
    return i0, i1, f - i0


# ------------------------------------------------------------------ template cells
# A *cell* is what one template lookup of a segment needs at one position (segment frame),
# for any heading: its kind, ``base`` (3-D: flat index of the cell's corner (i, j) at
# heading index 0; Line: the row j0), its row ``j`` and the weights ``wx, wy`` within it. Computed
# once per position, it serves every heading of a search.
CELL_OUT = 0  #: outside the template: the value is u_max
CELL_3D = 1  #: a cell of a 3-D template
CELL_LINE = 2  #: a row pair of the Line template


@kernel(inline=True)
def _cell3(meta3, t, grid, ny, x, y):
    """Cell of 3-D template ``t`` at ``(x, y)`` in its own frame: ``(kind, base, j, wx, wy)``."""
    nt = int(grid[G_N_THETA])
    off = int(meta3[t, 0])
    nx = int(meta3[t, 1])
    fx = (x - meta3[t, 2]) / grid[G_DX]
    fy = (y - grid[G_Y0]) / grid[G_DY]
    if fx < 0.0 or fx > nx - 1 or fy < 0.0 or fy > ny - 1:
        return CELL_OUT, 0, 0, 0.0, 0.0
    i = min(int(fx), nx - 2)
    j = min(int(fy), ny - 2)
    return CELL_3D, off + i * (ny * nt) + j * nt, j, fx - i, fy - j


@kernel(inline=True)
def _cell_line(grid, y):
    """Cell of the Line template at ``y``: ``(kind, j0, j0, 0, wy)``."""
    n_line = int(grid[G_LINE_NY])
    fy = (y - grid[G_LINE_Y0]) / grid[G_LINE_DY]
    if fy < 0.0 or fy > n_line - 1:
        return CELL_OUT, 0, 0, 0.0, 0.0
    j0 = min(int(fy), n_line - 2)
    return CELL_LINE, j0, j0, 0.0, fy - j0


# Zero-aware interpolation. The LCU is clamped at 0 where the nominal motion itself
# collides, so linear interpolation between a 0 node and a positive one over-estimates
# the LCU near its zero level (the worst errors of the field, benchmarks/perf_templates.py).
# Along heading and y, a 0 node next to a positive node ``b`` is replaced by the linear
# extrapolation ``2 b - c`` of the positive side (``c`` the node beyond ``b``) where that
# is negative, and the interpolated value is clamped at 0: it only ever lowers a value.
@kernel(inline=True)
def _zero_aware(v0, v1, before, after):
    """Nodes ``v0, v1`` of a linear interpolation with a 0 node replaced by the negative
    extrapolation of its positive neighbour; ``before`` is the node ahead of ``v0``,
    ``after`` the node past ``v1`` (``nan`` where there is none)."""
    if v0 == 0.0 and v1 > 0.0:
        e = 2.0 * v1 - after
        if e < 0.0:
            v0 = e
    elif v1 == 0.0 and v0 > 0.0:
        e = 2.0 * v0 - before
        if e < 0.0:
            v1 = e
    return v0, v1


# Convexity-aware interpolation. Where the four nodes ``vm, v0, v1, vp`` around a cell
# are convex on both sides (both second differences positive), a convex function lies
# between the chord ``v0 -> v1`` (above it) and the larger of the two one-sided linear
# extrapolations of ``vm -> v0`` and ``vp -> v1`` (below it), which is exact for a kink
# inside the cell. The LCU is mostly convex near obstacles, with kinks where the limiting
# contact changes, so the chord over-estimates there; the value is taken at the fraction
# :data:`KINK_BLEND` of the way from the chord to that extrapolation (or to 0, the LCU's
# lower bound, where the extrapolation is negative). It only ever lowers a value.
#: Share of the way from the chord to the one-sided extrapolation (0: linear, 1: the
#: extrapolation, a lower bound of a convex function): the midpoint of the bracket.
KINK_BLEND = 0.5


@kernel(inline=True)
def _interp4(vm, v0, v1, vp, w):
    """Zero- and convexity-aware interpolation between nodes ``v0, v1`` (weight ``w`` on
    ``v1``), ``vm`` the node ahead of ``v0`` and ``vp`` the node past ``v1`` (``nan``
    where there is none, which leaves it linear): the value and its slope per unit ``w``."""
    v0, v1 = _zero_aware(v0, v1, vm, vp)
    v = v0 + (v1 - v0) * w
    s = v1 - v0
    if vm - 2.0 * v0 + v1 > 0.0 and v0 - 2.0 * v1 + vp > 0.0:
        lv = v0 + (v0 - vm) * w
        rv = v1 + (v1 - vp) * (1.0 - w)
        if lv >= rv:
            m, ms = lv, v0 - vm
        else:
            m, ms = rv, vp - v1
        if m < 0.0:  # the LCU is >= 0: so is its lower bound
            m, ms = 0.0, 0.0
        if m < v:
            v += KINK_BLEND * (m - v)
            s += KINK_BLEND * (ms - s)
    return v, s


@kernel(inline=True)
def _heading4(tpl, col, k0, k1, wt, km, kp):
    """:func:`_interp4` in heading of the flat template ``tpl`` at ``col + k0`` and ``col +
    k1`` (weight ``wt`` on ``k1``); ``km, kp`` the heading indices ahead of ``k0`` and
    past ``k1``."""
    v, _ = _interp4(tpl[col + km], tpl[col + k0], tpl[col + k1], tpl[col + kp], wt)
    return v


@kernel(inline=True)
def _plain_lerp(tpl, col, k0, k1, wt):
    """Linear interpolation in heading of ``tpl`` at ``col + k0`` and ``col + k1``."""
    v0 = tpl[col + k0]
    return v0 + (tpl[col + k1] - v0) * wt


@kernel
def _column(tpl, col, stride, j, ny, k0, k1, wt, km, kp, wy):
    """Value and slope per unit ``wy`` of a column of a template at rows ``j, j + 1``
    (``col`` the flat index of row ``j``, rows ``stride`` apart, ``ny`` rows) and weight
    ``wy`` on row ``j + 1``: :func:`_heading4` at rows ``j, j + 1`` and linear in heading
    at rows ``j - 1`` and ``j + 2`` (only the y rule's outer nodes: reading them by
    :func:`_heading4` too costs 15 % more per value, for the same mean error and larger
    worst over-estimates on the benchmark's draws), then :func:`_interp4` in y."""
    a0 = _heading4(tpl, col, k0, k1, wt, km, kp)
    a1 = _heading4(tpl, col + stride, k0, k1, wt, km, kp)
    am = _plain_lerp(tpl, col - stride, k0, k1, wt) if j >= 1 else math.nan
    ap = _plain_lerp(tpl, col + 2 * stride, k0, k1, wt) if j + 2 < ny else math.nan
    return _interp4(am, a0, a1, ap, wy)


@kernel(inline=True)
def _heading_nodes(grid, th):
    """Heading nodes of the 3-D templates at heading ``th`` (template frame): ``k0, k1``,
    the weight ``wt`` on ``k1``, and ``km, kp`` the nodes ahead of ``k0`` and past ``k1``
    (the same for every cell of one segment at one heading)."""
    nt = int(grid[G_N_THETA])
    k0, k1, wt = _theta_index(th, nt)
    km = k0 - 1 if k0 > 0 else nt - 1
    kp = k1 + 1 if k1 < nt - 1 else 0
    return k0, k1, wt, km, kp


@kernel(inline=True)
def _value3(tpl3, grid, ny, base, j, wx, wy, th):
    """3-D template value at a :func:`_cell3` cell (row ``j``) and heading ``th`` (template
    frame): value, d/dx, d/dy (:func:`_value3_nodes`)."""
    k0, k1, wt, km, kp = _heading_nodes(grid, th)
    return _value3_nodes(tpl3, grid, ny, base, j, wx, wy, k0, k1, wt, km, kp)


@kernel(inline=True)
def _value3_nodes(tpl3, grid, ny, base, j, wx, wy, k0, k1, wt, km, kp):
    """3-D template value at a :func:`_cell3` cell (row ``j``) between the heading nodes
    of :func:`_heading_nodes`: value, d/dx, d/dy (zero- and convexity-aware in heading,
    then in y, then linear in x; :func:`_column`)."""
    nt = int(grid[G_N_THETA])
    sx = ny * nt
    if grid[G_CONSERVATIVE] > 0.0:
        v = math.inf
        for c in (base, base + nt, base + sx, base + sx + nt):
            v = min(v, min(tpl3[c + k0], tpl3[c + k1]))
        a00 = _plain_lerp(tpl3, base, k0, k1, wt)
        a01 = _plain_lerp(tpl3, base + nt, k0, k1, wt)
        a10 = _plain_lerp(tpl3, base + sx, k0, k1, wt)
        a11 = _plain_lerp(tpl3, base + sx + nt, k0, k1, wt)
        ddx = ((a10 - a00) * (1 - wy) + (a11 - a01) * wy) / grid[G_DX]
        ddy = ((a01 - a00) * (1 - wx) + (a11 - a10) * wx) / grid[G_DY]
        return v, ddx, ddy
    c0, s0 = _column(tpl3, base, nt, j, ny, k0, k1, wt, km, kp, wy)
    c1, s1 = _column(tpl3, base + sx, nt, j, ny, k0, k1, wt, km, kp, wy)
    v = c0 + (c1 - c0) * wx
    if v <= 0.0:  # clamped: flat
        return 0.0, 0.0, 0.0
    return v, (c1 - c0) / grid[G_DX], (s0 * (1 - wx) + s1 * wx) / grid[G_DY]


@kernel(inline=True)
def _value_line(line, grid, j0, wy, th):
    """Line template value at a :func:`_cell_line` cell and heading ``th``: value, d/dy
    (zero- and convexity-aware in heading, then in y; :func:`_column`)."""
    nt = int(grid[G_LINE_N_THETA])
    ny = int(grid[G_LINE_NY])
    i0, i1, wt = _theta_index(th, nt)
    col = j0 * nt
    if grid[G_CONSERVATIVE] > 0.0:
        a = _plain_lerp(line, col, i0, i1, wt)
        b = _plain_lerp(line, col + nt, i0, i1, wt)
        v = min(min(line[col + i0], line[col + i1]), min(line[col + nt + i0], line[col + nt + i1]))
        return v, (b - a) / grid[G_LINE_DY]
    im = i0 - 1 if i0 > 0 else nt - 1
    ip = i1 + 1 if i1 < nt - 1 else 0
    v, s = _column(line, col, nt, j0, ny, i0, i1, wt, im, ip, wy)
    if v <= 0.0:  # clamped: flat
        return 0.0, 0.0
    return v, s / grid[G_LINE_DY]


@kernel(inline=True)
def _cell_value(tpl3, line, grid, ny, ci, cf, c, th):
    """Value and gradient (template frame) of cell ``c`` of the scratch ``ci, cf`` at
    heading ``th``."""
    kind = ci[c, 0]
    if kind == CELL_3D:
        return _value3(tpl3, grid, ny, ci[c, 1], ci[c, 2], cf[c, 0], cf[c, 1], th)
    if kind == CELL_LINE:
        v, gy = _value_line(line, grid, ci[c, 1], cf[c, 1], th)
        return v, 0.0, gy
    return grid[G_U_MAX], 0.0, 0.0


# ------------------------------------------------------------------ one position
@kernel
def near_segments(seg, grid, x, y, idx, xs, ys, ds):
    """Segments within reach of ``(x, y)``: their indices, the position in each segment's
    frame and the distance to its templates' obstacle (``covered``, at most the distance to
    the segment), sorted by distance (insertion sort: a few tens at most)
    into the scratch arrays; returns their number."""
    reach = grid[G_REACH]
    n = 0
    for k in range(seg.shape[0]):
        ex = x - seg[k, 0]
        ey = y - seg[k, 1]
        tx = seg[k, 2]
        ty = seg[k, 3]
        a = ex * tx + ey * ty
        b = -ex * ty + ey * tx
        ax = abs(a) - 0.5 * seg[k, 8]
        d = abs(b) if ax <= 0.0 else math.sqrt(ax * ax + b * b)
        if d > reach:
            continue
        j = n
        while j > 0 and ds[j - 1] > d:
            idx[j] = idx[j - 1]
            xs[j] = xs[j - 1]
            ys[j] = ys[j - 1]
            ds[j] = ds[j - 1]
            j -= 1
        idx[j] = k
        xs[j] = a
        ys[j] = b
        ds[j] = d
        n += 1
    return n


@njit(cache=True)
def _scratch(seg, centres, verts):
    """Scratch of one position: near segments ``idx, xs, ys, ds`` (:func:`near_segments`),
    per near segment its first cell and cell count ``si``, the cells ``ci`` (kind, base, row)
    and ``cf`` (wx, wy), ``poly`` for the overlap test, and ``rank``: per segment of the map
    its index in the near list (-1: not near; filled by :func:`_max_over_heading` where it
    remembers segments)."""
    n_seg = seg.shape[0]
    n_cells = centres.shape[0] + 2 * n_seg
    return (np.empty(n_seg, dtype=np.int64), np.empty(n_seg), np.empty(n_seg), np.empty(n_seg),
            np.empty((n_seg, 2), dtype=np.int64), np.empty((n_cells, 3), dtype=np.int64),
            np.empty((n_cells, 2)), np.empty_like(verts), np.empty(n_seg, dtype=np.int64))  # fmt: skip


@kernel(inline=True)
def _put(ci, cf, c, cell):
    ci[c, 0] = cell[0]
    ci[c, 1] = cell[1]
    ci[c, 2] = cell[2]
    cf[c, 0] = cell[3]
    cf[c, 1] = cell[4]


@kernel
def _position(seg, starts, centres, meta3, grid, ny, x, y, sc):
    """Fill the scratch ``sc`` (:func:`_scratch`) for position ``(x, y)``: the near
    segments in distance order and their cells: a long segment has its Left and Right End
    cells, each continued by the Line template beyond the End templates'
    window (5.1); a short one a cell per piece. Returns the number of near segments."""
    idx, xs, ys, ds, si, ci, cf, _, _ = sc
    n = near_segments(seg, grid, x, y, idx, xs, ys, ds)
    window = -meta3[0, 2]  # End templates span [-window, window] >= [-reach, reach]
    c = 0
    for i in range(n):
        k = idx[i]
        si[i, 0] = c
        kind = int(seg[k, 6])
        if kind < 0:
            half = 0.5 * seg[k, 4]
            xl = xs[i] + half
            if xl < -window:
                _put(ci, cf, c, (CELL_OUT, 0, 0, 0.0, 0.0))
            elif xl > window:
                _put(ci, cf, c, _cell_line(grid, ys[i]))
            else:
                _put(ci, cf, c, _cell3(meta3, 0, grid, ny, xl, ys[i]))
            xr = xs[i] - half
            if xr > window:
                _put(ci, cf, c + 1, (CELL_OUT, 0, 0, 0.0, 0.0))
            elif xr < -window:
                _put(ci, cf, c + 1, _cell_line(grid, ys[i]))
            else:
                _put(ci, cf, c + 1, _cell3(meta3, 1, grid, ny, xr, ys[i]))
            c += 2
        else:
            s0 = starts[k]
            for p in range(abs(int(seg[k, 7]))):
                _put(ci, cf, c, _cell3(meta3, 2 + kind, grid, ny, xs[i] - centres[s0 + p], ys[i]))
                c += 1
        si[i, 1] = c - si[i, 0]
    return n


@kernel
def _min_at(seg, tpl3, line, grid, ny, lb, n, sc, th, cut, first):
    """Minimum over the near segments (5.3) at heading ``th`` (no overlap test), the
    world-frame gradient of the first minimizing segment by distance and that segment's
    index in the near list. Segments are visited by increasing distance and the loop stops
    once the lower bound ``lb`` of the template values at that distance cannot beat the
    running minimum; it also stops as soon as the running minimum is ``<= cut`` and returns
    it (the value is then ``<= cut`` too: a search over heading only needs to know that a
    heading does not beat ``cut``), with the index of the segment that reached it. With
    ``cut = -inf``, the exact minimum.

    ``first`` (an index in the near list, or -1) is visited before the others, e.g. a
    segment that decided a nearby heading of a search: it only speeds the loop, whose
    value is the same for any ``first`` (a minimum over the same segments); the gradient is
    then that of the first minimizing segment in the order visited."""
    idx, _, _, ds, si, ci, cf, _, _ = sc
    best = grid[G_U_MAX]
    gx = 0.0
    gy = 0.0
    arg = -1
    if best <= cut:
        return best, gx, gy, arg
    step = grid[G_LB_STEP]
    nb = lb.shape[0]
    for t in range(-1, n):
        if t < 0:  # the hinted segment first
            if first < 0:
                continue
            i = first
        else:
            i = t
            if i == first:
                continue
            b = int(ds[i] / step)
            if lb[b if b < nb else nb - 1] >= best:
                break
        k = idx[i]
        ths = th - seg[k, 5]
        first_cell = si[i, 0]
        if seg[k, 6] < 0 or seg[k, 7] < 0:  # long (5.1) or shorter than every piece:
            # the maximum of two lower bounds, the Left and Right End or two pieces
            vl, xl, yl = _cell_value(tpl3, line, grid, ny, ci, cf, first_cell, ths)
            if vl >= best:  # the maximum cannot beat the running minimum either
                continue
            vr, xr, yr = _cell_value(tpl3, line, grid, ny, ci, cf, first_cell + 1, ths)
            if vl >= vr:
                v, sx, sy = vl, xl, yl
            else:
                v, sx, sy = vr, xr, yr
        else:  # short segment: exact union of overlapping pieces -> minimum over them
            v = grid[G_U_MAX]
            sx = 0.0
            sy = 0.0
            k0, k1, wt, km, kp = _heading_nodes(grid, ths)  # every piece's cell is 3-D or out
            for c in range(first_cell, first_cell + si[i, 1]):
                if ci[c, 0] == CELL_3D:
                    vc, px, py = _value3_nodes(
                        tpl3, grid, ny, ci[c, 1], ci[c, 2], cf[c, 0], cf[c, 1], k0, k1, wt, km, kp
                    )
                else:
                    vc, px, py = grid[G_U_MAX], 0.0, 0.0
                if vc < v:
                    v = vc
                    sx = px
                    sy = py
                    if v <= cut:
                        break
        if v < best:
            best = v
            arg = i
            gx = sx * seg[k, 2] - sy * seg[k, 3]
            gy = sx * seg[k, 3] + sy * seg[k, 2]
            if best <= cut:
                return best, gx, gy, arg
    return best, gx, gy, arg


@kernel
def _overlaps_segment(seg, k, verts, x, y, poly, th):
    """The robot at ``(x, y)`` in segment ``k``'s frame and world heading ``th`` overlaps
    the segment (exact static test; ``poly`` is scratch)."""
    c = math.cos(th - seg[k, 5])
    s = math.sin(th - seg[k, 5])
    for j in range(verts.shape[0]):
        poly[j, 0] = x + c * verts[j, 0] - s * verts[j, 1]
        poly[j, 1] = y + s * verts[j, 0] + c * verts[j, 1]
    half = 0.5 * seg[k, 4]
    return poly_seg_overlap(poly, -half, 0.0, half, 0.0)


@kernel
def _overlaps(seg, verts, grid, n, sc, x, y, th):
    """The robot at ``(x, y, th)`` overlaps one of the near segments: the exact static test
    in each segment's frame, for segments closer than ``l_c`` whose distance to the robot's
    bounding circle (:func:`bounding_circle`, 1e-3 unit wider, far more than round-off)
    leaves an overlap possible."""
    idx, xs, ys, ds, _, _, _, poly, _ = sc
    c = math.cos(th)
    s = math.sin(th)
    ox = x + c * grid[G_CX] - s * grid[G_CY]
    oy = y + s * grid[G_CX] + c * grid[G_CY]
    lc = grid[G_LC]
    for i in range(n):
        if ds[i] > lc:
            break
        k = idx[i]
        ex = ox - seg[k, 0]
        ey = oy - seg[k, 1]
        a = abs(ex * seg[k, 2] + ey * seg[k, 3]) - 0.5 * seg[k, 4]
        b = -ex * seg[k, 3] + ey * seg[k, 2]
        if (abs(b) if a <= 0.0 else math.sqrt(a * a + b * b)) > grid[G_CR]:
            continue
        if _overlaps_segment(seg, k, verts, xs[i], ys[i], poly, th):
            return True
    return False


@kernel
def _value_at(seg, verts, tpl3, line, grid, ny, lb, n, sc, x, y, th):
    """Estimated LCU at pose ``(x, y, th)`` (``sc`` filled for ``(x, y)``) and its
    world-frame gradient: 0 where the robot overlaps a segment, as the exact LCU."""
    if _overlaps(seg, verts, grid, n, sc, x, y, th):
        return 0.0, 0.0, 0.0
    v, gx, gy, _ = _min_at(seg, tpl3, line, grid, ny, lb, n, sc, th, -math.inf, -1)
    return v, gx, gy


@kernel
def _search_value(seg, verts, tpl3, line, grid, ny, lb, n, sc, x, y, th, cut, first):
    """:func:`_value_at`'s value, or a value ``<= cut`` once it is known not to exceed
    ``cut`` (:func:`_min_at`, segment ``first`` visited first); the overlap test runs only
    for a value above ``cut``. Returns the value and the segment that decided it (-1:
    none), the ``first`` of the search's next heading."""
    v, _, _, arg = _min_at(seg, tpl3, line, grid, ny, lb, n, sc, th, cut, first)
    if arg < 0:
        arg = first
    if v > cut and _overlaps(seg, verts, grid, n, sc, x, y, th):
        return 0.0, arg
    return v, arg


@kernel(inline=True)
def _below(v):
    """A cut strictly below ``v`` (a value at the cut or under it is known to be ``< v``;
    any value ``>= v`` is evaluated exactly)."""
    return v - (abs(v) * 1e-12 + 1e-300)


@kernel
def _max_over_heading(seg, verts, tpl3, line, grid, ny, lb, n, sc, x, y, n_scan, n_refine, hint, deciders):
    """Maximum over heading of the estimated LCU at position ``(x, y)`` (``sc`` filled by
    :func:`_position`) and the heading that attains it: scan ``n_scan`` headings, then
    refine the best by ``n_refine`` golden-section steps within one scan step on either
    side (each step keeps the better of its two headings as one of the next step's pair, so
    that a step evaluates one new heading). A scanned heading is evaluated only until it
    cannot beat the best so far, and a new golden-section heading only until it cannot
    beat the one it is compared with: every branch taken and every value compared or
    returned is that of the plain search, which evaluates every heading fully.

    ``hint`` [rad] (``nan``: none), e.g. the result at a nearby position, only speeds the
    scan: the scanned heading nearest to it is evaluated first, and its value ``L`` (a
    lower bound of the scan's maximum) cuts every other scanned heading that cannot reach
    ``L``; a heading with a value of ``L`` or more is evaluated exactly, so the scan's
    maximum and its first heading are those of the plain scan. Each heading visits first
    a segment likely to decide it (:func:`_min_at`): a heading that cannot beat its cut
    then mostly stops after one segment. That is the segment that decided the last
    heading, except for a scanned heading ``s`` with a segment ``deciders[s]`` that is near
    (an index of the map's segments, -1: none; ``deciders`` may be shorter than
    ``n_scan``): the scan sets ``deciders[s]`` to the segment that decided heading ``s``
    here, for the next search at a nearby position. A coarse scan (the env's observation)
    gains from it; a fine one does better without (a length-0 ``deciders``), its headings
    being close. Like ``hint``, ``deciders`` only speeds the search: its values are the
    same for any."""
    idx = sc[0]
    rank = sc[8]
    n_memo = deciders.shape[0]
    if n_memo > 0:  # the near-list index of each remembered segment
        for k in range(seg.shape[0]):
            rank[k] = -1
        for i in range(n):
            rank[idx[i]] = i
    step = TWO_PI / n_scan
    invphi = (math.sqrt(5.0) - 1.0) / 2.0
    best = -1.0
    best_t = 0.0
    first = -1
    floor = -1.0
    fs = -1  # the segment that decided the last heading (near-list index)
    if hint == hint:  # not nan
        first = int(math.floor((hint + math.pi) / step + 0.5)) % n_scan
        t = -math.pi + first * step
        if first < n_memo and deciders[first] >= 0:
            fs = rank[deciders[first]]
        high, fs = _search_value(seg, verts, tpl3, line, grid, ny, lb, n, sc, x, y, t, -math.inf, fs)
        if first < n_memo and fs >= 0:
            deciders[first] = idx[fs]
        floor = _below(high)
    for s in range(n_scan):
        t = -math.pi + s * step
        if s == first:
            v = high
        else:
            if s < n_memo and deciders[s] >= 0 and rank[deciders[s]] >= 0:
                fs = rank[deciders[s]]
            v, fs = _search_value(seg, verts, tpl3, line, grid, ny, lb, n, sc, x, y, t, max(best, floor), fs)
            if s < n_memo and fs >= 0:
                deciders[s] = idx[fs]
        if v > best:
            best = v
            best_t = t
    a = best_t - step
    b = best_t + step
    c = b - invphi * (b - a)
    d = a + invphi * (b - a)
    vc, fs = _search_value(seg, verts, tpl3, line, grid, ny, lb, n, sc, x, y, c, -math.inf, fs)
    vd, fs = _search_value(seg, verts, tpl3, line, grid, ny, lb, n, sc, x, y, d, vc, fs)
    for it in range(n_refine):
        # vc and vd are exact where they decide: the larger one always, the smaller one
        # cut at the larger (its value only needs to be known not to beat it)
        if vc >= vd:
            if vc > best:
                best = vc
                best_t = c
            if it == n_refine - 1:
                break
            b = d
            d = c
            vd = vc
            c = b - invphi * (b - a)
            vc, fs = _search_value(seg, verts, tpl3, line, grid, ny, lb, n, sc, x, y, c, _below(vd), fs)
        else:
            if vd > best:
                best = vd
                best_t = d
            if it == n_refine - 1:
                break
            a = c
            c = d
            vc = vd
            d = a + invphi * (b - a)
            vd, fs = _search_value(seg, verts, tpl3, line, grid, ny, lb, n, sc, x, y, d, vc, fs)
    return best, math.atan2(math.sin(best_t), math.cos(best_t))


@kernel
def _pose_values(seg, starts, centres, verts, line, grid, ny, meta3, tpl_f, lb_f, tpl_b, lb_b, x, y, th, sc):
    """Forward and backward estimated LCU at one pose and the forward world-frame gradient,
    with one overlap test for both; leaves ``sc`` filled for ``(x, y)``. Returns ``(n,
    forward, d/dx, d/dy, backward)``."""
    n = _position(seg, starts, centres, meta3, grid, ny, x, y, sc)
    if _overlaps(seg, verts, grid, n, sc, x, y, th):
        return n, 0.0, 0.0, 0.0, 0.0
    f, gx, gy, _ = _min_at(seg, tpl_f, line[0], grid, ny, lb_f, n, sc, th, -math.inf, -1)
    b, _, _, _ = _min_at(seg, tpl_b, line[1], grid, ny, lb_b, n, sc, th, -math.inf, -1)
    return n, f, gx, gy, b


# ------------------------------------------------------------------ entry points
# One direction: the fields of :class:`OneDirection`; both directions: those of
# :class:`BothDirections`; each entry point's first parameters are the record's fields, in
# its order and by its names (``tests/test_kernel_records.py`` checks it), so a record
# passed as ``*args`` cannot land in the wrong parameter. The workers above run without
# reference counting (:func:`cuf_gym._jit.kernel`); the entry points allocate their scratch.


class OneDirection(NamedTuple):
    """What the kernels of one direction read of a field (:meth:`cuf_gym.lcu.LCUField.direction_args`),
    in the order of their signatures: pass it as ``*args``."""

    seg: np.ndarray  #: per-segment rows (:func:`cuf_gym.lcu.field._segment_table`)
    starts: np.ndarray  #: first piece row of each segment
    centres: np.ndarray  #: piece centres
    verts: np.ndarray  #: robot vertices ``(n, 2)`` [unit], body frame
    tpl3: np.ndarray  #: packed 3-D templates of the direction
    meta3: np.ndarray  #: layout of the packed 3-D templates
    line: np.ndarray  #: flat Line template of the direction ``(ny_line * n_theta,)``
    grid: np.ndarray  #: the grid vector (:func:`grid_vector`)
    ny: int  #: rows of the 3-D templates in ``y``
    lb: np.ndarray  #: lower bounds of the direction's 3-D templates


class BothDirections(NamedTuple):
    """What the kernels of both directions read of a field (:meth:`cuf_gym.lcu.LCUField.kernel_args`),
    in the order of their signatures: pass it as ``*args``."""

    seg: np.ndarray  #: per-segment rows (:func:`cuf_gym.lcu.field._segment_table`)
    starts: np.ndarray  #: first piece row of each segment
    centres: np.ndarray  #: piece centres
    verts: np.ndarray  #: robot vertices ``(n, 2)`` [unit], body frame
    line: np.ndarray  #: flat Line templates ``(2, ny_line * n_theta)``, forward then backward
    grid: np.ndarray  #: the grid vector (:func:`grid_vector`)
    ny: int  #: rows of the 3-D templates in ``y``
    meta3: np.ndarray  #: layout of the packed 3-D templates
    tpl_f: np.ndarray  #: packed 3-D templates, forward
    lb_f: np.ndarray  #: their lower bounds, forward
    tpl_b: np.ndarray  #: packed 3-D templates, backward
    lb_b: np.ndarray  #: their lower bounds, backward


@njit(cache=True)
def field_batch(seg, starts, centres, verts, tpl3, meta3, line, grid, ny, lb, qs, out, grad):
    """Estimated LCU and its world-frame gradient ``(d/dx, d/dy)`` at every row of ``qs``."""
    sc = _scratch(seg, centres, verts)
    for i in range(qs.shape[0]):
        x, y, th = qs[i, 0], qs[i, 1], qs[i, 2]
        n = _position(seg, starts, centres, meta3, grid, ny, x, y, sc)
        out[i], grad[i, 0], grad[i, 1] = _value_at(seg, verts, tpl3, line, grid, ny, lb, n, sc, x, y, th)


@njit(cache=True)
def value_point(seg, starts, centres, verts, tpl3, meta3, line, grid, ny, lb, x, y, th):
    """Estimated LCU at one pose: :func:`field_batch`'s value for one row."""
    sc = _scratch(seg, centres, verts)
    n = _position(seg, starts, centres, meta3, grid, ny, x, y, sc)
    v, _, _ = _value_at(seg, verts, tpl3, line, grid, ny, lb, n, sc, x, y, th)
    return v


@njit(cache=True)
def max_theta_batch(
    seg, starts, centres, verts, tpl3, meta3, line, grid, ny, lb, xy, n_scan, n_refine, out, theta_m
):
    """Maximum over heading at each ``xy[i]`` and the heading that attains it (each row's
    search hinted by the previous row's heading: neighbouring rows of a grid or a path)."""
    sc = _scratch(seg, centres, verts)
    hint = math.nan
    deciders = np.full(0, -1, dtype=np.int64)  # none: the fine scans of maps and paths
    for i in range(xy.shape[0]):
        n = _position(seg, starts, centres, meta3, grid, ny, xy[i, 0], xy[i, 1], sc)
        out[i], theta_m[i] = _max_over_heading(
            seg, verts, tpl3, line, grid, ny, lb, n, sc, xy[i, 0], xy[i, 1], n_scan, n_refine, hint, deciders
        )
        hint = theta_m[i]


@kernel
def _features(seg, starts, centres, verts, line, grid, ny, meta3, tpl_f, lb_f, tpl_b, lb_b, x, y, th,
              n_scan, n_refine, hint, deciders, sc, out):  # fmt: skip
    """:func:`features_point` with the caller's scratch ``sc``."""
    n, out[0], out[2], out[3], out[1] = _pose_values(
        seg, starts, centres, verts, line, grid, ny, meta3, tpl_f, lb_f, tpl_b, lb_b, x, y, th, sc
    )
    out[4], out[5] = _max_over_heading(
        seg, verts, tpl_f, line[0], grid, ny, lb_f, n, sc, x, y, n_scan, n_refine, hint, deciders
    )


@njit(cache=True)
def features_point(seg, starts, centres, verts, line, grid, ny, meta3, tpl_f, lb_f, tpl_b, lb_b, x, y, th,
                   n_scan, n_refine, hint, deciders, out):  # fmt: skip
    """Observation features at one pose into ``out`` ``(6,)``: forward LCU, backward LCU,
    forward gradient ``(d/dx, d/dy)``, forward maximum over heading and its heading
    (``hint`` and ``deciders``: :func:`_max_over_heading`'s, the same values with any)."""
    sc = _scratch(seg, centres, verts)
    _features(seg, starts, centres, verts, line, grid, ny, meta3, tpl_f, lb_f, tpl_b, lb_b, x, y, th,
              n_scan, n_refine, hint, deciders, sc, out)  # fmt: skip


@njit(cache=True)
def pair_point(seg, starts, centres, verts, line, grid, ny, meta3, tpl_f, lb_f, tpl_b, lb_b, x, y, th):
    """Forward and backward estimated LCU at one pose."""
    sc = _scratch(seg, centres, verts)
    _, f, _, _, b = _pose_values(
        seg, starts, centres, verts, line, grid, ny, meta3, tpl_f, lb_f, tpl_b, lb_b, x, y, th, sc
    )
    return f, b


@njit(cache=True)
def observe_point(seg, starts, centres, verts, line, grid, ny, meta3, tpl_f, lb_f, tpl_b, lb_b, x, y, th,
                  xt, yt, tht, n_scan, n_refine, hint, deciders, out):  # fmt: skip
    """What an env step needs in one call, into ``out`` ``(8,)``: :func:`features_point` at
    the sensed pose ``(x, y, th)`` (``out[:6]``), then :func:`pair_point` at the true pose
    ``(xt, yt, tht)`` (``out[6:]``), the same values from one scratch."""
    sc = _scratch(seg, centres, verts)
    _features(seg, starts, centres, verts, line, grid, ny, meta3, tpl_f, lb_f, tpl_b, lb_b, x, y, th,
              n_scan, n_refine, hint, deciders, sc, out)  # fmt: skip
    _, out[6], _, _, out[7] = _pose_values(
        seg, starts, centres, verts, line, grid, ny, meta3, tpl_f, lb_f, tpl_b, lb_b, xt, yt, tht, sc
    )
