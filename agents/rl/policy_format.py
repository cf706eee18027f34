"""The data format of a policy folder: a network rebuilt from JSON and weights, never
from pickles.

A stable-baselines3 ``model.zip`` holds a ``data`` entry that ``BaseAlgorithm.load``
unpickles (cloudpickle): a policy zip is code, and loading one runs whatever it holds.
A policy folder written by :func:`agents.rl.train.train` carries what rebuilding its
network needs as data instead, in ``meta.json``:

- ``policy``: ``{"algorithm": "PPO", "class": "MlpPolicy", "observation_space": ...,
  "action_space": ..., "policy_kwargs": ...}``: the stable-baselines3 (or sb3-contrib,
  where installed: ``"TQC"``) algorithm class whose ``MlpPolicy`` the weights fit, the
  spaces as JSON (:func:`space_to_json`: ``Box`` low, high, shape, dtype) and the
  policy's constructor arguments as JSON (:func:`policy_spec`; classes by name, such as
  ``"activation_fn": "Tanh"``);
- ``files``: the sha256 of every other file of the folder (:func:`file_checksums`),
  checked before anything is read (:func:`verify_checksums`).

:func:`build_policy` makes a fresh policy of that class from the spaces and arguments
(with a constant learning-rate schedule; no optimizer state is restored) and fills in the
weights that :func:`read_weights` reads from the zip's ``policy.pth`` with
``torch.load(weights_only=True)``, which loads tensors only. The zip's ``data`` entry is
never read.
"""

from __future__ import annotations

import hashlib
import io
import json
import zipfile
from collections.abc import Mapping
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

if TYPE_CHECKING:  # pragma: no cover - typing only
    from stable_baselines3.common.base_class import BaseAlgorithm

__all__ = [
    "FORMAT",
    "FORMAT_VERSION",
    "META_NAME",
    "algorithm_class",
    "build_policy",
    "file_checksums",
    "policy_spec",
    "read_weights",
    "space_from_json",
    "space_to_json",
    "verify_checksums",
]

#: ``meta.json``'s ``format`` and ``version`` of a policy folder in the data format.
FORMAT = "cuf_gym-policy"
FORMAT_VERSION = 2
#: The metadata file of a policy folder (the one file ``files`` does not cover).
META_NAME = "meta.json"
#: The policy class every trained policy uses (the algorithm's alias of it).
POLICY_CLASS = "MlpPolicy"
#: The zip entry of the policy's weights (``BaseAlgorithm.save``: one ``.pth`` per state dict).
WEIGHTS_ENTRY = "policy.pth"
#: Constructor arguments of a policy that do not shape its network: not recorded.
_NOT_RECORDED = ("observation_space", "action_space", "lr_schedule", "optimizer_class", "optimizer_kwargs")
_DTYPES = ("float32", "float64")


def algorithm_class(algo: str) -> type[BaseAlgorithm]:
    """The stable-baselines3 (or sb3-contrib) algorithm class named ``algo`` (any case).

    :raises ValueError: no such algorithm in the installed packages.
    """
    import stable_baselines3 as sb3
    from stable_baselines3.common.base_class import BaseAlgorithm

    modules: list[Any] = [sb3]
    try:
        import sb3_contrib

        modules.append(sb3_contrib)
    except ImportError:
        pass
    for module in modules:
        cls = getattr(module, str(algo).upper(), None)
        if isinstance(cls, type) and issubclass(cls, BaseAlgorithm):
            return cls
    raise ValueError(f"algo {algo!r}: not a stable-baselines3 (or installed sb3-contrib) algorithm")


def space_to_json(space: Any) -> dict[str, Any]:
    """A Gymnasium ``Box`` as JSON values: ``{"type": "Box", "low", "high", "shape",
    "dtype"}`` (bounds as nested lists in the space's units).

    :raises TypeError: ``space`` is not a ``Box`` (the only space a flat MLP policy takes).
    """
    from gymnasium import spaces

    if not isinstance(space, spaces.Box):
        raise TypeError(f"space must be a gymnasium Box, got {type(space).__name__}")
    return {
        "type": "Box",
        "low": space.low.tolist(),
        "high": space.high.tolist(),
        "shape": list(space.shape),
        "dtype": str(space.dtype),
    }


def space_from_json(data: Mapping[str, Any]) -> Any:
    """The inverse of :func:`space_to_json`.

    :raises ValueError: not such a mapping (another type, a missing entry, an unknown
        dtype, bounds that do not fit the shape).
    """
    from gymnasium import spaces

    try:
        if data["type"] != "Box" or data["dtype"] not in _DTYPES:
            raise ValueError(f"a Box of dtype {' or '.join(_DTYPES)} expected, got {data['type']!r}")
        dtype = np.dtype(data["dtype"])
        shape = tuple(int(n) for n in data["shape"])
        low, high = np.asarray(data["low"], dtype=dtype), np.asarray(data["high"], dtype=dtype)
        if low.shape != shape or high.shape != shape:
            raise ValueError(f"low {low.shape} and high {high.shape} do not have the shape {shape}")
        return spaces.Box(low=low, high=high, shape=shape, dtype=dtype)
    except (KeyError, TypeError) as exc:
        raise ValueError(f"not a space written by space_to_json ({exc!r})") from None


def _class_entries() -> dict[str, tuple[Any, type]]:
    """Constructor arguments that are classes: where their names are looked up, and the
    base class they must derive from."""
    import torch
    from stable_baselines3.common import torch_layers

    return {
        "activation_fn": (torch.nn, torch.nn.Module),
        "features_extractor_class": (torch_layers, torch_layers.BaseFeaturesExtractor),
    }


def policy_spec(model: Any) -> dict[str, Any]:
    """What rebuilds the policy of ``model`` (an SB3 algorithm with an ``MlpPolicy``) as
    JSON: the algorithm's class name, the policy's class alias, spaces and constructor
    arguments (those that shape the network; classes by name).

    :raises ValueError: an argument that is neither JSON nor a class of the known modules.
    """
    policy = model.policy
    classes = _class_entries()
    params: dict[str, Any] = dict(policy._get_constructor_parameters())
    if hasattr(policy, "share_features_extractor"):
        params.setdefault("share_features_extractor", bool(policy.share_features_extractor))
    kwargs: dict[str, Any] = {}
    for name, value in params.items():
        if name in _NOT_RECORDED:
            continue
        if name in classes:
            module, _ = classes[name]
            class_name = str(getattr(value, "__name__", ""))
            if getattr(module, class_name, None) is not value:
                raise ValueError(f"policy_kwargs {name}={value!r}: not a class of {module.__name__}")
            kwargs[name] = class_name
            continue
        try:
            if json.loads(json.dumps(value)) != value:
                raise TypeError("changes in JSON")
        except (TypeError, ValueError) as exc:
            raise ValueError(f"policy_kwargs {name}={value!r} is not a JSON value ({exc})") from None
        kwargs[name] = value
    return {
        "algorithm": type(model).__name__,
        "class": POLICY_CLASS,
        "observation_space": space_to_json(policy.observation_space),
        "action_space": space_to_json(policy.action_space),
        "policy_kwargs": kwargs,
    }


def _policy_kwargs_from_json(kwargs: Mapping[str, Any]) -> dict[str, Any]:
    """:func:`policy_spec`'s ``policy_kwargs`` with the classes looked up by name."""
    classes = _class_entries()
    out = dict(kwargs)
    for name, (module, base) in classes.items():
        if name in out:
            cls = getattr(module, str(out[name]), None)
            if not (isinstance(cls, type) and issubclass(cls, base)):
                raise ValueError(
                    f"policy_kwargs {name}={out[name]!r}: not a {base.__name__} of {module.__name__}"
                )
            out[name] = cls
    return out


def read_weights(zip_path: str | Path) -> dict[str, Any]:
    """The policy's state dict from a stable-baselines3 ``model.zip``: its ``policy.pth``
    entry, read with ``torch.load(weights_only=True)`` onto the CPU (tensors only; the
    zip's pickled ``data`` entry is not read).

    :raises ValueError: not a zip, or no ``policy.pth`` entry, or not a state dict.
    """
    import torch

    try:
        with zipfile.ZipFile(zip_path) as archive:
            raw = archive.read(WEIGHTS_ENTRY)
    except (zipfile.BadZipFile, KeyError) as exc:
        raise ValueError(f"{zip_path}: not a stable-baselines3 zip with {WEIGHTS_ENTRY} ({exc})") from None
    try:
        state = torch.load(io.BytesIO(raw), map_location="cpu", weights_only=True)
    except Exception as exc:  # torch raises UnpicklingError, RuntimeError, ... for a bad entry
        raise ValueError(f"{zip_path}: {WEIGHTS_ENTRY} holds no plain weights ({exc})") from None
    if not isinstance(state, dict):
        raise ValueError(f"{zip_path}: {WEIGHTS_ENTRY} is not a state dict")
    return state


def build_policy(spec: Mapping[str, Any], weights: Mapping[str, Any]) -> Any:
    """A fresh policy of :func:`policy_spec`'s ``spec`` holding ``weights`` (a state dict
    of :func:`read_weights`), in evaluation mode on the CPU.

    :raises ValueError: an unknown algorithm or policy class, a bad spec, or weights that
        do not fit the network (another algorithm's or architecture's).
    """
    try:
        algo_cls = algorithm_class(str(spec["algorithm"]))
        alias = spec["class"]
        obs_space = space_from_json(spec["observation_space"])
        action_space = space_from_json(spec["action_space"])
        kwargs = _policy_kwargs_from_json(spec["policy_kwargs"])
    except (KeyError, TypeError) as exc:
        raise ValueError(f"policy spec without {exc}") from None
    policy_cls = algo_cls.policy_aliases.get(alias)
    if policy_cls is None:
        raise ValueError(f"policy class {alias!r}: {algo_cls.__name__} has {sorted(algo_cls.policy_aliases)}")
    try:
        policy = policy_cls(obs_space, action_space, lambda _: 0.0, **kwargs)
    except TypeError as exc:
        raise ValueError(f"policy_kwargs do not fit {policy_cls.__name__} ({exc})") from None
    try:
        policy.load_state_dict(dict(weights), strict=True)
    except RuntimeError as exc:
        first = str(exc).strip().splitlines()[0]
        name = algo_cls.__name__
        raise ValueError(f"the weights are not those of a {name} {alias} of these spaces ({first})") from None
    policy.set_training_mode(False)
    return policy


def _sha256(path: Path) -> str:
    h = hashlib.sha256()
    with path.open("rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


def file_checksums(folder: str | Path) -> dict[str, str]:
    """The sha256 (hex) of every file under ``folder`` but its ``meta.json``, by path
    relative to it (``/``-separated, sorted)."""
    root = Path(folder)
    paths = sorted(p for p in root.rglob("*") if p.is_file() and p.relative_to(root).as_posix() != META_NAME)
    return {p.relative_to(root).as_posix(): _sha256(p) for p in paths}


def verify_checksums(folder: str | Path, files: Mapping[str, str], required: tuple[str, ...] = ()) -> None:
    """Check that every file of ``files`` (``file_checksums``'s map) is in ``folder`` with
    that sha256, and that ``required`` are among them.

    :raises FileNotFoundError: a file of ``files`` is missing.
    :raises ValueError: a file differs from its checksum, or ``files`` lacks a required
        file or is not a map of names to strings.
    """
    root = Path(folder)
    if not isinstance(files, Mapping) or not all(isinstance(v, str) for v in files.values()):
        raise ValueError(f"{root / META_NAME}: 'files' must map file names to sha256 strings")
    unlisted = [name for name in required if name not in files]
    if unlisted:
        raise ValueError(f"{root / META_NAME}: 'files' does not list {unlisted}")
    for name, digest in files.items():
        if Path(name).is_absolute() or ".." in Path(name).parts:
            raise ValueError(f"{root / META_NAME}: 'files' names {name!r} outside the folder")
        path = root / name
        if not path.is_file():
            raise FileNotFoundError(f"policy folder {root} lacks {name} (listed in {META_NAME})")
        if _sha256(path) != digest:
            raise ValueError(f"policy folder {root}: {name} does not match its sha256 in {META_NAME}")
