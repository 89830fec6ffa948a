"""The learner's half of mar2015's closed loop (paper §III-C, Table II; the loop is ``afford_data.closed_loop``):
the model acting online, the action it chooses, and the report of what happened.

The model is ``learners.mar2015.fit_final_model``'s, on every trial of the published dataset. For each new
trial it predicts the category from the 75 tool features and picks the approach offset whose prototype
effect is largest. The metrics: ``goal_accuracy`` (share of pulls that displace the cube by more than 5 cm)
and ``mean_abs_error`` (mean |prototype effect at the chosen offset − measured displacement|), each pooled
over all pulls with the tool-poses as folds.
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from learners.mar2015 import GOAL_DISPLACEMENT_M, GROUP_COLUMN, cap_effects
from learners.mar2015 import fit_final_model as fit

__all__ = ["FIGURE", "PAPER", "SECTION", "TITLES", "choose", "fit", "results", "section", "write_figures"]

PAPER = {"goal_accuracy": 0.8651, "mean_abs_error": 0.064}
"""Table II, simulation."""
TITLES = {"goal_accuracy": "Online: cube displaced > 5 cm (goal accuracy)",
          "mean_abs_error": "Online: mean absolute error, predicted − measured displacement [m]"}
FIGURE = "figures/online_predicted_vs_measured.png"
SECTION = "## Online experiment (paper §III-C, Table II)"


def choose(model: Any, table: Any) -> list[dict[str, Any]]:
    """Per row of the online ``table``: the predicted category, the offset of its largest prototype effect
    (``action``, an index into the approach offsets) and that effect, and the category of the trial's own
    recorded effects."""
    X = table.view("tool")
    categories, actions = model.predict_category(X), model.select_action(X)
    recorded = model.category_of_effect(cap_effects(table.view("effect")))
    rows = zip(table.column("sample_id").tolist(), table.column(GROUP_COLUMN).tolist(),
               table.column("seed").tolist(), categories, actions, recorded, strict=True)
    return [{"sample_id": sample_id, "tool_pose": tool_pose, "seed": int(seed), "category": int(category),
             "recorded_category": int(own), "action": int(action),
             "predicted_m": float(model.prototypes_[category, action])}
            for sample_id, tool_pose, seed, category, action, own in rows]


def results(model: Any, choices: list[dict[str, Any]], outcomes: list[dict[str, Any]], *,
            plan: Mapping[str, Any], table: dict[str, Any], failures: list[dict[str, str]]) -> dict[str, Any]:
    """The metrics and the ``online`` record of the pulls: ``choices`` (from :func:`choose`) and their
    ``outcomes`` (``recorder.mar2015_online.perform``), the plan's ``details``, the new trials' table."""
    trials = [{"sample_id": choice["sample_id"], "tool_pose": choice["tool_pose"], "seed": choice["seed"],
               "category": choice["category"], "recorded_category": choice["recorded_category"],
               "offset_m": outcome["offset_m"], "predicted_m": choice["predicted_m"],
               "measured_m": outcome["measured_m"], "goal": outcome["measured_m"] > GOAL_DISPLACEMENT_M}
              for choice, outcome in zip(choices, outcomes, strict=True)]
    per_pose = _per_tool_pose(trials, list(plan["session_seeds"]))
    return {
        "metrics": _metrics(trials, per_pose),
        "online": {
            "trials_per_pose": plan["trials_per_pose"], "goal_displacement_m": GOAL_DISPLACEMENT_M,
            "rig": plan["rig"], "session_seeds": plan["session_seeds"], "k_best": int(model.prototypes_.shape[0]),
            "prototypes_m": model.prototypes_.round(12).tolist(),
            "svm": {key: float(value) for key, value in model.classifier_.best_params_.items()},
            "model_trials": len(model.categories_), "table": table, "failures": failures,
            "per_tool_pose": per_pose, "trials": trials,
            "std": "population (ddof=0) over tool-poses; mean pooled over all pulls", "seeds": plan["seeds"],
        },
    }


def write_figures(report: Path, online: Mapping[str, Any]) -> None:
    """The predicted-against-measured figure of ``online`` under the ``report`` directory."""
    _figure(Path(report) / FIGURE, online["online"]["trials"])


def _per_tool_pose(trials: list[dict[str, Any]], tool_poses: list[str]) -> list[dict[str, Any]]:
    rows = []
    for tool_pose in tool_poses:
        mine = [t for t in trials if t["tool_pose"] == tool_pose]
        if mine:
            rows.append({"tool_pose": tool_pose, "n": len(mine),
                         "goal_accuracy": float(np.mean([t["goal"] for t in mine])),
                         "mean_abs_error": float(np.mean([abs(t["predicted_m"] - t["measured_m"]) for t in mine]))})
    return rows


def _metrics(trials: list[dict[str, Any]], per_pose: list[dict[str, Any]]) -> dict[str, dict[str, Any]]:
    pooled = {"goal_accuracy": float(np.mean([t["goal"] for t in trials])),
              "mean_abs_error": float(np.mean([abs(t["predicted_m"] - t["measured_m"]) for t in trials]))}
    metrics = {}
    for name, mean in pooled.items():
        folds = [row[name] for row in per_pose]
        metrics[name] = {"mean": mean, "std": float(np.std(folds)), "paper": PAPER[name], "folds": folds}
    return metrics


def section(online: Mapping[str, Any]) -> str:
    """The results.md section: Table II beside ours, then per tool-pose what was chosen and what happened."""
    metrics, details = online["metrics"], online["online"]
    width, height = details["rig"]["resolution"]

    def cell(name: str, value: float) -> str:
        return f"{100 * value:.1f} %" if name == "goal_accuracy" else f"{value:.3f}"

    lines = [
        SECTION, "",
        f"For each tool-pose, {details['trials_per_pose']} new trial(s) (session seeds of their own: new view poses "
        f"and cube placements), recorded at {width}×{height} and converted along the perception path. The model "
        f"fitted on all {details['model_trials']} trials of the dataset (K_best = {details['k_best']}) predicts "
        "each trial's category from its tool features and pulls from the offset of the largest prototype "
        "effect, performed in the simulator; measured = the cube's planar displacement, displaced = more than "
        f"{details['goal_displacement_m']} m. Mean over all pulls ± std (population) over tool-poses.", "",
        "| metric | paper | ours |", "|---|---|---|",
        *(f"| {TITLES[name]} (`{name}`) | {cell(name, m['paper'])} | {cell(name, m['mean'])} ± "
          f"{cell(name, m['std'])} |" for name, m in metrics.items()),
        "", "Per tool-pose, one value per trial; category: predicted (in brackets: the nearest prototype of the "
        "trial's own recorded effects).", "",
        "| tool-pose | trials | category | chosen offset [cm] | predicted [m] | measured [m] | displaced |",
        "|---|---|---|---|---|---|---|",
    ]
    for row in details["per_tool_pose"]:
        mine = [t for t in details["trials"] if t["tool_pose"] == row["tool_pose"]]
        lines.append(" | ".join((
            f"| {row['tool_pose']}", str(row["n"]),
            ", ".join(f"{t['category']} ({t['recorded_category']})" for t in mine),
            ", ".join(f"{round(100 * t['offset_m']):+d}" for t in mine),
            ", ".join(f"{t['predicted_m']:.3f}" for t in mine),
            ", ".join(f"{t['measured_m']:.3f}" for t in mine),
            f"{sum(t['goal'] for t in mine)}/{len(mine)} |")))
    if details["failures"]:
        lines += ["", "Not converted (no pull): " + "; ".join(f"{f['source']}: {f['reason']}"
                                                             for f in details["failures"])]
    lines += ["", f"![online]({FIGURE})"]
    return "\n".join(lines)


def _figure(path: Path, trials: list[dict[str, Any]]) -> None:
    """Predicted against measured displacement, one point per online pull, coloured by tool-pose."""
    from matplotlib.figure import Figure

    path.parent.mkdir(parents=True, exist_ok=True)
    fig = Figure(figsize=(5.6, 4.6))
    ax = fig.add_subplot()
    top = max([0.1] + [max(t["predicted_m"], t["measured_m"]) for t in trials]) * 1.08
    ax.plot([0, top], [0, top], color="0.6", lw=1, label="measured = predicted")
    ax.axhline(GOAL_DISPLACEMENT_M, color="C3", lw=1, ls="--", label=f"goal: > {GOAL_DISPLACEMENT_M} m")
    for i, tool_pose in enumerate(dict.fromkeys(t["tool_pose"] for t in trials)):
        mine = [t for t in trials if t["tool_pose"] == tool_pose]
        ax.scatter([t["predicted_m"] for t in mine], [t["measured_m"] for t in mine], s=22, label=tool_pose,
                   color=f"C{i % 10}", marker="os^Dv<>ph*"[i // 10 % 10])
    ax.set(xlim=(-0.005, top), ylim=(-0.005, top), xlabel="predicted displacement (prototype) [m]",
           ylabel="measured displacement [m]", title="Online pulls (paper Table II)")
    ax.legend(frameon=False, fontsize=7, loc="upper left", bbox_to_anchor=(1.02, 1.0))
    fig.savefig(path, dpi=120, bbox_inches="tight")
