"""Fixtures of the cell tests: painter6 loaded with pinocchio alone."""

from __future__ import annotations

from pathlib import Path

import pinocchio as pin
import pytest

from sprayplan.cell import Cell, Obstacle

from .cellkit import painter6_urdf


@pytest.fixture(scope="session")
def urdf() -> Path:
    return painter6_urdf()


@pytest.fixture(scope="session")
def model(urdf: Path) -> pin.Model:
    return pin.buildModelFromUrdf(str(urdf))


@pytest.fixture(scope="session")
def pillar_cell() -> Cell:
    return Cell(
        clearance=0.02,
        floor=0.0,
        obstacles=(Obstacle.box("pillar", [1.5, 0.0, 1.2], [0.2, 0.2, 2.4]),),
    )
