"""ridge2013 learners, measured side by side in one run (also written to bench/results/lvq.json).

* online training: samples/s of each online learner's ``partial_fit`` (GLVQ, GRLVQ, SRNG, SSLVQ; 64
  prototypes, the paper's fold of 122 pushes × 35 features, 10 epochs) against a plain numpy loop doing the same
  arithmetic per sample (no estimator, no validation, the rules written inline; SRNG as the literal rank loop
  the estimator vectorises). Both start from the same codebook and visit the same samples, and their final
  codebooks must agree (checked), so the ratio is the cost of the estimator's structure. Target: the
  estimator at ≥ 0.75 × the plain loop's samples/s.
* evaluation: the 100-run evaluation of ``learners.ridge2013`` (10 trials × 10 folds × full and reduced feature
  sets, 1 and 10 epochs, every learner) on 2 workers against 1 (``afford_data.executors``, one native thread
  each), on a synthetic 135-push table; target ≥ 1.7. On a shared machine where other work keeps the cores
  busy two workers get no more CPU than one, so the load average around the runs is reported with them.

Usage: ``python bench/bench_lvq.py [--runs N]`` (``--runs``: evaluate the first N of the 100 runs).
"""

from __future__ import annotations

import argparse
import json
import math
import os
import platform
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

import numpy as np
from threadpoolctl import threadpool_limits

from afford_data.schemas import RIDGE2013
from afford_data.tables import read_table, write_table
from learners import ridge2013
from learners.lvq import GLVQ, GRLVQ, SRNG, SSLVQ, block_labels
from learners.som import hex_lattice

RESULTS = Path(__file__).resolve().parent / "results" / "lvq.json"
TARGET_ESTIMATOR_RATIO = 0.75
TARGET_WORKER_SPEEDUP = 1.7
N, D, EPOCHS, UNITS, ALPHA, ALPHA_L = 122, 35, 10, 64, 0.2, 0.1
REPEATS = 3


def data(seed: int = 0) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Two range-normalised views of 4 noisy classes, and the labels."""
    rng = np.random.default_rng(seed)
    y = np.arange(N) % 4
    X = rng.uniform(size=(4, D))[y] + 0.1 * rng.normal(size=(N, D))
    Y = rng.uniform(size=(4, D))[y] + 0.05 * rng.normal(size=(N, D))
    return [(V - V.min(0)) / np.ptp(V, 0) for V in (X, Y)] + [y]


def sig(v: float) -> float:
    return 0.5 * (1.0 + math.tanh(0.5 * v))  # 1/(1 + e^−v) without overflow, as learners.lvq


def plain_glvq(W: np.ndarray, labels: np.ndarray, X: np.ndarray, y: np.ndarray) -> np.ndarray:
    lam = np.full(X.shape[1], 1 / X.shape[1])
    for t, (x, c) in enumerate(zip(X, y, strict=True), start=1):
        d = ((W - x) ** 2) @ lam
        d_in, d_out = np.where(labels == c, d, np.inf), np.where(labels != c, d, np.inf)
        J, K = d_in.argmin(), d_out.argmin()
        f = sig((d[J] - d[K]) / (d[J] + d[K]) * t)
        W[J] += 4 * ALPHA * f * (1 - f) * d[K] / (d[J] + d[K]) ** 2 * (x - W[J])
        W[K] -= 4 * ALPHA * f * (1 - f) * d[J] / (d[J] + d[K]) ** 2 * (x - W[K])
    return W


def plain_grlvq(W: np.ndarray, labels: np.ndarray, X: np.ndarray, y: np.ndarray) -> np.ndarray:
    lam = np.full(X.shape[1], 1 / X.shape[1])
    for x, c in zip(X, y, strict=True):
        d = ((W - x) ** 2) @ lam
        J, K = np.where(labels == c, d, np.inf).argmin(), np.where(labels != c, d, np.inf).argmin()
        total = d[J] + d[K]
        f = sig(10 * (d[J] - d[K]) / total)
        fd = 10 * f * (1 - f)
        a, b = x - W[J], x - W[K]
        W[J] += 4 * ALPHA * fd * d[K] / total * lam * a
        W[K] -= 4 * ALPHA * fd * d[J] / total * lam * b
        lam = np.maximum(lam - 2 * ALPHA_L * fd * (d[K] * a**2 - d[J] * b**2) / total, 0)
        lam /= lam.sum()
    return W


def plain_srng(W: np.ndarray, labels: np.ndarray, X: np.ndarray, y: np.ndarray) -> np.ndarray:
    lam = np.full(X.shape[1], 1 / X.shape[1])
    eps_k, eps_l = ALPHA, ALPHA / 5
    eps_lambda = min(ALPHA_L, eps_l / 10)
    for x, c in zip(X, y, strict=True):
        d = ((W - x) ** 2) @ lam
        K = np.where(labels != c, d, np.inf).argmin()
        correct = np.flatnonzero(labels == c)
        ranked = correct[np.argsort(d[correct], kind="stable")]
        C = sum(math.exp(-k / 2) for k in range(len(ranked)))
        delta = np.zeros_like(lam)
        for rank, j in enumerate(ranked):
            total = d[j] + d[K]
            s = sig(2 * (d[j] - d[K]) / total)
            common = 2 * s * (1 - s) * math.exp(-rank / 2) / C / total
            a, b = x - W[j], x - W[K]
            delta -= 2 * eps_lambda * common * (d[K] * a**2 - d[j] * b**2)
            W[j] += 4 * eps_k * common * d[K] * lam * a
            W[K] -= 4 * eps_l * common * d[j] * lam * b
        lam = np.maximum(lam + delta, 0)
        lam /= lam.sum()
    return W


def plain_sslvq(W: np.ndarray, V: np.ndarray, X: np.ndarray, Y: np.ndarray) -> np.ndarray:
    """SSLVQ's six steps per sample (spec §4.2), phase shift at T/10, constant α, radius 3 → 1."""
    U2 = hex_lattice(8, 8)[1] ** 2
    lam, lam_y = np.full(X.shape[1], 1 / X.shape[1]), np.full(Y.shape[1], 1 / Y.shape[1])
    H = np.zeros((UNITS, UNITS))
    T = len(X)
    L1 = math.ceil(round(0.1 * T, 9))
    mean, m2 = 0.0, 0.0
    for t, (x, v) in enumerate(zip(X, Y, strict=True), start=1):
        b = (((V - v) ** 2) @ lam_y).argmin()
        a_y = np.exp(-U2[b] / 8)
        V += (ALPHA * np.exp(-U2[b] / (2 * (3 - 2 * (t - 1) / (T - 1)) ** 2)))[:, None] * (v - V)
        ranking = np.argsort(((W - x) ** 2) @ lam, kind="stable")
        with np.errstate(invalid="ignore", divide="ignore"):
            delta = np.sqrt(((np.sqrt(H / H.sum(1, keepdims=True)) - np.sqrt(a_y / a_y.sum())) ** 2).sum(1))
        value = 0.0 if math.isnan(delta[ranking[0]]) else delta[ranking[0]]
        step = value - mean  # Welford over the t values so far (NaN counted as 0)
        mean += step / t
        m2 += step * (value - mean)
        std = math.sqrt(m2 / (t - 1)) if t > 1 else 0.0
        if t <= L1:
            r = 3 - 2 * (t - 1) / max(L1 - 1, 1)
            W += (ALPHA * np.exp(-U2[ranking[0]] / (2 * r * r)))[:, None] * (x - W)
        else:
            ranked = delta[ranking]
            good, bad = np.flatnonzero(ranked < mean - std), np.flatnonzero(ranked > mean + std)
            if len(good) and len(bad):
                J, K = ranking[good[0]], ranking[bad[0]]
                a, c = x - W[J], x - W[K]
                dJ, dK = a**2 @ lam, c**2 @ lam
                f = sig((dJ - dK) / (dJ + dK) * (t - L1))
                scale = ALPHA * f * (1 - f) * (1 - delta[J] + delta[K] + 1) / (dJ + dK) ** 2
                W[J] += scale * dK * lam * a
                W[K] -= scale * dJ * lam * c
        H += math.exp(-((t - T / 2) ** 2) / (2 * (T / 4) ** 2)) * np.outer(np.exp(-U2[ranking[0]] / 8), a_y)
    return W


def timed(run: Any) -> tuple[float, Any]:
    best, value = math.inf, None
    for _ in range(REPEATS):
        started = time.perf_counter()
        value = run()
        best = min(best, time.perf_counter() - started)
    return best, value


def online() -> dict[str, Any]:
    X, Y, y = data()
    rng = np.random.default_rng(1)
    order = np.concatenate([rng.permutation(N) for _ in range(EPOCHS)])
    Xs, Ys, ys = X[order], Y[order], y[order]
    W0, V0 = rng.uniform(size=(UNITS, D)), rng.uniform(size=(UNITS, D))
    labels = block_labels(np.arange(4), UNITS)
    rows = {}
    for name, estimator, plain in (("glvq", GLVQ, plain_glvq), ("grlvq", GRLVQ, plain_grlvq),
                                   ("srng", SRNG, plain_srng)):
        est_s, model = timed(lambda e=estimator: e(init=W0).partial_fit(Xs, ys, classes=np.arange(4)))
        plain_s, W = timed(lambda p=plain: p(W0.copy(), labels, Xs, ys))
        rows[name] = (est_s, plain_s, bool(np.allclose(model.prototypes_, W, rtol=1e-9, atol=1e-12)))
    est_s, model = timed(lambda: SSLVQ(n_steps=len(Xs), init=W0, output_init=V0).partial_fit(Xs, Ys))
    plain_s, W = timed(lambda: plain_sslvq(W0.copy(), V0.copy(), Xs, Ys))
    rows["sslvq"] = (est_s, plain_s, bool(np.allclose(model.codebook_, W, rtol=1e-9, atol=1e-12)))
    steps = len(Xs)
    return {name: {"estimator_samples_per_s": steps / e, "plain_loop_samples_per_s": steps / p,
                   "ratio": p / e, "same_codebook": same, "target_met": bool(same and p / e >= TARGET_ESTIMATOR_RATIO)}
            for name, (e, p, same) in rows.items()}


def synthetic_table(path: Path) -> None:
    rng = np.random.default_rng(0)
    columns = {view: RIDGE2013.view_columns(view) for view in RIDGE2013.views}
    centres = {view: rng.uniform(-0.1, 0.1, size=(4, len(c))) for view, c in columns.items()}
    labels = ("left_rotation", "right_rotation", "forward_translation", "forward_topple")
    rows = []
    for trial in range(135):
        row = {"sample_id": f"ridge2013/bench/{trial:05d}", "protocol": "ridge2013", "session": "bench",
               "trial_index": trial, "object": f"o{trial % 5}", "push_region": "centre", "seed": trial,
               "affordance": labels[trial % 4]}
        for view, noise in (("object", 0.04), ("effect", 0.02)):
            row |= dict(zip(columns[view], (centres[view][trial % 4] + noise * rng.normal(size=len(columns[view])))
                            .tolist(), strict=True))
        rows.append(row)
    write_table(rows, path, RIDGE2013, provenance={"converter": "bench_lvq synthetic table"})


def evaluation(n_runs: int) -> dict[str, Any]:
    with tempfile.TemporaryDirectory(prefix="bench_lvq") as folder:
        path = Path(folder) / "features.parquet"
        synthetic_table(path)
        table = read_table(path)
        folds = ridge2013.published_splits(table)[0].folds[:n_runs]
        tasks = ridge2013.make_tasks(table, folds, seed=0)
        timings: dict[int, dict[str, float]] = {}
        for workers in (1, 2):
            load = os.getloadavg()[0]
            started, cpu = time.perf_counter(), time.process_time()
            runs = ridge2013.evaluate(tasks, workers=workers)
            timings[workers] = {"seconds": time.perf_counter() - started, "load_before": load,
                                "load_after": os.getloadavg()[0], "parent_cpu_s": time.process_time() - cpu}
            if workers == 1:
                reference = json.dumps(runs)
            else:
                same = json.dumps(runs) == reference
    speedup = timings[1]["seconds"] / timings[2]["seconds"]
    return {"runs": n_runs, "tasks": len(tasks), "timings": {str(k): v for k, v in timings.items()},
            "speedup": speedup, "same_results": same, "target_met": bool(same and speedup >= TARGET_WORKER_SPEEDUP)}


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=100, help="runs of the 10 × 10-fold evaluation (≤ 100)")
    args = parser.parse_args()
    with threadpool_limits(1):
        rows = online()
    print(f"{'learner':<8} {'estimator samples/s':>20} {'plain loop samples/s':>21} {'ratio':>7} same codebook")
    for name, row in rows.items():
        print(f"{name:<8} {row['estimator_samples_per_s']:>20.0f} {row['plain_loop_samples_per_s']:>21.0f} "
              f"{row['ratio']:>7.2f} {row['same_codebook']}")
    ev = evaluation(min(args.runs, 100))
    print(f"evaluation of {ev['runs']} runs ({ev['tasks']} tasks): 1 worker {ev['timings']['1']['seconds']:.1f} s, "
          f"2 workers {ev['timings']['2']['seconds']:.1f} s, speed-up {ev['speedup']:.2f}× (target ≥ "
          f"{TARGET_WORKER_SPEEDUP}), same results {ev['same_results']}; load average "
          f"{ev['timings']['1']['load_before']:.1f} → {ev['timings']['2']['load_after']:.1f}")
    met = all(row["target_met"] for row in rows.values()) and ev["target_met"]
    results = {"online": rows, "evaluation": ev, "target_met": met,
               "config": {"samples": N, "features": D, "epochs": EPOCHS, "prototypes": UNITS, "repeats": REPEATS,
                          "target": {"estimator_ratio": TARGET_ESTIMATOR_RATIO,
                                     "worker_speedup": TARGET_WORKER_SPEEDUP}},
               "machine": {"python": platform.python_version(), "platform": platform.platform(),
                           "numpy": np.__version__, "cpus": os.cpu_count()}}
    RESULTS.parent.mkdir(parents=True, exist_ok=True)
    RESULTS.write_text(json.dumps(results, indent=2) + "\n")
    print(f"targets {'met' if met else 'NOT met'}; wrote {RESULTS}")
    return 0 if met else 1


if __name__ == "__main__":
    sys.exit(main())
