"""The search over heading of the estimated field written out plainly: the reference that
pins :meth:`cuf_gym.lcu.LCUField.max_over_theta` (and the maximum inside
:meth:`~cuf_gym.lcu.LCUField.features`), bit for bit (``tests/test_hot_loop_equivalence.py``).
"""

from __future__ import annotations

import math

from cuf_gym.lcu.field import LCUField


def max_over_heading(
    field: LCUField, x: float, y: float, n_scan: int, n_refine: int
) -> tuple[float, float]:
    """The search of ``LCUField.max_over_theta`` written out plainly: every heading
    evaluated in full by ``LCUField._value``, no cuts."""
    step = 2.0 * math.pi / n_scan
    invphi = (math.sqrt(5.0) - 1.0) / 2.0
    best, best_t = -1.0, 0.0
    for s in range(n_scan):
        t = -math.pi + s * step
        v = field._value(x, y, t)
        if v > best:
            best, best_t = v, t
    a, b = best_t - step, best_t + step
    c, d = b - invphi * (b - a), a + invphi * (b - a)
    vc, vd = field._value(x, y, c), field._value(x, y, d)
    for i in range(n_refine):  # the better heading of a pair stays in the next pair
        if vc >= vd:
            if vc > best:
                best, best_t = vc, c
            if i == n_refine - 1:
                break
            b, d, vd = d, c, vc
            c = b - invphi * (b - a)
            vc = field._value(x, y, c)
        else:
            if vd > best:
                best, best_t = vd, d
            if i == n_refine - 1:
                break
            a, c, vc = c, d, vd
            d = a + invphi * (b - a)
            vd = field._value(x, y, d)
    return best, math.atan2(math.sin(best_t), math.cos(best_t))
