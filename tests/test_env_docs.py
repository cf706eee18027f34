"""The environment pages are the envs' docstrings."""

from benchmarks.env_docs import DOCS, PAGES, main, page


def test_env_pages_are_up_to_date():
    assert main(["--check"]) == 0, "docs/envs is out of date: run python -m benchmarks.env_docs"


def test_a_page_has_the_latest_id_the_sections_and_the_doctest_as_code():
    for name, spec in PAGES.items():
        text = page(*spec)
        assert text.startswith(f"# `{spec[0]}`") and text == (DOCS / name).read_text()
        for section in ("## Action Space", "## Observation Space", "## Rewards", "## Version History"):
            assert section in text
        assert "```python\n>>> import gymnasium as gym" in text and ":class:" not in text
        assert not [line for line in text.splitlines() if "``" in line and not line.startswith("```")]
