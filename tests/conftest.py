"""Shared fixtures for the geometry / exact-LCU tests (kept small on purpose)."""

from __future__ import annotations

import numpy as np
import pytest

from cuf_gym.geometry import Robot, Workspace


@pytest.fixture(scope="session")
def default_robot() -> Robot:
    return Robot.default()


@pytest.fixture(scope="session")
def rect_robot() -> Robot:
    """A 4 x 2 rectangle, mirror-symmetric about the body x axis, wheelbase 2."""
    return Robot(np.array([[-1.0, -1.0], [3.0, -1.0], [3.0, 1.0], [-1.0, 1.0]]), wheelbase=2.0)


def corridor(half_width: float = 10.0, x0: float = -60.0, x1: float = 60.0) -> Workspace:
    """Straight corridor along +x: lower wall P->Q eastward, upper wall westward (free inside)."""
    return Workspace.polyline([[x0, -half_width], [x1, -half_width]]) + Workspace.polyline(
        [[x1, half_width], [x0, half_width]]
    )


@pytest.fixture(scope="session")
def corridor_ws() -> Workspace:
    return corridor()


@pytest.fixture(scope="session")
def bend_ws() -> Workspace:
    """A small 4-segment scene: a corridor with an L bend (free side on the left of each)."""
    return Workspace(
        np.array(
            [
                [[-40.0, -8.0], [20.0, -8.0]],
                [[20.0, -8.0], [20.0, 40.0]],
                [[4.0, 40.0], [4.0, 8.0]],
                [[4.0, 8.0], [-40.0, 8.0]],
            ]
        )
    )
