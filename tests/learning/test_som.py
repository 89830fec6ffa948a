"""HexSOM: one hand-computed step, lattice geometry against minisom, schedules, determinism, sklearn API."""

from __future__ import annotations

import math

import numpy as np
import pytest
from minisom import MiniSom
from scipy.spatial.distance import cdist
from sklearn.base import clone
from sklearn.utils.estimator_checks import parametrize_with_checks

from learners.som import HexSOM, hex_lattice, learning_rates, neighbourhood_weights, radii

E = math.exp


def minisom_to_ours(n_rows: int, n_cols: int) -> np.ndarray:
    """For each of our units u = (row r, col c), the flat index of minisom's unit (i = n_cols−1−c, j = r)
    in a ``MiniSom(n_cols, n_rows, ...)`` (spec §1.1: the lattices agree up to this mirror relabelling)."""
    unit = np.arange(n_rows * n_cols)
    return (n_cols - 1 - unit // n_rows) * n_rows + unit % n_rows


def minisom_distances(som: MiniSom) -> np.ndarray:
    xx, yy = som.get_euclidean_coordinates()
    coordinates = np.column_stack([xx.ravel(), yy.ravel()])
    return cdist(coordinates, coordinates)


def reference_fit(som: HexSOM, X: np.ndarray) -> np.ndarray:
    """The update rule written out plainly, one unit-loop-free step at a time, with HexSOM's draws."""
    rng = np.random.RandomState(som.random_state)
    low, high = X.min(axis=0), X.max(axis=0)
    codebook = low + rng.uniform(size=(som.n_units, X.shape[1])) * (high - low)
    n_steps = som.n_epochs * len(X)
    if som.sample_order == "random":
        order = rng.randint(len(X), size=n_steps)
    elif som.sample_order == "permutation":
        order = np.concatenate([rng.permutation(len(X)) for _ in range(som.n_epochs)])
    else:
        order = np.tile(np.arange(len(X)), som.n_epochs)
    _, distances = hex_lattice(som.n_rows, som.n_cols)
    alphas = learning_rates(som.learning_rate_schedule, som.learning_rate, n_steps)
    steps_radii = radii(som.radius_initial, som.radius_final, n_steps)
    for x, alpha, radius in zip(X[order], alphas, steps_radii, strict=True):
        bmu = np.argmin(((codebook - x) ** 2).sum(axis=1))
        h = alpha * neighbourhood_weights(som.neighbourhood, distances[bmu] ** 2, radius)
        codebook += h[:, None] * (x - codebook)
    return codebook


# --- one step by hand -----------------------------------------------------------------------------------

# A 2×2 lattice: unit 0 (row 0, col 0) at (0, 0), unit 1 (row 1, col 0) at (0.5, √¾), unit 2 (row 0, col 1)
# at (1, 0), unit 3 (row 1, col 1) at (1.5, √¾). Units 0–3 are √3 apart, every other pair 1 apart.
INIT = np.array([[0.0, 0.0], [2.0, 2.0], [0.0, 1.0], [3.0, 0.0]])
X_ONE = np.array([[1.0, 0.0]])  # squared distances 1, 5, 2, 4: unit 0 wins


def one_step(neighbourhood: str) -> np.ndarray:
    som = HexSOM(2, 2, learning_rate=0.5, neighbourhood=neighbourhood, radius_initial=1.0, radius_final=1.0,
                 n_epochs=1, init=INIT, random_state=0)
    return som.fit(X_ONE).codebook_


def test_one_gaussian_step_by_hand() -> None:
    # T = 1: α = α₀ = 0.5, r = 1; h = α·exp(−U²/2) = 0.5, 0.5e^−½, 0.5e^−½, 0.5e^−3/2 for units 0…3.
    expected = np.array([
        [0.0 + 0.5 * 1.0, 0.0],
        [2.0 + 0.5 * E(-0.5) * -1.0, 2.0 + 0.5 * E(-0.5) * -2.0],
        [0.0 + 0.5 * E(-0.5) * 1.0, 1.0 + 0.5 * E(-0.5) * -1.0],
        [3.0 + 0.5 * E(-1.5) * -2.0, 0.0],
    ])
    np.testing.assert_allclose(one_step("gaussian"), expected, rtol=0, atol=1e-15)


@pytest.mark.parametrize(("neighbourhood", "h"), [
    ("bubble", [0.5, 0.5, 0.5, 0.0]),
    ("cutgauss", [0.5, 0.5 * E(-0.5), 0.5 * E(-0.5), 0.0]),
    ("ep", [0.5, 0.0, 0.0, 0.0]),  # (1 − U²/r²) is 0 at U = r = 1
])
def test_one_step_other_neighbourhoods(neighbourhood: str, h: list[float]) -> None:
    expected = INIT + np.array(h)[:, None] * (X_ONE[0] - INIT)
    np.testing.assert_allclose(one_step(neighbourhood), expected, rtol=0, atol=1e-15)


@pytest.mark.parametrize("neighbourhood", ["gaussian", "cutgauss", "bubble", "ep"])
@pytest.mark.parametrize(("sample_order", "schedule"), [
    ("random", "inv"), ("permutation", "linear"), ("ordered", "constant"),
])
def test_fit_matches_the_plain_update_rule(neighbourhood: str, sample_order: str, schedule: str) -> None:
    X = np.random.default_rng(1).normal(size=(30, 3))
    som = HexSOM(4, 5, learning_rate=0.6, learning_rate_schedule=schedule, neighbourhood=neighbourhood,
                 radius_initial=2.5, radius_final=0.5, n_epochs=3, sample_order=sample_order, random_state=7)
    np.testing.assert_allclose(som.fit(X).codebook_, reference_fit(som, X), rtol=0, atol=1e-12)


# --- lattice ----------------------------------------------------------------------------------------------


@pytest.mark.parametrize(("n_rows", "n_cols"), [(10, 10), (8, 8), (6, 4), (4, 7)])
def test_lattice_equals_minisom_hexagonal_up_to_mirror(n_rows: int, n_cols: int) -> None:
    _, ours = hex_lattice(n_rows, n_cols)
    theirs = minisom_distances(MiniSom(n_cols, n_rows, 2, topology="hexagonal"))
    mapping = minisom_to_ours(n_rows, n_cols)
    np.testing.assert_allclose(theirs[np.ix_(mapping, mapping)], ours, rtol=0, atol=1e-12)


def test_gaussian_neighbourhood_equals_minisom() -> None:
    som = MiniSom(10, 10, 2, topology="hexagonal", neighborhood_function="gaussian")
    _, distances = hex_lattice(10, 10)
    mapping = minisom_to_ours(10, 10)
    for unit in (0, 11, 57, 99):
        theirs = som.neighborhood(np.unravel_index(mapping[unit], (10, 10)), 2.3).ravel()[mapping]
        np.testing.assert_allclose(theirs, neighbourhood_weights("gaussian", distances[unit] ** 2, 2.3), atol=1e-12)


def test_lattice_coordinates() -> None:
    coordinates, distances = hex_lattice(4, 3)
    # unit 5 is row 1, col 1 (column-major): x = 1 + ½, y = √¾
    np.testing.assert_allclose(coordinates[5], [1.5, math.sqrt(0.75)])
    neighbours = (np.abs(distances - 1) < 1e-9).sum(axis=1)
    assert neighbours[5] == 6 and neighbours[0] == 2  # interior unit: 6; corner (0, 0): 2
    assert np.all(distances[~np.eye(12, dtype=bool)] >= 1 - 1e-12)


# --- schedules and defaults ---------------------------------------------------------------------------


def test_schedules_at_first_and_last_step() -> None:
    inv = learning_rates("inv", 0.7, 1120)
    assert inv[0] == pytest.approx(0.7) and inv[-1] == pytest.approx(0.007)
    assert np.all(np.diff(inv) < 0)
    linear = learning_rates("linear", 0.5, 100)
    assert linear[0] == pytest.approx(0.5 * (1 - 1 / 100)) and linear[-1] == 0.0
    assert np.all(learning_rates("constant", 0.2, 10) == 0.2)
    radius = radii(3.0, 1.0, 1120)
    assert radius[0] == 3.0 and radius[-1] == pytest.approx(1.0)
    np.testing.assert_allclose(np.diff(radius), -2.0 / 1119)
    assert learning_rates("inv", 0.7, 1)[0] == 0.7 and radii(3.0, 1.0, 1)[0] == 3.0


def test_toolbox_defaults_for_ridge2009() -> None:
    X = np.random.default_rng(0).uniform(size=(140, 12))
    som = HexSOM(10, 10, learning_rate=0.7, random_state=0).fit(X)
    assert (som.radius_initial_, som.radius_final_, som.n_epochs_, som.n_steps_) == (3.0, 1.0, 8, 1120)
    assert som.codebook_.shape == (100, 12) and som.lattice_distances_.shape == (100, 100)


def test_random_init_lies_in_the_data_range() -> None:
    X = np.random.default_rng(0).uniform([-5, 10], [-4, 30], size=(50, 2))
    init = HexSOM(3, 4, learning_rate=1e-12, learning_rate_schedule="constant", n_epochs=1, random_state=0).fit(X)
    assert np.all(init.codebook_ >= X.min(axis=0)) and np.all(init.codebook_ <= X.max(axis=0))


# --- determinism and API ------------------------------------------------------------------------------


def test_determinism_by_random_state() -> None:
    X = np.random.default_rng(0).normal(size=(60, 4))
    first = HexSOM(6, 6, random_state=3).fit(X).codebook_
    np.testing.assert_array_equal(HexSOM(6, 6, random_state=3).fit(X).codebook_, first)
    np.testing.assert_array_equal(HexSOM(6, 6, random_state=np.random.RandomState(3)).fit(X).codebook_, first)
    assert not np.array_equal(HexSOM(6, 6, random_state=4).fit(X).codebook_, first)


def test_inference_methods() -> None:
    X = np.random.default_rng(0).normal(size=(80, 3))
    som = HexSOM(6, 4, random_state=0).fit(X)
    distances = som.transform(X)
    assert distances.shape == (80, 24)
    np.testing.assert_array_equal(som.bmu(X), distances.argmin(axis=1))
    np.testing.assert_array_equal(som.labels_, som.predict(X))
    assert som.quantization_error(X) == pytest.approx(distances.min(axis=1).mean())
    activations = som.activations(X)
    assert activations.shape == (80, 24)
    np.testing.assert_allclose(activations[np.arange(80), som.bmu(X)], 1.0)
    assert 0.0 <= som.topographic_error(X) <= 1.0
    assert list(som.get_feature_names_out()[:2]) == ["hexsom0", "hexsom1"]


def test_errors_agree_with_minisom_on_the_same_codebook() -> None:
    X = np.random.default_rng(2).normal(size=(200, 3))
    ours = HexSOM(8, 6, random_state=0).fit(X)
    theirs = MiniSom(6, 8, 3, topology="hexagonal")
    weights = np.empty((48, 3))
    weights[minisom_to_ours(8, 6)] = ours.codebook_
    theirs._weights = weights.reshape(6, 8, 3)
    assert ours.quantization_error(X) == pytest.approx(theirs.quantization_error(X))
    assert ours.topographic_error(X) == pytest.approx(theirs.topographic_error(X))


@pytest.mark.parametrize("params", [
    {"n_rows": 0}, {"learning_rate": 0.0}, {"neighbourhood": "mexican_hat"}, {"learning_rate_schedule": "power"},
    {"sample_order": "shuffle"}, {"n_epochs": 0}, {"radius_initial": -1.0}, {"init": "pca"},
    {"init": np.zeros((3, 2))},
])
def test_invalid_parameters_are_refused_in_fit(params: dict) -> None:
    som = HexSOM(**{"n_rows": 2, "n_cols": 2, **params})
    assert som.get_params()["init"] is params.get("init", "random")
    with pytest.raises(ValueError):
        som.fit(np.random.default_rng(0).normal(size=(10, 2)))


def test_clone_keeps_parameters() -> None:
    som = HexSOM(4, 6, learning_rate=0.7, n_epochs=3, random_state=1)
    assert clone(som).get_params() == som.get_params()


def expected_failures(estimator: HexSOM) -> dict[str, str]:
    reason = ("labels_ are unit indices; a SOM's interpolating units may win no sample, so the labels need "
              "not be the consecutive values 0…k−1 this check asks of a clusterer")
    return {"check_clustering": reason}


@parametrize_with_checks([HexSOM(2, 2, random_state=0)], expected_failed_checks=expected_failures)
def test_sklearn_estimator_checks(estimator, check) -> None:
    check(estimator)
