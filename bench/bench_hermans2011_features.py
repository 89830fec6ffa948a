"""hermans2011 feature extraction (``learners.hermans2011_vision``; the LAB histogram: ``converters.hermans2011``),
images per second for each channel on one 768 × 480 picture, with the library or former alternative beside it
in the same run:

- colour: the LAB 12 × 6 × 6 histogram with ``cv2.calcHist`` against ``numpy.histogramdd`` of the same Lab pixels;
- texton responses: the 48-filter Leung–Malik bank at the stride grid only (``strided_responses``) against
  ``cv2.filter2D`` of the whole image, then subsampled (what ``extract`` did before; the two must agree);
- dense SIFT: the hand-written ``dense_sift`` against OpenCV's ``SIFT.compute`` on the same grid of keypoints,
  alternating, with the mean cosine between their descriptors per size; texton and SIFT words: the descriptors
  assigned to 256 and 512 words (vocabularies fitted on the picture itself: only the assignment is timed);
- the whole ``extract`` (texton responses and SIFT descriptors) of a picture.

Paired comparisons alternate the two sides and report the median of the per-pair ratios; single figures are the
best of a few runs. Wall-clock rates go with the CPU seconds of the process, as the 2 cores are often shared.
Writes bench/results/hermans2011_features.json; exits 1 only when the two texton paths disagree.

    .venv/bin/python bench/bench_hermans2011_features.py
"""

from __future__ import annotations

import json
import platform
import sys
import time
from collections.abc import Callable
from pathlib import Path

import cv2
import numpy as np

from converters import hermans2011 as converter
from learners import hermans2011_vision as features

RESULTS = Path(__file__).resolve().parent / "results" / "hermans2011_features.json"
WIDTH, HEIGHT = 768, 480
RUNS = 3
PAIRS = 2  # OpenCV's SIFT takes ~15 s a picture


def picture(seed: int = 0) -> np.ndarray:
    """A 768 × 480 RGB picture of random coloured rectangles on a noisy background."""
    rng = np.random.default_rng(seed)
    image = rng.integers(90, 140, (HEIGHT, WIDTH, 3), dtype=np.uint8)
    for _ in range(300):
        y, x = rng.integers(0, HEIGHT - 10), rng.integers(0, WIDTH - 10)
        h, w = rng.integers(6, 80, 2)
        image[y:y + h, x:x + w] = rng.integers(0, 256, 3)
    return cv2.GaussianBlur(image, (5, 5), 1.0)


def timed(run: Callable[[], object]) -> tuple[float, float, object]:
    """Wall and CPU seconds of one run, and its result."""
    wall, cpu = time.perf_counter(), time.process_time()
    result = run()
    return time.perf_counter() - wall, time.process_time() - cpu, result


def side(times: list[tuple[float, float]]) -> dict[str, float]:
    """The fastest of some (wall, CPU) seconds: its wall and CPU seconds and the images per second."""
    wall, cpu = min(times)
    return {"wall_s": wall, "cpu_s": cpu, "images_per_s": 1.0 / wall}


def best(run: Callable[[], object], runs: int = RUNS) -> dict[str, float]:
    """The fastest of ``runs`` runs."""
    return side([timed(run)[:2] for _ in range(runs)])


def paired(ours: Callable[[], object], theirs: Callable[[], object], pairs: int) -> dict[str, object]:
    """Both sides run alternately ``pairs`` times: each side's fastest, and the median ratio of their wall times
    (theirs / ours, per pair) and of their CPU times."""
    rows = [(timed(ours)[:2], timed(theirs)[:2]) for _ in range(pairs)]
    return {"ours": side([o for o, _ in rows]), "theirs": side([t for _, t in rows]),
            "speedup_wall": float(np.median([t[0] / o[0] for o, t in rows])),
            "speedup_cpu": float(np.median([t[1] / o[1] for o, t in rows])), "pairs": pairs}


def naive_lab(rgb: np.ndarray) -> np.ndarray:
    lab = cv2.cvtColor(rgb, cv2.COLOR_RGB2LAB).reshape(-1, 3)
    hist, _ = np.histogramdd(lab, bins=converter.LAB_BINS, range=[(0, 256)] * 3)
    return hist.ravel() / hist.sum()


def whole_image_textons(gray: np.ndarray, stride: int) -> np.ndarray:
    half = stride // 2
    return features.filter_responses(gray)[half::stride, half::stride]


_OPENCV_SIFT = cv2.SIFT_create()


def opencv_sift(gray: np.ndarray, step: int, sizes: tuple[float, ...]) -> np.ndarray:
    """OpenCV's descriptors on dense_sift's keypoints, in its order (size, row, column), orientation 0."""
    xs, ys = features.sift_grid(gray.shape, step, sizes)
    keypoints = [cv2.KeyPoint(float(x), float(y), float(size), 0.0) for size in sizes for y in ys for x in xs]
    return np.clip(np.rint(_OPENCV_SIFT.compute(gray, keypoints)[1]), 0, 255).astype(np.uint8)


def mean_cosines(a: np.ndarray, b: np.ndarray, groups: int) -> list[float]:
    a, b = a.astype(np.float64), b.astype(np.float64)
    cosine = np.einsum("ij,ij->i", a, b) / np.maximum(np.linalg.norm(a, axis=1) * np.linalg.norm(b, axis=1), 1e-12)
    return [float(c) for c in cosine.reshape(groups, -1).mean(axis=1)]


def main() -> int:
    rgb = picture()
    gray = cv2.cvtColor(rgb, cv2.COLOR_RGB2GRAY)
    params = features.PARAMS
    step, sizes, stride = params.sift_step, params.sift_sizes, params.texton_stride
    lab, lab_naive = converter.lab_histogram(rgb), naive_lab(rgb)
    colour = paired(lambda: converter.lab_histogram(rgb), lambda: naive_lab(rgb), RUNS)
    strided, whole = features.strided_responses(gray, stride), whole_image_textons(gray, stride)
    texton_difference = float(np.abs(strided - whole).max())
    textons = paired(lambda: features.strided_responses(gray, stride), lambda: whole_image_textons(gray, stride),
                     PAIRS)
    ours, theirs = features.dense_sift(gray, step, sizes), opencv_sift(gray, step, sizes)
    sift = paired(lambda: features.dense_sift(gray, step, sizes), lambda: opencv_sift(gray, step, sizes), PAIRS)
    sift["mean_cosine_per_size"] = dict(zip(map(str, sizes), mean_cosines(ours, theirs, len(sizes)), strict=True))
    descriptors = features.extract(rgb)
    texton_words = features.BagOfWords(features.N_TEXTONS, random_state=0).fit([descriptors.texton])
    sift_words = features.BagOfWords(features.N_SIFT_WORDS, random_state=0).fit([descriptors.sift])
    single = {"texton_words": best(lambda: texton_words.transform([descriptors.texton])),
              "sift_words": best(lambda: sift_words.transform([descriptors.sift])),
              "extract": best(lambda: features.extract(rgb))}
    agree = bool(texton_difference < 1e-3 and np.allclose(lab, lab_naive))
    results = {
        "picture": {"width": WIDTH, "height": HEIGHT, "texton_pixels": len(descriptors.texton),
                    "sift_descriptors": len(descriptors.sift)},
        "params": params.as_dict(),
        "colour_calchist_vs_histogramdd": colour, "texton_strided_vs_filter2d_whole": textons,
        "dense_sift_ours_vs_opencv_compute": sift, **single,
        "texton_max_abs_difference": texton_difference, "agree": agree,
        "machine": {"python": platform.python_version(), "platform": platform.platform(), "opencv": cv2.__version__,
                    "numpy": np.__version__, "cpu_threads": cv2.getNumThreads(),
                    "load_average_1min": float(Path("/proc/loadavg").read_text().split()[0])
                    if Path("/proc/loadavg").exists() else None},
    }
    RESULTS.parent.mkdir(parents=True, exist_ok=True)
    RESULTS.write_text(json.dumps(results, indent=2) + "\n")

    def pair_line(name: str, result: dict, ours_name: str, theirs_name: str) -> str:
        return (f"  {name}: {ours_name} {result['ours']['images_per_s']:.2f}/s ({result['ours']['cpu_s']:.2f} s CPU), "
                f"{theirs_name} {result['theirs']['images_per_s']:.2f}/s ({result['theirs']['cpu_s']:.2f} s CPU): "
                f"x{result['speedup_wall']:.1f} wall, x{result['speedup_cpu']:.1f} CPU")

    print(f"hermans2011 features on one {WIDTH}x{HEIGHT} picture, images/s (load average "
          f"{results['machine']['load_average_1min']}):")
    print(pair_line("colour LAB histogram", colour, "cv2.calcHist", "numpy.histogramdd"))
    print(pair_line(f"texton responses (48 filters, {len(strided.reshape(-1, 48))} pixels)", textons,
                    "strided", "filter2D whole image") + f"; max |Δ| {texton_difference:.1e}")
    print(pair_line(f"dense SIFT ({len(ours)} descriptors)", sift, "hand-written", "OpenCV compute"))
    print("    mean cosine to OpenCV's per size: " + ", ".join(
        f"{size}: {value:.3f}" for size, value in sift["mean_cosine_per_size"].items()))
    print(f"  words: textons {single['texton_words']['images_per_s']:.1f}/s, SIFT "
          f"{single['sift_words']['images_per_s']:.1f}/s")
    print(f"  all descriptors of a picture (extract): {single['extract']['images_per_s']:.2f}/s "
          f"({single['extract']['cpu_s']:.2f} s CPU); wrote {RESULTS}")
    return 0 if agree else 1


if __name__ == "__main__":
    sys.exit(main())
