"""The allocation-free command check (cuf_gym._command_kernels) and the compiled pieces of
the follower's cycle (agents._follower_kernels) give the same values as what they replace."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

import cuf_gym  # noqa: F401  (registers the environments)
from agents import RobustFollower, run_episode
from agents._follower_kernels import Law, _keep_curvature, keep_curvature, law_vector
from cuf_gym import _command_kernels
from cuf_gym.command_check import CommandCheck
from tests.reference.command_check import braking_safe as reference_safe
from tests.reference.command_check import first_braking_safe as reference_first


def _samples(scenario: str, n: int, seed: int):
    """``n`` sensed poses near the path (many near walls) and commands of every kind:
    arcs, straight motions, turns in place, standing still."""
    sc = gym.make("cuf_gym/PathFollowing-v0", scenario=scenario).unwrapped.scenario
    rng = np.random.default_rng(seed)
    path_q = sc.path.sample_every(0.5)
    for i, q0 in enumerate(path_q[rng.integers(0, len(path_q), n)]):
        q = q0 + rng.uniform([-4, -4, -0.5], [4, 4, 0.5])
        v, w = rng.uniform(-1.0, 1.0), rng.uniform(-0.5, 0.5)
        kind = i % 5
        if kind == 1:
            w = 0.0
        elif kind == 2:
            v = 0.0
        elif kind == 3:
            v = w = 0.0
        yield sc, q, v, w


@pytest.mark.parametrize(
    ("scenario", "cu", "sensing", "wall"), [("general", 0.2, 0.3, 0.0), ("passage90", 0.1, 0.0, 0.2)]
)
def test_braking_check_decides_as_the_reference_kernel(scenario, cu, sensing, wall):
    """braking_safe and first_braking_safe: the verdicts of the plain reference check."""
    verdicts = []
    check = None
    for sc, q, v, w in _samples(scenario, 600, 3):
        if check is None:
            check = CommandCheck(sc.robot, sc.workspace, cu, sensing, 0.5, wall_margin=wall)
        args = check.kernel_args()
        x, y, th = (float(c) for c in q)
        margin = check.first_margin((x, y, th))
        got = _command_kernels.braking_safe(tuple(args), x, y, th, v, w, margin)
        want = reference_safe(args, x, y, th, v, w, margin)
        assert got == want, (q, v, w)
        verdicts.append(got)
        table = np.array([(v, w), (0.5 * v, 0.5 * w), (0.5 * v, 0.5 * w), (-0.0, w), (0.0, 0.0)])
        got_i = _command_kernels.first_braking_safe(tuple(args), x, y, th, table, margin)
        assert got_i == reference_first(args, x, y, th, table, margin)
    assert 0.1 < np.mean(verdicts) < 0.9


def test_keep_curvature_compiled_as_in_python():
    rng = np.random.default_rng(0)
    for _ in range(2000):
        v, w = rng.uniform(-1.5, 1.5), rng.uniform(-1.0, 1.0) * rng.integers(0, 2)
        v_lo = rng.uniform(-1.0, 1.0)
        w_lo = rng.uniform(-1.0, 1.0)
        bounds = (v_lo, v_lo + rng.uniform(0.0, 0.2), w_lo, w_lo + rng.uniform(0.0, 0.2))
        assert _keep_curvature(v, w, *bounds) == keep_curvature(v, w, *bounds)


def test_law_vector_places_each_entry_at_its_index():
    """law_vector: every entry at its Law index; a missing or unknown entry is refused by name."""
    entries = {m.name: 0.5 + 3 * i for i, m in enumerate(reversed(Law))}
    law = law_vector(**entries)
    assert law.shape == (len(Law),) and all(law[m] == entries[m.name] for m in Law)
    with pytest.raises(TypeError, match="missing \\['k2'\\]"):
        law_vector(**{k: v for k, v in entries.items() if k != "k2"})
    with pytest.raises(TypeError, match="unknown \\['k3'\\]"):
        law_vector(**entries, k3=1.0)


def test_sensing_kernel_gives_the_path_errors_and_the_field_value():
    """RobustFollower._sense: path.errors and the field's value, bit for bit."""
    env = gym.make("cuf_gym/PathFollowing-v0", scenario="general")
    agent = RobustFollower(env)
    ep = run_episode(env, agent, seed=0, options={"start": "sim1"}, max_steps=60)
    path, field = agent.scenario.path, agent.field
    for q in ep.true_poses[::3]:
        for hint in (None, 12.5):
            agent._s_hint = hint
            want = (*path.errors(q, hint), field._value(q[0], q[1], q[2], agent.direction))
            assert agent._sense(np.asarray(q)) == want
