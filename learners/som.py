"""Hexagonal-lattice self-organising map trained online, with SOM Toolbox ``som_seqtrain`` semantics.

Implemented from the equations of ``specs/learners.md`` §7.1 (no toolbox code): units are numbered
column-major on an ``n_rows × n_cols`` ``hexa`` ``sheet`` lattice, unit ``u`` at row ``u mod n_rows`` and
column ``u // n_rows`` with coordinates x = col + ½·[row odd], y = row·√¾, so neighbours are 1 apart.
Each training step t = 1…T takes one sample x, finds its best-matching unit b = argmin_u ‖x − w_u‖² and
moves every unit: w_u ← w_u + α(t)·h(U(u, b), r(t))·(x − w_u).
"""

from __future__ import annotations

import math
import numbers
from collections.abc import Iterator
from typing import Any, Literal

import numpy as np
from scipy.spatial.distance import cdist
from sklearn.base import BaseEstimator, ClassNamePrefixFeaturesOutMixin, ClusterMixin, TransformerMixin
from sklearn.utils.validation import check_is_fitted, check_random_state, check_scalar, validate_data

Neighbourhood = Literal["gaussian", "cutgauss", "bubble", "ep"]
LearningRateSchedule = Literal["inv", "linear", "constant"]
SampleOrder = Literal["random", "permutation", "ordered"]

_NEIGHBOURHOODS = ("gaussian", "cutgauss", "bubble", "ep")
_SCHEDULES = ("inv", "linear", "constant")
_ORDERS = ("random", "permutation", "ordered")
_ADJACENT = 1.0 + 1e-9  # hex neighbours are exactly 1 apart; the slack absorbs √¾ rounding


def hex_lattice(n_rows: int, n_cols: int) -> tuple[np.ndarray, np.ndarray]:
    """Unit coordinates (n_units, 2) and unit-to-unit Euclidean distances (n_units, n_units)."""
    unit = np.arange(n_rows * n_cols)
    row, col = unit % n_rows, unit // n_rows
    coordinates = np.column_stack([col + 0.5 * (row % 2), row * math.sqrt(0.75)])
    return coordinates, cdist(coordinates, coordinates)


def learning_rates(schedule: LearningRateSchedule, initial: float, n_steps: int) -> np.ndarray:
    """α for steps 1…T as an array indexed 0…T−1.

    ``inv``: α₀ / (1 + 99(t−1)/(T−1)), from α₀ down to α₀/100; ``linear``: α₀(1 − t/T), reaching 0 at the
    last step; ``constant``: α₀.
    """
    t = np.arange(1, n_steps + 1, dtype=np.float64)
    if schedule == "inv":
        return initial / (1.0 + 99.0 * (t - 1) / max(n_steps - 1, 1))
    if schedule == "linear":
        return initial * (1.0 - t / n_steps)
    if schedule == "constant":
        return np.full(n_steps, float(initial))
    raise ValueError(f"learning_rate_schedule must be one of {_SCHEDULES}, got {schedule!r}")


def radii(initial: float, final: float, n_steps: int) -> np.ndarray:
    """Neighbourhood radius for steps 1…T, linear from ``initial`` to ``final``: r_ini + (r_fin − r_ini)(t−1)/(T−1)."""
    return initial + (final - initial) * np.arange(n_steps, dtype=np.float64) / max(n_steps - 1, 1)


def neighbourhood_weights(kind: Neighbourhood, squared_distances: np.ndarray, radius: float) -> np.ndarray:
    """h(U, r) for lattice distances U given squared: gaussian exp(−U²/2r²), cutgauss gaussian·[U ≤ r],
    bubble [U ≤ r], ep (1 − U²/r²)·[U ≤ r]. A zero radius uses r² = machine epsilon, as the toolbox does."""
    r2 = radius * radius or np.finfo(np.float64).eps
    u = squared_distances / r2
    if kind == "gaussian":
        return np.exp(-0.5 * u)
    if kind == "cutgauss":
        return np.exp(-0.5 * u) * (u <= 1.0)
    if kind == "bubble":
        return (u <= 1.0).astype(np.float64)
    if kind == "ep":
        return (1.0 - u) * (u <= 1.0)
    raise ValueError(f"neighbourhood must be one of {_NEIGHBOURHOODS}, got {kind!r}")


def _tiles(samples: np.ndarray, n_units: int, chunk_elements: int = 1 << 16) -> Iterator[np.ndarray]:
    """Each sample as a (n_features, n_units) tile of identical columns, built a chunk at a time.

    Subtracting the codebook from a tile is a contiguous operation, which numpy does markedly faster
    than broadcasting a column; the chunk keeps the tiles in cache. The tiles are views into one reused
    buffer: each is valid until the next is drawn.
    """
    n_samples, n_features = samples.shape
    size = max(1, chunk_elements // (n_features * n_units))
    buffer = np.empty((min(size, n_samples), n_features, n_units))
    for start in range(0, n_samples, size):
        chunk = buffer[: min(size, n_samples - start)]
        chunk[...] = samples[start : start + size, :, None]
        yield from chunk


class HexSOM(ClassNamePrefixFeaturesOutMixin, TransformerMixin, ClusterMixin, BaseEstimator):
    """Online (per-sample) SOM on a hexagonal sheet lattice (SOM Toolbox ``som_seqtrain`` semantics).

    Every choice the papers leave open is a parameter; ``None`` means the SOM Toolbox default.

    Parameters
    ----------
    n_rows, n_cols : lattice size (10 × 10 in Ridge et al. 2009).
    learning_rate : initial α₀ (toolbox sequential rough phase: 0.5; Ridge 2009 uses 0.7).
    learning_rate_schedule : ``inv`` (toolbox default), ``linear`` or ``constant``; see ``learning_rates``.
    neighbourhood : ``gaussian`` (toolbox default), ``cutgauss``, ``bubble`` or ``ep``.
    radius_initial : r_ini; None → max(1, ⌈max(n_rows, n_cols)/4⌉) (toolbox, after random init).
    radius_final : r_fin; None → max(1, r_ini/4) (toolbox rough phase).
    n_epochs : E, T = E·n_samples steps; None → ⌈10·n_units/n_samples⌉ (toolbox rough phase).
    sample_order : ``random`` (toolbox default: each step draws a sample uniformly, with replacement),
        ``permutation`` (each epoch visits every sample once in a fresh random order) or ``ordered``.
    init : ``random`` (uniform within each feature's training min–max, toolbox ``som_randinit``) or an
        array (n_units, n_features) of initial codebook vectors, row u for unit u.
    random_state : seed for the initial codebook and the sample order.

    Attributes
    ----------
    codebook_ : (n_units, n_features) trained codebook vectors.
    lattice_coordinates_ : (n_units, 2) hex coordinates of the units.
    lattice_distances_ : (n_units, n_units) Euclidean unit-to-unit distances on the lattice.
    labels_ : (n_samples,) best-matching unit of each training sample after training.
    radius_initial_, radius_final_, n_epochs_, n_steps_ : the values the defaults resolved to.
    """

    def __init__(
        self,
        n_rows: int = 10,
        n_cols: int = 10,
        *,
        learning_rate: float = 0.5,
        learning_rate_schedule: LearningRateSchedule = "inv",
        neighbourhood: Neighbourhood = "gaussian",
        radius_initial: float | None = None,
        radius_final: float | None = None,
        n_epochs: int | None = None,
        sample_order: SampleOrder = "random",
        init: str | np.ndarray = "random",
        random_state: int | np.random.RandomState | None = None,
    ) -> None:
        self.n_rows = n_rows
        self.n_cols = n_cols
        self.learning_rate = learning_rate
        self.learning_rate_schedule = learning_rate_schedule
        self.neighbourhood = neighbourhood
        self.radius_initial = radius_initial
        self.radius_final = radius_final
        self.n_epochs = n_epochs
        self.sample_order = sample_order
        self.init = init
        self.random_state = random_state

    @property
    def n_units(self) -> int:
        """Number of lattice units, n_rows · n_cols."""
        return self.n_rows * self.n_cols

    @property
    def _n_features_out(self) -> int:
        return self.n_units

    def fit(self, X: Any, y: None = None) -> HexSOM:
        """Initialise the codebook and train it online on the rows of ``X`` (``y`` is ignored)."""
        X = validate_data(self, X, dtype=np.float64, ensure_min_samples=1)
        self._check_params()
        n_samples = X.shape[0]
        rng = check_random_state(self.random_state)
        self.lattice_coordinates_, self.lattice_distances_ = hex_lattice(self.n_rows, self.n_cols)
        self.radius_initial_ = float(
            max(1, math.ceil(max(self.n_rows, self.n_cols) / 4)) if self.radius_initial is None
            else self.radius_initial
        )
        self.radius_final_ = float(
            max(1.0, self.radius_initial_ / 4) if self.radius_final is None else self.radius_final
        )
        self.n_epochs_ = (
            math.ceil(10 * self.n_units / n_samples) if self.n_epochs is None else int(self.n_epochs)
        )
        self.n_steps_ = self.n_epochs_ * n_samples
        codebook = self._initial_codebook(X, rng)
        order = self._sample_order(n_samples, rng)
        alphas = learning_rates(self.learning_rate_schedule, self.learning_rate, self.n_steps_)
        self.codebook_ = self._train(codebook, X[order], alphas, radii(
            self.radius_initial_, self.radius_final_, self.n_steps_))
        self.labels_ = self._squared_distances(X).argmin(axis=1)
        return self

    def _check_params(self) -> None:
        check_scalar(self.n_rows, "n_rows", numbers.Integral, min_val=1)
        check_scalar(self.n_cols, "n_cols", numbers.Integral, min_val=1)
        check_scalar(self.learning_rate, "learning_rate", numbers.Real, min_val=0.0, include_boundaries="neither")
        for name in ("radius_initial", "radius_final"):
            if getattr(self, name) is not None:
                check_scalar(getattr(self, name), name, numbers.Real, min_val=0.0)
        if self.n_epochs is not None:
            check_scalar(self.n_epochs, "n_epochs", numbers.Integral, min_val=1)
        for name, allowed in (("learning_rate_schedule", _SCHEDULES), ("neighbourhood", _NEIGHBOURHOODS),
                              ("sample_order", _ORDERS)):
            if getattr(self, name) not in allowed:
                raise ValueError(f"{name} must be one of {allowed}, got {getattr(self, name)!r}")
        if isinstance(self.init, str) and self.init != "random":
            raise ValueError(f"init must be 'random' or an array of codebook vectors, got {self.init!r}")

    def _initial_codebook(self, X: np.ndarray, rng: np.random.RandomState) -> np.ndarray:
        if not isinstance(self.init, str):
            codebook = np.array(self.init, dtype=np.float64)
            if codebook.shape != (self.n_units, X.shape[1]):
                raise ValueError(f"init must have shape {(self.n_units, X.shape[1])}, got {codebook.shape}")
            return codebook
        low, high = X.min(axis=0), X.max(axis=0)
        return low + rng.uniform(size=(self.n_units, X.shape[1])) * (high - low)

    def _sample_order(self, n_samples: int, rng: np.random.RandomState) -> np.ndarray:
        if self.sample_order == "random":
            return rng.randint(n_samples, size=self.n_steps_)
        if self.sample_order == "permutation":
            return np.concatenate([rng.permutation(n_samples) for _ in range(self.n_epochs_)])
        return np.tile(np.arange(n_samples), self.n_epochs_)

    def _train(self, codebook: np.ndarray, samples: np.ndarray, alphas: np.ndarray,
               steps_radii: np.ndarray) -> np.ndarray:
        """Run the online steps, one sample per row of ``samples``; returns the trained codebook.

        The codebook is held transposed (features × units) so each step is a handful of contiguous
        numpy calls: one difference, one squared norm per unit (a dot with ones), an argmin, the
        neighbourhood row of the BMU and one scaled add. For the Gaussian the neighbourhood and α are
        taken together in log space, log(α h) = −U²/(2r²) + log α, as one dot of (−1/2r², log α) with
        the stacked rows (U², 1) of the BMU.
        """
        squared = self.lattice_distances_**2
        r2 = steps_radii**2
        r2[r2 == 0] = np.finfo(np.float64).eps
        weights_t = np.ascontiguousarray(codebook.T)
        difference = np.empty_like(weights_t)
        square = np.empty_like(weights_t)
        distance = np.empty(self.n_units)
        h = np.empty(self.n_units)
        ones = np.ones(samples.shape[1])
        subtract, multiply, add, dot, exp = np.subtract, np.multiply, np.add, np.dot, np.exp
        tiles = _tiles(samples, self.n_units)
        if self.neighbourhood == "gaussian":
            stacked = np.ascontiguousarray(np.stack([squared, np.ones_like(squared)], axis=1))
            with np.errstate(divide="ignore"):  # α = 0 (last linear step) → log α = −inf → h = 0
                coefficients = np.column_stack([-0.5 / r2, np.log(alphas)])
            for x, coefficient in zip(tiles, coefficients, strict=True):
                subtract(x, weights_t, difference)
                multiply(difference, difference, square)
                bmu = dot(ones, square, distance).argmin()
                exp(dot(coefficient, stacked[bmu], h), h)
                multiply(difference, h, difference)
                add(weights_t, difference, weights_t)
        else:
            for x, alpha, radius in zip(tiles, alphas.tolist(), steps_radii.tolist(), strict=True):
                subtract(x, weights_t, difference)
                multiply(difference, difference, square)
                bmu = dot(ones, square, distance).argmin()
                multiply(neighbourhood_weights(self.neighbourhood, squared[bmu], radius), alpha, h)
                multiply(difference, h, difference)
                add(weights_t, difference, weights_t)
        return np.ascontiguousarray(weights_t.T)

    def _squared_distances(self, X: Any) -> np.ndarray:
        """Squared Euclidean distances (n_samples, n_units) of validated ``X`` to the codebook."""
        return cdist(X, self.codebook_, "sqeuclidean")

    def _check(self, X: Any) -> np.ndarray:
        check_is_fitted(self, "codebook_")
        return validate_data(self, X, dtype=np.float64, reset=False)

    def transform(self, X: Any) -> np.ndarray:
        """Euclidean distance of every sample to every unit's codebook vector, (n_samples, n_units)."""
        return np.sqrt(self._squared_distances(self._check(X)))

    def bmu(self, X: Any) -> np.ndarray:
        """Index of the best-matching unit of each sample (first unit on ties, as in training)."""
        return self._squared_distances(self._check(X)).argmin(axis=1)

    def predict(self, X: Any) -> np.ndarray:
        """Best-matching unit of each sample (the SOM's quantisation cell, as a cluster label)."""
        return self.bmu(X)

    def activations(self, X: Any, radius: float | None = None) -> np.ndarray:
        """Gaussian lattice activation of every unit around each sample's BMU, (n_samples, n_units):
        exp(−U(u, bmu)²/(2σ²)) with σ = ``radius``, by default r_ini/2 (Ridge's Hebbian-map convention)."""
        sigma = self.radius_initial_ / 2 if radius is None else radius
        return neighbourhood_weights("gaussian", self.lattice_distances_[self.bmu(X)] ** 2, sigma)

    def quantization_error(self, X: Any) -> float:
        """Mean Euclidean distance of the samples to their best-matching codebook vectors."""
        return float(np.sqrt(self._squared_distances(self._check(X)).min(axis=1)).mean())

    def topographic_error(self, X: Any) -> float:
        """Fraction of samples whose best and second-best matching units are not lattice neighbours."""
        if self.n_units < 2:
            raise ValueError("the topographic error needs at least two units")
        distances = self._squared_distances(self._check(X))
        best_two = np.argsort(distances, axis=1, kind="stable")[:, :2]
        return float(np.mean(self.lattice_distances_[best_two[:, 0], best_two[:, 1]] > _ADJACENT))
