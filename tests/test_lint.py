"""The code base stays ruff-clean (ruff comes with the test extra)."""

from __future__ import annotations

import shutil
import subprocess

import pytest

from hiercpg import ROOT_DIR


def test_ruff_check_passes() -> None:
    ruff = shutil.which("ruff")
    if ruff is None:
        pytest.fail("ruff is not installed; install the test extra: pip install -e '.[test]'")
    result = subprocess.run([ruff, "check", str(ROOT_DIR)], capture_output=True, text=True)
    assert result.returncode == 0, result.stdout[-3000:]
