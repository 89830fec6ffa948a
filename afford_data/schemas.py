"""Declared feature-table columns per protocol, shared by converters (which write) and learners (which read).

A table has identity columns (every protocol), the protocol's experimental factors and ground-truth
labels, and feature views: named groups of float64 columns, each column ``<view>_<feature>``.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import pyarrow as pa

IDENTITY_COLUMNS: dict[str, pa.DataType] = {
    "sample_id": pa.string(),
    "protocol": pa.string(),
    "session": pa.string(),
    "trial_index": pa.int32(),
}


@dataclass(frozen=True)
class TableSchema:
    """The columns a protocol's feature table must have, with units for the data card."""

    protocol: str
    factors: dict[str, pa.DataType]
    labels: dict[str, pa.DataType]
    views: dict[str, tuple[str, ...]]
    units: dict[str, str] = field(default_factory=dict)
    descriptions: dict[str, str] = field(default_factory=dict)

    def view_columns(self, view: str) -> list[str]:
        """Column names of one feature view, in declared order."""
        return [f"{view}_{name}" for name in self.views[view]]

    def arrow_schema(self) -> pa.Schema:
        """The pyarrow schema of a table of this protocol (no metadata)."""
        fields = [pa.field(name, kind, nullable=False) for name, kind in IDENTITY_COLUMNS.items()]
        fields += [pa.field(name, kind) for name, kind in {**self.factors, **self.labels}.items()]
        fields += [pa.field(col, pa.float64()) for view in self.views for col in self.view_columns(view)]
        return pa.schema(fields)


RIDGE2009 = TableSchema(
    protocol="ridge2009",
    factors={"object": pa.string(), "push_index": pa.int32(), "seed": pa.uint64()},
    labels={"affordance": pa.string()},  # "roll" or "slide" (section 6.1)
    views={
        # Section 4.1: two curvature eigenvalues from the range data, ten intensity shape features.
        "object": (
            "curvature_1", "curvature_2", "area", "convex_area", "eccentricity", "equivalent_diameter",
            "euler_number", "extent", "filled_area", "major_axis_length", "minor_axis_length", "solidity",
        ),
        # Section 4.2: nine motion features in table coordinates, three appearance-change features.
        "effect": (
            "distance_x", "distance_y", "distance", "mean_velocity_x", "mean_velocity_y",
            "velocity_var_x", "velocity_var_y", "final_x", "final_y",
            "color_hist_diff", "edge_hist_diff", "color_edge_product",
        ),
    },
    descriptions={
        "object": "object id (section 6.1)", "push_index": "push number of this object in the session",
        "seed": "trial seed (from the session seed and trial index)",
        "affordance": "ground-truth affordance class: roll or slide",
        "object_curvature_1": "first eigenvalue of [[a, b], [b, c]] of the quadric fitted to the range points",
        "object_curvature_2": "second eigenvalue of [[a, b], [b, c]]",
        "object_area": "pixels of the intensity segmentation", "object_convex_area": "pixels of its convex hull",
        "object_eccentricity": "eccentricity of the ellipse with the same second moments",
        "object_equivalent_diameter": "diameter of the circle of the same area",
        "object_euler_number": "regions minus holes", "object_extent": "area over bounding-box area",
        "object_filled_area": "area with holes filled",
        "object_major_axis_length": "major axis of the same-moments ellipse",
        "object_minor_axis_length": "minor axis of the same-moments ellipse",
        "object_solidity": "area over convex area",
        "effect_distance_x": "total distance travelled along the table's x axis",
        "effect_distance_y": "total distance travelled along the table's y axis",
        "effect_distance": "total Euclidean distance travelled on the table",
        "effect_mean_velocity_x": "mean velocity along x", "effect_mean_velocity_y": "mean velocity along y",
        "effect_velocity_var_x": "velocity variance along x", "effect_velocity_var_y": "velocity variance along y",
        "effect_final_x": "final x in the table frame", "effect_final_y": "final y in the table frame",
        "effect_color_hist_diff": "mean Bhattacharyya distance of colour histograms between frames in motion",
        "effect_edge_hist_diff": "mean Bhattacharyya distance of edge histograms between frames in motion",
        "effect_color_edge_product": "product of the two appearance differences",
    },
    units={
        "object_curvature_1": "1/m", "object_curvature_2": "1/m", "object_area": "px²",
        "object_convex_area": "px²", "object_eccentricity": "1", "object_equivalent_diameter": "px",
        "object_euler_number": "1", "object_extent": "1", "object_filled_area": "px²",
        "object_major_axis_length": "px", "object_minor_axis_length": "px", "object_solidity": "1",
        "effect_distance_x": "m", "effect_distance_y": "m", "effect_distance": "m",
        "effect_mean_velocity_x": "m/s", "effect_mean_velocity_y": "m/s",
        "effect_velocity_var_x": "m²/s²", "effect_velocity_var_y": "m²/s²",
        "effect_final_x": "m", "effect_final_y": "m",
        "effect_color_hist_diff": "1", "effect_edge_hist_diff": "1", "effect_color_edge_product": "1",
    },
)

_MAR2015_SIDES = ("left", "right", "below", "over")  # x ≤ cx, x > cx, y ≤ cy, y > cy (image rows grow down)
_MAR2015_OFFSETS = tuple(f"offset_{'m' if cm < 0 else 'p' if cm > 0 else ''}{abs(cm)}" for cm in range(-5, 6))
_MAR2015_SIDE_TEXT = {"left": "x ≤ cx", "right": "x > cx", "below": "y ≤ cy", "over": "y > cy"}
_MAR2015_TOOL_DESCRIPTIONS = {  # of the oriented, cropped tool-end contour; (cx, cy) its centre, y image rows
    **{f"tool_defect_depth_{i}": f"depth of the convexity defect ranked {i + 1} by depth (0 when fewer)"
       for i in range(5)},
    **{f"tool_defect_direction_hist_{i}": f"convexity defects whose normal angle is in [{45 * i}°, {45 * i + 45}°)"
       for i in range(8)},
    **{f"tool_skeleton_{kind}_{side}": f"skeleton {text} with {where}"
       for kind, text in (("joints", "joints (≥ 3 branches)"), ("ends", "end points (1 branch)"))
       for side, where in _MAR2015_SIDE_TEXT.items()},
    **{f"tool_{nu}": f"normalised central moment ν{nu[2:]} of the contour" for nu in ("nu02", "nu20", "nu11")},
    "tool_area": "area enclosed by the contour", "tool_perimeter": "perimeter of the contour",
    "tool_compactness": "4π · area / perimeter²", "tool_length": "major axis of the fitted ellipse",
    "tool_width": "minor axis of the fitted ellipse", "tool_aspect_ratio": "bounding-box width over height",
    "tool_extent_right": "distance from cx to the bounding box's right edge",
    "tool_extent_left": "distance from cx to the bounding box's left edge",
    "tool_elongation": "ellipse length over width", "tool_rectangularity": "area over ellipse length × width",
    "tool_hull_area": "area of the convex hull", "tool_solidity": "area over convex-hull area",
    "tool_bending_energy": "mean squared change of the outward-normal angle between contour points",
    **{f"tool_angle_hist_{i}": f"contour points whose outward-normal angle is in [{45 * i}°, {45 * i + 45}°)"
       for i in range(8)},
    **{f"tool_fourier_{p}": f"value {p} of the real DFT of the centre-distance signal (OpenCV CCS packing)"
       for p in range(15)},
    **{f"tool_wavelet_{p}": f"coefficient {p} of the centre-distance signal on dilated, shifted db4 scaling functions"
       for p in range(15)},
}

MAR2015 = TableSchema(
    protocol="mar2015",
    factors={"tool": pa.string(), "pose": pa.string(), "tool_pose": pa.string(), "seed": pa.uint64()},
    labels={},  # self-supervised: the affordance categories are discovered from the effects
    views={
        # Section II-B / spec §6.3: 75 contour features of the oriented, cropped tool blob, in this order.
        "tool": (
            *(f"defect_depth_{i}" for i in range(5)),
            *(f"defect_direction_hist_{i}" for i in range(8)),
            *(f"skeleton_joints_{side}" for side in _MAR2015_SIDES),
            *(f"skeleton_ends_{side}" for side in _MAR2015_SIDES),
            "nu02", "nu20", "nu11",
            "area", "perimeter", "compactness", "length", "width", "aspect_ratio", "extent_right",
            "extent_left", "elongation", "rectangularity", "hull_area", "solidity", "bending_energy",
            *(f"angle_hist_{i}" for i in range(8)),
            *(name for p in range(15) for name in (f"fourier_{p}", f"wavelet_{p}")),
        ),
        # Section II-C: the cube's planar displacement after a pull from each lateral approach offset,
        # −5 … +5 cm in 1 cm steps (one row = one affordance vector of 11 pulls).
        "effect": _MAR2015_OFFSETS,
    },
    units={
        **{f"tool_defect_depth_{i}": "px" for i in range(5)},
        **{f"tool_{name}": "px" for name in ("perimeter", "length", "width", "extent_right", "extent_left")},
        "tool_area": "px²", "tool_hull_area": "px²", "tool_bending_energy": "deg²",
        **{f"tool_{kind}_{p}": "px" for kind in ("fourier", "wavelet") for p in range(15)},
        **{f"tool_{name}": "1" for name in (
            *(f"defect_direction_hist_{i}" for i in range(8)), *(f"angle_hist_{i}" for i in range(8)),
            *(f"skeleton_{kind}_{side}" for kind in ("joints", "ends") for side in _MAR2015_SIDES),
            "nu02", "nu20", "nu11", "compactness", "aspect_ratio", "elongation", "rectangularity", "solidity",
        )},
        **{f"effect_{name}": "m" for name in _MAR2015_OFFSETS},
    },
    descriptions={
        "tool": "tool name (its shape)",
        "pose": "grasp orientation of the hand holding the tool: left, front or right",
        "tool_pose": "tool and pose as `<tool>/<pose>`; the group of the prediction and leave-one-out splits",
        "seed": "seed of the trial (randomised hand pose and cube position)",
        **_MAR2015_TOOL_DESCRIPTIONS,
        **{f"effect_{name}": f"planar displacement of the cube after the pull approaching at {cm:+d} cm"
           for name, cm in zip(_MAR2015_OFFSETS, range(-5, 6), strict=True)},
    },
)

_HERMANS2011_VIEWS = {  # section IV-A: three L1-normalised histograms of the whole image
    "texton": (256, "texton histogram: pixels nearest texton {i} (Leung–Malik filter bank, 256 k-means textons)"),
    "colour": (432, "LAB colour histogram, 12 × 6 × 6 bins (L-major), bin {i}"),
    "sift": (512, "dense-SIFT bag of words: descriptors nearest visual word {i} (512 k-means words)"),
}
_HERMANS2011_BINARY = {  # section IV-B: shape, colour (not exclusive) and material, one bool column each
    **{f"shape_{name}": f"shape attribute: {name.replace('_', ' ')}"
       for name in ("2d_boxy", "3d_boxy", "cylindrical", "spherical")},
    **{f"colour_{name}": f"colour attribute (several may hold): {name}"
       for name in ("blue", "red", "yellow", "purple", "green", "orange", "black", "white", "gray")},
    **{f"material_{name}": f"material attribute: {name}"
       for name in ("cloth", "ceramic", "metal", "paper", "plastic", "rubber", "wood")},
}
_HERMANS2011_CONTINUOUS = {"height_cm": ("object height", "cm"), "width_cm": ("diameter of its footprint", "cm"),
                           "weight_kg": ("object weight", "kg")}
HERMANS2011_BEHAVIOURS = {"push": "pushable", "shove": "rollable", "grasp": "graspable", "lift": "liftable",
                          "drag": "dragable", "carry": "carryable", "traverse": "traversable"}
"""hermans2011's seven behaviours (section VI-A) and the affordance each one's success shows: the ``action`` of a
behaviour attempt's ``/afford/trial`` and the table's label it decides (recorder, converter and learner share it)."""
HERMANS2011_CLEANUP = ("carry", "push", "drag", "shove")
"""The behaviours of hermans2011's clean-up task (the closed loop's two halves), in the order the chooser
prefers them (``learners.hermans2011_online``)."""
_HERMANS2011_AFFORDANCES = {  # section VI-A: the behaviour tried, success = the affordance holds
    affordance: {"shove": "shove (push-roll)", "traverse": "traverse (drive over)"}.get(behaviour, behaviour)
    for behaviour, affordance in HERMANS2011_BEHAVIOURS.items()}

HERMANS2011 = TableSchema(
    protocol="hermans2011",
    factors={"category": pa.string(), "instance": pa.string(), "image": pa.string()},
    labels={**dict.fromkeys(_HERMANS2011_BINARY, pa.bool_()), **dict.fromkeys(_HERMANS2011_CONTINUOUS, pa.float64()),
            **dict.fromkeys(_HERMANS2011_AFFORDANCES, pa.bool_())},
    views={view: tuple(f"{i:03d}" for i in range(size)) for view, (size, _) in _HERMANS2011_VIEWS.items()},
    units={**{name: unit for name, (_, unit) in _HERMANS2011_CONTINUOUS.items()},
           **{f"{view}_{i:03d}": "1" for view, (size, _) in _HERMANS2011_VIEWS.items() for i in range(size)}},
    descriptions={
        "category": "object category: ball, book, box, container, shoe or towel",
        "instance": "object instance id (8–12 per category)", "image": "the picture's name (its identifier)",
        **_HERMANS2011_BINARY, **{name: text for name, (text, _) in _HERMANS2011_CONTINUOUS.items()},
        **{name: f"affordance: the {behaviour} behaviour succeeded from every approach tried"
           for name, behaviour in _HERMANS2011_AFFORDANCES.items()},
        **{f"{view}_{i:03d}": text.format(i=i) for view, (size, text) in _HERMANS2011_VIEWS.items()
           for i in range(size)},
    },
)

HERMANS2011_IMAGES = TableSchema(
    protocol="hermans2011",
    factors={**HERMANS2011.factors, "view": pa.int32(), "image_jpeg": pa.binary()},
    labels=HERMANS2011.labels,
    views={"colour": HERMANS2011.views["colour"]},
    units={name: unit for name, unit in HERMANS2011.units.items() if not name.startswith(("texton_", "sift_"))},
    descriptions={
        **{name: text for name, text in HERMANS2011.descriptions.items() if not name.startswith(("texton_", "sift_"))},
        "image": "the picture's name (images/<session>/<instance>_v<view>.jpg); the picture itself is image_jpeg",
        "view": "the view of the instance (0 first) in its trial",
        "image_jpeg": "the picture, JPEG quality 90 (baseline, 4:2:0): the colour view is its decoding's histogram, "
                      "and the texton and SIFT vocabularies are learned from it per split",
    },
)
"""What ``afford convert --protocol hermans2011`` writes: the pictures, the LAB histogram and the labels, without
the texton and SIFT histograms of :data:`HERMANS2011`, whose vocabularies are learned on each split's training
images (``learners.hermans2011`` builds them per fold with ``learners.hermans2011_vision.fold_histograms``).
hermans2011's schema in :data:`SCHEMAS` (what ``afford publish`` and ``afford doctor`` check), as what the converter
writes and a dataset publishes; the learner also takes a :data:`HERMANS2011` table (every view stored) as given."""

_RIDGE2013_CELLS = {  # section II-C; the action frame: origin at the contact, y along the push, z up, x to its left
    "whole": "the whole object cloud", "left": "the x-axis division's left half (x above the midpoint)",
    "right": "the x-axis division's right half", "front": "the y-axis division's front half (nearer the pusher)",
    "back": "the y-axis division's back half", "top": "the z-axis division's top half",
    "bottom": "the z-axis division's bottom half",
}
_RIDGE2013_QUANTITIES = {"cx": ("centroid x", "m"), "cy": ("centroid y", "m"), "cz": ("centroid z", "m"),
                         "nx": ("x component of the fitted plane's unit normal (facing the camera)", "1"),
                         "ny": ("y component of the fitted plane's unit normal (facing the camera)", "1")}
_RIDGE2013_FEATURES = tuple(f"{cell}_{quantity}" for cell in _RIDGE2013_CELLS for quantity in _RIDGE2013_QUANTITIES)
_RIDGE2013_CLOUDS = {"object": "the pre-push object cloud", "effect": "the post-push object cloud"}

RIDGE2013 = TableSchema(
    protocol="ridge2013",
    factors={"object": pa.string(), "push_region": pa.string(), "seed": pa.uint64()},
    labels={"affordance": pa.string()},  # left_rotation, right_rotation, forward_translation, forward_topple
    views={view: _RIDGE2013_FEATURES for view in _RIDGE2013_CLOUDS},  # O¹…O³⁵ before the push, E¹…E³⁵ after
    units={f"{view}_{cell}_{quantity}": unit for view in _RIDGE2013_CLOUDS for cell in _RIDGE2013_CELLS
           for quantity, (_, unit) in _RIDGE2013_QUANTITIES.items()},
    descriptions={
        "object": "object id (the paper's Fig. 4)", "push_region": "contact region aimed at: top, bottom, left, "
        "right or centre of the object as seen from the camera", "seed": "trial seed (from the session seed and "
        "trial index)", "affordance": "hand label from the object's pose change: left_rotation, right_rotation, "
        "forward_translation or forward_topple",
        **{f"{view}_{cell}_{quantity}": f"{text} of {where} of {cloud}, in the pre-push action frame"
           for view, cloud in _RIDGE2013_CLOUDS.items() for cell, where in _RIDGE2013_CELLS.items()
           for quantity, (text, _) in _RIDGE2013_QUANTITIES.items()},
    },
)
RIDGE2013_REDUCED: dict[str, list[str]] = {
    view: [column for column in RIDGE2013.view_columns(view) if column[-2:] in ("cx", "cy", "cz")]
    for view in RIDGE2013.views}
"""The reduced feature set of section IV-C: the cells' centroids only, per view (21 of each view's 35 columns)."""

SCHEMAS: dict[str, TableSchema] = {schema.protocol: schema
                                   for schema in (RIDGE2009, RIDGE2013, MAR2015, HERMANS2011_IMAGES)}
