"""cuf_gym._compat, the package's uses of its dependencies' private APIs: the installed
versions lie within the verified ranges, and each entry does what the code relies on."""

from __future__ import annotations

from importlib import metadata

import numpy as np
import pymunk
import pytest
from numba import njit
from numba.core.errors import TypingError
from packaging.version import Version

from cuf_gym import _compat, _jit
from cuf_gym.path import _project_kernel


@pytest.mark.parametrize("dist", sorted(_compat.VERIFIED))
def test_installed_version_was_verified(dist: str) -> None:
    lowest, below, entries = _compat.VERIFIED[dist]
    assert all(hasattr(_compat, name) for name in entries)
    installed = Version(metadata.version(dist))
    assert Version(lowest) <= installed < Version(below), (
        f"{dist} {installed} is outside the range [{lowest}, {below}) that cuf_gym._compat's "
        f"{', '.join(entries)} were verified on: check that what their docstrings say they rely on "
        f"still holds in {dist} {installed} (run tests/test_compat.py and tests/test_jit_cache.py), "
        "then widen VERIFIED"
    )


def test_package_locator_is_tried_first_and_chosen() -> None:
    from numba.core import caching

    assert caching.CacheImpl._locator_classes[0] is _jit._PackageCacheLocator
    _compat.prepend_cache_locator(_jit._PackageCacheLocator)  # a second time: no duplicate
    assert caching.CacheImpl._locator_classes.count(_jit._PackageCacheLocator) == 1
    assert isinstance(_compat.numba_cache_locator(_project_kernel), _jit._PackageCacheLocator)


def test_without_nrt_refuses_to_allocate() -> None:
    def allocates(n):  # pragma: no cover - numba
        return np.empty(n).size

    assert njit(allocates)(3) == 3
    with pytest.raises(TypingError):
        njit(**_compat.NJIT_WITHOUT_NRT)(allocates)(3)


def test_place_body_and_overlaps_equal_pymunk_wrappers() -> None:
    space = pymunk.Space()
    wall = pymunk.Segment(space.static_body, (-5.0, 0.0), (5.0, 0.0), 0.1)
    body = pymunk.Body(body_type=pymunk.Body.KINEMATIC)
    box = pymunk.Poly.create_box(body, (2.0, 1.0))
    space.add(wall, body, box)
    rng = np.random.default_rng(0)
    hits = 0
    for x, y, th in rng.uniform([-8.0, -2.0, -np.pi], [8.0, 2.0, np.pi], (200, 3)):
        _compat.place_body(space, body, x, y, th)
        assert tuple(body.position) == (x, y) and body.angle == th
        want = bool(space.shape_query(box))
        assert _compat.overlaps(space, box) is want
        hits += want
    assert 20 < hits < 180


def test_openblas_thread_controls_set_numpy_openblas() -> None:
    blas = np.show_config(mode="dicts")["Build Dependencies"]["blas"]["name"]
    if "openblas" not in blas:
        pytest.skip(f"NumPy is built with {blas}, not OpenBLAS")
    controls = _compat.openblas_thread_controls()
    assert controls
    for get, put in controls:
        before = int(get())
        put(1)
        assert int(get()) == 1
        put(max(1, before))
        assert int(get()) == max(1, before)
