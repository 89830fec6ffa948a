"""Why the simulated rig discovers more than the paper's three affordance categories: a sweep of the two
trial noises of the mar2015 rig against the K that category discovery picks.

For each (grasp turn, tracker noise) cell, ``--trials`` unrendered trials of every tool-pose of v1's tools
(``--tool-set ours``, the clean rig: v1 was recorded before the variability model) run the protocol's eleven
pulls (``recorder.mar2015.Trial`` without the camera: the same physics, the simulator's
displacements); the category discovery of ``learners.mar2015_categories`` (K = 2 … 11, ``--rounds`` rounds,
both Davies–Bouldin variants) runs on their affordance vectors. Two controls run the same discovery on
vectors of known structure: three categories (the rig's own hook-left, stick-front and hook-right mean
effects, the paper's "large effect on the right, centre, left", plus 2 cm noise) and none (uniform noise).
Writes ``results.json``, ``README.md``'s tables (between the markers) and ``k_best.png`` next to this file.

Usage: ``python docs/mar2015-categories/study.py [--trials 5] [--rounds 200] [--workers 2]``
(about 25 s per cell with two workers).
"""

from __future__ import annotations

import argparse
import json
import sys
from concurrent.futures import ProcessPoolExecutor
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np

HERE = Path(__file__).resolve().parent
GRASP_TURNS_DEG = (0.0, 10.0, 20.0)
TRACKER_NOISES_M = (0.002, 0.01, 0.02)
SEED = 2015
BEGIN, END = "<!-- study:begin -->", "<!-- study:end -->"


def rig() -> Any:
    """The recorder config studied: datasets/mar2015/v1's tools, without trial-to-trial variability."""
    from recorder import mar2015

    return mar2015.make_config(tool_set="ours", variability="none")


def affordance_vector(job: tuple[float, float, str, str, int]) -> list[float]:
    """The eleven simulator displacements (m) of one unrendered trial."""
    from recorder import mar2015

    turn, noise, tool, pose, seed = job
    config = replace(rig(), grasp_turn_deg=turn, tracker_noise=noise).validate()
    trial = mar2015.Trial(config, tool, pose, seed, render=False)
    observer = mar2015.Unobserved()
    trial.settle(observer)
    for index, offset in enumerate(mar2015.OFFSETS_M):
        trial.pull(index, offset, observer)
    return trial.displacements


def cell(pool: ProcessPoolExecutor, turn: float, noise: float, trials: int, rounds: int) -> dict[str, Any]:
    """Affordance vectors and category discovery of one (grasp turn, tracker noise) cell."""
    from learners.mar2015_categories import CategoryDiscovery

    tool_poses = rig().tool_poses
    seeds = np.random.SeedSequence(SEED).generate_state(trials * len(tool_poses))
    jobs = [(turn, noise, tool, pose, int(seeds[r * len(tool_poses) + i]))
            for r in range(trials) for i, (tool, pose) in enumerate(tool_poses)]
    Y = np.array(list(pool.map(affordance_vector, jobs, chunksize=4)))
    discovery = CategoryDiscovery(k_range=(2, 11), n_rounds=rounds, random_state=SEED).fit(Y)
    names = [f"{tool}/{pose}" for tool, pose in tool_poses] * trials
    spread = np.mean([Y[[n == name for n in names]].std(axis=0).mean() for name in names[:len(tool_poses)]])
    counts = {variant: discovery.winner_counts_[variant].tolist() for variant in ("somtoolbox", "sklearn")}
    return {"grasp_turn_deg": turn, "tracker_noise_m": noise, "trials": len(Y),
            "k_best": {variant: int(discovery.k_values_[np.argmax(c)]) for variant, c in counts.items()},
            "winner_counts": counts, "mean_within_tool_pose_sd_m": round(float(spread), 5),
            "distinct_patterns": distinct_patterns(Y), "prototypes_m": discovery.cluster_centers_.round(4).tolist(),
            "mean_effects_m": {name: Y[[n == name for n in names]].mean(axis=0).round(4).tolist()
                               for name in names[:len(tool_poses)]}}


def controls(base: dict[str, Any], trials: int, rounds: int) -> dict[str, Any]:
    """Discovery on three known categories built from ``base``'s mean effects, and on structureless noise."""
    from learners.mar2015_categories import CategoryDiscovery

    rng = np.random.default_rng(SEED)
    means = [np.asarray(base["mean_effects_m"][name]) for name in ("hook/left", "stick/front", "hook/right")]
    n = trials * 7  # as many vectors as a cell has (21 tool-poses), a third per category
    three = np.clip(np.concatenate([mean + rng.normal(0.0, 0.02, (n, 11)) for mean in means]), 0.0, None)
    none = rng.uniform(0.0, 0.2, (3 * n, 11))
    out = {}
    for name, Y in (("three_categories", three), ("no_structure", none)):
        discovery = CategoryDiscovery(k_range=(2, 11), n_rounds=rounds, random_state=SEED).fit(Y)
        counts = {variant: discovery.winner_counts_[variant].tolist() for variant in ("somtoolbox", "sklearn")}
        out[name] = {"k_best": {v: int(discovery.k_values_[np.argmax(c)]) for v, c in counts.items()},
                     "winner_counts": counts}
    return out


def distinct_patterns(Y: np.ndarray, threshold: float = 0.05) -> int:
    """How many different on/off patterns (displacement above ``threshold`` m per offset) the trials show."""
    return len({tuple(row) for row in (threshold < Y).astype(int)})


def figure(results: list[dict[str, Any]], path: Path) -> None:
    """Winner histograms per cell, one panel per grasp turn, one bar group per tracker noise."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    k_values = np.arange(2, 12)
    fig, axes = plt.subplots(1, len(GRASP_TURNS_DEG), figsize=(13, 3.6), sharey=True)
    width = 0.8 / len(TRACKER_NOISES_M)
    for axis, turn in zip(axes, GRASP_TURNS_DEG, strict=True):
        for j, noise in enumerate(TRACKER_NOISES_M):
            row = next(r for r in results if r["grasp_turn_deg"] == turn and r["tracker_noise_m"] == noise)
            counts = np.array(row["winner_counts"]["somtoolbox"]) / sum(row["winner_counts"]["somtoolbox"])
            axis.bar(k_values + (j - 1) * width, counts, width, label=f"tracker noise {noise * 100:g} cm")
        axis.axvline(3, color="grey", linestyle=":", linewidth=1)
        axis.set(title=f"grasp turn σ = {turn:g}°", xlabel="K (winner of a round)", xticks=k_values)
    axes[0].set_ylabel("share of rounds")
    axes[-1].legend(fontsize=8)
    fig.suptitle("mar2015 rig: K_best (SOM-Toolbox DB) against the trial noises; the paper's K = 3 dotted")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def tables(results: list[dict[str, Any]], control: dict[str, Any]) -> str:
    """The markdown tables of the study."""
    lines = ["| grasp turn σ | tracker noise σ | within-tool-pose sd | on/off patterns | K_best (SOM DB) "
             "| K_best (sklearn DB) | rounds won by K = 3 |", "|---|---|---|---|---|---|---|"]
    for r in results:
        won = r["winner_counts"]["somtoolbox"][1], r["winner_counts"]["sklearn"][1]
        rounds = sum(r["winner_counts"]["somtoolbox"])
        lines.append(f"| {r['grasp_turn_deg']:g}° | {r['tracker_noise_m'] * 100:g} cm "
                     f"| {r['mean_within_tool_pose_sd_m'] * 100:.2f} cm | {r['distinct_patterns']} "
                     f"| {r['k_best']['somtoolbox']} | {r['k_best']['sklearn']} | {won[0]} / {won[1]} of {rounds} |")
    base = next(r for r in results if r["grasp_turn_deg"] == 0.0 and r["tracker_noise_m"] == TRACKER_NOISES_M[0])
    lines += ["", "Controls (the same discovery on vectors of known structure, as many as a cell):", "",
              "| vectors | K_best (SOM DB) | K_best (sklearn DB) |", "|---|---|---|"]
    for name, title in (("three_categories", "three categories (hook/left, stick/front, hook/right ± 2 cm)"),
                        ("no_structure", "no structure (uniform 0 … 20 cm)")):
        lines.append(f"| {title} | {control[name]['k_best']['somtoolbox']} | {control[name]['k_best']['sklearn']} |")
    lines += ["", "Mean effect (cm) per approach offset, −5 … +5 cm, at the recorded rig's noises "
              f"(grasp turn 0°, tracker {TRACKER_NOISES_M[0] * 100:g} cm):", "",
              "| tool-pose | " + " | ".join(f"{o:+d}" for o in range(-5, 6)) + " |", "|---|" + "---|" * 11]
    for name, effects in base["mean_effects_m"].items():
        lines.append(f"| {name} | " + " | ".join(f"{e * 100:.0f}" for e in effects) + " |")
    return "\n".join(lines)


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--trials", type=int, default=5, help="trials per tool-pose and cell (default 5)")
    parser.add_argument("--rounds", type=int, default=200, help="discovery rounds per cell (default 200)")
    parser.add_argument("--workers", type=int, default=2, help="processes running the trials (default 2)")
    args = parser.parse_args()
    results = []
    with ProcessPoolExecutor(args.workers) as pool:
        for turn in GRASP_TURNS_DEG:
            for noise in TRACKER_NOISES_M:
                results.append(cell(pool, turn, noise, args.trials, args.rounds))
                r = results[-1]
                print(f"grasp turn {turn:4.1f}°  tracker {noise * 100:3.1f} cm: K_best {r['k_best']}, "
                      f"sd {r['mean_within_tool_pose_sd_m'] * 100:.2f} cm, {r['distinct_patterns']} patterns",
                      flush=True)
    from afford_data.provenance import collect

    base = next(r for r in results if r["grasp_turn_deg"] == 0.0 and r["tracker_noise_m"] == TRACKER_NOISES_M[0])
    control = controls(base, args.trials, args.rounds)
    print(f"controls: {json.dumps({k: v['k_best'] for k, v in control.items()})}")
    document = {"trials_per_tool_pose": args.trials, "rounds": args.rounds, "seed": SEED, "cells": results,
                "controls": control, "provenance": collect({})}
    (HERE / "results.json").write_text(json.dumps(document, indent=2) + "\n")
    figure(results, HERE / "k_best.png")
    readme = HERE / "README.md"
    text = readme.read_text()
    head, _, rest = text.partition(BEGIN)
    _, _, tail = rest.partition(END)
    readme.write_text(f"{head}{BEGIN}\n{tables(results, control)}\n{END}{tail}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
