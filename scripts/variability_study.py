"""What each variability source does to ridge2009's results: one source at a time, through the CLI.

For every condition (the clean rig, each source group of ``assets/variability/ridge2009.yaml`` alone, and all
of them) this records a reduced session (every object, ``--pushes`` each, small images), converts it and runs
``afford learn ridge2009`` on the table, then writes ``study.json`` (each condition's metrics beside its
trivial baselines, and the spread of the main effect feature) and ``study.png`` (the figure of
``docs/variability-study.md``). The sessions, tables and reports stay under ``--work`` so that a rerun resumes.

    python scripts/variability_study.py --work /tmp/study --out docs/variability-study
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
from pathlib import Path
from typing import Any

import numpy as np
import pyarrow.parquet as pq

CONDITIONS: dict[str, str] = {
    "none": "none",
    "placement": "paper:placement",
    "physics": "paper:object",
    "actuation": "paper:push,arm",
    "sensing": "paper:camera,stereo,stereo_intensity",
    "lighting": "paper:light",
    "paper": "paper",
}
"""Condition name → ``--variability`` level (a source is one or more groups of the model)."""
EXPERIMENTS = ("recognition", "prediction_ground_truth")
BASELINES = ("majority", "1-NN", "stump")


def afford(*args: str) -> None:
    """Run one ``afford`` command, stopping the study with its exit status if it fails."""
    command = [sys.executable, "-m", "afford_data.cli", *args]
    print("+ afford", " ".join(args), flush=True)
    status = subprocess.run(command, check=False).returncode
    if status != 0:
        raise SystemExit(f"variability_study: `afford {' '.join(args)}` exited {status}")


def run_condition(work: Path, name: str, level: str, *, pushes: int, resolution: str, fps: int, seed: int,
                  workers: int) -> dict[str, Any]:
    """Record, convert and learn one condition; returns its metrics and baselines."""
    session, table, report = work / f"{name}-s{seed}", work / f"{name}.parquet", work / f"{name}-report"
    afford("record", "ridge2009", "--out", str(session), "--seed", str(seed), "--pushes", str(pushes),
           "--resolution", resolution, "--fps", str(fps), "--variability", level, "--workers", str(workers))
    if not table.exists():
        afford("convert", str(session), "--protocol", "ridge2009", "--out", str(table), "--workers", str(workers))
    if not (report / "results.json").exists():
        afford("learn", "ridge2009", "--table", str(table), "--out", str(report), "--seed", str(seed))
    results = json.loads((report / "results.json").read_text())
    rows = pq.read_table(table).to_pandas()
    rolling, distance = rows["affordance"] == "roll", rows["effect_distance"]
    spread: dict[str, Any] = {}
    if rolling.any() and (~rolling).any():
        a, b = distance[rolling].to_numpy(), distance[~rolling].to_numpy()
        spread = {"rolling_m": [float(a.mean()), float(a.std())], "sliding_m": [float(b.mean()), float(b.std())],
                  "d_prime": float(abs(a.mean() - b.mean()) / np.sqrt((a.var() + b.var()) / 2))}
    return {"level": level, "trials": len(rows),
            "metrics": {e: results["metrics"][e]["mean"] for e in EXPERIMENTS},
            "baselines": {e: {b: results["baselines"][e][b]["mean"] for b in BASELINES} for e in EXPERIMENTS},
            "effect_distance": spread}


def figure(study: dict[str, Any], path: Path) -> None:
    """Per condition and experiment: the method's accuracy beside each trivial baseline's."""
    from matplotlib.figure import Figure

    names = list(study["conditions"])
    fig = Figure(figsize=(10, 3.8), layout="constrained")
    for axis, experiment in zip(fig.subplots(1, 2, sharey=True), EXPERIMENTS, strict=True):
        x = np.arange(len(names))
        bars = [("method", [study["conditions"][n]["metrics"][experiment] for n in names])]
        bars += [(b, [study["conditions"][n]["baselines"][experiment][b] for n in names]) for b in BASELINES]
        width = 0.8 / len(bars)
        for i, (label, values) in enumerate(bars):
            axis.bar(x + (i - (len(bars) - 1) / 2) * width, values, width, label=label)
        axis.set_xticks(x, names, rotation=30, ha="right")
        axis.set_title(experiment.replace("_", " ") + ", leave-one-object-out")
        axis.axhline(0.95, color="grey", lw=0.8, ls=":")
        axis.set_ylim(0, 1.05)
    fig.axes[0].set_ylabel("accuracy")
    fig.axes[0].legend(fontsize=8, loc="lower left")
    fig.savefig(path, dpi=110)


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--work", type=Path, required=True, help="sessions, tables and reports (resumable)")
    parser.add_argument("--out", type=Path, required=True, help="where study.json and study.png go")
    parser.add_argument("--pushes", type=int, default=5, help="pushes per object (default 5: 40 trials)")
    parser.add_argument("--resolution", default="320x240")
    parser.add_argument("--fps", type=int, default=15)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--conditions", default=",".join(CONDITIONS), help="comma-separated subset")
    args = parser.parse_args()
    args.work.mkdir(parents=True, exist_ok=True)
    args.out.mkdir(parents=True, exist_ok=True)
    chosen = args.conditions.split(",")
    unknown = sorted(set(chosen) - set(CONDITIONS))
    if unknown:
        parser.error(f"unknown conditions {unknown}; known: {', '.join(CONDITIONS)}")
    study = {"protocol": "ridge2009", "pushes": args.pushes, "resolution": args.resolution, "fps": args.fps,
             "seed": args.seed, "conditions": {}}
    for name in chosen:
        study["conditions"][name] = run_condition(args.work, name, CONDITIONS[name], pushes=args.pushes,
                                                  resolution=args.resolution, fps=args.fps, seed=args.seed,
                                                  workers=args.workers)
    (args.out / "study.json").write_text(json.dumps(study, indent=2) + "\n")
    figure(study, args.out / "study.png")
    print(f"wrote {args.out / 'study.json'} and {args.out / 'study.png'}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
