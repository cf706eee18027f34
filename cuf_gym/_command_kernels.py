"""Compiled command check (:class:`cuf_gym.command_check.CommandCheck`): a command and its
hardest braking to a stop against the exact swept collision, allocation-free.

The check: the first period with its whole perturbation box (as one step of
:func:`~cuf_gym.geometry._kernels.ccu_one`), the braking periods as nominal sweeps of the
:func:`~cuf_gym.geometry._kernels.error_hull` of all deviations, the stopped robot
statically. The gap of the robot to a wall is computed exactly only where a verdict can
depend on it (the broad phase of :func:`_period_gaps`), and every array lives in the
caller's work arrays (:class:`BrakingArgs`), so the kernels run without reference counting
(:func:`cuf_gym._jit.kernel`). ``tests/test_command_kernels.py`` compares the verdicts
with a plain version that computes every gap exactly. Frames and units as in :mod:`cuf_gym.geometry._kernels`:
body-frame polygons, world-frame segments and poses [unit, rad], commands [unit/s, rad/s].

The entry kernels take the check's :class:`BrakingArgs` as the plain tuple of its fields
and rebuild the record (``BrakingArgs(*args)``, free in compiled code) to read it by
name: Numba's dispatcher types a ``NamedTuple`` argument several microseconds slower per
call than a plain tuple (it fingerprints the class and its field names), which would
cost the follower's period a tenth of its time.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, NamedTuple

import numpy as np
from numpy.typing import NDArray

from ._jit import kernel
from .geometry._kernels import (
    GAP_SLACK,
    STRAIGHT_SWEEP,
    _box_speeds,
    _radius,
    _reachable_commands,
    arc_step,
    box_offset,
    error_hull,
    place,
    point_seg_dist,
    point_speed,
    poly_seg_gap,
    sweep_hits_segment,
)

if TYPE_CHECKING:
    from .geometry import Robot

__all__ = ["BrakingArgs", "braking_safe", "first_braking_safe"]


class BrakingArgs(NamedTuple):
    """What the compiled check of one :class:`~cuf_gym.command_check.CommandCheck` reads
    besides the sensed pose, the command(s) and the first period's growth: the robot and
    the walls, the constants of the check, and its work arrays (overwritten by every check:
    one check at a time). Built by :meth:`for_check`; a Python caller hands it to
    :func:`braking_safe` and :func:`first_braking_safe` as ``tuple(args)``, the plain tuple
    of its fields, which they read back by name (see the module docstring).

    :ivar verts: ``(M, 2)`` the robot polygon, body frame [unit].
    :ivar dirs: ``(M, 2)`` its offset directions (:attr:`cuf_gym.geometry.Robot.offset_directions`).
    :ivar segs: ``(N, 2, 2)`` the wall segments, world frame [unit].
    :ivar cu: bound of the multiplicative wheel-speed error.
    :ivar T: control period [s].
    :ivar B: wheelbase [unit].
    :ivar params: ``(P, 2)`` the box-boundary samples (:func:`cuf_gym.lcu.exact.box_params`).
    :ivar a_max: linear acceleration limit [unit/s^2].
    :ivar alpha_max: angular acceleration limit [rad/s^2].
    :ivar v_max: speed limit [unit/s].
    :ivar w_max: turn-rate limit [rad/s].
    :ivar max_periods: longest braking sequence checked.
    :ivar seq: ``(5, max_periods + 1)``: per braking period the command ``v`` [unit/s] and
        ``w`` [rad/s], the position [unit] and heading [rad] growth of the robot, and the
        travel bound of the periods from there on [unit].
    :ivar grown: ``(M, 2)`` the grown robot polygon, body frame.
    :ivar poly: ``(M, 2)`` the grown polygon placed at the period's pose, world frame.
    :ivar moved: ``(M, 2)`` ``poly`` at the end of the period's control, world frame.
    :ivar dist0: ``(N,)`` distance [unit] of the axle centre at the checked pose to each
        segment (:func:`_centre_distances`).
    :ivar gaps: ``(N,)`` gap [unit] of ``poly`` to each segment, read at ``near``.
    :ivar near: ``(N,)`` int: the segments whose gap matters this period (the first
        ones, as many as :func:`_period_gaps` counts).
    :ivar state: ``(2,)`` int: the box sample that collided last (tried first), the
        segment that last came within reach (its gap computed first).
    """

    verts: NDArray[np.float64]
    dirs: NDArray[np.float64]
    segs: NDArray[np.float64]
    cu: float
    T: float
    B: float
    params: NDArray[np.float64]
    a_max: float
    alpha_max: float
    v_max: float
    w_max: float
    max_periods: int
    seq: NDArray[np.float64]
    grown: NDArray[np.float64]
    poly: NDArray[np.float64]
    moved: NDArray[np.float64]
    dist0: NDArray[np.float64]
    gaps: NDArray[np.float64]
    near: NDArray[np.int64]
    state: NDArray[np.int64]

    @classmethod
    def for_check(
        cls,
        robot: Robot,
        segs: NDArray[np.float64],
        cu: float,
        T: float,
        params: NDArray[np.float64],
        max_periods: int,
    ) -> BrakingArgs:
        """The arguments for ``robot`` among the wall segments ``segs``, the wheel-speed
        error bound ``cu``, the period ``T`` [s], the box samples ``params`` and braking
        sequences of at most ``max_periods``, with new work arrays."""
        m, n = len(robot.vertices), len(segs)
        return cls(
            verts=robot.vertices,
            dirs=robot.offset_directions,
            segs=segs,
            cu=float(cu),
            T=float(T),
            B=float(robot.wheelbase),
            params=params,
            a_max=float(robot.a_max),
            alpha_max=float(robot.alpha_max),
            v_max=float(robot.v_max),
            w_max=float(robot.w_max),
            max_periods=int(max_periods),
            seq=np.empty((5, max_periods + 1)),
            grown=np.empty((m, 2)),
            poly=np.empty((m, 2)),
            moved=np.empty((m, 2)),
            dist0=np.empty(n),
            gaps=np.empty(n),
            near=np.empty(n, dtype=np.int64),
            state=np.zeros(2, dtype=np.int64),
        )


@kernel
def _separated(poly, ax, ay, bx, by, d) -> bool:
    """Segment ``AB`` lies beyond the line of an edge of the convex polygon ``poly``
    (world, counter-clockwise) by more than ``d >= 0`` [unit]: then its gap to the polygon
    exceeds ``d`` (the separating-axis bound of
    :func:`~cuf_gym.geometry._kernels.poly_seg_overlap`; compared squared, without the
    edge's length)."""
    m = poly.shape[0]
    for i in range(m):
        j = i + 1 if i + 1 < m else 0
        nx = poly[j, 1] - poly[i, 1]  # outward normal of a counter-clockwise edge
        ny = -(poly[j, 0] - poly[i, 0])
        lim = nx * poly[i, 0] + ny * poly[i, 1]
        sep = min(nx * ax + ny * ay, nx * bx + ny * by) - lim  # times the edge's length
        if sep > 0.0 and sep * sep > d * d * (nx * nx + ny * ny):
            return True
    return False


@kernel
def _centre_distances(segs, x, y, out) -> None:
    """Write into ``out`` ``(N,)`` the distance [unit] of the point ``(x, y)`` (the axle
    centre at the checked pose) to every segment."""
    for k in range(segs.shape[0]):
        out[k] = point_seg_dist(x, y, segs[k, 0, 0], segs[k, 0, 1], segs[k, 1, 0], segs[k, 1, 1])


@kernel
def _period_gaps(poly, segs, dist0, moved_by, x, y, lc, reach, step, gaps, near, state):
    """The gaps of one braking period: ``(exit, count)``, ``exit`` the period's early exit
    (every gap above ``reach + GAP_SLACK``: the robot ``poly``, within ``lc`` of the axle
    centre ``(x, y)``, cannot touch a wall for the rest of the sequence), ``count`` the
    segments listed in ``near`` with their gaps in ``gaps``; the others are out of reach
    (``inf`` in :func:`cuf_gym.geometry._kernels._gaps`).

    The verdicts read a gap only through the early exit, ``gap == 0`` and ``gap <=
    reach_c`` for the controls of this period, whose points travel at most ``step``
    [unit] (``reach_c <= step + GAP_SLACK``). A segment farther than ``lc + reach +
    GAP_SLACK`` from the axle centre is out of reach. A gap shown to
    exceed ``far`` (by the distance to the axle centre or :func:`_separated`) passes none
    of these tests and is left out too: ``far = step + 2 GAP_SLACK`` once one gap is at
    most ``reach + GAP_SLACK`` (no early exit), else ``max(reach, step) + 2 GAP_SLACK``.
    The listed gaps are exact. The segment that ended the early exit last is tried first.
    ``dist0``: :func:`_centre_distances` at the checked pose, from which the axle centre
    has moved at most ``moved_by`` [unit] (0: it is there); a segment beyond both bounds
    by that much is not measured again."""
    n = segs.shape[0]
    start = state[1]
    may_exit = True
    far = max(reach, step) + 2.0 * GAP_SLACK
    count = 0
    for j in range(n):
        k = start + j
        if k >= n:
            k -= n
        if dist0[k] - moved_by > lc + min(reach + GAP_SLACK, far) + GAP_SLACK:
            continue
        ax, ay, bx, by = segs[k, 0, 0], segs[k, 0, 1], segs[k, 1, 0], segs[k, 1, 1]
        d = dist0[k] if moved_by == 0.0 else point_seg_dist(x, y, ax, ay, bx, by)
        if d > lc + reach + GAP_SLACK or d > lc + far or _separated(poly, ax, ay, bx, by, far):
            continue
        gaps[k] = poly_seg_gap(poly, ax, ay, bx, by)
        near[count] = k
        count += 1
        if may_exit and gaps[k] <= reach + GAP_SLACK:
            may_exit = False
            far = step + 2.0 * GAP_SLACK
            state[1] = k
    return may_exit, count


@kernel
def _move(poly, x, y, th, v, w, T, out) -> None:
    """Write into ``out`` the world polygon ``poly`` (axle centre at ``(x, y, th)``) after
    ``(v, w)`` held for ``T``, as :func:`~cuf_gym.geometry._kernels.sweep_hits_segment`
    moves it: translated for a straight motion, else rotated about the ICR."""
    sweep = w * T
    if abs(sweep) < STRAIGHT_SWEEP:
        dx = v * T * math.cos(th)
        dy = v * T * math.sin(th)
        for i in range(poly.shape[0]):
            out[i, 0] = poly[i, 0] + dx
            out[i, 1] = poly[i, 1] + dy
        return
    r = v / w
    cx = x - r * math.sin(th)
    cy = y + r * math.cos(th)
    c = math.cos(sweep)
    s = math.sin(sweep)
    for i in range(poly.shape[0]):
        px = poly[i, 0] - cx
        py = poly[i, 1] - cy
        out[i, 0] = cx + c * px - s * py
        out[i, 1] = cy + s * px + c * py


@kernel
def _apart(poly, moved, margin, ax, ay, bx, by) -> bool:
    """Segment ``AB`` and the convex hull of the polygons ``poly`` and ``moved`` are more
    than ``margin`` [unit] apart along the segment's normal or its direction (two
    separating axes)."""
    ex = bx - ax
    ey = by - ay
    length = math.sqrt(ex * ex + ey * ey)
    ux = ex / length
    uy = ey / length
    n_lo = u_lo = math.inf
    n_hi = u_hi = -math.inf
    for i in range(poly.shape[0]):
        for q in (poly, moved):
            px = q[i, 0] - ax
            py = q[i, 1] - ay
            n = ux * py - uy * px  # offset along the normal (-uy, ux)
            u = ux * px + uy * py
            n_lo = min(n_lo, n)
            n_hi = max(n_hi, n)
            u_lo = min(u_lo, u)
            u_hi = max(u_hi, u)
    return n_lo > margin or n_hi < -margin or u_lo > length + margin or u_hi < -margin


@kernel
def _sweep_hit(poly, moved, segs, gaps, near, count, x, y, th, v, w, T) -> bool:
    """:func:`cuf_gym.geometry._kernels._sweep_hit` (the same verdict: boundary-event
    collision of one control with the segments it can reach) over the first ``count``
    segments of ``near``, skipping the exact test for a segment that is :func:`_apart`
    from the swept region: for ``|w T| <= pi`` the region lies in the hull of the polygon
    before and after the control (``moved``, :func:`_move`) grown by the sagitta ``rho (1
    - cos(w T / 2)) <= travel |w T| / 8`` of its points' arcs (``travel``: the farthest a
    point moves) [unit]."""
    travel = point_speed(poly, x, y, th, v, w) * T
    reach = travel + GAP_SLACK
    sweep = abs(w * T)
    margin = travel * sweep / 8.0 + 2.0 * GAP_SLACK if sweep <= math.pi else -math.inf
    placed = False
    for i in range(count):
        k = near[i]
        if gaps[k] > reach:
            continue
        ax, ay, bx, by = segs[k, 0, 0], segs[k, 0, 1], segs[k, 1, 0], segs[k, 1, 1]
        if margin >= 0.0:
            if not placed:
                _move(poly, x, y, th, v, w, T, moved)
                placed = True
            if _apart(poly, moved, margin, ax, ay, bx, by):
                continue
        if sweep_hits_segment(poly, x, y, th, v, w, T, ax, ay, bx, by):
            return True
    return False


@kernel
def _box_safe(poly, moved, segs, gaps, near, count, x, y, th, vr, vl, u, T, B, lc, params, state) -> bool:
    """:func:`cuf_gym.geometry._kernels._box_safe` with :func:`_sweep_hit`: every sampled
    control on the boundary of the wheel-speed box of size ``u`` around ``(vr, vl)`` is
    collision-free; ``state[0]``, the sample that collided last, is tried first.

    First the whole box: a box control's end pose is within ``|dv| T + |v_0| |dw| T^2 / 2``
    in position and ``|dw| T`` in heading of the nominal one (``v_0``, the centre's), so its
    polygon ends within that plus ``lc |dw| T`` of the nominal ``moved`` (``lc``: the
    farthest vertex from the axle centre [unit]), and the region it sweeps lies in the
    hull of ``poly`` and ``moved`` grown by that and by the sagitta of :func:`_sweep_hit`.
    A segment :func:`_apart` from that by as much, or beyond every control's reach, is hit
    by no control and leaves ``near`` (which is consumed)."""
    v_b, w_b = _box_speeds(vr, vl, u, B)
    travel = (v_b + lc * w_b) * T  # at least every box control's point travel
    if w_b * T <= math.pi:
        v_0 = 0.5 * (vr + vl)
        dv = 0.5 * u * (abs(vr) + abs(vl))
        dw = u * (abs(vr) + abs(vl)) / B
        margin = (dv + 0.5 * abs(v_0) * dw * T + lc * dw) * T + travel * w_b * T / 8.0 + 2.0 * GAP_SLACK
        _move(poly, x, y, th, v_0, (vr - vl) / B, T, moved)
        kept = 0
        for i in range(count):
            k = near[i]
            if gaps[k] <= travel + 2.0 * GAP_SLACK and not _apart(
                poly, moved, margin, segs[k, 0, 0], segs[k, 0, 1], segs[k, 1, 0], segs[k, 1, 1]
            ):
                near[kept] = k
                kept += 1
        count = kept
    if count == 0:
        return True
    n = params.shape[0]
    for j in range(n):
        idx = (state[0] + j) % n
        a, b = box_offset(params[idx])
        r = vr + a * abs(vr) * u
        lft = vl + b * abs(vl) * u
        if _sweep_hit(poly, moved, segs, gaps, near, count, x, y, th, 0.5 * (r + lft), (r - lft) / B, T):
            state[0] = idx
            return False
    return True


@kernel
def _touches(gaps, near, count) -> bool:
    """A listed segment overlaps the robot (its gap is 0)."""
    for i in range(count):
        if gaps[near[i]] == 0.0:
            return True
    return False


@kernel
def braking_safe(args, x, y, th, v, w, margin) -> bool:
    """``(v, w)`` and then the hardest braking to a stop keep the robot grown by ``margin``
    [unit] (plus the deviation that wheel-speed errors up to ``cu`` can accumulate) free of
    the segments, from the pose ``(x, y, th)``; ``args``: :class:`BrakingArgs` (the plain
    tuple of its fields). See :class:`cuf_gym.command_check.CommandCheck`.

    Early exit: the robot checked at period ``k`` lies within ``R_k`` (what its points can
    travel in periods ``k, k+1, ...`` plus the later growth) of the robot at period ``k``,
    so a robot at least ``R_k`` from every segment is safe for the rest of the sequence."""
    a = BrakingArgs(*args)
    _centre_distances(a.segs, x, y, a.dist0)
    return _braking_safe(a, x, y, th, v, w, margin)


@kernel
def _braking_safe(a, x, y, th, v, w, margin) -> bool:
    """:func:`braking_safe` for the :class:`BrakingArgs` ``a`` with ``a.dist0`` filled at
    ``(x, y)``."""
    verts, dirs, segs, cu, T, B, seq = a.verts, a.dirs, a.segs, a.cu, a.T, a.B, a.seq
    lc = _radius(verts)
    dmax = _radius(dirs)
    vr0 = v + 0.5 * B * w  # the command's wheel speeds: the centre of the first box
    vl0 = v - 0.5 * B * w
    e_p = 0.0
    e_th = 0.0
    n = 0
    for k in range(a.max_periods):
        seq[0, k] = v
        seq[1, k] = w
        vr = v + 0.5 * B * w
        vl = v - 0.5 * B * w
        # deviation that this period's wheel errors can add by its end
        d_p = cu * max(abs(vr), abs(vl)) * T + e_th * abs(v) * T
        d_th = cu * (abs(vr) + abs(vl)) * T / B
        seq[2, k] = margin if k == 0 else margin + e_p + d_p
        seq[3, k] = 0.0 if k == 0 else e_th + d_th
        n = k + 1
        if v == 0.0 and w == 0.0:
            break
        e_p += d_p
        e_th += d_th
        v_lo, v_hi, w_lo, w_hi = _reachable_commands(v, w, a.a_max * T, a.alpha_max * T, a.v_max, a.w_max)
        v = min(max(0.0, v_lo), v_hi)
        w = min(max(0.0, w_lo), w_hi)
    if seq[0, n - 1] != 0.0 or seq[1, n - 1] != 0.0:
        return False  # no stop within max_periods
    m_last = seq[2, n - 1] + lc * seq[3, n - 1]
    r_max = lc + m_last * dmax
    seq[4, n] = 0.0
    for k in range(n - 1, -1, -1):
        if k == 0:
            v_b, w_b = _box_speeds(vr0, vl0, cu, B)
        else:
            v_b, w_b = abs(seq[0, k]), abs(seq[1, k])
        seq[4, k] = seq[4, k + 1] + (v_b + r_max * w_b) * T
    grown, poly, moved, gaps, near, state = a.grown, a.poly, a.moved, a.gaps, a.near, a.state
    state[0] = 0
    moved_by = 0.0  # how far the axle centre has moved [unit]
    for k in range(n):
        error_hull(verts, dirs, seq[2, k], seq[3, k], grown)
        place(grown, x, y, th, poly)
        reach = seq[4, k] + (m_last - seq[2, k]) * dmax
        lc_k = _radius(grown)
        if k == 0:
            v_b, w_b = _box_speeds(vr0, vl0, cu, B)
        else:
            v_b, w_b = abs(seq[0, k]), abs(seq[1, k])
        step = (v_b + lc_k * w_b) * T
        done, count = _period_gaps(poly, segs, a.dist0, moved_by, x, y, lc_k, reach, step, gaps, near, state)
        if done:
            return True
        if _touches(gaps, near, count) or _sweep_hit(
            poly, moved, segs, gaps, near, count, x, y, th, seq[0, k], seq[1, k], T
        ):
            return False
        if k == 0 and not _box_safe(
            poly, moved, segs, gaps, near, count, x, y, th, vr0, vl0, cu, T, B, lc_k, a.params, state
        ):
            return False
        x, y, th = arc_step(x, y, th, seq[0, k], seq[1, k], T)
        moved_by += abs(seq[0, k]) * T  # the arc's length bounds its chord
    return True


@kernel(inline=True)
def repeats(cands, i) -> bool:
    """Row ``i`` of ``cands`` ``(K, 2)`` equals an earlier row, zero signs included."""
    for j in range(i):
        a0, a1, b0, b1 = cands[j, 0], cands[j, 1], cands[i, 0], cands[i, 1]
        if (
            a0 == b0
            and a1 == b1
            and math.copysign(1.0, a0) == math.copysign(1.0, b0)
            and math.copysign(1.0, a1) == math.copysign(1.0, b1)
        ):
            return True
    return False


@kernel
def first_braking_safe(args, x, y, th, cands, margin) -> int:
    """Index of the first row ``(v, w)`` of ``cands`` that :func:`braking_safe` accepts, or
    -1; a row that :func:`repeats` an earlier (rejected) one is not checked again."""
    a = BrakingArgs(*args)
    _centre_distances(a.segs, x, y, a.dist0)
    for i in range(cands.shape[0]):
        if repeats(cands, i):
            continue
        if _braking_safe(a, x, y, th, cands[i, 0], cands[i, 1], margin):
            return i
    return -1
