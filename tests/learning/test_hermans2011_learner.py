"""Hermans et al. 2011 estimators and experiment, on a synthetic hermans2011-shaped table."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq
import pytest
from sklearn.base import clone
from sklearn.exceptions import NotFittedError
from sklearn.utils.estimator_checks import (
    check_get_params_invariance,
    check_no_attributes_set_in_init,
    check_parameters_default_constructible,
    check_set_params,
)

import afford_data.provenance
from afford_data.errors import InputError, ValidationFailed
from afford_data.schemas import HERMANS2011, HERMANS2011_IMAGES, RIDGE2009
from afford_data.splits import save_split
from afford_data.tables import read_table, write_table
from learners import hermans2011
from learners.hermans2011 import (
    AFFORDANCES,
    ATTRIBUTES,
    BINARY_ATTRIBUTES,
    COLOURS,
    MATERIALS,
    SHAPES,
    VIEWS,
    AttributeAffordanceClassifier,
    AttributePredictor,
    CategoryAffordanceClassifier,
    DirectPerceptionClassifier,
)

IMAGES = {"ball": 62, "book": 63, "box": 61, "container": 67, "shoe": 55, "towel": 67}  # 375, as the paper's
KINDS = {  # shape, materials, height range [cm], width range [cm] (None: = height), weight range [kg]
    "ball": ("spherical", ("rubber", "plastic"), (6, 25), None, (0.05, 0.6)),
    "book": ("2d_boxy", ("paper",), (2, 5), (15, 30), (0.3, 1.5)),
    "box": ("3d_boxy", ("paper", "wood"), (10, 30), (10, 40), (0.1, 1.0)),
    "container": ("cylindrical", ("ceramic", "plastic", "metal"), (8, 30), (6, 12), (0.2, 1.2)),
    "shoe": ("3d_boxy", ("cloth", "rubber"), (8, 12), (25, 32), (0.3, 0.8)),
    "towel": ("2d_boxy", ("cloth",), (1, 4), (20, 40), (0.1, 0.5)),
}


def _affordances(a: dict[str, float], rng: np.random.Generator, noise: float) -> dict[str, bool]:
    """Affordances as a function of the attributes, each flipped with probability ``noise``."""
    graspable = a["width_cm"] < 15 and a["weight_kg"] < 1.0
    truth = {"pushable": a["weight_kg"] < 1.2 and not a["material_cloth"],
             "rollable": a["shape_spherical"] or (a["shape_cylindrical"] and a["weight_kg"] < 0.5),
             "graspable": graspable, "liftable": graspable and a["weight_kg"] < 0.8, "dragable": a["width_cm"] > 15,
             "carryable": graspable and a["weight_kg"] < 0.8, "traversable": a["height_cm"] < 5}
    return {name: bool(value) ^ bool(rng.uniform() < noise) for name, value in truth.items()}


def synthetic_table(images: dict[str, int] = IMAGES, seed: int = 0, noise: float = 0.05) -> pa.Table:
    """One row per image; 8–12 instances per category. Attributes are drawn per instance from its category's
    range; histograms mix a category prototype with prototypes of the instance's material (texton), colours
    (colour) and shape (SIFT), then vary per instance and per image; affordances follow the attributes."""
    rng = np.random.default_rng(seed)
    category_views = {v: rng.dirichlet(np.ones(n), size=len(images)) for v, n in VIEWS.items()}
    drivers = {"texton": (MATERIALS, "material"), "colour": (COLOURS, "colour"), "sift": (SHAPES, "shape")}
    prototypes = {v: rng.dirichlet(np.full(VIEWS[v], 0.3), size=len(names)) for v, (names, _) in drivers.items()}
    columns: dict[str, list] = {name: [] for name in ("category", "instance", "image", *ATTRIBUTES, *AFFORDANCES)}
    histograms: dict[str, list] = {v: [] for v in VIEWS}
    for c, (category, count) in enumerate(images.items()):
        shape, materials, height, width, weight = KINDS[category]
        n_instances = min(count, 8 + c % 5)
        for i, n_images in enumerate(np.array_split(np.arange(count), n_instances)):
            tall = rng.uniform(*height)
            a = dict.fromkeys(ATTRIBUTES, 0.0) | {
                f"shape_{shape}": 1.0, f"material_{rng.choice(materials)}": 1.0, "height_cm": tall,
                "width_cm": tall if width is None else rng.uniform(*width), "weight_kg": rng.uniform(*weight)}
            a |= {f"colour_{COLOURS[k]}": 1.0 for k in rng.choice(len(COLOURS), rng.integers(1, 3), replace=False)}
            truth = _affordances(a, rng, noise)
            instance = {}
            for v, (names, group) in drivers.items():
                held = [k for k, name in enumerate(names) if a[f"{group}_{name}"]]
                instance[v] = rng.dirichlet(60 * (0.3 * category_views[v][c] + 0.7 * prototypes[v][held].mean(0)) + .01)
            for k in range(len(n_images)):
                columns["category"].append(category)
                columns["instance"].append(f"{category}-{i:02d}")
                columns["image"].append(f"images/{category}-{i:02d}-{k:02d}.png")
                for name in ATTRIBUTES:
                    columns[name].append(bool(a[name]) if name in BINARY_ATTRIBUTES else float(a[name]))
                for name in AFFORDANCES:
                    columns[name].append(truth[name])
                for v in VIEWS:
                    histograms[v].append(rng.dirichlet(100 * instance[v] + 0.01))
    n = len(columns["category"])
    data = {"sample_id": [f"hermans2011-s{seed}/{i:05d}" for i in range(n)], "protocol": ["hermans2011"] * n,
            "session": [f"hermans2011-s{seed}"] * n, "trial_index": list(range(n)), **columns}
    for v in VIEWS:
        matrix = np.asarray(histograms[v])
        matrix /= matrix.sum(axis=1, keepdims=True)
        data |= {column: matrix[:, j] for j, column in enumerate(HERMANS2011.view_columns(v))}
    return pa.table(data)


SMALL = dict.fromkeys(IMAGES, 12)  # 72 images: the experiment's plumbing in seconds


@pytest.fixture(scope="module")
def full_table(tmp_path_factory: pytest.TempPathFactory) -> Path:
    path = tmp_path_factory.mktemp("hermans2011") / "features.parquet"
    write_table(synthetic_table(), path, HERMANS2011, provenance={"generator": "tests/learning/test_hermans2011"})
    return path


@pytest.fixture(scope="module")
def small_table(tmp_path_factory: pytest.TempPathFactory) -> Path:
    path = tmp_path_factory.mktemp("hermans2011-small") / "features.parquet"
    write_table(synthetic_table(SMALL, seed=1), path, HERMANS2011,
                provenance={"generator": "tests/learning/test_hermans2011"})
    return path


@pytest.fixture
def fixed_git(monkeypatch: pytest.MonkeyPatch) -> None:
    """Other work in the checkout must not change the provenance between two runs."""
    revision = {"revision": "0" * 40, "dirty": False}
    monkeypatch.setattr(afford_data.provenance, "git_revision", lambda directory: revision)


@pytest.fixture(scope="module")
def arrays(full_table: Path) -> dict[str, np.ndarray]:
    return hermans2011.table_arrays(read_table(full_table))


# --- the table contract -----------------------------------------------------------------------------------


def test_the_schema_is_the_documented_contract(full_table: Path) -> None:
    assert list(HERMANS2011.labels) == [*ATTRIBUTES, *AFFORDANCES] and len(ATTRIBUTES) == 23
    assert list(HERMANS2011.factors) == ["category", "instance", "image"]
    assert {view: len(columns) for view, columns in HERMANS2011.views.items()} == VIEWS == {
        "texton": 256, "colour": 432, "sift": 512}
    assert HERMANS2011.view_columns("colour")[-1] == "colour_431"
    table = read_table(full_table)
    hermans2011.check_table(table)
    assert len(table) == 375 and table.column("colour_red").dtype == bool
    counts = dict(zip(*np.unique(table.column("category").astype(str), return_counts=True), strict=True))
    assert counts == IMAGES and all(55 <= n <= 67 for n in counts.values())
    for view in VIEWS:
        assert np.allclose(table.view(view).sum(axis=1), 1.0)


def test_published_splits(full_table: Path) -> None:
    table = read_table(full_table)
    curve, novel = hermans2011.published_splits(table)
    assert (curve.name, novel.name) == ("train-sizes", "leave-one-category-out")
    sizes = [len(fold.train) for fold in curve.folds]
    assert sorted(set(sizes)) == list(range(10, 261, 10)) and len(sizes) == 26 * 5
    assert all(len(fold.train) + len(fold.test) == 375 for fold in curve.folds)
    categories = dict(zip(table.sample_ids, table.column("category"), strict=True))
    assert len(novel.folds) == 6 * 5
    for fold in novel.folds:
        held_out = {categories[s] for s in fold.test}
        assert len(held_out) == 1 and len(fold.train) == 300 and held_out.isdisjoint(categories[s] for s in fold.train)
        assert len(fold.test) == IMAGES[held_out.pop()]
    assert hermans2011.published_splits(table)[1].folds == novel.folds  # seeded
    assert hermans2011.train_sizes(72) == [10, 20, 30, 40]


# --- the estimators ---------------------------------------------------------------------------------------

ESTIMATORS = [AttributePredictor(), AttributeAffordanceClassifier(), DirectPerceptionClassifier(),
              CategoryAffordanceClassifier()]


@pytest.mark.parametrize("estimator", ESTIMATORS, ids=lambda e: type(e).__name__)
@pytest.mark.parametrize("check", [
    check_parameters_default_constructible, check_no_attributes_set_in_init, check_get_params_invariance,
    check_set_params,
])
def test_sklearn_parameter_checks(estimator, check) -> None:
    # The generic fit/predict checks feed negative features (χ² needs histograms) and fit(X, y) with one
    # target; these estimators take histograms and several outputs (and attributes or categories).
    check(type(estimator).__name__, estimator)


def split(arrays: dict[str, np.ndarray], n_train: int = 200, seed: int = 0) -> tuple[np.ndarray, np.ndarray]:
    order = np.random.default_rng(seed).permutation(len(arrays["X"]))
    return order[:n_train], order[n_train:]


def test_the_methods_learn_affordances(arrays: dict[str, np.ndarray]) -> None:
    X, A, Y, categories = arrays["X"], arrays["A"], arrays["Y"], arrays["categories"]
    train, test = split(arrays, n_train=150)
    majority = np.mean(np.mean(Y[test] == hermans2011._majority(Y[train]), axis=0))
    attribute = AttributeAffordanceClassifier(random_state=0).fit(X[train], Y[train], A[train])
    predicted = attribute.predict_attributes(X[test])
    assert predicted.shape == (len(test), 23) and np.isin(predicted[:, :20], (0, 1)).all()
    assert np.mean(predicted[:, :20] == A[test, :20]) > 0.9  # shape, colour, material
    assert np.all(np.mean(np.abs(predicted[:, 20:] - A[test, 20:]), axis=0) < np.std(A[test, 20:], axis=0))
    assert np.array_equal(attribute.predict(X[test]), attribute.predict_from_attributes(predicted))
    on_truth = np.mean(attribute.predict_from_attributes(A[test]) == Y[test])
    dp = DirectPerceptionClassifier().fit(X[train], Y[train])
    full = CategoryAffordanceClassifier("full").fit(X[train], Y[train], categories[train])
    chain = CategoryAffordanceClassifier("chain").fit(X[train], Y[train], categories[train])
    assert np.mean(full.predict_category(X[test]) == categories[test]) > 0.95
    for model in (attribute, dp, full, chain):
        guess = model.predict(X[test])
        assert guess.shape == Y[test].shape and np.mean(guess == Y[test]) > majority + 0.05
    assert on_truth > majority + 0.1
    # the chain predicts each category's training majority
    for c in np.unique(categories[train]):
        assert np.array_equal(chain.majority_[c], (2 * Y[train][categories[train] == c].sum(0) > (
            categories[train] == c).sum()).astype(int))
    guessed = chain.predict_category(X[test])
    assert np.array_equal(chain.predict(X[test]), np.stack([chain.majority_[c] for c in guessed]))


def test_knn_alternative_and_a_chosen_C(arrays: dict[str, np.ndarray]) -> None:
    X, A, Y = arrays["X"], arrays["A"], arrays["Y"]
    train, test = split(arrays, n_train=120)
    knn = AttributeAffordanceClassifier(method="knn", n_neighbors=3).fit(X[train], Y[train], A[train])
    assert np.mean(knn.predict(X[test]) == Y[test]) > 0.8
    assert knn.attribute_predictor_.estimators_[0].n_neighbors == 3
    wide = DirectPerceptionClassifier(log2_C=(-30, -29), random_state=0).fit(X[train], Y[train])
    assert wide.n_grid_edges_ > 0 and {e.C for e in wide.estimators_ if hasattr(e, "C")} <= {2.0**-30, 2.0**-29}


def test_the_top_of_the_C_grid_is_no_edge_once_every_svm_is_the_hard_margin_one(arrays: dict[str, np.ndarray]
                                                                                ) -> None:
    X, Y = arrays["X"], arrays["Y"]
    train, _ = split(arrays, n_train=120)
    svms = Y[train].min(axis=0) != Y[train].max(axis=0)  # the affordances that get an SVM, not a constant
    high = DirectPerceptionClassifier(log2_C=(12, 16), random_state=0).fit(X[train], Y[train])
    fitted = [e for e in high.estimators_ if hasattr(e, "dual_coef_")]
    assert len(fitted) == svms.sum() and all(np.abs(e.dual_coef_).max() < e.C for e in fitted)
    assert high.n_grid_edges_ == 0  # a larger C gives the same SVMs: the grid's top hides nothing
    low = DirectPerceptionClassifier(log2_C=(-12, -10), random_state=0).fit(X[train], Y[train])
    assert all(np.isclose(np.abs(e.dual_coef_).max(), e.C) for e in low.estimators_ if hasattr(e, "dual_coef_"))
    assert low.n_grid_edges_ == svms.sum()  # bounded: either end of this grid may hide a better C


def test_estimators_are_seeded_clonable_and_refuse_bad_input(arrays: dict[str, np.ndarray]) -> None:
    X, Y, categories = arrays["X"], arrays["Y"], arrays["categories"]
    train, test = split(arrays, n_train=60)
    model = CategoryAffordanceClassifier(log2_C=(-1, 0, 1), random_state=4)
    first = model.fit(X[train], Y[train], categories[train]).predict(X[test])
    again = clone(model).fit(X[train], Y[train], categories[train]).predict(X[test])
    assert np.array_equal(first, again)
    with pytest.raises(NotFittedError):
        DirectPerceptionClassifier().predict(X[test])
    with pytest.raises(ValueError, match="0/1"):
        DirectPerceptionClassifier().fit(X[train], Y[train] + 2)
    with pytest.raises(ValueError, match="method must be"):
        DirectPerceptionClassifier(method="tree").fit(X[train], Y[train])
    with pytest.raises(ValueError, match="model must be"):
        CategoryAffordanceClassifier("mixed").fit(X[train], Y[train], categories[train])
    with pytest.raises(ValueError, match="non-negative"):
        DirectPerceptionClassifier().fit(-X[train], Y[train])
    one_class = DirectPerceptionClassifier().fit(X[train], np.ones_like(Y[train]))
    assert (one_class.predict(X[test]) == 1).all()


# --- the experiment ---------------------------------------------------------------------------------------


@pytest.fixture(scope="module")
def dataset(tmp_path_factory: pytest.TempPathFactory, small_table: Path) -> Path:
    """The small table published with its splits, as ``afford publish`` lays them out."""
    directory = tmp_path_factory.mktemp("datasets") / "hermans2011" / "v1"
    (directory / "splits").mkdir(parents=True)
    (directory / "features.parquet").write_bytes(small_table.read_bytes())
    for published in hermans2011.published_splits(read_table(directory / "features.parquet")):
        save_split(published, directory / "splits" / f"{published.name}.json")
    return directory


@pytest.fixture(scope="module")
def quick_run(tmp_path_factory: pytest.TempPathFactory, dataset: Path) -> tuple[Path, dict]:
    out = tmp_path_factory.mktemp("hermans2011-quick")
    with pytest.MonkeyPatch.context() as patch:
        patch.setattr(afford_data.provenance, "git_revision", lambda directory: {"revision": "0" * 40,
                                                                                 "dirty": False})
        return out, hermans2011.learn(out, dataset=dataset, quick=True, seed=2)


def test_quick_experiment_writes_every_metric_and_baseline(quick_run: tuple[Path, dict]) -> None:
    out, results = quick_run
    fixed_c = [f"c1_{method}_total" for method in hermans2011.METHODS]
    assert results["protocol"] == "hermans2011"
    assert list(results["metrics"]) == [*hermans2011.PAPER, *sorted(fixed_c)]
    for name, metric in results["metrics"].items():
        assert set(metric) == {"mean", "std", "paper", "folds"} and metric["paper"] == hermans2011.PAPER.get(name)
        assert set(results["baselines"][name]) in ({"majority", "1-NN", "stump"}, {"mean", "1-NN", "stump"})
        if "_mae_" not in name:
            assert 0.0 <= metric["mean"] <= 1.0
    metrics = results["metrics"]
    assert metrics["attribute_total"]["paper"] == 0.8112 and metrics["ca_chain_total"]["paper"] == 0.6857
    assert len(metrics["dp_total"]["folds"]) == 2 and len(metrics["novel_ball_dp"]["folds"]) == 1
    assert results["learning_curves"]["sizes"] == [10, 40] and results["config"]["largest_train_size"] == 40
    assert metrics["dp_total"]["mean"] > results["baselines"]["dp_total"]["majority"]["mean"]
    assert json.loads((out / "results.json").read_text()) == results
    report = (out / "results.md").read_text()
    assert "Quick run" in report and "81.12" in report and "85.46" in report and "majority" in report
    # C: chosen by cross-validation on the grid by default, SVM-light's C = 1 beside it at the largest size only
    largest = [f for f in results["folds"]["learning_curve"] if f["n_train"] == 40]
    smallest = [f for f in results["folds"]["learning_curve"] if f["n_train"] == 10]
    assert all("accuracy_c1" in f for f in largest) and not any("accuracy_c1" in f for f in smallest)
    chosen = {c for f in largest for c in f["dp_log2_C"] if c is not None}
    assert chosen and chosen <= set(hermans2011.LOG2_C_GRID)
    assert len(metrics["c1_dp_total"]["folds"]) == 2 and "C by cross-validation | C = 1" in report
    assert results["config"]["learner"]["log2_C"] == list(hermans2011.LOG2_C_GRID)
    figures = sorted(p.name for p in (out / "figures").iterdir())
    assert figures == ["fig10_novel_category.png", "fig6_attribute_error.png", "fig7_affordance_error.png",
                       "fig8_per_affordance.png", "fig9_ground_truth_attributes.png"]
    assert all(f"figures/{name}" in report for name in figures)


def test_same_seed_same_bytes(tmp_path: Path, dataset: Path, small_table: Path, fixed_git: None,
                              quick_run: tuple[Path, dict], monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(hermans2011, "_figures", lambda directory, results: {})  # results.json is the point
    hermans2011.learn(tmp_path, dataset=dataset, quick=True, seed=2)
    assert (tmp_path / "results.json").read_bytes() == (quick_run[0] / "results.json").read_bytes()
    assert quick_run[1]["provenance"]["splits"]["novel"]["source"] == "published (leave-one-category-out.json)"
    _, generated = hermans2011._load(None, small_table)  # a table alone gets the published splits
    _, published = hermans2011._load(dataset, None)
    assert all(generated[key][0].folds == published[key][0].folds for key in generated)


def test_learn_refuses_bad_input(tmp_path: Path) -> None:
    with pytest.raises(InputError, match="dataset directory or a feature table"):
        hermans2011.learn(tmp_path / "out")
    other = tmp_path / "ridge.parquet"
    row = {"sample_id": "a", "protocol": "ridge2009", "session": "s", "trial_index": 0, "object": "ball",
           "push_index": 0, "seed": 0, "affordance": "roll"}
    row |= dict.fromkeys([c for v in RIDGE2009.views for c in RIDGE2009.view_columns(v)], 0.0)
    write_table([row], other, RIDGE2009, provenance={})
    with pytest.raises(InputError, match="not hermans2011"):
        hermans2011.learn(tmp_path / "out", table=other)
    small = synthetic_table({"ball": 4, "book": 4}, seed=3)
    cases = {
        "not summing to 1": small.set_column(small.schema.get_field_index("sift_000"), "sift_000",
                                             pa.array(np.full(8, 0.5))),
        "missing values in the label rollable": small.set_column(
            small.schema.get_field_index("rollable"), "rollable", pa.array([None] + [True] * 7, pa.bool_())),
        "at least two categories": small.set_column(small.schema.get_field_index("category"), "category",
                                                    pa.array(["ball"] * 8)),
    }
    for message, table in cases.items():
        path = tmp_path / "bad.parquet"
        write_table(table, path, HERMANS2011, provenance={})
        with pytest.raises(ValidationFailed, match=message):
            hermans2011.learn(tmp_path / "out", table=path)
        assert not (tmp_path / "out").exists()


# --- the converter's images table: vocabularies per fold --------------------------------------------------

RGB = {"blue": (40, 70, 200), "red": (200, 40, 40), "yellow": (230, 210, 40), "purple": (130, 50, 160),
       "green": (40, 160, 60), "orange": (240, 140, 30), "black": (20, 20, 20), "white": (240, 240, 240),
       "gray": (130, 130, 130)}
PICTURED = {"ball": 12, "towel": 12}  # rollable: the balls only; 4 folds in a quick run


def picture(category: str, colour: tuple[int, int, int], rng: np.random.Generator,
            size: tuple[int, int] = (72, 96)) -> np.ndarray:
    """A small RGB picture of one object on a noisy floor: each category its own outline and surface texture
    (a ball a shaded disc, a towel a flat slab of cloth weave), placed with jitter."""
    height, width = size
    rows, cols = np.mgrid[0:height, 0:width].astype(np.float64)
    image = np.clip(rng.normal(110, 12, (height, width, 3)), 0, 255)
    cy, cx = height / 2 + rng.uniform(-4, 4), width / 2 + rng.uniform(-6, 6)
    if category == "ball":
        r = rng.uniform(17, 22)
        mask = (rows - cy) ** 2 + (cols - cx) ** 2 < r * r
        shade = 1.1 - 0.6 * np.hypot(rows - cy + r / 3, cols - cx + r / 3) / (1.5 * r)
    else:  # a towel
        mask = (np.abs(rows - cy) < rng.uniform(8, 11)) & (np.abs(cols - cx) < rng.uniform(32, 38))
        shade = 0.7 + 0.3 * ((np.floor(rows / 3) + np.floor(cols / 3)) % 2)  # weave
    body = np.asarray(colour, dtype=np.float64) * shade[..., None] + rng.normal(0, 6, (height, width, 3))
    image[mask] = np.clip(body[mask], 0, 255)
    return image.astype(np.uint8)


def images_table(counts: dict[str, int] = PICTURED, seed: int = 0) -> pa.Table:
    """What the converter writes (HERMANS2011_IMAGES) for synthetic pictures: per image its JPEG, the LAB
    histogram of its decoding and its instance's attributes; affordances follow the attributes (no noise)."""
    from converters.hermans2011 import decode_jpeg, encode_jpeg, lab_histogram

    rng = np.random.default_rng(seed)
    columns: dict[str, list] = {name: [] for name in ("category", "instance", "image", "view", "image_jpeg",
                                                      *ATTRIBUTES, *AFFORDANCES)}
    colour = []
    for category, count in counts.items():
        shape, materials, height, width, weight = KINDS[category]
        for i, views in enumerate(np.array_split(np.arange(count), 3)):
            tall = rng.uniform(*height)
            a = dict.fromkeys(ATTRIBUTES, 0.0) | {
                f"shape_{shape}": 1.0, f"material_{rng.choice(materials)}": 1.0, "height_cm": tall,
                "width_cm": tall if width is None else rng.uniform(*width), "weight_kg": rng.uniform(*weight)}
            name = COLOURS[rng.integers(len(COLOURS))]
            a[f"colour_{name}"] = 1.0
            truth = _affordances(a, rng, 0.0)
            for view in range(len(views)):
                pixels = picture(category, RGB[name], rng)
                columns["category"].append(category)
                columns["instance"].append(f"{category}_{i:02d}")
                columns["image"].append(f"images/{category}_{i:02d}_v{view}.jpg")
                columns["view"].append(view)
                columns["image_jpeg"].append(encode_jpeg(pixels))
                colour.append(lab_histogram(decode_jpeg(columns["image_jpeg"][-1])))
                for attribute in ATTRIBUTES:
                    columns[attribute].append(bool(a[attribute]) if attribute in BINARY_ATTRIBUTES
                                              else float(a[attribute]))
                for affordance in AFFORDANCES:
                    columns[affordance].append(truth[affordance])
    n = len(columns["category"])
    data = {"sample_id": [f"hermans2011-s{seed}/{i:05d}" for i in range(n)], "protocol": ["hermans2011"] * n,
            "session": [f"hermans2011-s{seed}"] * n, "trial_index": list(range(n)), **columns}
    matrix = np.asarray(colour)
    data |= {column: matrix[:, j] for j, column in enumerate(HERMANS2011_IMAGES.view_columns("colour"))}
    return pa.table(data)


def write_images(table: pa.Table, path: Path) -> Path:
    write_table(table, path, HERMANS2011_IMAGES, provenance={"generator": "tests/learning/test_hermans2011"})
    return path


@pytest.fixture(scope="module")
def images_path(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return write_images(images_table(), tmp_path_factory.mktemp("hermans2011-images") / "features.parquet")


@pytest.fixture(scope="module")
def descriptor_cache(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """One descriptor cache for the module's runs (each picture's descriptors extracted once)."""
    return tmp_path_factory.mktemp("descriptors")


def fold_X(path: Path, cache: Path, train: np.ndarray, seed: int = 5) -> np.ndarray:
    """The histograms ``learn`` builds for one fold of the images table at ``path``."""
    table = read_table(path)
    source = {"table": str(path), "sha256": table.sha256, "cache": str(cache)}
    hermans2011._LOADED.clear()
    try:
        for image in table.table.column("image_jpeg").to_pylist():
            hermans2011._extract_one({"cache": str(cache), "image": image})
        return hermans2011.fold_features(hermans2011._data(source), train, seed)["X"]
    finally:
        hermans2011._LOADED.clear()


def test_images_table_is_learnable_and_its_pictures_checked(images_path: Path, tmp_path: Path) -> None:
    table = read_table(images_path)
    hermans2011.check_table(table)  # the converter's schema, no texton or sift view
    assert set(table.views) == {"colour"} and not hermans2011._stored_views(table)
    column = table.table.schema.get_field_index("image_jpeg")
    bad = images_table().set_column(column, "image_jpeg", pa.array([b"not a picture"] * len(table), pa.binary()))
    with pytest.raises(ValidationFailed, match="24 rows without a JPEG picture in image_jpeg"):
        hermans2011.learn(tmp_path / "out", table=write_images(bad, tmp_path / "bad.parquet"))
    assert not (tmp_path / "out").exists()


def test_a_table_without_the_jpeg_column_is_one_error_naming_it(images_path: Path, tmp_path: Path) -> None:
    """A table of an older converter (its pictures in image_png) is refused, saying what is missing."""
    table = pq.read_table(images_path)
    old = table.rename_columns(["image_png" if name == "image_jpeg" else name for name in table.column_names])
    metadata = {key: value.replace(b"image_jpeg", b"image_png") for key, value in table.schema.metadata.items()}
    path = tmp_path / "old.parquet"
    pq.write_table(old.replace_schema_metadata(metadata), path)  # as written then (write_table would refuse it now)
    with pytest.raises(ValidationFailed, match="missing columns image_jpeg; extra columns image_png") as refused:
        hermans2011.learn(tmp_path / "out", table=path)
    assert "\n" not in str(refused.value) and not (tmp_path / "out").exists()


def test_vocabularies_never_see_test_images(images_path: Path, descriptor_cache: Path, tmp_path: Path) -> None:
    train = np.arange(0, 24, 2)  # half of each category
    X = fold_X(images_path, descriptor_cache, train)
    assert X.shape == (24, 256 + 432 + 512) and np.allclose(X.sum(axis=1), 3.0)
    texton, sift = X[:, :256], X[:, 688:]
    categories = np.repeat(list(PICTURED), 12)
    for H in (texton, sift):  # the pictures' textures differ by category, and so do their word histograms
        D = np.abs(H[:, None] - H[None]).sum(axis=-1) + np.diag(np.full(24, np.inf))
        assert np.mean(categories[D.argmin(axis=1)] == categories) > 0.85

    def changed(row: int) -> np.ndarray:
        from converters.hermans2011 import encode_jpeg

        table = images_table()
        images = table.column("image_jpeg").to_pylist()
        images[row] = encode_jpeg(picture("towel", RGB["green"], np.random.default_rng(99)))
        path = write_images(table.set_column(table.schema.get_field_index("image_jpeg"), "image_jpeg",
                                             pa.array(images, pa.binary())), tmp_path / f"changed-{row}.parquet")
        return fold_X(path, descriptor_cache, train)

    other = changed(1)  # a test image: no training row's histograms move; only its own
    assert np.array_equal(other[train], X[train])
    assert [r for r in range(24) if not np.array_equal(other[r], X[r])] == [1]
    assert not np.array_equal(changed(0)[train[1:]], X[train[1:]])  # a training image shapes the words


@pytest.fixture(scope="module")
def images_run(tmp_path_factory: pytest.TempPathFactory, images_path: Path, descriptor_cache: Path
               ) -> tuple[Path, dict]:
    out = tmp_path_factory.mktemp("hermans2011-images-quick")
    with pytest.MonkeyPatch.context() as patch:
        patch.setattr(afford_data.provenance, "git_revision", lambda directory: {"revision": "0" * 40,
                                                                                 "dirty": False})
        return out, hermans2011.learn(out, table=images_path, quick=True, seed=3, cache=descriptor_cache)


def test_quick_experiment_on_the_images_table(images_run: tuple[Path, dict]) -> None:
    out, results = images_run
    metrics, base = results["metrics"], results["baselines"]
    assert results["learning_curves"]["sizes"] == [10] and len(results["folds"]["novel_category"]) == 2
    for method in ("dp", "ca_full"):  # rollable is the balls': the pictures tell it, the majority cannot
        assert metrics[f"{method}_rollable"]["mean"] > base[f"{method}_rollable"]["majority"]["mean"] + 0.2
    assert metrics["category_accuracy_svm"]["mean"] > 0.8  # of two categories
    vocabulary = results["provenance"]["vocabulary"]
    assert vocabulary["n_textons"] == 256 and vocabulary["n_sift_words"] == 512
    assert vocabulary["max_fit_descriptors"] == hermans2011.MAX_FIT_DESCRIPTORS
    assert "training images only" in results["config"]["histograms"]
    assert json.loads((out / "results.json").read_text()) == results
    assert not (out / "descriptors").exists()  # the cache named went elsewhere


@pytest.mark.slow
def test_images_run_is_seeded_whatever_the_workers(tmp_path: Path, images_path: Path, descriptor_cache: Path,
                                                  images_run: tuple[Path, dict], fixed_git: None,
                                                  monkeypatch: pytest.MonkeyPatch) -> None:
    from afford_data import cli

    monkeypatch.setattr(hermans2011, "_figures", lambda directory, results: {})  # results.json is the point
    assert cli.main(["learn", "hermans2011", "--table", str(images_path), "--quick", "--seed", "3", "--workers", "2",
                     "--out", str(tmp_path)]) == 0  # its own descriptor cache, under the report
    assert (tmp_path / "results.json").read_bytes() == (images_run[0] / "results.json").read_bytes()
    assert len(list((tmp_path / "descriptors").glob("*.npz"))) == 24


def test_publish_takes_the_images_table(images_path: Path, tmp_path: Path) -> None:
    from afford_data import pipeline
    from afford_data.schemas import SCHEMAS
    from afford_data.table_checks import check_table

    assert SCHEMAS["hermans2011"] is HERMANS2011_IMAGES  # what the converter writes is what is published
    assert all(check.ok for check in check_table(images_path))
    version = pipeline.publish(images_path, "hermans2011", "v1", datasets_root=tmp_path / "datasets")
    assert (version / "features.parquet").read_bytes() == images_path.read_bytes()
    assert sorted(p.name for p in (version / "splits").iterdir()) == ["leave-one-category-out.json",
                                                                       "train-sizes.json"]
    assert "`image_jpeg`" in (version / "README.md").read_text()


def test_the_online_model_reads_a_learn_runs_descriptor_cache(images_path: Path, descriptor_cache: Path,
                                                              monkeypatch: pytest.MonkeyPatch) -> None:
    from learners import hermans2011_online, hermans2011_vision

    dataset = images_path.parent  # features.parquet, as a published dataset holds it
    fold_X(images_path, descriptor_cache, np.arange(12))  # what learn leaves in its cache
    extracted = hermans2011_online.fit(dataset=dataset)
    monkeypatch.setattr(hermans2011_vision, "extract", lambda *args: pytest.fail("extracted again"))
    cached = hermans2011_online.fit(dataset=dataset, cache=descriptor_cache)
    assert cached.rows == extracted.rows == len(read_table(images_path))
    for a, b in zip(cached.data["descriptors"], extracted.data["descriptors"], strict=True):
        assert np.array_equal(a.texton, b.texton) and np.array_equal(a.sift, b.sift)
