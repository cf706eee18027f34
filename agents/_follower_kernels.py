"""Compiled pieces of the control cycle of :class:`agents.RobustFollower`.

:func:`sense` answers the two queries every period starts with, the path errors and the
estimated LCU at the sensed pose, from one compiled call: the kernels of
:meth:`cuf_gym.path.ReferencePath.errors` and :meth:`cuf_gym.lcu.LCUField._value`, with
the same values, without their Python wrappers. :func:`limited_candidates` limits the
period's command and lists the commands the command check tries. :func:`follow_cycle`
runs a whole following period (the follower's hot path) in one call: :func:`sense`,
:func:`~agents.control_law.follow_command`, :func:`limited_candidates` and the command
check (:func:`cuf_gym._command_kernels.first_braking_safe`), the same operations on the
same values as the follower's Python methods that call them one by one.
"""

from __future__ import annotations

import math
from enum import IntEnum

import numpy as np
from numba import njit
from numpy.typing import NDArray

from cuf_gym._command_kernels import first_braking_safe
from cuf_gym._jit import kernel
from cuf_gym.geometry._kernels import _reachable_commands
from cuf_gym.geometry.kinematics import wrap_kernel
from cuf_gym.lcu._field_kernels import value_point
from cuf_gym.path import _project_kernel

from .control_law import follow_command

__all__ = [
    "RECOVER",
    "Law",
    "end_cap",
    "follow_cycle",
    "keep_curvature",
    "law_vector",
    "limited_candidates",
    "sense",
]


@njit(cache=True)
def sense(x, y, th, lo, hi, samples, *field):  # pragma: no cover - numba
    """``(s, y_e, theta_e, kappa_R, lcu)`` at the sensed pose ``(x, y, th)`` [unit, rad]:
    :meth:`~cuf_gym.path.ReferencePath.errors` for the arc-length window ``[lo, hi]``
    [unit] of the path of ``samples`` (its :attr:`~cuf_gym.path.ReferencePath.samples`), and the
    estimated LCU (``field``: :meth:`~cuf_gym.lcu.LCUField.direction_args` of the direction of
    motion, as a plain tuple)."""
    s_r, y_e, theta_r, kappa_r, _, _ = _project_kernel(samples, x, y, lo, hi)
    return s_r, y_e, wrap_kernel(th - wrap_kernel(theta_r)), kappa_r, value_point(*field, x, y, th)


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


@kernel(inline=True)
def end_cap(end_speed: float, a_max: float, left: float) -> float:
    """Speed [unit/s] from which the deceleration limit ``a_max`` [unit/s^2] still reaches
    ``end_speed`` [unit/s] within the arc length ``left`` [unit]: ``sqrt(v_end^2 + 2 a_max
    left)``; ``inf`` for ``end_speed < 0`` (no end speed)."""
    if end_speed < 0.0:
        return math.inf
    return math.sqrt(end_speed * end_speed + 2.0 * a_max * max(left, 0.0))


class Law(IntEnum):
    """The entries of the ``law`` vector of :func:`follow_cycle`, the episode's constants
    (:func:`law_vector`): each member is its entry's index, read by name in the kernel (a
    compile-time constant there)."""

    lcu_min = 0  #: LCU below which recovery starts
    direction = 1  #: +1 forward along the path, -1 backward
    k1 = 2  #: lateral gain of (6.6)
    k2 = 3  #: heading gain of (6.6)
    l_c = 4  #: characteristic length of (6.6) [unit]
    wheelbase = 5  #: [unit]
    cu_robot = 6  #: control uncertainty the safe speed assumes
    lcu_V = 7  #: the speed the field's LCU is computed for [unit/s]
    safety_factor = 8  #: ``SF`` of (6.24)
    V = 9  #: nominal speed magnitude [unit/s]
    alpha_max = 10  #: angular deceleration every turn must be able to stop with [rad/s^2]
    end_speed = 11  #: speed magnitude at the path's end [unit/s]; -1: none
    a_max = 12  #: linear deceleration limit [unit/s^2]
    dv = 13  #: reachable speed change per period [unit/s]
    dw = 14  #: reachable turn-rate change per period [rad/s]
    v_max = 15  #: speed limit [unit/s]
    w_max = 16  #: turn-rate limit [rad/s]


def law_vector(**entries: float) -> NDArray[np.float64]:
    """The ``law`` vector of :func:`follow_cycle` from its entries by name, each member of
    :class:`Law` exactly once.

    :raises TypeError: when an entry is missing or not a member of :class:`Law`.
    """
    names = set(Law.__members__)
    if set(entries) != names:
        raise TypeError(
            f"law_vector needs the entries {sorted(names)}: missing {sorted(names - set(entries))}, "
            f"unknown {sorted(set(entries) - names)}"
        )
    law = np.empty(len(Law))
    for member in Law:
        law[member] = entries[member.name]
    return law


#: :func:`follow_cycle`'s row when the period is not a following one (the caller recovers).
RECOVER = -2


@njit(cache=True)
def follow_cycle(
    x, y, th, lo, hi, length, law, v_prev, w_prev, stalled, margin, table, path, field, check
):  # pragma: no cover - numba
    """One following period of :class:`agents.RobustFollower` at the sensed pose ``(x, y,
    th)`` [unit, rad]: :func:`sense` (the path's :attr:`~cuf_gym.path.ReferencePath.samples` ``path``, its
    arc-length window ``[lo, hi]``, field arrays ``field``), then, unless the LCU is below
    ``law``'s ``lcu_min`` or the robot is ``stalled``,
    :func:`~agents.control_law.follow_command` capped by :func:`end_cap` at the path's end
    (``length`` [unit] long), :func:`limited_candidates` from the last command ``(v_prev,
    w_prev)`` into ``table`` ``(4, 2)``, and the command check of them
    (:func:`~cuf_gym._command_kernels.first_braking_safe` with the growth ``margin``
    [unit] and ``check``, the plain tuple of the check's
    :meth:`~cuf_gym.command_check.CommandCheck.kernel_args`). ``law``: the constants named
    by :class:`Law`.

    Returns ``(s, y_e, theta_e, kappa_R, lcu, row, v, w)``: the sensing, the row of
    ``table`` that the check verified (-1: none, the caller brakes; :data:`RECOVER`: not a
    following period) and the command ``(v, w)`` before the limits."""
    s, y_e, theta_e, kappa_r, lcu = sense(x, y, th, lo, hi, path, *field)
    if lcu < law[Law.lcu_min] or stalled:
        return s, y_e, theta_e, kappa_r, lcu, RECOVER, 0.0, 0.0
    direction = law[Law.direction]
    cap = end_cap(law[Law.end_speed], law[Law.a_max], length - s if direction > 0 else s)
    v, w = follow_command(
        y_e=y_e, theta_e=theta_e, kappa_r=kappa_r, lcu=lcu, direction=direction, k1=law[Law.k1],
        k2=law[Law.k2], l_c=law[Law.l_c], wheelbase=law[Law.wheelbase], cu_robot=law[Law.cu_robot],
        lcu_V=law[Law.lcu_V], safety_factor=law[Law.safety_factor], V=law[Law.V], v_cap=cap,
        alpha_max=law[Law.alpha_max],
    )  # fmt: skip
    limited_candidates(
        v, w, v_prev, w_prev, dv=law[Law.dv], dw=law[Law.dw], v_max=law[Law.v_max], w_max=law[Law.w_max],
        table=table,
    )  # fmt: skip
    row = first_braking_safe(check, x, y, th, table, margin)
    return s, y_e, theta_e, kappa_r, lcu, row, v, w
