"""Global object motion features in table coordinates (ridge2009 section 4.2.1).

The tracker's image positions are projected onto the horizontal plane through the object's centre (the
table plane raised by half the object's height) with the camera's intrinsics and its pose in the table
frame. The track is smoothed (a Gaussian over time) before distances and velocities are
taken, so tracker jitter does not add up into the path length.
"""

from __future__ import annotations

import cv2
import numpy as np

from converters.perception.geometry import intersect_plane, pixel_rays

MOTION_FEATURES = (
    "distance_x", "distance_y", "distance", "mean_velocity_x", "mean_velocity_y", "velocity_var_x",
    "velocity_var_y", "final_x", "final_y",
)


def table_track(pixels: np.ndarray, camera_matrix: np.ndarray, table_from_camera: np.ndarray,
                height: float) -> np.ndarray:
    """(N, 2) table-frame x, y of image points (N, 2: u, v) on the plane ``z = height``."""
    rays = pixel_rays(camera_matrix, pixels[:, 0], pixels[:, 1])
    return intersect_plane(table_from_camera, rays, height)[:, :2]


def smooth(track: np.ndarray, sigma_frames: float = 2.0) -> np.ndarray:
    """An (N, 2) track smoothed over time by a Gaussian of ``sigma_frames`` (OpenCV). The ends are padded
    by point reflection, so a track that is still moving at an end keeps its trend there."""
    radius = int(np.ceil(3 * sigma_frames))
    pad = min(radius, len(track) - 1)
    padded = np.pad(np.asarray(track, dtype=np.float64), ((pad, pad), (0, 0)), mode="reflect", reflect_type="odd")
    blurred = cv2.GaussianBlur(padded.reshape(-1, 1, 2), (1, 2 * radius + 1), sigmaX=0.0, sigmaY=sigma_frames,
                               borderType=cv2.BORDER_REPLICATE)
    return blurred.reshape(-1, 2)[pad:len(padded) - pad]


def motion_features(times_s: np.ndarray, track: np.ndarray, start: int) -> dict[str, float]:
    """The nine motion features of an (N, 2) table-frame track sampled at ``times_s``.

    Distances are path lengths of the smoothed track over the whole video; velocities (finite differences
    of the smoothed track) are averaged from frame ``start`` (the start of motion) to the end; the final
    position is the smoothed track's last point.
    """
    if len(track) != len(times_s) or len(track) < 2:
        raise ValueError(f"a track needs at least two positions with times, got {len(track)} and "
                         f"{len(times_s)}")
    smoothed = smooth(track)
    steps = np.diff(smoothed, axis=0)
    velocities = steps / np.diff(times_s)[:, None]
    moving = velocities[min(max(start, 0), len(velocities) - 1):]
    return {
        "distance_x": float(np.abs(steps[:, 0]).sum()),
        "distance_y": float(np.abs(steps[:, 1]).sum()),
        "distance": float(np.hypot(steps[:, 0], steps[:, 1]).sum()),
        "mean_velocity_x": float(moving[:, 0].mean()),
        "mean_velocity_y": float(moving[:, 1].mean()),
        "velocity_var_x": float(moving[:, 0].var()),
        "velocity_var_y": float(moving[:, 1].var()),
        "final_x": float(smoothed[-1, 0]),
        "final_y": float(smoothed[-1, 1]),
    }
