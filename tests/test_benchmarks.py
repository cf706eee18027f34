"""The benchmark scripts as modules of the ``benchmarks`` package: they run on the base
install (no stable-baselines3) with tiny arguments."""

from __future__ import annotations

import json
import sys
from importlib import metadata

from benchmarks import _common, perf_env


def test_environment_records_a_missing_package_as_none(monkeypatch):
    monkeypatch.setitem(sys.modules, "stable_baselines3", None)  # import now fails
    record = _common.environment()
    assert record["versions"]["stable_baselines3"] is None
    assert record["versions"]["numpy"] == metadata.version("numpy")
    assert set(record["versions"]) == set(_common.PACKAGES)


def test_perf_env_runs_without_stable_baselines3(monkeypatch, tmp_path, capsys):
    monkeypatch.setitem(sys.modules, "stable_baselines3", None)
    out = tmp_path / "perf_env.json"
    result = perf_env.main(["--steps", "20", "--repeats", "1", "--collision-steps", "0", "--out", str(out)])
    text = capsys.readouterr().out
    assert "stable_baselines3 is not installed" in text
    assert "steps/s" in text and f"wrote {out}" in text
    saved = json.loads(out.read_text())
    assert saved["environment"]["versions"]["stable_baselines3"] is None
    assert set(saved["steps_per_s"]) == {"gym_make", "unwrapped", "bare_pymunk", "bare_pymunk_one_space"}
    assert saved == json.loads(json.dumps(result))
