"""The environment pages ``docs/envs/*.md``, generated from the envs' docstrings.

Run::

    python -m benchmarks.env_docs          # write the pages
    python -m benchmarks.env_docs --check  # exit 1 if a page differs from its docstring

A page is its env's class docstring (Gymnasium's sections: Description, Action Space,
Observation Space, Rewards, Starting State, Episode End, Arguments, Version History) with
reStructuredText literals and cross-references as Markdown code and the doctest as a Python block, under a
title naming the latest id.
"""

from __future__ import annotations

import argparse
import inspect
import re
import sys
from pathlib import Path

from cuf_gym.envs.base import RobotEnv
from cuf_gym.envs.navigation import NavigationEnv
from cuf_gym.envs.path_following import PathFollowingEnv

__all__ = ["PAGES", "page"]

DOCS = Path(__file__).resolve().parents[1] / "docs" / "envs"
#: page file -> (env id, env class, its module's path in the repository)
PAGES: dict[str, tuple[str, type[RobotEnv], str]] = {
    "path_following.md": ("cuf_gym/PathFollowing-v1", PathFollowingEnv, "cuf_gym/envs/path_following.py"),
    "navigation.md": ("cuf_gym/Navigation-v1", NavigationEnv, "cuf_gym/envs/navigation.py"),
}
#: A Sphinx cross-reference (``:class:`~a.b.C```, ``:attr:`X```): the name, as code.
_ROLE = re.compile(r":(?:class|func|attr|meth|mod|data|obj):`(~?)([^`]+)`")
_NOTE = (
    "*Generated from the docstring of `{cls}` (`{module}`) by `python -m benchmarks.env_docs`. "
    "Definitions: [../definitions.md](../definitions.md), the follower's equations: "
    "[../following.md](../following.md), the agents: [../agents.md](../agents.md).*"
)


def page(env_id: str, cls: type[RobotEnv], module: str) -> str:
    """The Markdown page of ``cls``."""
    text = inspect.cleandoc(cls.__doc__ or "").replace("``", "`")
    text = _ROLE.sub(lambda m: f"`{m[2].rsplit('.', 1)[-1] if m[1] else m[2]}`", text)
    lines = text.splitlines()
    out = [f"# `{env_id}`", "", _NOTE.format(cls=cls.__name__, module=module), ""]
    in_code = False
    for line in lines:
        if line.startswith(">>>") and not in_code:
            out.append("```python")
            in_code = True
        elif in_code and not line.strip():  # a blank line ends the example's last output
            out += ["", "```"]
            in_code = False
        out.append(line)
    if in_code:
        out += ["", "```"]
    return "\n".join(out).rstrip() + "\n"


def main(argv: list[str] | None = None) -> int:
    first = (__doc__ or "").split("\n\n")[0]
    parser = argparse.ArgumentParser(prog="python -m benchmarks.env_docs", description=first)
    parser.add_argument("--check", action="store_true", help="only check the pages; exit 1 if one differs")
    args = parser.parse_args(argv)
    stale = []
    for name, spec in PAGES.items():
        text, path = page(*spec), DOCS / name
        if args.check:
            if not path.is_file() or path.read_text() != text:
                stale.append(str(path))
        else:
            path.write_text(text)
            print(f"wrote {path}")
    if stale:
        print(f"out of date (run python -m benchmarks.env_docs): {', '.join(stale)}", file=sys.stderr)
    return 1 if stale else 0


if __name__ == "__main__":
    sys.exit(main())
