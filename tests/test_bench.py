"""The benchmark runner (``agents.bench``, ``cuf-gym bench``): resumable results files,
refused mismatches, deterministic records, the BARN score and Wilson interval against
hand-computed values, the report's files, the plug-in points for learned policies and
the shield. Tiny configs: short episodes on ``straight`` with a 10 s time limit."""

from __future__ import annotations

import json
import sys
import types
from dataclasses import replace

import gymnasium as gym
import numpy as np
import pytest

import agents
from agents.base import Agent
from agents.bench import registry, runner
from agents.bench.config import FULL_ONLY, HELD_OUT_CORRIDOR_SEEDS, BenchConfig
from agents.bench.episode import TIMING_FIELDS, EpisodeKey, barn_score, run_record
from agents.bench.report import bootstrap_ci, wilson_ci, write_report
from agents.bench.runner import ResultsMismatch, read_results, run
from cuf_gym.cli import main
from cuf_gym.geometry import Workspace

TINY = BenchConfig(
    agents=("ConventionalFollower",),
    maps=("straight",),
    corridor_seeds=(),
    cu_robots=(0.2,),
    seeds=2,
    env_kwargs={"time_limit": 10.0},
)


def _strip(record: dict) -> dict:
    return {k: v for k, v in record.items() if k not in TIMING_FIELDS}


def _keys(path) -> list[tuple]:
    return [
        tuple(EpisodeKey(r["agent"], r["scenario"], r["cu_robot"], r["seed"])) for r in read_results(path)[1]
    ]


@pytest.fixture(scope="module")
def fresh_run(tmp_path_factory):
    """One complete run of :data:`TINY` (in this process)."""
    out = tmp_path_factory.mktemp("fresh")
    return run(TINY, out, workers=1, progress=False)


def test_resume_partial_file_without_duplicates(fresh_run, tmp_path):
    assert fresh_run.ran == 2 and not fresh_run.errors
    lines = fresh_run.path.read_text().splitlines(keepends=True)
    assert len(lines) == 3  # header + 2 records
    partial = tmp_path / runner.RESULTS_NAME
    partial.write_text(lines[0] + lines[1] + lines[2][: len(lines[2]) // 2])
    with pytest.warns(UserWarning, match="incomplete last line"):
        resumed = run(TINY, tmp_path, workers=1, progress=False)
    assert (resumed.skipped, resumed.ran) == (1, 1)
    keys = _keys(partial)
    assert sorted(keys) == sorted(set(keys)) and len(keys) == TINY.n_episodes
    by_key = {
        tuple(EpisodeKey(r["agent"], r["scenario"], r["cu_robot"], r["seed"])): r for r in fresh_run.records
    }
    for r in read_results(partial)[1]:
        assert _strip(r) == _strip(by_key[(r["agent"], r["scenario"], r["cu_robot"], r["seed"])])
    # A complete file: nothing to do.
    again = run(TINY, tmp_path, workers=1, progress=False)
    assert (again.ran, again.skipped) == (0, 2)


def test_refuses_mismatched_file(fresh_run, tmp_path):
    path = tmp_path / runner.RESULTS_NAME
    path.write_bytes(fresh_run.path.read_bytes())
    other = TINY.select(seeds=3)
    before = path.read_bytes()
    with pytest.raises(ResultsMismatch) as exc:
        run(other, tmp_path, workers=1, progress=False)
    msg = str(exc.value)
    assert TINY.fingerprint() in msg and other.fingerprint() in msg and "--fresh" in msg and "--out" in msg
    assert "\n" not in msg
    assert path.read_bytes() == before  # never mixed in
    assert BenchConfig.default().fingerprint() == BenchConfig.default().fingerprint()
    assert TINY.fingerprint() != other.fingerprint()


def test_records_deterministic_and_seed_dependent():
    key = EpisodeKey("ConventionalFollower", "straight", 0.2, 0)
    a = run_record(key, TINY.env_kwargs)
    b = run_record(key, TINY.env_kwargs)
    assert _strip(a) == _strip(b)
    c = run_record(key._replace(seed=1), TINY.env_kwargs)
    assert c["trajectory"] != a["trajectory"]
    sparse = run_record(key, TINY.env_kwargs, lcu_stride=3)
    assert sparse["min_exact_lcu"] >= a["min_exact_lcu"]
    assert _strip({**sparse, "min_exact_lcu": 0}) == _strip({**a, "min_exact_lcu": 0})
    assert json.loads(json.dumps(a)) == a  # flat JSON values
    assert a["steps"] == 20 or a["success"] or a["collision"]  # 10 s limit at T = 0.5 s


def test_pool_records_equal_in_process(fresh_run, tmp_path):
    pooled = run(TINY, tmp_path, workers=2, progress=False)
    assert not pooled.errors
    mine = {r["seed"]: _strip(r) for r in fresh_run.records}
    assert {r["seed"]: _strip(r) for r in pooled.records} == mine


def test_episode_error_keeps_the_others(tmp_path, monkeypatch):
    real = runner.run_record

    def flaky(key, *args):
        if key.seed == 1:
            raise RuntimeError("boom")
        return real(key, *args)

    monkeypatch.setattr(runner, "run_record", flaky)
    res = run(TINY, tmp_path, workers=1, progress=False)
    assert [e.key.seed for e in res.errors] == [1] and "boom" in res.errors[0].error
    assert [k[3] for k in _keys(res.path)] == [0]


def test_barn_score_hand_values():
    assert barn_score(True, 15.0, 10.0) == pytest.approx(0.5)  # clipped up to 2 t_opt
    assert barn_score(True, 50.0, 10.0) == pytest.approx(0.2)
    assert barn_score(True, 100.0, 10.0) == pytest.approx(0.125)  # clipped down to 8 t_opt
    assert barn_score(False, 15.0, 10.0) == 0.0


def test_wilson_ci_hand_values():
    # p = 0.8, n = 10, z = 1.96: (p + z^2/2n -+ z sqrt(p(1-p)/n + z^2/4n^2)) / (1 + z^2/n)
    assert wilson_ci(8, 10) == pytest.approx((0.4902, 0.9433), abs=1e-4)
    assert wilson_ci(0, 5) == pytest.approx((0.0, 0.4345), abs=1e-4)  # upper z^2 / (n + z^2)
    lo, hi = bootstrap_ci([1.0, 2.0, 3.0, 4.0])
    assert 1.0 <= lo < 2.5 < hi <= 4.0
    assert bootstrap_ci([2.0, 2.0]) == (2.0, 2.0)


def test_report_writes_summary_and_pngs(fresh_run, tmp_path):
    rep = write_report(fresh_run.records, tmp_path, fresh_run.header)
    text = rep.summary.read_text()
    assert rep.summary == tmp_path / "summary.md"
    assert "## Headline" in text and "ConventionalFollower" in text and TINY.fingerprint() in text
    assert {p.name for p in rep.figures} == {"success_vs_time.png", "trajectories_straight.png"}
    for p in rep.figures:
        assert p.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and p.stat().st_size > 10_000


def test_config_presets_and_held_out_seeds():
    assert all(s >= 2**31 for s in HELD_OUT_CORRIDOR_SEEDS)
    d, f = BenchConfig.default(), BenchConfig.full()
    assert set(d.agents) == set(registry.agent_specs()) - set(FULL_ONLY) and set(f.agents) == set(
        registry.agent_specs()
    )
    assert "PlanThenFollow[lcuf]" in d.agents and set(FULL_ONLY) <= set(registry.agent_specs())
    assert d.scenarios == ("general", "passage90", f"corridor-{2**31}", f"corridor-{2**31 + 1}")
    assert len(f.corridor_seeds) == 10 and f.seeds == 10
    with pytest.raises(ValueError, match="not held out"):
        TINY.select(scenarios=("corridor-5",))
    with pytest.raises(ValueError, match="unknown agents"):
        TINY.select(agents=("Nope",))


class _Straight(Agent):
    """A stand-in learned policy: full speed ahead."""

    name = "Fake"
    env_id = registry.PATH_FOLLOWING
    env_kwargs = {"obs_mode": "no_lcu"}
    meta = {"seed": 1, "steps": 1000}

    def act(self, observation):
        return np.array([1.0, 0.0], dtype=np.float32)


class _Shield(gym.ActionWrapper):
    """A stand-in shield: halves every action and says so in ``info``."""

    def action(self, action):
        return 0.5 * np.asarray(action)

    def step(self, action):
        obs, reward, terminated, truncated, info = super().step(action)
        info.update(shield_intervened=True, shield_change=0.5, shield_seconds=2e-6)
        return obs, reward, terminated, truncated, info


@pytest.fixture
def fake_rl(monkeypatch):
    """``agents.load_policy``, ``agents.rl.shipped_policy_names`` and the shield, faked."""
    monkeypatch.setattr(agents, "load_policy", lambda name: _Straight(), raising=False)
    monkeypatch.setitem(
        sys.modules, "agents.rl", types.SimpleNamespace(shipped_policy_names=lambda: ["Fake"])
    )
    monkeypatch.setitem(sys.modules, "cuf_gym.wrappers", types.SimpleNamespace(SafetyShield=_Shield))
    registry.agent_specs.cache_clear()
    registry._policy.cache_clear()
    yield
    registry.agent_specs.cache_clear()
    registry._policy.cache_clear()


def test_registry_adds_policies_and_shielded_copies(fake_rl, monkeypatch):
    specs = registry.agent_specs()
    assert list(specs)[:10] == [
        "RobustFollower",
        "SeedFollower",
        "ConventionalFollower",
        "RegulatedPurePursuit",
        "RobustFollower+shield",
        "PlanThenFollow[lcuf]",
        "PlanThenFollow[ccuf]",
        "PlanThenFollow[ccuf+lcuf]",
        "ReplanningFollower[lcuf]",
        "RobustFollower[to_goal]",
    ]
    assert {"Fake", "Fake+shield", "RobustFollower+shield"} <= set(specs)
    assert specs["Fake"].env_kwargs == {"obs_mode": "no_lcu"} and specs["Fake+shield"].shield
    key = EpisodeKey("Fake+shield", "straight", 0.2, 0)
    rec = run_record(key, TINY.env_kwargs)
    assert rec["shield_interventions"] == rec["steps"] and rec["shield_mean_change"] == 0.5
    assert rec["shield_us"] == pytest.approx(2.0)
    plain = run_record(key._replace(agent="Fake"), TINY.env_kwargs)
    assert plain["shield_interventions"] is None and plain["effort"] > rec["effort"]
    # A retrained policy (other meta) is another configuration.
    cfg = TINY.select(agents=("Fake",))
    before = cfg.fingerprint()
    monkeypatch.setattr(_Straight, "meta", {"seed": 2, "steps": 1000})
    registry.agent_specs.cache_clear()
    registry._policy.cache_clear()
    assert cfg.fingerprint() != before


@pytest.mark.parametrize(
    "argv, words",
    [
        (["--workers", "0"], "--workers must be >= 1"),
        (["--seeds", "0"], "--seeds must be >= 1"),
        (["--agents", "Nope"], "unknown agents ['Nope']"),
        (["--scenarios", "nowhere"], "unknown scenario 'nowhere'"),
    ],
)
def test_cli_bad_values_are_one_line_errors(argv, words, tmp_path, capsys):
    assert main(["bench", "--out", str(tmp_path), *argv]) == 2
    err = capsys.readouterr().err
    assert err.startswith("cuf-gym: error: ") and words in err and err.count("\n") == 1
    assert not (tmp_path / runner.RESULTS_NAME).exists()


def test_cli_runs_resumes_and_refuses(tmp_path, capsys):
    argv = ["bench", "--out", str(tmp_path), "--agents", "ConventionalFollower", "--scenarios", "straight"]
    assert main([*argv, "--seeds", "1", "--workers", "1"]) == 0
    out = capsys.readouterr().out
    assert "| ConventionalFollower |" in out and "3 episodes run, 0 already" in out
    assert "summary.md" in out and (tmp_path / "success_vs_time.png").is_file()
    assert main([*argv, "--seeds", "1", "--workers", "1"]) == 0
    assert "0 episodes run, 3 already" in capsys.readouterr().out
    assert main([*argv, "--seeds", "2", "--workers", "1"]) == 2
    err = capsys.readouterr().err
    assert err.startswith("cuf-gym: error: ") and "--fresh" in err and err.count("\n") == 1


def test_fingerprint_follows_the_maps_content(tmp_path):
    """An edited map (same name, other walls) gets another fingerprint, so its results
    file is not resumed with the old map's episodes."""
    from cuf_gym import scenarios

    sc = scenarios.load("straight")
    path = tmp_path / "room.json"
    scenarios.save(sc, path)
    cfg = replace(TINY, maps=(str(path),), corridor_seeds=())
    before = cfg.fingerprint()
    moved = sc.workspace.segments.copy()
    moved[0] += 1.0
    scenarios.save(replace(sc, workspace=Workspace(moved)), path)
    assert cfg.fingerprint() != before
