"""The object library: data loads, every object builds, mass properties and geometry are right."""

from __future__ import annotations

import numpy as np
import pytest
import sapien

from recorder import objects
from recorder.objects import Part
from recorder.scene import Stage


def test_every_library_object_builds_and_rests_on_the_table() -> None:
    stage = Stage(render=False)
    built = []
    for index, spec in enumerate(objects.library().values()):
        entity = objects.build(stage.scene, spec, render=False)
        entity.set_pose(sapien.Pose(stage.to_world((-0.4 + 0.25 * (index % 5), -0.3 + 0.3 * (index // 5),
                                                    spec.rest_height + 0.001))))
        built.append((entity, spec))
    for _ in range(stage.steps_for(1.0)):
        stage.step()
    for entity, spec in built:
        body = objects.body_of(entity)
        assert body.mass == pytest.approx(spec.mass, rel=1e-5)
        low = spec.lowest_z(entity.pose) - stage.spec.table_height
        assert abs(low) < 1e-3, f"{spec.id} rests {low * 1000:.2f} mm off the table"


def test_mass_properties_of_a_cylinder() -> None:
    spec = objects.get("pepsi_can")
    com, inertia = spec.mass_properties()
    body_part = spec.colliding[0]
    assert np.allclose(com, 0.0)
    assert inertia[1, 1] == pytest.approx(0.5 * spec.mass * body_part.radius**2)
    assert inertia[0, 0] == pytest.approx(spec.mass * (3 * body_part.radius**2 + body_part.length**2) / 12)


def test_compound_mass_is_spread_by_volume() -> None:
    spec = objects.ObjectSpec("pair", 3.0, 0.5, 0.4, parts=(
        Part("box", (1.0, 1.0, 1.0), size=(0.1, 0.1, 0.1), offset=(0.0, 0.0, 0.0)),
        Part("box", (1.0, 1.0, 1.0), size=(0.2, 0.1, 0.1), offset=(0.3, 0.0, 0.0)),
    ))
    com, inertia = spec.mass_properties()
    assert com[0] == pytest.approx(0.2)  # 1 kg at 0, 2 kg at 0.3
    assert inertia[1, 1] > inertia[0, 0]


def test_lowest_point_follows_orientation() -> None:
    can = objects.get("pepsi_can")
    lying = sapien.Pose([0.0, 0.0, 1.0])
    assert can.lowest_z(lying) == pytest.approx(1.0 - 0.033)
    standing = sapien.Pose([0.0, 0.0, 1.0], [np.cos(np.pi / 4), np.sin(np.pi / 4), 0.0, 0.0])
    assert can.lowest_z(standing) == pytest.approx(1.0 - 0.061)
    book = objects.get("book")
    assert book.rest_height == pytest.approx(0.015)


def test_unknown_object_is_a_clear_input_error() -> None:
    with pytest.raises(objects.UnknownObject, match="unknown object id 'teapot'; known objects: book"):
        objects.get("teapot")
