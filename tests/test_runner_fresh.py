"""``run(..., fresh=True)`` starts the results file anew: every episode runs again and the
file holds each once, whatever an earlier run left in it."""

from __future__ import annotations

from agents.bench.runner import read_results, run
from tests.test_bench import TINY


def test_a_fresh_run_replaces_a_partial_file(tmp_path):
    first = run(TINY, tmp_path, workers=1, progress=False)
    lines = first.path.read_text().splitlines(keepends=True)
    first.path.write_text(lines[0] + lines[1])  # the header and one episode
    again = run(TINY, tmp_path, workers=1, fresh=True, progress=False)
    assert (again.ran, again.skipped) == (TINY.n_episodes, 0) and not again.errors
    assert len(read_results(again.path)[1]) == TINY.n_episodes
