"""The command check's perturbation box is the whole box ``cu_robot``: a command whose exact
CCU (:func:`cuf_gym.lcu.exact.exact_ccu`) lies between ``cu / 2`` and ``cu`` is refused by
the check for ``cu`` and accepted by the check for ``cu / 2``, one whose exact CCU is above
``cu`` is accepted, and the safety shield decides as the check does.

The command: the project's robot turning in place at ``alpha_max T`` (it stops in the next
period, so the braking adds only the stopped robot), past a post just outside the circle
that its nose sweeps, half-way through the period. The nominal turn misses the post; the
box's unequal wheel errors add a translation along the heading, pushing the nose out. The
post is placed by bisection on its distance to that circle, to a chosen exact CCU."""

from __future__ import annotations

import math

import numpy as np
import pytest

from cuf_gym import Robot, Workspace
from cuf_gym.command_check import CommandCheck
from cuf_gym.envs.path_following import PathFollowingEnv
from cuf_gym.lcu.exact import exact_ccu
from cuf_gym.path import ReferencePath
from cuf_gym.scenarios import Scenario
from cuf_gym.wrappers import SafetyShield

ROBOT = Robot.default()
#: Control period [s] (the env's default) and the wheel-speed error bound of the checks.
T, CU = 0.5, 0.2
#: The command: a turn in place at the largest rate that stops in one period [rad/s].
W = ROBOT.alpha_max * T
#: The command's wheel speeds [unit/s].
V_R, V_L = 0.5 * ROBOT.wheelbase * W, -0.5 * ROBOT.wheelbase * W
#: Tolerance of the exact CCU (absolute, on the fraction).
TOL = 1e-4


def _post(gap: float) -> Workspace:
    """A radial stub starting ``gap`` [unit] outside the circle of the nose (``l_c``, the
    robot at the origin, heading 0), where the nominal turn has the nose half-way
    through the period."""
    c, s = math.cos(W * T / 2.0), math.sin(W * T / 2.0)
    r0 = ROBOT.characteristic_length + gap
    return Workspace.thin_wall((r0 * c, r0 * s), ((r0 + 0.5) * c, (r0 + 0.5) * s))


def _ccu(post: Workspace) -> float:
    value = exact_ccu(ROBOT, post, (0.0, 0.0, 0.0), V_R, V_L, T, u_max=2.0, tol=TOL)
    assert isinstance(value, float)
    return value


def post_at_ccu(target: float) -> Workspace:
    """The post whose command's exact CCU is ``target`` (within ``2 TOL``), by bisection
    on its gap to the nose's circle (the CCU grows with the gap)."""
    lo, hi = 0.0, 0.05
    assert _ccu(_post(lo)) < target < _ccu(_post(hi))
    for _ in range(40):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if _ccu(_post(mid)) < target else (lo, mid)
    post = _post(hi)
    assert abs(_ccu(post) - target) <= 2.0 * TOL
    return post


@pytest.fixture(scope="module")
def between() -> Workspace:
    """The post of a command safe for the box ``CU / 2`` but not for ``CU``."""
    return post_at_ccu(0.75 * CU)


@pytest.fixture(scope="module")
def above() -> Workspace:
    """The post of a command safe for the box ``CU`` (exact CCU ``1.25 CU``)."""
    return post_at_ccu(1.25 * CU)


def test_check_refuses_a_command_unsafe_only_for_the_whole_box(between: Workspace, above: Workspace) -> None:
    q = (0.0, 0.0, 0.0)
    whole, half = CommandCheck(ROBOT, between, CU, 0.0, T), CommandCheck(ROBOT, between, 0.5 * CU, 0.0, T)
    assert not whole.is_safe(q, 0.0, W)
    assert half.is_safe(q, 0.0, W)  # the refusal is the box's: the braking adds nothing here
    table = np.array([[0.0, W], [0.0, 0.0]])
    assert whole.first_safe(q, table) == (0.0, 0.0) and half.first_safe(q, table) == (0.0, W)
    assert CommandCheck(ROBOT, above, CU, 0.0, T).is_safe(q, 0.0, W)  # as the exact CCU says


def _shielded_turn(post: Workspace, cu_robot: float | None) -> tuple[bool, tuple[float, float]]:
    """Whether the shield (assuming ``cu_robot``; ``None``: the env's ``CU``) changed the
    noise-free env's first action, a turn in place at ``W`` from the origin, and the
    command the env applied."""
    box = Workspace.boundary([[-30.0, -30.0], [30.0, -30.0], [30.0, 30.0], [-30.0, 30.0]])
    path = ReferencePath.from_waypoints([[0.0, 0.0], [20.0, 0.0]])
    sc = Scenario("post", ROBOT, box + post, path, (0.0, 0.0, 0.0), (20.0, 0.0, 0.0))
    base = PathFollowingEnv(sc, cu_robot=CU, sensor_noise=0.0, T=T)
    env = SafetyShield(base, cu_robot=cu_robot)
    env.reset(seed=0)
    _, _, _, _, info = env.step(base.action_from_vw(0.0, W))
    return info["shield_intervened"], base.command


def test_shield_refuses_a_command_unsafe_only_for_the_whole_box(between: Workspace, above: Workspace) -> None:
    intervened, command = _shielded_turn(between, None)
    assert intervened and command[0] == 0.0 and 0.0 <= command[1] < W  # a slower turn, or braking
    assert _shielded_turn(between, 0.5 * CU) == (False, (0.0, W))
    assert _shielded_turn(above, None) == (False, (0.0, W))
