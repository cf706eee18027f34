"""The benchmark's results file stays true: one writer at a time (a second process is
refused at once), every line checked against the configuration (blank lines skipped;
malformed records, unknown agents and repeated episodes refused with the file and line,
or dropped by ``repair``), resume by episode key, the fingerprint following the LCU
field and the envs, labels made safe as file names, starts stratified by kind and drawn
per noise level, and your own agent benchmarked beside the shipped ones."""

from __future__ import annotations

import json
import os
import subprocess
import sys
import time
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
from filelock import FileLock

from agents.bench import config as bench_config
from agents.bench import runner
from agents.bench.config import BenchConfig
from agents.bench.episode import TIMING_FIELDS, EpisodeKey, load_scenario, start_for
from agents.bench.registry import PATH_FOLLOWING
from agents.bench.report import file_label, headline_table, write_report
from agents.bench.runner import (
    LOCK_NAME,
    RESULTS_NAME,
    ResultsDamaged,
    ResultsLocked,
    ResultsMismatch,
    episode_keys,
    read_results,
    run,
)
from agents.conventional import ConventionalFollower
from cuf_gym import scenarios
from cuf_gym.cli import main
from cuf_gym.envs.starts import STRATIFIED_KINDS, keyed_generator

ROOT = Path(__file__).resolve().parents[1]
TINY = BenchConfig(
    agents=("ConventionalFollower",),
    maps=("straight",),
    corridor_seeds=(),
    cu_robots=(0.1, 0.2),
    seeds=4,
    env_kwargs={"time_limit": 5.0},
)


def _key(record: dict) -> EpisodeKey:
    return EpisodeKey(record["agent"], record["scenario"], record["cu_robot"], record["seed"])


def _strip(record: dict) -> dict:
    return {k: v for k, v in record.items() if k not in TIMING_FIELDS}


@pytest.fixture(scope="module")
def done(tmp_path_factory) -> runner.RunResult:
    """One complete run of :data:`TINY` (8 episodes, in this process)."""
    return run(TINY, tmp_path_factory.mktemp("done"), workers=1, progress=False)


def _lines(done: runner.RunResult) -> list[str]:
    """The header and record lines of the complete run (each with its newline)."""
    return done.path.read_text().splitlines(keepends=True)


def _write(folder: Path, lines: list[str]) -> Path:
    path = folder / RESULTS_NAME
    path.write_bytes("".join(lines).encode())
    return path


# ---------------------------------------------------------------------- one writer
_HOLDER = """
import sys, time
from pathlib import Path
from agents.bench import runner
from agents.bench.config import BenchConfig

out, gate = Path(sys.argv[1]), Path(sys.argv[2])
real = runner.run_record

def held(key, *args):
    while not gate.exists():
        time.sleep(0.05)
    return real(key, *args)

runner.run_record = held
config = BenchConfig(agents=("ConventionalFollower",), maps=("straight",), corridor_seeds=(),
                     cu_robots=(0.1,), seeds=1, env_kwargs={"time_limit": 5.0})
result = runner.run(config, out, workers=1, progress=False)
print("ran", result.ran)
"""


def test_a_second_writer_is_refused_at_once(tmp_path):
    out, gate, log = tmp_path / "out", tmp_path / "gate", tmp_path / "holder.txt"
    with log.open("wb") as output:  # a file, not a pipe nobody reads (a full pipe would stall it)
        holder = subprocess.Popen(
            [sys.executable, "-c", _HOLDER, str(out), str(gate)],
            cwd=ROOT,
            env={**os.environ, "PYTHONPATH": str(ROOT)},
            stdout=output,
            stderr=subprocess.STDOUT,
        )
    try:
        deadline = time.monotonic() + 240
        while not (out / RESULTS_NAME).exists():  # the header is written under the lock
            assert holder.poll() is None, log.read_text()
            assert time.monotonic() < deadline, "the first run never started"
            time.sleep(0.1)
        config = replace(TINY, cu_robots=(0.1,), seeds=1)
        t0 = time.monotonic()
        with pytest.raises(ResultsLocked) as exc:
            run(config, out, workers=1, progress=False)
        assert time.monotonic() - t0 < 5.0  # refused, not waiting
        msg = str(exc.value)
        assert str(out) in msg and LOCK_NAME in msg and "--out" in msg
        gate.touch()
        assert holder.wait(timeout=240) == 0, log.read_text()
        assert "ran 1" in log.read_text()
    finally:
        gate.touch()
        if holder.poll() is None:
            holder.kill()
            holder.wait()
    again = run(config, out, workers=1, progress=False)  # the lock went with the first run
    assert (again.ran, again.skipped) == (0, 1)


# ---------------------------------------------------------------------- the reader
def test_blank_lines_anywhere_and_a_resume_after_a_trailing_one(done, tmp_path):
    lines = _lines(done)
    blanked = ["\n", lines[0], "\n", "  \n", *lines[1:4], "\n", *lines[4:6], "\n", "\n"]
    path = _write(tmp_path, blanked)
    header, records = read_results(path, TINY)
    assert header == done.header and [_key(r) for r in records] == [_key(r) for r in done.records[:5]]
    resumed = run(TINY, tmp_path, workers=1, progress=False)
    assert (resumed.skipped, resumed.ran) == (5, 3) and not resumed.errors
    _, after = read_results(path, TINY)
    assert sorted(map(_key, after)) == sorted(map(_key, done.records))
    assert {_key(r): _strip(r) for r in after} == {_key(r): _strip(r) for r in done.records}


@pytest.mark.parametrize(
    "bad, words",
    [
        (b"{}", "missing fields agent, scenario"),
        (b"[1, 2]", "not a JSON object but list"),
        (b"{not json", "not JSON"),
        (b'{"agent": "\xff\xfe"}', "not UTF-8"),
    ],
)
def test_a_malformed_line_is_refused_naming_file_and_line(bad, words, done, tmp_path):
    lines = [line.encode() for line in _lines(done)]
    path = tmp_path / RESULTS_NAME
    path.write_bytes(b"".join([lines[0], lines[1], b"\n", bad + b"\n", *lines[2:]]))
    before = path.read_bytes()
    for call in (lambda: read_results(path), lambda: run(TINY, tmp_path, workers=1, progress=False)):
        with pytest.raises(ResultsDamaged) as exc:
            call()
        msg = str(exc.value)
        assert str(path) in msg and "line 4:" in msg and words in msg and "--repair" in msg
    assert path.read_bytes() == before


def _edited(line: str, **changes) -> str:
    return json.dumps({**json.loads(line), **changes}) + "\n"


@pytest.mark.parametrize(
    "changes, words",
    [
        ({"agent": "Ghost"}, "unknown agent 'Ghost'"),
        ({"scenario": "general"}, "unknown scenario 'general'"),
        ({"cu_robot": 0.3}, "unknown cu_robot 0.3"),
        ({"seed": 4}, "seed 4 outside"),
        ({"success": "yes"}, "field 'success' is str 'yes', expected bool"),
        ({"seed": 1.5}, "field 'seed' is float"),
        ({"steps": True}, "field 'steps' is bool"),
        ({"start_kind": "sideways"}, "field 'start_kind' is 'sideways'"),
    ],
)
def test_a_record_outside_the_configuration_is_refused(changes, words, done, tmp_path):
    lines = _lines(done)
    _write(tmp_path, [lines[0], lines[1], _edited(lines[2], **changes), *lines[3:]])
    with pytest.raises(ResultsDamaged, match=f"{RESULTS_NAME}: line 3: ") as exc:
        run(TINY, tmp_path, workers=1, progress=False)
    assert words in str(exc.value)


def test_a_repeated_episode_is_refused_and_never_reported_twice(done, tmp_path):
    lines = _lines(done)
    path = _write(tmp_path, [*lines, lines[2]])
    with pytest.raises(ResultsDamaged, match=r"line 10: episode .* again \(first on line 3\)"):
        read_results(path)
    with pytest.raises(ValueError, match="appears twice"):
        write_report([*done.records, done.records[1]], tmp_path, done.header)
    with pytest.raises(ValueError, match="appears twice"):
        headline_table([*done.records, done.records[1]])


def test_repair_keeps_the_valid_records_once_and_says_what_it_dropped(done, tmp_path):
    lines = _lines(done)
    damaged = [
        lines[0],
        lines[1],
        "{}\n",
        _edited(lines[2], agent="Ghost"),
        lines[3],
        lines[1],  # the episode of line 2 again
        "\n",
        lines[4],
        '{"cut short',  # an interrupted write
    ]
    path = _write(tmp_path, damaged)
    res = run(TINY, tmp_path, workers=1, progress=False, repair=True)
    assert len(res.dropped) == 4
    assert [d.split(":")[0] for d in res.dropped] == ["line 3", "line 4", "line 6", "line 9"]
    assert "again (first on line 2)" in res.dropped[2]
    assert (res.skipped, res.ran) == (3, TINY.n_episodes - 3)
    assert not list(tmp_path.glob("*.tmp"))
    _, records = read_results(path, TINY)
    assert sorted(map(_key, records)) == sorted(map(_key, done.records))
    assert {_key(r): _strip(r) for r in records} == {_key(r): _strip(r) for r in done.records}
    # A sound file: nothing dropped, nothing rewritten.
    before = path.read_bytes()
    again = run(TINY, tmp_path, workers=1, progress=False, repair=True)
    assert (again.dropped, again.ran) == ([], 0) and path.read_bytes() == before
    with pytest.raises(ValueError, match="exclude each other"):
        run(TINY, tmp_path, workers=1, progress=False, repair=True, fresh=True)


def test_resume_runs_exactly_the_missing_keys_of_a_shuffled_file(done, tmp_path, monkeypatch):
    keys = episode_keys(TINY)
    missing = {keys[2], keys[5]}  # a gap in the middle, not at the end
    lines = _lines(done)
    by_key = {_key(json.loads(line)): line for line in lines[1:]}
    kept = [by_key[k] for k in keys if k not in missing]
    np.random.default_rng(7).shuffle(kept)
    _write(tmp_path, [lines[0], *kept])
    ran: list[EpisodeKey] = []
    real = runner.run_record

    def logged(key, *args):
        ran.append(key)
        return real(key, *args)

    monkeypatch.setattr(runner, "run_record", logged)
    res = run(TINY, tmp_path, workers=1, progress=False)
    assert set(ran) == missing and len(ran) == len(missing)
    assert (res.skipped, res.ran) == (len(keys) - 2, 2)
    assert sorted(map(_key, read_results(res.path, TINY)[1])) == sorted(keys)


def test_a_file_of_another_format_version_is_refused(done, tmp_path):
    lines = _lines(done)
    _write(tmp_path, [_edited(lines[0], version=1), *lines[1:]])
    with pytest.raises(ResultsMismatch, match="format version 1"):
        run(TINY, tmp_path, workers=1, progress=False)


# ---------------------------------------------------------------------- fingerprint
def test_a_file_of_another_field_or_env_is_refused(done, tmp_path, monkeypatch):
    _write(tmp_path, _lines(done))
    assert run(TINY, tmp_path, workers=1, progress=False).ran == 0
    monkeypatch.setattr(bench_config, "shipped_templates_hash", lambda: "another field")
    with pytest.raises(ResultsMismatch, match="LCU field"):
        run(TINY, tmp_path, workers=1, progress=False)
    monkeypatch.undo()
    calls: list[str] = []
    monkeypatch.setattr(bench_config, "env_fingerprint", lambda env_id, kwargs: calls.append(env_id) or "x")
    bench_config._env_version.cache_clear()
    try:
        with pytest.raises(ResultsMismatch, match=done.header["fingerprint"]):
            run(TINY, tmp_path, workers=1, progress=False)
        assert calls == [PATH_FOLLOWING]  # once for the run
    finally:
        bench_config._env_version.cache_clear()


# ---------------------------------------------------------------------- file names
def test_labels_become_safe_file_names():
    hostile = ["../../etc/passwd", "/tmp/room.json", "a/b", "..", ".hidden", "C:\\maps\\x", "", "x" * 300]
    names = [file_label(label) for label in hostile]
    for name in names:
        assert name and "/" not in name and "\\" not in name and ".." not in name
        assert not name.startswith(".") and len(name) <= 90
    assert len(set(names)) == len(names)
    assert file_label("corridor-2147483648") == "corridor-2147483648"  # a safe label is kept
    assert file_label("a/b") != file_label("a_b")


def test_a_map_file_label_writes_its_figure_inside_out(done, tmp_path):
    room = tmp_path / "maps" / "room.json"
    room.parent.mkdir()
    scenarios.save(load_scenario("straight"), room)
    records = [{**r, "scenario": str(room)} for r in done.records]
    out = tmp_path / "report"
    out.mkdir()
    rep = write_report(records, out, done.header)
    assert all(p.parent == out and p.is_file() for p in rep.figures)
    assert {p.name for p in out.iterdir()} == {"summary.md", *(p.name for p in rep.figures)}


# ---------------------------------------------------------------------- starts
def test_starts_cycle_through_every_kind_and_differ_per_noise_level():
    default = BenchConfig.default()
    phases = set()
    for label in default.scenarios:
        for cu in default.cu_robots:
            kinds = [start_for(label, seed, cu)[2] for seed in range(6)]
            assert all(set(kinds[i : i + 3]) == set(STRATIFIED_KINDS) for i in range(4)), kinds
            phases.add(kinds[0])
            backward = start_for(label, kinds.index("backward"), cu)
            assert backward[1] == -1
        poses = {start_for(label, s, cu)[0] for cu in default.cu_robots for s in range(default.seeds)}
        assert len(poses) == len(default.cu_robots) * default.seeds  # every episode its own start
    assert phases == set(STRATIFIED_KINDS)  # the cells start their cycles at different kinds
    cells = {(k.scenario, k.cu_robot, k.seed) for k in episode_keys(default)}
    assert {start_for(scenario, seed, cu)[2] for scenario, cu, seed in cells} == set(STRATIFIED_KINDS)
    assert start_for("general", 1, 0.2) == start_for("general", 1, 0.2)
    a, b = keyed_generator("general", 0, 0.1), keyed_generator("general", 0, 0.1)
    assert a.random() == b.random() != keyed_generator("general", 0, 0.2).random()
    with pytest.raises(TypeError, match="key parts"):
        keyed_generator("general", None)  # type: ignore[arg-type]


def test_records_store_their_start_kind_and_the_report_groups_by_it(done, tmp_path):
    for r in done.records:
        pose, direction, kind = start_for(r["scenario"], r["seed"], r["cu_robot"])
        assert (r["start_kind"], r["direction"]) == (kind, direction)
        assert r["start"] == [round(v, 6) for v in pose]
    kinds = [r["start_kind"] for r in done.records]
    assert "backward" in kinds
    text = write_report(done.records, tmp_path, done.header).summary.read_text()
    section = text[text.index("## By start kind") :]
    for kind in set(kinds):
        assert f"| ConventionalFollower | {kind} | {kinds.count(kind)} |" in section
    assert "independent start" in text


# ---------------------------------------------------------------------- your agent
class _Crawler(ConventionalFollower):
    """A caller's agent: the conventional follower at a tenth of its speed (0.1 unit/s)."""

    def __init__(self, env):
        super().__init__(env, V=0.1)


def test_your_agent_runs_beside_the_shipped_ones_on_the_same_episodes(done, tmp_path):
    res = run(TINY, tmp_path, workers=1, progress=False, agents={"Crawler": _Crawler})
    assert res.header["config"]["agents"] == ["ConventionalFollower", "Crawler"]
    assert res.ran == 2 * TINY.n_episodes and not res.errors
    mine = {_key(r)._replace(agent="ConventionalFollower"): r for r in res.records if r["agent"] == "Crawler"}
    theirs = {_key(r): r for r in res.records if r["agent"] == "ConventionalFollower"}
    assert mine.keys() == theirs.keys()
    for key, r in mine.items():
        assert (r["start"], r["direction"], r["start_kind"]) == (
            theirs[key]["start"],
            theirs[key]["direction"],
            theirs[key]["start_kind"],
        )
    assert any(mine[k]["path_length"] != theirs[k]["path_length"] for k in mine)
    assert res.header["fingerprint"] != done.header["fingerprint"]
    again = run(TINY, tmp_path, workers=1, progress=False, agents={"Crawler": _Crawler})
    assert (again.ran, again.skipped) == (0, 2 * TINY.n_episodes)


def test_your_agent_is_checked(tmp_path):
    with pytest.raises(ValueError, match="name of a shipped agent"):
        run(TINY, tmp_path, workers=1, progress=False, agents={"RobustFollower": _Crawler})
    with pytest.raises(TypeError, match=r"agents\['Mine'\] must be a callable"):
        run(TINY, tmp_path, workers=1, progress=False, agents={"Mine": 3})  # type: ignore[dict-item]
    with pytest.raises(ValueError, match="does not pickle"):
        run(TINY, tmp_path, workers=2, progress=False, agents={"Mine": lambda env: _Crawler(env)})
    assert not (tmp_path / RESULTS_NAME).exists()


# ---------------------------------------------------------------------- the command
def test_cli_refuses_a_damaged_file_repairs_it_and_refuses_a_held_folder(tmp_path, capsys):
    argv = ["bench", "--out", str(tmp_path), "--agents", "ConventionalFollower", "--scenarios", "straight"]
    argv += ["--seeds", "1", "--workers", "1"]
    assert main(argv) == 0
    path = tmp_path / RESULTS_NAME
    lines = path.read_text().splitlines(keepends=True)
    path.write_text("".join([*lines, "{}\n", lines[1]]))
    capsys.readouterr()
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert err.startswith("cuf-gym: error: ") and err.count("\n") == 1
    assert f"{path}: line 5: missing fields" in err and "--repair" in err
    assert main([*argv, "--repair"]) == 0
    out = capsys.readouterr().out
    assert "repair dropped 2 lines" in out and "0 episodes run, 3 already" in out
    assert len(read_results(path)[1]) == 3
    with FileLock(str(tmp_path / LOCK_NAME)):
        assert main(argv) == 2
    err = capsys.readouterr().err
    assert str(tmp_path) in err and LOCK_NAME in err and err.count("\n") == 1
