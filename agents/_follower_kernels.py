"""Compiled pieces of the control cycle of :class:`agents.RobustFollower`.

:func:`sense` answers the two queries every period starts with, the path errors and the
estimated LCU at the sensed pose, from one compiled call: the kernels of
:meth:`cuf_gym.path.ReferencePath.errors` and :meth:`cuf_gym.lcu.LCUField._value`, with
the same values, without their Python wrappers. :func:`limited_candidates` limits the
period's command and lists the commands the command check tries.
"""

from __future__ import annotations

from numba import njit

from cuf_gym._jit import kernel
from cuf_gym.geometry._kernels import _reachable_commands
from cuf_gym.geometry.kinematics import wrap
from cuf_gym.lcu._field_kernels import value_point
from cuf_gym.path import _project_kernel

__all__ = ["keep_curvature", "limited_candidates", "sense"]

#: :func:`cuf_gym.geometry.wrap` compiled (the same operations, the same values).
_wrap = njit(cache=True, inline="always")(wrap)


@njit(cache=True)
def sense(x, y, th, lo, hi, s, px, py, theta, kappa, chord, *field):  # pragma: no cover - numba
    """``(s, y_e, theta_e, kappa_R, lcu)`` at the sensed pose ``(x, y, th)`` [unit, rad]:
    :meth:`~cuf_gym.path.ReferencePath.errors` for the arc-length window ``[lo, hi]``
    [unit] of the path sampled at ``(s, px, py, theta, kappa)`` with cumulative piece
    lengths ``chord``, and the estimated LCU (``field``:
    :meth:`~cuf_gym.lcu.LCUField._args` of the direction of motion)."""
    s_r, y_e, theta_r, kappa_r, _, _ = _project_kernel(s, px, py, theta, kappa, chord, x, y, lo, hi)
    return s_r, y_e, _wrap(th - _wrap(theta_r)), kappa_r, value_point(*field, x, y, th)


def keep_curvature(
    v: float, w: float, v_lo: float, v_hi: float, w_lo: float, w_hi: float
) -> tuple[float, float]:
    """The fastest command along the curvature ``kappa = w / v`` that the law (6.6)
    prescribes, no faster than ``v`` [unit/s], within this period's reachable commands
    ``[v_lo, v_hi] x [w_lo, w_hi]`` [unit/s, rad/s]: clipping ``v`` and ``w`` separately
    would change the curvature (from rest, a gentle arc becomes a tight turn), and a long
    robot that keeps its speed while its turn rate lags overshoots. Where no speed keeps
    the curvature, the slowest reachable speed. Plain Python on floats and compiled for
    :func:`limited_candidates`."""
    if abs(v) < 1e-9:
        return v, w  # a turn in place
    kappa = w / v
    lo, hi = (max(0.0, v_lo), min(v, v_hi)) if v > 0 else (max(v, v_lo), min(0.0, v_hi))
    if kappa != 0.0:
        a, b = w_lo / kappa, w_hi / kappa
        if b < a:
            a, b = b, a
        lo, hi = max(lo, a), min(hi, b)
    if lo <= hi:
        v_ok = hi if v > 0 else lo
        return v_ok, kappa * v_ok
    v_ok = min(max(0.0, v_lo), v_hi)
    return v_ok, min(max(kappa * v_ok, w_lo), w_hi)


_keep_curvature = kernel(inline=True)(keep_curvature)


@kernel
def limited_candidates(v, w, v_prev, w_prev, dv, dw, v_max, w_max, table) -> None:  # pragma: no cover - numba
    """Write into ``table`` ``(4, 2)`` the commands ``(v, w)`` [unit/s, rad/s] that the
    command check tries in turn: ``(v, w)`` limited (:func:`keep_curvature`, then clipped
    to the reachable commands from ``(v_prev, w_prev)`` with steps ``dv``, ``dw`` and the
    limits ``v_max``, ``w_max``), half of it, its turn alone, and the hardest braking."""
    v_lo, v_hi, w_lo, w_hi = _reachable_commands(v_prev, w_prev, dv, dw, v_max, w_max)
    v, w = _keep_curvature(v, w, v_lo, v_hi, w_lo, w_hi)
    v = min(max(v, v_lo), v_hi)
    w = min(max(w, w_lo), w_hi)
    targets = ((v, w), (0.5 * v, 0.5 * w), (0.0, w), (0.0, 0.0))
    for i in range(4):
        table[i, 0] = min(max(targets[i][0], v_lo), v_hi)
        table[i, 1] = min(max(targets[i][1], w_lo), w_hi)
