"""Trained policies shipped with the package, and loading any policy folder written by
:func:`agents.rl.train.train`.

A policy folder holds ``model.zip`` (stable-baselines3), ``normalize.json`` (the
observation statistics of ``VecNormalize``) and ``meta.json`` (algorithm, env id and
observation mode, the command that trained it, steps, seed, wall time, library
versions). The shipped ones live in ``agents/rl/policies/<name>/``.
"""

from __future__ import annotations

import json
from importlib import metadata
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ..sb3_policy import ObsNormalization, SB3Agent

__all__ = ["POLICY_DIR", "PolicyAgent", "load_policy", "shipped_policy_names"]

#: Folder of the shipped policies.
POLICY_DIR = Path(__file__).resolve().parent / "policies"
_FILES = ("model.zip", "normalize.json", "meta.json")


class PolicyAgent(SB3Agent):
    """A trained policy with its observation normalization, as an agent.

    :param model: the SB3 model.
    :param normalization: its ``VecNormalize`` statistics.
    :param meta: the policy's ``meta.json`` (``env_id``, ``env_kwargs`` to build its env).
    :param name: the name in benchmark tables.
    """

    def __init__(self, model: Any, normalization: ObsNormalization, meta: dict[str, Any], name: str) -> None:
        super().__init__(model, deterministic=True, normalization=normalization)
        self.meta = meta
        self.name = name
        #: Registered id and ``gym.make`` keyword arguments of the env it was trained for.
        self.env_id: str = meta["env_id"]
        self.env_kwargs: dict[str, Any] = dict(meta.get("env_kwargs", {}))

    def act(self, observation: Any) -> NDArray[np.float32]:
        expected = np.shape(self.normalization.mean)  # type: ignore[union-attr]
        if np.shape(observation) != expected:
            raise ValueError(
                f"policy {self.name!r} takes observations of shape {expected}, got "
                f"{np.shape(observation)}: build its env with gym.make({self.env_id!r}, **{self.env_kwargs})"
            )
        return super().act(observation)


def shipped_policy_names() -> list[str]:
    """Names of the policies shipped with the package (sorted)."""
    if not POLICY_DIR.is_dir():
        return []
    return sorted(p.name for p in POLICY_DIR.iterdir() if (p / "meta.json").is_file())


def _major_minor(version: str | None) -> tuple[int, ...]:
    return tuple(int(x) for x in (version or "0.0").split(".")[:2] if x.isdigit())


def load_policy(name_or_path: str | Path) -> PolicyAgent:
    """The shipped policy ``name`` (see :func:`shipped_policy_names`) or the policy folder
    at a path, as an agent with the common interface.

    :raises FileNotFoundError: no such policy, or a file of it missing.
    :raises ValueError: written by an incompatible stable-baselines3 (another major
        version) or a corrupt file.
    :raises ImportError: stable-baselines3 is not installed (extra ``rl``).
    """
    try:
        import stable_baselines3 as sb3
    except ImportError:
        raise ImportError('policies need the rl extra: pip install "cuf_gym[rl]"') from None
    folder = Path(name_or_path)
    if not folder.is_dir():
        folder = POLICY_DIR / str(name_or_path)
    if not folder.is_dir():
        raise FileNotFoundError(
            f"no policy {str(name_or_path)!r}: give a folder written by cuf-gym train or one of "
            f"{shipped_policy_names()}"
        )
    missing = [f for f in _FILES if not (folder / f).is_file()]
    if missing:
        raise FileNotFoundError(f"policy folder {folder} lacks {missing}; retrain it with cuf-gym train")
    try:
        meta = json.loads((folder / "meta.json").read_text())
        normalization = ObsNormalization.from_dict(json.loads((folder / "normalize.json").read_text()))
        algo = meta["algo"]
    except (json.JSONDecodeError, KeyError, ValueError, TypeError) as exc:
        raise ValueError(f"policy folder {folder}: corrupt meta.json or normalize.json ({exc})") from None
    if meta.get("format") != "cuf_gym-policy" or meta.get("version") != 1:
        raise ValueError(f"policy folder {folder}: not a cuf_gym policy of format version 1")
    trained = meta.get("versions", {}).get("stable-baselines3")
    have = metadata.version("stable-baselines3")
    if _major_minor(trained)[:1] != _major_minor(have)[:1]:
        raise ValueError(
            f"policy {folder.name!r} was saved by stable-baselines3 {trained}, this is {have}: "
            f"install stable-baselines3=={trained} or retrain with: {meta.get('command', 'cuf-gym train')}"
        )
    algo_cls = getattr(sb3, str(algo).upper(), None)
    if algo_cls is None:
        raise ValueError(f"policy folder {folder}: unknown algorithm {algo!r}")
    model = algo_cls.load(folder / "model.zip", device="cpu")
    return PolicyAgent(model, normalization, meta, folder.name)
