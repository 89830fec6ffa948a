"""The ridge2009 perception against the simulator's ground truth, over one recorded quick session."""

from __future__ import annotations

import itertools
import math
from pathlib import Path

import numpy as np

from afford_data.reader import open_bag
from afford_data.schemas import RIDGE2009
from afford_data.tables import read_table, validate_table
from converters import ridge2009


def test_segmentation_matches_the_true_mask_on_every_object(quick_results) -> None:
    ious = {}
    for _, analysis, truth in quick_results:
        mask = analysis.segmentation.mask
        ious[analysis.row["object"]] = np.count_nonzero(mask & truth.stereo_mask) / np.count_nonzero(
            mask | truth.stereo_mask)
    assert len(ious) == 8
    assert min(ious.values()) >= 0.85, ious


def test_tracker_centre_follows_the_object(quick_results) -> None:
    medians = {}
    for _, analysis, truth in quick_results:
        true_centres = np.array([truth.centres_px[t] for t in analysis.video.times_ns])
        medians[analysis.row["object"]] = float(np.nanmedian(np.hypot(*(analysis.video.centres_px - true_centres).T)))
    assert max(medians.values()) <= 5.0, medians


def test_final_position_is_within_a_centimetre(quick_results) -> None:
    errors = {analysis.row["object"]: math.dist((analysis.row["effect_final_x"], analysis.row["effect_final_y"]),
                                                truth.final_xy)
              for _, analysis, truth in quick_results}
    assert max(errors.values()) <= 0.01, errors


def test_curvature_separates_lying_cylinders_from_boxes(quick_results) -> None:
    rows = [analysis.row for _, analysis, _ in quick_results]
    train, test = rows[0::2], rows[1::2]  # objects are interleaved: each half has two of each kind

    def rolls(row: dict, threshold: float) -> bool:
        return row["object_curvature_1"] < threshold

    candidates = sorted(r["object_curvature_1"] for r in train)
    thresholds = [(a + b) / 2 for a, b in itertools.pairwise(candidates)]
    threshold = max(thresholds, key=lambda t: sum(rolls(r, t) == (r["affordance"] == "roll") for r in train))
    assert all(rolls(r, threshold) == (r["affordance"] == "roll") for r in test), (threshold, test)


def test_rolling_objects_travel_further_than_sliding_ones(quick_results) -> None:
    rows = [analysis.row for _, analysis, _ in quick_results]
    rolled = [r["effect_distance"] for r in rows if r["affordance"] == "roll"]
    slid = [r["effect_distance"] for r in rows if r["affordance"] == "slide"]
    assert min(rolled) > max(slid)
    assert all(r["effect_distance"] >= abs(r["effect_distance_x"]) - 1e-9 for r in rows)


def test_converted_table_holds_the_analysed_rows(quick_results, tmp_path: Path) -> None:
    chosen = [quick_results[0], quick_results[5]]  # a book and a can keep the test short
    out = tmp_path / "ridge2009.parquet"
    summary = ridge2009.convert([path for path, _, _ in chosen], out)
    assert summary.ok and summary.converted == 2, str(summary)
    table = read_table(out)
    validate_table(table, RIDGE2009)
    assert np.isfinite(table.view("object")).all() and np.isfinite(table.view("effect")).all()
    assert table.table.to_pylist() == [analysis.row for _, analysis, _ in chosen]
    labels = {analysis.row["object"]: analysis.row["affordance"] for _, analysis, _ in quick_results}
    assert labels == ridge2009.PAPER_AFFORDANCES


def test_converters_never_read_groundtruth(copy_bag, tmp_path: Path, quick_results) -> None:
    source, analysis, _ = quick_results[0]
    with open_bag(source) as bag:
        truth_topics = tuple(t for t in bag.topics if t.startswith("/groundtruth/"))
    assert truth_topics
    bare = copy_bag([source], tmp_path / source.name, drop=truth_topics)
    out = tmp_path / "bare.parquet"
    ridge2009.convert([bare], out)
    assert read_table(out).table.to_pylist() == [analysis.row]
