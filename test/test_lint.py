"""The code stays ruff-clean (lint and format) and type-checks (mypy, strict on the core and the
contract package; configuration in pyproject.toml), as the project asks.
"""

import shutil
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def _ruff() -> list[str]:
    exe = shutil.which("ruff", path=str(Path(sys.executable).parent))
    assert exe, "ruff is pinned in requirements.txt and must be installed by make setup"
    return [exe]


def test_ruff_check():
    res = subprocess.run(
        [*_ruff(), "check", "src", "test", "docs", "examples"],
        cwd=ROOT,
        capture_output=True,
        text=True,
    )
    assert res.returncode == 0, res.stdout + res.stderr


def test_ruff_format():
    res = subprocess.run(
        [*_ruff(), "format", "--check", "src", "test", "docs", "examples"],
        cwd=ROOT,
        capture_output=True,
        text=True,
    )
    assert res.returncode == 0, res.stdout + res.stderr


def test_mypy():
    exe = shutil.which("mypy", path=str(Path(sys.executable).parent))
    assert exe, "mypy is pinned in requirements.txt and must be installed by make setup"
    res = subprocess.run([exe], cwd=ROOT, capture_output=True, text=True, timeout=600)
    assert res.returncode == 0, res.stdout + res.stderr
