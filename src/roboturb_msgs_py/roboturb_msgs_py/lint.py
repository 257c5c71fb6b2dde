"""The lint run every package's test_lint.py makes (as ament_flake8 / ament_pep257 tests do):
ruff with the workspace's ruff.toml, flake8 rules at 99 columns and pep257 docstrings. No ROS.
"""

from __future__ import annotations

import shutil
import subprocess
import sys
from pathlib import Path
from typing import Optional


def workspace_config(package_dir: Path) -> Optional[Path]:
    """The workspace's ruff.toml above a package's source folder, or None."""
    for parent in Path(package_dir).resolve().parents:
        if (parent / 'ruff.toml').is_file():
            return parent / 'ruff.toml'
    return None


def lint(package_dir: Path) -> tuple[int, str]:
    """Run ruff on a package with the workspace configuration: (exit code, findings)."""
    config = workspace_config(package_dir)
    if config is None:
        # a lint without its rules would pass anything
        return 1, f'no ruff.toml above {package_dir}: the lint has no configuration'
    ruff = shutil.which('ruff')
    cmd = [ruff] if ruff else [sys.executable, '-m', 'ruff']
    r = subprocess.run([*cmd, 'check', '--config', str(config), '--no-cache', str(package_dir)],
                       capture_output=True, text=True)
    return r.returncode, r.stdout + r.stderr
