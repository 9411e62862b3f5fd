"""Static checks the suite runs: mypy (the pyproject's configuration: ``components`` and
``cosim``, ``ignore_missing_imports`` only for the packages that ship no types) reports no
error, and ruff finds nothing."""

from __future__ import annotations

import subprocess
import sys

import pytest
from conftest import REPO


@pytest.mark.slow
def test_mypy_reports_no_error():
    p = subprocess.run([sys.executable, "-m", "mypy"], cwd=REPO, capture_output=True,
                       text=True, timeout=600)
    assert p.returncode == 0 and "Success: no issues found" in p.stdout, p.stdout + p.stderr


def test_ruff_is_clean():
    p = subprocess.run([sys.executable, "-m", "ruff", "check", "components", "cosim", "tests",
                        "bench"], cwd=REPO, capture_output=True, text=True, timeout=300)
    assert p.returncode == 0, p.stdout + p.stderr
