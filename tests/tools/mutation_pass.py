"""A small mutation pass: plausible one-line bugs in the collision kernels, the env step, the
command check, the safety shield and the bench runner's resume, each run against the tests
that should notice it (docs/testing.md).

Each mutant replaces one exact text (found once) in one file of a **copy** of the repository,
runs its tests (``pytest -x``, the older tests first) and restores the file. A mutant is
*killed* when a test fails and *survives* when all pass; a run past the timeout is reported
as such, neither killed nor survived. The unmutated tree must pass every test set first
(that run also compiles the kernels, so it gets three times the timeout).

Usage (from the repository root; never on the working checkout)::

    git worktree add --detach /tmp/mut HEAD
    python tests/tools/mutation_pass.py /tmp/mut [--only NAME ...] [--json out.json]
    git worktree remove --force /tmp/mut

A mutation of a module that compiles with Numba changes the kernels' cache stamp
(:mod:`cuf_gym._jit`), so its run, and the next one, recompile the kernels they call.
"""

from __future__ import annotations

import argparse
import json
import re
import subprocess
import sys
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

#: The tests of each part (older tests first, so that the first failure tells whether
#: they notice the mutant). Each runs in well under a minute once the kernels are compiled.
SIMULATION = (
    "tests/test_envs.py::test_substeps_catch_tunnelling",
    "tests/test_envs.py::test_simulation_collides_exactly_when_the_swept_arc_touches",
    "tests/test_envs.py::test_near_miss_is_a_cost_not_a_collision",
    "tests/test_step_fast_paths.py::test_carried_far_budget_changes_no_step",
    "tests/test_step_fast_paths.py::test_body_follows_the_pose_when_read",
    "tests/test_replay.py::test_env_replay",
    "tests/test_collision_grazes.py",
)
ENV = (
    "tests/test_envs.py::test_near_miss_is_a_cost_not_a_collision",
    "tests/test_envs.py::test_success_at_path_end_and_time_limit",
    "tests/test_envs.py::test_wheel_noise_stays_inside_its_bounds",
    "tests/test_replay.py::test_env_replay",
)
KERNELS = (
    "tests/test_collision.py",
    "tests/test_collision_grazes.py",
)
CHECK = (
    "tests/test_command_kernels.py",
    "tests/test_robust_follower.py::test_accepted_commands_and_their_braking_are_exactly_free",
    "tests/test_robust_follower.py::test_command_check_matches_its_reference",
    "tests/test_robot.py::test_error_hull_contains_the_robot_at_every_nearby_pose",
    "tests/test_shield.py",
    "tests/test_command_box.py",
    "tests/test_command_check_bounds.py",
    "tests/test_shield_braking.py",
)
BENCH = (
    "tests/test_bench.py",
    "tests/test_bench_results.py",
    "tests/test_runner_fresh.py",
    "-k",
    "resum or fresh or mismatched",
)


@dataclass(frozen=True)
class Mutant:
    """One plausible bug: ``old`` replaced by ``new`` in ``path`` (relative to the tree)."""

    name: str
    path: str
    old: str
    new: str
    tests: tuple[str, ...]


def _mutants(path: str, tests: tuple[str, ...], *rows: tuple[str, str, str]) -> tuple[Mutant, ...]:
    """The mutants ``(name, old, new)`` of one file, run against ``tests``."""
    return tuple(Mutant(name, path, old, new, tests) for name, old, new in rows)


MUTANTS = (
    *_mutants(
        "cuf_gym/envs/simulation.py",  # the substep rule, the far-motion budget, the contact
        SIMULATION,
        ("exact test only at a near end pose", "if (near or near_p) and _kernels", "if near and _kernels"),
        ("substeps twice as long", "T / (2.0 * radius)) + 1", "T / (4.0 * radius)) + 1"),
        ("carried budget not spent", "self._far = far - speed * T", "self._far = far"),
        ("budget spent without the turn", "far -= (abs(v) + abs(w) * l_c) * dt", "far -= abs(v) * dt"),
        ("budget without the capsule radius", "th0) - self.radius - _FAR_MARGIN", "th0) - _FAR_MARGIN"),
        ("contact pose before the contact", "arc_step(x, y, th, v, w, hi)", "arc_step(x, y, th, v, w, lo)"),
        ("clearance of the last near pose", "gap = min(gap, float(", "gap = (float("),
    ),
    *_mutants(
        "cuf_gym/envs/base.py",  # the env step
        ENV,
        ("one draw for both wheels", "cu * (2.0 * draws[1] - 1.0)", "cu * (2.0 * draws[0] - 1.0)"),
        ("time limit one period late", "t >= self._time_limit - 1e-9", "t > self._time_limit + 1e-9"),
        ("near miss also on a collision", 'near_miss"] = (not collided) and near', 'near_miss"] = near'),
    ),
    *_mutants(
        "cuf_gym/geometry/_kernels.py",  # the exact swept test
        KERNELS,
        ("arc test skips the wall's end B", "intersect(cx, cy, bx, by,", "intersect(cx, cy, ax, ay,"),
        ("straight test moves the wall forward", "(ax, ay, ax - dx, ay - dy,", "(ax, ay, ax + dx, ay + dy,"),
        ("broad phase without the robot's radius", "<= lc + reach + GAP_SLACK:\n", "<= reach + GAP_SLACK:\n"),
        ("point speed in the wrong frame", "vy = s + w * (poly[i, 0] - x)", "vy = s + w * poly[i, 0]"),
    ),
    *_mutants(
        "cuf_gym/geometry/_kernels.py",  # the braking check's error hull
        CHECK,
        ("error hull without the heading", "g = e_p + r * e_th", "g = e_p"),
    ),
    *_mutants(
        "cuf_gym/_command_kernels.py",  # the command check's kernels
        CHECK,
        (
            "half the first period's box",
            "r = vr + a * abs(vr) * u\n        lft = vl + b * abs(vl) * u",
            "r = vr + a * abs(vr) * 0.5 * u\n        lft = vl + b * abs(vl) * 0.5 * u",
        ),
        ("half the braking heading growth", "abs(vl)) * T / B", "abs(vl)) * T / (2.0 * B)"),
        ("early exit on one period's reach", "seq[4, k] = seq[4, k + 1] + (v_b", "seq[4, k] = (v_b"),
        ("half the sagitta bound", "travel * sweep / 8.0 +", "travel * sweep / 16.0 +"),
    ),
    *_mutants(
        "cuf_gym/command_check.py",
        CHECK,
        ("half the check's cu_robot", "cu_robot = float(cu_robot)", "cu_robot = 0.5 * float(cu_robot)"),
        ("braking one period short", "robot.w_max, 1\n", "robot.w_max, 0\n"),
        ("no wall margin in the first period", "return margin + self.wall_margin", "return margin"),
    ),
    *_mutants(
        "cuf_gym/wrappers/safety_shield.py",
        CHECK,
        (
            "slower targets without the acceleration limits",
            "check.is_safe(q, *self._command(f * v, f * w), margin)",
            "check.is_safe(q, f * v, f * w, margin)",
        ),
        (
            "braking never flagged unverified",
            "(0.0, 0.0), not check.is_safe(q, *self._command(0.0, 0.0), margin)",
            "(0.0, 0.0), False",
        ),
        ("a verified action replaced by a copy", "if change <= _SAME:", "if change < 0.0:"),
    ),
    *_mutants(
        "agents/bench/runner.py",  # the resume
        BENCH,
        (
            "resume by position",
            "todo = [k for k in episode_keys(config) if k not in done]",
            "todo = list(episode_keys(config))[len(done):]",
        ),
        ("fresh ignored", "if not path.exists() or fresh:", "if not path.exists():"),
        ("resumed records dropped", "RunResult(path, header, records, 0,", "RunResult(path, header, [], 0,"),
    ),
)


def run_tests(tree: Path, tests: tuple[str, ...], timeout: float) -> tuple[str, str, float]:
    """``(verdict, first failure or '', seconds)`` of ``pytest -x`` on ``tests`` in ``tree``:
    ``"pass"``, ``"fail"``, or ``"timeout"`` past ``timeout`` [s]."""
    t0 = time.perf_counter()
    cmd = [sys.executable, "-m", "pytest", "-x", "-q", "-p", "no:cacheprovider", *tests]
    try:
        out = subprocess.run(cmd, cwd=tree, capture_output=True, text=True, timeout=timeout)
    except subprocess.TimeoutExpired:
        return "timeout", "", time.perf_counter() - t0
    failed = re.findall(r"^(?:FAILED|ERROR) (\S+)", out.stdout, flags=re.MULTILINE)
    first = failed[0] if failed else ("" if out.returncode == 0 else f"exit {out.returncode}")
    return ("pass" if out.returncode == 0 else "fail"), first, time.perf_counter() - t0


def apply(tree: Path, mutant: Mutant) -> str:
    """Write the mutant into ``tree``; returns the original text. ``ValueError`` unless
    ``mutant.old`` occurs exactly once."""
    path = tree / mutant.path
    text = path.read_text()
    if text.count(mutant.old) != 1:
        found = text.count(mutant.old)
        raise ValueError(f"{mutant.name!r}: {mutant.old!r} occurs {found} times in {mutant.path}, not once")
    path.write_text(text.replace(mutant.old, mutant.new))
    return text


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("tree", type=Path, help="a copy of the repository (a git worktree)")
    parser.add_argument("--only", nargs="+", default=None, help="names of the mutants to run")
    parser.add_argument("--timeout", type=float, default=900.0, help="seconds per test run")
    parser.add_argument("--json", type=Path, default=None, help="write the outcomes to this file")
    args = parser.parse_args(argv)
    tree = args.tree.resolve()
    if tree == Path(__file__).resolve().parents[2]:
        parser.error("tree is this checkout: mutate a copy (git worktree add --detach /tmp/mut HEAD)")
    dirty = subprocess.run(["git", "status", "--porcelain", "--untracked-files=no"], cwd=tree,
                           capture_output=True, text=True, check=True).stdout  # fmt: skip
    if dirty:
        parser.error(f"{tree} has uncommitted changes: use a fresh worktree")
    mutants = [m for m in MUTANTS if args.only is None or m.name in args.only]
    for tests in dict.fromkeys(m.tests for m in mutants):  # the unmutated tree passes
        verdict, first, seconds = run_tests(tree, tests, 3.0 * args.timeout)
        print(f"baseline {verdict:8} {seconds:6.0f} s  {' '.join(tests)}", flush=True)
        if verdict != "pass":
            print(f"the unmutated tree does not pass ({verdict} {first}): fix that first", file=sys.stderr)
            return 1
    outcomes: list[dict[str, Any]] = []
    names = {"fail": "killed", "pass": "SURVIVED", "timeout": "timeout"}
    for mutant in mutants:
        original = apply(tree, mutant)
        try:
            verdict, first, seconds = run_tests(tree, mutant.tests, args.timeout)
        finally:
            (tree / mutant.path).write_text(original)
        outcomes.append({"name": mutant.name, "path": mutant.path, "outcome": names[verdict], "by": first,
                         "seconds": round(seconds, 1)})  # fmt: skip
        print(f"{names[verdict]:8} {seconds:6.0f} s  {mutant.name}  {first}", flush=True)
    counts = {name: sum(o["outcome"] == name for o in outcomes) for name in names.values()}
    decided = counts["killed"] + counts["SURVIVED"]
    print(f"killed {counts['killed']} of {decided} decided mutants ({counts['timeout']} timed out)")
    if args.json is not None:
        args.json.write_text(json.dumps(outcomes, indent=1) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
