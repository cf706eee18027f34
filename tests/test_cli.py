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


@pytest.mark.parametrize("name", ["x.txt", "x", "figure.PNG.bak"])
def test_demo_rejects_non_image_suffix(tmp_path, capsys, name):
    out = tmp_path / name
    assert main(["demo", "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "Traceback" not in err
    assert err.startswith(f"cuf-gym: error: --out {str(out)!r}: not an image suffix")
    assert ".png" in err and ".pdf" in err and ".svg" in err
    assert not out.exists()


def test_demo_rejects_folder_and_unwritable_place(tmp_path, capsys):
    folder = tmp_path / "figs.png"
    folder.mkdir()
    assert main(["demo", "--out", str(folder)]) == 2
    assert f"--out {str(folder)!r} is a folder" in capsys.readouterr().err
    blocker = tmp_path / "file"
    blocker.write_text("")
    out = blocker / "demo.png"
    assert main(["demo", "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert err.startswith(f"cuf-gym: error: --out {str(out)!r}: cannot create its folder")
    assert err.count("\n") == 1


def test_demo_image_suffix_is_case_insensitive(tmp_path):
    out = tmp_path / "demo.PNG"
    assert main(["demo", "--poses", "0", "--out", str(out)]) == 0
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
