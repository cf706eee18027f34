"""Bounds the command check relies on, each pinned by a case at its edge: it checks braking
sequences as long as the hardest braking from the top speeds takes (so full-speed commands
verify in open space); its early exit bounds the travel of every braking period left, so a
wall that only a late period reaches refuses the command; its skip of the exact sweep
test for a wall beside the hull of a period's end poses allows for the sagitta of the
points' arcs, so a turn whose nose bulges past that hull into a post is refused; and a robot
within ``wall_margin`` of a wall counts as colliding."""

from __future__ import annotations

import math

import numpy as np
import pytest

from cuf_gym import Robot, Workspace
from cuf_gym.command_check import CommandCheck
from cuf_gym.geometry import arc_pose, clearance, collides, limit_command, swept_collides

ROBOT = Robot.default()
T = 0.5
#: A square room [unit] far larger than the robot's braking from full speed.
ROOM = Workspace.boundary([[-100.0, -100.0], [100.0, -100.0], [100.0, 100.0], [-100.0, 100.0]])


def _braking(robot: Robot, v: float, w: float) -> list[tuple[float, float]]:
    """The command ``(v, w)`` and the hardest braking after it by the env's acceleration
    limits, one command per period, down to the stopped one."""
    commands = [(v, w)]
    while commands[-1] != (0.0, 0.0):
        commands.append(limit_command(0.0, 0.0, *commands[-1], robot, T))
    return commands


@pytest.mark.parametrize(
    ("v", "w"), [(1.0, 0.0), (-1.0, 0.0), (0.0, 1.0), (0.0, -1.0), (1.0, 1.0), (-1.0, -1.0), (0.5, 0.3)]
)
def test_full_speed_commands_verify_in_open_space(v: float, w: float) -> None:
    check = CommandCheck(ROBOT, ROOM, 0.2, 0.1, T)
    assert check.max_periods == len(_braking(ROBOT, ROBOT.v_max, ROBOT.w_max))
    assert check.is_safe((0.0, 0.0, 0.0), v * ROBOT.v_max, w * ROBOT.w_max)
    shorter = CommandCheck(ROBOT, ROOM, 0.2, 0.1, T, max_periods=check.max_periods - 1)
    assert shorter.is_safe((0.0, 0.0, 0.0), 0.0, 0.0)
    if max(abs(v), abs(w)) == 1.0:  # no stop within one period fewer
        assert not shorter.is_safe((0.0, 0.0, 0.0), v * ROBOT.v_max, w * ROBOT.w_max)


def test_a_wall_that_only_a_late_braking_period_reaches_refuses_the_command() -> None:
    """A 1 x 1 robot with long braking (20 periods, 5.25 unit from full speed): with a wall
    4.2 units ahead, the first period and its whole box reach nowhere near it, but the
    nominal braking itself runs into it, so the command is refused; 12 units ahead it is
    accepted."""
    small = Robot(np.array([[-0.5, -0.5], [0.5, -0.5], [0.5, 0.5], [-0.5, 0.5]]), wheelbase=2.0, a_max=0.1)
    braking = _braking(small, 1.0, 0.0)
    for gap, refused in ((4.2, True), (12.0, False)):
        wall = Workspace.thin_wall((0.5 + gap, -10.0), (0.5 + gap, 10.0))
        q, hits = (0.0, 0.0, 0.0), False
        for v, w in braking:  # the nominal motion, exactly
            hits |= bool(swept_collides(small, wall, q, v, w, T))
            q = arc_pose(*q, v, w, T)
        assert hits == refused
        check = CommandCheck(small, wall, 0.05, 0.0, T)
        assert check.max_periods == len(braking) == 21
        assert check.is_safe((0.0, 0.0, 0.0), 1.0, 0.0) is not refused


@pytest.mark.parametrize("cu", [0.0, 0.2])
def test_a_turn_whose_arc_bulges_past_its_end_poses_into_a_post_is_refused(cu: float) -> None:
    """A turn in place at ``w_max`` (half a radian in the period): the nose's arc bulges
    0.44 unit past the chord between its end points (the sagitta ``l_c (1 - cos(w T /
    2))``); a post half-way, 0.27 to 0.32 unit past the chord, is touched by the sweep but
    by neither end pose, and the robot turns away from it while braking."""
    lc, half = ROBOT.characteristic_length, 0.5 * ROBOT.w_max * T
    c, s = math.cos(half), math.sin(half)
    post = Workspace.thin_wall((14.15 * c, 14.15 * s), (14.2 * c, 14.2 * s))
    assert 14.15 - lc * c > 0.27 and lc * (1.0 - c) > 0.44
    q = (0.0, 0.0, 0.0)
    assert not collides(ROBOT, post, q) and not collides(ROBOT, post, arc_pose(*q, 0.0, ROBOT.w_max, T))
    assert swept_collides(ROBOT, post, q, 0.0, ROBOT.w_max, T)
    assert not CommandCheck(ROBOT, post, cu, 0.0, T).is_safe(q, 0.0, ROBOT.w_max)


def test_a_robot_within_the_wall_margin_counts_as_colliding() -> None:
    """The robot 0.1 unit above a wall: standing still is refused for a wall margin of
    0.2 unit and accepted for 0.05; the first period grows the robot by the margin."""
    wall = Workspace.thin_wall((-20.0, -4.6), (20.0, -4.6))  # the lowest vertex is at y = -4.5
    q = (0.0, 0.0, 0.0)
    assert clearance(ROBOT, wall, q) == pytest.approx(0.1)
    wide, narrow = (CommandCheck(ROBOT, wall, 0.2, 0.0, T, wall_margin=m) for m in (0.2, 0.05))
    assert wide.first_margin(q) == 0.2 and narrow.first_margin(q) == 0.05
    assert not wide.is_safe(q, 0.0, 0.0) and wide.first_safe(q, [(0.0, 0.0), (0.1, 0.0)]) is None
    assert narrow.is_safe(q, 0.0, 0.0)
