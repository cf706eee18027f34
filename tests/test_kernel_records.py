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


def _indices(module: Any, prefix: str, exclude: tuple[str, ...] = ()) -> dict[str, int]:
    return {
        name: value
        for name, value in vars(module).items()
        if name.startswith(prefix) and name not in exclude and isinstance(value, int)
    }


def test_index_tables_are_one_slot_each() -> None:
    """The ``G_*`` (grid) and ``S_*`` (observation spec) indices cover their vector's head
    once each, so two names never share a slot and none is left unwritten."""
    from cuf_gym.envs import _observation_kernels as ok

    grid = _indices(fk, "G_")
    assert sorted(grid.values()) == list(range(fk.GRID_SIZE))
    spec = _indices(ok, "S_", exclude=("S_PARTS",))
    assert sorted(spec.values()) == list(range(ok.S_PARTS))


def test_spec_vector_puts_each_value_at_its_index() -> None:
    from cuf_gym.envs import _observation_kernels as ok

    parts = ("velocity", "path", "time")
    spec = ok.spec_vector(parts, (1.0, 2.0, 3.0, 4.0), 5.0, 6.0, 7.0, 8.0, 9.0, 10.0, 11)
    named = {
        "S_CX": 1.0, "S_CY": 2.0, "S_HX": 3.0, "S_HY": 4.0, "S_V_MAX": 5.0, "S_W_MAX": 6.0, "S_L_C": 7.0,
        "S_LENGTH": 8.0, "S_TIME_LIMIT": 9.0, "S_LIDAR_RANGE": 10.0, "S_N_RAYS": 11.0, "S_N_PARTS": 3.0,
    }  # fmt: skip
    assert {name: spec[getattr(ok, name)] for name in named} == named
    assert spec[ok.S_PARTS :].tolist() == [ok.PART_CODES[p] for p in parts]
