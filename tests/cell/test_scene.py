"""Cell and obstacle descriptions: validation names the field."""

from __future__ import annotations

import numpy as np
import pytest

from sprayplan.cell import Cell, Obstacle, ObstacleKind, cell_from_mapping, panel_body
from sprayplan.errors import ScenarioError


def test_negative_clearance_names_the_field():
    with pytest.raises(ScenarioError) as e:
        Cell(clearance=-0.01)
    assert e.value.field == "cell.clearance"


def test_mapping_builds_obstacles_and_names_bad_fields():
    cell = cell_from_mapping(
        {
            "clearance": 0.03,
            "floor": -0.1,
            "obstacles": [
                {"box": {"center": [1.6, -0.6, 1.0], "size": [0.2, 0.2, 2.0]}, "name": "pillar"},
                {
                    "cylinder": {"center": [0, 2, 1], "radius": 0.1, "length": 2.0, "axis": "x"},
                    "name": "post",
                },
            ],
        }
    )
    assert cell.clearance == 0.03 and cell.floor == -0.1
    pillar, post = cell.obstacles
    assert pillar.kind is ObstacleKind.BOX and np.allclose(pillar.size, [0.2, 0.2, 2.0])
    # a cylinder along x: its z axis is mapped onto the base x axis
    assert np.allclose(post.rotation[:, 2], [1, 0, 0])
    with pytest.raises(ScenarioError) as e:
        cell_from_mapping({"obstacles": [{"box": {"center": [0, 0, 0], "size": [1, -1, 1]}}]})
    assert e.value.field == "cell.obstacles[0].box.size[1]"
    with pytest.raises(ScenarioError) as e:
        cell_from_mapping({"obstacles": [{"cylinder": {"center": [0, 0, 0], "radius": 1}}]})
    assert e.value.field == "cell.obstacles[0].cylinder.length"
    with pytest.raises(ScenarioError) as e:
        cell_from_mapping({"clearence": 0.02})
    assert e.value.field == "cell.clearence" and "clearance" in e.value.reason


def test_duplicate_obstacle_names_are_refused():
    a = Obstacle.box("crate", [0, 0, 0], [1, 1, 1])
    b = Obstacle.box("crate", [2, 0, 0], [1, 1, 1])
    with pytest.raises(ScenarioError) as e:
        Cell(obstacles=(a, b))
    assert e.value.field == "cell.obstacles[1].name"


def test_panel_box_lies_behind_the_painted_face():
    body = panel_body([2.0, 0.0, 1.0], [-1, 0, 0], [0, 0, 1], 1.0, 0.5, thickness=0.02)
    # the box centre is half the thickness behind the surface, away from the normal
    assert np.allclose(body.pose.translation, [2.01, 0.0, 1.0])
    assert np.allclose(body.pose.rotation[:, 2], [-1, 0, 0])
