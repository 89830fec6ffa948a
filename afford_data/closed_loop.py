"""The closed loop of mar2015 (paper §III-C, Table II): the learned model chooses each pull, the simulator
performs it.

:func:`run_online_experiment` fits the model on every trial of a published dataset
(``learners.mar2015.fit_final_model``), records ``trials_per_pose`` new trials of each of the dataset's
tool-poses (session seeds of their own, so new view poses, cube placements and hand-overs; the dataset's
rig: image size, pull speed, grasp turn, tracker noise, render preset and image codec) on one pool of
workers, and converts them along the real perception path. For each new trial the model predicts the
category from the 75 tool features and picks the approach offset whose prototype effect is largest;
``recorder.mar2015.perform_pull`` performs that pull with the trial's seed and returns the cube's
displacement. :func:`add_to_report` writes the metrics into a ``learn`` report: ``goal_accuracy`` (share of
pulls that displace the cube by more than 5 cm) and ``mean_abs_error`` (mean |prototype effect at the chosen
offset − measured displacement|), each pooled over all pulls with the tool-poses as folds.

Like ``afford_data.pipeline`` this module chains recorder, converters and learners, through
``afford_data.registry`` and lazily.
"""

from __future__ import annotations

import json
import re
import zlib
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from afford_data import registry
from afford_data.errors import InputError

PROTOCOL = "mar2015"
GOAL_DISPLACEMENT_M = 0.05
"""Paper §III-C: the cube counts as displaced when it moved more than 5 cm."""
PAPER = {"goal_accuracy": 0.8651, "mean_abs_error": 0.064}
"""Table II, simulation."""
TITLES = {"goal_accuracy": "Online: cube displaced > 5 cm (goal accuracy)",
          "mean_abs_error": "Online: mean absolute error, predicted − measured displacement [m]"}
TRIALS_PER_POSE, QUICK_TRIALS_PER_POSE = 6, 2
ONLINE_STREAM = 1
"""Tag of the online sessions' seed stream, ``SeedSequence([seed, ONLINE_STREAM, crc32(tool_pose)])``."""
TABLE_FILE, RECORDINGS_DIR = "online.parquet", "recordings"
FIGURE = "figures/online_predicted_vs_measured.png"
SECTION = "## Online experiment (paper §III-C, Table II)"


def session_seed(seed: int, tool_pose: str) -> int:
    """The session seed of ``tool_pose``'s online trials: a stream of ``seed`` apart from the dataset's."""
    entropy = [seed, ONLINE_STREAM, zlib.crc32(tool_pose.encode())]
    return int(np.random.SeedSequence(entropy).generate_state(1)[0])


def run_online_experiment(dataset: Path, out: Path, *, trials_per_pose: int | None = None, seed: int = 0,
                          quick: bool = False, rig: Mapping[str, Any] | None = None, workers: int = 1,
                          executor: str = "local", address: str | None = None,
                          categories: int | None = None) -> dict[str, Any]:
    """The online experiment on the published mar2015 ``dataset``; recordings and table under ``out``.

    ``trials_per_pose`` defaults to 6 (the paper's), 2 with ``quick`` (which also selects the quick model
    budget and, without ``rig``, the quick rig). ``rig`` is the recorder config the dataset was recorded with
    (a ``session.json``'s ``config``): its image size, pull speed, noises, render preset and image codec are
    used again. ``categories``
    fixes the model's number of categories as ``learn``'s option does. Returns
    ``{"metrics": {name: {"mean", "std", "paper", "folds"}}, "online": {...}}`` (JSON-able; the same inputs
    and seed give the same result); trials whose tool view does not convert are listed under ``failures``.
    """
    from afford_data.progress import labelled
    from afford_data.tables import read_table
    from recorder.session import recording_executor

    recorder = registry.module(PROTOCOL, "recorder")
    converter = registry.module(PROTOCOL, "converters")
    learner = registry.module(PROTOCOL, "learners")
    n_trials = trials_per_pose if trials_per_pose is not None else QUICK_TRIALS_PER_POSE if quick else TRIALS_PER_POSE
    if n_trials < 1:
        raise InputError(f"trials per tool-pose must be at least 1, got {n_trials}")
    dataset, out = Path(dataset), Path(out)
    model = learner.fit_final_model(dataset=dataset, quick=quick, seed=seed, categories=categories)
    tool_poses = _tool_poses(read_table(dataset / "features.parquet"))
    rig_options = {} if rig is None else _rig_options(recorder, rig)
    config = recorder.make_config(quick=quick, trials_per_pose=n_trials, **rig_options)
    seeds = {f"{tool}/{pose}": session_seed(seed, f"{tool}/{pose}") for tool, pose in tool_poses}
    with recording_executor(executor, workers, address) as pool:  # one pool (and its start-up) for all
        sessions = []
        for tool, pose in tool_poses:
            with labelled(f"{tool}-{pose}"):  # each session's progress names its tool-pose
                sessions.append(recorder.record_session(
                    out / RECORDINGS_DIR / f"{tool}-{pose}", seed=seeds[f"{tool}/{pose}"], workers=workers,
                    executor=executor, address=address, quick=quick, tools=tool, poses=pose,
                    trials_per_pose=n_trials, pool=pool, **rig_options))
    summary = converter.convert(sessions, out / TABLE_FILE, workers=workers, executor=executor, address=address,
                                allow_failures=True)
    table = read_table(out / TABLE_FILE)
    trials = _act(model, table, recorder, learner, config)
    per_pose = _per_tool_pose(trials, list(seeds))
    return {
        "metrics": _metrics(trials, per_pose),
        "online": {
            "trials_per_pose": n_trials, "goal_displacement_m": GOAL_DISPLACEMENT_M,
            "rig": {"resolution": list(config.resolution), "pull_speed": config.pull_speed,
                    "grasp_turn_deg": config.grasp_turn_deg, "tracker_noise": config.tracker_noise,
                    "render": config.render, "image_codec": config.image_codec},
            "session_seeds": seeds, "k_best": int(model.prototypes_.shape[0]),
            "prototypes_m": model.prototypes_.round(12).tolist(),
            "svm": {key: float(value) for key, value in model.classifier_.best_params_.items()},
            "model_trials": len(model.categories_), "table": {"sha256": table.sha256, "rows": len(table)},
            "failures": [{"source": f.source, "reason": f.reason} for f in summary.failures],
            "per_tool_pose": per_pose, "trials": trials,
            "std": "population (ddof=0) over tool-poses; mean pooled over all pulls",
            "seeds": f"session seed per tool-pose SeedSequence([seed, {ONLINE_STREAM}, crc32(tool_pose)]), "
                     "trial seeds as recorded",
        },
    }


def add_to_report(report: Path, online: Mapping[str, Any]) -> None:
    """Merge ``online`` (from :func:`run_online_experiment`) into the ``learn`` report at ``report``:
    its metrics into ``results.json`` → ``metrics`` (and the rest as ``online``), a section in
    ``results.md`` (replacing an earlier one) and the predicted-against-measured figure."""
    from afford_data.provenance import write_atomic

    report = Path(report)
    try:
        results = json.loads((report / "results.json").read_text())
        markdown = (report / "results.md").read_text()
    except (OSError, json.JSONDecodeError) as error:
        raise InputError(f"{report}: not a readable learn report ({error})") from None
    results["metrics"].update(online["metrics"])
    results["online"] = online["online"]
    _figure(report / FIGURE, online["online"]["trials"])
    write_atomic(report / "results.json", (json.dumps(results, indent=2, allow_nan=False) + "\n").encode())
    kept = re.split(f"^{re.escape(SECTION)}$", markdown, maxsplit=1, flags=re.MULTILINE)[0].rstrip("\n")
    write_atomic(report / "results.md", (kept + "\n\n" + _section(online) + "\n").encode())


def _rig_options(recorder: Any, rig: Mapping[str, Any]) -> dict[str, Any]:
    """The recorder options that repeat the rig of a recorded session ``config`` (a noise that a session
    from before its option does not name is the value it was recorded with: the option's old default)."""
    config = recorder.Config.from_json(dict(rig))
    return {"resolution": config.resolution, "pull_speed": config.pull_speed,
            "grasp_turn": config.grasp_turn_deg, "tracker_noise": config.tracker_noise,
            "render": config.render, "image_codec": config.image_codec, "tool_set": config.tool_set}


def _act(model: Any, table: Any, recorder: Any, learner: Any, config: Any) -> list[dict[str, Any]]:
    """Per row of the online ``table``: predict the category, pull from the offset of the largest prototype
    effect in the simulator (with the trial's seed), and what happened."""
    X = table.view("tool")
    categories, actions = model.predict_category(X), model.select_action(X)
    recorded = model.category_of_effect(learner.cap_effects(table.view("effect")))
    columns = {name: table.column(name).tolist() for name in ("sample_id", "tool", "pose", "seed")}
    trials = []
    for i, sample_id in enumerate(columns["sample_id"]):
        tool, pose, seed = columns["tool"][i], columns["pose"][i], int(columns["seed"][i])
        offset = recorder.OFFSETS_M[actions[i]]
        measured = recorder.perform_pull(tool, pose, offset, seed, config=config)
        trials.append({"sample_id": sample_id, "tool_pose": f"{tool}/{pose}", "seed": seed,
                       "category": int(categories[i]), "recorded_category": int(recorded[i]), "offset_m": offset,
                       "predicted_m": float(model.prototypes_[categories[i], actions[i]]),
                       "measured_m": measured, "goal": measured > GOAL_DISPLACEMENT_M})
    return trials


def _tool_poses(table: Any) -> list[tuple[str, str]]:
    """The table's (tool, pose) pairs in order of first appearance."""
    pairs = zip(table.column("tool").tolist(), table.column("pose").tolist(), strict=True)
    return list(dict.fromkeys(pairs))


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


def _section(online: Mapping[str, Any]) -> str:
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
