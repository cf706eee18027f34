"""Pymunk simulation of the robot in a workspace (no rendering, no Gymnasium).

The robot is a **kinematic** body carrying a :class:`pymunk.Poly` of
:attr:`Robot.vertices`; every workspace segment is a static :class:`pymunk.Segment` of
radius :data:`DEFAULT_MARGIN` (the *collision margin*). Pymunk is used for collision
queries and ray casts only: the pose is never integrated from the body's velocity.

Motion over one control period ``T`` follows the **exact arc** of the applied (noisy)
``(v, w)`` (docs/definitions.md §Kinematics): each substep pose is set from the closed form of
:func:`cuf_gym.geometry.kinematics.integrate_arc` (its scalar twin
:func:`~cuf_gym.geometry.kinematics.arc_pose` gives bit-identical results), the shapes are reindexed
(``space.reindex_shapes_for_body``) and ``space.shape_query(robot_shape)`` tells
whether the robot touches a wall capsule. (Chipmunk generates no collision pairs between
kinematic and static bodies, so collision callbacks would never fire.)

**Substep rule.** A body point at distance ``rho <= l_c`` from the axle centre moves at
speed ``|v + w x rho| <= |v| + |w| l_c``, so over a substep of ``dt`` it moves at most
``d = (|v| + |w| l_c) dt``. If the exact polygon touches a segment at some time ``t``,
the nearest checked time is at most ``dt / 2`` away, where that body point is within
``d / 2`` of the segment, i.e. inside the segment's capsule when ``d / 2 < margin``.
:func:`n_substeps` therefore takes the smallest ``n`` with
``(|v| + |w| l_c) T / n < 2 margin``: Pymunk then misses no collision of the exact swept
arc (it may report extra ones closer than ``margin`` to a wall, a conservative bias).
The pose at the start of every period has been checked by the previous period (or at
reset), so each substep checks its end pose.
"""

from __future__ import annotations

import math

import pymunk

from ..geometry.kinematics import arc_pose
from ..geometry.robot import Robot
from ..geometry.workspace import Workspace

__all__ = ["DEFAULT_MARGIN", "Simulation", "n_substeps"]

#: Radius of the wall capsules [unit]: the robot "collides" when closer than this to a
#: wall. 0.2 unit is 1 % of the default robot's length and 0.4 control periods at v_max.
DEFAULT_MARGIN = 0.2

_WALL_CATEGORY = 0b01
_ROBOT_CATEGORY = 0b10
_RAY_FILTER = pymunk.ShapeFilter(mask=_WALL_CATEGORY)
_WALL_FILTER = pymunk.ShapeFilter(categories=_WALL_CATEGORY)
_ROBOT_FILTER = pymunk.ShapeFilter(categories=_ROBOT_CATEGORY)


def n_substeps(v_abs: float, w_abs: float, l_c: float, T: float, margin: float) -> int:
    """Smallest ``n >= 1`` with ``(v_abs + w_abs l_c) T / n < 2 margin`` (module docstring)."""
    return int((v_abs + w_abs * l_c) * T / (2.0 * margin)) + 1


class Simulation:
    """One Pymunk space holding the robot and the walls.

    :param robot: the robot (polygon, characteristic length ``l_c``).
    :param workspace: wall segments.
    :param margin: wall capsule radius [unit] (the collision margin), ``> 0``.

    A new :class:`pymunk.Space` is built by the constructor and by :meth:`new_space`, which
    environments call at every reset (Pymunk caches contact state). Pickling stores the
    robot, workspace, margin and pose, and rebuilds the space.
    """

    def __init__(self, robot: Robot, workspace: Workspace, margin: float = DEFAULT_MARGIN) -> None:
        margin = float(margin)
        if not (math.isfinite(margin) and margin > 0.0):
            raise ValueError(f"margin must be a positive length [unit], got {margin}")
        self.robot = robot
        self.workspace = workspace
        self.margin = margin
        self.l_c = robot.characteristic_length
        self.pose = (0.0, 0.0, 0.0)
        self._build()

    def _build(self) -> None:
        """Create the wall shapes (on a static body of our own) and a first space."""
        self._walls_body = pymunk.Body(body_type=pymunk.Body.STATIC)
        self._walls = []
        for (px, py), (qx, qy) in self.workspace.segments.tolist():
            seg = pymunk.Segment(self._walls_body, (px, py), (qx, qy), self.margin)
            seg.filter = _WALL_FILTER
            self._walls.append(seg)
        self.body = pymunk.Body(body_type=pymunk.Body.KINEMATIC)
        self.shape = pymunk.Poly(self.body, [tuple(p) for p in self.robot.vertices.tolist()], radius=0.0)
        self.shape.filter = _ROBOT_FILTER
        self.space: pymunk.Space | None = None
        self.new_space()

    def new_space(self) -> None:
        """Move the walls and the robot into a fresh :class:`pymunk.Space` (environments
        call this at every reset: no state of an earlier episode survives). The shapes
        themselves are immutable here and are reused, which saves most of a reset."""
        if self.space is not None:
            self.space.remove(self._walls_body, *self._walls, self.body, self.shape)
        self.space = pymunk.Space()
        self.space.add(self._walls_body, *self._walls, self.body, self.shape)
        self.set_pose(*self.pose)

    def __getstate__(self) -> dict:
        return {"robot": self.robot, "workspace": self.workspace, "margin": self.margin, "pose": self.pose}

    def __setstate__(self, state: dict) -> None:
        self.robot, self.workspace = state["robot"], state["workspace"]
        self.margin, self.pose = state["margin"], state["pose"]
        self.l_c = self.robot.characteristic_length
        self._build()

    # ------------------------------------------------------------------ queries
    def set_pose(self, x: float, y: float, theta: float) -> None:
        """Place the robot at ``(x, y, theta)`` and reindex its shape."""
        body = self.body
        body.position = (x, y)
        body.angle = theta
        assert self.space is not None
        self.space.reindex_shapes_for_body(body)
        self.pose = (x, y, theta)

    def in_collision(self) -> bool:
        """Whether the robot at its current pose touches a wall capsule."""
        assert self.space is not None
        return bool(self.space.shape_query(self.shape))

    def advance(self, v: float, w: float, T: float) -> tuple[float, float, float, bool, int]:
        """Move on the exact arc of ``(v, w)`` for ``T`` [s] from the current pose,
        checking collisions at every substep (module docstring).

        :returns: ``(x, y, theta, collided, n)``: the pose of the first colliding substep
            (or the end pose), whether a collision occurred, and the substep count.
        """
        x0, y0, th0 = self.pose
        n = n_substeps(abs(v), abs(w), self.l_c, T, self.margin)
        body, space, shape = self.body, self.space, self.shape
        assert space is not None
        reindex, query = space.reindex_shapes_for_body, space.shape_query
        for k in range(1, n + 1):
            t = T if k == n else T * k / n
            x, y, th = arc_pose(x0, y0, th0, v, w, t)
            body.position = (x, y)
            body.angle = th
            reindex(body)
            if query(shape):
                self.pose = (x, y, th)
                return x, y, th, True, k
        self.pose = (x, y, th)
        return x, y, th, False, n

    def advance_chained(
        self, controls: list[tuple[float, float]], T: float
    ) -> tuple[float, float, float, bool, int]:
        """Like :meth:`advance`, with one ``(v, w)`` per substep (per-substep noise):
        substep ``k`` holds ``controls[k]`` for ``T / len(controls)`` from the previous
        substep's pose. The caller sizes the
        list with :func:`n_substeps` on the largest possible ``|v|`` and ``|w|``."""
        x, y, th = self.pose
        n = len(controls)
        dt = T / n
        body, space, shape = self.body, self.space, self.shape
        assert space is not None
        for k, (v, w) in enumerate(controls, start=1):
            x, y, th = arc_pose(x, y, th, v, w, dt)
            body.position = (x, y)
            body.angle = th
            space.reindex_shapes_for_body(body)
            if space.shape_query(shape):
                self.pose = (x, y, th)
                return x, y, th, True, k
        self.pose = (x, y, th)
        return x, y, th, False, n

    def lidar(self, n_rays: int, max_range: float) -> list[float]:
        """Ranges [unit] of ``n_rays`` rays from the axle centre at the current pose, at
        headings ``theta + 2 pi k / n_rays``, to the first wall capsule (so a range is
        about ``margin`` shorter than the distance to the wall's centre line), capped at
        ``max_range``. The robot's own shape is excluded."""
        x, y, th = self.pose
        assert self.space is not None
        query = self.space.segment_query_first
        out = []
        step = 2.0 * math.pi / n_rays
        for k in range(n_rays):
            a = th + k * step
            hit = query((x, y), (x + max_range * math.cos(a), y + max_range * math.sin(a)), 0.0, _RAY_FILTER)
            out.append(max_range if hit is None else hit.alpha * max_range)
        return out
