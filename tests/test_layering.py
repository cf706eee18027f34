"""``cuf_gym`` never imports ``agents``: importing any of its modules and building its
command line leave ``agents`` unimported, its sources import ``agents`` only to hand the
``bench`` and ``train`` commands over (``agents.cli``, inside a function), and no module
names the ``agents`` folder."""

from __future__ import annotations

import ast
import subprocess
import sys
from pathlib import Path

import pytest

import cuf_gym
from cuf_gym.cli import main

PACKAGE = Path(cuf_gym.__file__).resolve().parent

_PROBE = """
import pkgutil, importlib, sys
import cuf_gym
names = [m.name for m in pkgutil.walk_packages(cuf_gym.__path__, "cuf_gym.")]
for name in names:
    importlib.import_module(name)
from cuf_gym.cli import build_parser
build_parser().parse_known_args(["bench", "--full", "--agents", "RobustFollower"])
build_parser().parse_known_args(["train", "--out", "x"])
print(len(names), sorted(m for m in sys.modules if m == "agents" or m.startswith("agents.")))
"""


def test_importing_every_module_and_the_parser_leaves_agents_unimported() -> None:
    done = subprocess.run(
        [sys.executable, "-c", _PROBE], capture_output=True, text=True, timeout=900, cwd=PACKAGE.parent
    )
    assert done.returncode == 0, done.stderr[-3000:]
    count, imported = done.stdout.strip().split(" ", 1)
    assert int(count) > 20 and imported == "[]", f"cuf_gym imported {imported}"


def _sources() -> list[Path]:
    return sorted(PACKAGE.rglob("*.py"))


def _agents_imports(tree: ast.Module) -> list[tuple[str, bool]]:
    """Each import of ``agents`` (module name, whether at module level)."""
    top = set(map(id, tree.body))
    found = []
    for node in ast.walk(tree):
        names = []
        if isinstance(node, ast.Import):
            names = [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
            names = [node.module]
        for name in names:
            if name == "agents" or name.startswith("agents."):
                found.append((name, id(node) in top))
    return found


def test_sources_import_agents_only_to_hand_over_its_commands() -> None:
    wrong = {}
    for path in _sources():
        imports = _agents_imports(ast.parse(path.read_text()))
        bad = [name for name, at_top in imports if at_top or name != "agents.cli"]
        if bad:
            wrong[str(path.relative_to(PACKAGE))] = bad
    assert wrong == {}


def _names_the_agents_folder(text: str) -> bool:
    parts = text.replace("\\", "/").strip("/").split("/")
    return text == "agents" or (len(parts) > 1 and "agents" in parts)


@pytest.mark.parametrize("path", _sources(), ids=lambda p: str(p.relative_to(PACKAGE)))
def test_no_module_hard_codes_the_agents_folder(path: Path) -> None:
    constants = [
        node.value
        for node in ast.walk(ast.parse(path.read_text()))
        if isinstance(node, ast.Constant) and isinstance(node.value, str) and "\n" not in node.value
    ]
    assert [c for c in constants if _names_the_agents_folder(c)] == []


@pytest.mark.parametrize("command, option", [("bench", "--trust-code"), ("train", "--force")])
def test_bench_and_train_help_comes_from_agents(command: str, option: str, capsys) -> None:
    with pytest.raises(SystemExit) as exc:
        main([command, "--help"])
    assert exc.value.code == 0
    text = capsys.readouterr().out
    assert text.startswith(f"usage: cuf-gym {command}") and option in text
