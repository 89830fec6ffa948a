"""Render presets and image codecs: recorded in the session and the trial metadata, the same bytes for the same
seed and preset in another process, the colour video stored as sensor_msgs/CompressedImage that the converter
reads, PNG lossless against raw."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from rosbags.highlevel import AnyReader

from afford_data import messages
from afford_data.errors import InputError
from afford_data.reader import open_bag
from converters import ridge2009 as converter
from converters.pipeline import trial_windows
from recorder import ridge2009
from recorder.scene import RENDER_PRESETS

FAST_JPEG: dict[str, Any] = {"quick": True, "objects": "pepsi_can", "render": "fast", "image_codec": "jpeg", "seed": 5}
SMALL: dict[str, Any] = {"quick": True, "objects": "book", "resolution": "160x120", "time_limit": 1.0, "seed": 2}
VIDEO, MASK = "/camera/color/image_raw", "/groundtruth/camera/color/mask"


@pytest.fixture(scope="module")
def fast_jpeg(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return ridge2009.record_session(tmp_path_factory.mktemp("fast") / "session", **FAST_JPEG)


def raw_messages(path: Path) -> list[tuple[str, int, bytes]]:
    with AnyReader([path], default_typestore=messages.typestore()) as reader:
        return [(c.topic, t, bytes(raw)) for c, t, raw in reader.messages()]


def test_the_preset_and_codec_are_in_the_session_and_the_trial_metadata(fast_jpeg: Path) -> None:
    config = json.loads((fast_jpeg / "session.json").read_text())["config"]
    assert (config["render"], config["image_codec"]) == ("fast", "jpeg")
    with open_bag(fast_jpeg / "trial-00000.mcap") as bag:
        metadata = dict(bag.metadata)
    assert metadata["render"] == RENDER_PRESETS["fast"].metadata()
    assert metadata["render"] == {"name": "fast", "colour_shader": "minimal", "depth_shader": "minimal",
                                  "shadows": "false"}
    assert json.loads(metadata["trial"]["config"])["render"] == "fast"


def test_jpeg_stores_the_video_as_compressed_images_and_the_rest_raw(fast_jpeg: Path) -> None:
    with open_bag(fast_jpeg / "trial-00000.mcap") as bag:
        assert bag.topics[VIDEO] == "sensor_msgs/msg/CompressedImage"
        assert {bag.topics[t] for t in (MASK, "/stereo/depth/image_raw", "/stereo/left/image_raw")} == {
            "sensor_msgs/msg/Image"}
        _, _, first = next(bag.messages([VIDEO]))
        assert first.format == "rgb8; jpeg compressed bgr8"
        (_, frame), (_, mask) = next(bag.images(VIDEO)), next(bag.images(MASK))
    assert frame.shape == (*ridge2009.QUICK.resolution[::-1], 3) and frame.dtype == np.uint8
    assert mask.shape == frame.shape[:2]


def test_the_converter_reads_the_compressed_video_and_tracks_the_object(fast_jpeg: Path, tmp_path: Path) -> None:
    path = fast_jpeg / "trial-00000.mcap"
    with open_bag(path) as bag:
        (window,) = trial_windows(bag)
        analysis = converter.analyse_trial(bag, window)
        masks = dict(bag.images(MASK))
    # The tracker against the true mask's centroid, as tests/conversion measures it.
    true_centres = np.array([(np.nonzero(masks[t])[1].mean(), np.nonzero(masks[t])[0].mean())
                             for t in analysis.video.times_ns])
    assert len(true_centres) > 10
    assert np.nanmedian(np.hypot(*(analysis.video.centres_px - true_centres).T)) <= 5.0
    summary = converter.convert([path], tmp_path / "table.parquet")
    assert summary.ok and summary.converted == 1, str(summary)


def test_the_same_seed_and_preset_give_the_same_bytes_in_another_process(fast_jpeg: Path, tmp_path: Path) -> None:
    twin = ridge2009.record_session(tmp_path / fast_jpeg.name, workers=2, **FAST_JPEG)
    assert raw_messages(twin / "trial-00000.mcap") == raw_messages(fast_jpeg / "trial-00000.mcap")


def test_png_is_lossless_raw_and_the_presets_render_differently(tmp_path: Path) -> None:
    def frames(codec: str, render: str = "paper") -> list[np.ndarray]:
        session = ridge2009.record_session(tmp_path / f"{render}-{codec}", image_codec=codec, render=render, **SMALL)
        with open_bag(session / "trial-00000.mcap") as bag:
            return [pixels for _, pixels in bag.images(VIDEO)]

    raw, png, fast = frames("raw"), frames("png"), frames("raw", "fast")
    assert len(raw) == len(png) == len(fast) > 5
    assert all(np.array_equal(a, b) for a, b in zip(raw, png, strict=True))
    assert not all(np.array_equal(a, b) for a, b in zip(raw, fast, strict=True))  # no shadows in fast


@pytest.mark.parametrize(("options", "fragment"), [({"render": "pretty"}, "--render must be one of paper, fast"),
                                                   ({"image_codec": "webp"}, "--image-codec must be one of raw")])
def test_an_unknown_preset_or_codec_is_an_input_error(options: dict[str, str], fragment: str) -> None:
    with pytest.raises(InputError, match=fragment):
        ridge2009.make_config(**options)
