"""A clearance-aware geodesic: the global initial guess of :class:`LCUFPlanner`
(docs/planners.md).

A shortest path on a grid of positions times 16 headings (the directions of the moves
``(1, 0), (2, 1), (1, 1), (1, 2), ...`` scaled by the cell), for the whole robot, not a
point:

* a **state** ``(cell, heading)`` is usable where the robot at that pose touches no wall
  (:func:`~cuf_gym.geometry.collides`);
* a **move** goes one step along the state's own heading to the next usable state (the
  axle centre's segment may cross no wall) and costs ``length * (1 + w_risk / LCU)``
  with ``LCU`` the estimated field (forward, ``V = 1``) at both ends, taken at the lower,
  clipped to ``[lcu_floor, lcu_cap]``: the time plus a risk term in ``1 / LCU`` as the
  CCUF planner's cost, so the path keeps clear of the walls where it can;
* a **turn** changes the heading by one direction in place, where the intermediate
  heading is usable too, for ``turn_cost`` [unit/rad] per radian.

Dijkstra (``scipy.sparse.csgraph``) from the state nearest the start pose to the usable
states within ``goal_radius`` of the goal position whose heading is within
``goal_heading`` of the goal's (the nearest heading if none is). Deterministic: the same
input gives the same path.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.sparse import csr_matrix
from scipy.sparse.csgraph import dijkstra

from cuf_gym.geometry import Robot, Workspace, collides, wrap_angle
from cuf_gym.lcu import LCUField

__all__ = ["GeodesicGuess", "clearance_geodesic"]

#: the 16 moves (dx, dy) in cells, counter-clockwise from +x
MOVES = np.array(
    [
        [1, 0], [2, 1], [1, 1], [1, 2], [0, 1], [-1, 2], [-1, 1], [-2, 1],
        [-1, 0], [-2, -1], [-1, -1], [-1, -2], [0, -1], [1, -2], [1, -1], [2, -1],
    ]
)  # fmt: skip
ANGLES = np.arctan2(MOVES[:, 1], MOVES[:, 0])


@dataclass(frozen=True)
class GeodesicGuess:
    """Parameters of :func:`clearance_geodesic`.

    :param cell: grid spacing [unit] (raised so that the grid has at most ``max_cells``).
    :param max_cells: largest number of positions of the grid.
    :param w_risk: weight of the risk term ``1 / LCU`` (0: the shortest path for the robot).
    :param lcu_floor: lower clip of the LCU in the cost.
    :param lcu_cap: upper clip of the LCU in the cost (above it the risk term is flat).
    :param turn_cost: cost of turning in place [unit/rad].
    """

    cell: float = 1.0
    max_cells: int = 12_000
    w_risk: float = 1.0
    lcu_floor: float = 0.05
    lcu_cap: float = 2.0
    turn_cost: float = 2.0

    def __post_init__(self) -> None:
        for name in ("cell", "lcu_floor", "lcu_cap"):
            if not (math.isfinite(getattr(self, name)) and getattr(self, name) > 0):
                raise ValueError(f"{name} must be positive, got {getattr(self, name)}")
        if self.max_cells < 4 or self.w_risk < 0 or self.turn_cost < 0 or self.lcu_floor > self.lcu_cap:
            raise ValueError("need max_cells >= 4, w_risk >= 0, turn_cost >= 0, lcu_floor <= lcu_cap")


def clearance_geodesic(
    robot: Robot,
    workspace: Workspace,
    field: LCUField | None,
    start: ArrayLike,
    goal: ArrayLike,
    *,
    params: GeodesicGuess | None = None,
) -> tuple[NDArray[np.float64] | None, dict]:
    """Positions ``(P, 2)`` [unit] of the axle centre from ``start`` to ``goal`` (poses
    ``(x, y, theta)``; the first row is the start's position, the last the goal's), or
    None when no usable state near the goal is reachable; and statistics (grid size,
    cost, the reason when None). ``field`` None: no risk term (the shortest path)."""
    p = params or GeodesicGuess()
    q0 = np.asarray(start, dtype=np.float64).reshape(3)
    qg = np.asarray(goal, dtype=np.float64).reshape(3)
    if len(workspace):
        x0, y0, x1, y1 = workspace.bounds
    else:
        x0, x1 = sorted((q0[0], qg[0]))
        y0, y1 = sorted((q0[1], qg[1]))
        pad = robot.characteristic_length
        x0, y0, x1, y1 = x0 - pad, y0 - pad, x1 + pad, y1 + pad
    h = max(p.cell, math.sqrt((x1 - x0) * (y1 - y0) / p.max_cells))
    nx, ny = int(math.floor((x1 - x0) / h)) + 1, int(math.floor((y1 - y0) / h)) + 1
    nd = len(MOVES)
    xs, ys = x0 + h * np.arange(nx), y0 + h * np.arange(ny)
    gx, gy = np.meshgrid(xs, ys)  # (ny, nx)
    # states (iy, ix, d) flattened as (iy * nx + ix) * nd + d
    pos = np.column_stack([gx.ravel(), gy.ravel()])
    n = nx * ny
    poses = np.column_stack([np.repeat(pos, nd, axis=0), np.tile(ANGLES, n)])
    free = ~np.asarray(collides(robot, workspace, poses), dtype=bool)
    stats: dict = {"cell": h, "grid": [nx, ny], "states_free": int(free.sum())}
    lcu = np.zeros(len(poses))
    if field is not None and p.w_risk > 0 and free.any():
        lcu[free] = np.asarray(field(poses[free]))
    risk = p.w_risk / np.clip(lcu, p.lcu_floor, p.lcu_cap) if field is not None else np.zeros(len(poses))
    ix = np.tile(np.arange(nx), ny)
    iy = np.repeat(np.arange(ny), nx)
    rows, cols, costs = [], [], []
    segs = workspace.segments if len(workspace) else np.zeros((0, 2, 2))
    if _min_width(robot.vertices) > math.sqrt(5.0) * h:
        segs = np.zeros((0, 2, 2))  # a robot this wide cannot jump a wall in one move
    for d, (mx, my) in enumerate(MOVES):
        jx, jy = ix + mx, iy + my
        inside = (jx >= 0) & (jx < nx) & (jy >= 0) & (jy < ny)
        src = (iy * nx + ix)[inside] * nd + d
        dst = (jy * nx + jx)[inside] * nd + d
        ok = free[src] & free[dst]
        src, dst = src[ok], dst[ok]
        ok = ~_crosses(poses[src, :2], poses[dst, :2], segs)
        src, dst = src[ok], dst[ok]
        length = h * math.hypot(mx, my)
        rows.append(src)
        cols.append(dst)
        costs.append(length * (1.0 + np.maximum(risk[src], risk[dst])))
    # turns: d -> d +- 1 where the heading halfway is free too
    mid_angles = ANGLES + 0.5 * wrap_angle(np.roll(ANGLES, -1) - ANGLES)
    dturn = np.abs(wrap_angle(np.roll(ANGLES, -1) - ANGLES))
    dd = np.tile(np.arange(nd), n)
    nxt = np.repeat(np.arange(n) * nd, nd) + (dd + 1) % nd
    ok = free & free[nxt]
    both = np.flatnonzero(ok)
    mid = np.column_stack([poses[both, :2], mid_angles[dd[both]]])
    ok[both] = ~np.asarray(collides(robot, workspace, mid), dtype=bool)
    tc = p.turn_cost * np.tile(dturn, n)
    for a, b in ((np.flatnonzero(ok), nxt[ok]), (nxt[ok], np.flatnonzero(ok))):
        rows.append(a)
        cols.append(b)
        costs.append(tc[ok] + 1e-9)
    lever = 0.5 * robot.characteristic_length
    sources, entry, at_in = _ray_states(robot, workspace, q0, +1, xs, ys, h, free, nx, nd, lever)
    if not len(sources):
        stats["reason"] = "no collision-free grid state next to the start"
        return None, stats
    sinks, exit_cost, at_out = _ray_states(robot, workspace, qg, -1, xs, ys, h, free, nx, nd, lever)
    if not len(sinks):
        stats["reason"] = "no collision-free grid state near the goal"
        return None, stats
    s0, s1 = n * nd, n * nd + 1  # virtual source and sink
    rows += [np.full(len(sources), s0), sinks]
    cols += [sources, np.full(len(sinks), s1)]
    costs += [entry + 1e-9, exit_cost + 1e-9]
    r, c, w = np.concatenate(rows), np.concatenate(cols), np.concatenate(costs)
    graph = csr_matrix((w, (r, c)), shape=(n * nd + 2, n * nd + 2))
    dist, pred = dijkstra(graph, indices=s0, return_predecessors=True)
    if not math.isfinite(dist[s1]):
        stats["reason"] = "the goal is not reachable on the grid"
        return None, stats
    chain = [int(pred[s1])]
    while chain[-1] != s0:
        chain.append(int(pred[chain[-1]]))
    states = np.array(chain[-2::-1])
    cells = states // nd
    keep = np.concatenate([[True], np.diff(cells) != 0])
    xy = pos[cells[keep]]
    first = at_in[np.flatnonzero(sources == states[0])[0]]
    last = at_out[np.flatnonzero(sinks == states[-1])[0]]
    stats["cost"] = float(dist[s1])
    pts = [q0[:2], first[None], xy, last[None], qg[:2]]
    return np.vstack(pts), stats


def _ray_states(
    robot, workspace, q, sign: int, xs, ys, h, free, nx, nd, lever: float, reach: int = 6
) -> tuple[NDArray[np.int64], NDArray[np.float64], NDArray[np.float64]]:
    """The usable states the robot can join from pose ``q`` by driving straight along its
    heading (``sign = +1``; ``-1``: the states from which it reaches ``q`` so), at most
    ``reach`` cells, then moving to a cell within one cell and a heading within two
    directions: the states ``(S,)``, their costs (straight distance, distance to the cell
    and ``lever * |heading difference|`` [unit]) and the points ``(S, 2)`` where they leave
    the straight line. The straight line ends at its first pose that collides."""
    u = np.array([math.cos(q[2]), math.sin(q[2])])
    t = h * np.arange(reach + 1)
    ray = q[:2] + sign * t[:, None] * u
    hit = np.asarray(collides(robot, workspace, np.column_stack([ray, np.full(len(t), q[2])])), dtype=bool)
    hit[0] = False  # the start and goal poses are collision-free (checked by the planner)
    stop = int(np.argmax(hit)) if hit.any() else len(t)
    ray, t = ray[:stop], t[:stop]
    dh = np.abs(wrap_angle(ANGLES - q[2]))
    dirs = np.argsort(dh, kind="stable")[:5]
    best: dict[int, tuple[float, int]] = {}
    for i, (px, py) in enumerate(ray):
        jx = np.flatnonzero(np.abs(xs - px) <= h)
        jy = np.flatnonzero(np.abs(ys - py) <= h)
        gy, gx, gd = (a.ravel() for a in np.meshgrid(jy, jx, dirs, indexing="ij"))
        states = (gy * nx + gx) * nd + gd
        cost = t[i] + np.hypot(xs[gx] - px, ys[gy] - py) + lever * dh[gd]
        for st, co in zip(states[free[states]].tolist(), cost[free[states]].tolist(), strict=True):
            if co < best.get(st, (math.inf, 0))[0]:
                best[st] = (co, i)
    keys = sorted(best)
    states = np.array(keys, dtype=np.int64)
    costs = np.array([best[k][0] for k in keys])
    points = ray[[best[k][1] for k in keys]] if keys else np.zeros((0, 2))
    return states, costs, points


def _min_width(vertices: NDArray[np.float64]) -> float:
    """Smallest width [unit] of a convex polygon (over its edge directions)."""
    v = np.asarray(vertices, dtype=np.float64)
    e = np.roll(v, -1, axis=0) - v
    nrm = np.column_stack([-e[:, 1], e[:, 0]]) / np.hypot(e[:, 0], e[:, 1])[:, None]
    proj = v @ nrm.T
    return float(np.min(proj.max(axis=0) - proj.min(axis=0)))


def _crosses(a: NDArray[np.float64], b: NDArray[np.float64], segs: NDArray[np.float64]) -> NDArray[np.bool_]:
    """``(E,)``: segment ``a_i b_i`` properly crosses a wall (batched by walls)."""
    out = np.zeros(len(a), dtype=bool)
    if not len(a) or not len(segs):
        return out
    ax, ay, bx, by = a[:, 0, None], a[:, 1, None], b[:, 0, None], b[:, 1, None]
    cx, cy, dx, dy = segs[None, :, 0, 0], segs[None, :, 0, 1], segs[None, :, 1, 0], segs[None, :, 1, 1]
    o1 = (bx - ax) * (cy - ay) - (by - ay) * (cx - ax)
    o2 = (bx - ax) * (dy - ay) - (by - ay) * (dx - ax)
    o3 = (dx - cx) * (ay - cy) - (dy - cy) * (ax - cx)
    o4 = (dx - cx) * (by - cy) - (dy - cy) * (bx - cx)
    return np.asarray(((o1 * o2 < 0) & (o3 * o4 < 0)).any(axis=1), dtype=bool)
