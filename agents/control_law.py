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
"""

from __future__ import annotations

import math

from cuf_gym.safe_speed import required_lcu, safe_speed

__all__ = [
    "commanded_curvature",
    "reference_curvature",
    "k2_from_sensing",
    "lyapunov",
    "omega_error",
    "required_lcu",
    "safe_speed",
]


def omega_error(v: float, y_e: float, theta_e: float, k1: float, k2: float, l_c: float) -> float:
    """Control law (6.6): ``w_e = -(k1 v / l_c) atan(y_e / l_c) - (k2 |v| / l_c) theta_e``
    [rad/s] (see the module docstring for the ``1 / l_c`` of the heading term)."""
    return -(k1 * v / l_c) * math.atan(y_e / l_c) - (k2 * abs(v) / l_c) * theta_e


def reference_curvature(kappa_r: float, y_e: float, theta_e: float) -> float:
    """Curvature ``w_R / v`` [1/unit] of the reference turn rate (6.4): ``w_R = kappa_R
    v_R`` with ``v_R = v cos(theta_e) / (1 - kappa_R y_e)``. Valid while ``|y_e| <
    1 / |kappa_R|``; beyond (the robot past the path's centre of curvature, where the
    projection degenerates) it is 0."""
    denom = 1.0 - kappa_r * y_e
    return kappa_r * math.cos(theta_e) / denom if denom > 1e-6 else 0.0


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
