"""Locating the mar2015 cube on the table from one eye image: colour segmentation against a template of the
cube's colour (the paper's tracker starts from a user-given template), then the blob's centre projected
through the camera model onto the horizontal plane through the cube's centre (its size is known)."""

from __future__ import annotations

from dataclasses import asdict, dataclass

import cv2
import numpy as np

from converters.perception.geometry import intersect_plane, pixel_rays


class CubeNotFound(ValueError):
    """No blob of the cube's colour in an image."""


@dataclass(frozen=True)
class CubeTemplate:
    """The cube's colour (HSV: hue in degrees, saturation and value in 0 … 1) and the smallest blob taken
    for it (pixels)."""

    hue_deg: float = 130.0
    hue_tolerance_deg: float = 30.0
    min_saturation: float = 0.25
    min_value: float = 0.15
    min_area_px: int = 12

    def as_dict(self) -> dict[str, float | int]:
        """The template as a JSON-ready dict."""
        return asdict(self)


def cube_mask(rgb: np.ndarray, template: CubeTemplate) -> np.ndarray:
    """Bool mask of the largest 8-connected blob of the template's colour in an (H, W, 3) ``rgb8`` image."""
    if rgb.ndim != 3 or rgb.shape[2] != 3:
        raise CubeNotFound(f"the cube is found in colour images, got shape {rgb.shape}")
    hsv = cv2.cvtColor(np.ascontiguousarray(rgb, dtype=np.uint8), cv2.COLOR_RGB2HSV).astype(np.float64)
    hue_gap = np.abs((hsv[..., 0] * 2.0 - template.hue_deg + 180.0) % 360.0 - 180.0)
    colour = ((hue_gap <= template.hue_tolerance_deg) & (hsv[..., 1] >= 255.0 * template.min_saturation)
              & (hsv[..., 2] >= 255.0 * template.min_value))
    count, labels, stats, _ = cv2.connectedComponentsWithStats(colour.astype(np.uint8), connectivity=8)
    if count < 2:
        raise CubeNotFound("no pixel of the cube's colour in the image")
    largest = 1 + int(np.argmax(stats[1:, cv2.CC_STAT_AREA]))
    if stats[largest, cv2.CC_STAT_AREA] < template.min_area_px:
        raise CubeNotFound(f"the largest blob of the cube's colour has {stats[largest, cv2.CC_STAT_AREA]} pixels "
                           f"(fewer than {template.min_area_px})")
    return labels == largest


def blob_centre(mask: np.ndarray) -> np.ndarray:
    """(u, v) of a mask's centroid, pixel centres at integer coordinates."""
    rows, cols = np.nonzero(mask)
    return np.array([cols.mean(), rows.mean()])


def table_position(centre_px: np.ndarray, camera_matrix: np.ndarray, table_from_camera: np.ndarray,
                   height: float) -> np.ndarray:
    """(x, y) in the table frame where the ray through pixel ``centre_px`` meets the plane ``z = height``."""
    ray = pixel_rays(camera_matrix, np.array([centre_px[0]]), np.array([centre_px[1]]))
    point = intersect_plane(table_from_camera, ray, height)[0]
    if not np.all(np.isfinite(point)) or (point - table_from_camera[:3, 3]) @ table_from_camera[:3, 2] <= 0:
        raise CubeNotFound(f"the ray through pixel {np.round(centre_px, 1).tolist()} does not meet the table")
    return point[:2]
