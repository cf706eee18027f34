"""Pymunk simulation of the robot in a workspace (no rendering, no Gymnasium).

The robot is a **kinematic** body carrying a :class:`pymunk.Poly` of
:attr:`Robot.vertices`; every workspace segment is a static :class:`pymunk.Segment` of
radius :attr:`Simulation.radius` (``max(BROAD_PHASE, safety_buffer)``). Pymunk is used
as the **broad phase** of the collision test and for ray casts only: the pose is never
integrated from the body's velocity.

**Collision means touching** (docs/definitions.md §Collision): the robot collides when its
polygon touches or overlaps a wall segment, the closed-set criterion the LCU, the
estimated field and the follower's guarantee are defined for. Motion over one control
period ``T`` follows the **exact arc** of the applied (noisy) ``(v, w)`` (docs/definitions.md
§Kinematics), cut into substeps; each substep pose is set from the closed form of
:func:`cuf_gym.geometry.kinematics.integrate_arc` (its scalar twin
:func:`~cuf_gym.geometry.kinematics.arc_pose` gives bit-identical results), the shapes are
reindexed and Chipmunk's shape query (``space.shape_query(robot_shape)``, called without
its Python list of hits) tells whether the robot is within the capsule radius of a wall
(*near*). A substep with a near pose at either end is then
decided by the exact continuous test
(:func:`~cuf_gym.geometry._kernels.swept_collides_one`, the kernel of
:func:`~cuf_gym.geometry.collision.swept_collides`) on its arc, and a hit is located by
bisection of the arc's time to the first contact. (Chipmunk generates no collision pairs
between kinematic and static bodies, so collision callbacks would never fire.)

**Substep rule.** A body point at distance ``rho <= l_c`` from the axle centre moves at
speed ``|v + w x rho| <= |v| + |w| l_c``, so over a substep of ``dt`` it moves at most
``d = (|v| + |w| l_c) dt``. If the exact polygon touches a segment at some time ``t``,
the nearest substep end is at most ``dt / 2`` away, where that body point is within
``d / 2`` of the segment, i.e. inside the segment's capsule when ``d / 2 < radius``.
:func:`n_substeps` therefore takes the smallest ``n`` with
``(|v| + |w| l_c) T / n < 2 radius``: every touching lies on a substep with a near end,
which the exact test then decides, so the simulation misses no collision and reports
none that the exact swept arc does not have.

**Far substeps.** At the start of a period that is not near, the exact clearance ``c0``
(:func:`~cuf_gym.geometry._kernels.clearance_one`) bounds every later one: after substeps
that move body points at most ``d`` (the sum of their ``(|v| + |w| l_c) dt``) the robot is
at least ``c0 - d`` from every wall. Substeps with ``c0 - d`` above the capsule radius (and
a small slack) are therefore not near, and skip the broad phase: the same poses and
outcomes without the Pymunk query. A period whose substeps all skipped it leaves a bound
of the same kind at its end pose (what is left of ``c0 - d``); the next period starts
from that bound instead of a new exact clearance when the bound exceeds all the motion the
period can make, so that all its substeps skip too. A period of one arc (:meth:`Simulation.advance`)
whose substeps all skip computes only its end pose, the same call as its last substep's,
and the Pymunk body follows the robot only when a query needs it (:attr:`Simulation.body`).

**Near misses.** Each near substep pose also gets its exact clearance
(:func:`~cuf_gym.geometry._kernels.clearance_one`); :attr:`Step.clearance` is the smallest
one of the period (``inf`` when no pose was near). Environments report a clearance below
their ``safety_buffer`` as a near miss (a cost in ``info``), never as a collision.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
import pymunk
from numba import njit

from .._compat import overlaps as _overlaps
from .._compat import place_body as _place
from ..geometry import _kernels
from ..geometry.robot import Robot
from ..geometry.workspace import Workspace

__all__ = ["BROAD_PHASE", "DEFAULT_SAFETY_BUFFER", "Simulation", "Step", "n_substeps"]

#: Smallest radius of the wall capsules of Pymunk's broad phase [unit] (a pose within it
#: of a wall is *near* and goes to the exact test). 0.2 unit is 1 % of the default robot's
#: length and 0.4 control periods at v_max; it sets the substep count (:func:`n_substeps`).
BROAD_PHASE = 0.2
#: Slack [unit] of the broad-phase skip (module docstring, "Far substeps"): far more than
#: Chipmunk's round-off in its capsule distance.
_FAR_MARGIN = 1e-3
#: Default distance to a wall below which a pose is a near miss [unit] (the environments'
#: ``safety_buffer``; a cost in ``info``, not a collision).
DEFAULT_SAFETY_BUFFER = 0.2
#: Bisection steps locating the first contact on a substep's arc (its time to
#: ``dt / 2**40``).
_CONTACT_BISECTIONS = 40

_WALL_CATEGORY = 0b01
_ROBOT_CATEGORY = 0b10
_RAY_FILTER = pymunk.ShapeFilter(mask=_WALL_CATEGORY)
_WALL_FILTER = pymunk.ShapeFilter(categories=_WALL_CATEGORY)
_ROBOT_FILTER = pymunk.ShapeFilter(categories=_ROBOT_CATEGORY)


@njit(cache=True)
def _first_contact(verts, segs, x, y, th, v, w, dt, bisections):  # pragma: no cover - numba
    """The pose of the first contact on the arc of ``(v, w)`` from the collision-free pose
    ``(x, y, th)``, which touches a wall within ``dt`` [s]: ``bisections`` halvings of the
    time, each by :func:`~cuf_gym.geometry._kernels.swept_collides_one` (the pose returned
    touches or overlaps by at most the last interval's motion), in one compiled call."""
    lo, hi = 0.0, dt
    for _ in range(bisections):
        mid = 0.5 * (lo + hi)
        if _kernels.swept_collides_one(verts, segs, x, y, th, v, w, mid):
            hi = mid
        else:
            lo = mid
    return _kernels.arc_step(x, y, th, v, w, hi)


def n_substeps(v_abs: float, w_abs: float, l_c: float, T: float, radius: float) -> int:
    """Smallest ``n >= 1`` with ``(v_abs + w_abs l_c) T / n < 2 radius`` (module docstring)."""
    return int((v_abs + w_abs * l_c) * T / (2.0 * radius)) + 1


class Step(NamedTuple):
    """What :meth:`Simulation.advance` did over one control period.

    :ivar x, y, theta: the end pose [unit, unit, rad] (world frame), or the pose of the
        first contact when ``collided``.
    :ivar collided: the robot touched a wall (exact test).
    :ivar substeps: substeps simulated (up to the contact).
    :ivar clearance: smallest exact distance [unit] from the robot to a wall over the
        near substep poses (``inf`` when none was within :attr:`Simulation.radius`; 0 at a
        contact).
    """

    x: float
    y: float
    theta: float
    collided: bool
    substeps: int
    clearance: float


class Simulation:
    """One Pymunk space holding the robot and the walls, with the exact collision test.

    :param robot: the robot (polygon, characteristic length ``l_c``).
    :param workspace: wall segments.
    :param safety_buffer: distance to a wall [unit] that counts as a near miss (``>= 0``);
        the wall capsules get radius ``max(BROAD_PHASE, safety_buffer)``, so every pose
        closer than the buffer is measured exactly.

    The constructor builds the one :class:`pymunk.Space` of the simulation's life: it is
    only queried (``shape_query``, ``segment_query_first``), never stepped, so no contact
    state builds up in it and a query's answer depends on the current pose alone; an
    environment's reset only moves the robot. Pickling stores the robot, workspace, buffer
    and pose, and rebuilds the space.
    """

    def __init__(
        self, robot: Robot, workspace: Workspace, safety_buffer: float = DEFAULT_SAFETY_BUFFER
    ) -> None:
        safety_buffer = float(safety_buffer)
        if not (math.isfinite(safety_buffer) and safety_buffer >= 0.0):
            raise ValueError(f"safety_buffer must be a finite length >= 0 [unit], got {safety_buffer}")
        self.robot = robot
        self.workspace = workspace
        self.safety_buffer = safety_buffer
        #: Radius of the wall capsules of the broad phase [unit].
        self.radius = max(BROAD_PHASE, safety_buffer)
        self.l_c = robot.characteristic_length
        self.pose = (0.0, 0.0, 0.0)
        self._body_behind = False  # the body lags :attr:`pose` (see :attr:`body`)
        self._far = -1.0  # the far-motion budget carried to the next period (see _run)
        self._build()

    def _build(self) -> None:
        """Create the wall shapes (on a static body of our own) and a first space."""
        self._verts = np.ascontiguousarray(self.robot.vertices, dtype=np.float64)
        self._segs = np.ascontiguousarray(self.workspace.segments, dtype=np.float64)
        self._walls_body = pymunk.Body(body_type=pymunk.Body.STATIC)
        self._walls = []
        for (px, py), (qx, qy) in self.workspace.segments.tolist():
            seg = pymunk.Segment(self._walls_body, (px, py), (qx, qy), self.radius)
            seg.filter = _WALL_FILTER
            self._walls.append(seg)
        self._body = pymunk.Body(body_type=pymunk.Body.KINEMATIC)
        self.shape = pymunk.Poly(self._body, [tuple(p) for p in self.robot.vertices.tolist()], radius=0.0)
        self.shape.filter = _ROBOT_FILTER
        self.space = pymunk.Space()
        self.space.add(self._walls_body, *self._walls, self._body, self.shape)
        self.set_pose(*self.pose)

    def __getstate__(self) -> dict:
        return {
            "robot": self.robot,
            "workspace": self.workspace,
            "safety_buffer": self.safety_buffer,
            "pose": self.pose,
        }

    def __setstate__(self, state: dict) -> None:
        self.robot, self.workspace = state["robot"], state["workspace"]
        self.safety_buffer, self.pose = state["safety_buffer"], state["pose"]
        self.radius = max(BROAD_PHASE, self.safety_buffer)
        self.l_c = self.robot.characteristic_length
        self._build()

    @property
    def body(self) -> pymunk.Body:
        """The robot's kinematic body, at :attr:`pose`. (A period whose last substeps
        skip the broad phase leaves the body where it was, and this property places it:
        nothing queries the space with the robot's shape before the next near substep,
        which places it too.)"""
        if self._body_behind:
            _place(self.space, self._body, *self.pose)
            self._body_behind = False
        return self._body

    # ------------------------------------------------------------------ queries
    def set_pose(self, x: float, y: float, theta: float) -> None:
        """Place the robot at ``(x, y, theta)`` and reindex its shape."""
        _place(self.space, self._body, x, y, theta)
        self._body_behind = False
        self.pose = (x, y, theta)
        self._near = _overlaps(self.space, self.shape)
        self._far = -1.0  # no budget of far motion carried over (see _run)

    def near(self) -> bool:
        """Whether the robot at its current pose is within :attr:`radius` of a wall."""
        return self._near

    def in_collision(self) -> bool:
        """Whether the robot at its current pose touches or overlaps a wall (exact)."""
        return self._near and self.clearance() == 0.0

    def clearance(self) -> float:
        """Exact distance [unit] from the robot at its current pose to the nearest wall (0
        on contact)."""
        return float(_kernels.clearance_one(self._verts, self._segs, *self.pose))

    def advance(self, v: float, w: float, T: float) -> Step:
        """Move on the exact arc of ``(v, w)`` [unit/s, rad/s] for ``T`` [s] from the
        current pose, stopping at the first contact with a wall (module docstring)."""
        n = n_substeps(abs(v), abs(w), self.l_c, T, self.radius)
        return self._run([(v, w)] * n, T, chained=False)

    def advance_chained(self, controls: list[tuple[float, float]], T: float) -> Step:
        """Like :meth:`advance`, with one ``(v, w)`` per substep (per-substep noise):
        substep ``k`` holds ``controls[k]`` for ``T / len(controls)`` from the previous
        substep's pose. The caller sizes the list with :func:`n_substeps` on the largest
        possible ``|v|`` and ``|w|`` and :attr:`radius`."""
        return self._run(controls, T, chained=True)

    def _run(self, controls: list[tuple[float, float]], T: float, chained: bool) -> Step:
        """The substeps of :meth:`advance` (one arc from the period's start pose, substep
        ``k`` ending at ``k T / n``) or of :meth:`advance_chained` (one arc per substep)."""
        x0, y0, th0 = self.pose
        arc = _kernels.arc_step  # arc_pose without its float() calls (one Python call less)
        body, space, shape = self._body, self.space, self.shape
        verts, segs = self._verts, self._segs
        n = len(controls)
        dt = T / n
        xp, yp, thp, near_p = x0, y0, th0, self._near
        x, y, th = x0, y0, th0
        gap = math.inf
        l_c = self.l_c
        # far: how much farther than the capsule radius the robot may still move; the
        # last period's budget when it covers this period's motion (module docstring)
        far = -1.0
        if not near_p:
            far = self._far
            v, w = controls[0]  # unless chained, every substep's
            speed = max(abs(v) + abs(w) * l_c for v, w in controls) if chained else abs(v) + abs(w) * l_c
            if far <= speed * T:  # the most any body point can move in the period
                far = _kernels.clearance_one(verts, segs, x0, y0, th0) - self.radius - _FAR_MARGIN
            if not chained and far > speed * T:  # every substep is far: only the end pose
                # matters, the loop's last substep (the same call, the same pose)
                x, y, th = arc(x0, y0, th0, v, w, T)
                self.pose = (x, y, th)
                self._far = far - speed * T
                self._body_behind = True
                return Step(x, y, th, False, n, gap)
        for k, (v, w) in enumerate(controls, start=1):
            if chained:
                x, y, th = arc(xp, yp, thp, v, w, dt)
            else:
                x, y, th = arc(x0, y0, th0, v, w, T if k == n else T * k / n)
            far -= (abs(v) + abs(w) * l_c) * dt  # no body point moves faster (module docstring)
            if far > 0.0:  # provably not near: the broad phase would say so
                xp, yp, thp, near_p = x, y, th, False
                continue
            _place(space, body, x, y, th)
            near = _overlaps(space, shape)
            if near:
                gap = min(gap, float(_kernels.clearance_one(verts, segs, x, y, th)))
            if (near or near_p) and _kernels.swept_collides_one(verts, segs, xp, yp, thp, v, w, dt):
                xc, yc, thc = _first_contact(verts, segs, xp, yp, thp, v, w, dt, _CONTACT_BISECTIONS)
                self.set_pose(xc, yc, thc)
                return Step(xc, yc, thc, True, k, 0.0)
            xp, yp, thp, near_p = x, y, th, near
        # far > 0: every substep skipped the broad phase, the body is where it was
        self._body_behind = far > 0.0
        self.pose = (x, y, th)
        self._near = near_p
        self._far = far if far > 0.0 else -1.0
        return Step(x, y, th, False, n, gap)

    def lidar(self, n_rays: int, max_range: float) -> list[float]:
        """Ranges [unit] of ``n_rays`` rays from the axle centre at the current pose, at
        headings ``theta + 2 pi k / n_rays``, to the first wall capsule (so a range is
        about :attr:`radius` shorter than the distance to the wall's centre line), capped
        at ``max_range``. The robot's own shape is excluded."""
        x, y, th = self.pose
        query = self.space.segment_query_first
        out = []
        step = 2.0 * math.pi / n_rays
        for k in range(n_rays):
            a = th + k * step
            hit = query((x, y), (x + max_range * math.cos(a), y + max_range * math.sin(a)), 0.0, _RAY_FILTER)
            out.append(max_range if hit is None else hit.alpha * max_range)
        return out
