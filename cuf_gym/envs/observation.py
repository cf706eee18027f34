"""Observations: named parts, their bounds, flat / dict spaces, and the codec between
physical quantities and normalized entries.

An observation is the concatenation, in a fixed order, of *parts*; every entry lies in
``[-1, 1]`` (or ``[0, 1]``). The entries of each part (``l_c`` the robot's
characteristic length; ``sq(x, c) = x / (|x| + c)``, an invertible squashing of the real
line onto ``(-1, 1)`` that is linear with slope ``1 / c`` near 0):

========== ====================================================================
part       entries
========== ====================================================================
pose       ``(x - x_c) / h_x``, ``(y - y_c) / h_y`` (workspace bounds centre and
           half extents, clipped to ``[-1, 1]``), ``cos theta``, ``sin theta``
           of the **observed** (noisy) pose, world frame
velocity   ``v / v_max``, ``w / w_max`` of the current command
path       ``sq(y_e, 2 unit)``, ``theta_e / pi``, ``sq(kappa_R l_c, 1)``,
           ``s / length`` (in ``[0, 1]``), direction of motion ``+-1``
goal       ``d / (d + l_c)`` (in ``[0, 1)``), ``cos``/``sin`` of the goal bearing
           in the robot frame, ``cos``/``sin`` of ``theta - theta_goal``
lcu        ``sq(LCU, 1)`` forward and backward (in ``[0, 1)``; 0.2 reads 0.17,
           1 reads 0.5), ``sq(dLCU/dx, 1)``, ``sq(dLCU/dy, 1)`` [gradient in
           1/unit, world frame], ``sq(max over heading, 1)``, ``cos``/``sin`` of
           ``theta_m - theta`` (the heading of that maximum relative to the robot's),
           all at the observed pose
lcu_robot  as ``lcu``, with the gradient in the robot frame: ``sq(dLCU/dx_r, 1)``
           along the heading, ``sq(dLCU/dy_r, 1)`` to the left
lcu_ahead  ``sq(min LCU, 1)`` over the path ahead (in ``[0, 1)``): the estimated LCU in
           the direction of motion at the path's poses from the sensed ``s`` to
           ``s + direction t v_max`` for ``t`` in :data:`AHEAD_TIMES` (2.5, 5, 10 s)
noise      ``cu_robot``, the bound of the wheel-speed noise (in ``[0, 1]``)
time       time left ``/ time_limit`` (in ``[0, 1]``)
lidar      ``n_rays`` ranges ``/ max_range`` (in ``[0, 1]``)
========== ====================================================================

:class:`ObservationCodec` encodes and decodes; it holds every scale, so an observation
can be decoded without the env (``env.unwrapped.task.codec``).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from functools import cached_property
from typing import Any

import numpy as np
from gymnasium import spaces
from numpy.typing import NDArray

from ._observation_kernels import (
    AHEAD_TIMES,
    GRAD_SCALE,
    LCU_SCALE,
    PARTS,
    QUANTITY_COUNTS,
    Y_E_SCALE,
    encode_into,
    spec_vector,
)

__all__ = [
    "GRAD_SCALE",
    "LCU_SCALE",
    "AHEAD_TIMES",
    "LCU_PARTS",
    "PART_ENTRIES",
    "PRESETS",
    "PRESETS_BY_VERSION",
    "Y_E_SCALE",
    "ObservationCodec",
    "ObservationLayout",
    "resolve_parts",
    "squash",
    "unsquash",
]


#: Names, lower and upper bounds of the entries of each fixed-size part.
PART_ENTRIES: dict[str, tuple[tuple[str, ...], tuple[float, ...], tuple[float, ...]]] = {
    "pose": (("x", "y", "cos_theta", "sin_theta"), (-1.0,) * 4, (1.0,) * 4),
    "velocity": (("v", "w"), (-1.0, -1.0), (1.0, 1.0)),
    "path": (
        ("y_e", "theta_e", "kappa_R", "progress", "direction"),
        (-1.0, -1.0, -1.0, 0.0, -1.0),
        (1.0,) * 5,
    ),
    "goal": (
        ("distance", "cos_bearing", "sin_bearing", "cos_heading_error", "sin_heading_error"),
        (0.0, -1.0, -1.0, -1.0, -1.0),
        (1.0,) * 5,
    ),
    "lcu": (
        ("lcu_forward", "lcu_backward", "grad_x", "grad_y", "lcu_max", "cos_theta_m", "sin_theta_m"),
        (0.0, 0.0, -1.0, -1.0, 0.0, -1.0, -1.0),
        (1.0,) * 7,
    ),
    "lcu_robot": (
        ("lcu_forward", "lcu_backward", "grad_forward", "grad_left", "lcu_max", "cos_theta_m", "sin_theta_m"),
        (0.0, 0.0, -1.0, -1.0, 0.0, -1.0, -1.0),
        (1.0,) * 7,
    ),
    "lcu_ahead": (("ahead_near", "ahead_mid", "ahead_far"), (0.0,) * 3, (1.0,) * 3),
    "noise": (("cu_robot",), (0.0,), (1.0,)),
    "time": (("time_left",), (0.0,), (1.0,)),
}
#: Parts in observation order; ``path``/``goal`` exist in one task each (``lcu_ahead``
#: with ``path``), ``lidar`` with rays.
PART_ORDER = tuple(name for name, _ in PARTS)
#: Parts made of the estimated field.
LCU_PARTS = frozenset({"lcu", "lcu_robot", "lcu_ahead"})
#: ``obs_mode`` presets of each observation version: the parts each takes, in
#: observation order, of those the env has (``"task"`` is ``path`` or ``goal``).
PRESETS_BY_VERSION: dict[int, dict[str, tuple[str, ...]]] = {
    0: {
        "full": ("pose", "velocity", "task", "lcu", "time", "lidar"),
        "no_lcu": ("pose", "velocity", "task", "time", "lidar"),
        "policy": ("velocity", "task", "lcu", "time", "lidar"),
        "policy_no_lcu": ("velocity", "task", "time", "lidar"),
    },
    1: {
        "full": ("pose", "velocity", "task", "lcu", "lcu_ahead", "noise", "time", "lidar"),
        "no_lcu": ("pose", "velocity", "task", "noise", "time", "lidar"),
        "policy": ("velocity", "task", "lcu_robot", "lcu_ahead", "noise", "time", "lidar"),
        "policy_no_lcu": ("velocity", "task", "noise", "time", "lidar"),
    },
}
#: The newest version's presets.
PRESETS = PRESETS_BY_VERSION[max(PRESETS_BY_VERSION)]


def squash(x: float, c: float) -> float:
    """``x / (|x| + c)``: the real line onto ``(-1, 1)``, ``c > 0`` the scale of ``x``."""
    return x / (abs(x) + c)


def unsquash(u: float, c: float) -> float:
    """Inverse of :func:`squash` (``|u| < 1``)."""
    return c * u / (1.0 - abs(u))


def resolve_parts(
    obs_mode: str | Sequence[str], task_part: str, n_rays: int, version: int = max(PRESETS_BY_VERSION)
) -> tuple[str, ...]:
    """The parts selected by ``obs_mode``, in observation order.

    Presets (:data:`PRESETS_BY_VERSION` of ``version``; version 1): ``"full"`` (pose,
    velocity, the task part, lcu, lcu_ahead with the path, noise, time, and lidar if
    ``n_rays > 0``), ``"no_lcu"`` (``"full"`` without the field's parts), ``"policy"``
    (velocity, the task part, lcu_robot, lcu_ahead, noise, time, lidar: no map-frame pose or
    direction, whose meaning changes from map to map: what a learned policy should see),
    ``"policy_no_lcu"`` (``"policy"`` without the field's parts). Version 0's presets have
    neither ``lcu_ahead``, ``lcu_robot`` nor ``noise`` (``"policy"``: velocity, the task
    part, lcu, time). Or a sequence of part names.
    """
    available = ["pose", "velocity", task_part, "lcu", "lcu_robot"]
    available += (["lcu_ahead"] if task_part == "path" else []) + ["noise", "time"]
    available += ["lidar"] if n_rays > 0 else []
    if version not in PRESETS_BY_VERSION:
        raise ValueError(f"unknown observation version {version!r}; known: {sorted(PRESETS_BY_VERSION)}")
    presets = PRESETS_BY_VERSION[version]
    if isinstance(obs_mode, str):
        if obs_mode not in presets:
            raise ValueError(
                f"unknown obs_mode {obs_mode!r}: use a preset {sorted(presets)} or a tuple of "
                f"part names from {available}"
            )
        wanted = [task_part if p == "task" else p for p in presets[obs_mode]]
        chosen = [p for p in available if p in wanted]
    else:
        chosen = list(obs_mode)
        unknown = [p for p in chosen if p not in available]
        if unknown or not chosen or len(set(chosen)) != len(chosen):
            hint = " (lidar needs n_rays > 0)" if "lidar" in unknown else ""
            raise ValueError(
                f"obs_mode parts {chosen} invalid: unknown {unknown}{hint}; choose distinct parts "
                f"from {available}"
            )
    return tuple(p for p in PART_ORDER if p in chosen)


class ObservationLayout:
    """Spaces and (un)packing for a tuple of parts.

    :param parts: part names in observation order (see :func:`resolve_parts`).
    :param n_rays: lidar rays (size of the ``lidar`` part).
    :param dict_obs: observations are ``dict`` of per-part arrays instead of one array.
    """

    def __init__(self, parts: tuple[str, ...], n_rays: int = 0, dict_obs: bool = False) -> None:
        self.parts = parts
        self.n_rays = int(n_rays) if "lidar" in parts else 0
        self.dict_obs = bool(dict_obs)
        self.entries: dict[str, tuple[str, ...]] = {}
        self.slices: dict[str, slice] = {}
        boxes: dict[str, spaces.Space] = {}
        lows: list[float] = []
        highs: list[float] = []
        for name in parts:
            if name == "lidar":
                labels = tuple(f"range_{k}" for k in range(n_rays))
                low, high = (0.0,) * n_rays, (1.0,) * n_rays
            else:
                labels, low, high = PART_ENTRIES[name]
            self.entries[name] = labels
            self.slices[name] = slice(len(lows), len(lows) + len(labels))
            boxes[name] = spaces.Box(np.array(low, np.float32), np.array(high, np.float32), dtype=np.float32)
            lows.extend(low)
            highs.extend(high)
        self.size = len(lows)
        self.space: spaces.Space = (
            spaces.Dict(boxes)
            if self.dict_obs
            else spaces.Box(np.array(lows, np.float32), np.array(highs, np.float32), dtype=np.float32)
        )

    @property
    def names(self) -> tuple[str, ...]:
        """Flat entry names ``"part.entry"`` in order."""
        return tuple(f"{p}.{e}" for p in self.parts for e in self.entries[p])

    def pack(self, flat: NDArray[np.float32]) -> NDArray[np.float32] | dict[str, NDArray[np.float32]]:
        """The observation of a new flat array of its entries (in order): that array, or
        with ``dict_obs`` a dict of copies of its parts."""
        if not self.dict_obs:
            return flat
        return {p: flat[s].copy() for p, s in self.slices.items()}

    def unpack(
        self, obs: NDArray | dict[str, NDArray], names: tuple[str, ...] | None = None
    ) -> dict[str, NDArray[np.float64]]:
        """Per-part ``float64`` arrays of an observation (flat array or dict): all parts,
        or only ``names``."""
        names = self.parts if names is None else names
        unknown = [p for p in names if p not in self.slices]
        if unknown:
            raise ValueError(f"observations of this env have no parts {unknown}; they have {self.parts}")
        if isinstance(obs, dict):
            missing = [p for p in names if p not in obs]
            if missing:
                raise ValueError(f"observation lacks parts {missing}")
            return {p: np.asarray(obs[p], dtype=np.float64).reshape(-1) for p in names}
        flat = np.asarray(obs, dtype=np.float64).reshape(-1)
        if flat.shape[0] != self.size:
            raise ValueError(f"observation has {flat.shape[0]} entries, expected {self.size}")
        return {p: flat[self.slices[p]] for p in names}


@dataclass(frozen=True)
class ObservationCodec:
    """Encodes physical quantities into observations of a :class:`ObservationLayout` and
    decodes them back, with every scale it needs (no env required).

    :param layout: the parts and spaces.
    :param bounds: workspace bounds ``(x_min, y_min, x_max, y_max)`` [unit], world frame.
    :param v_max: speed limit [unit/s]. :param w_max: turn-rate limit [rad/s].
    :param l_c: the robot's characteristic length [unit].
    :param path_length: length of the reference path [unit] (the ``path`` part).
    :param time_limit: episode time limit [s] (the ``time`` part).
    :param lidar_range: range of the lidar rays [unit].
    """

    layout: ObservationLayout
    bounds: tuple[float, float, float, float]
    v_max: float
    w_max: float
    l_c: float
    path_length: float
    time_limit: float
    lidar_range: float

    @cached_property
    def _scales(self) -> tuple[float, float, float, float]:
        x0, y0, x1, y1 = self.bounds
        return 0.5 * (x0 + x1), 0.5 * (y0 + y1), max(0.5 * (x1 - x0), 1.0), max(0.5 * (y1 - y0), 1.0)

    def encode(self, quantities: Mapping[str, Sequence[float]]) -> NDArray[np.float32] | dict[str, Any]:
        """The observation of ``quantities``, one entry per part of the layout:

        ``pose``: ``(x, y, theta)`` [unit, unit, rad]; ``velocity``: ``(v, w)`` [unit/s,
        rad/s]; ``path``: ``(y_e, theta_e, kappa_R, s, direction)`` [unit, rad, 1/unit,
        unit, +-1]; ``goal``: ``(d, bearing, heading_error)`` [unit, rad, rad];
        ``lcu``: ``(forward, backward, dLCU/dx, dLCU/dy, max over heading, theta_m -
        theta)`` [-, -, 1/unit, 1/unit, -, rad]; ``lcu_robot``: the same with the gradient
        in the robot frame (along the heading, to the left); ``lcu_ahead``: the three minima
        ahead [-]; ``noise``: ``(cu_robot,)``; ``time``: ``(time_left,)`` [s];
        ``lidar``: ranges [unit].

        :raises ValueError: a part with another number of quantities.
        """
        q: list[float] = []
        for part in self.layout.parts:
            values = quantities[part]
            count = QUANTITY_COUNTS.get(part, self.layout.n_rays)
            if len(values) != count:
                raise ValueError(f"the {part} part takes {count} quantities, got {len(values)}")
            q += values
        out = np.empty(self.layout.size, dtype=np.float32)
        encode_into(self.kernel_args(), np.array(q, dtype=np.float64), out)
        return self.layout.pack(out)

    def kernel_args(self) -> NDArray[np.float64]:
        """The spec of this codec's compiled encoding
        (:func:`~._observation_kernels.spec_vector`; built once)."""
        return self._spec

    @cached_property
    def _spec(self) -> NDArray[np.float64]:
        return spec_vector(
            self.layout.parts, self._scales, self.v_max, self.w_max, self.l_c, self.path_length,
            self.time_limit, self.lidar_range, self.layout.n_rays,
        )  # fmt: skip

    def pose(self, obs: NDArray | dict) -> NDArray[np.float64]:
        """The observed pose ``(x, y, theta)`` [unit, unit, rad], world frame, clipped to the
        workspace bounds: ``decode(obs)["pose"]`` without decoding the other parts."""
        layout = self.layout
        if type(obs) is np.ndarray and obs.shape == (layout.size,) and "pose" in layout.slices:
            i = layout.slices["pose"].start  # a flat observation: its 4 pose entries as floats
            px, py, c, s = obs[i : i + 4].tolist()
        else:
            px, py, c, s = layout.unpack(obs, ("pose",))["pose"]
        cx, cy, hx, hy = self._scales
        return np.array([cx + px * hx, cy + py * hy, math.atan2(s, c)])

    def decode(self, obs: NDArray | dict) -> dict[str, Any]:
        """Physical quantities carried by ``obs``; keys for the parts present: ``pose``
        (observed ``(x, y, theta)``), ``v``, ``w`` (current command); path: ``y_e``,
        ``theta_e``, ``kappa_R``, ``s``, ``direction``; goal: ``goal_distance``,
        ``goal_bearing``, ``goal_heading_error``; lcu (and lcu_robot): ``lcu_forward``,
        ``lcu_backward``, ``lcu_gradient`` ``(2,)`` (lcu_robot: ``lcu_gradient_robot``, robot
        frame), ``lcu_max``, ``theta_m_relative`` (and ``theta_m``, world frame, when the pose
        is present); lcu_ahead: ``lcu_ahead`` ``(3,)``; noise: ``cu_robot``; time:
        ``time_left`` [s]; lidar: ``lidar`` ranges
        [unit]. Values are float32 round-offs of the env's float64 quantities."""
        parts = self.layout.unpack(obs)
        out: dict[str, Any] = {}
        if "pose" in parts:
            out["pose"] = self.pose(obs)
        if "velocity" in parts:
            vn, wn = parts["velocity"]
            out["v"], out["w"] = float(vn) * self.v_max, float(wn) * self.w_max
        if "path" in parts:
            ye, te, ka, prog, d = parts["path"]
            out.update(
                y_e=unsquash(ye, Y_E_SCALE),
                theta_e=te * math.pi,
                kappa_R=unsquash(ka, 1.0) / self.l_c,
                s=prog * self.path_length,
                direction=int(round(d)),
            )
        if "goal" in parts:
            u, cb, sb, ch, sh = parts["goal"]
            out.update(
                goal_distance=unsquash(u, self.l_c) if u > 0 else 0.0,
                goal_bearing=math.atan2(sb, cb),
                goal_heading_error=math.atan2(sh, ch),
            )
        for part, key in (("lcu", "lcu_gradient"), ("lcu_robot", "lcu_gradient_robot")):
            if part not in parts:
                continue
            f, b, gx, gy, m, c, s = parts[part]
            rel = math.atan2(s, c)
            out.update(
                {key: np.array([unsquash(gx, GRAD_SCALE), unsquash(gy, GRAD_SCALE)])},
                lcu_forward=unsquash(f, LCU_SCALE),
                lcu_backward=unsquash(b, LCU_SCALE),
                lcu_max=unsquash(m, LCU_SCALE),
                theta_m_relative=rel,
            )
            if "pose" in out:
                out["theta_m"] = math.remainder(out["pose"][2] + rel, 2.0 * math.pi)
        if "lcu_ahead" in parts:
            out["lcu_ahead"] = np.array([unsquash(u, LCU_SCALE) for u in parts["lcu_ahead"]])
        if "noise" in parts:
            out["cu_robot"] = float(parts["noise"][0])
        if "time" in parts:
            out["time_left"] = float(parts["time"][0]) * self.time_limit
        if "lidar" in parts:
            out["lidar"] = parts["lidar"] * self.lidar_range
        return out
