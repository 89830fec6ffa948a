"""hermans2011 image features on synthetic images: the Leung–Malik bank's properties, the LAB histogram, the
dense-SIFT bag of words, and vocabularies fitted on the training images only."""

from __future__ import annotations

import cv2
import numpy as np
import pytest

from converters import hermans2011 as converter
from learners import hermans2011_vision as features

N_DERIVATIVE = len(features.LM_DERIVATIVE_SCALES) * features.LM_ORIENTATIONS  # filters per derivative order


def textured(seed: int, shape: tuple[int, int] = (96, 128)) -> np.ndarray:
    """An RGB image of random coloured rectangles, lightly blurred: corners and edges for SIFT and textons."""
    rng = np.random.default_rng(seed)
    image = np.full((*shape, 3), rng.integers(0, 256, 3), dtype=np.uint8)
    for _ in range(40):
        y, x = rng.integers(0, shape[0] - 8), rng.integers(0, shape[1] - 8)
        h, w = rng.integers(4, 24, 2)
        image[y:y + h, x:x + w] = rng.integers(0, 256, 3)
    return cv2.GaussianBlur(image, (3, 3), 0.8)


def test_the_bank_has_48_filters_derivatives_and_logs_zero_mean_gaussians_smoothing() -> None:
    bank = features.lm_filter_bank()
    assert bank.shape == (48, 49, 49) and bank.dtype == np.float32
    sums = bank.astype(np.float64).sum(axis=(1, 2))
    assert np.abs(sums[:44]).max() < 1e-5  # 36 derivative filters and 8 LoGs: no response to flat regions
    assert np.allclose(sums[44:], 1.0, atol=1e-5)  # 4 Gaussians: averages
    assert np.allclose(np.abs(bank[:44]).sum(axis=(1, 2)), 1.0, atol=1e-4)
    odd, even = bank[:N_DERIVATIVE], bank[N_DERIVATIVE:2 * N_DERIVATIVE]
    assert np.allclose(odd, -odd[:, ::-1, ::-1], atol=1e-7)  # first derivatives are odd, second even
    assert np.allclose(even, even[:, ::-1, ::-1], atol=1e-7)


@pytest.mark.parametrize("order", [1, 2])
def test_an_oriented_filter_responds_most_to_an_edge_or_bar_at_its_own_angle(order: int) -> None:
    size, scale = 121, 1  # the middle derivative scale
    rows, cols = np.mgrid[:size, :size] - size // 2
    for k in range(features.LM_ORIENTATIONS):
        theta = np.pi * k / features.LM_ORIENTATIONS
        across = -cols * np.sin(theta) + rows * np.cos(theta)  # distance from a line through the centre at theta
        image = (across > 0) if order == 1 else (np.abs(across) < 2)  # a step edge, or a bar, along theta
        responses = features.filter_responses(image.astype(np.float32) * 200)[size // 2, size // 2]
        first = (order - 1) * N_DERIVATIVE + scale * features.LM_ORIENTATIONS
        strength = np.abs(responses[first:first + features.LM_ORIENTATIONS])
        assert int(np.argmax(strength)) == k, (order, k, strength)
        assert strength[k] > 1.5 * np.delete(strength, k).max()  # 30° off: about half


@pytest.mark.parametrize(("shape", "stride"), [((96, 128), 6), ((101, 77), 7), ((30, 40), 1)])
def test_strided_responses_are_the_whole_image_responses_at_the_kept_pixels(shape: tuple[int, int],
                                                                             stride: int) -> None:
    gray = cv2.cvtColor(textured(4, shape), cv2.COLOR_RGB2GRAY)
    whole = features.filter_responses(gray)[stride // 2::stride, stride // 2::stride]
    strided = features.strided_responses(gray, stride)
    assert strided.shape == whole.shape and strided.dtype == np.float32
    assert np.abs(strided - whole).max() < 1e-4 * np.abs(whole).max()  # borders reflected alike


def test_the_lab_histogram_sums_to_one_and_tells_red_from_blue() -> None:
    red = np.zeros((40, 60, 3), dtype=np.uint8)
    red[..., 0] = 220
    blue = np.zeros_like(red)
    blue[..., 2] = 220
    mixed = np.concatenate([red, blue], axis=1)
    h_red, h_blue, h_mixed = (converter.lab_histogram(image) for image in (red, blue, mixed))
    assert h_red.shape == (12 * 6 * 6,)
    for h in (h_red, h_blue, h_mixed):
        assert h.sum() == pytest.approx(1.0) and (h >= 0).all()
    assert h_red @ h_blue == 0  # no bin in common
    assert np.allclose(h_mixed, (h_red + h_blue) / 2)
    _, a, b = np.unravel_index(np.argmax(h_red), converter.LAB_BINS)
    assert a >= 4 and b >= 4  # red: a and b well above neutral (bins 3 of 6 and up)
    _, a, b = np.unravel_index(np.argmax(h_blue), converter.LAB_BINS)
    assert b <= 1  # blue: b far below neutral


def test_dense_sift_is_a_regular_grid_inside_the_image() -> None:
    gray = cv2.cvtColor(textured(0), cv2.COLOR_RGB2GRAY)
    descriptors = features.dense_sift(gray, step=8, sizes=(8.0, 16.0))
    per_size = len(np.arange(8, 128 - 8 + 1e-9, 8)) * len(np.arange(8, 96 - 8 + 1e-9, 8))
    assert descriptors.shape == (2 * per_size, 128) and descriptors.dtype == np.uint8
    assert descriptors.any(axis=1).all()
    assert np.array_equal(descriptors, features.dense_sift(gray.copy(), step=8, sizes=(8.0, 16.0)))  # deterministic


def cells(descriptor: np.ndarray) -> np.ndarray:
    """A descriptor as (row cell, column cell, orientation bin)."""
    return descriptor.reshape(features.SIFT_CELLS, features.SIFT_CELLS, features.SIFT_ORIENTATIONS).astype(float)


def ramp(degrees: float, size: int = 112) -> np.ndarray:
    """A straight intensity gradient rising towards ``degrees`` counterclockwise from +x as the picture is seen."""
    rows, cols = np.mgrid[:size, :size].astype(float)
    theta = np.radians(degrees)
    return 40 + 0.8 * (cols * np.cos(theta) - rows * np.sin(theta))  # rows grow downwards


def centre_descriptor(image: np.ndarray, size: float = 8.0) -> np.ndarray:
    """The descriptor of the grid keypoint nearest the image's centre, whose 4 × 4 cells lie inside."""
    descriptors = features.dense_sift(image, step=8, sizes=(size,))
    xs, ys = features.sift_grid(image.shape, 8, (size,))
    row, column = np.argmin(np.abs(ys - image.shape[0] / 2)), np.argmin(np.abs(xs - image.shape[1] / 2))
    assert 2.5 * features.SIFT_BIN_FACTOR * size < min(xs[column], ys[row], image.shape[0] - ys[row])
    return cells(descriptors[row * len(xs) + column])


@pytest.mark.parametrize(("degrees", "bin_"), [(0, 0), (90, 2), (45, 1), (180, 4), (270, 6)])
def test_a_straight_gradient_puts_its_energy_in_its_orientation_bin_in_all_16_cells(degrees: int, bin_: int) -> None:
    descriptor = centre_descriptor(ramp(degrees))
    assert (descriptor[:, :, bin_] > 0).all()
    assert np.delete(descriptor, bin_, axis=2).max() == 0
    if degrees == 0:  # the same picture turned by 90° counterclockwise moves it to the 90° bin
        assert np.array_equal(centre_descriptor(np.rot90(ramp(0)))[:, :, 2], descriptor[:, :, 0])


@pytest.mark.parametrize(("degrees", "share"), [(22.5, 0.5), (11.25, 0.25), (56.25, 0.25)])
def test_a_gradient_between_two_orientation_bins_is_shared_between_them_linearly(degrees: float,
                                                                                  share: float) -> None:
    energy = features.orientation_energy(ramp(degrees).astype(np.float32), 1.0)[:, 8:-8, 8:-8]
    lower = int(degrees // 45)
    magnitude = energy.sum(axis=0)
    assert np.allclose(magnitude, 0.8 * 2, rtol=1e-4)  # central differences: twice the slope
    assert np.allclose(energy[lower + 1] / magnitude, share, atol=1e-3)
    assert np.allclose(energy[lower] / magnitude, 1 - share, atol=1e-3)
    if degrees == 22.5:  # and so are the descriptor's cells
        descriptor = centre_descriptor(ramp(degrees))
        assert np.abs(descriptor[:, :, 0] - descriptor[:, :, 1]).max() <= 1 and descriptor[:, :, 2:].max() == 0


def test_sift_normalisation_clips_at_0_2_and_scales_to_512_like_opencv() -> None:
    raw = np.ones((3, 128))
    raw[0, 5] = 10.0  # 10 / √227 = 0.66 of the norm: clipped to 0.2 of it, then the vector renormalised
    raw[2] = 0
    normalised = features.sift_normalise(raw)
    clipped = 0.2 * np.sqrt(227)
    assert normalised[0, 5] == round(512 * clipped / np.sqrt(clipped**2 + 127))
    assert (np.delete(normalised[0], 5) == round(512 / np.sqrt(clipped**2 + 127))).all()
    assert (normalised[1] == round(512 / np.sqrt(128))).all()  # nothing above 0.2: only scaled
    assert (normalised[2] == 0).all()  # nothing to normalise
    # a straight gradient's 16 cells, weighted by the Gaussian window: the inner 4 get more than the 8 edge cells,
    # but all 12 are above 0.2 of the norm, so clipped to one level; the 4 corners below it
    image = ramp(0).astype(np.float32)
    xs, ys = features.sift_grid(image.shape, 8, (8.0,))
    raw = cells(features.cell_histograms(features.orientation_energy(image, 1.0), xs[6:7], ys[6:7], 12.0)[0])
    assert raw[1, 1, 0] > 1.1 * raw[0, 1, 0] > 1.1 * raw[0, 0, 0]
    window = cells(features.sift_normalise(raw.reshape(1, 128))[0])[:, :, 0]
    assert np.ptp(np.delete(window.ravel(), [0, 3, 12, 15])) <= 1
    assert window[[0, 0, -1, -1], [0, -1, 0, -1]].max() < window.max() - 2
    descriptors = features.dense_sift(cv2.cvtColor(textured(1), cv2.COLOR_RGB2GRAY)).astype(float)
    assert np.abs(np.linalg.norm(descriptors, axis=1) - 512).max() < 0.5 * np.sqrt(128)  # unit norm × 512, rounded


def test_cell_histograms_band_by_band_are_the_whole_products() -> None:
    """Skipping the weights' zeros (blocks of keypoints and the pixels they reach) changes no histogram."""
    gray = cv2.cvtColor(textured(3, (120, 200)), cv2.COLOR_RGB2GRAY).astype(np.float32)
    xs, ys = features.sift_grid(gray.shape, 4, (8.0,))  # 45 x 25 keypoints: several bands each way
    energy = features.orientation_energy(gray, 2.0)
    rows, columns = features._cell_weights(ys, 12.0, 120), features._cell_weights(xs, 12.0, 200)
    whole = (rows @ energy @ columns.T).reshape(8, len(ys), 4, len(xs), 4).transpose(1, 3, 2, 4, 0).reshape(-1, 128)
    assert np.allclose(features.cell_histograms(energy, xs, ys, 12.0), whole, rtol=1e-5, atol=1e-3)


def opencv_sift(gray: np.ndarray, step: int, sizes: tuple[float, ...]) -> np.ndarray:
    """OpenCV's descriptors on the grid's keypoints in dense_sift's order (size, row, column), orientation 0."""
    xs, ys = features.sift_grid(gray.shape, step, sizes)
    keypoints = [cv2.KeyPoint(float(x), float(y), size, 0.0) for size in sizes for y in ys for x in xs]
    _, descriptors = cv2.SIFT_create().compute(gray, keypoints)
    return descriptors.astype(float)


def cosines(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    a, b = a.astype(float), b.astype(float)
    return np.einsum("ij,ij->i", a, b) / (np.linalg.norm(a, axis=1) * np.linalg.norm(b, axis=1))


def test_dense_sift_agrees_with_opencvs_descriptor_on_the_same_keypoints() -> None:
    """The same layout (cells row-major, orientations counterclockwise from +x) and geometry as OpenCV's: with
    OpenCV's smoothing (σ 1.52 at every size) the descriptors are OpenCV's; with the phow smoothing the cell size
    asks for (σ up to 6 px at size 24, which takes out the finest texture) they stay close."""
    gray = cv2.cvtColor(textured(2, (144, 176)), cv2.COLOR_RGB2GRAY)
    gray = cv2.add(gray, np.random.default_rng(0).integers(0, 12, gray.shape, dtype=np.uint8))  # some texture
    step, sizes = 16, features.PARAMS.sift_sizes
    reference = opencv_sift(gray, step, sizes)
    per_size = len(reference) // len(sizes)
    ours = cosines(features.dense_sift(gray, step, sizes), reference).reshape(len(sizes), per_size)
    assert ours[0].mean() > 0.98 and (ours.mean(axis=1) > 0.85).all(), ours.mean(axis=1)  # 0.996 … 0.89 (size 24)
    xs, ys = features.sift_grid(gray.shape, step, sizes)
    energy = features.orientation_energy(gray.astype(np.float32), np.sqrt(1.6**2 - 0.5**2))  # OpenCV's base blur
    same = np.concatenate([features.cell_histograms(energy, xs, ys, features.SIFT_BIN_FACTOR * size)
                           for size in sizes])
    exact = cosines(features.sift_normalise(same), reference)
    assert exact.mean() > 0.999 and exact.min() > 0.99, (exact.mean(), exact.min())


def test_a_sift_bag_of_words_barely_changes_when_the_image_shifts_by_two_pixels() -> None:
    images = [textured(seed, (96, 128)) for seed in range(3)]
    grays = [cv2.cvtColor(image, cv2.COLOR_RGB2GRAY) for image in images]
    bag = features.BagOfWords(n_words=24, random_state=0).fit([features.dense_sift(g) for g in grays])
    shifted = np.roll(grays[0], (2, 2), axis=(0, 1))
    original, moved, other = bag.transform([features.dense_sift(g) for g in (grays[0], shifted, grays[1])])
    for h in (original, moved, other):
        assert h.sum() == pytest.approx(1.0)

    def chi2(p: np.ndarray, q: np.ndarray) -> float:
        return float(0.5 * np.sum((p - q) ** 2 / np.maximum(p + q, 1e-12)))

    assert chi2(original, moved) < 0.25 * chi2(original, other)


def test_vocabularies_are_fitted_on_the_training_images_only() -> None:
    """Swapping every test image for another leaves the training rows' histograms as they were: nothing of the
    test images shaped a word (a vocabulary fitted on all rows would move)."""
    descriptors = [features.extract(textured(seed)) for seed in range(6)]
    replaced = descriptors[:3] + [features.extract(255 - textured(seed + 10)) for seed in range(3)]
    train = np.array([0, 1, 2])
    small = features.VisualVocabulary(n_textons=32, n_sift_words=48)
    a = features.fold_histograms(descriptors, train, random_state=7, vocabulary=small)
    b = features.fold_histograms(replaced, train, random_state=7, vocabulary=small)
    for view, size in (("texton", 32), ("sift", 48)):
        assert a[view].shape == (6, size)
        assert np.allclose(a[view].sum(axis=1), 1.0)
        assert np.array_equal(a[view][train], b[view][train])
        assert not np.array_equal(a[view][3:], b[view][3:])  # the test rows are transformed, with those words
    everything = features.fold_histograms(descriptors, np.arange(6), random_state=7, vocabulary=small)
    assert not np.array_equal(everything["sift"][train], a["sift"][train])  # the check can tell a leak


def test_the_same_seed_gives_the_same_histograms_and_a_cache_hit_the_same_descriptors(tmp_path) -> None:
    images = [converter.encode_jpeg(textured(seed)) for seed in range(3)]
    cache = features.DescriptorCache(tmp_path / "descriptors")
    first = cache.many(images)
    again = features.DescriptorCache(tmp_path / "descriptors").many(images)  # read back from disk
    assert len(list((tmp_path / "descriptors").glob("*.npz"))) == 3
    for x, y in zip(first, again, strict=True):
        assert np.array_equal(x.texton, y.texton) and np.array_equal(x.sift, y.sift)
    h1 = features.VisualVocabulary(n_textons=16, n_sift_words=16, random_state=3).fit(first).transform(first)
    h2 = features.VisualVocabulary(n_textons=16, n_sift_words=16, random_state=3).fit(again).transform(again)
    assert np.array_equal(h1, h2)


def test_too_few_training_descriptors_for_the_vocabulary_is_one_clear_error() -> None:
    with pytest.raises(ValueError, match="cannot make a vocabulary of 512 words"):
        features.BagOfWords(n_words=512).fit([np.zeros((10, 128), dtype=np.uint8)])
