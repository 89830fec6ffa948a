"""Online learning vector quantisation: GLVQ, GRLVQ, SRNG (supervised) and SSLVQ (self-supervised, two views).

Implemented from the equations of ``specs/learners.md`` §4 and §7.2–7.4 (the authors' GPL code is read as a
specification only). Every learner is trained one sample at a time (``partial_fit``); ``fit`` runs
``n_epochs`` passes, each over a fresh random permutation of the samples. Distances are the relevance-weighted
squared Euclidean d(x, w) = Σ_d λ_d (x_d − w_d)², λ uniform 1/d unless a relevance rule adapts it.

The step rules are plain functions on the codebook (``glvq_step``, ``grlvq_step``, ``srng_step``,
``sslvq_step``) so that each can be checked against a hand-computed step; they update in place.
"""

from __future__ import annotations

import math
import numbers
from typing import Any, Literal

import numpy as np
from sklearn.base import BaseEstimator, ClassifierMixin
from sklearn.utils.multiclass import check_classification_targets
from sklearn.utils.validation import check_array, check_is_fitted, check_random_state, check_scalar, validate_data

from learners.som import hex_lattice, neighbourhood_weights

GRLVQVariant = Literal["ridge_code", "paper"]
SRNGVariant = Literal["paris", "paper"]
ClassDiscovery = Literal["xmeans", "vote"]
AlphaSchedule = Literal["constant", "linear"]


def _sigmoid(value: float) -> float:
    return 0.5 * (1.0 + math.tanh(0.5 * value))  # = 1/(1 + e^−v), without overflow


def weighted_distances(prototypes: np.ndarray, x: np.ndarray, relevances: np.ndarray) -> np.ndarray:
    """d(x, w_i) = Σ_d λ_d (x_d − w_id)² for every prototype row."""
    return ((prototypes - x) ** 2) @ relevances


def _nearest_correct_and_wrong(distances: np.ndarray, correct: np.ndarray) -> tuple[int, int]:
    """Indices of the nearest prototype of the sample's class (J) and of any other class (K)."""
    return int(np.where(correct, distances, np.inf).argmin()), int(np.where(correct, np.inf, distances).argmin())


def glvq_step(prototypes: np.ndarray, prototype_labels: np.ndarray, relevances: np.ndarray, x: np.ndarray,
              label: Any, alpha: float, t: int) -> None:
    """One GLVQ step (spec §4.4, Ridge's ``GLVQUpdateRule``): μ = (d_J − d_K)/(d_J + d_K), f = σ(μ·t),
    f' = f(1 − f); w_J += 4α f' d_K/(d_J+d_K)² (x − w_J); w_K −= 4α f' d_J/(d_J+d_K)² (x − w_K)."""
    distances = weighted_distances(prototypes, x, relevances)
    J, K = _nearest_correct_and_wrong(distances, prototype_labels == label)
    d_J, d_K = distances[J], distances[K]
    total = d_J + d_K
    if total <= 0:
        return
    f = _sigmoid((d_J - d_K) / total * t)
    slope = f * (1 - f)
    prototypes[J] += 4 * alpha * slope * d_K / total**2 * (x - prototypes[J])
    prototypes[K] -= 4 * alpha * slope * d_J / total**2 * (x - prototypes[K])


def grlvq_step(prototypes: np.ndarray, prototype_labels: np.ndarray, relevances: np.ndarray, x: np.ndarray,
               label: Any, alpha: float, relevance_alpha: float, *, slope: float = 10.0,
               variant: GRLVQVariant = "ridge_code") -> None:
    """One GRLVQ step; ``relevances`` are updated too (clipped at 0, renormalised to Σλ = 1).

    ``ridge_code`` (spec §4.4): f = σ(ξμ), f' = ξ f(1−f); w_J += 4α f' d_K/(d_J+d_K) λ⊙(x−w_J),
    w_K −= 4α f' d_J/(d_J+d_K) λ⊙(x−w_K), λ −= 2α_λ f' [d_K (x−w_J)² − d_J (x−w_K)²]/(d_J+d_K).
    ``paper`` (§7.3, Hammer & Villmann): the gradient of f(μ), every term over (d_J+d_K)²:
    w_J += α·2f'·2d_K/(d_J+d_K)²·λ⊙(x−w_J), the same for w_K with −/d_J, λ −= α_λ f' [2d_K (x−w_J)² −
    2d_J (x−w_K)²]/(d_J+d_K)². Both rules use the differences before the step.
    """
    distances = weighted_distances(prototypes, x, relevances)
    J, K = _nearest_correct_and_wrong(distances, prototype_labels == label)
    d_J, d_K = distances[J], distances[K]
    total = d_J + d_K
    if total <= 0:
        return
    f = _sigmoid(slope * (d_J - d_K) / total)
    derivative = slope * f * (1 - f)
    diff_J, diff_K = x - prototypes[J], x - prototypes[K]
    if variant == "ridge_code":
        scale_w, scale_l = 4 * alpha * derivative / total, 2 * relevance_alpha * derivative / total
    else:
        scale_w, scale_l = 4 * alpha * derivative / total**2, 2 * relevance_alpha * derivative / total**2
    prototypes[J] += scale_w * d_K * relevances * diff_J
    prototypes[K] -= scale_w * d_J * relevances * diff_K
    relevances -= scale_l * (d_K * diff_J**2 - d_J * diff_K**2)
    _normalise_relevances(relevances)


def srng_step(prototypes: np.ndarray, prototype_labels: np.ndarray, relevances: np.ndarray, x: np.ndarray,
              label: Any, alpha: float, relevance_alpha: float, *, slope: float = 2.0, gamma: float = 2.0,
              variant: SRNGVariant = "paris") -> None:
    """One SRNG step (spec §4.4, §7.4): every correct-class prototype w_j, in rank order r_j of its distance,
    moves with weight h = e^{−r_j/γ}/C (C = Σ_k e^{−k/γ}); the nearest wrong one w⁻ moves away for each.

    ε_k = α, ε_l = α/5, ε_λ = min(α_λ, ε_l/10); s = σ(ξμ_j), f' = ξ s(1−s). ``paris`` (Paris's
    ``srng_model``, used by Ridge): one (d_j + d⁻) in the denominators; ``paper``: (d_j + d⁻)². Distances and
    Λ are those before the step; the prototypes move in place inside the rank loop (w⁻'s difference at rank j
    is the one left by ranks < j); Δλ is summed over the ranks (each with its differences before its move),
    applied after the loop, then clipped at 0 and renormalised. Weights h < 1e-9 are skipped.
    """
    distances = weighted_distances(prototypes, x, relevances)
    correct = prototype_labels == label
    K = int(np.where(correct, np.inf, distances).argmin())
    d_K = distances[K]
    ranked = np.flatnonzero(correct)[np.argsort(distances[correct], kind="stable")]
    h = np.exp(-np.arange(len(ranked)) / gamma)
    h /= h.sum()
    eps_k, eps_l = alpha, alpha / 5
    eps_lambda = min(relevance_alpha, eps_l / 10)
    d_j = distances[ranked]
    total = d_j + d_K
    active = (h >= 1e-9) & (total > 0)
    safe = np.where(active, total, 1.0)
    s = 0.5 * (1.0 + np.tanh(0.5 * slope * (d_j - d_K) / safe))
    common = np.where(active, slope * s * (1 - s) * h / (safe if variant == "paris" else safe**2), 0.0)
    # The rank loop, vectorised: w⁻ moves once per rank, w⁻ −= c_j ⊙ (x − w⁻), so before rank j its
    # difference is (x − w⁻₀) ⊙ Π_{i<j} (1 + c_i) with c_i = 4 ε_l common_i d_i λ.
    lam = relevances.copy()
    factors = 1.0 + 4 * eps_l * (common * d_j)[:, None] * lam
    diff_K0 = x - prototypes[K]
    before = np.vstack([np.ones_like(lam), np.cumprod(factors, axis=0)[:-1]])
    diff_K = diff_K0 * before
    diff_j = x - prototypes[ranked]
    relevances -= 2 * eps_lambda * (common[:, None] * (d_K * diff_j**2 - d_j[:, None] * diff_K**2)).sum(axis=0)
    prototypes[ranked] += 4 * eps_k * (common * d_K)[:, None] * lam * diff_j
    prototypes[K] = x - diff_K0 * np.cumprod(factors, axis=0)[-1]
    _normalise_relevances(relevances)


def _normalise_relevances(relevances: np.ndarray) -> None:
    np.maximum(relevances, 0.0, out=relevances)
    total = relevances.sum()
    if total > 0:
        relevances /= total
    else:  # every relevance clipped away: start again from uniform
        relevances[:] = 1.0 / len(relevances)


def sslvq_step(prototypes: np.ndarray, relevances: np.ndarray, x: np.ndarray, ranking: np.ndarray,
               auxiliary: np.ndarray, mean: float, std: float, alpha: float, tau: int) -> tuple[int, int] | None:
    """One SSLVQ step (spec §4.2 step 4, Ridge's ``HeurGLVQUpdateRule``); returns (J, K) or None (skipped).

    ``ranking`` orders the prototypes by distance to ``x``; ``auxiliary`` holds each prototype's Hellinger
    distance δ to the output activations. J = first ranked with δ < μ_δ − σ_δ ("correct"), K = first with
    δ > μ_δ + σ_δ ("incorrect"). μ = (d_J−d_K)/(d_J+d_K), f = σ(μτ), f' = f(1−f), p_J = 1−δ_J, p_K = δ_K,
    g = p_J + p_K + 1; w_J += α f' d_K g/(d_J+d_K)² λ⊙(x−w_J); w_K −= α f' d_J g/(d_J+d_K)² λ⊙(x−w_K).
    """
    ranked = auxiliary[ranking]
    correct = np.flatnonzero(ranked < mean - std)  # NaN (no co-occurrence yet) is neither
    wrong = np.flatnonzero(ranked > mean + std)
    if not len(correct) or not len(wrong):
        return None
    J, K = int(ranking[correct[0]]), int(ranking[wrong[0]])
    diff_J, diff_K = x - prototypes[J], x - prototypes[K]
    d_J, d_K = float(diff_J**2 @ relevances), float(diff_K**2 @ relevances)
    total = d_J + d_K
    if total <= 0:
        return None
    f = _sigmoid((d_J - d_K) / total * tau)
    scale = alpha * f * (1 - f) * (1 - auxiliary[J] + auxiliary[K] + 1) / total**2
    prototypes[J] += scale * d_K * relevances * diff_J
    prototypes[K] -= scale * d_J * relevances * diff_K
    return J, K


def hellinger(rows: np.ndarray, q: np.ndarray) -> np.ndarray:
    """√(Σ_j (√p_j − √q_j)²) of each row p = W[i]/ΣW[i] against q/Σq (NaN for an all-zero row)."""
    sums = rows.sum(axis=1, keepdims=True)
    with np.errstate(invalid="ignore", divide="ignore"):
        p = rows / sums
    return np.sqrt(((np.sqrt(p) - np.sqrt(q / q.sum())) ** 2).sum(axis=1))


class RunningStat:
    """Running mean and sample standard deviation (Welford; n − 1; 0 for fewer than two values)."""

    def __init__(self) -> None:
        self.n, self.mean, self._m2 = 0, 0.0, 0.0

    def push(self, value: float) -> None:
        """Add one value; NaN counts as 0 (Ridge's ``RunningStat``)."""
        value = 0.0 if math.isnan(value) else float(value)
        self.n += 1
        delta = value - self.mean
        self.mean += delta / self.n
        self._m2 += delta * (value - self.mean)

    @property
    def std(self) -> float:
        """Sample standard deviation of the values pushed so far."""
        return math.sqrt(self._m2 / (self.n - 1)) if self.n > 1 else 0.0


def block_labels(classes: np.ndarray, n_prototypes: int) -> np.ndarray:
    """Prototype labels in contiguous blocks of ⌊n/C⌋, the last class taking the remainder (spec §4.4)."""
    block = n_prototypes // len(classes)
    index = np.minimum(np.arange(n_prototypes) // block, len(classes) - 1)
    return classes[index]


def uniform_codebook(X: np.ndarray, n_units: int, rng: np.random.RandomState) -> np.ndarray:
    """Codebook vectors drawn uniformly within each feature's min–max over ``X`` (``som_randinit``)."""
    low, high = X.min(axis=0), X.max(axis=0)
    return low + rng.uniform(size=(n_units, X.shape[1])) * (high - low)


class _OnlineLVQ(ClassifierMixin, BaseEstimator):
    """Shared machinery of the supervised online LVQ classifiers (prototypes in class blocks, λ-weighted
    nearest-prototype rule, ``fit`` = epochs of ``partial_fit`` over fresh permutations)."""

    _adapts_relevances = False

    def fit(self, X: Any, y: Any) -> _OnlineLVQ:
        """Initialise the prototypes and train ``n_epochs`` passes over (``X``, ``y``), one sample at a time."""
        X, y = validate_data(self, X, y, dtype=np.float64)
        check_classification_targets(y)
        self._check_params()
        rng = check_random_state(self.random_state)
        self._initialise(X, np.unique(y), rng)
        for _ in range(self.n_epochs):
            order = rng.permutation(len(X))
            self._train(X[order], y[order])
        return self

    def partial_fit(self, X: Any, y: Any, classes: Any = None) -> _OnlineLVQ:
        """Train one step per row of (``X``, ``y``), in order; the first call needs ``classes`` (all of them)
        unless ``y`` holds every class, and initialises the prototypes within the range of its ``X``."""
        first = not hasattr(self, "prototypes_")
        X, y = validate_data(self, X, y, dtype=np.float64, reset=first)
        check_classification_targets(y)
        if first:
            self._check_params()
            self._initialise(X, np.unique(y) if classes is None else np.unique(classes),
                             check_random_state(self.random_state))
        unknown = np.setdiff1d(y, self.classes_)
        if len(unknown):
            raise ValueError(f"y holds classes not given on the first partial_fit: {unknown.tolist()}")
        self._train(X, y)
        return self

    def _check_params(self) -> None:
        check_scalar(self.n_prototypes, "n_prototypes", numbers.Integral, min_val=2)
        check_scalar(self.n_epochs, "n_epochs", numbers.Integral, min_val=1)
        check_scalar(self.learning_rate, "learning_rate", numbers.Real, min_val=0.0, include_boundaries="neither")
        if self._adapts_relevances:
            check_scalar(self.relevance_learning_rate, "relevance_learning_rate", numbers.Real, min_val=0.0)
            check_scalar(self.slope, "slope", numbers.Real, min_val=0.0, include_boundaries="neither")

    def _initialise(self, X: np.ndarray, classes: np.ndarray, rng: np.random.RandomState) -> None:
        if len(classes) < 2:
            raise ValueError(f"{type(self).__name__} needs at least two classes; got {len(classes)} class")
        if self.n_prototypes < len(classes):
            raise ValueError(f"n_prototypes={self.n_prototypes} is fewer than the {len(classes)} classes")
        self.classes_ = classes
        self.prototype_labels_ = block_labels(classes, self.n_prototypes)
        if isinstance(self.init, str):
            if self.init != "random":
                raise ValueError(f"init must be 'random' or an array of prototypes, got {self.init!r}")
            self.prototypes_ = uniform_codebook(X, self.n_prototypes, rng)
        else:
            self.prototypes_ = np.array(self.init, dtype=np.float64)
            if self.prototypes_.shape != (self.n_prototypes, X.shape[1]):
                raise ValueError(f"init must have shape {(self.n_prototypes, X.shape[1])}, "
                                 f"got {self.prototypes_.shape}")
        self.relevances_ = np.full(X.shape[1], 1.0 / X.shape[1])
        self.n_steps_ = 0

    def _train(self, X: np.ndarray, y: np.ndarray) -> None:
        for x, label in zip(X, y, strict=True):
            self.n_steps_ += 1
            self._step(x, label)

    def _step(self, x: np.ndarray, label: Any) -> None:
        raise NotImplementedError

    def predict(self, X: Any) -> np.ndarray:
        """The label of the nearest prototype under the (learnt) relevances."""
        check_is_fitted(self, "prototypes_")
        X = validate_data(self, X, dtype=np.float64, reset=False)
        distances = ((X[:, None, :] - self.prototypes_[None]) ** 2) @ self.relevances_
        return self.prototype_labels_[distances.argmin(axis=1)]


class GLVQ(_OnlineLVQ):
    """Generalised LVQ (Sato & Yamada), online, Ridge's rule (``glvq_step``). Distances use the uniform mask
    λ = 1/d (spec §4.1's metric) while the update has no λ (§4.4), so the step is d times that of unit weights.

    Parameters
    ----------
    n_prototypes : prototypes, labelled in contiguous class blocks (64 = 8×8 in the paper).
    learning_rate : α (0.2).
    n_epochs : passes of ``fit``.
    init : ``random`` (uniform in the training range) or an (n_prototypes, n_features) array.
    random_state : seeds the initial prototypes and ``fit``'s permutations.

    Attributes: classes_, prototypes_, prototype_labels_, relevances_ (uniform, fixed), n_steps_.
    """

    def __init__(self, n_prototypes: int = 64, *, learning_rate: float = 0.2, n_epochs: int = 1,
                 init: str | np.ndarray = "random", random_state: Any = None) -> None:
        self.n_prototypes = n_prototypes
        self.learning_rate = learning_rate
        self.n_epochs = n_epochs
        self.init = init
        self.random_state = random_state

    def _step(self, x: np.ndarray, label: Any) -> None:
        glvq_step(self.prototypes_, self.prototype_labels_, self.relevances_, x, label, self.learning_rate,
                  self.n_steps_)


class GRLVQ(_OnlineLVQ):
    """Generalised relevance LVQ (Hammer & Villmann), online (``grlvq_step``).

    Parameters as ``GLVQ``, and: relevance_learning_rate α_λ (0.1); slope ξ of the sigmoid (10, Ridge's
    code); variant ``ridge_code`` (default, the reproduction) or ``paper``. Attributes: relevances_ (learnt).
    """

    _adapts_relevances = True

    def __init__(self, n_prototypes: int = 64, *, learning_rate: float = 0.2, relevance_learning_rate: float = 0.1,
                 slope: float = 10.0, variant: GRLVQVariant = "ridge_code", n_epochs: int = 1,
                 init: str | np.ndarray = "random", random_state: Any = None) -> None:
        self.n_prototypes = n_prototypes
        self.learning_rate = learning_rate
        self.relevance_learning_rate = relevance_learning_rate
        self.slope = slope
        self.variant = variant
        self.n_epochs = n_epochs
        self.init = init
        self.random_state = random_state

    def _check_params(self) -> None:
        super()._check_params()
        if self.variant not in ("ridge_code", "paper"):
            raise ValueError(f"variant must be 'ridge_code' or 'paper', got {self.variant!r}")

    def _step(self, x: np.ndarray, label: Any) -> None:
        grlvq_step(self.prototypes_, self.prototype_labels_, self.relevances_, x, label, self.learning_rate,
                   self.relevance_learning_rate, slope=self.slope, variant=self.variant)


class SRNG(_OnlineLVQ):
    """Supervised relevance neural gas (Hammer, Strickert & Villmann), online (``srng_step``).

    Parameters as ``GRLVQ``, with slope ξ = 2 and ``gamma`` the rank range γ (2: Ridge calls Paris's
    ``srng_model`` once per sample, so γ stays at its start value); variant ``paris`` or ``paper``.
    """

    _adapts_relevances = True

    def __init__(self, n_prototypes: int = 64, *, learning_rate: float = 0.2, relevance_learning_rate: float = 0.1,
                 slope: float = 2.0, gamma: float = 2.0, variant: SRNGVariant = "paris", n_epochs: int = 1,
                 init: str | np.ndarray = "random", random_state: Any = None) -> None:
        self.n_prototypes = n_prototypes
        self.learning_rate = learning_rate
        self.relevance_learning_rate = relevance_learning_rate
        self.slope = slope
        self.gamma = gamma
        self.variant = variant
        self.n_epochs = n_epochs
        self.init = init
        self.random_state = random_state

    def _check_params(self) -> None:
        super()._check_params()
        check_scalar(self.gamma, "gamma", numbers.Real, min_val=0.0, include_boundaries="neither")
        if self.variant not in ("paris", "paper"):
            raise ValueError(f"variant must be 'paris' or 'paper', got {self.variant!r}")

    def _step(self, x: np.ndarray, label: Any) -> None:
        srng_step(self.prototypes_, self.prototype_labels_, self.relevances_, x, label, self.learning_rate,
                  self.relevance_learning_rate, slope=self.slope, gamma=self.gamma, variant=self.variant)


class SSLVQ(BaseEstimator):
    """Self-supervised multi-view LVQ (Ridge & Ude 2013, spec §4.1–4.3): an input (object) and an output
    (effect) hex SOM, a Hebbian co-occurrence map between them, and self-supervised LVQ in the input view.

    ``fit(X, Y)`` / ``partial_fit(X, Y)`` take paired rows of the two views; no labels are used. After
    training, ``discover()`` clusters the output prototypes (X-means, or the validity-index vote),
    projects the clusters onto the input prototypes through the Hebbian map, culls the ambiguous input
    prototypes and computes the FRC relevances; ``predict(X)`` gives the output cluster predicted for input
    rows (nearest surviving input prototype, under the FRC relevances when ``relevance='frc'``) and
    ``output_clusters(Y)`` the cluster of output rows. Both call ``discover()`` when training moved on.

    Parameters
    ----------
    n_rows, n_cols : both lattices (8×8 hexa sheet in the paper).
    learning_rate : α (0.2). learning_rate_schedule : ``constant`` (``rundemo.m``) or ``linear``
        (``runexperiment.m``: α(1 − (t−s)/L) in the input SOM phase and for the output SOM; SSLVQ constant).
    radius_initial, radius_final : linear radius within each SOM phase (3 → 1).
    activation_radius : σ_a of the Hebbian activations; None → max(n_rows, n_cols)/4 (2 for 8×8).
    phase_shift : fraction of the T steps trained as a SOM before SSLVQ starts (paper 0.1; code 0.5).
    n_epochs : passes of ``fit``. n_steps : T for ``partial_fit`` (the schedules are fractions of the run;
        ``fit`` sets it to n_epochs × n_samples).
    relevance : ``frc`` (SSLVQ (FRC)) or ``none`` (SSLVQ), the metric of ``predict`` only (training never uses it).
    class_discovery : ``xmeans`` (the paper) or ``vote`` (the code's validity-index vote); k_max its largest K.
    init, output_init : ``random`` (uniform in the range of the first batch) or initial codebooks.
    random_state : seeds the codebooks, ``fit``'s permutations and the class discovery.
    """

    def __init__(self, n_rows: int = 8, n_cols: int = 8, *, learning_rate: float = 0.2,
                 learning_rate_schedule: AlphaSchedule = "constant", radius_initial: float = 3.0,
                 radius_final: float = 1.0, activation_radius: float | None = None, phase_shift: float = 0.1,
                 n_epochs: int = 1, n_steps: int | None = None, relevance: Literal["frc", "none"] = "frc",
                 class_discovery: ClassDiscovery = "xmeans", k_max: int = 10, init: str | np.ndarray = "random",
                 output_init: str | np.ndarray = "random", random_state: Any = None) -> None:
        self.n_rows = n_rows
        self.n_cols = n_cols
        self.learning_rate = learning_rate
        self.learning_rate_schedule = learning_rate_schedule
        self.radius_initial = radius_initial
        self.radius_final = radius_final
        self.activation_radius = activation_radius
        self.phase_shift = phase_shift
        self.n_epochs = n_epochs
        self.n_steps = n_steps
        self.relevance = relevance
        self.class_discovery = class_discovery
        self.k_max = k_max
        self.init = init
        self.output_init = output_init
        self.random_state = random_state

    # --- training ---------------------------------------------------------------------------------------

    def fit(self, X: Any, Y: Any) -> SSLVQ:
        """Train ``n_epochs`` passes over the paired rows (``X``, ``Y``), each in a fresh random order."""
        X = validate_data(self, X, dtype=np.float64)
        Y = check_array(Y, dtype=np.float64)
        self._check_pair(X, Y)
        rng = check_random_state(self.random_state)
        self._initialise(X, Y, rng, len(X) * self.n_epochs)
        for _ in range(self.n_epochs):
            order = rng.permutation(len(X))
            self._train(X[order], Y[order])
        return self

    def partial_fit(self, X: Any, Y: Any) -> SSLVQ:
        """Train one step per paired row, in order, on a run of ``n_steps`` steps in all."""
        first = not hasattr(self, "codebook_")
        X = validate_data(self, X, dtype=np.float64, reset=first)
        Y = check_array(Y, dtype=np.float64)
        self._check_pair(X, Y)
        if first:
            if self.n_steps is None:
                raise ValueError("partial_fit needs n_steps (T): the phase shift, radii and the Hebbian rate "
                                 "are fractions of the whole run")
            check_scalar(self.n_steps, "n_steps", numbers.Integral, min_val=1)
            self._initialise(X, Y, check_random_state(self.random_state), int(self.n_steps))
        elif Y.shape[1] != self.output_codebook_.shape[1]:
            raise ValueError(f"Y has {Y.shape[1]} features, the output codebook {self.output_codebook_.shape[1]}")
        if self.t_ + len(X) > self.n_steps_:
            raise ValueError(f"{len(X)} more steps would exceed n_steps={self.n_steps_} (done: {self.t_})")
        self._train(X, Y)
        return self

    def _check_pair(self, X: np.ndarray, Y: np.ndarray) -> None:
        if len(X) != len(Y):
            raise ValueError(f"X has {len(X)} rows but Y {len(Y)}")
        check_scalar(self.n_rows, "n_rows", numbers.Integral, min_val=1)
        check_scalar(self.n_cols, "n_cols", numbers.Integral, min_val=1)
        check_scalar(self.learning_rate, "learning_rate", numbers.Real, min_val=0.0, include_boundaries="neither")
        check_scalar(self.radius_initial, "radius_initial", numbers.Real, min_val=0.0)
        check_scalar(self.radius_final, "radius_final", numbers.Real, min_val=0.0)
        check_scalar(self.phase_shift, "phase_shift", numbers.Real, min_val=0.0, max_val=1.0)
        check_scalar(self.n_epochs, "n_epochs", numbers.Integral, min_val=1)
        check_scalar(self.k_max, "k_max", numbers.Integral, min_val=1)
        if self.activation_radius is not None:
            check_scalar(self.activation_radius, "activation_radius", numbers.Real, min_val=0.0,
                         include_boundaries="neither")
        for name, allowed in (("learning_rate_schedule", ("constant", "linear")), ("relevance", ("frc", "none")),
                              ("class_discovery", ("xmeans", "vote"))):
            if getattr(self, name) not in allowed:
                raise ValueError(f"{name} must be one of {allowed}, got {getattr(self, name)!r}")

    def _initialise(self, X: np.ndarray, Y: np.ndarray, rng: np.random.RandomState, n_steps: int) -> None:
        n_units = self.n_rows * self.n_cols
        self.codebook_ = self._codebook(self.init, X, n_units, rng, "init")
        self.output_codebook_ = self._codebook(self.output_init, Y, n_units, rng, "output_init")
        self.lattice_coordinates_, distances = hex_lattice(self.n_rows, self.n_cols)
        self._squared_lattice = distances**2
        self.activation_radius_ = (max(self.n_rows, self.n_cols) / 4 if self.activation_radius is None
                                   else float(self.activation_radius))
        self._activation_rows = neighbourhood_weights("gaussian", self._squared_lattice, self.activation_radius_)
        self.hebbian_ = np.zeros((n_units, n_units))
        self.training_relevances_ = np.full(X.shape[1], 1.0 / X.shape[1])
        self.output_relevances_ = np.full(Y.shape[1], 1.0 / Y.shape[1])
        self.n_steps_ = n_steps
        self.phase_one_steps_ = math.ceil(round(self.phase_shift * n_steps, 9))  # t < pT + 1 (0.1 · 1220 is 122)
        self.t_ = 0
        self.lvq_updates_ = 0
        self._auxiliary_stat = RunningStat()
        self._discovery_seed = int(rng.randint(np.iinfo(np.int32).max))
        self._discovered_at: tuple[int, str] | None = None

    @staticmethod
    def _codebook(init: Any, data: np.ndarray, n_units: int, rng: np.random.RandomState, name: str) -> np.ndarray:
        if isinstance(init, str):
            if init != "random":
                raise ValueError(f"{name} must be 'random' or an array of codebook vectors, got {init!r}")
            return uniform_codebook(data, n_units, rng)
        codebook = np.array(init, dtype=np.float64)
        if codebook.shape != (n_units, data.shape[1]):
            raise ValueError(f"{name} must have shape {(n_units, data.shape[1])}, got {codebook.shape}")
        return codebook

    def _alpha(self, step: int, length: int) -> float:
        """α at ``step`` (1-based) of a SOM phase of ``length`` steps."""
        if self.learning_rate_schedule == "linear":
            return self.learning_rate * (1.0 - step / length)
        return self.learning_rate

    def _radius(self, step: int, length: int) -> float:
        return self.radius_initial + (self.radius_final - self.radius_initial) * (step - 1) / max(length - 1, 1)

    def _som_step(self, codebook: np.ndarray, x: np.ndarray, bmu: int, step: int, length: int) -> None:
        h = neighbourhood_weights("gaussian", self._squared_lattice[bmu], self._radius(step, length))
        codebook += (self._alpha(step, length) * h)[:, None] * (x - codebook)

    def _activations(self, bmu: int) -> np.ndarray:
        """a_k = exp(−U(k, bmu)²/(2σ_a²)), a row of the table computed once per run."""
        return self._activation_rows[bmu]

    def _train(self, X: np.ndarray, Y: np.ndarray) -> None:
        T, L1 = self.n_steps_, self.phase_one_steps_
        for x, y in zip(X, Y, strict=True):
            self.t_ += 1
            t = self.t_
            output_bmu = int(weighted_distances(self.output_codebook_, y, self.output_relevances_).argmin())
            output_activation = self._activations(output_bmu)
            self._som_step(self.output_codebook_, y, output_bmu, t, T)
            ranking = np.argsort(weighted_distances(self.codebook_, x, self.training_relevances_), kind="stable")
            auxiliary = hellinger(self.hebbian_, output_activation)
            self._auxiliary_stat.push(auxiliary[ranking[0]])
            if t <= L1:
                self._som_step(self.codebook_, x, int(ranking[0]), t, L1)
            elif sslvq_step(self.codebook_, self.training_relevances_, x, ranking, auxiliary,
                            self._auxiliary_stat.mean, self._auxiliary_stat.std, self.learning_rate, t - L1):
                self.lvq_updates_ += 1
            rate = math.exp(-((t - T / 2) ** 2) / (2 * (T / 4) ** 2))
            self.hebbian_ += rate * np.outer(self._activations(int(ranking[0])), output_activation)

    # --- classification ---------------------------------------------------------------------------------

    def discover(self) -> SSLVQ:
        """Class discovery on the output prototypes, cross-view projection, culling and FRC (spec §4.3)."""
        check_is_fitted(self, "codebook_")
        if self._discovered_at == (self.t_, self.class_discovery):
            return self
        from learners.xmeans import XMeans, validity_vote

        V = self.output_codebook_
        if self.class_discovery == "xmeans":
            clusters = XMeans(k_max=min(self.k_max, len(V)), random_state=self._discovery_seed).fit(V).labels_
        else:
            clusters = validity_vote(V, k_max=min(self.k_max, len(V) - 1), random_state=self._discovery_seed)
        self.output_clusters_ = clusters
        self.n_clusters_ = int(clusters.max()) + 1
        self.class_weights_ = project_clusters(self.hebbian_, clusters, self.n_clusters_)
        self.prototype_clusters_, self.kept_, margins = cull_prototypes(self.class_weights_)
        self.relevances_ = fisher_relevances(self.codebook_, self.prototype_clusters_, self.kept_, margins)
        self._discovered_at = (self.t_, self.class_discovery)
        return self

    def predict(self, X: Any) -> np.ndarray:
        """Output cluster predicted for input rows: the label of the nearest surviving input prototype."""
        self.discover()
        X = validate_data(self, X, dtype=np.float64, reset=False)
        relevances = self.relevances_ if self.relevance == "frc" else self.training_relevances_
        kept = np.flatnonzero(self.kept_)
        distances = ((X[:, None, :] - self.codebook_[kept][None]) ** 2) @ relevances
        return self.prototype_clusters_[kept[distances.argmin(axis=1)]]

    def output_clusters(self, Y: Any) -> np.ndarray:
        """The discovered cluster of each output row (its output BMU's cluster)."""
        self.discover()
        Y = check_array(Y, dtype=np.float64)
        distances = ((Y[:, None, :] - self.output_codebook_[None]) ** 2) @ self.output_relevances_
        return self.output_clusters_[distances.argmin(axis=1)]


def project_clusters(hebbian: np.ndarray, clusters: np.ndarray, n_clusters: int) -> np.ndarray:
    """W̄(i, c) = Σ_{j: c(j)=c} W(i, j) / |{j: c(j)=c}| (spec §4.3 step 2), (n_input, n_clusters)."""
    members = np.eye(n_clusters)[clusters]  # (n_output, n_clusters)
    return hebbian @ members / np.maximum(members.sum(axis=0), 1)


def cull_prototypes(class_weights: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Labels argmax_c W̄(i, c), the kept mask and margins m(i) = mean_c [max W̄(i) − W̄(i, c)] (spec §4.3
    step 3): node i is culled when m(i) < mean m; a class that loses every node gets its nodes back."""
    labels = class_weights.argmax(axis=1)
    margins = (class_weights.max(axis=1, keepdims=True) - class_weights).mean(axis=1)
    kept = margins >= margins.mean()
    for c in np.unique(labels):
        if not kept[labels == c].any():
            kept[labels == c] = True
    return labels, kept, margins


def fisher_relevances(codebook: np.ndarray, labels: np.ndarray, kept: np.ndarray, margins: np.ndarray) -> np.ndarray:
    """λ^FRC (spec §4.3 step 4): the Fisher criterion of each feature over the kept prototypes, each weighted
    within its class by its normalised margin, scaled so that max λ = 1."""
    W, labels, margins = codebook[kept], labels[kept], margins[kept]
    classes = np.unique(labels)
    if len(classes) < 2:
        return np.ones(codebook.shape[1])
    total = np.abs(margins).sum()
    accuracy = margins / total if total > 0 else np.zeros_like(margins)
    means, variances = [], []
    for c in classes:
        members = labels == c
        omega = accuracy[members] + abs(accuracy[members].min())
        omega = omega / omega.sum() if omega.sum() > 0 else np.full(members.sum(), 1.0 / members.sum())
        mean = omega @ W[members]
        means.append(mean)
        variances.append(omega @ (W[members] - mean) ** 2)
    between = np.var(np.array(means), axis=0, ddof=1)
    within = np.sum(variances, axis=0)
    with np.errstate(invalid="ignore", divide="ignore"):
        criterion = between if (within == 0).any() else between / within
    criterion = np.nan_to_num(criterion, nan=0.0)
    peak = criterion.max()
    return criterion / peak if peak > 0 else np.ones(codebook.shape[1])
