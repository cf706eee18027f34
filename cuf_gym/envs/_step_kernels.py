"""Compiled calls of the environment step that span several objects: here, the path
projections, the field's observation values and the encoded observation of
:class:`~cuf_gym.envs.PathFollowingEnv` in one call (one Numba dispatch at every step,
and no Python work per observation entry)."""

from __future__ import annotations

import numpy as np
from numba import njit

from ..geometry.kinematics import wrap_kernel
from ..lcu._field_kernels import observe_point
from ..path import _project_two_kernel
from ._observation_kernels import (
    PART_LCU,
    PART_PATH,
    PART_POSE,
    PART_VELOCITY,
    S_N_PARTS,
    S_PARTS,
    encode_into,
)

__all__ = ["STEP_ENCODED_PARTS", "project_and_observe"]

#: The observation parts :func:`project_and_observe` can encode.
STEP_ENCODED_PARTS = frozenset({"pose", "velocity", "path", "lcu", "time"})


@njit(cache=True)
def project_and_observe(samples, lo, hi, lo_o, hi_o, x, y, th, xo, yo, tho, n_scan, n_refine, hint, deciders,
                        out, spec, v, w, time_left, direction, obs, *field):  # fmt: skip  # pragma: no cover
    """The projections of the true position ``(x, y)`` (arc-length window ``[lo, hi]``)
    and the sensed one ``(xo, yo)`` (``[lo_o, hi_o]``) on the path of ``samples``
    (:func:`cuf_gym.path._project_two_kernel`: the flat ``(s_R, y_e, theta_R, kappa_R)``
    of each), and :meth:`cuf_gym.lcu.LCUField._observation` of the sensed and the true pose
    into ``out`` (``field``: the field's ``_both()``; ``n_scan``, ``n_refine``, ``hint``
    and ``deciders`` the search over heading): the same values as those two calls.

    Unless ``obs`` is empty, also the observation (float32, parts of
    :data:`STEP_ENCODED_PARTS` only) of the codec ``spec``
    (:func:`~._observation_kernels.spec_vector`) into ``obs``: the sensed pose, the
    command ``(v, w)``, the sensed pose's path errors (``direction`` +-1), those LCU
    values, and ``time_left`` [s], as ``PathFollowingEnv`` passes them to the codec."""
    proj = _project_two_kernel(samples, x, y, lo, hi, xo, yo, lo_o, hi_o)
    observe_point(*field, xo, yo, tho, x, y, th, n_scan, n_refine, hint, deciders, out)
    if obs.shape[0] > 0:
        n = int(spec[S_N_PARTS])
        q = np.empty(6 * n)  # at most 6 quantities a part
        i = 0
        for p in range(n):
            code = int(spec[S_PARTS + p])
            if code == PART_POSE:
                q[i], q[i + 1], q[i + 2] = xo, yo, tho
                i += 3
            elif code == PART_VELOCITY:
                q[i], q[i + 1] = v, w
                i += 2
            elif code == PART_PATH:  # y_e, theta_e, kappa_R, s of the sensed position
                q[i], q[i + 1], q[i + 2] = proj[5], wrap_kernel(tho - wrap_kernel(proj[6])), proj[7]
                q[i + 3], q[i + 4] = proj[4], direction
                i += 5
            elif code == PART_LCU:
                q[i : i + 5] = out[:5]
                q[i + 5] = wrap_kernel(out[5] - tho)
                i += 6
            else:  # time
                q[i] = time_left
                i += 1
        encode_into(spec, q, obs)
    return proj
