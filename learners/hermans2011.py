"""Hermans, Rehg & Bobick 2011: affordances predicted through learned object attributes.

The methods (paper §IV–V, spec §5), each a scikit-learn estimator on the three image histograms side by side:

- :class:`AttributePredictor`: 20 binary SVMs (shape, colour, material) and 3 SVRs (height, width, weight)
  on the multichannel χ² kernel with training-set channel weights (``learners.kernels``); kNN on the
  weighted χ² distance as the alternative (``method="knn"``).
- :class:`AttributeAffordanceClassifier`: one binary SVM per affordance on the Euclidean + Hamming kernel of
  the attribute vector, trained on the true attributes of the training images, tested on the attributes
  its :class:`AttributePredictor` predicts (or, Fig. 9, on true ones: ``predict_from_attributes``).
- :class:`DirectPerceptionClassifier`: one binary SVM per affordance on the χ² kernel (the DP baseline).
- :class:`CategoryAffordanceClassifier`: a category classifier on the χ² kernel, then, ``model="full"``, a
  classifier per (category, affordance) on the χ² kernel of that category's training images, or,
  ``model="chain"``, the majority value of each affordance among that category's training images.

``learn`` runs the paper's evaluation (§VI) and writes ``results.json``, ``results.md`` and ``figures/``:
learning curves over training sizes 10 … 260 with the rest as test, 5 random splits each (Figs 6, 7, 9),
per-affordance accuracy at the largest size (Fig. 8), and novel categories: each category held out in turn,
300 training images from the other five, 5 draws (Fig. 10); trivial baselines beside every table.

**Table contract**: one row per image, either what ``afford convert`` writes
(``afford_data.schemas.HERMANS2011_IMAGES``: the picture as ``image_jpeg`` and the ``colour`` view; the texton and
SIFT histograms are then built per fold, below) or a table with all three views stored
(``afford_data.schemas.HERMANS2011``, e.g. a user's own features; used as given):

- factors: ``category`` (ball, book, box, container, shoe, towel), ``instance`` (object id), ``image``
  (the picture's name);
- views (float64, each row of each view an L1-normalised histogram summing to 1): ``texton`` 256 columns
  ``texton_000`` … ``texton_255``; ``colour`` LAB 12 × 6 × 6 = 432 columns ``colour_000`` … ``colour_431``;
  ``sift`` 512 columns ``sift_000`` … ``sift_511``;
- attribute labels: 20 bool columns ``shape_{2d_boxy, 3d_boxy, cylindrical, spherical}``,
  ``colour_{blue, red, yellow, purple, green, orange, black, white, gray}`` (multi-label: one bool column per
  colour, several may be true), ``material_{cloth, ceramic, metal, paper, plastic, rubber, wood}``; float64
  ``height_cm``, ``width_cm`` (the footprint's diameter), ``weight_kg``;
- affordance labels, bool: ``pushable``, ``rollable`` (shove / push-roll), ``graspable``, ``liftable``,
  ``dragable`` (the paper's spelling), ``carryable``, ``traversable`` (the paper's Fig. 8 names).

**Vocabularies per fold** (an images table): the texton (256 words) and dense-SIFT (512 words) vocabularies are
fitted on each fold's training images only (``learners.hermans2011_vision.fold_histograms``); test images are
only mapped to words. Each picture's descriptors are extracted once per run and kept on disk
(``DescriptorCache``, ``<out>/descriptors/`` unless ``cache`` names another directory, so a second run reads them).
A full run fits ~160 pairs of vocabularies; what keeps that affordable: k-means is MiniBatchKMeans on at most
``MAX_FIT_DESCRIPTORS`` descriptors of the fold's training images, and each image's histograms count an evenly
spaced sample of at most ``MAX_IMAGE_DESCRIPTORS`` of its texton pixels and of its SIFT keypoints (of ~10 000
and ~22 000 at 768 × 480). Measured on synthetic 768 × 480 pictures, CPU seconds on one core: extraction 0.8 an
image (once a run); a fold's two vocabularies ~7–13, hardly less on a smaller sample (MiniBatchKMeans' start
and steps dominate); mapping every descriptor of 375 images to its word ~30 a fold (~80 min a run), the bounded
sample ~3. So a full run on 375 images is ~1 h of CPU, ~30 min on 2 workers. Both bounds are in
``results.json`` → ``provenance`` → ``vocabulary``. ``workers`` processes share the folds and the extraction
(``bench/bench_hermans2011_learn.py``); results do not depend on it.

Assumptions where the paper is silent (all parameters): each SVM's C is chosen by 3-fold cross-validation on
its training part over :data:`LOG2_C_GRID` (2^-2 … 2^8); SVR ε = 0.1, k = 5 distance-weighted neighbours,
training sizes in steps of 10. The paper names SVM-light and no C; SVM-light's default (C = 1 / mean K(x, x),
1 for this kernel) held the SVMs near the majority class on our data, so the full run also fits every SVM
method at ``log2_C=(0,)`` at the largest training size and reports both (``C = 1`` rows of the report).
"""

from __future__ import annotations

import json
import math
import numbers
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any, Literal

import numpy as np
from sklearn import config_context
from sklearn.base import BaseEstimator
from sklearn.dummy import DummyClassifier
from sklearn.model_selection import StratifiedKFold
from sklearn.multiclass import OneVsRestClassifier
from sklearn.neighbors import KNeighborsClassifier, KNeighborsRegressor
from sklearn.svm import SVC, SVR
from sklearn.utils.validation import check_is_fitted, check_random_state, validate_data

from afford_data.schemas import HERMANS2011_BEHAVIOURS
from learners import baselines
from learners.grid_search import edge_parameters, edge_summary, ovr_fit_predict
from learners.inputs import load_table_and_splits
from learners.kernels import EuclideanHammingKernel, MultichannelChi2Kernel, chi2_channel_distances

if TYPE_CHECKING:
    from afford_data.splits import Split

PROTOCOL = "hermans2011"
CATEGORIES = ("ball", "book", "box", "container", "shoe", "towel")
SHAPES = ("2d_boxy", "3d_boxy", "cylindrical", "spherical")
COLOURS = ("blue", "red", "yellow", "purple", "green", "orange", "black", "white", "gray")
MATERIALS = ("cloth", "ceramic", "metal", "paper", "plastic", "rubber", "wood")
ATTRIBUTE_GROUPS = {"shape": tuple(f"shape_{s}" for s in SHAPES), "colour": tuple(f"colour_{c}" for c in COLOURS),
                    "material": tuple(f"material_{m}" for m in MATERIALS)}
BINARY_ATTRIBUTES = tuple(name for group in ATTRIBUTE_GROUPS.values() for name in group)
CONTINUOUS_ATTRIBUTES = ("height_cm", "width_cm", "weight_kg")
ATTRIBUTES = (*BINARY_ATTRIBUTES, *CONTINUOUS_ATTRIBUTES)  # the continuous ones last (EuclideanHammingKernel)
AFFORDANCES = tuple(HERMANS2011_BEHAVIOURS.values())
VIEWS = {"texton": 256, "colour": 432, "sift": 512}
CHANNEL_SIZES = tuple(VIEWS.values())
METHODS = {"attribute": "Attribute", "dp": "DP", "ca_full": "CA-full", "ca_chain": "CA-chain"}
TRAIN_SIZES = tuple(range(10, 261, 10))  # paper §VI-B: 10 … 260 of 375, the rest tests
N_REPEATS = 5
NOVEL_TRAIN_SIZE = 300  # paper Fig. 10
LOG2_C_GRID = (-2.0, 0.0, 2.0, 4.0, 6.0, 8.0)
"""Every SVM's C is chosen from 2^these by cross-validation (the paper names none; module docstring)."""
SVM_LIGHT_C = (0.0,)
"""SVM-light's default C (1 / mean K(x, x) = 1 here), the sensitivity check's fixed value."""
LEARNING_CURVE_SPLIT, NOVEL_SPLIT = "train-sizes", "leave-one-category-out"
GROUP_COLUMN = "category"
# Fig. 8 (SVM, training size 260), percent → fraction; TOTAL as printed (it is not the mean of the rows).
_FIG8 = {
    "attribute": (74.43, 96.87, 70.09, 73.91, 72.87, 73.91, 93.39, 81.12),
    "dp": (83.75, 97.32, 81.25, 83.93, 81.43, 83.93, 95.00, 85.46),
    "ca_full": (77.50, 90.71, 73.21, 75.71, 75.00, 75.71, 90.71, 79.21),
    "ca_chain": (65.56, 84.14, 55.48, 67.48, 60.00, 67.48, 86.61, 68.57),
}
# Fig. 10 (SVM, training size 300); the text lost the column headers but "Towel": read as the paper's category
# order. Its DP row has a seventh value, 53.63 (the Att row's towel value) before 67.91; read as a stray copy.
_FIG10 = {"attribute": (52.03, 39.39, 69.01, 76.28, 60.97, 53.63), "dp": (57.99, 65.58, 67.69, 58.96, 67.86, 67.91)}
PAPER: dict[str, float | None] = {
    **{f"{method}_{name}": round(value / 100, 6) for method, values in _FIG8.items()
       for name, value in zip((*AFFORDANCES, "total"), values, strict=True)},
    **{f"knn_{method}_total": None for method in METHODS},
    "ground_truth_attribute_total": None,
    **{f"category_accuracy_{m}": None for m in ("svm", "knn")},
    **{f"attribute_error_{group}_{m}": None for group in ATTRIBUTE_GROUPS for m in ("svm", "knn")},
    **{f"attribute_mae_{name}_{m}": None for name in CONTINUOUS_ATTRIBUTES for m in ("svm", "knn")},
    **{f"novel_{category}_{method}": round(values[i] / 100, 6) for method, values in _FIG10.items()
       for i, category in enumerate(CATEGORIES)},
    "novel_mean_attribute": None, "novel_mean_dp": None,
}
QUICK = {"train_sizes": "smallest and largest", "n_repeats": 2, "novel_repeats": 1}
FEATURE_COLUMNS = [f"{view}_{i:03d}" for view, size in VIEWS.items() for i in range(size)]
MAX_FIT_DESCRIPTORS = 20_000  # per vocabulary and fold; k-means' cost hardly depends on it (its steps do)
MAX_IMAGE_DESCRIPTORS = 2_000  # per image and kind, counted in its histograms (module docstring)

Method = Literal["svm", "knn"]


# --- the estimators --------------------------------------------------------------------------------------


class _KernelMethod(BaseEstimator):
    """What the estimators share: the visual kernel, binary classifiers on a precomputed kernel or distance."""

    method: Method
    channel_sizes: Sequence[int]
    log2_C: Sequence[float]
    cv: int
    n_neighbors: int
    random_state: Any

    def _start_fit(self) -> None:
        """Check the parameters; no SVM of this fit has chosen its C on the grid's edge yet."""
        self.n_grid_edges_ = 0
        if self.method not in ("svm", "knn"):
            raise ValueError(f"method must be 'svm' or 'knn', got {self.method!r}")
        if len(self.log2_C) == 0 or not all(np.isfinite(v) for v in self.log2_C):
            raise ValueError(f"log2_C must hold at least one finite value, got {self.log2_C!r}")
        for name, low in (("cv", 2), ("n_neighbors", 1)):
            value = getattr(self, name)
            if not isinstance(value, numbers.Integral) or value < low:
                raise ValueError(f"{name} must be an integer ≥ {low}, got {value!r}")

    @property
    def _output(self) -> Literal["kernel", "distance"]:
        return "kernel" if self.method == "svm" else "distance"

    def _matrix(self, D: np.ndarray) -> np.ndarray:
        """What the classifiers take from a weighted distance ``D``: exp(−D) for SVMs, ``D`` itself for kNN."""
        return np.exp(-D) if self.method == "svm" else D

    def _fit_histograms(self, X: Any) -> tuple[MultichannelChi2Kernel, np.ndarray]:
        """Validate the training histograms; the χ² distance fitted on them (channel weights) and its matrix."""
        validate_data(self, X, dtype=np.float64)
        kernel = MultichannelChi2Kernel(self.channel_sizes, output="distance")
        return kernel, kernel.fit_transform(X)

    def _test_distances(self, X: Any) -> np.ndarray:
        check_is_fitted(self, "kernel_")
        return self.kernel_.transform(validate_data(self, X, dtype=np.float64, reset=False))

    def _adopt(self, kernel: MultichannelChi2Kernel) -> None:
        """Start a fit on the training distance ``kernel`` (shared by several models in ``learn``)."""
        self._start_fit()
        self.kernel_, self.n_features_in_ = kernel, kernel.n_features_in_

    def _binary(self, K: np.ndarray, y: np.ndarray, rng: np.random.RandomState) -> BaseEstimator:
        """A binary classifier of ``y`` on the training kernel (SVM) or distance (kNN) ``K``; a constant when
        ``y`` holds one value. ``n_grid_edges_`` counts the SVMs whose C lies on the edge of ``log2_C``."""
        if len(np.unique(y)) < 2:
            return DummyClassifier(strategy="most_frequent").fit(K, y)
        if self.method == "knn":
            return _knn(KNeighborsClassifier, self.n_neighbors, len(y)).fit(K, y)
        C, edge = _choose_C(K, y, self.log2_C, self.cv, rng)
        svm = SVC(kernel="precomputed", C=C).fit(K, y)
        self.n_grid_edges_ += edge and not _hard_margin([svm], C, self.log2_C)
        return svm


def _knn(kind: type, n_neighbors: int, n_train: int) -> BaseEstimator:
    """Distance-weighted kNN on a precomputed distance (k capped at the training size)."""
    return kind(n_neighbors=min(n_neighbors, n_train), weights="distance", metric="precomputed")


def _hard_margin(svms: Sequence[Any], C: float, log2_C: Sequence[float]) -> bool:
    """Whether C is the top of ``log2_C`` and every SVM of ``svms`` fitted with it is the hard-margin SVM (no
    dual coefficient at the bound C): any larger C gives the same SVMs, so the grid's top edge hides nothing
    (on pictures this kernel separates, cross-validation ties from there on and the top wins the tie)."""
    return 2.0 ** max(log2_C) == C and all(
        isinstance(svm, SVC) and bool(np.all(np.abs(svm.dual_coef_) < C * (1 - 1e-9))) for svm in svms)


def _choose_C(K: np.ndarray, y: np.ndarray, log2_C: Sequence[float], cv: int,
              rng: np.random.RandomState) -> tuple[float, bool]:
    """2^log2_C[0] when the grid has one value; else the value of the best stratified ``cv``-fold accuracy
    (ties: the later one, as ``learners.grid_search``) and whether it lies on the grid's edge."""
    if len(log2_C) == 1:
        return 2.0 ** log2_C[0], False
    counts = np.unique(y, return_counts=True)[1]
    if counts.min() < 2:  # a class of one sample cannot be cross-validated
        return 2.0 ** log2_C[len(log2_C) // 2], False
    folds = list(StratifiedKFold(int(min(cv, counts.min())), shuffle=True,
                                 random_state=rng.randint(np.iinfo(np.int32).max)).split(K, y))
    best, chosen = -1.0, log2_C[0]
    for value in log2_C:
        score = np.mean([np.mean(ovr_fit_predict(K[np.ix_(tr, tr)], y[tr], K[np.ix_(te, tr)], 2.0**value) == y[te])
                         for tr, te in folds])
        if score >= best:
            best, chosen = score, value
    return 2.0**chosen, bool(edge_parameters([chosen], [log2_C], names=("C",)))


def _binary_targets(Y: Any, n_samples: int, what: str) -> np.ndarray:
    Y = np.asarray(Y)
    if Y.ndim == 1:
        Y = Y[:, None]
    if Y.ndim != 2 or len(Y) != n_samples:
        raise ValueError(f"{what} must be (n_samples={n_samples}, n_outputs), got shape {Y.shape}")
    if not np.isin(Y, (0, 1)).all():
        raise ValueError(f"{what} must hold 0/1 (or bool) values")
    return Y.astype(np.int64)


class AttributePredictor(_KernelMethod):
    """Image histograms → attribute vector: a classifier per binary attribute, a regressor per continuous one.

    ``fit(X, A)``: ``X`` (n, Σ channel_sizes) non-negative histograms; ``A`` (n, n_attributes) with the
    binary attributes (0/1) first and the ``n_continuous`` real-valued ones last. ``predict`` returns the
    same layout (binary columns 0/1).

    Parameters
    ----------
    channel_sizes : columns of each histogram channel (texton 256, colour 432, SIFT 512).
    method : "svm" (SVC / SVR on the χ² kernel) or "knn" (distance-weighted kNN on the weighted χ² distance:
        the weighted vote for binary, the weighted mean for real values; paper §IV-B).
    log2_C : the SVC's C (one value) or the grid it is chosen from by ``cv``-fold cross-validation.
    C_regression, epsilon : the SVRs' C and ε-tube, on targets z-scored with the training attributes' mean and
        std (a C of 1 cannot reach values of tens of centimetres with a kernel ≤ 1; the prediction is mapped back).
    n_continuous : how many of the last attribute columns are real-valued.
    cv, n_neighbors, random_state : cross-validation folds for ``log2_C``, k of kNN, the folds' shuffle.

    Attributes
    ----------
    kernel_ : the fitted weighted χ² distance (MultichannelChi2Kernel, output="distance");
    estimators_ : one fitted estimator per attribute; target_mean_, target_scale_ : the SVR targets' z-score
    (0 and 1 for kNN).
    """

    def __init__(self, channel_sizes: Sequence[int] = CHANNEL_SIZES, method: Method = "svm",
                 log2_C: Sequence[float] = LOG2_C_GRID, C_regression: float = 1.0, epsilon: float = 0.1,
                 n_continuous: int = 3, cv: int = 3, n_neighbors: int = 5, random_state: Any = None) -> None:
        self.channel_sizes = channel_sizes
        self.method = method
        self.log2_C = log2_C
        self.C_regression = C_regression
        self.epsilon = epsilon
        self.n_continuous = n_continuous
        self.cv = cv
        self.n_neighbors = n_neighbors
        self.random_state = random_state

    def fit(self, X: Any, A: Any) -> AttributePredictor:
        """Fit one estimator per attribute column of ``A`` on the training histograms ``X``."""
        return self._fit_distances(*self._fit_histograms(X), A)

    def _fit_distances(self, kernel: MultichannelChi2Kernel, D: np.ndarray, A: Any) -> AttributePredictor:
        self._adopt(kernel)
        A = np.asarray(A, dtype=np.float64)
        if A.ndim != 2 or len(A) != len(D) or not 0 <= self.n_continuous <= A.shape[1] or not np.isfinite(A).all():
            raise ValueError(f"A must be a finite (n_samples={len(D)}, n_attributes ≥ n_continuous) array, "
                             f"got shape {A.shape}")
        n_binary = A.shape[1] - self.n_continuous
        binary = _binary_targets(A[:, :n_binary], len(D), "the binary attributes")
        rng = check_random_state(self.random_state)
        K = self._matrix(D)
        self.estimators_ = [self._binary(K, binary[:, j], rng) for j in range(n_binary)]
        continuous = A[:, n_binary:]
        self.target_mean_ = continuous.mean(axis=0) if self.method == "svm" else np.zeros(self.n_continuous)
        self.target_scale_ = continuous.std(axis=0) if self.method == "svm" else np.ones(self.n_continuous)
        self.target_scale_[self.target_scale_ == 0] = 1.0
        for target in ((continuous - self.target_mean_) / self.target_scale_).T:
            if self.method == "knn":
                regressor = _knn(KNeighborsRegressor, self.n_neighbors, len(D))
            else:
                regressor = SVR(kernel="precomputed", C=self.C_regression, epsilon=self.epsilon)
            self.estimators_.append(regressor.fit(K, target))
        return self

    def predict(self, X: Any) -> np.ndarray:
        """The predicted attribute vector of each image, (n, n_attributes)."""
        return self._predict_distances(self._test_distances(X))

    def _predict_distances(self, D: np.ndarray) -> np.ndarray:
        K = self._matrix(D)
        A = np.column_stack([estimator.predict(K) for estimator in self.estimators_]).astype(np.float64)
        A[:, A.shape[1] - self.n_continuous:] = A[:, A.shape[1] - self.n_continuous:] * self.target_scale_ \
            + self.target_mean_
        return A


class AttributeAffordanceClassifier(_KernelMethod):
    """Histograms → predicted attributes → affordances (paper Fig. 1 and §V-A).

    ``fit(X, Y, attributes)``: the attribute predictor learns ``X`` → ``attributes``; one binary classifier per
    affordance column of ``Y`` (n, n_affordances; 0/1) learns true attributes → affordance on the Euclidean +
    Hamming kernel with training-set weights (kNN: on that weighted distance). ``predict(X)`` classifies the
    attributes predicted from ``X``.

    Parameters
    ----------
    channel_sizes, method, log2_C, C_regression, epsilon, n_continuous, cv, n_neighbors, random_state : as
        :class:`AttributePredictor`, for both layers.

    Attributes
    ----------
    attribute_predictor_ : the fitted AttributePredictor; attribute_kernel_ : the fitted EuclideanHammingKernel;
    estimators_ : one fitted classifier per affordance.
    """

    def __init__(self, channel_sizes: Sequence[int] = CHANNEL_SIZES, method: Method = "svm",
                 log2_C: Sequence[float] = LOG2_C_GRID, C_regression: float = 1.0, epsilon: float = 0.1,
                 n_continuous: int = 3, cv: int = 3, n_neighbors: int = 5, random_state: Any = None) -> None:
        self.channel_sizes = channel_sizes
        self.method = method
        self.log2_C = log2_C
        self.C_regression = C_regression
        self.epsilon = epsilon
        self.n_continuous = n_continuous
        self.cv = cv
        self.n_neighbors = n_neighbors
        self.random_state = random_state

    def fit(self, X: Any, Y: Any, attributes: Any) -> AttributeAffordanceClassifier:
        """Learn histograms → attributes and true attributes → affordances."""
        return self._fit_distances(*self._fit_histograms(X), Y, attributes)

    def _fit_distances(self, kernel: MultichannelChi2Kernel, D: np.ndarray, Y: Any,
                       attributes: Any) -> AttributeAffordanceClassifier:
        self._adopt(kernel)
        Y = _binary_targets(Y, len(D), "Y")
        rng = check_random_state(self.random_state)
        params = {name: getattr(self, name) for name in AttributePredictor().get_params() if name != "random_state"}
        self.attribute_predictor_ = AttributePredictor(**params, random_state=rng.randint(np.iinfo(np.int32).max))
        self.n_grid_edges_ += self.attribute_predictor_._fit_distances(kernel, D, attributes).n_grid_edges_
        A = np.asarray(attributes, dtype=np.float64)
        self.attribute_kernel_ = EuclideanHammingKernel(self.n_continuous, output=self._output).fit(A)
        K = self.attribute_kernel_.transform(A)
        self.estimators_ = [self._binary(K, Y[:, i], rng) for i in range(Y.shape[1])]
        return self

    def predict_attributes(self, X: Any) -> np.ndarray:
        """The attributes predicted from histograms ``X``."""
        return self.attribute_predictor_._predict_distances(self._test_distances(X))

    def predict_from_attributes(self, A: Any) -> np.ndarray:
        """Affordances (n, n_affordances; 0/1) of attribute vectors ``A`` (true or predicted)."""
        check_is_fitted(self, "estimators_")
        K = self.attribute_kernel_.transform(np.asarray(A, dtype=np.float64))
        return np.column_stack([estimator.predict(K) for estimator in self.estimators_]).astype(np.int64)

    def predict(self, X: Any) -> np.ndarray:
        """Affordances of images ``X``, through their predicted attributes."""
        return self.predict_from_attributes(self.predict_attributes(X))


class DirectPerceptionClassifier(_KernelMethod):
    """Direct perception (paper §V-A): one binary classifier per affordance on the χ² kernel of the histograms.

    ``fit(X, Y)`` with ``Y`` (n, n_affordances; 0/1). Parameters as :class:`AttributePredictor`'s classifiers.

    Attributes
    ----------
    kernel_ : the fitted weighted χ² distance (MultichannelChi2Kernel, output="distance");
    estimators_ : one fitted classifier per affordance.
    """

    def __init__(self, channel_sizes: Sequence[int] = CHANNEL_SIZES, method: Method = "svm",
                 log2_C: Sequence[float] = LOG2_C_GRID, cv: int = 3, n_neighbors: int = 5,
                 random_state: Any = None) -> None:
        self.channel_sizes = channel_sizes
        self.method = method
        self.log2_C = log2_C
        self.cv = cv
        self.n_neighbors = n_neighbors
        self.random_state = random_state

    def fit(self, X: Any, Y: Any) -> DirectPerceptionClassifier:
        """Fit one classifier per affordance column of ``Y``."""
        return self._fit_distances(*self._fit_histograms(X), Y)

    def _fit_distances(self, kernel: MultichannelChi2Kernel, D: np.ndarray, Y: Any) -> DirectPerceptionClassifier:
        self._adopt(kernel)
        Y = _binary_targets(Y, len(D), "Y")
        rng = check_random_state(self.random_state)
        K = self._matrix(D)
        self.estimators_ = [self._binary(K, Y[:, i], rng) for i in range(Y.shape[1])]
        return self

    def predict(self, X: Any) -> np.ndarray:
        """Affordances (n, n_affordances; 0/1) of images ``X``."""
        return self._predict_distances(self._test_distances(X))

    def _predict_distances(self, D: np.ndarray) -> np.ndarray:
        K = self._matrix(D)
        return np.column_stack([estimator.predict(K) for estimator in self.estimators_]).astype(np.int64)


class CategoryAffordanceClassifier(_KernelMethod):
    """Category–Affordance models (paper §V-B, Moore et al.): the category is predicted from the histograms
    (one-vs-rest SVMs, or kNN, on the χ² kernel), then each affordance from it.

    ``model="full"``: a classifier per (category, affordance) trained on the χ² kernel of that category's
    training images (p(a|x, c), with the category's hard prediction for p(c|x), as the paper's implementation
    keeps no probabilities); ``model="chain"``: the majority value of the affordance among the category's
    training images (p(a|c); ties: absent). A category with no training image predicts the overall majority.
    ``fit(X, Y, categories)``. Other parameters as :class:`DirectPerceptionClassifier`.

    Attributes
    ----------
    kernel_, category_classifier_, classes_ (the categories), estimators_ ({category: [per affordance]},
    full), majority_ ({category: (n_affordances,)}, chain; also the fallback "" for an unseen category).
    """

    def __init__(self, model: Literal["full", "chain"] = "full", channel_sizes: Sequence[int] = CHANNEL_SIZES,
                 method: Method = "svm", log2_C: Sequence[float] = LOG2_C_GRID, cv: int = 3, n_neighbors: int = 5,
                 random_state: Any = None) -> None:
        self.model = model
        self.channel_sizes = channel_sizes
        self.method = method
        self.log2_C = log2_C
        self.cv = cv
        self.n_neighbors = n_neighbors
        self.random_state = random_state

    def fit(self, X: Any, Y: Any, categories: Any) -> CategoryAffordanceClassifier:
        """Fit the category classifier and the per-category affordance models."""
        return self._fit_distances(*self._fit_histograms(X), Y, categories)

    def _fit_distances(self, kernel: MultichannelChi2Kernel, D: np.ndarray, Y: Any,
                       categories: Any) -> CategoryAffordanceClassifier:
        self._adopt(kernel)
        if self.model not in ("full", "chain"):
            raise ValueError(f"model must be 'full' or 'chain', got {self.model!r}")
        Y = _binary_targets(Y, len(D), "Y")
        categories = np.asarray(categories).astype(str)
        if categories.shape != (len(D),):
            raise ValueError(f"categories must be (n_samples={len(D)},), got shape {categories.shape}")
        rng = check_random_state(self.random_state)
        K = self._matrix(D)
        self.classes_ = np.unique(categories)
        if len(self.classes_) < 2:
            self.category_classifier_ = DummyClassifier(strategy="most_frequent").fit(K, categories)
        elif self.method == "knn":
            self.category_classifier_ = _knn(KNeighborsClassifier, self.n_neighbors, len(D)).fit(K, categories)
        else:
            C, edge = _choose_C(K, categories, self.log2_C, self.cv, rng)
            self.category_classifier_ = OneVsRestClassifier(SVC(kernel="precomputed", C=C)).fit(K, categories)
            self.n_grid_edges_ += edge and not _hard_margin(self.category_classifier_.estimators_, C, self.log2_C)
        self.majority_ = {"": _majority(Y)} | {c: _majority(Y[categories == c]) for c in self.classes_}
        self.estimators_ = {}
        if self.model == "full":
            for c in self.classes_:
                rows = np.flatnonzero(categories == c)
                block = K[np.ix_(rows, rows)]
                self.estimators_[c] = (rows, [self._binary(block, Y[rows, i], rng) for i in range(Y.shape[1])])
        return self

    def predict_category(self, X: Any) -> np.ndarray:
        """The predicted category of each image."""
        return self._predict_category_distances(self._test_distances(X))

    def _predict_category_distances(self, D: np.ndarray) -> np.ndarray:
        return self.category_classifier_.predict(self._matrix(D)).astype(str)

    def predict(self, X: Any) -> np.ndarray:
        """Affordances (n, n_affordances; 0/1) of images ``X``, from their predicted category."""
        return self._predict_distances(self._test_distances(X))

    def _predict_distances(self, D: np.ndarray) -> np.ndarray:
        K = self._matrix(D)
        guessed = self.category_classifier_.predict(K).astype(str)
        Y = np.stack([self.majority_.get(c, self.majority_[""]) for c in guessed]).astype(np.int64)
        for c, (rows, estimators) in self.estimators_.items():
            mine = np.flatnonzero(guessed == c)
            if len(mine):
                block = K[np.ix_(mine, rows)]
                Y[mine] = np.column_stack([estimator.predict(block) for estimator in estimators])
        return Y


def _majority(Y: np.ndarray) -> np.ndarray:
    """Each column's majority 0/1 value (ties: 0)."""
    return (2 * Y.sum(axis=0) > len(Y)).astype(np.int64)


# --- the experiment ------------------------------------------------------------------------------------


def published_splits(table: Any) -> list[Split]:
    """The splits ``learn`` evaluates, as published with a dataset: ``train-sizes`` (for each training size
    10, 20, … 260 — fewer on a smaller table, keeping the paper's 115 / 375 for testing — 5 random draws, the
    rest tests) and ``leave-one-category-out`` (each category tests in turn; 300 images of the others train,
    5 draws). Seeded (0), so a table always gets the same splits."""
    from afford_data.splits import leave_one_group_out_subsampled, random_train_sizes

    return [random_train_sizes(table, train_sizes(len(table)), N_REPEATS, seed=0, name=LEARNING_CURVE_SPLIT),
            leave_one_group_out_subsampled(table, GROUP_COLUMN, NOVEL_TRAIN_SIZE, N_REPEATS, seed=0,
                                           name=NOVEL_SPLIT)]


def train_sizes(n_rows: int) -> list[int]:
    """The paper's training sizes that leave at least its share of test images (115 of 375) out of ``n_rows``."""
    largest = n_rows - math.ceil(n_rows * 115 / 375)
    return [size for size in TRAIN_SIZES if size <= largest] or [max(1, largest)]


def learn(out: Path, *, dataset: Path | None = None, table: Path | None = None, quick: bool = False,
          seed: int = 0, workers: int = 1, cache: Path | None = None) -> dict[str, Any]:
    """The paper's §VI evaluation on a hermans2011 table: Figs 6–10 and the trivial baselines.

    With ``dataset`` (a published ``datasets/hermans2011/<version>/`` directory) its ``features.parquet`` (or
    ``table`` if given) is evaluated on ``splits/train-sizes.json`` and ``splits/leave-one-category-out.json``,
    refused when the table changed; with only ``table`` the same splits are generated
    (:func:`published_splits`). ``quick`` keeps the smallest and the largest training size, 2 draws of each and
    1 draw per novel category. On an images table each fold fits its own texton and SIFT vocabularies on its
    training images; ``cache`` is where each picture's descriptors are kept (default ``out/descriptors``).
    ``workers`` processes share the folds (results do not depend on it). Writes ``results.json`` (same inputs
    and seed → same bytes), ``results.md`` and ``figures/*.png`` under ``out``; returns the results.
    """
    from afford_data.executors import make_executor
    from afford_data.provenance import collect, write_atomic

    feature_table, splits = _load(dataset, table)
    out = Path(out)
    inputs = {"table": str(Path(feature_table.path).resolve()), "sha256": feature_table.sha256,
              "cache": None if _stored_views(feature_table) else str(Path(cache or out / "descriptors").resolve())}
    curve = _select_curve(splits["learning_curve"][0].folds, quick)
    novel = _select_novel(splits["novel"][0].folds, feature_table, quick)
    seeds = [int(s.generate_state(1)[0]) for s in np.random.SeedSequence(seed).spawn(len(curve) + len(novel))]
    largest = max(len(fold.train) for fold in curve)
    tasks = [{"source": inputs, "kind": kind, "name": fold.name, "seed": fold_seed,
              "train": feature_table.rows(fold.train), "test": feature_table.rows(fold.test)}
             for kind, folds, fold_seeds in (("curve", curve, seeds[:len(curve)]), ("novel", novel, seeds[len(curve):]))
             for fold, fold_seed in zip(folds, fold_seeds, strict=True)]
    for task in tasks:
        task["baselines"] = task["kind"] == "novel" or len(task["train"]) == largest

    _LOADED.clear()
    try:
        with make_executor("local", workers=workers, native_threads=1) as executor:
            if inputs["cache"] is not None:
                _extract_all(executor, feature_table, inputs["cache"])
            records = executor.map_in_order(_run_fold, tasks, "learn hermans2011", "fold",
                                            lambda i: f"{PROTOCOL} fold {tasks[i]['name']}")
    finally:
        _LOADED.clear()
    curve_records = [r for r, task in zip(records, tasks, strict=True) if task["kind"] == "curve"]
    novel_records = [r for r, task in zip(records, tasks, strict=True) if task["kind"] == "novel"]

    metrics, baseline_scores = _metrics([r for r in curve_records if r["n_train"] == largest], novel_records)
    edges = [{"svm_edge": r["svm_edge"]} for r in records]
    results = {
        "protocol": PROTOCOL,
        "metrics": metrics,
        "baselines": {name: baselines.summarise(per) for name, per in baseline_scores.items()},
        "learning_curves": _curves(curve_records),
        "warnings": [line for line in [edge_summary(edges)] if line],
        "folds": {"learning_curve": curve_records, "novel_category": novel_records},
        "provenance": collect({
            "table": {"sha256": feature_table.sha256, "rows": len(feature_table),
                      "provenance": feature_table.provenance},
            "splits": {key: {"name": split.name, "generator": split.generator, "source": source,
                             "table_sha256": split.table_sha256} for key, (split, source) in splits.items()},
            "vocabulary": _vocabulary_provenance(inputs["cache"] is None),
        }),
        "config": {
            "seed": seed, "quick": quick, "largest_train_size": largest,
            "train_sizes": sorted({r["n_train"] for r in curve_records}),
            "std": "population (ddof=0) over folds",
            "seeds": "numpy SeedSequence(seed).spawn(n_folds): one per fold, learning-curve folds first; a fold's "
                     "vocabularies are seeded with SeedSequence([its seed, 1])",
            "histograms": "the table's stored texton, colour and sift views" if inputs["cache"] is None else
                          "texton and sift: bags of words fitted on each fold's training images only (provenance → "
                          "vocabulary); colour: the table's LAB view",
            "learner": {k: list(v) if isinstance(v, tuple) else v
                        for k, v in AttributeAffordanceClassifier().get_params().items() if k != "random_state"},
            "accuracy": "per affordance: the fraction of test images whose affordance is predicted right; total: "
                        "the mean over the 7 affordances (the paper's TOTAL row is not the mean of its rows)",
            "attribute_error": "binary attributes: error rate, averaged over the group's attributes; continuous: "
                               "mean absolute error in the attribute's unit",
            "baselines": {
                "affordances, categories, binary attributes": "classifiers fitted on the training part's "
                "concatenated histograms (1-NN: Euclidean on the raw histograms); totals and groups are means of "
                "the per-label scores",
                **baselines.DESCRIPTIONS["classification"],
                **{f"{name} (continuous attributes)": text
                   for name, text in baselines.DESCRIPTIONS["regression"].items()},
            },
        },
    }
    if quick:
        results["note"] = _quick_note(results)
    write_atomic(out / "results.json", (json.dumps(results, indent=2, allow_nan=False) + "\n").encode())
    figures = _figures(out / "figures", results)
    write_atomic(out / "results.md", _report(results, figures).encode())
    return results


# --- the folds, in this process or in workers ----------------------------------------------------------------

_LOADED: dict[tuple[str, str], dict[str, Any]] = {}
"""The run's table as arrays, read once per process (a worker reads it at its first fold)."""


def _stored_views(feature_table: Any) -> bool:
    """Whether the table holds the texton and SIFT views itself (else they are built per fold from its images)."""
    return {"texton", "sift"} <= set(feature_table.views)


def _vocabulary_provenance(stored: bool) -> dict[str, Any] | None:
    """The vocabulary and descriptor parameters of an images table's folds (None: the table's own views)."""
    if stored:
        return None
    from learners.hermans2011_vision import PARAMS

    return {"fitted_on": "each fold's training images only (learners.hermans2011_vision.fold_histograms)",
            "n_textons": VIEWS["texton"], "n_sift_words": VIEWS["sift"], "kmeans": "MiniBatchKMeans, k-means++",
            "max_fit_descriptors": MAX_FIT_DESCRIPTORS, "max_image_descriptors": MAX_IMAGE_DESCRIPTORS,
            "descriptors": {k: list(v) if isinstance(v, tuple) else v for k, v in PARAMS.as_dict().items()
                            if k != "max_fit_descriptors"},
            "descriptor_cache": "DescriptorCache, <sha256 of image and parameters>.npz (default out/descriptors)"}


def _extract_all(executor: Any, feature_table: Any, cache: str) -> None:
    """Every picture's descriptors into the on-disk ``cache``, once, shared by the executor's workers."""
    from learners.hermans2011_vision import pictures

    tasks = [{"cache": cache, "image": image} for image in pictures(feature_table)]
    executor.map_in_order(_extract_one, tasks, "learn hermans2011 descriptors", "image",
                          lambda i: f"{PROTOCOL} descriptors of {feature_table.sample_ids[i]}")


def _extract_one(task: dict[str, Any]) -> None:
    from learners.hermans2011_vision import DescriptorCache

    DescriptorCache(Path(task["cache"])).get(task["image"])


def _run_fold(task: dict[str, Any]) -> dict[str, Any]:
    """One fold's record: a learning-curve fold (with the baselines at the largest size) or a novel-category
    fold (always with them)."""
    train, test, seed = task["train"], task["test"], task["seed"]
    with config_context(assume_finite=True, skip_parameter_validation=True):  # hundreds of small fits; checked
        data = fold_features(_data(task["source"]), train, seed)
        record = {"name": task["name"]}
        if task["kind"] == "novel":
            record["held_out"] = str(data["categories"][test[0]])
        record |= {"n_train": len(train), "n_test": len(test),
                   **(_curve_fold(data, train, test, seed, sensitivity=task["baselines"]) if task["kind"] == "curve"
                      else _novel_fold(data, train, test, seed))}
        if task["baselines"]:
            record["baselines"], record["stumps"] = _baseline_fold(data, train, test,
                                                                   affordances_only=task["kind"] == "novel")
    return record


def _data(source: dict[str, Any]) -> dict[str, Any]:
    """The arrays of the run's table (:func:`table_arrays`), with an images table's bounded descriptors."""
    key = (source["table"], source["sha256"])
    if key not in _LOADED:
        from afford_data.tables import read_table

        feature_table = read_table(source["table"])
        if feature_table.sha256 != source["sha256"]:
            raise RuntimeError(f"{source['table']} changed during the run")
        data = table_arrays(feature_table)
        if source["cache"] is not None:
            from learners.hermans2011_vision import pictures

            data["descriptors"] = picture_descriptors(pictures(feature_table), Path(source["cache"]))
        _LOADED.clear()
        _LOADED[key] = data
    return _LOADED[key]


def picture_descriptors(images: Sequence[bytes], cache: Path | None) -> list[Any]:
    """Each picture's descriptors (read from, or kept in, the cache directory ``cache``; None: computed), each
    kind bounded to ``MAX_IMAGE_DESCRIPTORS`` evenly spaced ones. One ``DescriptorCache`` per image: a shared
    one would hold every image's full descriptors in memory."""
    from learners.hermans2011_vision import DescriptorCache, ImageDescriptors

    def bounded(rows: np.ndarray) -> np.ndarray:
        if len(rows) <= MAX_IMAGE_DESCRIPTORS:
            return rows
        return np.ascontiguousarray(rows[np.linspace(0, len(rows) - 1, MAX_IMAGE_DESCRIPTORS).round().astype(int)])

    found = [DescriptorCache(cache).get(image) for image in images]
    return [ImageDescriptors(bounded(d.texton), bounded(d.sift)) for d in found]


def fold_features(data: dict[str, Any], train: np.ndarray, seed: int) -> dict[str, Any]:
    """``data`` with the fold's histograms ``X`` and their per-channel χ² distances: the table's own, or
    (images table) texton and SIFT from vocabularies fitted on the ``train`` rows beside the stored colour."""
    if "descriptors" not in data:
        return data
    from learners.hermans2011_vision import VisualVocabulary, fold_histograms

    vocabulary = VisualVocabulary(VIEWS["texton"], VIEWS["sift"], max_fit_descriptors=MAX_FIT_DESCRIPTORS)
    vocabulary_seed = int(np.random.SeedSequence([seed, 1]).generate_state(1)[0])
    histograms = fold_histograms(data["descriptors"], train, vocabulary_seed, vocabulary)
    X = np.hstack([histograms["texton"], data["colour"], histograms["sift"]])
    return {**data, "X": X, "channels": chi2_channel_distances(X, CHANNEL_SIZES)}


def table_arrays(feature_table: Any) -> dict[str, Any]:
    """Attributes (binary first), affordances (0/1) and categories of every row; with stored views their
    histograms side by side and the per-channel χ² distances between all rows (computed once; each fold
    weights its slice), else the colour view (the rest is built per fold)."""
    data = {
        "A": np.column_stack([feature_table.column(name).astype(np.float64) for name in ATTRIBUTES]),
        "Y": np.column_stack([feature_table.column(name).astype(np.int64) for name in AFFORDANCES]),
        "categories": feature_table.column(GROUP_COLUMN).astype(str),
    }
    if not _stored_views(feature_table):
        return data | {"colour": feature_table.view("colour")}
    X = np.hstack([feature_table.view(view) for view in VIEWS])
    return data | {"X": X, "channels": chi2_channel_distances(X, CHANNEL_SIZES)}


def _select_curve(folds: Sequence[Any], quick: bool) -> list[Any]:
    """All learning-curve folds, or (quick) the first ``QUICK["n_repeats"]`` of the smallest and largest size."""
    if not quick:
        return list(folds)
    sizes = [len(f.train) for f in folds]
    keep = {min(sizes), max(sizes)}
    seen: dict[int, int] = {}
    chosen = []
    for fold, size in zip(folds, sizes, strict=True):
        if size in keep and seen.get(size, 0) < QUICK["n_repeats"]:
            seen[size] = seen.get(size, 0) + 1
            chosen.append(fold)
    return chosen


def _select_novel(folds: Sequence[Any], feature_table: Any, quick: bool) -> list[Any]:
    """All novel-category folds, or (quick) the first ``QUICK["novel_repeats"]`` per held-out category."""
    if not quick:
        return list(folds)
    categories = feature_table.column(GROUP_COLUMN).astype(str)
    seen: dict[str, int] = {}
    chosen = []
    for fold in folds:
        held_out = str(categories[feature_table.rows(fold.test[:1])[0]])
        if seen.get(held_out, 0) < QUICK["novel_repeats"]:
            seen[held_out] = seen.get(held_out, 0) + 1
            chosen.append(fold)
    return chosen


def _accuracy(predicted: np.ndarray, truth: np.ndarray) -> list[float]:
    return [float(v) for v in np.mean(predicted == truth, axis=0)]


def _edges(*models: _KernelMethod) -> list[str]:
    """["C"] when an SVM of ``models`` chose a C on the edge of its ``log2_C`` grid."""
    return ["C"] if sum(model.n_grid_edges_ for model in models) else []


def _curve_fold(data: dict[str, Any], train: np.ndarray, test: np.ndarray, seed: int, *,
                sensitivity: bool = False) -> dict[str, Any]:
    """One learning-curve fold: every method with SVMs and with kNN, per-affordance accuracy, attribute errors
    and category accuracy, and the C each direct-perception SVM chose. All models share the fold's χ²
    distances (computed once, as each would). With ``sensitivity`` the four SVM methods are fitted again at
    SVM-light's C = 1 (``accuracy_c1``)."""
    A, Y, categories = data["A"], data["Y"], data["categories"]
    kernel, D_train, D_test = _fold_distances(data, train, test)
    rng = np.random.RandomState(seed)
    accuracy: dict[str, list[float]] = {}
    attribute_error: dict[str, dict[str, float]] = {}
    category_accuracy: dict[str, float] = {}
    models: list[_KernelMethod] = []
    chosen: list[float | None] = []
    for method in ("svm", "knn"):
        prefix = "" if method == "svm" else "knn_"
        fitted = _fit_methods(data, kernel, D_train, train, rng.randint(np.iinfo(np.int32).max, size=4),
                              method=method)
        attribute = fitted["attribute"]
        predicted = attribute.attribute_predictor_._predict_distances(D_test)
        scores = _method_accuracies(fitted, predicted, D_test, Y[test])
        accuracy[f"{prefix}attribute"] = scores.pop("attribute")
        if method == "svm":
            accuracy["ground_truth_attribute"] = _accuracy(attribute.predict_from_attributes(A[test]), Y[test])
            chosen = [float(np.log2(e.C)) if isinstance(e, SVC) else None for e in fitted["dp"].estimators_]
        accuracy |= {f"{prefix}{name}": value for name, value in scores.items()}
        n_binary = len(BINARY_ATTRIBUTES)
        errors = np.mean(predicted[:, :n_binary] != A[test, :n_binary], axis=0)
        absolute = np.mean(np.abs(predicted[:, n_binary:] - A[test, n_binary:]), axis=0)
        attribute_error[method] = {name: float(v) for name, v in zip(ATTRIBUTES, (*errors, *absolute), strict=True)}
        category_accuracy[method] = float(np.mean(
            fitted["ca_chain"]._predict_category_distances(D_test) == categories[test]))
        models += fitted.values()
    record = {"accuracy": accuracy, "attribute_error": attribute_error, "category_accuracy": category_accuracy,
              "svm_edge": _edges(*models), "dp_log2_C": chosen}
    if sensitivity:
        record["accuracy_c1"] = _fixed_C_accuracy(data, kernel, D_train, D_test, train, test, rng)
    return record


def _fixed_C_accuracy(data: dict[str, Any], kernel: MultichannelChi2Kernel, D_train: np.ndarray,
                      D_test: np.ndarray, train: np.ndarray, test: np.ndarray,
                      rng: np.random.RandomState) -> dict[str, list[float]]:
    """Per-affordance accuracy of the four SVM methods with C fixed at SVM-light's default (:data:`SVM_LIGHT_C`)."""
    fitted = _fit_methods(data, kernel, D_train, train, rng.randint(np.iinfo(np.int32).max, size=4),
                          log2_C=SVM_LIGHT_C)
    predicted = fitted["attribute"].attribute_predictor_._predict_distances(D_test)
    return _method_accuracies(fitted, predicted, D_test, data["Y"][test])


def _fit_methods(data: dict[str, Any], kernel: MultichannelChi2Kernel, D_train: np.ndarray, train: np.ndarray,
                 seeds: np.ndarray, **params: Any) -> dict[str, _KernelMethod]:
    """The four methods (:data:`METHODS`' keys) fitted on a fold's training distances, seeded by ``seeds`` in
    that order; ``params`` (``method``, ``log2_C``) go to each."""
    A, Y, categories = data["A"], data["Y"], data["categories"]
    fitted: dict[str, _KernelMethod] = {
        "attribute": AttributeAffordanceClassifier(random_state=seeds[0], **params)._fit_distances(
            kernel, D_train, Y[train], A[train]),
        "dp": DirectPerceptionClassifier(random_state=seeds[1], **params)._fit_distances(kernel, D_train, Y[train])}
    for model, model_seed in (("full", seeds[2]), ("chain", seeds[3])):
        fitted[f"ca_{model}"] = CategoryAffordanceClassifier(model, random_state=model_seed, **params)._fit_distances(
            kernel, D_train, Y[train], categories[train])
    return fitted


def _method_accuracies(fitted: dict[str, _KernelMethod], predicted_attributes: np.ndarray, D_test: np.ndarray,
                       Y_test: np.ndarray) -> dict[str, list[float]]:
    """Per-affordance accuracy of each of :func:`_fit_methods`' models on the test rows; the attribute method
    from ``predicted_attributes``, its attribute predictor's output on them."""
    return {name: _accuracy(model.predict_from_attributes(predicted_attributes) if name == "attribute"
                            else model._predict_distances(D_test), Y_test) for name, model in fitted.items()}


def _fold_distances(data: dict[str, Any], train: np.ndarray, test: np.ndarray
                    ) -> tuple[MultichannelChi2Kernel, np.ndarray, np.ndarray]:
    """The weighted χ² distance fitted on the training rows (weights from their pairs only), its training
    matrix and test × train matrix, sliced from the per-channel distances of all rows (``data["channels"]``)."""
    kernel = MultichannelChi2Kernel(CHANNEL_SIZES, output="distance")
    D_train = kernel.fit_channels(data["X"][train], [D[np.ix_(train, train)] for D in data["channels"]])
    return kernel, D_train, kernel.combine([D[np.ix_(test, train)] for D in data["channels"]])


def _novel_fold(data: dict[str, Any], train: np.ndarray, test: np.ndarray, seed: int) -> dict[str, Any]:
    """One novel-category fold: the SVM attribute method and direct perception (paper §VI-D), per affordance."""
    A, Y = data["A"], data["Y"]
    kernel, D_train, D_test = _fold_distances(data, train, test)
    seeds = np.random.RandomState(seed).randint(np.iinfo(np.int32).max, size=2)
    attribute = AttributeAffordanceClassifier(random_state=seeds[0])._fit_distances(kernel, D_train, Y[train],
                                                                                    A[train])
    dp = DirectPerceptionClassifier(random_state=seeds[1])._fit_distances(kernel, D_train, Y[train])
    predicted = attribute.attribute_predictor_._predict_distances(D_test)
    return {"accuracy": {"attribute": _accuracy(attribute.predict_from_attributes(predicted), Y[test]),
                         "dp": _accuracy(dp._predict_distances(D_test), Y[test])},
            "svm_edge": _edges(attribute, dp)}


def _baseline_fold(data: dict[str, Any], train: np.ndarray, test: np.ndarray, *,
                   affordances_only: bool = False) -> tuple[dict[str, dict[str, float]], dict[str, Any]]:
    """Each trivial baseline's score per target (affordance and category accuracy, binary attribute error,
    continuous attribute MAE), fitted on the training part's histograms only; each target's stump rule.
    The 1-NN baselines of all targets share one neighbour search (the 1-NN regressor fitted on row numbers)."""
    X, A, Y = data["X"], data["A"], data["Y"]
    features = FEATURE_COLUMNS
    targets: dict[str, tuple[np.ndarray, str]] = {name: (Y[:, i], "accuracy") for i, name in enumerate(AFFORDANCES)}
    if not affordances_only:
        targets["category"] = (data["categories"], "accuracy")
        targets |= {name: (A[:, j].astype(np.int64), "error") for j, name in enumerate(BINARY_ATTRIBUTES)}
        targets |= {name: (A[:, len(BINARY_ATTRIBUTES) + j], "mae") for j, name in enumerate(CONTINUOUS_ATTRIBUTES)}
    nearest = baselines.regressors()["1-NN"].fit(X[train], np.arange(len(train))).predict(X[test]).astype(np.int64)
    scores, stumps = {}, {}
    for name, (y, kind) in targets.items():
        estimators = baselines.regressors() if kind == "mae" else baselines.classifiers()
        del estimators["1-NN"]
        predicted, fitted = baselines.fit_predict(estimators, X[train], y[train], X[test])
        predicted["1-NN"] = y[train][nearest]
        if kind == "mae":
            scores[name] = {b: float(np.mean(np.abs(predicted[b] - y[test]))) for b in ("mean", "1-NN", "stump")}
        else:
            correct = {b: float(np.mean(predicted[b] == y[test])) for b in ("majority", "1-NN", "stump")}
            scores[name] = correct if kind == "accuracy" else {b: 1.0 - v for b, v in correct.items()}
        stumps[name] = baselines.stump_rule(fitted[baselines.STUMP], features)
    return scores, stumps


def _metrics(largest: list[dict[str, Any]], novel: list[dict[str, Any]]
             ) -> tuple[dict[str, dict[str, Any]], dict[str, dict[str, list[float]]]]:
    """Every metric (over the largest-size folds and the novel-category folds) and its baselines' fold scores."""
    values: dict[str, list[float]] = {}
    base: dict[str, dict[str, list[float]]] = {}

    def add(name: str, value: float, per_baseline: dict[str, float] | None) -> None:
        values.setdefault(name, []).append(float(value))
        for baseline, score in (per_baseline or {}).items():
            base.setdefault(name, {}).setdefault(baseline, []).append(float(score))

    def mean_of(fold: dict[str, Any], names: Sequence[str]) -> dict[str, float]:
        names_ = fold["baselines"]
        return {b: float(np.mean([names_[n][b] for n in names])) for b in names_[names[0]]}

    for fold in largest:
        for variant, per_affordance in fold["accuracy"].items():
            if not variant.startswith(("knn_", "ground_truth")):
                for name, value in zip(AFFORDANCES, per_affordance, strict=True):
                    add(f"{variant}_{name}", value, fold["baselines"][name])
            add(f"{variant}_total", np.mean(per_affordance), mean_of(fold, AFFORDANCES))
        for variant, per_affordance in fold.get("accuracy_c1", {}).items():
            add(f"c1_{variant}_total", np.mean(per_affordance), mean_of(fold, AFFORDANCES))
        for method in ("svm", "knn"):
            add(f"category_accuracy_{method}", fold["category_accuracy"][method], fold["baselines"]["category"])
            errors = fold["attribute_error"][method]
            for group, names in ATTRIBUTE_GROUPS.items():
                add(f"attribute_error_{group}_{method}", np.mean([errors[n] for n in names]), mean_of(fold, names))
            for name in CONTINUOUS_ATTRIBUTES:
                add(f"attribute_mae_{name}_{method}", errors[name], fold["baselines"][name])
    for fold in novel:
        for method in ("attribute", "dp"):
            total, per_baseline = np.mean(fold["accuracy"][method]), mean_of(fold, AFFORDANCES)
            add(f"novel_{fold['held_out']}_{method}", total, per_baseline)
            add(f"novel_mean_{method}", total, per_baseline)
    metrics = {name: {"mean": float(np.mean(v)), "std": float(np.std(v)), "paper": PAPER.get(name), "folds": v}
               for name, v in values.items()}
    order = [name for name in PAPER if name in metrics] + sorted(set(metrics) - set(PAPER))
    return {name: metrics[name] for name in order}, {name: base[name] for name in order if name in base}


def _curves(records: list[dict[str, Any]]) -> dict[str, Any]:
    """Mean and std over draws, per training size: affordance error (1 − total accuracy) of every method, and
    attribute errors (per group, per continuous attribute) of SVM and kNN."""
    sizes = sorted({r["n_train"] for r in records})
    at = {size: [r for r in records if r["n_train"] == size] for size in sizes}

    def summary(value: Any) -> dict[str, list[float]]:
        per_size = [[value(r) for r in at[size]] for size in sizes]
        return {"mean": [float(np.mean(v)) for v in per_size], "std": [float(np.std(v)) for v in per_size]}

    variants = list(records[0]["accuracy"])
    curves: dict[str, Any] = {"sizes": sizes, "affordance_error": {
        v: summary(lambda r, v=v: 1.0 - np.mean(r["accuracy"][v])) for v in variants}}
    curves["attribute_error"] = {
        method: {**{group: summary(lambda r, m=method, n=names: np.mean([r["attribute_error"][m][x] for x in n]))
                    for group, names in ATTRIBUTE_GROUPS.items()},
                 **{name: summary(lambda r, m=method, n=name: r["attribute_error"][m][n])
                    for name in CONTINUOUS_ATTRIBUTES}}
        for method in ("svm", "knn")}
    return curves


def check_table(feature_table: Any) -> None:
    """Refuse (one line) a table this experiment cannot run on: not a hermans2011 table, neither of its schemas
    (``HERMANS2011_IMAGES``, what the converter writes, or ``HERMANS2011`` with every view stored), rows not
    uniquely identified, a stored histogram with missing or negative values or not summing to 1, a picture
    missing or not JPEG, a missing label, fewer than two categories. ``publish`` runs the same check, so
    every published hermans2011 dataset is learnable."""
    from afford_data.errors import InputError, ValidationFailed
    from afford_data.schemas import HERMANS2011, HERMANS2011_IMAGES
    from afford_data.tables import validate_table

    where = feature_table.path or "table"
    if feature_table.protocol != PROTOCOL:
        raise InputError(f"{where}: a {feature_table.protocol} table, not {PROTOCOL}")
    stored = _stored_views(feature_table)
    validate_table(feature_table, HERMANS2011 if stored else HERMANS2011_IMAGES)
    for view in VIEWS if stored else ("colour",):
        H = feature_table.view(view)
        bad = int((~np.isfinite(H) | (H < 0)).any(axis=1).sum())
        unnormalised = int((np.abs(np.nansum(H, axis=1) - 1.0) > 1e-6).sum())
        if bad or unnormalised:
            raise ValidationFailed(f"{where}: {bad or unnormalised} rows of the {view} view are not histograms "
                                   f"({'missing or negative values' if bad else 'not summing to 1'}); {PROTOCOL} "
                                   "needs every view of every image")
    if not stored:
        from learners.hermans2011_vision import PICTURE_COLUMN, pictures

        unreadable = sum(not (image or b"").startswith(b"\xff\xd8\xff") for image in pictures(feature_table))
        if unreadable:
            raise ValidationFailed(f"{where}: {unreadable} rows without a JPEG picture in {PICTURE_COLUMN}; "
                                   f"{PROTOCOL} learns its texton and SIFT vocabularies from every image")
    for name in (*ATTRIBUTES, *AFFORDANCES):
        missing = feature_table.table.column(name).null_count
        if missing:
            raise ValidationFailed(f"{where}: {missing} missing values in the label {name}; {PROTOCOL} needs "
                                   "every attribute and affordance of every image")
    if len(set(feature_table.column(GROUP_COLUMN))) < 2:
        raise ValidationFailed(f"{where}: {PROTOCOL} needs images of at least two categories")


def _load(dataset: Path | None, table: Path | None) -> tuple[Any, dict[str, tuple[Any, str]]]:
    """The feature table and its two splits (keyed "learning_curve", "novel") with where they came from."""
    return load_table_and_splits(
        "hermans2011", dataset, table, check_table=check_table,
        split_names={"learning_curve": LEARNING_CURVE_SPLIT, "novel": NOVEL_SPLIT},
        published_splits=published_splits, generated="generated (seed 0, as published)")


def _quick_note(results: dict[str, Any]) -> str:
    """What a ``--quick`` run measured, so that its numbers are not read as a failed reproduction."""
    config, folds = results["config"], results["folds"]
    return (f"Quick run (`--quick`): {results['provenance']['table']['rows']} images; training sizes "
            f"{', '.join(map(str, config['train_sizes']))} with {QUICK['n_repeats']} draws each and "
            f"{len(folds['novel_category'])} novel-category fold(s) ({QUICK['novel_repeats']} draw per category). "
            f"A smoke test of the pipeline, not a reproduction of Figs 6–10 (375 images, {len(TRAIN_SIZES)} sizes × "
            f"{N_REPEATS} draws).")


def _figures(directory: Path, results: dict[str, Any]) -> dict[str, str]:
    """Figs 6, 7, 9 (learning curves), 8 (per-affordance accuracy) and 10 (novel categories), like the paper's."""
    from matplotlib.figure import Figure

    directory.mkdir(parents=True, exist_ok=True)
    files = {"attributes": "fig6_attribute_error.png", "affordances": "fig7_affordance_error.png",
             "per_affordance": "fig8_per_affordance.png", "ground_truth": "fig9_ground_truth_attributes.png",
             "novel": "fig10_novel_category.png"}
    curves, metrics = results["learning_curves"], results["metrics"]
    sizes = curves["sizes"]

    def band(ax: Any, summary: dict[str, list[float]], **style: Any) -> None:
        mean, std = np.asarray(summary["mean"]), np.asarray(summary["std"])
        ax.plot(sizes, mean, marker="o", markersize=3, **style)
        ax.fill_between(sizes, mean - std, mean + std, alpha=0.15, color=style.get("color"))

    fig = Figure(figsize=(11, 6.5))
    fig.subplots_adjust(hspace=0.35, wspace=0.3)
    for i, name in enumerate((*ATTRIBUTE_GROUPS, *CONTINUOUS_ATTRIBUTES)):
        ax = fig.add_subplot(2, 3, i + 1)
        for method, style in (("svm", "-"), ("knn", "--")):
            band(ax, curves["attribute_error"][method][name], linestyle=style, color="C0" if method == "svm" else "C1",
                 label=method.upper() if method == "svm" else "k-NN")
        unit = name.rsplit("_", 1)[1] if name in CONTINUOUS_ATTRIBUTES else ""
        ax.set(title=name, xlabel="training size" if i >= 3 else "",
               ylabel=f"mean absolute error [{unit}]" if unit else "error rate")
        ax.legend(frameon=False, fontsize=8)
    fig.suptitle("Attribute prediction error versus training size (paper Fig. 6); mean ± std over draws")
    fig.savefig(directory / files["attributes"], dpi=100)

    fig = Figure(figsize=(10, 4.4))
    fig.subplots_adjust(top=0.82, wspace=0.25)
    for i, prefix in enumerate(("", "knn_")):
        ax = fig.add_subplot(1, 2, i + 1)
        for j, (method, title) in enumerate(METHODS.items()):
            band(ax, curves["affordance_error"][f"{prefix}{method}"], color=f"C{j}", label=title)
        ax.set(title="SVM (paper Fig. 7)" if not prefix else "k-NN", xlabel="training size",
               ylabel="affordance error rate" if i == 0 else "")
        ax.legend(frameon=False, fontsize=8)
    fig.suptitle("Affordance prediction error versus training size; mean ± std over draws")
    fig.savefig(directory / files["affordances"], dpi=100)

    fig = Figure(figsize=(10, 4.6))
    fig.subplots_adjust(bottom=0.2)
    ax = fig.add_subplot()
    width = 0.8 / len(METHODS)
    positions = np.arange(len(AFFORDANCES) + 1)
    for j, (method, title) in enumerate(METHODS.items()):
        names = [f"{method}_{a}" for a in (*AFFORDANCES, "total")]
        offset = (j - (len(METHODS) - 1) / 2) * width
        ax.bar(positions + offset, [metrics[n]["mean"] for n in names], width,
               yerr=[metrics[n]["std"] for n in names], color=f"C{j}", label=f"{title}, ours")
        ax.plot(positions + offset, [metrics[n]["paper"] for n in names], "D", color="black", markersize=4,
                label="paper" if j == 0 else None)
    ax.set(xticks=positions, xticklabels=[*AFFORDANCES, "total"], ylim=(0, 1.05), ylabel="accuracy",
           title=f"Per-affordance accuracy at training size {results['config']['largest_train_size']} "
                 "(paper Fig. 8; diamonds: the paper's)")
    ax.legend(frameon=False, fontsize=8, ncol=5, loc="upper center", bbox_to_anchor=(0.5, -0.08))
    fig.savefig(directory / files["per_affordance"], dpi=100)

    fig = Figure(figsize=(6, 4))
    ax = fig.add_subplot()
    band(ax, curves["affordance_error"]["ground_truth_attribute"], color="C4", label="true attributes")
    band(ax, curves["affordance_error"]["attribute"], color="C0", label="predicted attributes")
    ax.set(xlabel="training size", ylabel="affordance error rate",
           title="Affordance SVMs on ground-truth attributes (paper Fig. 9)")
    ax.legend(frameon=False)
    fig.savefig(directory / files["ground_truth"], dpi=100)

    fig = Figure(figsize=(8, 4.6))
    fig.subplots_adjust(bottom=0.24)
    ax = fig.add_subplot()
    held_out = [c for c in CATEGORIES if f"novel_{c}_attribute" in metrics]
    positions = np.arange(len(held_out))
    for j, (method, title) in enumerate((("attribute", "Att"), ("dp", "DP"))):
        names = [f"novel_{c}_{method}" for c in held_out]
        offset = (j - 0.5) * 0.4
        ax.bar(positions + offset, [metrics[n]["mean"] for n in names], 0.4, yerr=[metrics[n]["std"] for n in names],
               color=f"C{j}", label=f"{title}, ours")
        ax.plot(positions + offset, [metrics[n]["paper"] for n in names], "D", color="black", markersize=5,
                label="paper" if j == 0 else None)
    ax.set(xticks=positions, xticklabels=held_out, ylim=(0, 1.05), ylabel="accuracy", xlabel="held-out category",
           title="Novel categories: train on the other five (paper Fig. 10)")
    ax.legend(frameon=False, fontsize=8, ncol=3, loc="upper center", bbox_to_anchor=(0.5, -0.16))
    fig.savefig(directory / files["novel"], dpi=100)
    return {key: f"figures/{name}" for key, name in files.items()}


def _report(results: dict[str, Any], figures: dict[str, str]) -> str:
    """results.md: the paper's Figs 8 and 10 beside ours and the baselines, the learning curves, the figures;
    a ``--quick`` run says so first."""
    metrics, base, config = results["metrics"], results["baselines"], results["config"]

    def pct(value: float | None) -> str:
        return "—" if value is None else f"{100 * value:.2f}"

    def ours(name: str) -> str:
        return f"{pct(metrics[name]['mean'])} ± {pct(metrics[name]['std'])}" if name in metrics else "—"

    def baseline_cells(name: str) -> list[str]:
        return [pct(base[name][b]["mean"]) if name in base else "—" for b in ("majority", "1-NN", baselines.STUMP)]

    lines = [
        "# hermans2011: affordances via learned attributes", "",
        *([f"> **{results['note']}**", ""] if "note" in results else []),
        *(line for warning in results["warnings"] for line in (f"> **Warning:** {warning}.", "")),
        "Percent; mean ± std (population) over the random draws; baselines fitted on each draw's training part.", "",
        f"## Fig. 8: per-affordance accuracy, SVM, training size {config['largest_train_size']}", "",
        "| affordance | " + " | ".join(f"{t} paper | {t} ours" for t in METHODS.values())
        + " | majority | 1-NN | stump |",
        "|---|" + "---|" * (2 * len(METHODS) + 3),
    ]
    for name in (*AFFORDANCES, "total"):
        cells = [f"{pct(PAPER[f'{m}_{name}'])} | {ours(f'{m}_{name}')}" for m in METHODS]
        lines.append(f"| {name} | " + " | ".join(cells) + " | " + " | ".join(baseline_cells(f"dp_{name}")) + " |")
    paper_means = {m: np.mean(v[:-1]) for m, v in _FIG8.items()}
    lines += [
        "", "The paper's TOTAL row is not the mean of its rows (those means: "
        + ", ".join(f"{METHODS[m]} {v:.2f}" for m, v in paper_means.items()) + "); ours is the mean.", "",
        "k-NN (the paper's alternative; it reports that SVMs did better): "
        + ", ".join(f"{t} {ours(f'knn_{m}_total')}" for m, t in METHODS.items())
        + f". Affordance SVMs on ground-truth attributes (Fig. 9): {ours('ground_truth_attribute_total')}.", "",
        *_c_sensitivity(results, ours),
        "## Fig. 10: novel categories, SVM, the other five categories train", "",
        "| held out | Att paper | Att ours | DP paper | DP ours | majority | 1-NN | stump |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for category in (*CATEGORIES, "mean"):
        name = f"novel_{category}"
        if f"{name}_attribute" in metrics:
            lines.append(f"| {category} | {pct(PAPER[f'{name}_attribute'])} | {ours(f'{name}_attribute')} "
                         f"| {pct(PAPER[f'{name}_dp'])} | {ours(f'{name}_dp')} | "
                         + " | ".join(baseline_cells(f"{name}_dp")) + " |")
    lines += [
        "", "The paper's Fig. 10 lost its column headers in the text; its values are read in the paper's category "
        "order, and the DP row's stray seventh value dropped.", "",
        f"## Attributes and categories, training size {config['largest_train_size']}", "",
        "Error rates in percent, mean absolute errors in the attribute's unit.", "",
        *baselines.markdown_table(metrics, {n: b for n, b in base.items()
                                   if n.startswith(("attribute_error", "attribute_mae", "category"))},
                                  lambda n, v: "—" if v is None else (f"{v:.3g}" if "_mae_" in n else pct(v))),
        "", "## Learning curves: affordance error rate (%) per training size", "",
        "| training size | " + " | ".join(results["learning_curves"]["affordance_error"]) + " |",
        "|---|" + "---|" * len(results["learning_curves"]["affordance_error"]),
    ]
    curves = results["learning_curves"]
    for i, size in enumerate(curves["sizes"]):
        lines.append(f"| {size} | " + " | ".join(f"{pct(c['mean'][i])} ± {pct(c['std'][i])}"
                                                 for c in curves["affordance_error"].values()) + " |")
    provenance = results["provenance"]
    lines += [
        "", "## Figures", "", *(f"![{key}]({path})\n" for key, path in figures.items()),
        "## Provenance", "",
        f"- table sha256 `{provenance['table']['sha256']}` ({provenance['table']['rows']} rows)",
        *(f"- split `{s['name']}`, {s['source']}" for s in provenance["splits"].values()),
        f"- seed {config['seed']}, quick {config['quick']}; parameters in `results.json` → `config`", "",
    ]
    return "\n".join(lines)


def _c_sensitivity(results: dict[str, Any], ours: Any) -> list[str]:
    """The report's section on the SVMs' C: each method's total with C chosen by cross-validation (the default)
    beside SVM-light's C = 1, and the C the direct-perception SVMs chose."""
    metrics, largest = results["metrics"], results["config"]["largest_train_size"]
    if "c1_dp_total" not in metrics:
        return []
    chosen = [c for fold in results["folds"]["learning_curve"] if fold["n_train"] == largest
              for c in fold["dp_log2_C"] if c is not None]
    lines = [f"## The SVMs' C, training size {largest}", "",
             "The paper names SVM-light and no C. Ours is chosen per SVM by 3-fold cross-validation over 2^"
             f"{LOG2_C_GRID[0]:g} … 2^{LOG2_C_GRID[-1]:g}; beside it, every SVM at SVM-light's default C = 1.", "",
             "| method | paper | C by cross-validation | C = 1 |", "|---|---|---|---|"]
    lines += [f"| {title} | {100 * PAPER[f'{m}_total']:.2f} | {ours(f'{m}_total')} | {ours(f'c1_{m}_total')} |"
              for m, title in METHODS.items()]
    if chosen:
        values, counts = np.unique(chosen, return_counts=True)
        lines += ["", "The C the direct-perception SVMs chose (log2 C: how many of the "
                  f"{len(chosen)} SVMs): " + ", ".join(f"{v:g}: {n}" for v, n in zip(values, counts, strict=True))
                  + "."]
    return [*lines, ""]
