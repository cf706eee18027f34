"""The executors of :mod:`cuf_gym.executor`: a tiny benchmark sweep, a template build and
a training sweep give the same results on a local Ray instance (``num_cpus=2``, one per
module) as on the local backend; a worker killed mid-sweep (``SIGKILL`` of its own process,
once, via a marker file) loses nothing and duplicates nothing on either backend; a crash on
every try is reported after the bounded retries; without ray, ``--backend ray`` is a
one-line usage error naming the extra.

The module's Ray instance is its own: started with ``address="local"`` (never a cluster
named by ``RAY_ADDRESS`` or by the ``ray_current_cluster`` file that ``ray start`` leaves
in Ray's shared temp folder, which may point at a dead cluster) in a temp folder of its
own, and shut down and removed at the end."""

from __future__ import annotations

import json
import os
import shutil
import signal
import sys
import tempfile
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from agents.bench import runner
from agents.bench.config import BenchConfig
from agents.bench.episode import TIMING_FIELDS, EpisodeKey
from agents.bench.runner import read_results, run
from cuf_gym import Robot
from cuf_gym.cli import main
from cuf_gym.executor import INSTALL_HINT, LocalExecutor, RayExecutor
from cuf_gym.lcu import templates as tpl

TINY = BenchConfig(
    agents=("ConventionalFollower",),
    maps=("straight",),
    corridor_seeds=(),
    cu_robots=(0.1, 0.2),
    seeds=3,
    env_kwargs={"time_limit": 10.0},
)
#: The last key of :data:`TINY` (agent-major order): its worker dies the first time.
DOOMED = EpisodeKey("ConventionalFollower", "straight", 0.2, 2)
#: Folder of the marker files of :func:`_die_once` (set before Ray or a pool starts, so
#: every worker process inherits it).
MARKERS = "CUF_GYM_TEST_MARKERS"
_real_work = runner._work


def _die_once(name: str) -> None:
    """Kill this process (``SIGKILL``: no cleanup, as a crash or the OOM killer) the
    first time any process calls it with ``name``."""
    try:
        fd = os.open(Path(os.environ[MARKERS]) / name, os.O_CREAT | os.O_EXCL | os.O_WRONLY)
    except FileExistsError:
        return
    os.close(fd)
    os.kill(os.getpid(), signal.SIGKILL)


def _dying_work(config: BenchConfig, key: EpisodeKey) -> dict:
    """The runner's episode; the worker that first starts :data:`DOOMED` dies."""
    if key == DOOMED:
        _die_once("bench")
    return _real_work(config, key)


def _square_or_die(x: int) -> int:
    """``x * x``; the process dies on every call with 2 (a deterministic crash), and 3
    raises."""
    if x == 2:
        os.kill(os.getpid(), signal.SIGKILL)
    if x == 3:
        raise ValueError("three is right out")
    return x * x


def _strip(records: list[dict]) -> dict[tuple, dict]:
    """Records by key, without the wall-clock fields."""
    return {
        (r["agent"], r["scenario"], r["cu_robot"], r["seed"]): {
            k: v for k, v in r.items() if k not in TIMING_FIELDS
        }
        for r in records
    }


def _keys(path: Path) -> list[tuple]:
    return [(r["agent"], r["scenario"], r["cu_robot"], r["seed"]) for r in read_results(path)[1]]


@pytest.fixture(scope="module")
def markers(tmp_path_factory: pytest.TempPathFactory):
    """The marker folder, in the environment of every worker started from now on."""
    folder = tmp_path_factory.mktemp("markers")
    old = os.environ.get(MARKERS)
    os.environ[MARKERS] = str(folder)
    yield folder
    if old is None:
        os.environ.pop(MARKERS, None)
    else:
        os.environ[MARKERS] = old


@pytest.fixture(autouse=True)
def _no_markers(markers: Path) -> None:
    for f in markers.iterdir():
        f.unlink()


@pytest.fixture(scope="module")
def ray_instance(markers: Path):
    """A new local Ray instance for the module (2 CPUs, no dashboard), isolated from any
    other on the machine (module docstring); this module's functions travel by value (its
    folder is not on the workers' path)."""
    ray = pytest.importorskip("ray")
    # a short path of its own: Ray's socket paths under it must stay within 107 bytes
    temp = tempfile.mkdtemp(prefix="cuf-ray-")
    try:
        options = {"num_cpus": 2, "include_dashboard": False, "logging_level": "warning"}
        # the test modules on the workers' path too: a task may carry objects of another
        # test module that ran before in this process (pickled by reference)
        here = Path(__file__).resolve().parent
        path = os.pathsep.join([str(here), str(here.parent), os.environ.get("PYTHONPATH", "")])
        runtime_env = {"env_vars": {"PYTHONPATH": path}}
        ray.init(address="local", _temp_dir=temp, runtime_env=runtime_env, **options)
        ray.cloudpickle.register_pickle_by_value(sys.modules[__name__])
        yield ray
        ray.cloudpickle.unregister_pickle_by_value(sys.modules[__name__])
    finally:
        ray.shutdown()
        shutil.rmtree(temp, ignore_errors=True)


@pytest.fixture(scope="module")
def local_run(tmp_path_factory: pytest.TempPathFactory) -> runner.RunResult:
    """:data:`TINY` on the local backend, in this process."""
    return run(TINY, tmp_path_factory.mktemp("local"), workers=1, progress=False)


def test_ray_sweep_equals_local(ray_instance, local_run, tmp_path):
    res = run(TINY, tmp_path, workers=2, backend="ray", progress=False)
    assert not res.errors and res.ran == TINY.n_episodes
    assert _strip(res.records) == _strip(local_run.records)
    # the same file: the header does not depend on the backend
    assert res.path.read_text().splitlines()[0] == local_run.path.read_text().splitlines()[0]


def test_resume_on_the_other_backend(ray_instance, local_run, tmp_path):
    lines = local_run.path.read_text().splitlines(keepends=True)
    (tmp_path / runner.RESULTS_NAME).write_text("".join(lines[:3]))  # header + 2 episodes
    res = run(TINY, tmp_path, workers=2, backend="ray", progress=False)
    assert (res.skipped, res.ran) == (2, TINY.n_episodes - 2)
    assert sorted(_keys(res.path)) == sorted(_strip(local_run.records))
    assert _strip(read_results(res.path)[1]) == _strip(local_run.records)


@pytest.mark.parametrize("backend", ["ray", "local"])
def test_worker_killed_mid_sweep_loses_and_duplicates_nothing(
    backend, request, markers, local_run, tmp_path, monkeypatch
):
    if backend == "ray":
        request.getfixturevalue("ray_instance")
    monkeypatch.setattr(runner, "_work", _dying_work)
    res = run(TINY, tmp_path, workers=2, backend=backend, progress=False)
    assert (markers / "bench").exists()  # a worker did die
    assert not res.errors and res.ran == TINY.n_episodes
    keys = _keys(res.path)
    assert len(keys) == len(set(keys)) == TINY.n_episodes
    assert _strip(read_results(res.path)[1]) == _strip(local_run.records)


@pytest.mark.parametrize("backend", ["ray", "local"])
def test_a_crash_on_every_try_is_reported_after_the_retries(backend, request):
    if backend == "ray":
        request.getfixturevalue("ray_instance")
        executor = RayExecutor(workers=2, initializer=None, retries=1)
    else:
        executor = LocalExecutor(2, initializer=None, retries=1)
    with executor:
        outcomes = {o.item: o for o in executor.imap(_square_or_die, [0, 1, 2, 3, 4])}
    assert {x: o.value for x, o in outcomes.items() if o.error is None} == {0: 0, 1: 1, 4: 16}
    assert "died 2 times" in str(outcomes[2].error)
    assert "three is right out" in str(outcomes[3].error)  # an exception is not retried


def test_template_build_on_ray_is_bitwise_equal(ray_instance):
    spec = tpl.TemplateSpec(Robot.default(), u_max=2.0, grid=replace(tpl.COARSE_GRID, piece_lengths=(1.5,)))
    here = tpl.build_templates(spec, progress=False)
    with RayExecutor() as executor:
        there = tpl.build_templates(spec, progress=False, chunk=2_000, executor=executor)
    assert sorted(here) == sorted(there)
    for name in here:
        assert here[name].dtype == there[name].dtype and here[name].tobytes() == there[name].tobytes()


def test_train_sweep_on_ray_equals_a_local_run(ray_instance, tmp_path):
    pytest.importorskip("stable_baselines3")
    from agents.rl import TrainConfig
    from agents.rl.sweep import run_sweep, sweep_points

    base = TrainConfig(
        steps=128,
        n_envs=1,
        eval_every=128,
        eval_episodes=1,
        hyperparameters={"n_steps": 64, "batch_size": 64, "n_epochs": 1},
    )
    points = sweep_points(base, [0, 1])
    res = run_sweep(points, tmp_path / "ray", backend="ray", progress=False, command="test")
    assert not res.errors and sorted(p.name for p in res.trained) == ["seed-0", "seed-1"]
    local = run_sweep(points[:1], tmp_path / "local", workers=1, progress=False, command="test")
    assert [p.name for p in local.trained] == ["seed-0"]
    for name in ("evaluations.npz",):
        a, b = np.load(tmp_path / "ray" / "seed-0" / name), np.load(tmp_path / "local" / "seed-0" / name)
        assert all(np.array_equal(a[k], b[k]) for k in a.files)
    meta = [json.loads((tmp_path / d / "seed-0" / "meta.json").read_text()) for d in ("ray", "local")]
    assert meta[0]["config"] == meta[1]["config"] and meta[0]["steps"] == meta[1]["steps"]
    from agents import load_policy

    assert load_policy(tmp_path / "ray" / "seed-1").meta["seed"] == 1  # files written by the driver
    again = run_sweep(points, tmp_path / "ray", backend="ray", progress=False)
    assert not again.trained and len(again.skipped) == 2  # resumed: nothing to do


def test_without_ray_backend_ray_is_a_one_line_usage_error(tmp_path, capsys, monkeypatch):
    monkeypatch.setitem(sys.modules, "ray", None)  # import ray now fails
    argv = ["bench", "--out", str(tmp_path), "--agents", "ConventionalFollower", "--backend", "ray"]
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert err.startswith("cuf-gym: error: ") and INSTALL_HINT in err and err.count("\n") == 1
    assert not (tmp_path / runner.RESULTS_NAME).exists()
    assert main(["templates", "--coarse", "--cache", str(tmp_path), "--backend", "ray"]) == 2
    assert INSTALL_HINT in capsys.readouterr().err
    assert main(["bench", "--out", str(tmp_path), "--address", "127.0.0.1:6379"]) == 2
    assert "--address needs --backend ray" in capsys.readouterr().err
