"""Template files carry a hash of their values: altered values are never loaded."""

from __future__ import annotations

import shutil
import warnings

import numpy as np
import pytest

from cuf_gym.lcu import templates as tpl
from cuf_gym.lcu.templates import TemplateSpec, load_templates

SPEC = TemplateSpec.default()


@pytest.fixture(scope="module")
def shipped() -> dict:
    return tpl._read(tpl._SHIPPED_DIR / f"{SPEC.key}.npz")


def _no_build(monkeypatch) -> None:
    def no_build(*args, **kwargs):
        raise AssertionError("templates were rebuilt although a valid file exists")

    monkeypatch.setattr(tpl, "build_templates", no_build)


def _shipped_dir_with(tmp_path, monkeypatch, arrays: dict):
    """A stand-in shipped folder holding ``arrays`` under the default key, and a cache
    folder holding the genuine shipped file."""
    fake, cache = tmp_path / "shipped", tmp_path / "cache"
    fake.mkdir()
    cache.mkdir()
    np.savez_compressed(fake / f"{SPEC.key}.npz", **arrays)
    shutil.copy(tpl._SHIPPED_DIR / f"{SPEC.key}.npz", cache / f"{SPEC.key}.npz")
    monkeypatch.setattr(tpl, "_SHIPPED_DIR", fake)
    return cache


def test_the_shipped_file_stores_its_values_hash(shipped):
    assert str(shipped[tpl.HASH_ENTRY]) == tpl.values_hash(shipped)


@pytest.mark.parametrize("keep_hash", [True, False], ids=["stale-hash", "no-hash"])
def test_altered_values_are_rejected(shipped, tmp_path, monkeypatch, keep_hash):
    """Values in range, right key and shapes, but not the values that were written: the
    Line template raised to the cap (the field would read 10 where the LCU is far lower)."""
    altered = dict(shipped, line=np.full_like(shipped["line"], SPEC.u_max))
    if not keep_hash:
        del altered[tpl.HASH_ENTRY]
    cache = _shipped_dir_with(tmp_path, monkeypatch, altered)
    _no_build(monkeypatch)
    with pytest.warns(UserWarning, match="altered" if keep_hash else "no 'values_hash'"):
        loaded = load_templates(SPEC, cache=cache, reuse=False)
    np.testing.assert_array_equal(loaded.line, shipped["line"])  # the genuine file was used


def test_a_rewritten_file_with_the_same_values_loads(shipped, tmp_path, monkeypatch):
    cache = _shipped_dir_with(tmp_path, monkeypatch, shipped)
    (cache / f"{SPEC.key}.npz").unlink()
    _no_build(monkeypatch)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        loaded = load_templates(SPEC, cache=cache, reuse=False)
    np.testing.assert_array_equal(loaded.left, shipped["left"])


def test_shipped_templates_hash_depends_on_the_values_only(shipped, tmp_path, monkeypatch):
    digest = tpl.shipped_templates_hash()
    assert len(digest) == 64 and int(digest, 16) >= 0
    fake = tmp_path / "shipped"
    fake.mkdir()
    np.savez(fake / f"{SPEC.key}.npz", **dict(reversed(list(shipped.items()))))  # stored, other order
    monkeypatch.setattr(tpl, "_SHIPPED_DIR", fake)
    assert tpl.shipped_templates_hash() == digest
    left = shipped["left"].copy()
    left[0, 0, 0, 0] = np.nextafter(left[0, 0, 0, 0], np.float32(np.inf))
    np.savez(fake / f"{SPEC.key}.npz", **dict(shipped, left=left))
    assert tpl.shipped_templates_hash() != digest

