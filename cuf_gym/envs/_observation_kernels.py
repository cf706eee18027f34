"""Compiled encoding of observations: the one implementation of the entries of each part
(:mod:`.observation`'s table), called by :meth:`.observation.ObservationCodec.encode`
and, inside the env's one compiled observation call, by :mod:`._observe_kernel`.

An encoding is described by a *spec* vector (float64, :func:`spec_vector`), read through
the indices ``S_*`` below, followed by the codes ``PART_*`` of its parts in order; the
physical quantities come as one flat float64 array in that order (each part's
quantities as :meth:`~.observation.ObservationCodec.encode` lists them).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from .._jit import kernel

__all__ = [
    "GRAD_SCALE",
    "LCU_SCALE",
    "AHEAD_TIMES",
    "PART_CODES",
    "QUANTITY_COUNTS",
    "Y_E_SCALE",
    "encode_into",
    "spec_vector",
]

#: Scale of the lateral error ``y_e`` in the path part [unit].
Y_E_SCALE = 2.0
#: Scale of the LCU values in the lcu part (dimensionless).
LCU_SCALE = 1.0
#: Scale of the LCU gradient in the lcu part [1/unit].
GRAD_SCALE = 1.0

#: The parts in observation order, each with its code in a spec (its index here) and its
#: number of physical quantities (lidar: one per ray, ``-1`` here).
PARTS: tuple[tuple[str, int], ...] = (
    ("pose", 3),
    ("velocity", 2),
    ("path", 5),
    ("goal", 3),
    ("lcu", 6),
    ("lcu_robot", 6),
    ("lcu_ahead", 3),
    ("noise", 1),
    ("time", 1),
    ("lidar", -1),
)
#: The code of each part in a spec.
PART_CODES = {name: code for code, (name, _) in enumerate(PARTS)}
#: Physical quantities of each fixed-size part.
QUANTITY_COUNTS = {name: n for name, n in PARTS if n >= 0}
(PART_POSE, PART_VELOCITY, PART_PATH, PART_GOAL, PART_LCU, PART_LCU_ROBOT, PART_LCU_AHEAD, PART_NOISE,
 PART_TIME, PART_LIDAR) = (PART_CODES[name] for name, _ in PARTS)  # fmt: skip
#: Look-ahead of the ``lcu_ahead`` part: the arc lengths ahead on the path are these times
#: at the speed limit, ``t v_max`` [s].
AHEAD_TIMES = (2.5, 5.0, 10.0)

# Indices of the spec vector (compile-time constants in the kernels).
S_CX, S_CY, S_HX, S_HY = 0, 1, 2, 3  #: workspace centre and half extents [unit]
S_V_MAX, S_W_MAX, S_L_C = 4, 5, 6  #: [unit/s], [rad/s], characteristic length [unit]
S_LENGTH, S_TIME_LIMIT, S_LIDAR_RANGE = 7, 8, 9  #: path length [unit], [s], [unit]
S_N_RAYS, S_N_PARTS = 10, 11  #: lidar rays; parts, whose codes follow
S_PARTS = 12


def spec_vector(
    parts: tuple[str, ...],
    scales: tuple[float, float, float, float],
    v_max: float,
    w_max: float,
    l_c: float,
    path_length: float,
    time_limit: float,
    lidar_range: float,
    n_rays: int,
) -> np.ndarray:
    """The spec of an encoding, each entry at its ``S_*`` index: ``scales`` the workspace
    centre and half extents ``(cx, cy, hx, hy)`` [unit], then the codec's scales
    (:class:`~.observation.ObservationCodec`), and from ``S_PARTS`` the parts' codes in
    order."""
    out = np.empty(S_PARTS + len(parts), dtype=np.float64)
    out[S_CX], out[S_CY], out[S_HX], out[S_HY] = scales
    out[S_V_MAX], out[S_W_MAX], out[S_L_C] = v_max, w_max, l_c
    out[S_LENGTH], out[S_TIME_LIMIT], out[S_LIDAR_RANGE] = path_length, time_limit, lidar_range
    out[S_N_RAYS], out[S_N_PARTS] = n_rays, len(parts)
    out[S_PARTS:] = [PART_CODES[p] for p in parts]
    return out


@kernel(inline=True)
def _clip(x, lo, hi):
    """``x`` clipped to ``[lo, hi]`` (``nan`` stays ``nan``)."""
    return lo if x < lo else (hi if x > hi else x)


@njit(cache=True)
def encode_into(spec, q, out):  # pragma: no cover - numba
    """The entries of the observation of the quantities ``q`` (float64, the spec's parts
    in order) into ``out`` (float32, rounded to nearest), by the table of
    :mod:`.observation`."""
    i = 0  # next quantity
    k = 0  # next entry
    for p in range(int(spec[S_N_PARTS])):
        code = int(spec[S_PARTS + p])
        if code == PART_POSE:
            out[k] = _clip((q[i] - spec[S_CX]) / spec[S_HX], -1.0, 1.0)
            out[k + 1] = _clip((q[i + 1] - spec[S_CY]) / spec[S_HY], -1.0, 1.0)
            out[k + 2] = math.cos(q[i + 2])
            out[k + 3] = math.sin(q[i + 2])
            i += 3
            k += 4
        elif code == PART_VELOCITY:
            out[k] = q[i] / spec[S_V_MAX]
            out[k + 1] = q[i + 1] / spec[S_W_MAX]
            i += 2
            k += 2
        elif code == PART_PATH:  # y_e, theta_e, kappa_R, s, direction
            y_e = q[i]
            kl = q[i + 2] * spec[S_L_C]
            out[k] = y_e / (abs(y_e) + Y_E_SCALE)
            out[k + 1] = q[i + 1] / math.pi
            out[k + 2] = kl / (abs(kl) + 1.0)
            out[k + 3] = _clip(q[i + 3] / spec[S_LENGTH], 0.0, 1.0)
            out[k + 4] = q[i + 4]
            i += 5
            k += 5
        elif code == PART_GOAL:  # distance, bearing, heading error
            d = q[i]
            out[k] = d / (d + spec[S_L_C])
            out[k + 1] = math.cos(q[i + 1])
            out[k + 2] = math.sin(q[i + 1])
            out[k + 3] = math.cos(q[i + 2])
            out[k + 4] = math.sin(q[i + 2])
            i += 3
            k += 5
        elif code == PART_LCU or code == PART_LCU_ROBOT:
            # forward, backward, gradient (world or robot frame), max over heading, relative heading
            for e in range(5):
                x = q[i + e]
                out[k + e] = x / (abs(x) + (GRAD_SCALE if e == 2 or e == 3 else LCU_SCALE))
            out[k + 5] = math.cos(q[i + 5])
            out[k + 6] = math.sin(q[i + 5])
            i += 6
            k += 7
        elif code == PART_LCU_AHEAD:
            for e in range(3):
                out[k + e] = q[i + e] / (abs(q[i + e]) + LCU_SCALE)
            i += 3
            k += 3
        elif code == PART_NOISE:
            out[k] = _clip(q[i], 0.0, 1.0)
            i += 1
            k += 1
        elif code == PART_TIME:
            out[k] = _clip(q[i] / spec[S_TIME_LIMIT], 0.0, 1.0)
            i += 1
            k += 1
        else:  # lidar
            for e in range(int(spec[S_N_RAYS])):
                out[k + e] = q[i + e] / spec[S_LIDAR_RANGE]
            i += int(spec[S_N_RAYS])
            k += int(spec[S_N_RAYS])
