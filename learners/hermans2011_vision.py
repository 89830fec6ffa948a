"""hermans2011 texton and dense-SIFT features (paper §IV-A, spec §5): Leung–Malik texton responses, dense SIFT,
and the bag-of-words vocabularies that turn them into histograms.

Texton and SIFT histograms depend on a vocabulary learned by k-means on the *training* images of a split, so they
are part of the split's fitted state, not of the feature table: they live with the learner (the converter stores
the pictures and their LAB histograms, ``converters.hermans2011``). :func:`extract` computes an image's
vocabulary-free descriptors once (:class:`ImageDescriptors`, cached by :class:`DescriptorCache`), and
:class:`VisualVocabulary` (a scikit-learn transformer) is fitted on the training images' descriptors and maps any
image to its two histograms. :func:`split_views` (on a converted table) or :func:`fold_histograms` (on
descriptors) is the one call a learner makes per split.

Hand-written, as no library provides them: the Leung–Malik bank (Leung & Malik, IJCV 2001; the equations of
Varma & Zisserman's ``makeLMfilters.m``) and dense SIFT (OpenCV's descriptor, computed vlfeat-dsift style for the
whole grid at once: OpenCV's own ``SIFT.compute`` takes 13 s an image, and vlfeat is not installable from PyPI).
"""

from __future__ import annotations

import dataclasses
import hashlib
import io
import json
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import cv2
import numpy as np
from sklearn.base import BaseEstimator, TransformerMixin, clone
from sklearn.cluster import MiniBatchKMeans
from sklearn.utils.validation import check_is_fitted, check_random_state
from threadpoolctl import threadpool_limits

from afford_data.provenance import write_atomic

PICTURE_COLUMN = "image_jpeg"
"""The column of a converted table (``afford_data.schemas.HERMANS2011_IMAGES``) holding each row's picture."""
N_TEXTONS = 256
N_SIFT_WORDS = 512
LM_SUPPORT = 49
LM_ORIENTATIONS = 6
LM_DERIVATIVE_SCALES = tuple(np.sqrt(2.0) ** k for k in (1, 2, 3))
LM_BLOB_SCALES = tuple(np.sqrt(2.0) ** k for k in (1, 2, 3, 4))
LM_ELONGATION = 3.0


@dataclass(frozen=True)
class FeatureParams:
    """The parameters of the image features (the converter's and the learner's; in their provenance)."""

    texton_stride: int = 6
    """Texton responses are kept on a grid of every ``texton_stride``-th pixel in x and y: the histogram is of
    those pixels (a regular sample; every pixel of a 768 × 480 image would be 17 MB of responses to cache)."""
    sift_step: int = 8
    """Dense-SIFT grid spacing in pixels (paper: 8)."""
    sift_sizes: tuple[float, ...] = (8.0, 12.0, 16.0, 24.0)
    """Keypoint diameters of the four scales (paper: four scales; their sizes are not given)."""
    max_fit_descriptors: int = 50_000
    """k-means samples at most this many descriptors of the training images per vocabulary."""
    version: int = 2
    """The descriptor algorithms' version, in the cache key and the provenance: 1 was OpenCV's ``SIFT.compute``,
    2 the hand-written :func:`dense_sift` (phow-style smoothing per cell size) and :func:`strided_responses`."""

    def as_dict(self) -> dict[str, Any]:
        """JSON-ready parameters."""
        return dataclasses.asdict(self)


PARAMS = FeatureParams()


# --- the Leung–Malik filter bank ----------------------------------------------------------------------------


def _gauss1d(sigma: float, x: np.ndarray, order: int) -> np.ndarray:
    """A 1-D Gaussian of standard deviation ``sigma`` at ``x``, or its first or second derivative."""
    variance = sigma * sigma
    g = np.exp(-x * x / (2 * variance)) / np.sqrt(2 * np.pi * variance)
    if order == 1:
        return -g * x / variance
    if order == 2:
        return g * (x * x - variance) / (variance * variance)
    return g


def _zero_mean_unit_l1(f: np.ndarray) -> np.ndarray:
    f = f - f.mean()
    return f / np.abs(f).sum()


def lm_filter_bank(support: int = LM_SUPPORT) -> np.ndarray:
    """The 48 Leung–Malik filters, (48, support, support) float32, in ``makeLMfilters`` order: first Gaussian
    derivatives at 3 scales × 6 orientations (scale-major), then second derivatives likewise, then 8 Laplacians of
    Gaussian (σ and 3σ for σ = √2 … 4) and 4 Gaussians (σ = √2 … 4).

    Orientation ``k`` (angle θ = kπ/6, measured from the image's x axis towards its rows): the filter is
    elongated (σ along it ``LM_ELONGATION`` × the σ across) along (cos θ, sin θ) in (column, row) coordinates
    and differentiates across it, so it responds most to an edge or bar running at θ. Derivative filters and
    LoGs are zero-mean with unit L1 norm; Gaussians sum to 1 (``makeLMfilters`` also subtracts their mean,
    which would make them band-pass filters). Values below float32's smallest normal number are 0."""
    half = (support - 1) / 2
    cols, rows = np.meshgrid(np.arange(support) - half, np.arange(support) - half)
    filters = []
    for order in (1, 2):
        for sigma in LM_DERIVATIVE_SCALES:
            for k in range(LM_ORIENTATIONS):
                theta = np.pi * k / LM_ORIENTATIONS
                along = cols * np.cos(theta) + rows * np.sin(theta)
                across = -cols * np.sin(theta) + rows * np.cos(theta)
                filters.append(_zero_mean_unit_l1(_gauss1d(LM_ELONGATION * sigma, along, 0)
                                                  * _gauss1d(sigma, across, order)))
    radius2 = cols * cols + rows * rows
    for sigma in (*LM_BLOB_SCALES, *(3 * s for s in LM_BLOB_SCALES)):
        log = (radius2 - 2 * sigma * sigma) / sigma**4 * np.exp(-radius2 / (2 * sigma * sigma))
        filters.append(_zero_mean_unit_l1(log))
    for sigma in LM_BLOB_SCALES:
        gaussian = np.exp(-radius2 / (2 * sigma * sigma))
        filters.append(gaussian / gaussian.sum())
    bank = np.stack(filters).astype(np.float32)
    bank[np.abs(bank) < np.finfo(np.float32).tiny] = 0  # the Gaussians' far tails: subnormals slow products 3x
    return bank


LM_BANK = lm_filter_bank()


def _standardised(gray: np.ndarray) -> np.ndarray:
    """``gray`` as zero-mean, unit-variance float32 (exposure and white balance change between views)."""
    image = np.asarray(gray, dtype=np.float32)
    return (image - image.mean()) / max(float(image.std()), 1e-6)


def filter_responses(gray: np.ndarray, bank: np.ndarray = LM_BANK) -> np.ndarray:
    """The bank's responses at every pixel of ``gray`` (H, W), (H, W, n_filters) float32: the image is first
    made zero-mean and unit-variance, borders reflected. ``cv2.filter2D`` correlates (a convolution with the
    flipped filter: the same magnitudes) and switches to a DFT for kernels this large."""
    image = _standardised(gray)
    return np.stack([cv2.filter2D(image, cv2.CV_32F, f, borderType=cv2.BORDER_REFLECT) for f in bank], axis=-1)


def strided_responses(gray: np.ndarray, stride: int, bank: np.ndarray = LM_BANK) -> np.ndarray:
    """:func:`filter_responses` at every ``stride``-th pixel in x and y from ``stride // 2`` on only, (h, w,
    n_filters) float32 (the same values to float rounding): the filters times the patches around the kept pixels,
    one matrix product per block of rows (16x less CPU than filtering the whole image, at stride 6)."""
    support = bank.shape[1]
    half = support // 2
    padded = cv2.copyMakeBorder(_standardised(gray), half, half, half, half, cv2.BORDER_REFLECT)
    patches = np.lib.stride_tricks.sliding_window_view(padded, (support, support))[stride // 2::stride,
                                                                                  stride // 2::stride]
    filters = np.ascontiguousarray(bank.reshape(len(bank), -1).T)  # (support², n_filters)
    responses = np.empty((*patches.shape[:2], len(bank)), dtype=np.float32)
    block = max(1, 2048 // max(patches.shape[1], 1))  # rows of patches a product: 2048 patches, 20 MB
    with threadpool_limits(1):  # as in BagOfWords: more BLAS threads only spin on 2 busy cores
        for row in range(0, patches.shape[0], block):
            rows = patches[row:row + block]
            np.matmul(rows.reshape(-1, len(filters)), filters, out=responses[row:row + block].reshape(-1, len(bank)))
    return responses


# --- SIFT ---------------------------------------------------------------------------------------


SIFT_BIN_FACTOR = 1.5
"""A keypoint of size s gets 4 × 4 spatial bins ``SIFT_BIN_FACTOR`` · s pixels wide: OpenCV's geometry (its
``SIFT_DESCR_SCL_FCTR`` 3 × the keypoint's scale s / 2), so the descriptors are the ones ``SIFT.compute`` gave."""
SIFT_SMOOTHING = 6.0
"""For bins b pixels wide the image is smoothed by σ = √((b / ``SIFT_SMOOTHING``)² − 0.5²) before its gradients
are taken (vlfeat ``vl_phow``'s magnif 6; 0.5 the camera's own blur)."""
SIFT_WINDOW = 2.0
"""σ of the Gaussian window centred on the keypoint that weights every pixel, in bins (OpenCV's d / 2)."""
SIFT_CLIP = 0.2
SIFT_SCALE = 512.0
"""SIFT normalisation: unit L2 norm, components clipped at ``SIFT_CLIP``, unit norm again, × ``SIFT_SCALE`` and
saturated to 0–255 (OpenCV's ``SIFT_DESCR_MAG_THR`` and ``SIFT_INT_DESCR_FCTR``)."""
SIFT_ORIENTATIONS = 8
SIFT_CELLS = 4


def sift_grid(shape: tuple[int, int], step: float, sizes: Sequence[float]) -> tuple[np.ndarray, np.ndarray]:
    """The dense grid's keypoint centres: columns ``xs`` and rows ``ys`` every ``step`` pixels, inset by half the
    largest size (each keypoint's disc lies inside the image; the descriptor's bins reach further)."""
    margin = max(sizes) / 2
    height, width = shape
    return np.arange(margin, width - margin + 1e-9, step), np.arange(margin, height - margin + 1e-9, step)


def orientation_energy(image: np.ndarray, sigma: float) -> np.ndarray:
    """The gradient magnitude of ``image`` (H, W) float32 smoothed by ``sigma``, shared between the two nearest
    of 8 orientation bins by linear interpolation: (8, H, W) float32. Bin k holds gradients pointing k · 45°
    counterclockwise from +x as the picture is seen (rows grow downwards; OpenCV's convention). Central
    differences, zero on the border pixels (OpenCV's SIFT skips them)."""
    smooth = cv2.GaussianBlur(image, (0, 0), sigma, borderType=cv2.BORDER_REPLICATE) if sigma > 0 else image
    dx = np.zeros_like(smooth)
    dy = np.zeros_like(smooth)
    dx[1:-1, 1:-1] = smooth[1:-1, 2:] - smooth[1:-1, :-2]
    dy[1:-1, 1:-1] = smooth[:-2, 1:-1] - smooth[2:, 1:-1]  # upwards
    magnitude, angle = cv2.cartToPolar(dx, dy)  # angle in [0, 2π), within 0.01°
    position = angle * np.float32(SIFT_ORIENTATIONS / (2 * np.pi))  # in bins, [0, 8)
    energy = np.empty((SIFT_ORIENTATIONS, *image.shape), dtype=np.float32)
    share = np.empty_like(position)
    for k in range(SIFT_ORIENTATIONS):  # eight whole-image passes, in place
        np.subtract(position, k, out=share)
        np.abs(share, out=share)
        if k == 0:  # the one bin whose neighbour lies across 2π (bin 7 is 1 from it)
            np.minimum(share, SIFT_ORIENTATIONS - share, out=share)
        np.subtract(1, share, out=share)
        np.maximum(share, 0, out=share)
        np.multiply(share, magnitude, out=energy[k])
    return energy


def _cell_weights(centres: np.ndarray, bin_size: float, length: int) -> np.ndarray:
    """(n · 4, length): for each keypoint coordinate in ``centres`` (n,) and each of its 4 cells along one axis,
    every pixel's weight along that axis: its bilinear share of the cell (the triangle 1 − |t| / b around the
    cell centre) times the Gaussian window around the keypoint (separable, so a descriptor is two products)."""
    pixels = np.arange(length)
    offset = pixels - centres[:, None]  # (n, length): from the keypoint
    window = np.exp(-0.5 * (offset / (SIFT_WINDOW * bin_size)) ** 2)
    cells = (np.arange(SIFT_CELLS) - (SIFT_CELLS - 1) / 2) * bin_size
    triangle = np.maximum(1 - np.abs(offset[:, None, :] - cells[:, None]) / bin_size, 0)  # (n, 4, length)
    return (triangle * window[:, None, :]).reshape(-1, length).astype(np.float32)


def sift_normalise(histograms: np.ndarray) -> np.ndarray:
    """SIFT's normalisation of raw (n, 128) histograms to uint8: unit L2 norm, clip at ``SIFT_CLIP``, unit norm
    again, × ``SIFT_SCALE`` rounded and saturated to 0–255 (an all-zero histogram stays zero)."""
    norms = np.sqrt(np.einsum("ij,ij->i", histograms, histograms))[:, None]
    clipped = np.minimum(histograms, SIFT_CLIP * norms)
    clipped *= SIFT_SCALE / np.maximum(np.sqrt(np.einsum("ij,ij->i", clipped, clipped)), 1e-12)[:, None]
    return np.clip(np.rint(clipped, out=clipped), 0, 255, out=clipped).astype(np.uint8)


def _bands(weights: np.ndarray, keypoints: int = 8) -> list[tuple[slice, slice]]:
    """``weights`` (n · 4, length) in blocks of ``keypoints`` keypoints' rows, each with the span of pixels where
    the block is not zero: a block reaches only ~``keypoints`` steps plus 5 cells of the image."""
    bands = []
    for start in range(0, len(weights), keypoints * SIFT_CELLS):
        block = slice(start, start + keypoints * SIFT_CELLS)
        reached = np.flatnonzero(weights[block].any(axis=0))
        bands.append((block, slice(reached[0], reached[-1] + 1) if len(reached) else slice(0, 0)))
    return bands


def cell_histograms(energy: np.ndarray, xs: np.ndarray, ys: np.ndarray, bin_size: float) -> np.ndarray:
    """The raw SIFT histograms (n, 128) float32 of the keypoints at every (``ys`` row, ``xs`` column), row-major,
    from an image's orientation energy (8, H, W): each pixel's energy goes to its 4 × 4 cells ``bin_size`` wide
    by bilinear shares, weighted by the Gaussian window. Components (row cell, column cell, orientation), as
    OpenCV's. The separable triangle filter evaluated only at the cells' centres: matrix products of the row and
    column weights (:func:`_cell_weights`) with the energy, band by band (:func:`_bands`) where they are not 0."""
    rows = _cell_weights(ys, bin_size, energy.shape[1])  # (n_y · 4, H)
    columns = _cell_weights(xs, bin_size, energy.shape[2])  # (n_x · 4, W)
    cells = np.empty((SIFT_ORIENTATIONS, len(rows), len(columns)), dtype=np.float32)
    column_bands = _bands(columns)
    with threadpool_limits(1):  # as in BagOfWords: more BLAS threads only spin on 2 busy cores (3x the CPU)
        for row_block, row_span in _bands(rows):
            strip = rows[row_block, row_span] @ energy[:, row_span]  # (8, block, W)
            for column_block, column_span in column_bands:
                cells[:, row_block, column_block] = strip[:, :, column_span] @ columns[column_block, column_span].T
    cells = cells.reshape(SIFT_ORIENTATIONS, len(ys), SIFT_CELLS, len(xs), SIFT_CELLS)
    return cells.transpose(1, 3, 2, 4, 0).reshape(-1, SIFT_CELLS * SIFT_CELLS * SIFT_ORIENTATIONS)


def dense_sift(gray: np.ndarray, step: int = PARAMS.sift_step,
               sizes: Sequence[float] = PARAMS.sift_sizes) -> np.ndarray:
    """SIFT descriptors (n, 128) uint8 on the regular grid of :func:`sift_grid`, size-major, then rows, then
    columns; orientation fixed at 0 (dense SIFT is not rotation-normalised). Cells ``SIFT_BIN_FACTOR`` · size
    wide reach past the image for keypoints near its edge, where gradients count as zero (as in OpenCV).

    Written by hand, vlfeat-dsift style: OpenCV's ``SIFT.compute`` walks every pixel of every keypoint's window
    (13 s an image at 768 × 480, 36x this), and vlfeat's dsift is not on PyPI in a usable form (cyvlfeat has no
    wheel and its source needs the VLFeat C library; vlsift's wheel wraps only the detector). Per size, the image
    smoothed for the cell size (``SIFT_SMOOTHING``) gives its orientation energy once
    (:func:`orientation_energy`), every keypoint's cells are read from it at once (:func:`cell_histograms`),
    and :func:`sift_normalise` makes the descriptors. The window is OpenCV's Gaussian on every pixel, not
    vlfeat's flat-window approximation: it is separable, so exact at no cost. With OpenCV's smoothing instead
    (σ 1.52 for every size) the descriptors are OpenCV's (cosine > 0.999)."""
    image = np.asarray(gray, dtype=np.float32)
    xs, ys = sift_grid(image.shape, step, sizes)
    if not len(xs) or not len(ys):
        return np.zeros((0, 128), dtype=np.uint8)
    histograms = []
    for size in sizes:
        bin_size = SIFT_BIN_FACTOR * size
        energy = orientation_energy(image, np.sqrt(max((bin_size / SIFT_SMOOTHING) ** 2 - 0.25, 0.0)))
        histograms.append(cell_histograms(energy, xs, ys, bin_size))
    return sift_normalise(np.concatenate(histograms))


# --- one image's descriptors, extracted once ------------------------------------------------------------------


@dataclass(frozen=True)
class ImageDescriptors:
    """What the vocabularies need of one image: texton responses on the stride grid (n, 48) float32 and dense
    SIFT descriptors (m, 128) uint8."""

    texton: np.ndarray
    sift: np.ndarray


def extract(rgb: np.ndarray, params: FeatureParams = PARAMS) -> ImageDescriptors:
    """The vocabulary-free descriptors of one RGB image (H, W, 3) uint8."""
    gray = cv2.cvtColor(np.ascontiguousarray(rgb, dtype=np.uint8), cv2.COLOR_RGB2GRAY)
    responses = strided_responses(gray, params.texton_stride)
    return ImageDescriptors(np.ascontiguousarray(responses.reshape(-1, responses.shape[-1])),
                            dense_sift(gray, params.sift_step, params.sift_sizes))


def decode_picture(data: bytes) -> np.ndarray:
    """An RGB (H, W, 3) uint8 image from a stored picture's JPEG (or PNG) bytes; ValueError when they are not
    an image."""
    pixels = cv2.imdecode(np.frombuffer(data, dtype=np.uint8), cv2.IMREAD_COLOR)
    if pixels is None:
        raise ValueError("not a PNG or JPEG image")
    return cv2.cvtColor(pixels, cv2.COLOR_BGR2RGB)


class DescriptorCache:
    """:func:`extract` of encoded images, each computed once: kept in memory, and with a ``directory`` also on
    disk as ``<sha256 of the image bytes and the parameters>.npz`` (so a second run of a learner reads them)."""

    def __init__(self, directory: Path | None = None, params: FeatureParams = PARAMS) -> None:
        self.directory = Path(directory) if directory is not None else None
        self.params = params
        self._salt = json.dumps(params.as_dict(), sort_keys=True).encode()
        self._memory: dict[str, ImageDescriptors] = {}

    def get(self, image: bytes) -> ImageDescriptors:
        """The descriptors of one encoded image."""
        key = hashlib.sha256(self._salt + image).hexdigest()
        if key in self._memory:
            return self._memory[key]
        path = self.directory / f"{key}.npz" if self.directory is not None else None
        found = None
        if path is not None and path.is_file():
            try:
                with np.load(path) as stored:
                    found = ImageDescriptors(stored["texton"], stored["sift"])
            except (OSError, ValueError, KeyError):
                found = None  # an unreadable entry is computed again
        if found is None:
            found = extract(decode_picture(image), self.params)
            if path is not None:
                buffer = io.BytesIO()
                np.savez(buffer, texton=found.texton, sift=found.sift)
                write_atomic(path, buffer.getvalue())
        self._memory[key] = found
        return found

    def many(self, images: Sequence[bytes]) -> list[ImageDescriptors]:
        """The descriptors of each encoded image, in order."""
        return [self.get(image) for image in images]


# --- vocabularies: the split's fitted state ------------------------------------------------------------------------


class BagOfWords(TransformerMixin, BaseEstimator):
    """A k-means vocabulary of local descriptors and the L1-normalised histogram of nearest words per image.

    ``fit(sets)`` takes one (n_i, d) descriptor array per *training* image and clusters at most
    ``max_fit_descriptors`` of them, sampled evenly across the images (MiniBatchKMeans, k-means++ start, seeded
    by ``random_state``); ``transform(sets)`` returns (n_images, n_words) histograms of every descriptor's
    nearest word.

    Attributes
    ----------
    kmeans_ : the fitted MiniBatchKMeans; n_fit_descriptors_ : how many descriptors it was fitted on.
    """

    def __init__(self, n_words: int = N_TEXTONS, max_fit_descriptors: int = PARAMS.max_fit_descriptors,
                 random_state: Any = None) -> None:
        self.n_words = n_words
        self.max_fit_descriptors = max_fit_descriptors
        self.random_state = random_state

    def fit(self, X: Sequence[np.ndarray], y: Any = None) -> BagOfWords:
        """Learn the vocabulary from the descriptors of the training images ``X``."""
        if len(X) == 0:
            raise ValueError("BagOfWords.fit needs the descriptors of at least one image")
        rng = check_random_state(self.random_state)
        per_image = max(1, self.max_fit_descriptors // len(X))
        sample = np.concatenate([d[rng.choice(len(d), per_image, replace=False)] if len(d) > per_image else d
                                 for d in X]).astype(np.float32)
        if len(sample) < self.n_words:
            raise ValueError(f"{len(sample)} training descriptors cannot make a vocabulary of {self.n_words} words")
        kmeans = MiniBatchKMeans(n_clusters=self.n_words, batch_size=4096, n_init=1,
                                 random_state=rng.randint(np.iinfo(np.int32).max))
        with threadpool_limits(1):  # its small BLAS calls only spin on more threads: 5x slower on 2 busy cores
            self.kmeans_ = kmeans.fit(sample)
        self.n_fit_descriptors_ = len(sample)
        return self

    def transform(self, X: Sequence[np.ndarray]) -> np.ndarray:
        """The normalised word histogram of each image's descriptors, (n_images, n_words)."""
        check_is_fitted(self, "kmeans_")
        histograms = np.zeros((len(X), self.n_words))
        for i, descriptors in enumerate(X):
            if len(descriptors) == 0:
                raise ValueError(f"image {i} has no descriptors to make a histogram of")
            words = self.kmeans_.predict(np.asarray(descriptors, dtype=np.float32))
            histograms[i] = np.bincount(words, minlength=self.n_words) / len(words)
        return histograms


class VisualVocabulary(TransformerMixin, BaseEstimator):
    """The texton (256) and SIFT (512) vocabularies of one split: ``fit`` on the training images'
    :class:`ImageDescriptors`, ``transform`` any images to their [texton | sift] histograms (n, 768).

    Attributes
    ----------
    texton_ , sift_ : the fitted :class:`BagOfWords`.
    """

    def __init__(self, n_textons: int = N_TEXTONS, n_sift_words: int = N_SIFT_WORDS,
                 max_fit_descriptors: int = PARAMS.max_fit_descriptors, random_state: Any = None) -> None:
        self.n_textons = n_textons
        self.n_sift_words = n_sift_words
        self.max_fit_descriptors = max_fit_descriptors
        self.random_state = random_state

    def fit(self, X: Sequence[ImageDescriptors], y: Any = None) -> VisualVocabulary:
        """Learn both vocabularies from the training images ``X`` only."""
        rng = check_random_state(self.random_state)
        seeds = rng.randint(np.iinfo(np.int32).max, size=2)
        self.texton_ = BagOfWords(self.n_textons, self.max_fit_descriptors, seeds[0]).fit([d.texton for d in X])
        self.sift_ = BagOfWords(self.n_sift_words, self.max_fit_descriptors, seeds[1]).fit([d.sift for d in X])
        return self

    def transform(self, X: Sequence[ImageDescriptors]) -> np.ndarray:
        """[texton | sift] histograms of ``X``, (n_images, n_textons + n_sift_words)."""
        check_is_fitted(self, "sift_")
        return np.hstack([self.texton_.transform([d.texton for d in X]), self.sift_.transform([d.sift for d in X])])


def fold_histograms(images: Sequence[ImageDescriptors], train: Sequence[int] | np.ndarray,
                    random_state: Any = None, vocabulary: VisualVocabulary | None = None) -> dict[str, np.ndarray]:
    """The ``texton`` (n, 256) and ``sift`` (n, 512) histograms of every image of a table, from vocabularies
    learned on the rows ``train`` only (what a learner calls once per split; the rest of the rows are only
    transformed, so no test image shapes a word). ``vocabulary``: an unfitted :class:`VisualVocabulary` whose
    parameters to use (its sizes), seeded here with ``random_state``."""
    vocabulary = clone(vocabulary or VisualVocabulary()).set_params(random_state=random_state)
    vocabulary.fit([images[i] for i in np.asarray(train)])
    histograms = vocabulary.transform(images)
    return {"texton": histograms[:, :vocabulary.n_textons], "sift": histograms[:, vocabulary.n_textons:]}


def pictures(feature_table: Any) -> list[bytes]:
    """Each row's encoded picture (its :data:`PICTURE_COLUMN`) of a converted table."""
    return feature_table.table.column(PICTURE_COLUMN).to_pylist()


def split_views(feature_table: Any, train: Sequence[int] | np.ndarray, random_state: Any = None,
                cache: DescriptorCache | None = None, vocabulary: VisualVocabulary | None = None
                ) -> dict[str, np.ndarray]:
    """The three histogram views of every row of a converted table (``HERMANS2011_IMAGES``: its ``image_jpeg``
    and ``colour`` columns) for one split: ``texton`` and ``sift`` from vocabularies fitted on the rows
    ``train`` (:func:`fold_histograms`), ``colour`` as stored. What ``learners.hermans2011`` calls per fold in
    place of a table's stored texton and SIFT views; pass one ``cache`` for all folds so each picture's
    descriptors are extracted once."""
    cache = cache or DescriptorCache()
    images = cache.many(pictures(feature_table))
    histograms = fold_histograms(images, train, random_state, vocabulary)
    return {"texton": histograms["texton"], "colour": feature_table.view("colour"), "sift": histograms["sift"]}
