"""Streaming analysis of a push's front-camera video: tracking, motion start and appearance change.

Frames arrive one at a time. The first ``learning_frames`` are kept to learn the background image; then
the object is segmented in the first frame by a graph cut seeded with the stereo segmentation projected
into this camera, the particle filter and the appearance meter start, and every later frame is processed
and dropped. Only per-frame scalars (times, image positions, foreground areas, histogram differences)
accumulate, and the last frame, which a graph cut seeded by the tracker's last ellipse segments at the end.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import asdict, dataclass, field

import cv2
import numpy as np

from converters.perception.appearance import AppearanceMeter, AppearanceParams
from converters.perception.background import BackgroundModel, motion_start
from converters.perception.colour import ColourBins
from converters.perception.geometry import apply, intersect_plane, invert, pixel_rays, project
from converters.perception.segmentation import Segmentation, SegmentationError, graph_cut
from converters.perception.tracker import Ellipse, ParticleFilterTracker, TrackerParams, ellipse_from_mask


@dataclass(frozen=True)
class VideoParams:
    """Tuning of the video analysis; recorded in the table's provenance."""

    learning_frames: int = 8
    min_frames: int = 10
    expansion_fraction: float = 0.25
    unknown_margin_px: int = 3
    seed_band_px: int = 10
    grabcut_iterations: int = 4
    final_core: float = 0.4
    final_grow: float = 1.3
    final_search_scale: float = 2.2
    colour: ColourBins = field(default_factory=ColourBins)
    tracker: TrackerParams = field(default_factory=TrackerParams)
    appearance: AppearanceParams = field(default_factory=AppearanceParams)

    def as_dict(self) -> dict[str, object]:
        """The parameters as a JSON-ready dict."""
        return asdict(self)


@dataclass(frozen=True)
class CameraModel:
    """The front camera: intrinsics, its pose in the stereo camera's and the table's frames, and the
    stereo camera's pose in the table frame."""

    matrix: np.ndarray
    colour_from_stereo: np.ndarray
    table_from_colour: np.ndarray
    table_from_stereo: np.ndarray


@dataclass(frozen=True)
class VideoResult:
    """Per-frame outputs of the analysis."""

    times_ns: np.ndarray
    centres_px: np.ndarray
    """(N, 2) tracker ellipse centres (u, v)."""
    foreground_areas: np.ndarray
    motion_start: int
    appearance: tuple[float, float, float]
    """Mean colour difference, mean edge difference, their product."""
    first_mask: np.ndarray
    final_mask: np.ndarray
    """The object in the last frame: a graph cut seeded by the tracker's last ellipse."""
    final_scale: float
    """The tracker's image scale of the object in the last frame, relative to the first."""


class VideoAnalysis:
    """Feed frames with :meth:`add`, then call :meth:`finish`. :attr:`camera` must be set before the
    learning frames are complete (a camera_info may follow its first image)."""

    def __init__(self, segmentation: Segmentation, params: VideoParams, seed: int) -> None:
        self.params = params
        self.camera: CameraModel | None = None
        self._segmentation = segmentation
        self._seed = seed
        self._pending: list[tuple[int, np.ndarray]] = []
        self._times: list[int] = []
        self._centres: list[tuple[float, float]] = []
        self._areas: list[int] = []
        self._tracker: ParticleFilterTracker | None = None
        self._appearance: AppearanceMeter | None = None
        self._background: BackgroundModel | None = None
        self._first_mask: np.ndarray | None = None
        self._last: tuple[np.ndarray, Ellipse] | None = None
        self._start_major = 1.0

    def add(self, time_ns: int, frame: np.ndarray) -> None:
        """Process one ``rgb8`` frame (frames must come in time order)."""
        if self._tracker is None:
            self._pending.append((time_ns, frame.copy()))
            if len(self._pending) >= self.params.learning_frames:
                self._start()
            return
        self._process(time_ns, frame)

    def finish(self) -> VideoResult:
        """The per-frame results; raises SegmentationError when there were too few frames."""
        if self._tracker is None:
            if len(self._pending) < self.params.min_frames:
                raise SegmentationError(f"only {len(self._pending)} video frames in the trial "
                                        f"(need at least {self.params.min_frames})")
            self._start()
        if len(self._times) < self.params.min_frames:
            raise SegmentationError(f"only {len(self._times)} video frames in the trial "
                                    f"(need at least {self.params.min_frames})")
        assert self._appearance is not None and self._first_mask is not None and self._last is not None
        object_area = float(np.count_nonzero(self._first_mask))
        start = motion_start(self._areas, self.params.learning_frames,
                             self.params.expansion_fraction * object_area)
        return VideoResult(times_ns=np.array(self._times, dtype=np.int64), centres_px=np.array(self._centres),
                           foreground_areas=np.array(self._areas), motion_start=start,
                           appearance=self._appearance.features(start), first_mask=self._first_mask,
                           final_mask=self._final_mask(*self._last),
                           final_scale=self._last[1].major / self._start_major)

    def _start(self) -> None:
        p = self.params
        if self.camera is None:
            raise SegmentationError("no camera_info for the video frames")
        frames = self._pending
        self._background = BackgroundModel([f for _, f in frames[: p.learning_frames]])
        first = frames[0][1]
        mask = self._first_frame_mask(first)
        self._first_mask = mask
        bins = p.colour.quantise(first)
        unknown = cv2.dilate(mask.astype(np.uint8), np.ones((2 * p.unknown_margin_px + 1,) * 2, np.uint8)) > 0
        background_bins = p.colour.quantise(self._background.image)
        background_bins[unknown] = p.colour.count
        start = ellipse_from_mask(mask)
        self._start_major = start.major
        self._tracker = ParticleFilterTracker(bins, background_bins, start, p.colour.count, p.tracker,
                                              seed=self._seed, perspective=self._perspective(start))
        self._appearance = AppearanceMeter(bins, mask, p.colour.count, p.appearance)
        self._pending = []
        for time_ns, frame in frames:
            self._process(time_ns, frame)

    def _process(self, time_ns: int, frame: np.ndarray) -> None:
        assert self._tracker is not None and self._appearance is not None and self._background is not None
        bins = self.params.colour.quantise(frame)
        estimate = self._tracker.step(bins)
        centre = (estimate.ellipse.u, estimate.ellipse.v)
        grey = cv2.cvtColor(frame, cv2.COLOR_RGB2GRAY)
        self._appearance.update(bins, grey, centre, estimate.ellipse.major / self._start_major)
        self._times.append(time_ns)
        self._centres.append(centre)
        self._last = (frame, estimate.ellipse)
        self._areas.append(int(np.count_nonzero(self._background.foreground(frame))))

    def _final_mask(self, frame: np.ndarray, ellipse: Ellipse) -> np.ndarray:
        """The object in the last frame: grabCut seeded by the tracker's ellipse (sure inside its core,
        probable inside it grown a little, undecided around it)."""
        p = self.params
        trimap = np.full(frame.shape[:2], cv2.GC_BGD, np.uint8)
        for scale, label in ((p.final_search_scale, cv2.GC_PR_BGD), (p.final_grow, cv2.GC_PR_FGD),
                             (p.final_core, cv2.GC_FGD)):
            axes = (max(1, round(ellipse.major * scale)), max(1, round(ellipse.minor * scale)))
            cv2.ellipse(trimap, (round(ellipse.u), round(ellipse.v)), axes, np.degrees(ellipse.angle), 0, 360,
                        int(label), -1)
        return graph_cut(np.ascontiguousarray(frame[..., ::-1]), trimap, p.grabcut_iterations, self._seed)

    def _perspective(self, start: Ellipse) -> Callable[[np.ndarray, np.ndarray], np.ndarray]:
        """Image scale at centres (u, v) relative to the start, for an object moving on the table: the
        inverse ratio of the depths at which the rays meet the plane through the object's centre."""
        camera = self.camera
        assert camera is not None
        height = float(apply(camera.table_from_stereo, self._segmentation.centre()[None])[0, 2])
        colour_from_table = invert(camera.table_from_colour)

        def depth(u: np.ndarray, v: np.ndarray) -> np.ndarray:
            points = intersect_plane(camera.table_from_colour, pixel_rays(camera.matrix, u, v), height)
            return apply(colour_from_table, points)[:, 2]

        start_depth = float(depth(np.array([start.u]), np.array([start.v]))[0])
        return lambda u, v: start_depth / np.maximum(depth(u, v), 1e-3)

    def _first_frame_mask(self, frame: np.ndarray) -> np.ndarray:
        """The object in the first frame: grabCut seeded by the stereo segmentation seen from this camera.

        The object's range points and their feet on the table plane bound it (for the convex objects of
        the protocol), so their projected convex hull is the probable foreground.
        """
        p, segmentation, camera = self.params, self._segmentation, self.camera
        assert camera is not None
        feet = segmentation.points - np.outer(segmentation.plane.heights(segmentation.points),
                                              segmentation.plane.normal)
        solid = apply(camera.colour_from_stereo, np.vstack([segmentation.points, feet]))
        if np.any(solid[:, 2] <= 0):
            raise SegmentationError("the object is behind the front camera")
        pixels = project(camera.matrix, solid).astype(np.float32)
        hull = cv2.convexHull(pixels).astype(np.int32)
        height, width = frame.shape[:2]
        probable = np.zeros((height, width), np.uint8)
        cv2.fillConvexPoly(probable, hull, 1)
        if not probable.any():
            raise SegmentationError("the stereo segmentation projects outside the front camera's image")
        band = cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (2 * p.seed_band_px + 1,) * 2)
        trimap = np.full((height, width), cv2.GC_BGD, np.uint8)
        trimap[cv2.dilate(probable, band) > 0] = cv2.GC_PR_BGD
        trimap[probable > 0] = cv2.GC_PR_FGD
        trimap[cv2.erode(probable, band) > 0] = cv2.GC_FGD
        return graph_cut(np.ascontiguousarray(frame[..., ::-1]), trimap, p.grabcut_iterations, self._seed)
