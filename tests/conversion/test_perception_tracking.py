"""Particle filter, background model, appearance meter and motion features on synthetic videos and tracks."""

from __future__ import annotations

import time

import cv2
import numpy as np
import pytest

from converters.perception.appearance import AppearanceMeter, bhattacharyya
from converters.perception.background import BackgroundModel, motion_start
from converters.perception.colour import ColourBins
from converters.perception.geometry import rigid
from converters.perception.motion import MOTION_FEATURES, motion_features, smooth, table_track
from converters.perception.tracker import Ellipse, ParticleFilterTracker, TrackerParams, ellipse_from_mask

BINS = ColourBins()


def start_tracker(video, params: TrackerParams | None = None, seed: int = 0) -> ParticleFilterTracker:
    background = BackgroundModel(video.frames[:6])
    (u, v), (a, b) = video.centres[0], video.axes
    mask = np.zeros(video.frames[0].shape[:2], np.uint8)
    cv2.ellipse(mask, (round(u), round(v)), (round(a) + 3, round(b) + 3), 0, 0, 360, 1, -1)
    background_bins = BINS.quantise(background.image)
    background_bins[mask > 0] = BINS.count
    return ParticleFilterTracker(BINS.quantise(video.frames[0]), background_bins, Ellipse(u, v, a, b, 0.0),
                                 BINS.count, params, seed=seed)


@pytest.mark.parametrize("rolling", [True, False])
def test_tracker_follows_a_pushed_ellipse(ellipse_video, rolling: bool) -> None:
    video = ellipse_video(seed=1, rolling=rolling)
    tracker = start_tracker(video)
    centres = np.array([[e.ellipse.u, e.ellipse.v] for e in map(tracker.step, map(BINS.quantise, video.frames))])
    errors = np.hypot(*(centres - video.centres).T)
    assert np.median(errors) < 2.5 and errors.max() < 6.0
    assert errors[-1] < 2.5


def test_tracker_is_reproducible_for_a_seed(ellipse_video) -> None:
    video = ellipse_video(seed=2, frames=25)

    def run(seed: int) -> list[float]:
        tracker = start_tracker(video, seed=seed)
        return [tracker.step(BINS.quantise(frame)).ellipse.u for frame in video.frames]

    assert run(7) == run(7)
    assert run(7) != run(8)


def test_tracker_runs_well_above_video_rate(ellipse_video) -> None:
    video = ellipse_video(seed=3, frames=40)
    tracker = start_tracker(video)
    begin = time.perf_counter()
    for frame in video.frames:
        tracker.step(BINS.quantise(frame))
    rate = len(video.frames) / (time.perf_counter() - begin)
    assert rate > 60, f"{rate:.0f} frames/s at 320x240"


def test_ellipse_from_mask_has_the_mask_moments() -> None:
    mask = np.zeros((100, 100), np.uint8)
    cv2.ellipse(mask, (50, 40), (30, 12), 30, 0, 360, 1, -1)
    ellipse = ellipse_from_mask(mask > 0)
    assert (ellipse.u, ellipse.v) == pytest.approx((50, 40), abs=0.2)
    assert (ellipse.major, ellipse.minor) == pytest.approx((30, 12), rel=0.05)
    assert np.degrees(ellipse.angle) % 180 == pytest.approx(30, abs=2)


def test_colour_bins_split_grey_from_chromatic_pixels() -> None:
    grey = np.full((4, 4, 3), 128, np.uint8)
    red = np.zeros((4, 4, 3), np.uint8)
    red[..., 0] = 200
    assert BINS.quantise(grey).min() >= BINS.hue_bins * BINS.sat_bins
    assert BINS.quantise(red).max() < BINS.hue_bins * BINS.sat_bins


def test_background_model_and_motion_start(ellipse_video) -> None:
    video = ellipse_video(seed=4, still=12)
    model = BackgroundModel(video.frames[:6])
    areas = [int(np.count_nonzero(model.foreground(frame))) for frame in video.frames]
    assert max(areas[:6]) < 300 < 1000 < min(areas[12:])  # the arm comes in, then the object moves
    assert 8 <= motion_start(areas, 6, min_expansion=200) <= 13
    assert motion_start([10, 12, 11, 10, 11, 12, 10], 4, min_expansion=50) == 7


def test_appearance_changes_more_for_a_rolling_object(ellipse_video) -> None:
    def features(rolling: bool) -> tuple[float, float, float]:
        video = ellipse_video(seed=5, rolling=rolling)
        bins0 = BINS.quantise(video.frames[0])
        mask = np.zeros(bins0.shape, np.uint8)
        (u, v), (a, b) = video.centres[0], video.axes
        cv2.ellipse(mask, (round(u), round(v)), (round(a), round(b)), 0, 0, 360, 1, -1)
        meter = AppearanceMeter(bins0, mask > 0, BINS.count)
        for frame, centre in zip(video.frames, video.centres, strict=True):
            x, y, w, h = meter.update(BINS.quantise(frame), cv2.cvtColor(frame, cv2.COLOR_RGB2GRAY), tuple(centre))
            assert abs(x + w / 2 - centre[0]) < 6 and abs(y + h / 2 - centre[1]) < 6
        return meter.features(10)

    rolling, sliding = features(True), features(False)
    assert rolling[1] > sliding[1]
    assert rolling[2] == pytest.approx(rolling[0] * rolling[1])
    empty = np.zeros((8, 1), np.float32)
    assert bhattacharyya(empty, empty) == 0.0


def test_motion_features_of_a_constant_velocity_track() -> None:
    times = np.arange(30) / 15.0
    track = np.column_stack([0.1 * times + 0.02, -0.05 * times + 0.01])
    features = motion_features(times, track, start=0)
    assert list(features) == list(MOTION_FEATURES)
    assert features["distance_x"] == pytest.approx(0.1 * times[-1], rel=0.05)
    assert features["distance"] == pytest.approx(np.hypot(0.1, 0.05) * times[-1], rel=0.05)
    assert features["mean_velocity_x"] == pytest.approx(0.1, rel=0.1)
    assert features["mean_velocity_y"] == pytest.approx(-0.05, rel=0.1)
    assert features["velocity_var_x"] < 1e-4
    assert (features["final_x"], features["final_y"]) == pytest.approx(track[-1], abs=0.005)


def test_smoothing_keeps_jitter_out_of_the_path_length() -> None:
    rng = np.random.default_rng(0)
    track = np.zeros((60, 2)) + rng.normal(0, 0.002, (60, 2))
    assert np.abs(np.diff(smooth(track), axis=0)).sum() < 0.3 * np.abs(np.diff(track, axis=0)).sum()


def test_table_track_meets_the_plane_at_the_given_height() -> None:
    K = np.array([[300.0, 0, 160], [0, 300.0, 120], [0, 0, 1]])
    down = rigid(np.diag([1.0, -1.0, -1.0]), (0.1, 0.2, 1.0))  # a camera 1 m above, looking straight down
    xy = table_track(np.array([[160.0, 120.0], [190.0, 120.0]]), K, down, height=0.5)
    np.testing.assert_allclose(xy, [[0.1, 0.2], [0.15, 0.2]], atol=1e-12)
