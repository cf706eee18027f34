"""The kernels' on-disk cache is stamped by every kernel module of the packages, so a
kernel whose callee in another module changed is compiled again (cuf_gym._jit)."""

from __future__ import annotations

import os
from pathlib import Path

import pytest
from numba.core import caching

from cuf_gym import _compat, _jit
from cuf_gym.lcu import _field_kernels
from cuf_gym.path import _project_kernel


def _write(path: Path, text: str) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(text)


def test_stamp_follows_every_kernel_module(tmp_path: Path) -> None:
    pkg = tmp_path / "pkg"
    _write(pkg / "a.py", "from numba import njit\n")
    _write(pkg / "sub" / "b.py", "from .._jit import kernel\n")
    _write(pkg / "plain.py", "x = 1\n")
    roots = (pkg,)
    assert [p.name for p in _jit._kernel_sources(roots)] == ["a.py", "b.py"]
    stamp = _jit.source_stamp(roots)
    _write(pkg / "plain.py", "x = 2  # not a kernel module\n")
    assert _jit.source_stamp(roots) == stamp
    st = (pkg / "sub" / "b.py").stat()
    os.utime(pkg / "sub" / "b.py", ns=(st.st_atime_ns, st.st_mtime_ns + 1_000_000))
    assert _jit.source_stamp(roots) != stamp


def test_package_kernels_use_the_package_stamp() -> None:
    assert caching.CacheImpl._locator_classes[0] is _jit._PackageCacheLocator
    for func in (_project_kernel, _field_kernels.observe_point):
        locator = _compat.numba_cache_locator(func)  # the dispatcher's on-disk cache
        assert isinstance(locator, _jit._PackageCacheLocator)
        assert locator.get_source_stamp() == _jit.source_stamp((_jit.PACKAGE_ROOT,))
    assert _jit._PackageCacheLocator.from_function(len, __file__) is None  # not in the packages


def test_agents_kernels_are_stamped_by_both_packages() -> None:
    """``agents`` registers itself: its kernels' stamp covers its and cuf_gym's kernel
    modules."""
    from agents import _follower_kernels

    agents_root = Path(_follower_kernels.__file__).resolve().parent
    assert agents_root in _jit._ROOTS
    locator = _compat.numba_cache_locator(_follower_kernels.follow_cycle)
    assert isinstance(locator, _jit._PackageCacheLocator)
    want = _jit.source_stamp((_jit.PACKAGE_ROOT, agents_root))
    assert locator.get_source_stamp() == want != _jit.source_stamp((_jit.PACKAGE_ROOT,))


def test_register_kernel_package_names_a_bad_root(tmp_path: Path) -> None:
    with pytest.raises(ValueError, match="root = .* is not a directory"):
        _jit.register_kernel_package(tmp_path / "missing")
