"""Grazes inside one substep: a long robot turning in place sweeps its nose past a small
post, touching it for a moment that starts and ends within one substep. The substep before
the contact ends near the post (within the broad phase's capsule radius) and the substep
that holds the contact ends clear of it, so only the substep rule's "a near pose at
**either** end" sends that substep to the exact swept test: the simulation and the env
must report the collision, on the substep that holds it."""

from __future__ import annotations

import math

import numpy as np
import pytest

from cuf_gym import Robot, Workspace
from cuf_gym.envs.path_following import PathFollowingEnv
from cuf_gym.envs.simulation import BROAD_PHASE, DEFAULT_SAFETY_BUFFER, Simulation, _first_contact, n_substeps
from cuf_gym.geometry import clearance, collides, swept_collides
from cuf_gym.geometry.kinematics import arc_pose
from cuf_gym.path import ReferencePath
from cuf_gym.scenarios import Scenario

#: Turn rate [rad/s] and control period [s] of the graze (the env's w_max and T).
W, T = 1.0, 0.5
#: The contact starts this fraction of a substep after the substep's start.
FRACTION = 0.01
#: The post: a radial stub of this length [unit] whose outer end lies this far [unit]
#: inside the circle the nose's farthest vertex sweeps.
LENGTH, DEPTH = 0.01, 0.002
#: Capsule radius [unit] of the broad phase of a simulation with the default safety buffer
#: (the env's default).
RADIUS = max(BROAD_PHASE, DEFAULT_SAFETY_BUFFER)
#: A long thin robot (l_c = 7) and the project's robot (l_c = 14.32).
ROBOTS = {
    "thin": Robot(np.array([[-1.0, -0.3], [6.0, -0.1], [7.0, 0.0], [6.0, 0.1], [-1.0, 0.3]]), wheelbase=0.5),
    "default": Robot.default(),
}


def _post(robot: Robot, angle: float) -> Workspace:
    """The post, both sides touchable, on the ray at ``angle`` [rad] from the farthest
    vertex's direction (robot at the origin, heading 0; world frame)."""
    tip = robot.vertices[int(np.argmax(np.hypot(robot.vertices[:, 0], robot.vertices[:, 1])))]
    a = math.atan2(tip[1], tip[0]) + angle
    outer = robot.characteristic_length - DEPTH
    c, s = math.cos(a), math.sin(a)
    return Workspace.thin_wall(((outer - LENGTH) * c, (outer - LENGTH) * s), (outer * c, outer * s))


def _contact_time(robot: Robot, post: Workspace) -> float:
    """Time [s] of the first contact of the turn in place from the origin (heading 0)
    with ``post``, located by the simulation's own bisection over ``[0, T]``."""
    verts = np.ascontiguousarray(robot.vertices, dtype=np.float64)
    segs = np.ascontiguousarray(post.segments, dtype=np.float64)
    return float(_first_contact(verts, segs, 0.0, 0.0, 0.0, 0.0, W, T, 60)[2]) / W


def graze(robot: Robot, radius: float) -> tuple[Workspace, int]:
    """The post that the turn in place ``(0, W)`` for ``T`` from the origin (heading 0)
    first touches ``FRACTION`` of a substep into substep ``k`` (0-based, half-way through
    the period), and ``k``. The turn is rotationally symmetric about the axle: turning the
    post by ``W dt`` about the origin delays the contact by ``dt``."""
    n = n_substeps(0.0, W, robot.characteristic_length, T, radius)
    dt, k = T / n, n // 2
    angle = W * (k + FRACTION) * dt  # the nose's farthest vertex starts the contact there
    for _ in range(2):
        angle += W * ((k + FRACTION) * dt - _contact_time(robot, _post(robot, angle)))
    return _post(robot, angle), k


def _check_graze(robot: Robot, post: Workspace, k: int, radius: float) -> None:
    """The graze is one: substep ``k`` starts collision-free within ``radius`` of the
    post (near), ends collision-free and farther than ``radius`` from it (not near, with a
    margin far above Chipmunk's round-off), and its exact swept arc touches the post."""
    n = n_substeps(0.0, W, robot.characteristic_length, T, radius)
    dt = T / n
    start, end = arc_pose(0.0, 0.0, 0.0, 0.0, W, k * dt), arc_pose(0.0, 0.0, 0.0, 0.0, W, (k + 1) * dt)
    assert not collides(robot, post, start) and not collides(robot, post, end)
    assert 0.0 < clearance(robot, post, start) < radius < clearance(robot, post, end) - 0.02
    assert swept_collides(robot, post, start, 0.0, W, dt)
    sim = Simulation(robot, post)
    sim.set_pose(*start)
    assert sim.near()
    sim.set_pose(*end)
    assert not sim.near()


@pytest.mark.parametrize("chained", [False, True])
@pytest.mark.parametrize("name", sorted(ROBOTS))
def test_simulation_reports_a_graze_between_substep_ends(name: str, chained: bool) -> None:
    robot = ROBOTS[name]
    post, k = graze(robot, RADIUS)
    _check_graze(robot, post, k, RADIUS)
    sim = Simulation(robot, post)
    assert sim.radius == RADIUS
    sim.set_pose(0.0, 0.0, 0.0)
    n = n_substeps(0.0, W, robot.characteristic_length, T, RADIUS)
    step = sim.advance_chained([(0.0, W)] * n, T) if chained else sim.advance(0.0, W, T)
    assert step.collided and step.substeps == k + 1 and step.clearance == 0.0
    assert k * T / n < step.theta / W < (k + 2 * FRACTION) * T / n  # the contact's time, on its substep
    assert collides(robot, post, (step.x, step.y, step.theta))


def test_env_reports_a_graze_between_substep_ends() -> None:
    """The PathFollowing env, noise-free, turning in place at ``w_max`` past the post:
    the step terminates with a collision on the substep of the contact."""
    robot = ROBOTS["default"]
    post, k = graze(robot, RADIUS)
    _check_graze(robot, post, k, RADIUS)
    box = Workspace.boundary([[-30.0, -30.0], [30.0, -30.0], [30.0, 30.0], [-30.0, 30.0]])
    path = ReferencePath.from_waypoints([[0.0, 0.0], [20.0, 0.0]])
    sc = Scenario("graze", robot, box + post, path, (0.0, 0.0, 0.0), (20.0, 0.0, 0.0))
    env = PathFollowingEnv(sc, cu_robot=0.0, sensor_noise=0.0, T=T)
    env.reset(seed=0, options={"command": (0.0, W)})
    _, _, terminated, _, info = env.step(env.action_from_vw(0.0, W))
    assert terminated and info["collision"] and info["n_substeps"] == k + 1
