"""A colour-histogram particle filter over elliptical regions, helped by a learned background image.

Written by hand because no library in the stack offers one (OpenCV's trackers are single-hypothesis and
cannot weigh the background image in). It follows the trackers ridge2009 builds on: particles are ellipses
(centre, velocity, scale) whose colour histograms, sampled with an Epanechnikov kernel, are compared with
the object's reference histogram by the Bhattacharyya distance (Pérez et al. 2002); the same region of the
background image gives a second histogram, and a hypothesis that merely looks like the background is
penalised (Kristan et al.). The dynamics mix a nearly-constant-velocity model with a random walk, so a few
particles suffice both while the object is pushed and when it stops suddenly. Everything is vectorised:
all particles' histograms come from one ``np.bincount`` over quantised colours.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np

from converters.perception.colour import bhattacharyya_distance


@dataclass(frozen=True)
class TrackerParams:
    """Particle filter tuning; recorded in the table's provenance."""

    particles: int = 150
    grid: int = 13
    likelihood_sigma: float = 0.12
    background_weight: float = 0.5
    position_noise: float = 0.06
    velocity_noise: float = 0.04
    random_walk_fraction: float = 0.3
    random_walk_noise: float = 0.15
    scale_noise: float = 0.02
    scale_limits: tuple[float, float] = (0.75, 1.3)

    def as_dict(self) -> dict[str, object]:
        """The parameters as a JSON-ready dict."""
        return asdict(self)


@dataclass(frozen=True)
class Ellipse:
    """An image ellipse: centre (u, v) in pixels, semi-axes in pixels, angle in radians."""

    u: float
    v: float
    major: float
    minor: float
    angle: float

    def bounding_box(self, scale: float = 1.0) -> tuple[int, int, int, int]:
        """(x, y, width, height) of the axis-aligned box around the ellipse grown by ``scale``."""
        c, s = np.cos(self.angle), np.sin(self.angle)
        half_w = scale * np.hypot(self.major * c, self.minor * s)
        half_h = scale * np.hypot(self.major * s, self.minor * c)
        x0, y0 = int(np.floor(self.u - half_w)), int(np.floor(self.v - half_h))
        return x0, y0, int(np.ceil(self.u + half_w)) - x0 + 1, int(np.ceil(self.v + half_h)) - y0 + 1


@dataclass(frozen=True)
class Estimate:
    """The tracker's estimate for one frame and its confidence (Bhattacharyya coefficient, 0..1)."""

    ellipse: Ellipse
    confidence: float


def ellipse_from_mask(mask: np.ndarray) -> Ellipse:
    """The ellipse with a mask's centroid and second moments (semi-axes 2·sqrt of the eigenvalues)."""
    rows, cols = np.nonzero(mask)
    if len(rows) < 3:
        raise ValueError(f"a mask of {len(rows)} pixels has no ellipse")
    centre = np.array([cols.mean(), rows.mean()])
    covariance = np.cov(np.stack([cols, rows]).astype(np.float64))
    values, vectors = np.linalg.eigh(covariance)
    major, minor = 2.0 * np.sqrt(np.maximum(values[::-1], 0.25))
    angle = float(np.arctan2(vectors[1, 1], vectors[0, 1]))
    return Ellipse(float(centre[0]), float(centre[1]), float(major), float(minor), angle)


class ParticleFilterTracker:
    """Tracks one ellipse through frames of quantised colours (``ColourBins.quantise`` output).

    ``background_bins`` is the quantised background image; pixels where the background is unknown (where
    the object stood while it was learned) hold ``bin_count``, an extra bin no frame pixel falls into.
    """

    def __init__(self, first_bins: np.ndarray, background_bins: np.ndarray, start: Ellipse, bin_count: int,
                 params: TrackerParams | None = None, seed: int = 0) -> None:
        self.params = params or TrackerParams()
        self._rng = np.random.default_rng(seed)
        self._bin_count = bin_count + 1
        self._background = background_bins
        self._shape = first_bins.shape
        self._size = float(np.sqrt(start.major * start.minor))
        self._start = start
        # Sample points on a grid inside the unit disk, weighted by the Epanechnikov kernel.
        axis = (np.arange(self.params.grid) + 0.5) / self.params.grid * 2.0 - 1.0
        gx, gy = np.meshgrid(axis, axis)
        inside = gx**2 + gy**2 < 1.0
        unit = np.column_stack([gx[inside], gy[inside]])
        self._kernel = 1.0 - (unit**2).sum(axis=1)
        self._kernel /= self._kernel.sum()
        c, s = np.cos(start.angle), np.sin(start.angle)
        self._offsets = unit * [start.major, start.minor] @ np.array([[c, s], [-s, c]])
        n = self.params.particles
        # State per particle: u, v, du, dv (pixels per frame), scale.
        self._state = np.zeros((n, 5))
        self._state[:, 0], self._state[:, 1], self._state[:, 4] = start.u, start.v, 1.0
        self._weights = np.full(n, 1.0 / n)
        self._reference = self._histograms(first_bins, self._state[:1])[0]

    def step(self, bins: np.ndarray) -> Estimate:
        """Predict, weigh against frame ``bins``, estimate, and resample when the weights degenerate."""
        if bins.shape != self._shape:
            raise ValueError(f"frame of shape {bins.shape}, the tracker was started on {self._shape}")
        self._predict()
        hypotheses = self._histograms(bins, self._state)
        backgrounds = self._histograms(self._background, self._state)
        d_object = bhattacharyya_distance(hypotheses, self._reference)
        d_background = bhattacharyya_distance(hypotheses, backgrounds)
        score = -(d_object**2 - self.params.background_weight * d_background**2)
        log_weights = np.log(self._weights) + score / (2.0 * self.params.likelihood_sigma**2)
        log_weights -= log_weights.max()
        weights = np.exp(log_weights)
        self._weights = weights / weights.sum()
        mean = self._weights @ self._state
        estimate_histogram = self._histograms(bins, mean[None])[0]
        confidence = 1.0 - float(bhattacharyya_distance(estimate_histogram, self._reference)) ** 2
        if 1.0 / np.sum(self._weights**2) < 0.5 * len(self._weights):
            self._resample()
        start = self._start
        return Estimate(Ellipse(float(mean[0]), float(mean[1]), start.major * mean[4], start.minor * mean[4],
                                start.angle), confidence)

    def _predict(self) -> None:
        p, state, rng = self.params, self._state, self._rng
        n = len(state)
        walkers = rng.random(n) < p.random_walk_fraction
        noise = rng.standard_normal((n, 5))
        state[:, 2:4] += noise[:, 2:4] * p.velocity_noise * self._size
        state[walkers, 2:4] = 0.0
        step = np.where(walkers[:, None], noise[:, :2] * p.random_walk_noise * self._size,
                        state[:, 2:4] + noise[:, :2] * p.position_noise * self._size)
        state[:, :2] += step
        state[:, 4] = np.clip(state[:, 4] * np.exp(noise[:, 4] * p.scale_noise), *p.scale_limits)

    def _histograms(self, bins: np.ndarray, states: np.ndarray) -> np.ndarray:
        """Kernel-weighted colour histograms (rows sum to 1) of the ellipses of ``states``."""
        height, width = bins.shape
        points = states[:, None, :2] + states[:, None, 4:5] * self._offsets[None]
        cols = np.clip(np.rint(points[..., 0]).astype(np.int64), 0, width - 1)
        rows = np.clip(np.rint(points[..., 1]).astype(np.int64), 0, height - 1)
        index = bins[rows, cols] + np.arange(len(states))[:, None] * self._bin_count
        weights = np.broadcast_to(self._kernel, index.shape)
        counts = np.bincount(index.ravel(), weights=weights.ravel(), minlength=len(states) * self._bin_count)
        return counts.reshape(len(states), self._bin_count)

    def _resample(self) -> None:
        """Systematic resampling."""
        n = len(self._weights)
        positions = (self._rng.random() + np.arange(n)) / n
        cumulative = np.cumsum(self._weights)
        cumulative[-1] = 1.0
        self._state = self._state[np.searchsorted(cumulative, positions)]
        self._weights = np.full(n, 1.0 / n)
