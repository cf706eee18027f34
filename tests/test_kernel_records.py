"""The records handed to compiled kernels as ``*args`` match the kernels' parameters: each
entry point's leading parameters carry the record's field names in the record's order, so
a record splatted into it cannot put an array into another's place."""

from __future__ import annotations

import inspect
from collections.abc import Callable
from typing import Any

import numpy as np
import pytest

from cuf_gym import scenarios
from cuf_gym.lcu import LCUField
from cuf_gym.lcu import _field_kernels as fk

ONE = ("field_batch", "value_point", "max_theta_batch")
BOTH = ("features_point", "pair_point", "observe_point", "_features", "_pose_values")


def _parameters(kernel: Callable[..., Any]) -> list[str]:
    """Parameter names of a compiled kernel (its Python function) or a plain function."""
    return list(inspect.signature(getattr(kernel, "py_func", kernel)).parameters)


@pytest.mark.parametrize(
    ("name", "record"), [(n, fk.OneDirection) for n in ONE] + [(n, fk.BothDirections) for n in BOTH]
)
def test_entry_points_take_their_record_first(name: str, record: type) -> None:
    fields = list(record._fields)  # type: ignore[attr-defined]
    assert _parameters(getattr(fk, name))[: len(fields)] == fields


def test_a_swapped_record_field_would_be_caught() -> None:
    """The check above can fail: a kernel whose parameters swap two fields differs."""

    def swapped(starts, seg, centres, verts, tpl3, meta3, line, grid, ny, lb, x, y, th):  # type: ignore[no-untyped-def]
        return x

    assert _parameters(swapped)[:10] != list(fk.OneDirection._fields)


@pytest.fixture(scope="module")
def field() -> LCUField:
    sc = scenarios.load("passage90")
    return LCUField(sc.robot, sc.workspace)


def test_direction_records_are_the_halves_of_the_both_record(field: LCUField) -> None:
    both = field.kernel_args()
    for direction, (tpl, lb, line) in (
        (1, (both.tpl_f, both.lb_f, both.line[0])),
        (-1, (both.tpl_b, both.lb_b, both.line[1])),
    ):
        one = field.direction_args(direction)
        assert one is field.direction_args(direction)  # built once
        for mine, theirs in ((one.tpl3, tpl), (one.lb, lb), (one.line, line)):
            assert mine.shape == theirs.shape and np.shares_memory(mine, theirs)
        for name in ("seg", "starts", "centres", "verts", "meta3", "grid", "ny"):
            assert np.array_equal(getattr(one, name), getattr(both, name))
    with pytest.raises(ValueError, match="direction"):
        field.direction_args(0)


def test_one_direction_record_gives_the_field_values(field: LCUField) -> None:
    q = np.array([[30.0, 20.0, 0.3], [50.0, 25.0, -1.0]])
    for direction in (1, -1):
        values, _ = field.evaluate(q, direction)
        args = field.direction_args(direction)
        assert [fk.value_point(*args, *row) for row in q] == pytest.approx(values, rel=0, abs=0)
