"""Trained policies shipped with the package, and loading any policy folder written by
:func:`agents.rl.train.train`.

A policy folder holds ``model.zip`` (stable-baselines3), ``normalize.json`` (the
observation statistics of ``VecNormalize``), ``evaluations.npz``, ``checkpoints/`` and
``meta.json``: algorithm, env id and keyword arguments, the command that trained it,
steps, seed, wall time, library versions, and what :mod:`.policy_format` needs to load the
network as data (spaces, ``policy_kwargs``, the sha256 of every file). The shipped ones
live in ``agents/rl/policies/<name>/``.

Loading is data, not code: :func:`load_policy` rebuilds the network from ``meta.json``
and reads the weights with ``torch.load(weights_only=True)``; nothing is unpickled. A
folder that predates this format (no ``policy`` and ``files`` in its ``meta.json``) holds
only SB3's zip, and *a policy zip is code: SB3 unpickles it*, so such a folder loads only
with ``trust_code=True`` (``cuf-gym bench --trust-code``), for files you trust.

A shipped policy is found by its *name* (``load_policy("ppo")``, in the package only);
any other folder by its *path* (a :class:`~pathlib.Path`, or a string with a ``/`` or a
suffix: ``"runs/ppo"``, ``"./ppo"``), so a folder in the working directory never stands
in for a shipped policy.

A policy knows its env: ``meta.json`` records the :func:`~cuf_gym.envs.fingerprint.env_fingerprint`
of its env id and keyword arguments at save time (with the commit, the shipped templates'
hash and the versions); :func:`load_policy` warns when today's env computes another
fingerprint (the env changed under the policy: retrain it), and :func:`policy_is_current`
says so without loading it.
"""

from __future__ import annotations

import functools
import json
import os
import warnings
from collections.abc import Mapping
from importlib import metadata
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from cuf_gym.envs.fingerprint import commit_id, env_fingerprint

from ..sb3_policy import ObsNormalization, SB3Agent
from .policy_format import (
    FORMAT,
    FORMAT_VERSION,
    META_NAME,
    algorithm_class,
    build_policy,
    read_weights,
    verify_checksums,
)

__all__ = [
    "POLICY_DIR",
    "PolicyAgent",
    "load_policy",
    "policy_folder",
    "policy_is_current",
    "provenance",
    "shipped_policy_names",
]

#: Folder of the shipped policies.
POLICY_DIR = Path(__file__).resolve().parent / "policies"
#: Files a policy folder needs (besides ``meta.json``).
_REQUIRED = ("model.zip", "normalize.json")


class PolicyAgent(SB3Agent):
    """A trained policy with its observation normalization, as an agent.

    :param model: the SB3 policy (or model: anything with SB3's ``predict``).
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
    return sorted(p.name for p in POLICY_DIR.iterdir() if (p / META_NAME).is_file())


def _is_path(name_or_path: str | Path) -> bool:
    """Whether ``name_or_path`` names a folder (a ``Path``, or a string with a separator
    or a suffix) rather than a shipped policy."""
    if isinstance(name_or_path, Path):
        return True
    seps = [s for s in (os.sep, os.altsep, "/") if s]
    return any(s in name_or_path for s in seps) or Path(name_or_path).suffix != ""


def policy_folder(name_or_path: str | Path) -> Path:
    """The folder of the shipped policy ``name`` (in :data:`POLICY_DIR` only), or the
    folder at a path (a ``Path``, or a string with a ``/`` or a suffix).

    :raises TypeError: neither a string nor a path.
    :raises FileNotFoundError: no such folder, or ``name`` is not a shipped policy (the
        message lists the shipped names).
    """
    if not isinstance(name_or_path, str | Path):
        got = type(name_or_path).__name__
        raise TypeError(f"name_or_path must be a policy name or a folder path, got {got}")
    if _is_path(name_or_path):
        folder = Path(name_or_path)
        if not folder.is_dir():
            raise FileNotFoundError(f"no policy folder {str(folder)!r} (written by cuf-gym train)")
        return folder
    shipped = shipped_policy_names()
    if name_or_path not in shipped:
        raise FileNotFoundError(
            f"no policy named {name_or_path!r} is shipped (shipped: {', '.join(shipped) or 'none'}); "
            f"a folder of yours goes as a path: Path({name_or_path!r}) or './{name_or_path}'"
        )
    return POLICY_DIR / name_or_path


def _read_meta(folder: Path) -> dict[str, Any]:
    """``folder``'s ``meta.json`` (``FileNotFoundError`` without, ``ValueError`` when corrupt)."""
    path = folder / META_NAME
    if not path.is_file():
        raise FileNotFoundError(f"policy folder {folder} lacks {META_NAME}; retrain it with cuf-gym train")
    try:
        meta = json.loads(path.read_text())
    except (json.JSONDecodeError, UnicodeDecodeError) as exc:
        raise ValueError(f"policy folder {folder}: corrupt {META_NAME} ({exc})") from None
    if not isinstance(meta, dict):
        raise ValueError(f"policy folder {folder}: corrupt {META_NAME} (not a JSON object)")
    return meta


def _retrain_hint(meta: Mapping[str, Any]) -> str:
    return str(meta.get("command") or "cuf-gym train --out DIR ...")


def _major(version: str | None) -> str:
    return (version or "?").split(".")[0]


@functools.cache
def _fingerprint_today(env_id: str, kwargs_json: str) -> str:
    """:func:`env_fingerprint` of today's env, once per process and (id, kwargs)."""
    return env_fingerprint(env_id, json.loads(kwargs_json))


def _current_fingerprint(meta: Mapping[str, Any]) -> str:
    kwargs = json.dumps(dict(meta.get("env_kwargs") or {}), sort_keys=True)
    return _fingerprint_today(str(meta["env_id"]), kwargs)


def provenance(env_id: str, env_kwargs: Mapping[str, Any]) -> dict[str, Any]:
    """What ties a policy saved now to the code and data it was trained on, for its
    ``meta.json``: ``commit`` (:func:`~cuf_gym.envs.fingerprint.commit_id`, ``None``
    outside a git checkout), ``env_fingerprint`` of ``gym.make(env_id, **env_kwargs)``
    and ``templates_hash`` (:func:`cuf_gym.lcu.templates.shipped_templates_hash`)."""
    from cuf_gym.lcu.templates import shipped_templates_hash

    return {
        "commit": commit_id(),
        "env_fingerprint": env_fingerprint(env_id, env_kwargs),
        "templates_hash": shipped_templates_hash(),
    }


def policy_is_current(name_or_path: str | Path) -> bool:
    """Whether the policy's recorded ``env_fingerprint`` equals its env's today (``False``
    for a folder that records none); reads ``meta.json`` only and runs the env once per
    process (see :func:`load_policy`).

    :raises FileNotFoundError: no such policy (:func:`policy_folder`).
    :raises ValueError: a corrupt ``meta.json``, or one without ``env_id``.
    """
    folder = policy_folder(name_or_path)
    meta = _read_meta(folder)
    if not isinstance(meta.get("env_id"), str):
        raise ValueError(f"policy folder {folder}: {META_NAME} has no env_id")
    recorded = meta.get("env_fingerprint")
    return isinstance(recorded, str) and recorded == _current_fingerprint(meta)


def _warn_if_stale(meta: Mapping[str, Any], name: str) -> None:
    recorded = meta.get("env_fingerprint")
    if not isinstance(recorded, str):
        return
    today = _current_fingerprint(meta)
    if today != recorded:
        warnings.warn(
            f"policy {name!r} was trained on another {meta['env_id']} (env fingerprint {recorded}, "
            f"today {today}): the env changed under it; retrain it with: {_retrain_hint(meta)}",
            UserWarning,
            stacklevel=3,
        )


def _check_algo(folder: Path, algo: str, spec: Mapping[str, Any]) -> None:
    """Refuse an ``algo`` that names another stable-baselines3 algorithm than the one
    whose network the folder holds (a training variant's own name, such as
    ``ppo_lagrangian``, names none)."""
    try:
        named = algorithm_class(algo).__name__
    except ValueError:
        return
    if named != spec.get("algorithm"):
        raise ValueError(
            f"policy folder {folder}: {META_NAME}'s algo {algo!r} does not match model.zip, "
            f"which holds the network of {spec.get('algorithm')}"
        )


def load_policy(name_or_path: str | Path, *, trust_code: bool = False) -> PolicyAgent:
    """The shipped policy ``name`` (see :func:`shipped_policy_names`) or the policy folder
    at a path (see :func:`policy_folder`), as an agent with the common interface.

    A folder in the data format (written by today's :func:`agents.rl.train.train`) loads
    without unpickling anything: its files are checked against the sha256 in
    ``meta.json``, the network is built from the recorded spaces and ``policy_kwargs``
    and the weights are read with ``torch.load(weights_only=True)``. Warns
    (``UserWarning``, with the retrain command) when the env's fingerprint today differs
    from the recorded one (the env is run once per process and env configuration, about
    a second).

    :param trust_code: also load a folder that predates the data format, through
        stable-baselines3's own ``load``, which unpickles the zip's ``data``: *a policy zip
        is code*; pass it only for files you trust.
    :raises FileNotFoundError: no such policy, or a file of it missing.
    :raises ValueError: a file that does not match its checksum, a corrupt or incomplete
        ``meta.json`` (no ``env_id``, an ``algo`` that does not match the zip), an older
        format without ``trust_code``, or a policy of another stable-baselines3 major
        version.
    :raises ImportError: stable-baselines3 is not installed (extra ``rl``).
    """
    try:
        import stable_baselines3  # noqa: F401
    except ImportError:
        raise ImportError('policies need the rl extra: pip install "cuf_gym[rl]"') from None
    folder = policy_folder(name_or_path)
    meta = _read_meta(folder)
    if meta.get("format") != FORMAT:
        raise ValueError(f"policy folder {folder}: {META_NAME} is not a cuf_gym policy's")
    as_data = meta.get("version") == FORMAT_VERSION
    if as_data:
        verify_checksums(folder, meta.get("files", {}), required=_REQUIRED)
    elif not trust_code:
        raise ValueError(
            f"policy folder {folder} predates the data format of policies (version {meta.get('version')}, "
            f"not {FORMAT_VERSION}): loading it would unpickle its model.zip, and a policy zip is code. "
            f"Retrain it with: {_retrain_hint(meta)}; or, if you trust its files, "
            "load_policy(..., trust_code=True) (cuf-gym bench --trust-code)"
        )
    else:
        missing = [f for f in _REQUIRED if not (folder / f).is_file()]
        if missing:
            raise FileNotFoundError(f"policy folder {folder} lacks {missing}; retrain it with cuf-gym train")
    if not isinstance(meta.get("env_id"), str):
        raise ValueError(f"policy folder {folder}: {META_NAME} has no env_id (the env it was trained on)")
    algo = meta.get("algo")
    if not isinstance(algo, str):
        raise ValueError(f"policy folder {folder}: {META_NAME} has no algo")
    try:
        normalization = ObsNormalization.from_dict(json.loads((folder / "normalize.json").read_text()))
    except (json.JSONDecodeError, KeyError, ValueError, TypeError) as exc:
        raise ValueError(f"policy folder {folder}: corrupt normalize.json ({exc})") from None
    trained = (meta.get("versions") or {}).get("stable-baselines3")
    have = metadata.version("stable-baselines3")
    if _major(trained) != _major(have):
        raise ValueError(
            f"policy {folder.name!r} was saved by stable-baselines3 {trained}, this is {have}: "
            f"install stable-baselines3=={trained} or retrain with: {_retrain_hint(meta)}"
        )
    if as_data:
        spec = meta.get("policy")
        if not isinstance(spec, Mapping):
            raise ValueError(f"policy folder {folder}: {META_NAME} has no policy entry")
        _check_algo(folder, algo, spec)
        try:
            model = build_policy(spec, read_weights(folder / "model.zip"))
        except ValueError as exc:
            raise ValueError(f"policy folder {folder}: {META_NAME}'s policy and model.zip: {exc}") from None
    else:
        model = algorithm_class(algo).load(folder / "model.zip", device="cpu")
    _warn_if_stale(meta, folder.name)
    return PolicyAgent(model, normalization, meta, folder.name)
