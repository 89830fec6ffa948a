"""hermans2011 feature extraction (converters.hermans2011_features), images per second for each channel on one
768 × 480 picture, with the naive or library alternative beside it where there is one:

- colour: the LAB 12 × 6 × 6 histogram with ``cv2.calcHist`` against ``numpy.histogramdd`` of the same Lab pixels;
- texton responses: the 48-filter Leung–Malik bank with ``cv2.filter2D`` against an FFT bank
  (``scipy.signal.fftconvolve`` per filter; the two must agree away from the border);
- texton words: the responses on the stride grid assigned to 256 textons; SIFT: dense SIFT on the grid, and its
  descriptors assigned to 512 words (vocabularies fitted on the picture itself: only the assignment is timed).

Times are the best of a few runs. Writes bench/results/hermans2011_features.json; exits 1 only when the two
filter banks disagree.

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
import scipy
from scipy.signal import fftconvolve

from converters import hermans2011_features as features

RESULTS = Path(__file__).resolve().parent / "results" / "hermans2011_features.json"
WIDTH, HEIGHT = 768, 480
RUNS = 3


def picture(seed: int = 0) -> np.ndarray:
    """A 768 × 480 RGB picture of random coloured rectangles on a noisy background."""
    rng = np.random.default_rng(seed)
    image = rng.integers(90, 140, (HEIGHT, WIDTH, 3), dtype=np.uint8)
    for _ in range(300):
        y, x = rng.integers(0, HEIGHT - 10), rng.integers(0, WIDTH - 10)
        h, w = rng.integers(6, 80, 2)
        image[y:y + h, x:x + w] = rng.integers(0, 256, 3)
    return cv2.GaussianBlur(image, (5, 5), 1.0)


def best(run: Callable[[], object], runs: int = RUNS) -> tuple[float, object]:
    """The fastest of ``runs`` runs (seconds) and the last result."""
    times, result = [], None
    for _ in range(runs):
        started = time.perf_counter()
        result = run()
        times.append(time.perf_counter() - started)
    return min(times), result


def naive_lab(rgb: np.ndarray) -> np.ndarray:
    lab = cv2.cvtColor(rgb, cv2.COLOR_RGB2LAB).reshape(-1, 3)
    hist, _ = np.histogramdd(lab, bins=features.LAB_BINS, range=[(0, 256)] * 3)
    return hist.ravel() / hist.sum()


def fft_bank(gray: np.ndarray) -> np.ndarray:
    image = gray.astype(np.float32)
    image = (image - image.mean()) / max(float(image.std()), 1e-6)
    return np.stack([fftconvolve(image, f[::-1, ::-1], mode="same") for f in features.LM_BANK], axis=-1)


def main() -> int:
    rgb = picture()
    gray = cv2.cvtColor(rgb, cv2.COLOR_RGB2GRAY)
    seconds: dict[str, float] = {}
    seconds["colour_cv2"], lab = best(lambda: features.lab_histogram(rgb))
    seconds["colour_numpy"], lab_naive = best(lambda: naive_lab(rgb))
    seconds["texton_responses_filter2d"], responses = best(lambda: features.filter_responses(gray))
    seconds["texton_responses_fft"], responses_fft = best(lambda: fft_bank(gray))
    inner = np.s_[features.LM_SUPPORT:-features.LM_SUPPORT, features.LM_SUPPORT:-features.LM_SUPPORT]
    bank_difference = float(np.abs(responses[inner] - responses_fft[inner]).max())
    descriptors = features.extract(rgb)
    textons = features.BagOfWords(features.N_TEXTONS, random_state=0).fit([descriptors.texton])
    seconds["texton_words"], _ = best(lambda: textons.transform([descriptors.texton]))
    seconds["sift_descriptors"], _ = best(lambda: features.dense_sift(gray))
    words = features.BagOfWords(features.N_SIFT_WORDS, random_state=0).fit([descriptors.sift])
    seconds["sift_words"], _ = best(lambda: words.transform([descriptors.sift]))
    seconds["extract_all_descriptors"], _ = best(lambda: features.extract(rgb), runs=1)
    rate = {name: 1.0 / value for name, value in seconds.items()}
    agree = bool(bank_difference < 1e-3 and np.allclose(lab, lab_naive))
    results = {
        "picture": {"width": WIDTH, "height": HEIGHT, "texton_pixels": len(descriptors.texton),
                    "sift_descriptors": len(descriptors.sift)},
        "params": features.PARAMS.as_dict(), "seconds_best": seconds, "images_per_s": rate,
        "filter_bank_max_abs_difference_inside": bank_difference, "agree": agree,
        "machine": {"python": platform.python_version(), "platform": platform.platform(), "opencv": cv2.__version__,
                    "numpy": np.__version__, "scipy": scipy.__version__, "cpu_threads": cv2.getNumThreads()},
    }
    RESULTS.parent.mkdir(parents=True, exist_ok=True)
    RESULTS.write_text(json.dumps(results, indent=2) + "\n")
    print(f"hermans2011 features on one {WIDTH}x{HEIGHT} picture, images/s (best of {RUNS}):")
    print(f"  colour LAB histogram: cv2.calcHist {rate['colour_cv2']:.0f}, "
          f"numpy.histogramdd {rate['colour_numpy']:.0f}")
    print(f"  texton responses (48 filters): cv2.filter2D {rate['texton_responses_filter2d']:.2f}, "
          f"FFT bank {rate['texton_responses_fft']:.2f} (max |Δ| inside {bank_difference:.1e})")
    print(f"  texton words ({len(descriptors.texton)} pixels → 256): {rate['texton_words']:.1f}")
    print(f"  dense SIFT ({len(descriptors.sift)} descriptors): {rate['sift_descriptors']:.2f}; "
          f"→ 512 words {rate['sift_words']:.1f}")
    print(f"  all descriptors of a picture (extract): {rate['extract_all_descriptors']:.2f}; wrote {RESULTS}")
    return 0 if agree else 1


if __name__ == "__main__":
    sys.exit(main())
