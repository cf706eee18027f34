"""CCUF-based motion planner: A* over a configuration lattice whose edges carry their
exact circular control uncertainty (seed chapter 4; docs/planners.md).

**Lattice.** Nodes are cells of configuration space: ``(round(x / cell), round(y / cell),
round(theta / (2 pi / heading_bins)))``. An edge applies one control ``(v, w)`` of the
control set for ``steps_per_edge`` consecutive periods ``T`` (zero-order hold, exact
arcs). The successor's cell is that of the exact end pose; the path keeps the exact
continuous pose (a state lattice with continuous poses, as in hybrid A*): the first pose
to close a cell represents it, so "optimal on the graph" means on the graph this search
builds, and exactly optimal when arcs end on cell centres (as in the tests).

**Edge validity.** Every period of the edge is checked with the exact continuous sweep;
then (lazily, see below) the exact CCU of the edge's wheel speeds is computed from the
start pose of every period; the edge's CCU is their minimum and edges with CCU below
``margin`` are pruned. CCU values in the search use ``u_max = ccu_cap`` and bisection
tolerance ``ccu_tol`` (a lower bound of the exact value: the largest ``u`` found safe);
the returned plan is re-evaluated with the default exact options.

**Cost** of an edge (seconds-like units): ``sum over its periods of T (1 + w_risk /
CCU_k)``, ``CCU_k`` capped at ``ccu_cap``: the time plus a risk term in ``1 / CCU``.
**Heuristic**: ``D(p) / v_max * (1 + w_risk / ccu_cap)`` with ``D`` the point geodesic
distance from the position to the goal disc (:class:`GeodesicDistance`, or straight
line); every period covers at most ``v_max T`` and costs at least ``T (1 + w_risk /
ccu_cap)``, so it is admissible and consistent and A* returns the cheapest path.

**Lazy evaluation** (the CCU costs ~1-4 ms per period): successors enter the queue with
the optimistic cost (``CCU = ccu_cap``); when one reaches the top its exact CCU is
computed (cached per pose and control, all periods of the edge in one batched call) and
it is re-queued with its true cost. Optimistic costs never exceed true ones, so the
result is the same as eager A*.

**Bottleneck mode** maximizes the minimum CCU of the path: a widest-path search on the
same lattice ordered by the bottleneck rounded down to ``bottleneck_quantum`` (ties by
``f``), then the cost-mode search with ``margin`` raised to that bottleneck (falls back to
the widest path itself if that refinement does not finish).

**Budgets.** ``time_budget`` [s] and ``max_expansions`` bound the search; when either is
spent or the queue empties the planner returns a :class:`Plan` with ``success=False`` and
the reason. The returned path is verified with the exact continuous sweep.
"""

from __future__ import annotations

import heapq
import math
import time
from dataclasses import dataclass, field, replace
from typing import Any, Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray

from cuf_gym.geometry import Robot, Workspace, integrate_arc, swept_collides, vw_to_wheels, wrap
from cuf_gym.lcu import LCUField, exact_ccu

from .heuristic import GeodesicDistance
from .plan import Plan, certify, check_pose, failed_plan, within_goal

__all__ = ["CCUFParams", "CCUFPlanner", "ControlSet"]


@dataclass(frozen=True)
class ControlSet:
    """Discrete controls ``(v, w)`` [unit/s, rad/s] of the lattice's edges."""

    controls: tuple[tuple[float, float], ...]

    def __post_init__(self) -> None:
        pairs = tuple((float(v), float(w)) for v, w in self.controls)
        if not pairs or not all(math.isfinite(v) and math.isfinite(w) for v, w in pairs):
            raise ValueError("a control set needs at least one finite (v, w) pair")
        if any(v == 0 and w == 0 for v, w in pairs):
            raise ValueError("the control (0, 0) makes no progress")
        object.__setattr__(self, "controls", pairs)

    @classmethod
    def grid(cls, v: ArrayLike, w: ArrayLike) -> ControlSet:
        """All pairs of the speeds ``v`` and turn rates ``w``."""
        return cls(tuple((float(a), float(b)) for a in np.ravel(v) for b in np.ravel(w)))

    @classmethod
    def coarse(cls) -> ControlSet:
        """Coarse set (the seed's Fig. 4.7 analogue): ``v in {0.5, 1}``, ``w in {-0.2, 0, 0.2}`` (6)."""
        return cls.grid([0.5, 1.0], [-0.2, 0.0, 0.2])

    @classmethod
    def fine(cls) -> ControlSet:
        """Finer set (Fig. 4.8 analogue): ``v in {0.5, 0.75, 1}``, ``w in {-0.2, ..., 0.2}`` step 0.1 (15)."""
        return cls.grid([0.5, 0.75, 1.0], [-0.2, -0.1, 0.0, 0.1, 0.2])

    @classmethod
    def seed(cls, search: int = 1) -> ControlSet:
        """The seed's control sets of its two CCUF searches (chapter 4, Figs. 4.7-4.8):
        ``v in {0.4, 0.6}`` [unit/s] with ``w in {-0.2, 0, 0.2}`` [rad/s] for the first
        search (6 controls, preset ``"seed"``) and ``w in {-0.2, -0.1, ..., 0.2}`` for the
        second (10 controls, preset ``"seed_fine"``).

        What the seed fixes: the minimum speed, 0.4 unit/s ("as long as the optimal linear
        velocity is at the minimum value (0.4 unit/second)", the read-off of Figs. 4.5-4.6);
        that the second set differs by "more choices in angular velocities for a given
        linear velocity"; and Fig. 4.8's axes, which put every speed at or below 0.6 and
        every turn rate at or above -0.2 (first search) and -0.1 (second). The mean speeds
        of the plans, 0.55 and 0.45 unit/s, are results, not members of the sets. A guess:
        the top speed 0.6 (Fig. 4.8's axis limit), the two speeds only, and the turn-rate
        steps 0.2 and 0.1; the text that defined the sets is not among our sources.
        With the default lattice (cell 1.5 unit, 4 periods of 0.5 s per edge) an edge at
        0.4 unit/s covers 0.8 unit and can end in its own cell: use longer edges
        (``benchmarks/paper/readoff.py`` takes 8 periods) or a smaller cell."""
        if search not in (1, 2):
            raise ValueError(f"the seed ran two CCUF searches (1 or 2), got {search!r}")
        w = [-0.2, 0.0, 0.2] if search == 1 else [-0.2, -0.1, 0.0, 0.1, 0.2]
        return cls.grid([0.4, 0.6], w)

    @classmethod
    def preset(cls, name: str) -> ControlSet:
        """A named set: ``"coarse"``, ``"fine"`` (the project's) or ``"seed"``,
        ``"seed_fine"`` (the seed's first and second search, :meth:`seed`)."""
        presets = {
            "coarse": cls.coarse,
            "fine": cls.fine,
            "seed": lambda: cls.seed(1),
            "seed_fine": lambda: cls.seed(2),
        }
        if name not in presets:
            raise ValueError(f"unknown control set {name!r}; presets: {sorted(presets)}")
        return presets[name]()

    def array(self) -> NDArray[np.float64]:
        return np.array(self.controls, dtype=np.float64).reshape(-1, 2)


@dataclass(frozen=True)
class CCUFParams:
    """Parameters of :class:`CCUFPlanner` (defaults: the passage90 benchmark settings).

    :param controls: the control set or a preset name (``"coarse"``, ``"fine"``, ``"seed"``,
        ``"seed_fine"``; :meth:`ControlSet.preset`).
    :param T: control period [s].
    :param steps_per_edge: periods per lattice edge (one control held throughout).
    :param cell: position cell of the lattice [unit].
    :param heading_bins: heading cells per turn (32: ``pi / 16``).
    :param w_risk: weight of the risk term (dimensionless; 0 = shortest time).
    :param margin: required CCU of every period (edges below are pruned).
    :param ccu_cap: ``u_max`` of the CCU in the search; above it the risk term is flat.
    :param ccu_tol: bisection tolerance of the CCU in the search.
    :param goal_distance: goal tolerance on position [unit].
    :param goal_heading: goal tolerance on heading [rad].
    :param mode: ``"cost"`` (time + risk) or ``"bottleneck"`` (max-min CCU).
    :param bottleneck_quantum: resolution of the bottleneck in bottleneck mode.
    :param time_budget: search time limit [s].
    :param max_expansions: search expansion limit.
    :param heuristic: ``"geodesic"`` (point visibility graph) or ``"euclidean"``.
    :param parallel: spread the CCU batches over all cores.
    :param reverse: ``True``: add the backward twin ``(-v, w)`` of every forward control
        of the set (the lattice's nodes then also hold the direction of their last edge);
        ``False``: forward motion only; ``"auto"`` (default): search forward, and when the
        forward lattice reachable from the start is exhausted without reaching the goal
        (a dead end, a start facing a wall), search again with reverse edges
        (``stats["reverse_fallback"]`` holds the forward search's reason).
    :param switch_cost: cost [s] of every change between forward and backward motion.
    """

    controls: ControlSet | str = "coarse"
    T: float = 0.5
    steps_per_edge: int = 4
    cell: float = 1.5
    heading_bins: int = 32
    w_risk: float = 1.0
    margin: float = 0.2
    ccu_cap: float = 2.0
    ccu_tol: float = 0.05
    goal_distance: float = 2.0
    goal_heading: float = math.pi / 8
    mode: Literal["cost", "bottleneck"] = "cost"
    bottleneck_quantum: float = 0.05
    time_budget: float = 10.0
    max_expansions: int = 200_000
    heuristic: Literal["geodesic", "euclidean"] = "geodesic"
    parallel: bool = False
    reverse: bool | Literal["auto"] = "auto"
    switch_cost: float = 2.0

    def __post_init__(self) -> None:
        if isinstance(self.controls, str):
            object.__setattr__(self, "controls", ControlSet.preset(self.controls))
        for name in (
            "T",
            "cell",
            "ccu_cap",
            "ccu_tol",
            "goal_distance",
            "goal_heading",
            "bottleneck_quantum",
            "time_budget",
        ):
            if not (math.isfinite(getattr(self, name)) and getattr(self, name) > 0):
                raise ValueError(f"{name} must be positive, got {getattr(self, name)}")
        if self.steps_per_edge < 1 or self.heading_bins < 1 or self.max_expansions < 1:
            raise ValueError("steps_per_edge, heading_bins and max_expansions must be >= 1")
        if not (math.isfinite(self.switch_cost) and self.switch_cost >= 0):
            raise ValueError(f"switch_cost must be >= 0, got {self.switch_cost}")
        if self.w_risk < 0 or not 0 <= self.margin <= self.ccu_cap:
            raise ValueError(f"need w_risk >= 0 and 0 <= margin <= ccu_cap, got {self.w_risk}, {self.margin}")
        if self.reverse not in (True, False, "auto"):
            raise ValueError(f"reverse must be True, False or 'auto', got {self.reverse!r}")
        if self.mode not in ("cost", "bottleneck"):
            raise ValueError(f"mode must be 'cost' or 'bottleneck', got {self.mode!r}")
        if self.heuristic not in ("geodesic", "euclidean"):
            raise ValueError(f"heuristic must be 'geodesic' or 'euclidean', got {self.heuristic!r}")


@dataclass
class _Node:
    pose: NDArray[np.float64]
    parent: int
    control: int
    g: float
    bottleneck: float


@dataclass
class _Search:
    """State of one search (kept apart from the planner so that caches survive)."""

    deadline: float
    stats: dict[str, Any] = field(default_factory=dict)


class CCUFPlanner:
    """A* on the CCU lattice (chapter 4). See the module docstring for the design.

    :param robot: the robot (velocity limits bound the control set's use only through
        the heuristic's ``v_max``).
    :param workspace: the segments.
    :param params: :class:`CCUFParams`; keyword arguments override its fields.
    :param field: estimated field (``V = 1``, period ``T``) to report the plan's
        estimated LCU; built from the templates on first use unless ``estimate_lcu=False``
        (useful for robots without shipped templates).

    >>> from cuf_gym import scenarios
    >>> sc = scenarios.load("passage90")
    >>> planner = CCUFPlanner(sc.robot, sc.workspace, time_budget=0.05)
    >>> planner.plan(sc.start, sc.goal).success  # far too small a budget
    False
    """

    name = "CCUF"

    def __init__(
        self,
        robot: Robot,
        workspace: Workspace,
        params: CCUFParams | None = None,
        *,
        field: LCUField | None = None,
        estimate_lcu: bool = True,
        **overrides,
    ) -> None:
        self.robot = robot
        self.workspace = workspace
        self.params = replace(params or CCUFParams(), **overrides)
        self._u = self.params.controls.array()  # type: ignore[union-attr]
        if self.params.reverse is True:
            twins = self._u[self._u[:, 0] > 0] * [-1.0, 1.0]
            self._u = np.unique(np.vstack([self._u, twins]), axis=0)
        self._dir = np.where(self._u[:, 0] < 0, -1, 1)
        if np.any(np.abs(self._u[:, 0]) > robot.v_max + 1e-12) or np.any(
            np.abs(self._u[:, 1]) > robot.w_max + 1e-12
        ):
            raise ValueError(
                "the control set exceeds the robot's v_max or w_max (the heuristic assumes it does not)"
            )
        v_r, v_l = vw_to_wheels(self._u[:, 0], self._u[:, 1], robot.wheelbase)
        self._wheels = np.stack([v_r, v_l], 1)
        self._ccu_cache: dict[tuple, NDArray[np.float64]] = {}
        self._field = field
        self._estimate_lcu = bool(estimate_lcu)
        contains_origin = bool(np.all(_edge_cross(robot.vertices) >= 0))
        self._geodesic_ok = contains_origin

    # ------------------------------------------------------------------ public
    def plan(self, start: ArrayLike, goal: ArrayLike) -> Plan:
        """Plan from ``start`` to ``goal`` (poses ``(x, y, theta)`` [unit, unit, rad], world
        frame).

        Never raises for an unreachable goal: the plan's ``success`` and ``reason`` say what
        happened. Bad input raises at once (:func:`~agents.planning.plan.check_pose`): a
        start or goal that is not a finite pose of shape ``(3,)``, lies outside the map
        or puts the robot on a wall. A start already within the goal tolerance (e.g.
        ``start == goal``) gives a successful plan of zero steps."""
        t0 = time.perf_counter()
        p = self.params
        start = check_pose(self.robot, self.workspace, start, "start")
        goal = check_pose(self.robot, self.workspace, goal, "goal")
        search = _Search(deadline=t0 + p.time_budget)
        search.stats = {
            "expansions": 0,
            "generated": 0,
            "edges_evaluated": 0,
            "ccu_queries": 0,
            "ccu_cache_hits": 0,
            "pruned_collision": 0,
            "pruned_margin": 0,
        }
        if within_goal(start, goal, p):
            plan = certify(self, start, goal, np.zeros((0, 2)), search.stats)
            plan.wall_time = time.perf_counter() - t0
            return plan
        found, why = self._run(start, goal, self._distance_fn(goal), search)
        if found is None and p.reverse == "auto" and why.startswith("no path: the lattice"):
            search.stats["reverse_fallback"] = why  # the forward search's reason
            backward = CCUFPlanner(
                self.robot, self.workspace, replace(p, reverse=True), field=self._field,
                estimate_lcu=self._estimate_lcu,
            )  # fmt: skip
            found, why = backward._run(start, goal, self._distance_fn(goal), search)
        t1 = time.perf_counter()
        search.stats["search_time_s"] = t1 - t0
        if found is None:
            return failed_plan(self.name, start, goal, p.T, why, time.perf_counter() - t0, search.stats)
        controls = found[0]
        plan = certify(self, start, goal, controls, search.stats)
        if plan.success and plan.min_ccu < p.margin - 2e-3:
            plan.success = False
            plan.reason = f"exact CCU {plan.min_ccu:.4f} below the margin {p.margin}"
        plan.stats["evaluation_time_s"] = time.perf_counter() - t1
        plan.wall_time = time.perf_counter() - t0
        return plan

    def _run(self, start, goal, dist, search: _Search):
        p = self.params
        if p.mode == "bottleneck":
            found, why = _AStar(self, goal, dist, search, p.margin, bottleneck=True).run(start)
            if found is not None:
                best = found[1]
                search.stats["bottleneck_search"] = best
                margin = max(p.margin, best)
                refined, _ = _AStar(self, goal, dist, search, margin, bottleneck=False).run(start)
                search.stats["bottleneck_refined"] = refined is not None
                found = refined if refined is not None else found
        else:
            found, why = _AStar(self, goal, dist, search, p.margin, bottleneck=False).run(start)
        return found, why

    @property
    def field(self) -> LCUField | None:
        """The estimated field used to report ``lcu_estimated`` (built on first use; None
        with ``estimate_lcu=False``, then the plan's estimates are NaN)."""
        if self._field is None and self._estimate_lcu:
            self._field = LCUField(self.robot, self.workspace, 1.0, self.params.T)
        return self._field

    def cell_of(self, q: ArrayLike) -> tuple[int, int, int]:
        """Lattice cell of pose ``q``."""
        p = self.params
        x, y, th = (float(a) for a in np.asarray(q, dtype=np.float64).reshape(3))
        b = round(wrap(th) / (2 * math.pi / p.heading_bins)) % p.heading_bins
        return round(x / p.cell), round(y / p.cell), int(b)

    def key_of(self, q: ArrayLike, control: int) -> tuple[int, ...]:
        """The lattice node of pose ``q`` reached by control ``control`` (-1: the start):
        its cell, and with ``reverse`` the direction of that control (0 at the start)."""
        cell = self.cell_of(q)
        if self.params.reverse is not True:
            return cell
        return (*cell, 0 if control < 0 else int(self._dir[control]))

    def switches(self, parent_control: int, control: int) -> int:
        """1 when ``control`` reverses the direction of ``parent_control`` (-1: the start)."""
        return int(parent_control >= 0 and self._dir[parent_control] != self._dir[control])

    def edge_cost(self, ccus: ArrayLike) -> float:
        """Cost of an edge whose periods have CCU ``ccus`` (inf if one is not positive)."""
        p = self.params
        c = np.minimum(np.asarray(ccus, dtype=np.float64), p.ccu_cap)
        if p.w_risk == 0:
            return p.T * len(c)
        if np.any(c <= 0):
            return math.inf
        return float(np.sum(p.T * (1.0 + p.w_risk / c)))

    def edge(self, q: ArrayLike, index: int) -> tuple[NDArray[np.float64], bool]:
        """Start poses of the periods of edge ``index`` from ``q`` ``(m + 1, 3)`` (the last
        is the end pose) and whether any period collides under the exact sweep."""
        poses, hit = self._successors(np.asarray(q, dtype=np.float64).reshape(3), np.array([index]))
        return poses[0], bool(hit[0])

    def edge_ccu(self, q: ArrayLike, index: int, stats: dict[str, Any] | None = None) -> NDArray[np.float64]:
        """Search CCU of every period of edge ``index`` from pose ``q`` (cached)."""
        q = np.asarray(q, dtype=np.float64).reshape(3)
        key = (round(q[0], 9), round(q[1], 9), round(q[2], 9), int(index))
        hit = self._ccu_cache.get(key)
        if hit is not None:
            if stats is not None:
                stats["ccu_cache_hits"] += 1
            return hit
        poses, _ = self.edge(q, index)
        m = len(poses) - 1
        p = self.params
        vr, vl = self._wheels[index]
        out = np.asarray(
            exact_ccu(
                self.robot,
                self.workspace,
                poses[:-1],
                np.full(m, vr),
                np.full(m, vl),
                p.T,
                u_max=p.ccu_cap,
                tol=p.ccu_tol,
                parallel=p.parallel,
            )
        )
        self._ccu_cache[key] = out
        if stats is not None:
            stats["edges_evaluated"] += 1
            stats["ccu_queries"] += m
        return out

    # ------------------------------------------------------------------ internals
    def _distance_fn(self, goal: NDArray[np.float64]):
        p = self.params
        r = p.goal_distance
        euclid = self.params.heuristic == "euclidean" or not self._geodesic_ok
        if not euclid:
            segs = self.workspace.segments
            # the goal disc must be wall-free for "geodesic - r" to be a lower bound
            euclid = len(segs) > 0 and _point_segment_distance(goal[:2], segs) < r
        if euclid or len(self.workspace) == 0:
            return lambda xy: np.maximum(0.0, np.hypot(xy[:, 0] - goal[0], xy[:, 1] - goal[1]) - r)
        geo = GeodesicDistance(self.workspace.segments, goal[:2])
        return lambda xy: np.maximum(0.0, geo(xy) - r)

    def _successors(self, q: NDArray[np.float64], idx: NDArray[np.int64]):
        """Period start poses ``(C, m + 1, 3)`` of the controls ``idx`` from ``q`` and their
        collision flags ``(C,)`` (exact sweep of every period)."""
        p = self.params
        m = p.steps_per_edge
        u = self._u[idx]
        poses = np.empty((len(idx), m + 1, 3))
        poses[:, 0] = q
        for k in range(m):
            poses[:, k + 1] = integrate_arc(poses[:, k], u[:, 0], u[:, 1], p.T)
        starts = poses[:, :-1].reshape(-1, 3)
        hits = swept_collides(
            self.robot,
            self.workspace,
            starts,
            np.repeat(u[:, 0], m),
            np.repeat(u[:, 1], m),
            p.T,
            parallel=p.parallel,
        )
        return poses, np.asarray(hits).reshape(len(idx), m).any(axis=1)


_Entry = tuple  # (key1, f, tie, g, bottleneck, evaluated, cell, pose, parent, control)


class _AStar:
    """One A* (or widest-path) search on the planner's lattice: the open queue, the closed
    cells and the lazy evaluation of edges (see the module docstring).

    Queue entries are ``(key1, f, tie, g, bottleneck, evaluated, cell, pose, parent,
    control)``: ``key1`` is ``f`` (cost mode) or ``-bottleneck`` (widest path), ``tie`` the
    insertion count; an entry with ``evaluated=False`` carries the optimistic cost of its
    edge until it reaches the top."""

    def __init__(
        self, planner: CCUFPlanner, goal: NDArray[np.float64], dist, search: _Search, margin: float,
        bottleneck: bool,
    ) -> None:  # fmt: skip
        p = planner.params
        self.planner, self.goal, self.dist, self.search = planner, goal, dist, search
        self.margin, self.bottleneck = margin, bottleneck
        self.m = p.steps_per_edge
        self.scale = (1.0 + p.w_risk / p.ccu_cap) / planner.robot.v_max  # h per unit of distance
        self.optimistic = self.m * p.T * (1.0 + p.w_risk / p.ccu_cap)  # cheapest edge cost
        self.needs_ccu = bottleneck or p.w_risk > 0 or margin > 0
        self.nodes: list[_Node] = []
        self.closed: dict[tuple[int, ...], int] = {}
        self.best_g: dict[tuple[int, ...], float] = {}
        self.heap: list[_Entry] = []
        self.ties = 0

    def push(
        self, f: float, g: float, bneck: float, evaluated: bool, cell, pose, parent: int, ci: int
    ) -> None:
        key1 = -bneck if self.bottleneck else f
        heapq.heappush(self.heap, (key1, f, self.ties, g, bneck, evaluated, cell, pose, parent, ci))
        self.ties += 1

    def run(self, start: NDArray[np.float64]):
        """Returns ``((controls (K, 2), bottleneck), "")`` or ``(None, reason)``."""
        p, stats = self.planner.params, self.search.stats
        h0 = float(self.dist(start[None, :2])[0] * self.scale)
        if not math.isfinite(h0):
            return (
                None,
                "no path: the goal is walled off from the start (point geodesic distance is infinite)",
            )
        self.push(h0, 0.0, p.ccu_cap, True, self.planner.key_of(start, -1), start, -1, -1)
        while self.heap:
            if time.perf_counter() > self.search.deadline:
                return (
                    None,
                    f"time budget of {p.time_budget} s exhausted after {stats['expansions']} expansions",
                )
            if stats["expansions"] >= p.max_expansions:
                return None, f"expansion budget of {p.max_expansions} exhausted"
            entry = heapq.heappop(self.heap)
            if entry[6] in self.closed:
                continue
            if not entry[5]:
                self.evaluate(entry)
                continue
            node_id = self.close(entry)
            if within_goal(entry[7], self.goal, p):
                stats["nodes_closed"] = len(self.closed)
                stats["cost"] = entry[3]
                return (self.controls(node_id), entry[4]), ""
            self.expand(node_id)
        stats["nodes_closed"] = len(self.closed)
        return None, (
            f"no path: the lattice reachable from the start with CCU >= {self.margin:g} is exhausted "
            f"({len(self.closed)} cells closed)"
        )

    def evaluate(self, entry: _Entry) -> None:
        """Compute the exact CCU of an entry's edge and queue it again with its true cost
        (or prune it below the margin)."""
        p, stats = self.planner.params, self.search.stats
        _, f, _, g_opt, _, _, cell, pose, parent, ci = entry
        up = self.nodes[parent]
        ccus = self.planner.edge_ccu(up.pose, ci, stats)
        low = float(ccus.min())
        if low < self.margin or (p.w_risk > 0 and low <= 0):
            stats["pruned_margin"] += 1
            return
        g = up.g + self.planner.edge_cost(ccus) + p.switch_cost * self.planner.switches(up.control, ci)
        q = p.bottleneck_quantum
        bneck = min(up.bottleneck, math.floor(min(low, p.ccu_cap) / q + 1e-9) * q)
        if not self.bottleneck and g >= self.best_g.get(cell, math.inf):
            return
        self.best_g[cell] = min(g, self.best_g.get(cell, math.inf))
        f = g + (f - g_opt)  # h is unchanged
        self.push(f, g, bneck, True, cell, pose, parent, ci)

    def close(self, entry: _Entry) -> int:
        """Close the entry's cell with a new node; returns its id."""
        _, _, _, g, bneck, _, cell, pose, parent, ci = entry
        node_id = len(self.nodes)
        self.nodes.append(_Node(pose, parent, ci, g, bneck))
        self.closed[cell] = node_id
        return node_id

    def expand(self, node_id: int) -> None:
        """Queue the collision-free successors of a node in cells not yet closed."""
        p, stats, node = self.planner.params, self.search.stats, self.nodes[node_id]
        cell = self.planner.key_of(node.pose, node.control)
        all_idx = np.arange(len(self.planner._u))
        stats["expansions"] += 1
        poses, hits = self.planner._successors(node.pose, all_idx)
        stats["generated"] += len(all_idx)
        stats["pruned_collision"] += int(hits.sum())
        ok = np.flatnonzero(~hits)
        if not len(ok):
            return
        ends = poses[ok, -1]
        hs = self.dist(ends[:, :2]) * self.scale
        for j, e, h in zip(ok, ends, hs, strict=True):
            c = self.planner.key_of(e, int(j))
            if c == cell or c in self.closed or not math.isfinite(h):
                continue
            switch = p.switch_cost * self.planner.switches(node.control, int(j))
            if self.needs_ccu:  # lazy: the optimistic cost until the entry reaches the top
                g_opt = node.g + self.optimistic + switch
                if not self.bottleneck and g_opt >= self.best_g.get(c, math.inf):
                    continue
                self.push(g_opt + h, g_opt, node.bottleneck, False, c, e, node_id, int(j))
            else:
                g_new = node.g + self.m * p.T + switch
                if g_new >= self.best_g.get(c, math.inf):
                    continue
                self.best_g[c] = g_new
                self.push(g_new + h, g_new, p.ccu_cap, True, c, e, node_id, int(j))

    def controls(self, node_id: int) -> NDArray[np.float64]:
        """Controls ``(K, 2)`` from the start to a node, each edge's control ``m`` times."""
        controls = []
        k = node_id
        while self.nodes[k].parent >= 0:
            controls.extend([self.planner._u[self.nodes[k].control]] * self.m)
            k = self.nodes[k].parent
        return np.array(controls[::-1]).reshape(-1, 2)


def _edge_cross(vertices: NDArray[np.float64]) -> NDArray[np.float64]:
    """Cross products ``e_i x (0 - v_i)``: all >= 0 iff the CCW polygon contains the origin."""
    v = np.asarray(vertices)
    e = np.roll(v, -1, axis=0) - v
    return e[:, 0] * (-v[:, 1]) - e[:, 1] * (-v[:, 0])


def _point_segment_distance(p: NDArray[np.float64], segs: NDArray[np.float64]) -> float:
    a, b = segs[:, 0], segs[:, 1]
    d = b - a
    t = np.clip(np.einsum("ij,ij->i", p - a, d) / np.einsum("ij,ij->i", d, d), 0.0, 1.0)
    c = a + t[:, None] * d
    return float(np.min(np.hypot(c[:, 0] - p[0], c[:, 1] - p[1])))
