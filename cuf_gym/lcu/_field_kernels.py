"""Compiled (Numba) evaluation of the estimated LCU field from templates.

Layout of the arrays (built by :class:`cuf_gym.lcu.field.LCUField`):

* ``seg`` ``(N, 8)``: per segment ``mid_x, mid_y, t_x, t_y, length, phi, kind, n_pieces``
  with ``t`` the unit direction ``P -> Q`` and ``phi`` its angle; ``kind`` is ``-1`` for a
  long segment (Line/End rule (5.1)) or the index ``j`` of the Piece template used to
  cover a short one; ``n_pieces`` pieces of length ``L_j`` centred at ``centres[start:]``.
* ``starts`` ``(N,)`` index of the segment's first piece centre in ``centres``.
* ``tpl3`` flat float32 array of all 3-D templates for one direction, ``meta3`` ``(P, 4)``
  rows ``offset, nx, x0`` (and unused) per 3-D template: row 0 Left End, row 1 Right End,
  rows 2.. Pieces; all 3-D templates share ``ny, y0 = -R, dy, n_theta``.
* ``line`` ``(ny_line, n_theta_line)`` float32.
* ``grid`` float64 ``[y0, dx, dy, n_theta, line_dy, line_n_theta, u_max, conservative,
  line_y0, reach]``: ``y0`` and ``line_y0`` are the first grid ``y`` of the 3-D and Line
  templates, ``reach`` the distance beyond which a segment cannot matter.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

TWO_PI = 2.0 * math.pi


@njit(cache=True, inline="always")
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


@njit(cache=True)
def _interp_line(line, grid, y, th):
    """Line template at ``(y, th)``: value, d/dy."""
    dy = grid[4]
    nt = int(grid[5])
    u_max = grid[6]
    ny = line.shape[0]
    fy = (y - grid[8]) / dy
    if fy < 0.0 or fy > ny - 1:
        return u_max, 0.0
    j0 = min(int(fy), ny - 2)
    wy = fy - j0
    i0, i1, wt = _theta_index(th, nt)
    a = line[j0, i0] * (1 - wt) + line[j0, i1] * wt
    b = line[j0 + 1, i0] * (1 - wt) + line[j0 + 1, i1] * wt
    if grid[7] > 0.0:
        v = min(min(line[j0, i0], line[j0, i1]), min(line[j0 + 1, i0], line[j0 + 1, i1]))
    else:
        v = a * (1 - wy) + b * wy
    return v, (b - a) / dy


@njit(cache=True)
def _interp3(tpl3, meta3, t, grid, ny, x, y, th):
    """3-D template ``t`` at ``(x, y, th)`` in its own frame: value, d/dx, d/dy."""
    dx = grid[1]
    dy = grid[2]
    nt = int(grid[3])
    u_max = grid[6]
    off = int(meta3[t, 0])
    nx = int(meta3[t, 1])
    x0 = meta3[t, 2]
    fx = (x - x0) / dx
    fy = (y - grid[0]) / dy
    if fx < 0.0 or fx > nx - 1 or fy < 0.0 or fy > ny - 1:
        return u_max, 0.0, 0.0
    i = min(int(fx), nx - 2)
    j = min(int(fy), ny - 2)
    wx = fx - i
    wy = fy - j
    k0, k1, wt = _theta_index(th, nt)
    sx = ny * nt
    base = off + i * sx + j * nt
    c000 = tpl3[base + k0]
    c001 = tpl3[base + k1]
    c010 = tpl3[base + nt + k0]
    c011 = tpl3[base + nt + k1]
    c100 = tpl3[base + sx + k0]
    c101 = tpl3[base + sx + k1]
    c110 = tpl3[base + sx + nt + k0]
    c111 = tpl3[base + sx + nt + k1]
    # interpolate in theta first, then bilinear in (x, y)
    a00 = c000 + (c001 - c000) * wt
    a01 = c010 + (c011 - c010) * wt
    a10 = c100 + (c101 - c100) * wt
    a11 = c110 + (c111 - c110) * wt
    ddx = ((a10 - a00) * (1 - wy) + (a11 - a01) * wy) / dx
    ddy = ((a01 - a00) * (1 - wx) + (a11 - a10) * wx) / dy
    if grid[7] > 0.0:
        v = min(min(min(c000, c001), min(c010, c011)), min(min(c100, c101), min(c110, c111)))
    else:
        v = (a00 * (1 - wy) + a01 * wy) * (1 - wx) + (a10 * (1 - wy) + a11 * wy) * wx
    return v, ddx, ddy


@njit(cache=True)
def _segment_lcu(seg, starts, centres, tpl3, meta3, line, grid, ny, k, x, y, th):
    """Estimated LCU from segment ``k`` and its gradient in the segment frame."""
    reach = grid[9]
    u_max = grid[6]
    ex = x - seg[k, 0]
    ey = y - seg[k, 1]
    tx = seg[k, 2]
    ty = seg[k, 3]
    half = 0.5 * seg[k, 4]
    xs = ex * tx + ey * ty
    ys = -ex * ty + ey * tx
    ax = abs(xs) - half
    d = abs(ys) if ax <= 0.0 else math.hypot(ax, ys)
    if d > reach:
        return u_max, 0.0, 0.0
    ths = th - seg[k, 5]
    kind = int(seg[k, 6])
    if kind < 0:  # long segment: max of the Left and Right End sub-templates (5.1)
        window = -meta3[0, 2]  # End templates span [-window, window] >= [-reach, reach]
        xl = xs + half
        if xl < -window:
            vl, gxl, gyl = u_max, 0.0, 0.0
        elif xl > window:
            vl, gyl = _interp_line(line, grid, ys, ths)
            gxl = 0.0
        else:
            vl, gxl, gyl = _interp3(tpl3, meta3, 0, grid, ny, xl, ys, ths)
        xr = xs - half
        if xr > window:
            vr, gxr, gyr = u_max, 0.0, 0.0
        elif xr < -window:
            vr, gyr = _interp_line(line, grid, ys, ths)
            gxr = 0.0
        else:
            vr, gxr, gyr = _interp3(tpl3, meta3, 1, grid, ny, xr, ys, ths)
        if vl >= vr:
            return vl, gxl, gyl
        return vr, gxr, gyr
    # short segment: exact union of overlapping pieces -> minimum over them
    best = u_max
    gx = 0.0
    gy = 0.0
    s0 = starts[k]
    for p in range(int(seg[k, 7])):
        v, px, py = _interp3(tpl3, meta3, 2 + kind, grid, ny, xs - centres[s0 + p], ys, ths)
        if v < best:
            best = v
            gx = px
            gy = py
    return best, gx, gy


@njit(cache=True)
def field_point(seg, starts, centres, tpl3, meta3, line, grid, ny, x, y, th):
    """Estimated LCU at one configuration (minimum over segments, (5.3)) and its world-frame
    gradient ``(d/dx, d/dy)`` (that of the minimizing segment)."""
    best = grid[6]
    gx = 0.0
    gy = 0.0
    for k in range(seg.shape[0]):
        v, sx, sy = _segment_lcu(seg, starts, centres, tpl3, meta3, line, grid, ny, k, x, y, th)
        if v < best:
            best = v
            gx = sx * seg[k, 2] - sy * seg[k, 3]
            gy = sx * seg[k, 3] + sy * seg[k, 2]
    return best, gx, gy


@njit(cache=True)
def field_batch(seg, starts, centres, tpl3, meta3, line, grid, ny, qs, out, grad):
    """:func:`field_point` for every row of ``qs`` ``(K, 3)`` into ``out`` and ``grad``."""
    for i in range(qs.shape[0]):
        v, gx, gy = field_point(
            seg, starts, centres, tpl3, meta3, line, grid, ny, qs[i, 0], qs[i, 1], qs[i, 2]
        )
        out[i] = v
        grad[i, 0] = gx
        grad[i, 1] = gy


@njit(cache=True)
def max_theta_batch(seg, starts, centres, tpl3, meta3, line, grid, ny, xy, n_scan, out, theta_m):
    """Maximum over headings at each ``xy[i]``: scan ``n_scan`` headings, then refine the
    best by golden-section search within one scan step on either side."""
    step = TWO_PI / n_scan
    invphi = (math.sqrt(5.0) - 1.0) / 2.0
    for i in range(xy.shape[0]):
        x = xy[i, 0]
        y = xy[i, 1]
        best = -1.0
        best_t = 0.0
        for s in range(n_scan):
            t = -math.pi + s * step
            v, _, _ = field_point(seg, starts, centres, tpl3, meta3, line, grid, ny, x, y, t)
            if v > best:
                best = v
                best_t = t
        a = best_t - step
        b = best_t + step
        for _ in range(12):
            c = b - invphi * (b - a)
            d = a + invphi * (b - a)
            vc, _, _ = field_point(seg, starts, centres, tpl3, meta3, line, grid, ny, x, y, c)
            vd, _, _ = field_point(seg, starts, centres, tpl3, meta3, line, grid, ny, x, y, d)
            if vc >= vd:
                b = d
                if vc > best:
                    best = vc
                    best_t = c
            else:
                a = c
                if vd > best:
                    best = vd
                    best_t = d
        out[i] = best
        theta_m[i] = math.atan2(math.sin(best_t), math.cos(best_t))


@njit(cache=True)
def features_point(seg, starts, centres, line, grid, ny, tpl_f, meta_f, tpl_b, meta_b, x, y, th, n_scan, out):
    """Observation features at one pose into ``out`` ``(6,)``: forward LCU, backward LCU,
    forward gradient ``(d/dx, d/dy)``, forward maximum over heading and its heading."""
    v, gx, gy = field_point(seg, starts, centres, tpl_f, meta_f, line[0], grid, ny, x, y, th)
    out[0] = v
    out[2] = gx
    out[3] = gy
    vb, _, _ = field_point(seg, starts, centres, tpl_b, meta_b, line[1], grid, ny, x, y, th)
    out[1] = vb
    xy = np.empty((1, 2))
    xy[0, 0] = x
    xy[0, 1] = y
    m = np.empty(1)
    t = np.empty(1)
    max_theta_batch(seg, starts, centres, tpl_f, meta_f, line[0], grid, ny, xy, n_scan, m, t)
    out[4] = m[0]
    out[5] = t[0]
