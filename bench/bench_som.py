"""HexSOM vs minisom: online training time and quantisation error, same data and configuration.

Both train a hexagonal 10×10 map with a Gaussian neighbourhood from the same initial codebook for the same
number of per-sample steps T = epochs · n, each sample visited once per epoch in random order, with
α(t) = α₀/(1 + 99t/(T−1)) (SOM Toolbox ``inv``; a callable for minisom) and a radius falling linearly
from r₀ to 1 (minisom ``linear_decay_to_one``). Times are the best of several interleaved runs, QE the
mean over seeds. Prints the speed ratio and writes bench/results/som.json; exits 1 when HexSOM is not at least 3×
faster at no worse quantisation error (1 % tolerance).

    .venv/bin/python bench/bench_som.py
"""

from __future__ import annotations

import json
import platform
import sys
import time
from importlib import metadata
from pathlib import Path

import numpy as np
from minisom import MiniSom

from learners.som import HexSOM

RESULTS = Path(__file__).resolve().parent / "results" / "som.json"
TARGET_SPEEDUP = 3.0
QE_TOLERANCE = 0.01
SEEDS = 5  # datasets and initial codebooks; QE is the mean over them
TIMINGS = 3  # timed runs per seed and library, interleaved; the best of all is reported
# name: (n_samples, n_features, epochs, initial learning rate); ridge2009 is the paper's fold size.
CONFIGS = {
    "ridge2009 fold (140 × 12, 8 epochs)": (140, 12, 8, 0.7),
    "larger (2000 × 10, 5 epochs)": (2000, 10, 5, 0.5),
}
N_ROWS = N_COLS = 10
RADIUS = 3.0


def dataset(n: int, d: int, seed: int) -> np.ndarray:
    """Two elongated Gaussian clusters in [0, 1]-ish coordinates (like range-normalised effects)."""
    rng = np.random.default_rng(seed)
    centres = rng.uniform(size=(2, d))
    X = centres[rng.integers(2, size=n)] + 0.08 * rng.normal(size=(n, d)) * rng.uniform(0.5, 2, size=d)
    return (X - X.min(axis=0)) / (X.max(axis=0) - X.min(axis=0))


def inv_decay(learning_rate: float, t: int, max_iter: int) -> float:
    return learning_rate / (1.0 + 99.0 * t / max(max_iter - 1, 1))


def run_ours(X: np.ndarray, init: np.ndarray, epochs: int, alpha: float, seed: int) -> tuple[float, float]:
    som = HexSOM(N_ROWS, N_COLS, learning_rate=alpha, radius_initial=RADIUS, radius_final=1.0, n_epochs=epochs,
                 sample_order="permutation", init=init, random_state=seed)
    started = time.perf_counter()
    som.fit(X)
    elapsed = time.perf_counter() - started
    return elapsed, som.quantization_error(X)


def run_minisom(X: np.ndarray, init: np.ndarray, epochs: int, alpha: float, seed: int) -> tuple[float, float]:
    som = MiniSom(N_COLS, N_ROWS, X.shape[1], sigma=RADIUS, learning_rate=alpha, decay_function=inv_decay,
                  neighborhood_function="gaussian", topology="hexagonal", random_seed=seed,
                  sigma_decay_function="linear_decay_to_one")
    # Our unit (row r, col c) is minisom's (n_cols−1−c, r): the same lattice mirrored (spec §1.1).
    unit = np.arange(N_ROWS * N_COLS)
    weights = np.empty_like(init)
    weights[(N_COLS - 1 - unit // N_ROWS) * N_ROWS + unit % N_ROWS] = init
    som._weights = weights.reshape(N_COLS, N_ROWS, X.shape[1])
    started = time.perf_counter()
    som.train(X, epochs * len(X), random_order=True)
    elapsed = time.perf_counter() - started
    return elapsed, float(som.quantization_error(X))


def bench(n: int, d: int, epochs: int, alpha: float) -> dict:
    times: dict[str, list[float]] = {"hexsom": [], "minisom": []}
    errors: dict[str, list[float]] = {"hexsom": [], "minisom": []}
    for seed in range(SEEDS):
        X = dataset(n, d, seed)
        low, high = X.min(axis=0), X.max(axis=0)
        init = low + np.random.default_rng(100 + seed).uniform(size=(N_ROWS * N_COLS, d)) * (high - low)
        qe: dict[str, float] = {}
        for _ in range(TIMINGS):  # a seed fixes the run, so every timing of it gives the same QE
            for name, run in (("hexsom", run_ours), ("minisom", run_minisom)):
                elapsed, qe[name] = run(X, init, epochs, alpha, seed)
                times[name].append(elapsed)
        for name, value in qe.items():
            errors[name].append(value)
    steps = epochs * n
    best = {name: min(values) for name, values in times.items()}
    mean_qe = {name: float(np.mean(values)) for name, values in errors.items()}
    return {
        "n_samples": n, "n_features": d, "epochs": epochs, "steps": steps, "learning_rate": alpha,
        "seconds_best": best, "seconds_all": times, "us_per_step": {k: 1e6 * v / steps for k, v in best.items()},
        "quantization_error_mean": mean_qe, "quantization_error_all": errors,
        "speedup": best["minisom"] / best["hexsom"],
        "qe_ratio": mean_qe["hexsom"] / mean_qe["minisom"],
    }


def main() -> int:
    results = {
        "lattice": f"{N_ROWS}x{N_COLS} hexagonal sheet", "neighbourhood": "gaussian",
        "schedules": {"alpha": "inv a0/(1+99t/(T-1))", "radius": f"linear {RADIUS} -> 1"},
        "sample_order": "every sample once per epoch, random order", "seeds": SEEDS, "timings_per_seed": TIMINGS,
        "machine": {"python": platform.python_version(), "platform": platform.platform(),
                    "numpy": np.__version__, "minisom": metadata.version("minisom")},
        "target": {"speedup": TARGET_SPEEDUP, "qe_tolerance": QE_TOLERANCE},
        "configs": {},
    }
    met = True
    print(f"{'configuration':<38} {'HexSOM µs/step':>15} {'minisom µs/step':>16} {'speed-up':>9} "
          f"{'QE HexSOM':>10} {'QE minisom':>11}")
    for name, config in CONFIGS.items():
        row = bench(*config)
        row["target_met"] = bool(row["speedup"] >= TARGET_SPEEDUP and row["qe_ratio"] <= 1 + QE_TOLERANCE)
        met &= row["target_met"]
        results["configs"][name] = row
        print(f"{name:<38} {row['us_per_step']['hexsom']:>15.2f} {row['us_per_step']['minisom']:>16.2f} "
              f"{row['speedup']:>8.2f}× {row['quantization_error_mean']['hexsom']:>10.4f} "
              f"{row['quantization_error_mean']['minisom']:>11.4f}")
    results["target_met"] = met
    RESULTS.parent.mkdir(parents=True, exist_ok=True)
    RESULTS.write_text(json.dumps(results, indent=2) + "\n")
    print(f"target ≥ {TARGET_SPEEDUP:g}× at no worse QE: {'met' if met else 'NOT met'}; wrote {RESULTS}")
    return 0 if met else 1


if __name__ == "__main__":
    sys.exit(main())
