"""Lint of this package: flake8 rules at 99 columns, pep257 docstrings (ruff.toml)."""

from pathlib import Path

from roboturb_msgs_py.lint import lint


def test_lint_finds_nothing():
    code, findings = lint(Path(__file__).resolve().parents[1])
    assert code == 0, findings


def test_a_package_without_the_workspace_rules_fails_its_lint(tmp_path):
    (tmp_path / 'pkg').mkdir()
    (tmp_path / 'pkg' / 'module.py').write_text('import os\n')      # unused: F401
    code, findings = lint(tmp_path / 'pkg')
    assert code != 0 and 'no ruff.toml' in findings
