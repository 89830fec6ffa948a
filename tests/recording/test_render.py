"""SAPIEN renders on this machine (a GPU, or Mesa's lavapipe on the CPU)."""

from __future__ import annotations

import numpy as np

from recorder.scene import Stage
from recorder.sensors import Camera, CameraSpec


def test_a_frame_has_the_requested_size_and_content() -> None:
    stage = Stage()
    camera = Camera(stage, CameraSpec("probe", "probe_optical", 160, 120, fovx_deg=60.0, eye=(0.6, 0.0, 0.5),
                                      target=(0.0, 0.0, 0.0)))
    camera.capture()
    rgb = camera.rgb()
    assert rgb.shape == (120, 160, 3) and rgb.dtype == np.uint8
    assert rgb.std() > 5.0, "a constant image: nothing was rendered"
    assert camera.intensity().shape == (120, 160)
    table = camera.segmentation() == stage.table.per_scene_id
    assert 0.2 < table.mean() < 1.0
