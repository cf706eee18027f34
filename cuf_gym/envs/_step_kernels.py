"""Compiled calls of the environment step that span two objects: here, the path
projections and the field's observation values of :class:`~cuf_gym.envs.PathFollowingEnv`
in one call (one Numba dispatch, not two, at every step)."""

from __future__ import annotations

from numba import njit

from ..lcu._field_kernels import observe_point
from ..path import _project_two_kernel

__all__ = ["project_and_observe"]


@njit(cache=True)
def project_and_observe(samples, lo, hi, lo_o, hi_o, x, y, th, xo, yo, tho, n_scan, n_refine, hint, out,
                        *field):  # fmt: skip  # pragma: no cover - numba
    """The projections of the true position ``(x, y)`` (arc-length window ``[lo, hi]``)
    and the sensed one ``(xo, yo)`` (``[lo_o, hi_o]``) on the path of ``samples``
    (:func:`cuf_gym.path._project_two_kernel`: the flat ``(s_R, y_e, theta_R, kappa_R)``
    of each), and :meth:`cuf_gym.lcu.LCUField._observation` of the sensed and the true pose
    into ``out`` (``field``: the field's ``_both()``; ``n_scan``, ``n_refine`` and ``hint``
    the search over heading): the same values as those two calls."""
    proj = _project_two_kernel(samples, x, y, lo, hi, xo, yo, lo_o, hi_o)
    observe_point(*field, xo, yo, tho, x, y, th, n_scan, n_refine, hint, out)
    return proj
