"""The code base stays ruff-clean (ruff comes with the test extra)."""

from __future__ import annotations

import importlib.util
import subprocess
import sys

import pytest

from hiercpg import ROOT_DIR


def test_ruff_check_passes() -> None:
    if importlib.util.find_spec("ruff") is None:
        pytest.fail("ruff is not installed; install the test extra: pip install -e '.[test]'")
    # The running interpreter's ruff, so the test works in a venv that is not activated.
    result = subprocess.run([sys.executable, "-m", "ruff", "check", str(ROOT_DIR)], capture_output=True, text=True)
    assert result.returncode == 0, result.stdout[-3000:]
