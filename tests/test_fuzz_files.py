"""Fuzzing the readers of files a user hands in: a benchmark results file and a policy
folder. Any content either loads or raises ``ValueError``/``TypeError`` (or, for a missing
file, ``FileNotFoundError``) with a message; never another exception."""

from __future__ import annotations

import json
import shutil
import warnings
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from agents.bench.config import BenchConfig
from agents.bench.runner import RESULTS_NAME, read_results, run

pytest.importorskip("stable_baselines3")

from agents.rl.policies import POLICY_DIR, load_policy  # noqa: E402

_SETTINGS = settings(
    max_examples=25, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture]
)
_JSON = st.recursive(
    st.none() | st.booleans() | st.integers() | st.floats(allow_nan=True) | st.text(max_size=8),
    lambda inner: st.lists(inner, max_size=3) | st.dictionaries(st.text(max_size=8), inner, max_size=4),
    max_leaves=8,
)
_TINY = BenchConfig(
    agents=("ConventionalFollower",), maps=("straight",), corridor_seeds=(), cu_robots=(0.1,), seeds=2,
    env_kwargs={"time_limit": 5.0},
)  # fmt: skip


@pytest.fixture(scope="module")
def results_lines(tmp_path_factory) -> list[bytes]:
    """The lines of a complete results file of a tiny benchmark."""
    done = run(_TINY, tmp_path_factory.mktemp("bench"), workers=1, progress=False)
    return done.path.read_bytes().splitlines(keepends=True)


def _mutated_record(line: bytes, key: str | None, value: object, delete: bool) -> bytes:
    """``line`` with ``key`` deleted or set to ``value``; the whole line ``value`` if no key."""
    record = json.loads(line)
    if key is None:
        return json.dumps(value).encode() + b"\n"
    if delete:
        del record[key]
    else:
        record[key] = value
    return json.dumps(record).encode() + b"\n"


@_SETTINGS
@given(
    data=st.data(),
    garbage=st.lists(st.binary(max_size=40), max_size=3),
    value=_JSON,
)
def test_results_reader_refuses_or_reads(results_lines, tmp_path, data, garbage, value) -> None:
    """Records with a field changed, deleted or replaced by any JSON value, and lines of
    random bytes, at random places: ``read_results`` reads the file or raises a
    ``ValueError`` naming the file."""
    lines = list(results_lines)
    i = data.draw(st.integers(0, len(lines) - 1), label="line")
    keys = sorted(json.loads(lines[i]))
    key = data.draw(st.none() | st.sampled_from(keys), label="key")
    lines[i] = _mutated_record(lines[i], key, value, data.draw(st.booleans(), label="delete"))
    for junk in garbage:
        lines.insert(data.draw(st.integers(0, len(lines)), label="at"), junk + b"\n")
    path = tmp_path / RESULTS_NAME
    path.write_bytes(b"".join(lines))
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            read_results(path, _TINY)
    except ValueError as exc:
        assert str(path) in str(exc)


@pytest.fixture(scope="module")
def policy_folder(tmp_path_factory) -> Path:
    """A copy of a shipped policy folder."""
    names = sorted(p.name for p in POLICY_DIR.iterdir() if (p / "meta.json").is_file())
    if not names:
        pytest.skip("no shipped policy")
    folder = tmp_path_factory.mktemp("policy") / names[0]
    shutil.copytree(POLICY_DIR / names[0], folder)
    return folder


@settings(max_examples=20, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(data=st.data(), value=_JSON)
def test_policy_loader_refuses_or_loads(policy_folder, tmp_path, data, value) -> None:
    """A policy folder whose ``meta.json`` has one entry (top level or in its network
    spec) changed, deleted or replaced, or whose other files have bytes flipped: it loads,
    or ``load_policy`` raises ``ValueError``/``TypeError``/``FileNotFoundError``; it never
    unpickles (no ``trust_code``)."""
    folder = tmp_path / "p"
    if folder.exists():
        shutil.rmtree(folder)
    shutil.copytree(policy_folder, folder)
    meta = json.loads((folder / "meta.json").read_text())
    target = data.draw(st.sampled_from(["meta", "policy", "file"]), label="target")
    if target == "file":
        name = data.draw(st.sampled_from(sorted(p.name for p in folder.iterdir() if p.name != "meta.json")))
        raw = bytearray((folder / name).read_bytes())
        at = data.draw(st.integers(0, len(raw) - 1), label="at")
        raw[at] ^= 0xFF
        (folder / name).write_bytes(bytes(raw))
    else:
        where = meta if target == "meta" else meta.setdefault("policy", {})
        if not isinstance(where, dict):
            where = meta
        key = data.draw(st.sampled_from(sorted(where) or ["x"]), label="key")
        if data.draw(st.booleans(), label="delete"):
            where.pop(key, None)
        else:
            where[key] = value
        (folder / "meta.json").write_text(json.dumps(meta))
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            load_policy(folder)
    except (ValueError, TypeError, FileNotFoundError) as exc:
        assert str(exc)
