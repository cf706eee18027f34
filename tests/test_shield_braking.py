"""The safety shield when braking is all it can send: a policy that already asks for braking
gets its own action back (the same array, no intervention), flagged unverified when even
braking cannot be verified; a faster action is replaced by braking."""

from __future__ import annotations

from cuf_gym import Robot, Workspace
from cuf_gym.envs.path_following import PathFollowingEnv
from cuf_gym.path import ReferencePath
from cuf_gym.scenarios import Scenario
from cuf_gym.wrappers import SafetyShield


def _shield_at_speed_before_a_wall() -> tuple[SafetyShield, PathFollowingEnv]:
    """The project's robot at full speed, its nose 1 unit before a wall: no braking from
    there stops in time (it takes 2.75 units)."""
    robot = Robot.default()
    box = Workspace.boundary([[-30.0, -30.0], [robot.characteristic_length + 1.0, -30.0],
                              [robot.characteristic_length + 1.0, 30.0], [-30.0, 30.0]])  # fmt: skip
    path = ReferencePath.from_waypoints([[0.0, 0.0], [10.0, 0.0]])
    sc = Scenario("wall ahead", robot, box, path, (0.0, 0.0, 0.0), (10.0, 0.0, 0.0))
    base = PathFollowingEnv(sc, cu_robot=0.2, sensor_noise=0.0)
    shield = SafetyShield(base)
    shield.reset(seed=0, options={"command": (robot.v_max, 0.0)})
    return shield, base


def test_braking_asked_for_comes_back_as_the_same_action() -> None:
    shield, base = _shield_at_speed_before_a_wall()
    brake = base.action_from_vw(0.0, 0.0)
    assert shield.action(brake) is brake
    assert shield.interventions == 0 and shield.unverified == 1


def test_a_faster_action_is_replaced_by_braking() -> None:
    shield, base = _shield_at_speed_before_a_wall()
    _, _, _, _, info = shield.step(base.action_from_vw(base.robot.v_max, 0.0))
    assert info["shield_intervened"] and info["shield_unverified"] and info["shield_interventions"] == 1
    assert base.command == (base.robot.v_max - base.robot.a_max * base.T, 0.0)  # the hardest braking
