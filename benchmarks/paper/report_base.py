"""The pieces of the reproduction report (:mod:`benchmarks.paper.report`): the JSON sources
it reads, one comparison row, the tolerance tests and the number formatting.

A row compares one number (or one figure) the seed reports with the project's value read
from a JSON file some benchmark wrote. Its verdict is one of :data:`VERDICTS`:

* ``matches``: measured, within the row's stated tolerance;
* ``differs``: measured, outside it;
* ``not reproduced``: the project runs the experiment but what the seed reports does not
  happen (no run reaches the end, so there is no arrival time to compare);
* ``not measured``: the project has no such number (or its JSON file is missing: the row
  says which file and the command that writes it).

Nothing here runs a benchmark; a missing file or entry becomes a ``not measured`` row.
"""

from __future__ import annotations

import json
import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parents[2]
MATCH, DIFF, NOT_REPRODUCED, NOT_MEASURED = "matches", "differs", "not reproduced", "not measured"
VERDICTS = (MATCH, DIFF, NOT_REPRODUCED, NOT_MEASURED)
#: Row kinds: a number of the seed, a run time of the seed (hours on a 2004 PC), a figure.
KINDS = ("number", "timing", "figure")


@dataclass(frozen=True)
class SourceSpec:
    """One JSON input: where it lies and which command writes it.

    :param key: short name used by the rows.
    :param folder: ``"results"``, ``"figures"`` or ``"scenarios"`` (the three input folders).
    :param filename: file name inside the folder.
    :param command: the command that writes it (run from the repository root).
    :param what: what it holds, in a few words.
    """

    key: str
    folder: str
    filename: str
    command: str
    what: str


SOURCES = (
    SourceSpec(
        "follower",
        "results",
        "paper_follower.json",
        "python -m benchmarks.paper.follower",
        "ch. 6: §6.1 cases and §6.3 sims 1-5, three followers over 5 noise seeds",
    ),
    SourceSpec(
        "diagnosis",
        "results",
        "seed_diagnosis.json",
        "python -m benchmarks.paper.seed_diagnosis",
        "why the seed's algorithm alone collides in §6.3 sims 2-5: one change at a time "
        "(docs/seed_diagnosis.md)",
    ),
    SourceSpec(
        "planners",
        "results",
        "planners.json",
        "python -m benchmarks.paper.planners",
        "Table 5.1, Figs. 4.7-4.8 and 5.5-5.6: CCUF and LCUF on passage90 (and general)",
    ),
    SourceSpec(
        "readoff",
        "results",
        "readoff.json",
        "python -m benchmarks.paper.readoff",
        "Figs. 4.5-4.8: CCUF with the seed's control sets, safe speed and tolerable CU read-off",
    ),
    SourceSpec(
        "field",
        "figures",
        "field_figures.json",
        "python -m benchmarks.paper.field_figures",
        "Figs. 5.3, 5.4, 5.9, 6.7: the estimated LCU field",
    ),
    SourceSpec(
        "from_goal",
        "results",
        "planners_from_goal.json",
        "python -m benchmarks.planners_from_goal",
        "CCUF / LCUF / OMPL from start and goal alone on passage90, general, 20 corridors",
    ),
    SourceSpec(
        "templates",
        "results",
        "perf_templates.json",
        "python -m benchmarks.perf_templates",
        "template build time and field accuracy on random configurations, per robot",
    ),
    SourceSpec(
        "accuracy",
        "results",
        "field_accuracy.json",
        "python -m benchmarks.field_accuracy",
        "field accuracy along general's path and on random configurations (default robot)",
    ),
    SourceSpec(
        "perf_field",
        "results",
        "perf_field.json",
        "python -m benchmarks.perf_field",
        "speed of the estimated field and its speed-up over the exact LCU",
    ),
    SourceSpec(
        "general",
        "scenarios",
        "general.json",
        "python -m cuf_gym.scenarios.build_data",
        "the reconstructed `general` workspace (shipped scenario file)",
    ),
    SourceSpec(
        "polynomial",
        "scenarios",
        "polynomial.json",
        "python -m cuf_gym.scenarios.build_data",
        "the §6.1 polynomial path (shipped scenario file)",
    ),
    SourceSpec(
        "passage90",
        "scenarios",
        "passage90.json",
        "python -m cuf_gym.scenarios.build_data",
        "the 90-degree passage of ch. 3-5 (shipped scenario file)",
    ),
)


@dataclass
class Source:
    """A loaded :class:`SourceSpec`: ``data`` is ``None`` unless ``status == "ok"``."""

    spec: SourceSpec
    path: Path
    data: dict[str, Any] | None
    status: str
    written: str

    @property
    def recorded_command(self) -> str | None:
        """The command line the file itself records, where it does."""
        cmd = (self.data or {}).get("command")
        return cmd.strip() if isinstance(cmd, str) else None


def load_sources(folders: dict[str, Path]) -> dict[str, Source]:
    """Read every :data:`SOURCES` file from ``folders[spec.folder]``; never raises."""
    out = {}
    for spec in SOURCES:
        path = folders[spec.folder] / spec.filename
        data, status, written = None, "missing", "-"
        if path.is_file():
            written = datetime.fromtimestamp(path.stat().st_mtime, UTC).strftime("%Y-%m-%d %H:%M UTC")
            try:
                loaded = json.loads(path.read_text())
            except (OSError, ValueError) as exc:
                status = f"unreadable ({type(exc).__name__})"
            else:
                if isinstance(loaded, dict):
                    data, status = loaded, "ok"
                else:
                    status = "unreadable (not a JSON object)"
        out[spec.key] = Source(spec, path, data, status, written)
    return out


@dataclass
class Row:
    """One comparison: the seed's value, the project's, the tolerance and the verdict.

    :param section: heading the row is listed under.
    :param item: the quantity, in words (with the seed's figure or equation).
    :param seed: the seed's value or claim, as the seed states it.
    :param ours: the project's value, or a ``not measured`` explanation.
    :param tolerance: the test the verdict applies.
    :param verdict: one of :data:`VERDICTS`.
    :param sources: keys of the :data:`SOURCES` the value comes from.
    :param note: why it differs, what was chosen, where it comes from.
    :param kind: one of :data:`KINDS`.
    :param key: a name other rows (figures) refer to.
    :param images: file names of the project's figures (figure rows), in the figure folder.
    :param based_on: keys of the rows a figure row's verdict summarizes.
    :param chapter: the seed's chapter number (``"4"``, ``"5"``, ``"6"``).
    """

    section: str
    item: str
    seed: str
    ours: str
    tolerance: str
    verdict: str
    sources: tuple[str, ...] = ()
    note: str = ""
    kind: str = "number"
    key: str | None = None
    images: tuple[str, ...] = ()
    based_on: tuple[str, ...] = ()
    chapter: str = ""
    id: str = field(default="", compare=False)

    def __post_init__(self) -> None:
        if self.verdict not in VERDICTS:
            raise ValueError(f"verdict must be one of {VERDICTS}, got {self.verdict!r}")
        if self.kind not in KINDS:
            raise ValueError(f"kind must be one of {KINDS}, got {self.kind!r}")


#: A measurement: returns ``(ours, verdict)`` or ``(ours, verdict, note)``.
Measure = Callable[..., tuple[str, str] | tuple[str, str, str]]
#: Errors that mean "the JSON lacks this entry" (an older or partial file, or code not importable).
ENTRY_ERRORS = (KeyError, TypeError, IndexError, ValueError, ZeroDivisionError, AttributeError, ImportError)


class Builder:
    """Collects rows; :meth:`measure` reads the named sources and turns a missing file or
    entry into a ``not measured`` row instead of an exception."""

    def __init__(self, sources: dict[str, Source]):
        self.sources = sources
        self.rows: list[Row] = []
        self.chapter = ""
        self.section = ""

    def data(self, key: str) -> dict[str, Any] | None:
        """The loaded JSON of source ``key`` (``None`` if missing or unreadable)."""
        return self.sources[key].data

    def add(self, row: Row) -> Row:
        row.chapter = row.chapter or self.chapter
        self.rows.append(row)
        return row

    def evaluate(self, sources: Sequence[str], fn: Measure) -> tuple[str, str, str]:
        """``(ours, verdict, note)`` of ``fn(*data)``, ``data`` the JSON of each of
        ``sources``; a missing file or entry gives a ``not measured`` result naming it."""
        missing = [k for k in sources if self.data(k) is None]
        if missing:
            src = self.sources[missing[0]]
            why = "file missing" if src.status == "missing" else src.status
            return (
                f"not measured: `{display_path(src.path)}` {why} (run `{src.spec.command}`)",
                NOT_MEASURED,
                "",
            )
        try:
            result = fn(*(self.data(k) for k in sources))
        except ENTRY_ERRORS as exc:
            names = ", ".join(f"`{self.sources[k].spec.filename}`" for k in sources) or "the code"
            return f"not measured: {names} lacks the entry ({type(exc).__name__}: {exc})", NOT_MEASURED, ""
        return result[0], result[1], (result[2] if len(result) > 2 else "")  # type: ignore[misc]

    def measure(
        self,
        item: str,
        seed: str,
        sources: Sequence[str],
        tolerance: str,
        fn: Measure,
        *,
        kind: str = "number",
        key: str | None = None,
        note: str = "",
    ) -> Row:
        """Add the row ``fn`` measures (see :meth:`evaluate`)."""
        ours, v, extra = self.evaluate(sources, fn)
        note = "; ".join(t for t in (note, extra) if t)
        return self.add(Row(self.section, item, seed, ours, tolerance, v, tuple(sources), note, kind, key))

    def unmeasured(
        self, item: str, seed: str, why: str, *, kind: str = "number", key: str | None = None
    ) -> Row:
        """A seed number the project does not measure."""
        return self.add(Row(self.section, item, seed, "not measured", "-", NOT_MEASURED, (), why, kind, key))

    def figure(
        self, item: str, seed: str, images: Sequence[str], based_on: Sequence[str] = (), note: str = ""
    ) -> Row:
        """A seed figure beside the project's ``images`` (file names in the figure folder);
        text and verdict come from the rows ``based_on`` in :func:`resolve_figures`."""
        return self.add(
            Row(
                self.section,
                item,
                seed,
                "",
                "",
                NOT_MEASURED,
                (),
                note,
                "figure",
                images=tuple(images),
                based_on=tuple(based_on),
            )
        )


def resolve_figures(rows: list[Row], figure_dir: Path) -> None:
    """Give each figure row its text and verdict. ``images`` are file names in
    ``figure_dir``, linked by their path relative to the repository (named, not linked,
    when ``figure_dir`` lies outside it). The verdict is ``not measured`` without a
    project figure or rows to judge it by, else the worst verdict of the rows
    ``based_on``: ``not reproduced`` before ``differs`` before ``matches``; ``not
    measured`` rows count only when all are."""
    by_key = {r.key: r for r in rows if r.key}
    for r in rows:
        if r.kind != "figure":
            continue
        present = [n for n in r.images if (figure_dir / n).is_file()]
        absent = [n for n in r.images if n not in present]
        linked = [by_key[k] for k in r.based_on if k in by_key]
        parts = [image_link(figure_dir / n) for n in present]
        if absent:
            parts.append("missing figure file: " + ", ".join(f"`{n}`" for n in absent))
        if not r.images:
            parts.append("no figure in the project")
        r.ours = "<br>".join(parts)
        verdicts = {x.verdict for x in linked} - {NOT_MEASURED}
        r.tolerance = ("worst verdict of rows " + ", ".join(x.id for x in linked)) if linked else "-"
        if not present or not verdicts:
            r.verdict = NOT_MEASURED
        else:
            r.verdict = next(v for v in (NOT_REPRODUCED, DIFF, MATCH) if v in verdicts)


def image_link(path: Path) -> str:
    """A Markdown image of ``path`` by its repository-relative path, or its name in
    backticks where it lies outside the repository (nothing links outside it)."""
    try:
        rel = path.resolve().relative_to(ROOT).as_posix()
    except ValueError:
        return f"`{path.name}`"
    return f"![{path.stem}]({rel})"


def display_path(path: Path) -> str:
    """``path`` relative to the repository root where it lies inside it, else its name."""
    try:
        return path.resolve().relative_to(ROOT).as_posix()
    except ValueError:
        return path.name


# ---------------------------------------------------------------------- tolerance tests
def within_factor(ours: float, seed: float, factor: float = 1.5) -> bool:
    """``seed / factor <= ours <= seed * factor`` (times)."""
    return seed / factor <= ours <= seed * factor


def within_fraction(ours: float, seed: float, frac: float = 0.25) -> bool:
    """``|ours - seed| <= frac |seed|``."""
    return abs(ours - seed) <= frac * abs(seed)


def within_count(ours: float, seed: float, delta: float = 2) -> bool:
    """``|ours - seed| <= delta`` (counts)."""
    return abs(ours - seed) <= delta


def widened(lo: float, hi: float, frac: float = 0.25) -> tuple[float, float]:
    """The seed's range ``[lo, hi]`` grown on both sides by ``frac`` of its largest magnitude."""
    m = frac * max(abs(lo), abs(hi))
    return lo - m, hi + m


def inside(r: Sequence[float], lo: float, hi: float) -> bool:
    """The range ``r = (a, b)`` lies in ``[lo, hi]``."""
    return lo - 1e-12 <= r[0] and r[1] <= hi + 1e-12


def verdict(ok: bool) -> str:
    return MATCH if ok else DIFF


def majority(k: int, n: int) -> bool:
    """At least half of ``n`` noise seeds (the median seed) pass: ``k >= ceil(n / 2)``."""
    return n > 0 and k >= math.ceil(n / 2)


# ---------------------------------------------------------------------- formatting
def num(x: float | None, digits: int = 3) -> str:
    """``x`` to ``digits`` significant digits, no exponent for ordinary sizes."""
    if x is None:
        return "-"
    x = float(x)
    if math.isinf(x):
        return "never"
    if math.isnan(x):
        return "nan"
    if x == 0:
        return "0"
    mag = math.floor(math.log10(abs(x)))
    text = f"{x:.{max(0, digits - 1 - mag)}f}"
    return text.rstrip("0").rstrip(".") if "." in text else text


def span(a: float, b: float, digits: int = 3) -> str:
    """``"a-b"``, or ``"a"`` when both print the same."""
    lo, hi = num(a, digits), num(b, digits)
    return lo if lo == hi else f"{lo}-{hi}"


def interval(r: Sequence[float] | None, digits: int = 3) -> str:
    return "-" if r is None else f"[{num(r[0], digits)}, {num(r[1], digits)}]"


def median(values: Sequence[float]) -> float:
    """Median (``inf`` entries allowed: a censored time)."""
    s = sorted(values)
    n = len(s)
    if n == 0:
        raise ValueError("median of no values")
    return s[n // 2] if n % 2 else 0.5 * (s[n // 2 - 1] + s[n // 2])


def duration(seconds: float) -> str:
    """Seconds as ``"3.5 s"``, ``"2.1 min"`` or ``"6.44 h"``."""
    if seconds >= 3600:
        return f"{num(seconds / 3600)} h"
    if seconds >= 120:
        return f"{num(seconds / 60)} min"
    return f"{num(seconds)} s"
