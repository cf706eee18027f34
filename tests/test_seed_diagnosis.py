"""``benchmarks.paper.seed_diagnosis``: the ablation variants do what they are named for,
and the diagnosis's key claims hold on one sim and one noise seed (a few seconds)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from agents import SeedFollower
from benchmarks.paper import seed_diagnosis as sd
from benchmarks.paper.follower import build_cases, reset_options
from cuf_gym.geometry import wrap


def _agent(cls: type[SeedFollower], sim: str = "sim2", **kw: object) -> SeedFollower:
    """A follower of ``cls`` reset and stepped once on the baseline map of ``sim``."""
    case = build_cases()[sim]
    env = sd.make_env(sd.build_variants()[0], case)
    agent = cls(env, **{**case.follower, **kw})
    obs, _ = env.reset(seed=0, options=reset_options(case))
    agent.reset(seed=0)
    agent.act(obs)
    return agent


def _variant(key: str) -> sd.Variant:
    return next(v for v in sd.build_variants() if v.key == key)


def test_baseline_collides_turning_at_the_start() -> None:
    """The reported failure: recovery from t = 0, the robot touches a wall while it turns
    in place toward a theta_m almost behind it."""
    run = sd.run_episode_summary(sd.build_variants()[0], build_cases()["sim2"], 0)
    assert run["collided"] and run["time"] <= 3.5
    assert run["first_recovery"] == 0.0 and run["collision_mode"] == "turning"
    readings = sd.start_readings()["sim2"]
    assert readings["lcu"] < 0.2 and abs(readings["turn_to_theta_m"]) > 2.5


def test_heading_window_removes_the_collision() -> None:
    """(b) theta_m within pi/2 of the path tangent: the same start recovers and arrives."""
    run = sd.run_episode_summary(_variant("window"), build_cases()["sim2"], 0)
    assert not run["collided"] and run["reached"] and run["recoveries"] >= 1


def test_half_turn_headings_lie_on_the_path_side() -> None:
    agent = _agent(sd.HalfTowardPath)
    heads = agent._headings()
    assert agent._s_hint is not None
    theta_r = float(agent.scenario.path.heading(agent._s_hint))
    assert agent._y_e > 1.0 and agent.direction == 1 and len(heads) == 65  # sim 2: left of the path
    # driving forward along every heading searched brings the robot toward the path
    assert np.all(np.sin(heads - theta_r) <= 1e-9)
    rel = np.array([abs(wrap(h - theta_r)) for h in heads])
    assert rel.min() == pytest.approx(0.0, abs=1e-9) and rel.max() == pytest.approx(math.pi)
    # the all-headings baseline spans the whole turn
    assert np.ptp(SeedFollower._headings(agent)) > 1.9 * math.pi


def test_creeping_turn_moves_at_the_safe_speed() -> None:
    agent = _agent(sd.CreepTurn)
    q = np.array([-17.0, 8.0, -0.2])
    v = agent._creep_speed(q, 0.3, 1)
    straight = agent._creep_speed(q, 0.0, 1)
    assert 0.0 < v < straight  # the arc's curvature lowers (6.24)'s speed
    fwd = agent._turn(q.copy(), 4.0)
    rev = _agent(sd.CreepTurnReverse)._turn(q.copy(), 4.0)
    assert fwd is not None and rev is not None and fwd[0] > 0.0 > rev[0]


def test_scaled_field_scales_every_reading() -> None:
    base = _agent(SeedFollower)
    half = _agent(sd.ScaledField, scale=0.5)
    capped = _agent(sd.ScaledField, cap=0.3)
    q = np.array([-25.0, 5.0, -0.02])
    raw = base._lcu_at(q, 1)
    assert raw > 0.6
    assert half._lcu_at(q, 1) == pytest.approx(0.5 * raw) and capped._lcu_at(q, 1) == pytest.approx(0.3)
    assert half.lcu == pytest.approx(0.5 * base.lcu)


def test_offset_walls_moves_near_walls_parallel() -> None:
    sc = sd.general()
    near = sd.near_walls(sc, "sim2")
    moved = sd.offset_walls(sc.workspace, near, 1.0).segments
    segs = sc.workspace.segments
    assert len(near) >= 2 and np.allclose(moved[:, 1], np.roll(moved[:, 0], -1, axis=0))  # still closed
    for k in near:
        d = segs[k, 1] - segs[k, 0]
        n = np.array([d[1], -d[0]]) / np.hypot(*d)  # the closed side
        assert float((moved[k, 0] - segs[k, 0]) @ n) == pytest.approx(1.0)
        assert float((moved[k, 1] - segs[k, 1]) @ n) == pytest.approx(1.0)
    far = [k for k in range(len(segs)) if k not in near and not set(map(tuple, segs[k])) & set(
        map(tuple, segs[near].reshape(-1, 2)))]  # fmt: skip
    assert np.array_equal(moved[far], segs[far])


def test_fitted_map_is_separate_and_lets_the_seed_follower_arrive() -> None:
    fitted = sd.fitted_variant(sd.FITTED_DY)
    sc = sd.scenario_for(fitted, "sim2")
    assert sc.name != "general" and not np.array_equal(sc.workspace.segments, sd.general().workspace.segments)
    assert sd.general().workspace == sd.scenarios.load("general").workspace  # shipped map untouched
    run = sd.run_episode_summary(fitted, build_cases()["sim2"], 0)
    assert not run["collided"] and run["reached"] and sd.good_run(run, "sim2")
