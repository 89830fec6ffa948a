"""Figures and results.md of the mar2015 experiment: the K_best histogram (paper Fig. 6), the prototype
effect vectors (Fig. 7), the pooled confusion matrices and the leave-one-out scores per tool-pose."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from learners import baselines
from learners.mar2015_categories import CategoryDiscovery

_FILES = {"k_best": "k_best_histogram.png", "prototypes": "prototypes.png", "confusion": "confusion.png",
          "per_tool_pose": "loo_per_tool_pose.png"}


def figures(directory: Path, discovery: CategoryDiscovery, results: dict[str, Any]) -> dict[str, str]:
    """Write the four figures under ``directory``; their paths relative to the report."""
    from matplotlib.figure import Figure

    directory.mkdir(parents=True, exist_ok=True)
    k_values, k_best = discovery.k_values_, discovery.n_clusters_

    fig = Figure(figsize=(8, 3.4))
    for i, (variant, title) in enumerate((("somtoolbox", "SOM Toolbox db_index (the authors')"),
                                          ("sklearn", "scikit-learn davies_bouldin_score"))):
        ax = fig.add_subplot(1, 2, i + 1)
        counts = discovery.winner_counts_[variant]
        best = k_values[np.argmax(counts)]
        ax.bar(k_values, counts, color=["C3" if k == best else "C0" for k in k_values])
        ax.set(xticks=k_values, xlabel="K", ylabel="rounds won" if i == 0 else "", title=title)
    fig.suptitle(f"K_best over {discovery.n_rounds} k-means rounds (paper Fig. 6: K_best = 3)", y=1.03)
    fig.savefig(directory / _FILES["k_best"], dpi=120, bbox_inches="tight")

    categories = results["categories"]
    offsets, k = results["config"]["offsets_cm"], categories["k"]
    goal = results["config"]["goal_displacement_m"]
    columns = min(k, 4)
    rows = -(-k // columns)
    fig = Figure(figsize=(3.1 * columns, 2.5 * rows + 0.6))
    axes = fig.subplots(rows, columns, sharex=True, sharey=True, squeeze=False)
    for i, axis in enumerate(axes.flat):
        if i >= k:
            axis.set_visible(False)
            continue
        axis.plot(offsets, categories["prototypes_m"][i], "o-", color=f"C{i % 10}")
        axis.axhline(goal, color="grey", linestyle=":", linewidth=1)
        members = list(categories["members"][i])
        leading = ", ".join(members[:3]) + (", …" if len(members) > 3 else "")
        moving = moving_offsets(categories["prototypes_m"][i], offsets, goal)
        axis.set_title(f"{i}: {categories['sizes'][i]} trials, moves from {moving}\n{leading}", fontsize=8)
        axis.set(xticks=offsets[::2])
    for axis in axes[-1]:
        axis.set_xlabel("approach offset [cm]")
    for axis in axes[:, 0]:
        axis.set_ylabel("displacement [m]")
    which = f"K_best = {k_best}" if categories["k_source"] == "discovered" else f"K fixed at {k}"
    fig.suptitle(f"Prototype affordance vectors, {which} (paper Fig. 7); dotted: the {goal:g} m goal", y=1.0)
    fig.tight_layout()
    fig.savefig(directory / _FILES["prototypes"], dpi=120, bbox_inches="tight")

    confusion = results["confusion"]
    fig = Figure(figsize=(8, 3.8))
    for i, (key, title) in enumerate((("prediction", "prediction (known tool-poses)"),
                                      ("leave_one_out", "leave-one-tool-pose-out"))):
        ax = fig.add_subplot(1, 2, i + 1)
        matrix = np.asarray(confusion[key])
        ax.imshow(matrix, cmap="Blues")
        for (row, col), count in np.ndenumerate(matrix):
            ax.text(col, row, str(count), ha="center", va="center",
                    color="white" if count > matrix.max() / 2 else "black")
        ticks = confusion["labels"]
        ax.set(xticks=ticks, yticks=ticks, xlabel="predicted category", title=title,
               ylabel="category of the recorded effects" if i == 0 else "")
    fig.suptitle("Held-out trials, pooled over folds (categories aligned to the all-data prototypes)", y=1.03)
    fig.savefig(directory / _FILES["confusion"], dpi=120, bbox_inches="tight")

    folds = results["folds"]["leave_one_out"]
    fig = Figure(figsize=(max(6.4, 0.45 * len(folds)), 3.8))
    ax = fig.add_subplot()
    positions = np.arange(len(folds))
    ax.bar(positions - 0.2, [f["accuracy"] for f in folds], 0.4, label="accuracy")
    ax.bar(positions + 0.2, [f["rmse"] / 0.2 for f in folds], 0.4, label="rMSE / 0.2 m")
    ax.set(xticks=positions, xticklabels=[", ".join(f["held_out"]) for f in folds], ylim=(0, 1.15),
           title="Leave-one-tool-pose-out, per held-out tool-pose")
    ax.tick_params(axis="x", labelrotation=60, labelsize=7)
    ax.legend(frameon=False, ncol=2)
    fig.savefig(directory / _FILES["per_tool_pose"], dpi=120, bbox_inches="tight")
    return {key: f"figures/{name}" for key, name in _FILES.items()}


def moving_offsets(prototype: list[float], offsets: list[int], goal: float) -> str:
    """The approach offsets (cm) whose prototype effect exceeds ``goal``, as ranges: "−5 … 0, +3"."""
    moving = [o for o, effect in zip(offsets, prototype, strict=True) if effect > goal]
    runs: list[list[int]] = []
    for offset in moving:
        if runs and offset == runs[-1][-1] + 1:
            runs[-1].append(offset)
        else:
            runs.append([offset])
    text = ", ".join(f"{r[0]:+d}" if len(r) == 1 else f"{r[0]:+d} … {r[-1]:+d}" for r in runs)
    return text.replace("+0", "0").replace("-", "−") if text else "nowhere"


def quick_note(results: dict[str, Any]) -> str:
    """What a ``--quick`` run measured, so that its numbers are not read as a failed reproduction."""
    config, folds = results["config"], results["folds"]
    poses = len(folds["leave_one_out"])
    rows, tested = results["provenance"]["table"]["rows"], sum(fold["n_test"] for fold in folds["prediction"])
    return (f"Quick run (`--quick`): {rows} trials of {poses} tool-poses; the prediction split tests "
            f"{tested} trial(s), about {tested / max(1, poses):.2g} per tool-pose; {config['n_rounds']} discovery "
            f"rounds and at most {config['max_rounds']} {config['n_points']} × {config['n_points']} grid rounds. "
            "A smoke test of the pipeline, not a reproduction of Table I (567 trials, 1000 rounds).")


def report(results: dict[str, Any], figures_: dict[str, str], titles: dict[str, str]) -> str:
    """results.md: Table I (and Table II, offline) of the paper beside ours, the folds, the figures; a
    ``--quick`` run says so first."""
    metrics, config, categories = results["metrics"], results["config"], results["categories"]

    def cell(name: str, value: float | None) -> str:
        if value is None:
            return "—"
        if name.startswith("k_best"):  # a count, and the spread of the rounds' counts
            return f"{value:.0f}" if float(value).is_integer() else f"{value:.1f}"
        return f"{100 * value:.1f} %" if "accuracy" in name else f"{value:.3f}"

    lines = [
        "# mar2015: grasp-dependent tool affordances", "",
        *([f"> **{results['note']}**", ""] if "note" in results else []),
        *(line for warning in results["warnings"] for line in (f"> **Warning:** {warning}.", "")),
        "Mean ± std (population) over folds; K_best: the most frequent winner, ± the spread of the rounds' winners.",
        "", "| metric | paper | ours |", "|---|---|---|",
    ]
    for name, metric in metrics.items():
        mean = categories["k_best_labels"][name] if name.startswith("k_best") else cell(name, metric["mean"])
        ours = f"{mean} ± {cell(name, metric['std'])}"
        title = titles[name].replace("|", "\\|")
        lines.append(f"| {title} (`{name}`) | {cell(name, metric['paper'])} | {ours} |")
    lines += [
        "",
        "- Accuracy: predicted category = the category of the recorded affordance vector (its nearest "
        "prototype), trace(confusion) / N_test. rMSE: √(mean over test trials and the 11 actions of "
        "(recorded − predicted prototype)²), pooled over the test trials of the prediction split and per "
        "held-out tool-pose (one fold) for leave-one-out, whose score is the mean over tool-poses.",
        f"- Prediction: k-means (K = {categories['k']}, {categories['k_source']}) on the training part, 3/4 of "
        "each tool-pose's trials. Leave-one-out: the prototypes found on all the data, the SVMs retrained per "
        "fold (the authors' protocol: the held-out tool-pose's effects shape its categories); `_no_leak`: "
        "k-means with the same K on the training tool-poses only.",
        "- Action selection (the paper's Table II is an online experiment): on the prediction split's test "
        "trials, the approach offset with the largest predicted effect, scored with the effect recorded "
        f"for that offset (displaced: more than {config['goal_displacement_m']} m).",
        "",
        "## Trivial baselines", "",
        "The same folds and targets, each baseline fitted on the training part only.", "",
        *baselines.markdown_table(metrics, results["baselines"], cell,
                                  [fold for folds in results["folds"].values() for fold in folds]),
        "",
        *(f"- {name}: {text}" for name, text in config["baselines"].items()),
        "",
        "## Categories", "",
        f"K = {config['k_range'][0]} … {config['k_range'][1]}, {config['n_rounds']} rounds of k-means "
        f"(best of {config['n_init']} k-means++ replicates), DB index `{config['db_index']}`, "
        f"selection `{config['k_selection']}`; K_best = {categories['k_best_labels']['k_best']}; the experiment uses "
        f"K = {categories['k']} ({categories['k_source']}; trials per category {categories['sizes']}).", "",
        "| K | " + " | ".join(str(k) for k in categories["k_values"]) + " |",
        "|---|" + "---|" * len(categories["k_values"]),
        *(f"| rounds won, {variant} | " + " | ".join(str(c) for c in counts) + " |"
          for variant, counts in categories["winner_counts"].items()),
        "", f"| category | trials | displaced > {config['goal_displacement_m']:g} m from offsets [cm] | tool-poses "
        "(trials) |", "|---|---|---|---|",
        *(f"| {i} | {size} | {moving_offsets(prototype, config['offsets_cm'], config['goal_displacement_m'])} | "
          + ", ".join(f"{name} ({count})" for name, count in members.items()) + " |"
          for i, (size, prototype, members) in enumerate(zip(categories["sizes"], categories["prototypes_m"],
                                                             categories["members"], strict=True))),
        "", "## Folds", "",
        "| split | fold | held out | train / test | accuracy | rMSE [m] | SVM C, γ |", "|---|---|---|---|---|---|---|",
    ]
    for key, folds in results["folds"].items():
        for fold in folds:
            svm = f"{fold['svm']['C']:g}, {fold['svm']['gamma']:g}" if fold["svm"] else "constant"
            svm += f" (grid edge: {', '.join(fold['svm_edge'])})" if fold["svm_edge"] else ""
            held_out = ", ".join(fold["held_out"] or []) or "—"
            lines.append(f"| {key} | {fold['name']} | {held_out} | {fold['n_train']} / {fold['n_test']} "
                         f"| {fold['accuracy']:.3f} | {fold['rmse']:.4f} | {svm} |")
    provenance = results["provenance"]
    lines += [
        "", "## Figures", "",
        *(f"![{key}]({path})\n" for key, path in figures_.items()),
        "## Provenance", "",
        f"- table sha256 `{provenance['table']['sha256']}` ({provenance['table']['rows']} rows)",
        *(f"- split `{s['name']}`, {s['source']}" for s in provenance["splits"].values()),
        f"- seed {config['seed']}, quick {config['quick']}; parameters in `results.json` → `config`", "",
    ]
    return "\n".join(lines)
