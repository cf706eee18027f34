"""Observation layout: named parts, their bounds, flat / dict spaces, packing.

An observation is the concatenation, in a fixed order, of *parts*; every entry is
normalized to ``[-1, 1]`` (or ``[0, 1]``). The entries of each part (``l_c`` the
robot's characteristic length, ``u_max`` the LCU cap, ``sq(x, c) = x / (|x| + c)`` an
invertible squashing of the real line onto ``(-1, 1)``):

========== ====================================================================
part       entries
========== ====================================================================
pose       ``(x - x_c) / h_x``, ``(y - y_c) / h_y`` (workspace bounds centre and
           half extents, clipped to ``[-1, 1]``), ``cos theta``, ``sin theta``
           of the **observed** (noisy) pose
velocity   ``v / v_max``, ``w / w_max`` of the current command
path       ``sq(y_e, l_c)``, ``theta_e / pi``, ``sq(kappa_R l_c, 1)``,
           ``s / length`` (in ``[0, 1]``), direction of motion ``+-1``
goal       ``d / (d + l_c)`` (in ``[0, 1)``), ``cos``/``sin`` of the goal bearing
           in the robot frame, ``cos``/``sin`` of ``theta - theta_goal``
lcu        LCU forward ``/ u_max``, LCU backward ``/ u_max`` (in ``[0, 1]``),
           ``sq(dLCU/dx, 1)``, ``sq(dLCU/dy, 1)`` [gradient in 1/unit], maximum over
           heading ``/ u_max``, ``cos``/``sin`` of its heading ``theta_m``, all at the
           observed pose
lidar      ``n_rays`` ranges ``/ max_range`` (in ``[0, 1]``)
========== ====================================================================
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from gymnasium import spaces
from numpy.typing import NDArray

__all__ = ["PART_ENTRIES", "ObservationLayout", "resolve_parts", "squash", "unsquash"]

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
}
#: Parts in observation order; ``path``/``goal`` exist in one task each, ``lidar`` with rays.
PART_ORDER = ("pose", "velocity", "path", "goal", "lcu", "lidar")


def squash(x: float, c: float) -> float:
    """``x / (|x| + c)``: the real line onto ``(-1, 1)``, ``c > 0`` the scale of ``x``."""
    return x / (abs(x) + c)


def unsquash(u: float, c: float) -> float:
    """Inverse of :func:`squash` (``|u| < 1``)."""
    return c * u / (1.0 - abs(u))


def resolve_parts(obs_mode: str | Sequence[str], task_part: str, n_rays: int) -> tuple[str, ...]:
    """The parts selected by ``obs_mode``, in observation order.

    Presets: ``"full"`` (pose, velocity, the task part, lcu, and lidar if ``n_rays > 0``),
    ``"no_lcu"`` (``"full"`` without lcu). Or a sequence of part names.
    """
    available = ["pose", "velocity", task_part, "lcu"] + (["lidar"] if n_rays > 0 else [])
    if isinstance(obs_mode, str):
        presets = {"full": available, "no_lcu": [p for p in available if p != "lcu"]}
        if obs_mode not in presets:
            raise ValueError(
                f"unknown obs_mode {obs_mode!r}: use a preset {sorted(presets)} or a tuple of "
                f"part names from {available}"
            )
        chosen = presets[obs_mode]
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
        self.dict_obs = bool(dict_obs)
        self.entries: dict[str, tuple[str, ...]] = {}
        self.slices: dict[str, slice] = {}
        boxes: dict[str, spaces.Box] = {}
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

    def pack(self, values: list[float]) -> NDArray[np.float32] | dict[str, NDArray[np.float32]]:
        """A new observation from the flat list of entry values (in order)."""
        flat = np.array(values, dtype=np.float32)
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
