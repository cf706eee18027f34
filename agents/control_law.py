"""The path-following control law and safe speed of the seed's chapter 6 (docs/following.md).

Path frame at the reference point R (the projection of the robot on the path): ``y_e``
lateral offset [unit], positive on the left of the path direction; ``theta_e`` heading
error [rad]; ``kappa_R`` path curvature at R [1/unit]. All functions take plain floats.

The law (6.6) here is ``w_e = -(v / l_c) k1 atan(y_e / l_c) - (|v| / l_c) k2 theta_e``:
both terms carry ``1 / l_c``. An earlier specification wrote the heading term as
``k2 |v| theta_e``; the ``1 / l_c`` is the seed's own form, which its equations need: its (6.16) bound on
``k2`` (the noise term of (6.15) carries ``k1 / l_c``, so ``k2`` must too), its curvature
(6.17) ``(1 / l_c)(-k1 atan(y_e / l_c) - sign(v) k2 theta_e)``, and its reported
convergence (with that form and the seed's gains the slow mode decays at
``k1 / (k2 l_c^2)`` per unit of path: 10 units of lateral error take hundreds of seconds,
against the 50 s of the seed's Fig. 6.2; docs/following.md §Control law). That form is
this one with ``k2 / l_c`` for ``k2``; the Lyapunov argument (6.7)-(6.11) holds for both, with
``V' = -(k2 |v| / l_c) theta_e sin(theta_e) <= 0`` for either sign of ``v``.

:func:`reference_curvature`, :func:`commanded_curvature`, :func:`stoppable_rate` and
:func:`follow_command` are compiled (Numba) for floats: called from Python as they are,
and inlined into the follower's compiled control cycle (:mod:`agents._follower_kernels`).
"""

from __future__ import annotations

import math

from cuf_gym._jit import kernel
from cuf_gym.safe_speed import required_lcu, safe_speed

__all__ = [
    "commanded_curvature",
    "follow_command",
    "reference_curvature",
    "k2_from_sensing",
    "lyapunov",
    "omega_error",
    "required_lcu",
    "safe_speed",
    "stoppable_rate",
]


def omega_error(v: float, y_e: float, theta_e: float, k1: float, k2: float, l_c: float) -> float:
    """Control law (6.6): ``w_e = -(k1 v / l_c) atan(y_e / l_c) - (k2 |v| / l_c) theta_e``
    [rad/s] (see the module docstring for the ``1 / l_c`` of the heading term)."""
    return -(k1 * v / l_c) * math.atan(y_e / l_c) - (k2 * abs(v) / l_c) * theta_e


@kernel(inline=True)
def reference_curvature(kappa_r: float, y_e: float, theta_e: float) -> float:
    """Curvature ``w_R / v`` [1/unit] of the reference turn rate (6.4): ``w_R = kappa_R
    v_R`` with ``v_R = v cos(theta_e) / (1 - kappa_R y_e)``. Valid while ``|y_e| <
    1 / |kappa_R|``; beyond (the robot past the path's centre of curvature, where the
    projection degenerates) it is 0."""
    denom = 1.0 - kappa_r * y_e
    return kappa_r * math.cos(theta_e) / denom if denom > 1e-6 else 0.0


@kernel(inline=True)
def commanded_curvature(
    y_e: float, theta_e: float, kappa_r: float, direction: int, k1: float, k2: float, l_c: float
) -> float:
    """Curvature ``w / v`` [1/unit] of ``w = w_R + w_e`` with (6.4) and (6.6).

    Both terms are proportional to ``v``, so the curvature depends only on the errors,
    the gains and the sign of ``v`` (6.17): ``kappa_R cos(theta_e) / (1 - kappa_R y_e)
    - (k1 atan(y_e / l_c) + direction k2 theta_e) / l_c``.
    """
    return (
        reference_curvature(kappa_r, y_e, theta_e)
        - (k1 * math.atan(y_e / l_c) + direction * k2 * theta_e) / l_c
    )


@kernel(inline=True)
def stoppable_rate(rate: float, error: float, alpha_max: float) -> float:
    """A turn ``rate`` [rad/s] that reduces a heading ``error`` [rad], limited so that the
    angular acceleration limit ``alpha_max`` [rad/s^2] can still stop it at zero error
    (``|w| <= sqrt(2 alpha_max |error|)``): the law (6.6) assumes instant turn rates, and a
    long robot overshooting its heading sweeps its nose into the walls. A rate that turns
    away from zero error is returned as it is."""
    if rate * error >= 0.0:  # turning away from zero error: nothing to stop
        return rate
    cap = math.sqrt(2.0 * alpha_max * abs(error))
    return max(-cap, min(cap, rate))


@kernel(inline=True)
def follow_command(
    y_e: float,
    theta_e: float,
    kappa_r: float,
    lcu: float,
    direction: int,
    k1: float,
    k2: float,
    l_c: float,
    wheelbase: float,
    cu_robot: float,
    lcu_V: float,
    safety_factor: float,
    V: float,
    v_cap: float,
    alpha_max: float,
) -> tuple[float, float]:
    """The following command ``(v, w)`` [unit/s, rad/s] of Algorithm 6.2 step 4: ``w = w_R
    + w_e`` ((6.4), (6.6), :func:`commanded_curvature`) at the safe speed (6.24) for the
    estimated LCU ``lcu`` (computed for speed ``lcu_V``), no faster than ``V`` and
    ``v_cap`` [unit/s], in ``direction`` (+1 forward, -1 backward), with the turn toward
    the heading at which (6.6) asks for ``w_e = 0`` kept stoppable (:func:`stoppable_rate`
    with ``alpha_max`` [rad/s^2])."""
    kappa = commanded_curvature(y_e, theta_e, kappa_r, direction, k1, k2, l_c)
    lcu_req = required_lcu(kappa, wheelbase, cu_robot)
    v = direction * min(safe_speed(lcu, lcu_req, lcu_V, safety_factor, V), v_cap)
    w_ref = reference_curvature(kappa_r, y_e, theta_e) * v
    settle = -direction * (k1 / k2) * math.atan(y_e / l_c)  # the heading error where w_e = 0
    w_e = stoppable_rate(kappa * v - w_ref, theta_e - settle, alpha_max)
    return v, w_ref + w_e


def lyapunov(y_e: float, theta_e: float, k1: float, l_c: float) -> float:
    """Lyapunov function (6.7): ``k1 [r atan r - ln(1 + r^2) / 2] + 1 - cos theta_e``,
    ``r = y_e / l_c``; non-increasing along noise-free closed-loop motion (6.11):
    ``V' = -(k2 |v| / l_c) theta_e sin(theta_e)``."""
    r = y_e / l_c
    return k1 * (r * math.atan(r) - 0.5 * math.log1p(r * r)) + 1.0 - math.cos(theta_e)


def k2_from_sensing(k1: float, l_c: float, dy: float, dtheta: float, margin: float = 1.001) -> float:
    """Gain ``k2`` that satisfies (6.16) for sensing errors bounded by ``dy`` [unit] and
    ``dtheta`` [rad]: ``k2 > k1 |atan(y^/l_c) - atan(y/l_c)| / |theta^|``. The largest
    change of ``atan(y / l_c)`` over an interval of width ``dy`` is ``2 atan(dy / (2 l_c))``
    (the interval centred on 0), and ``|theta^|`` is taken at its bound ``dtheta``; ``margin``
    makes the inequality strict. (Seed: ``dy = 1``, ``dtheta = 0.1``, ``l_c = 10``,
    ``k1 = 10`` give ``k2 > 9.99``; the seed used 10.)"""
    if min(k1, l_c, dy, dtheta) <= 0:
        raise ValueError("k1, l_c, dy and dtheta must be positive")
    return margin * k1 * 2.0 * math.atan(dy / (2.0 * l_c)) / dtheta
