"""``cuf-gym train``'s output folder: complete or absent, never overwritten by accident,
and a run too short to evaluate refused before it trains."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

pytest.importorskip("stable_baselines3")

from agents.rl import TrainConfig  # noqa: E402
from agents.rl import train as train_module  # noqa: E402
from cuf_gym.cli import main  # noqa: E402

#: A PPO run of 64 steps in one env, evaluated once on one episode.
TINY = TrainConfig(
    steps=64,
    seed=4,
    n_envs=1,
    eval_every=64,
    eval_episodes=1,
    hyperparameters={"n_steps": 64, "batch_size": 32, "n_epochs": 1, "policy_kwargs": {"net_arch": [8]}},
)


@pytest.fixture
def no_training(monkeypatch: pytest.MonkeyPatch) -> None:
    """Building a training env fails: what runs with it was refused before training."""

    def trained(config):
        raise AssertionError("training started")

    monkeypatch.setattr(train_module, "make_env", trained)


def test_an_interrupted_run_leaves_no_folder(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    def interrupt(*args, **kwargs):
        raise KeyboardInterrupt  # after training: model.zip, evaluations and checkpoints are written

    monkeypatch.setattr(train_module, "library_versions", interrupt)
    out = tmp_path / "runs" / "ppo"
    with pytest.raises(KeyboardInterrupt):
        train_module.train(TINY, out, progress_bar=False)
    assert not out.exists()
    assert list((tmp_path / "runs").iterdir()) == []  # no temporary folder left either


def test_an_existing_out_is_refused_before_training(tmp_path: Path, no_training, capsys) -> None:
    out = tmp_path / "ppo"
    out.mkdir()
    (out / "notes.txt").write_text("mine")
    assert main(["train", "--steps", "64", "--eval-every", "64", "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert err.startswith("cuf-gym: error: ") and "--force" in err and err.count("\n") == 1
    assert [p.name for p in out.iterdir()] == ["notes.txt"]
    with pytest.raises(ValueError, match="holds files"):
        train_module.train(TINY, out)
    assert main(["train", "--seeds", "0", "--force", "--out", str(out)]) == 2
    assert "--force is for one run" in capsys.readouterr().err


def test_force_replaces_an_existing_out(tmp_path: Path) -> None:
    out = tmp_path / "ppo"
    out.mkdir()
    (out / "notes.txt").write_text("mine")
    assert train_module.train(TINY, out, force=True, progress_bar=False) == out
    assert not (out / "notes.txt").exists() and json.loads((out / "meta.json").read_text())["steps"] >= 64
    assert sorted(p.name for p in tmp_path.iterdir()) == ["ppo"]  # the old one removed, no leftovers


def test_steps_below_eval_every_is_refused_before_training(tmp_path: Path, no_training, capsys) -> None:
    out = tmp_path / "ppo"
    assert main(["train", "--steps", "32", "--eval-every", "64", "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert "steps (32) < eval_every (64)" in err and "--eval-every" in err and err.count("\n") == 1
    assert not out.exists()
    with pytest.raises(ValueError, match="no evaluation would run"):
        TrainConfig(steps=100, eval_every=200)
