"""Shared fixtures: a small, quickly planned scenario and a writer for scenario files."""

from __future__ import annotations

import copy
from pathlib import Path

import pytest
import yaml

#: A 0.4 m horizontal stroke in painter6's reachable plane; plans in a few milliseconds.
STROKE = {
    "robot": "painter6",
    "seed_q_deg": [0, 30, 0, -40, 60, -40],
    "limits": {"speed": 1.0, "joint_acceleration_deg": 540},
    "sample_time": 0.004,
    "output_dt": 0.004,
    "path": {
        "waypoints": [
            {"xyz": [2.0, 0.0, 1.1], "rpy_deg": [0, 90, 0]},
            {"xyz": [2.0, 0.4, 1.1], "rpy_deg": [0, 90, 0]},
        ]
    },
}

DATA = Path(__file__).parent / "data"
PAPER = Path(__file__).parents[1] / "scenarios" / "paper_experiment.yaml"


@pytest.fixture
def stroke_scenario() -> dict:
    """A fresh copy of :data:`STROKE`, free to modify."""
    return copy.deepcopy(STROKE)


@pytest.fixture
def write_scenario(tmp_path):
    """``write_scenario(data_or_text, name="scenario.yaml") -> Path`` in ``tmp_path``."""

    def write(content, name: str = "scenario.yaml") -> Path:
        path = tmp_path / name
        text = content if isinstance(content, str) else yaml.safe_dump(content, sort_keys=False)
        path.write_text(text)
        return path

    return write
