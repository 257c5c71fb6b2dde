"""Lint of this package: flake8 rules at 99 columns, pep257 docstrings (ruff.toml)."""

from pathlib import Path

from roboturb_msgs_py.lint import lint


def test_lint_finds_nothing():
    code, findings = lint(Path(__file__).resolve().parents[1])
    assert code == 0, findings
