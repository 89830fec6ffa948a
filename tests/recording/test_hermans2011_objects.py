"""The hermans2011 object library: six categories of 8 to 12 instances, the paper's 23 attributes within each
kind's real ranges and equal to what the geometry measures, bodies whose collision and mass match, and the
same library (and textures) every time."""

from __future__ import annotations

import numpy as np
import pytest
import sapien
import trimesh

from recorder import hermans2011_objects as objects
from recorder.scene import Stage, StageSpec

CATEGORIES = ("ball", "book", "box", "container", "shoe", "towel")


def kind_spec(instance: objects.Instance) -> dict:
    return objects.categories()["categories"][instance.category]["kinds"][instance.kind]


def test_six_categories_of_8_to_12_instances_with_unique_ids() -> None:
    groups = objects.by_category()
    assert tuple(groups) == CATEGORIES
    assert all(8 <= len(group) <= 12 for group in groups.values())
    ids = [instance.id for instance in objects.library()]
    assert len(ids) == len(set(ids)) == sum(len(g) for g in groups.values())
    assert objects.get("shoe_03").category == "shoe"
    with pytest.raises(objects.UnknownInstance, match="unknown hermans2011 object 'teapot'"):
        objects.get("teapot")
    kinds = {c: {i.kind for i in g} for c, g in groups.items()}
    assert kinds["container"] >= {"mug", "bottle", "pitcher"}


def test_the_23_attributes_are_binary_labels_sizes_and_a_weight() -> None:
    assert len(objects.ATTRIBUTES) == 23
    for instance in objects.library():
        attributes = instance.attributes()
        assert tuple(attributes) == objects.ATTRIBUTES
        binary = [v for k, v in attributes.items() if not k.endswith(("_cm", "_kg"))]
        assert len(binary) == 20 and set(binary) <= {0.0, 1.0}
        assert sum(attributes[f"colour_{c}"] for c in objects.COLOURS) >= 1, instance.id
        assert sum(attributes[f"material_{m}"] for m in objects.MATERIALS) >= 1, instance.id
        assert sum(attributes[k] for k in objects.ATTRIBUTES[:4]) == 1, instance.id
        assert {p.material for p in instance.parts} <= set(objects.MATERIALS)


def test_the_paper_shape_labels_follow_the_category() -> None:
    shapes = {c: {i.shape for i in g} for c, g in objects.by_category().items()}
    assert shapes["ball"] == {("spherical",)} and shapes["container"] == {("cylindrical",)}
    assert shapes["book"] == shapes["towel"] == {("2D-boxy",)} and shapes["box"] == {("3D-boxy",)}


def test_sizes_and_weights_lie_in_each_kinds_real_range() -> None:
    for instance in objects.library():
        spec, a = kind_spec(instance), instance.attributes()
        height, width, weight = a["height_cm"] / 100, a["width_cm"] / 100, a["weight_kg"]
        contents = instance.fill * objects.WATER_DENSITY * objects._capacity(list(instance.parts))
        if "weight" in spec:
            low, high = spec["weight"]
            assert low - 5e-4 <= weight - contents <= high + 5e-4, instance.id
        assert 0.01 < weight < 5.0, instance.id
        if "fill" in spec:
            assert spec["fill"][0] <= instance.fill <= spec["fill"][1], instance.id
            if spec["geometry"] == "bottle":  # a full 2 L bottle weighs about 2 kg, a full 0.5 L one 0.5 kg
                assert contents <= 2.2, instance.id
        else:
            assert instance.fill == 0.0 and contents == 0.0, instance.id
        geometry = spec["geometry"]
        if geometry == "ball":
            assert spec["diameter"][0] - 1e-4 <= height <= spec["diameter"][1] + 1e-4
            assert width == pytest.approx(height, abs=2e-4)
        elif geometry == "book":
            assert spec["thickness"][0] - 1e-4 <= height <= spec["thickness"][1] + 1e-4
            assert spec["length"][0] <= width <= spec["length"][1] + 0.002
            assert spec["density"][0] <= weight / np.ptp(instance.bounds, axis=0).prod() <= spec["density"][1] * 1.1
        elif geometry in ("mug", "bottle", "pitcher"):
            assert spec["height"][0] <= height <= spec["height"][1] + 0.005, instance.id
        elif geometry == "shoe":
            assert spec["length"][0] <= width <= spec["length"][1] + 1e-4, instance.id
            sole = 0.010  # the sole's thickness under the heel and the upper
            low = sole + spec["heel"][0] + spec["upper_height"][0]
            assert low - 1e-4 <= height <= sole + spec["heel"][1] + spec["upper_height"][1] + 1e-4, instance.id
        elif geometry == "towel":
            assert height < width / 3, instance.id  # thin, folded
            (w0, w1), (l0, l1) = spec["unfolded"]
            assert spec["gsm"][0] * w0 * l0 / 1000 <= weight <= spec["gsm"][1] * w1 * l1 / 1000, instance.id
        elif geometry == "box":
            extent = np.ptp(instance.bounds, axis=0)
            assert np.all(extent >= spec["edges"][0] - 1e-6) and np.all(extent <= spec["edges"][1] + 1e-6)


def test_height_and_width_are_what_the_mesh_measures() -> None:
    for instance in objects.library():
        mesh = trimesh.util.concatenate([part.hull for part in instance.parts])
        (low, high), a = mesh.bounds, instance.attributes()
        assert low[2] == pytest.approx(0.0, abs=1e-9), instance.id  # rests on the floor
        assert np.allclose((low + high)[:2] / 2, 0.0, atol=1e-9), instance.id  # centred on its footprint
        assert a["height_cm"] == pytest.approx(high[2] * 100, abs=0.006)
        assert a["width_cm"] == pytest.approx(max(high[0] - low[0], high[1] - low[1]) * 100, abs=0.006)


def test_the_parts_make_a_shoe_a_mug_and_a_towel() -> None:
    names = {i.kind: {p.name for p in i.parts} for i in objects.library()}
    assert {"sole", "heel", "vamp", "quarter"} <= names["sneaker"]
    assert {"body", "handle_0", "handle_4"} <= names["mug"]
    assert all(name.startswith("fold_") for name in names["bath_towel"])
    mug = next(i for i in objects.library() if i.kind == "mug")
    body = next(p for p in mug.parts if p.name == "body").points
    handle = np.concatenate([p.points for p in mug.parts if p.name.startswith("handle")])
    assert handle[:, 0].max() > body[:, 0].max() + 0.01  # the handle stands out of the cylinder


def test_bodies_collide_as_their_parts_and_weigh_the_attribute() -> None:
    stage = Stage(StageSpec(table=False), render=False)
    one_of_each_kind = {i.kind: i for i in reversed(objects.library())}.values()
    for k, instance in enumerate(one_of_each_kind):
        entity = objects.build(stage.scene, instance, sapien.Pose([3.0 * k, 0.0, 0.0]), render=False)
        body = entity.find_component_by_type(sapien.physx.PhysxRigidDynamicComponent)
        assert body.mass == pytest.approx(instance.weight_kg, rel=1e-6)
        assert len(body.collision_shapes) == len(instance.colliding) >= 1
        low, high = body.compute_global_aabb_tight()
        points = np.concatenate([p.points for p in instance.colliding])
        assert np.allclose(low - [3.0 * k, 0, 0], points.min(axis=0), atol=2e-3), instance.id
        assert np.allclose(high - [3.0 * k, 0, 0], points.max(axis=0), atol=2e-3), instance.id


def test_material_drives_friction_and_texture_colour_drives_albedo() -> None:
    wood = objects.texture("wood", (0.8, 0.5, 0.2), 1)
    assert wood.shape == (objects.TEXTURE_SIZE, objects.TEXTURE_SIZE, 4) and wood.dtype == np.uint8
    assert np.array_equal(wood, objects.texture("wood", (0.8, 0.5, 0.2), 1))
    mean = {m: objects.texture(m, (0.8, 0.5, 0.2), 1)[..., :3].astype(float).std(axis=(0, 1)).mean()
            for m in objects.MATERIALS}
    assert mean["wood"] > mean["plastic"] and mean["cloth"] > mean["plastic"]  # grain and weave show, gloss is plain
    red = objects.texture("plastic", (0.8, 0.1, 0.1), 1)[..., :3].mean(axis=(0, 1))
    assert red[0] > 3 * red[1]
    friction = {m: objects.materials()[m]["friction"]["static"] for m in objects.MATERIALS}
    assert friction["rubber"] > friction["plastic"]


def test_the_library_is_the_same_every_time() -> None:
    first = objects.library()
    objects.library.cache_clear()
    again = objects.library()
    assert first is not again
    for a, b in zip(first, again, strict=True):
        assert a.attributes() == b.attributes() and a.colours == b.colours and a.seed == b.seed
        assert all(np.array_equal(p.points, q.points) and p.rgb == q.rgb for p, q in zip(a.parts, b.parts, strict=True))
