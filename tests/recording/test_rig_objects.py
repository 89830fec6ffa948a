"""The object library: data loads, every object builds, mass properties and geometry are right."""

from __future__ import annotations

import numpy as np
import pytest
import sapien

from recorder import objects
from recorder.objects import Part
from recorder.scene import Stage, placement


def test_every_library_object_builds_and_rests_on_the_table() -> None:
    stage = Stage(render=False)
    built = []
    for index, spec in enumerate(objects.library().values()):
        position = (-0.4 + 0.25 * (index % 5), -0.3 + 0.3 * (index // 5), spec.rest_height + 0.001)
        built.append((stage.add_object(spec, sapien.Pose(position)), spec))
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


def test_placement_noise_is_seeded_and_small() -> None:
    poses = [placement((0.1, 0.0, 0.02), 0.5, np.random.default_rng(seed), position_sigma=0.003, yaw_sigma_deg=2.0)
             for seed in (1, 1, 2)]
    assert np.array_equal(poses[0].p, poses[1].p) and not np.array_equal(poses[0].p, poses[2].p)
    for pose in poses:
        assert np.linalg.norm(pose.p[:2] - [0.1, 0.0]) < 0.015 and pose.p[2] == pytest.approx(0.02)
        yaw = 2 * np.arctan2(pose.q[3], pose.q[0])
        assert abs(yaw - 0.5) < np.deg2rad(8)


def test_rolling_resistance_brings_a_rolling_can_to_rest() -> None:
    stage = Stage(render=False)
    can = objects.get("pepsi_can")
    entity = stage.add_object(can, sapien.Pose([0.0, 0.0, can.rest_height]))
    body = objects.body_of(entity)
    body.linear_velocity = [0.15, 0.0, 0.0]
    body.angular_velocity = [0.0, 0.15 / can.rest_height, 0.0]
    for _ in range(stage.steps_for(8.0)):
        stage.step()
    assert np.linalg.norm(body.linear_velocity) < 1e-3
    # v² / (2 a) with a = c g m r² / (I + m r²) = c g / 1.5 for a solid cylinder
    expected = 0.15**2 / (2 * can.rolling_resistance * objects.GRAVITY / 1.5)
    assert entity.pose.p[0] == pytest.approx(expected, rel=0.1)
