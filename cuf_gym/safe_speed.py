"""The seed's safe linear velocity (6.18)-(6.24): how fast a robot with control
uncertainty ``CU`` may go where the estimated LCU is known.

A straight nominal motion with uncertainty ``LCU`` spans curvatures ``|kappa| <= 2 LCU /
B`` (6.19); a commanded curvature ``kappa`` perturbed by ``CU`` needs
``LCU_req(kappa)`` (6.21)-(6.23); LCU roughly doubles when the speed halves, so the
speed ``V LCU_V(q) / (SF LCU_req)`` (6.24) keeps about ``SF`` times the required LCU.
Used by the robust follower (``agents``) and the safety shield
(:mod:`cuf_gym.wrappers.safety_shield`). Both functions are compiled (Numba) for floats:
called from Python as they are, and inlined into the follower's compiled control cycle.
"""

from __future__ import annotations

import math

from ._jit import kernel

__all__ = ["required_lcu", "safe_speed"]


@kernel(inline=True)
def required_lcu(kappa: float, wheelbase: float, cu_robot: float) -> float:
    """LCU needed to follow curvature ``kappa`` [1/unit] with control uncertainty
    ``cu_robot`` (6.21)-(6.23): ``(|kappa| B + 2 CU) / (2 + |kappa| B CU)``; equals ``CU``
    for a straight line and tends to ``1 / CU`` as ``|kappa|`` grows."""
    if math.isinf(kappa):  # turning in place
        return 1.0 / cu_robot if cu_robot > 0 else math.inf
    kb = abs(kappa) * wheelbase
    return (kb + 2.0 * cu_robot) / (2.0 + kb * cu_robot)


@kernel(inline=True)
def safe_speed(
    lcu: float, lcu_required: float, V: float, safety_factor: float, v_cap: float | None = None
) -> float:
    """Speed magnitude (6.24) [unit/s]: ``V LCU_V / (SF LCU_req)``, at most ``v_cap``.

    :param lcu: ``LCU_V``, the LCU at the pose for the nominal speed ``V``.
    :param V: the speed the LCU was computed for [unit/s] (the field's ``V``).
    :param v_cap: the highest speed to command [unit/s]; ``None``: ``V``.

    LCU roughly doubles when the speed halves (docs/definitions.md §LCU and CCU:
    ``LCU(q; cV, T) = LCU(q; V, cT)``), so running at this speed gives the robot about
    ``SF`` times the required LCU."""
    cap = V if v_cap is None else v_cap
    if lcu <= 0.0:
        return 0.0
    if lcu_required <= 0.0:  # a robot without control uncertainty
        return cap
    return min(cap, V * lcu / (safety_factor * lcu_required))
