"""The command check written plainly: the references that pin the fast check.

:func:`braking_safe` and :func:`first_braking_safe` are the compiled check before
:mod:`cuf_gym._command_kernels` (it allocates and computes every gap exactly); the fast
kernels ``braking_safe`` and ``first_braking_safe`` of that module must reproduce their
verdicts (``tests/test_command_kernels.py``). They are not cached on disk: their cache
would not see the geometry kernels they call change. :func:`is_safe` spells
:meth:`cuf_gym.command_check.CommandCheck.is_safe` out with the public API, one period at
a time (``tests/test_robust_follower.py``).
"""

from __future__ import annotations

import numpy as np
from numba import njit

from cuf_gym._command_kernels import repeats
from cuf_gym.command_check import CommandCheck
from cuf_gym.geometry import arc_pose, collides, limit_command, swept_collides
from cuf_gym.geometry._kernels import (
    GAP_SLACK,
    _box_safe,
    _box_speeds,
    _gaps,
    _radius,
    _reachable_commands,
    _static_hit,
    _sweep_hit,
    arc_step,
    box_offset,
    error_hull,
    place,
)
from cuf_gym.lcu.exact import box_params


@njit
def braking_safe(args, x, y, th, v, w, margin) -> bool:
    """``(v, w)`` and then the hardest braking to a stop keep the robot grown by ``margin``
    (plus the deviation that wheel-speed errors up to ``cu`` can accumulate) free of the
    segments: the first period with its whole perturbation box (as one step of
    :func:`ccu_one`), the braking periods as nominal sweeps of the :func:`error_hull` of
    all deviations, the stopped robot statically. ``args``: the check's
    :class:`~cuf_gym._command_kernels.BrakingArgs` (its work arrays unused). See
    :class:`cuf_gym.command_check.CommandCheck`.

    Early exit: the robot checked at period ``k`` lies within ``R_k`` (what its points can
    travel in periods ``k, k+1, ...`` plus the later growth) of the robot at period ``k``,
    so a robot at least ``R_k`` from every segment is safe for the rest of the sequence."""
    verts, dirs, segs, cu, T, B = args.verts, args.dirs, args.segs, args.cu, args.T, args.B
    lc = _radius(verts)
    dmax = _radius(dirs)
    vr0 = v + 0.5 * B * w  # the command's wheel speeds: the centre of the first box
    vl0 = v - 0.5 * B * w
    max_periods = args.max_periods
    vs = np.empty(max_periods)
    ws = np.empty(max_periods)
    ms_p = np.empty(max_periods)  # position part of the growth, margin included [unit]
    ms_th = np.empty(max_periods)  # heading part [rad]
    e_p = 0.0
    e_th = 0.0
    n = 0
    for k in range(max_periods):
        vs[k] = v
        ws[k] = w
        vr = v + 0.5 * B * w
        vl = v - 0.5 * B * w
        # deviation that this period's wheel errors can add by its end
        d_p = cu * max(abs(vr), abs(vl)) * T + e_th * abs(v) * T
        d_th = cu * (abs(vr) + abs(vl)) * T / B
        # first period: the exact perturbation box; later ones: the nominal sweep of a robot
        # grown by every deviation up to the period's end (cheaper, conservative)
        ms_p[k] = margin if k == 0 else margin + e_p + d_p
        ms_th[k] = 0.0 if k == 0 else e_th + d_th
        n = k + 1
        if v == 0.0 and w == 0.0:
            break
        e_p += d_p
        e_th += d_th
        # the hardest braking: the reachable command closest to a stop
        v_lo, v_hi, w_lo, w_hi = _reachable_commands(
            v, w, args.a_max * T, args.alpha_max * T, args.v_max, args.w_max
        )
        v = min(max(0.0, v_lo), v_hi)
        w = min(max(0.0, w_lo), w_hi)
    if vs[n - 1] != 0.0 or ws[n - 1] != 0.0:
        return False  # no stop within max_periods
    # the largest growth of a vertex bounds its change between periods
    m_last = ms_p[n - 1] + lc * ms_th[n - 1]
    r_max = lc + m_last * dmax
    # rest[k]: what the points of the robot checked at periods >= k travel
    rest = np.empty(n + 1)
    rest[n] = 0.0
    for k in range(n - 1, -1, -1):
        if k == 0:
            v_b, w_b = _box_speeds(vr0, vl0, cu, B)
        else:
            v_b, w_b = abs(vs[k]), abs(ws[k])
        rest[k] = rest[k + 1] + (v_b + r_max * w_b) * T
    grown = np.empty_like(verts)
    poly = np.empty_like(verts)
    for k in range(n):
        error_hull(verts, dirs, ms_p[k], ms_th[k], grown)
        place(grown, x, y, th, poly)
        reach = rest[k] + (m_last - ms_p[k]) * dmax
        gaps = _gaps(poly, segs, x, y, _radius(grown), reach)
        if np.min(gaps) > reach + GAP_SLACK:
            return True
        if _static_hit(gaps) or _sweep_hit(poly, segs, gaps, x, y, th, vs[k], ws[k], T):
            return False
        if k == 0:
            first = np.zeros(1, dtype=np.int64)
            if not _box_safe(poly, segs, gaps, x, y, th, vr0, vl0, cu, T, B, args.params, first):
                return False
        x, y, th = arc_step(x, y, th, vs[k], ws[k], T)
    return True


@njit
def first_braking_safe(args, x, y, th, cands, margin) -> int:
    """Index of the first row ``(v, w)`` of ``cands`` that :func:`braking_safe` accepts, or
    -1; a row that repeats an earlier (rejected) one is not checked again (the same test as
    the fast check's, :func:`cuf_gym._command_kernels.repeats`)."""
    for i in range(cands.shape[0]):
        if repeats(cands, i):
            continue
        v, w = cands[i, 0], cands[i, 1]
        if braking_safe(args, x, y, th, v, w, margin):
            return i
    return -1


def is_safe(check: CommandCheck, q, v: float, w: float, margin: float) -> bool:
    """CommandCheck.is_safe spelled out with the public API, one period at a time (no
    broad phase, no early exit): the command with its whole sampled perturbation box,
    then the nominal braking sweeps of the error hull of the accumulated deviation."""
    r, ws, cu, T = check.robot, check.workspace, check.cu_robot, check.T
    B = r.wheelbase
    e_p = e_th = 0.0
    for k in range(check.max_periods):
        vr, vl = v + 0.5 * B * w, v - 0.5 * B * w
        d_p = cu * max(abs(vr), abs(vl)) * T + e_th * abs(v) * T
        d_th = cu * (abs(vr) + abs(vl)) * T / B
        grown = r.inflated(margin) if k == 0 else r.error_hull(margin + e_p + d_p, e_th + d_th)
        if collides(grown, ws, q) or swept_collides(grown, ws, q, v, w, T):
            return False
        if k == 0:
            for p in box_params(8):
                a, b = box_offset(p)
                pr, pl = vr + a * abs(vr) * cu, vl + b * abs(vl) * cu
                if swept_collides(grown, ws, q, 0.5 * (pr + pl), (pr - pl) / B, T):
                    return False
        if v == 0.0 and w == 0.0:
            return True
        e_p, e_th = e_p + d_p, e_th + d_th
        q = arc_pose(*q, v, w, T)
        v, w = limit_command(0.0, 0.0, v, w, r, T)
    return False
