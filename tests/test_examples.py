"""The examples run as smoke tests (their own checks print; here the outputs must exist)."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

EXAMPLES = sorted((Path(__file__).resolve().parents[1] / "examples").glob("[0-9][0-9]_*.py"))


@pytest.mark.parametrize("script", EXAMPLES, ids=[p.name for p in EXAMPLES])
def test_example_runs(script, tmp_path):
    run = subprocess.run(
        [sys.executable, str(script), str(tmp_path)], capture_output=True, text=True, timeout=300
    )
    assert run.returncode == 0, run.stderr
    csvs = list(tmp_path.glob("*.csv"))
    assert csvs, "the example wrote no trajectory"
    data = np.loadtxt(csvs[0], delimiter=",", skiprows=1)
    assert np.all(np.isfinite(data)) and len(data) > 100


def test_there_are_examples():
    assert EXAMPLES
