"""The env step's fast paths compute what the plain code does, bit for bit: the
path projection that skips pieces which cannot be nearest, the Pymunk broad phase
queried without its list of hits, and the far-motion budget carried between periods."""

from __future__ import annotations

import numpy as np
import pytest

from cuf_gym import scenarios
from cuf_gym.envs.simulation import Simulation, _overlaps
from cuf_gym.path import ReferencePath
from tests.reference import projection as reference


def _paths() -> list[ReferencePath]:
    loop = np.linspace(0.0, 2.0 * np.pi, 600, endpoint=False)
    return [
        scenarios.load("general").path,
        scenarios.random_corridor(3).path.reversed(),
        ReferencePath.from_samples(np.c_[3.0 * np.cos(loop), 3.0 * np.sin(loop)]),  # a closed loop
    ]


@pytest.mark.parametrize("k", range(3))
def test_projection_equals_the_plain_scan(k: int) -> None:
    """``project`` (global and hinted) finds the piece and point the plain scan does."""
    path = _paths()[k]
    rng = np.random.default_rng(k)
    for _ in range(400):
        s0 = rng.uniform(0.0, path.length)
        px, py = path.point(s0) + rng.normal(size=2) * rng.choice([0.0, 0.05, 1.0, 10.0])
        hint = None if rng.random() < 0.3 else float(np.clip(s0 + rng.normal() * 3.0, 0.0, path.length))
        lo, hi = path.window(hint)
        bi, bt = reference.nearest_piece(path, px, py, lo, hi)
        want = path.s[bi] + bt * (path.s[bi + 1] - path.s[bi])
        p = path.project((px, py), hint)
        if lo <= want <= hi:  # otherwise both clip to the window the same way
            assert p.s == want
            assert p.point[0] == path.x[bi] + bt * (path.x[bi + 1] - path.x[bi])


def test_overlap_query_equals_shape_query() -> None:
    """The broad phase without the list of hits says what ``bool(shape_query)`` says."""
    sc = scenarios.load("general")
    sim = Simulation(sc.robot, sc.workspace)
    rng = np.random.default_rng(0)
    x0, y0, x1, y1 = sc.workspace.bounds
    hits = 0
    for _ in range(2000):
        sim.set_pose(rng.uniform(x0, x1), rng.uniform(y0, y1), rng.uniform(-np.pi, np.pi))
        assert _overlaps(sim.space, sim.shape) == bool(sim.space.shape_query(sim.shape))
        hits += sim.near()
    assert 200 < hits < 1800


@pytest.mark.parametrize("chained", [False, True])
def test_carried_far_budget_changes_no_step(chained: bool) -> None:
    """Periods that start from the last period's far-motion budget give the steps of
    periods that each start from a new exact clearance (the budget forgotten), and many
    periods do start with a budget."""
    sc = scenarios.load("general")
    sims = [Simulation(sc.robot, sc.workspace) for _ in range(2)]
    rng = np.random.default_rng(3 + chained)
    budget_used = 0
    for _ in range(40):  # episodes from random collision-free starts
        x0, y0, x1, y1 = sc.workspace.bounds
        while True:
            q = rng.uniform(x0, x1), rng.uniform(y0, y1), rng.uniform(-np.pi, np.pi)
            sims[0].set_pose(*q)
            if not sims[0].in_collision():
                break
        sims[1].set_pose(*q)
        for _ in range(60):
            v, w = rng.uniform(-1.0, 1.0), rng.uniform(-0.2, 0.2)
            controls = [(v * rng.uniform(0.9, 1.1), w * rng.uniform(0.9, 1.1)) for _ in range(3)]
            steps = []
            for k, sim in enumerate(sims):
                if k == 1:
                    sim._far = -1.0  # forget the budget: a new exact clearance
                budget_used += k == 0 and not sim.near() and sim._far > 0.0
                steps.append(sim.advance_chained(controls, 1.0) if chained else sim.advance(v, w, 1.0))
            assert steps[0] == steps[1]
            if steps[0].collided:
                break
    assert budget_used > 100


def test_body_follows_the_pose_when_read() -> None:
    """Periods that skip the broad phase leave the Pymunk body behind; ``Simulation.body``
    places it at the pose, and the broad phase then answers as at a fresh ``set_pose``."""
    sc = scenarios.load("general")
    sim = Simulation(sc.robot, sc.workspace)
    fresh = Simulation(sc.robot, sc.workspace)
    sim.set_pose(*sc.start)
    behind = 0
    for _ in range(40):
        step = sim.advance(1.0, 0.02, 0.5)
        if step.collided:
            break
        behind += sim._body_behind
        x, y, th = sim.pose
        body = sim.body
        assert not sim._body_behind
        assert tuple(body.position) == (x, y) and body.angle == th
        fresh.set_pose(x, y, th)
        assert _overlaps(sim.space, sim.shape) == _overlaps(fresh.space, fresh.shape) == sim.near()
    assert behind > 10
