"""The ``cuf-gym`` command line: ``demo`` writes a figure, ``--help`` works, user errors
exit cleanly (status 2, a one-line message, no traceback)."""

from __future__ import annotations

import pytest

from cuf_gym.cli import build_parser, main


def test_demo_writes_png(tmp_path, capsys):
    out = tmp_path / "sub" / "demo.png"
    assert main(["demo", "--out", str(out)]) == 0
    assert out.is_file() and out.stat().st_size > 10_000
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    text = capsys.readouterr().out
    assert "exact LCU: min" in text and "median" in text and str(out) in text


@pytest.mark.parametrize("argv", [["--help"], ["demo", "--help"]])
def test_help(argv, capsys):
    with pytest.raises(SystemExit) as exc:
        main(argv)
    assert exc.value.code == 0
    assert "usage: cuf-gym" in capsys.readouterr().out


def test_help_lists_demo():
    assert "demo" in build_parser().format_help()


def test_no_command_is_usage_error(capsys):
    with pytest.raises(SystemExit) as exc:
        main([])
    assert exc.value.code == 2
    assert "usage" in capsys.readouterr().err


def test_unknown_scenario_clean_error(tmp_path, capsys):
    out = tmp_path / "x.png"
    assert main(["demo", "--scenario", "no_such_scenario", "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert err.startswith("cuf-gym: error: unknown scenario 'no_such_scenario'")
    assert "general" in err and "Traceback" not in err
    assert not out.exists()
