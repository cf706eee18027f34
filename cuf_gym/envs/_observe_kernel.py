"""The environments' one observation call: the path projections of the true and the
sensed position, the estimated field's values, every part's physical quantities and their
encoding, in one compiled call (one Numba dispatch at every reset and step, no Python work
per observation entry). :meth:`cuf_gym.envs.base.RobotEnv._observe` is its only caller.

Each part's quantities are written here once, in :func:`_quantities`; their encoding is
:func:`~._observation_kernels.encode_into`, also the one behind
:meth:`~.observation.ObservationCodec.encode`.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
from numba import njit

from .._jit import kernel
from ..geometry.kinematics import wrap_kernel
from ..lcu._field_kernels import observe_point, pair_point
from ..path import _project_two_kernel
from ._observation_kernels import (
    AHEAD_TIMES,
    PART_GOAL,
    PART_LCU,
    PART_LCU_AHEAD,
    PART_LCU_ROBOT,
    PART_NOISE,
    PART_PATH,
    PART_POSE,
    PART_TIME,
    PART_VELOCITY,
    S_N_PARTS,
    S_N_RAYS,
    S_PARTS,
    S_V_MAX,
    encode_into,
)

__all__ = ["ObservedState", "observe"]


class ObservedState(NamedTuple):
    """The state an observation is made of, in the order of :func:`observe`'s arguments
    (pass it as ``*state``); poses world frame [unit, unit, rad]."""

    x: float  #: true pose
    y: float
    theta: float
    xo: float  #: sensed pose
    yo: float
    tho: float
    lo: float  #: arc-length window [unit] of the true position's projection
    hi: float
    lo_o: float  #: arc-length window [unit] of the sensed position's projection
    hi_o: float
    v: float  #: current command [unit/s, rad/s]
    w: float
    time_left: float  #: [s]
    direction: float  #: +1 forward along the path, -1 backward
    cu_robot: float  #: bound of the wheel-speed noise
    gx: float  #: goal pose (the ``goal`` part)
    gy: float
    gth: float


#: Fields of :class:`ObservedState`: where the field's record starts in :func:`observe`'s
#: ``args``.
_N_STATE = len(ObservedState._fields)


@kernel(inline=True)
def _observes_lcu(spec):
    """Whether the spec has a part made of the field's values at the sensed pose."""
    for p in range(int(spec[S_N_PARTS])):
        code = int(spec[S_PARTS + p])
        if code == PART_LCU or code == PART_LCU_ROBOT:
            return True
    return False


@kernel(inline=True)
def _ahead_min(profile, step, s, direction, horizon):
    """Minimum of the field's ``profile`` along the path (values every ``step`` [unit] of
    arc length from 0) over ``[s, s + direction horizon]``, both ends rounded outward."""
    n = profile.shape[0]
    a = s / step
    b = (s + direction * horizon) / step
    lo = int(math.floor(min(a, b)))
    hi = int(math.ceil(max(a, b)))
    lo = 0 if lo < 0 else (n - 1 if lo > n - 1 else lo)
    hi = 0 if hi < 0 else (n - 1 if hi > n - 1 else hi)
    best = profile[lo]
    for i in range(lo + 1, hi + 1):
        if profile[i] < best:
            best = profile[i]
    return best


@kernel
def _quantities(spec, st, proj, f, lidar, profile, profile_step, q):
    """The physical quantities of every part of ``spec``, in order, into ``q`` (as
    :meth:`~.observation.ObservationCodec.encode` lists them).

    ``st``: :class:`ObservedState`; ``proj``: the flat projections ``(s, y_e, theta_R,
    kappa_R)`` of the true then the sensed position; ``f``: the field's observation values
    (:func:`~cuf_gym.lcu._field_kernels.observe_point`); ``lidar``: the ranges [unit];
    ``profile``: the field along the path, every ``profile_step`` [unit] (``lcu_ahead``)."""
    i = 0
    tho = st.tho
    for p in range(int(spec[S_N_PARTS])):
        code = int(spec[S_PARTS + p])
        if code == PART_POSE:
            q[i], q[i + 1], q[i + 2] = st.xo, st.yo, tho
            i += 3
        elif code == PART_VELOCITY:
            q[i], q[i + 1] = st.v, st.w
            i += 2
        elif code == PART_PATH:  # y_e, theta_e, kappa_R, s of the sensed position
            q[i], q[i + 1], q[i + 2] = proj[5], wrap_kernel(tho - wrap_kernel(proj[6])), proj[7]
            q[i + 3], q[i + 4] = proj[4], st.direction
            i += 5
        elif code == PART_GOAL:  # distance, bearing (robot frame), heading error
            dx, dy = st.gx - st.xo, st.gy - st.yo
            q[i], q[i + 1], q[i + 2] = math.hypot(dx, dy), math.atan2(dy, dx) - tho, tho - st.gth
            i += 3
        elif code == PART_LCU:
            for e in range(5):
                q[i + e] = f[e]
            q[i + 5] = wrap_kernel(f[5] - tho)
            i += 6
        elif code == PART_LCU_ROBOT:  # the gradient turned into the robot frame
            c, s = math.cos(tho), math.sin(tho)
            q[i], q[i + 1] = f[0], f[1]
            q[i + 2], q[i + 3] = c * f[2] + s * f[3], c * f[3] - s * f[2]
            q[i + 4], q[i + 5] = f[4], wrap_kernel(f[5] - tho)
            i += 6
        elif code == PART_LCU_AHEAD:
            for e in range(3):
                horizon = AHEAD_TIMES[e] * spec[S_V_MAX]
                q[i + e] = _ahead_min(profile, profile_step, proj[4], st.direction, horizon)
            i += 3
        elif code == PART_NOISE:
            q[i] = st.cu_robot
            i += 1
        elif code == PART_TIME:
            q[i] = st.time_left
            i += 1
        else:  # lidar
            for e in range(int(spec[S_N_RAYS])):
                q[i + e] = lidar[e]
            i += int(spec[S_N_RAYS])


@njit(cache=True)
def observe(spec, samples, lidar, profile, profile_step, n_scan, n_refine, deciders, f, obs,
            *args):  # fmt: skip  # pragma: no cover
    """The observation of a state into ``obs`` (float32, the parts of the codec ``spec``,
    :func:`~._observation_kernels.spec_vector`) and the field's values into ``f`` ``(8,)``.

    ``args``: an :class:`ObservedState`, then the field's
    :class:`~cuf_gym.lcu._field_kernels.BothDirections`. ``samples``: the path's rows
    (:attr:`cuf_gym.path.ReferencePath.samples`). ``f`` also holds the search's memory:
    ``f[5]`` (the last heading of the maximum) hints it, as ``deciders`` do
    (:meth:`cuf_gym.lcu.LCUField.search_state`). With an LCU part, ``f`` gets
    :func:`~cuf_gym.lcu._field_kernels.observe_point` of the sensed and the true pose (the
    features at the sensed pose, then the forward and backward LCU at the true one), else
    ``f[6:]`` the forward and backward LCU at the true pose only.

    Returns the projections ``(s, y_e, theta_R, kappa_R)`` of the true then the sensed
    position (:func:`cuf_gym.path._project_two_kernel`), flat."""
    st = ObservedState(*args[:_N_STATE])
    field = args[_N_STATE:]
    proj = _project_two_kernel(samples, st.x, st.y, st.lo, st.hi, st.xo, st.yo, st.lo_o, st.hi_o)
    if _observes_lcu(spec):
        observe_point(*field, st.xo, st.yo, st.tho, st.x, st.y, st.theta, n_scan, n_refine, f[5], deciders, f)
    else:
        f[6], f[7] = pair_point(*field, st.x, st.y, st.theta)
    q = np.empty(obs.shape[0])  # at most one quantity an entry
    _quantities(spec, st, proj, f, lidar, profile, profile_step, q)
    encode_into(spec, q, obs)
    return proj
