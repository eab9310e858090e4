"""Helpers of the cell tests: painter6 loaded with pinocchio alone."""

from __future__ import annotations

import warnings
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

from sprayplan.cell import BUILTIN_GUN_SHAPES, BUILTIN_IGNORED_PAIRS, Cell, build_collision_model

SRC = Path(__file__).resolve().parents[2] / "src" / "sprayplan"
HOME = np.radians([0.0, 10.0, 10.0, 0.0, 60.0, 0.0])


def painter6_urdf() -> Path:
    """painter6.urdf, wherever the package keeps it (robots/ or kinematics/robots/)."""
    found = sorted(SRC.rglob("painter6.urdf"))
    if not found:
        pytest.skip("painter6.urdf not found")
    return found[0]


def visual_only(urdf: Path, out_dir: Path) -> Path:
    """A copy of ``urdf`` without its ``<collision>`` elements (the visuals stand in)."""
    import re

    text = re.sub(r"\s*<collision>.*?</collision>", "", urdf.read_text(), flags=re.S)
    out = out_dir / urdf.name
    out.write_text(text)
    return out


def build(urdf: Path, model: pin.Model, cell: Cell | None = None, part=()):
    """painter6's collision model with its gun, the visual-fallback warning silenced."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", UserWarning)
        return build_collision_model(
            urdf,
            model,
            gun=BUILTIN_GUN_SHAPES["painter6"],
            cell=cell,
            part=part,
            reference_q=HOME,
            ignore_pairs=BUILTIN_IGNORED_PAIRS["painter6"],
        )
