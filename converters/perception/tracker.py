"""A colour-histogram particle filter over elliptical regions, helped by a learned background image.

Written by hand because no library in the stack offers one (OpenCV's trackers are single-hypothesis and
cannot weigh the background image in). It follows the trackers ridge2009 builds on: particles are ellipses
(centre, velocity, scale) whose colour histograms, sampled with an Epanechnikov kernel (one per part of a
4 × 2 division of the ellipse), are compared with the object's reference histograms by the Bhattacharyya distance (Pérez
et al. 2002). The same region of the background image gives a second histogram, and the likelihood is
weighed by the odds that the region looks more like the object than like the background there: a
hypothesis that merely looks like the background is penalised (after Kristan et al.), one that only differs
from it (the moving arm) gains nothing. The dynamics mix a nearly-constant-velocity model with a random
walk, so a few particles suffice both while the object is pushed and when it stops suddenly. Everything is
vectorised: all particles' histograms come from one ``np.bincount`` over quantised colours.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import asdict, dataclass

import numpy as np


@dataclass(frozen=True)
class TrackerParams:
    """Particle filter tuning; recorded in the table's provenance."""

    particles: int = 150
    grid: int = 13
    parts: tuple[int, int] = (4, 2)
    likelihood_sigma: float = 0.12
    background_weight: float = 1.0
    position_noise: float = 0.06
    velocity_noise: float = 0.04
    random_walk_fraction: float = 0.3
    random_walk_noise: float = 0.15
    scale_noise: float = 0.01
    scale_limits: tuple[float, float] = (0.85, 1.15)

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
    ``perspective(u, v)``, when given, is the object's image scale at centres (u, v) relative to its start
    (known from the camera's geometry when the object moves on a plane); each particle's own scale is then
    a small correction on top of it.
    """

    def __init__(self, first_bins: np.ndarray, background_bins: np.ndarray, start: Ellipse, bin_count: int,
                 params: TrackerParams | None = None, seed: int = 0,
                 perspective: Callable[[np.ndarray, np.ndarray], np.ndarray] | None = None) -> None:
        self.params = params or TrackerParams()
        self._perspective = perspective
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
        # The ellipse is cut into parts (along its major and minor axes), each with its own histogram: the
        # layout of colours then pins the ellipse down on an evenly coloured object, where one histogram
        # would let it slide.
        along, across = self.params.parts
        column = np.minimum(((unit[:, 0] + 1) / 2 * along).astype(int), along - 1)
        row = np.minimum(((unit[:, 1] + 1) / 2 * across).astype(int), across - 1)
        self._part = column * across + row
        self._parts = along * across
        self._kernel = 1.0 - (unit**2).sum(axis=1)
        self._kernel /= np.bincount(self._part, weights=self._kernel)[self._part]
        c, s = np.cos(start.angle), np.sin(start.angle)
        self._offsets = unit * [start.major, start.minor] @ np.array([[c, s], [-s, c]])
        n = self.params.particles
        # State per particle: u, v, du, dv (pixels per frame), scale.
        self._state = np.zeros((n, 5))
        self._state[:, 0], self._state[:, 1], self._state[:, 4] = start.u, start.v, 1.0
        self._weights = np.full(n, 1.0 / n)
        self._root_reference = np.sqrt(self._histograms(first_bins, self._state[:1], np.ones(1))[0])

    def step(self, bins: np.ndarray) -> Estimate:
        """Predict, weigh against frame ``bins``, estimate, and resample when the weights degenerate."""
        if bins.shape != self._shape:
            raise ValueError(f"frame of shape {bins.shape}, the tracker was started on {self._shape}")
        self._predict()
        scales = self._scales(self._state)
        hypotheses = self._histograms(bins, self._state, scales)
        backgrounds = self._histograms(self._background, self._state, scales)
        scale = 2.0 * self.params.likelihood_sigma**2
        # Squared Bhattacharyya distances 1 - Σ sqrt(p q), averaged over the ellipse's parts.
        root = np.sqrt(hypotheses)
        d_object = (1.0 - (root * self._root_reference).sum(axis=2)).clip(0.0).mean(axis=1) / scale
        d_background = (1.0 - (root * np.sqrt(backgrounds)).sum(axis=2)).clip(0.0).mean(axis=1) / scale
        # Object likelihood times the odds that the region is the object rather than the background.
        log_likelihood = -d_object - self.params.background_weight * np.logaddexp(0.0, d_object - d_background)
        log_weights = np.log(self._weights) + log_likelihood
        log_weights -= log_weights.max()
        weights = np.exp(log_weights)
        self._weights = weights / weights.sum()
        mean = self._weights @ self._state
        estimate_histogram = self._histograms(bins, mean[None], self._scales(mean[None]))[0]
        confidence = float((np.sqrt(estimate_histogram) * self._root_reference).sum(axis=1).mean())
        if 1.0 / np.sum(self._weights**2) < 0.5 * len(self._weights):
            self._resample()
        start, scale = self._start, float(self._scales(mean[None])[0])
        return Estimate(Ellipse(float(mean[0]), float(mean[1]), start.major * scale, start.minor * scale,
                                start.angle), confidence)

    def _scales(self, states: np.ndarray) -> np.ndarray:
        """The image scale of each state's ellipse: its own factor times the perspective's, if any."""
        if self._perspective is None:
            return states[:, 4]
        return states[:, 4] * self._perspective(states[:, 0], states[:, 1])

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

    def _histograms(self, bins: np.ndarray, states: np.ndarray, scales: np.ndarray) -> np.ndarray:
        """Kernel-weighted colour histograms, (states, parts, bins) each summing to 1, of the ellipses of
        ``states`` at image ``scales``."""
        height, width = bins.shape
        points = states[:, None, :2] + scales[:, None, None] * self._offsets[None]
        cols = np.clip(np.rint(points[..., 0]).astype(np.int64), 0, width - 1)
        rows = np.clip(np.rint(points[..., 1]).astype(np.int64), 0, height - 1)
        group = np.arange(len(states))[:, None] * self._parts + self._part[None]
        index = bins[rows, cols] + group * self._bin_count
        weights = np.broadcast_to(self._kernel, index.shape)
        size = len(states) * self._parts * self._bin_count
        counts = np.bincount(index.ravel(), weights=weights.ravel(), minlength=size)
        return counts.reshape(len(states), self._parts, self._bin_count)

    def _resample(self) -> None:
        """Systematic resampling."""
        n = len(self._weights)
        positions = (self._rng.random() + np.arange(n)) / n
        cumulative = np.cumsum(self._weights)
        cumulative[-1] = 1.0
        self._state = self._state[np.searchsorted(cumulative, positions)]
        self._weights = np.full(n, 1.0 / n)
