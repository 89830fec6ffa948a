"""The learner's half of hermans2011's closed loop, the clean-up task (paper §I and §VI: "classification online to
inform behavior selection for performing a cleanup task of placing objects within a specified region of the
floor"; the loop is ``afford_data.closed_loop``, the task's physics ``recorder.hermans2011_online``).

The model acting online is fitted on every picture of the published dataset, as one ``learn`` fold whose test
rows are the new pictures: texton and SIFT vocabularies on the dataset's pictures only, then the attribute method
(:class:`learners.hermans2011.AttributeAffordanceClassifier`, SVMs: the paper's method) and, beside it, direct
perception (:class:`learners.hermans2011.DirectPerceptionClassifier`). From one picture's predicted affordances
the robot picks its clean-up behaviour by :func:`pick`: the first of carry, push, drag and shove whose affordance
(carryable, pushable, dragable, rollable) is predicted present; push when none is. The paper's classifiers keep
no probabilities, so each prediction is present or absent, and a fixed order of preference decides between the
present ones: the behaviours that put the object down where the robot stops come first, and of those the one
that holds it clear of the floor (carry: neither the floor's friction nor the object's rolling decides where it
ends) before the one that slides it (push) and the one that needs the longer approach from the far side
(drag); shove last, as where a shoved object comes to rest is up to its rolling. Push is the fallback: it needs
no grasp (a grasp on an object predicted not graspable does not move it at all) and it is the affordance most
objects have (the paper's Fig. 4). So the choice depends on the prediction: a wrongly predicted carryable
costs a failed carry where a push would have worked.

Every clean-up behaviour is performed on every picture's object, so the report shows, from one run, the
success rate of the attribute method's choice, of direct perception's, of the same rule on the TRUE affordances
(what the new behaviour attempts found: the best a perfect classifier can do with this rule), of a random
behaviour (its expectation: the mean over the four behaviours of their success, not a sample) and of the oracle
(some behaviour succeeds), and beside them each behaviour's own rate (always choosing the best of them needs no
perception: the choice is worth what it gains over that). The paper reports no number for the task, so there is
none to compare with.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from afford_data.errors import InputError
from afford_data.schemas import HERMANS2011_BEHAVIOURS, HERMANS2011_CLEANUP
from learners.hermans2011 import (
    AFFORDANCES,
    AttributeAffordanceClassifier,
    DirectPerceptionClassifier,
    fold_features,
    picture_descriptors,
    table_arrays,
)
from learners.hermans2011_vision import pictures

__all__ = ["CHOOSERS", "FIGURE", "SECTION", "TITLES", "CleanupModel", "choose", "fit", "pick", "results",
           "section", "write_figures"]

PREFERENCE = HERMANS2011_CLEANUP
"""The clean-up behaviours in the order :func:`pick` prefers them (module docstring)."""
FALLBACK = "push"
"""The behaviour :func:`pick` takes when no clean-up affordance is present."""
AFFORDANCE_OF = {behaviour: HERMANS2011_BEHAVIOURS[behaviour] for behaviour in PREFERENCE}
"""The affordance that says each clean-up behaviour can work."""
CHOOSERS = {"attribute": "Attribute (predicted attributes → affordances)", "dp": "Direct perception",
            "true": "True affordances (the same rule)", "random": "Random behaviour (expected)",
            "oracle": "Oracle (best behaviour known)"}
"""Who chooses the behaviour, in the report's order; each has the metric ``cleanup_<name>``."""
TITLES = {f"cleanup_{name}": f"Online clean-up success: {title}" for name, title in CHOOSERS.items()}
FIGURE = "figures/online_cleanup_success.png"
SECTION = "## Online clean-up task (paper §I, §VI)"


@dataclass(frozen=True)
class CleanupModel:
    """The published dataset as the online model's training rows: its arrays and its pictures' descriptors
    (bounded as ``learn``'s), and the seed of the fold that fits on them in :func:`choose`."""

    data: dict[str, Any]
    seed: int
    rows: int


def fit(*, dataset: Path, quick: bool = False, seed: int = 0, cache: Path | None = None) -> CleanupModel:
    """The online model's training data: every picture of the dataset ``dataset`` (its ``features.parquet``,
    a converted images table); ``quick`` changes nothing (the dataset is as small as it was recorded);
    ``cache``: a descriptor cache directory to read the pictures' descriptors from (a ``learn`` run's
    ``descriptors/``; None: extracted again)."""
    from afford_data.tables import read_table

    table = read_table(Path(dataset) / "features.parquet")
    data = table_arrays(table)
    if "colour" not in data:
        raise InputError(f"{dataset}: the online clean-up needs the dataset's pictures (a converted images "
                         "table), not stored histograms")
    return CleanupModel(data={**data, "descriptors": picture_descriptors(pictures(table), cache)}, seed=seed,
                        rows=len(table))


def choose(model: CleanupModel, table: Any) -> list[dict[str, Any]]:
    """Per row (picture) of the online ``table``: the attribute method's predicted affordances and its choice
    (``action``), direct perception's, and the choice from the row's true affordances, each by :func:`pick`."""
    new = table_arrays(table)
    train = np.arange(model.rows)
    data = {"descriptors": [*model.data["descriptors"], *picture_descriptors(pictures(table), None)],
            "colour": np.vstack([model.data["colour"], new["colour"]])}
    X = fold_features(data, train, model.seed)["X"]  # vocabularies on the dataset's pictures only
    seeds = np.random.SeedSequence([model.seed, 2]).generate_state(2)
    Y, A = model.data["Y"], model.data["A"]
    attribute = AttributeAffordanceClassifier(random_state=int(seeds[0])).fit(X[train], Y, A)
    dp = DirectPerceptionClassifier(random_state=int(seeds[1])).fit(X[train], Y)
    test = X[model.rows:]
    predicted = {"attribute": attribute.predict(test), "dp": dp.predict(test), "true": new["Y"]}
    rows = zip(table.column("sample_id").tolist(), table.column("instance").tolist(), new["categories"].tolist(),
               strict=True)
    choices = []
    for i, (sample_id, instance, category) in enumerate(rows):
        affordances = {who: _named(values[i]) for who, values in predicted.items()}
        picks = {who: pick(present) for who, present in affordances.items()}
        choices.append({"sample_id": sample_id, "instance": instance, "category": category,
                        "action": picks["attribute"], "picks": picks, "affordances": affordances})
    return choices


def pick(affordances: Mapping[str, bool]) -> str:
    """The clean-up behaviour for an object with these (predicted or true) ``affordances``: the first of
    :data:`PREFERENCE` whose affordance is present, :data:`FALLBACK` when none is (module docstring)."""
    return next((b for b in PREFERENCE if affordances[AFFORDANCE_OF[b]]), FALLBACK)


def results(model: CleanupModel, choices: list[dict[str, Any]], outcomes: list[dict[str, Any]], *,
            plan: Mapping[str, Any], table: dict[str, Any], failures: list[dict[str, str]]) -> dict[str, Any]:
    """The metrics and the ``online`` record: ``choices`` (from :func:`choose`), their ``outcomes`` (every
    clean-up behaviour's, ``recorder.hermans2011_online.perform``), the plan's ``details``, the new table."""
    pictures = []
    for choice, outcome in zip(choices, outcomes, strict=True):
        success = outcome["success"]
        scores = {who: float(success[choice["picks"][who]]) for who in ("attribute", "dp", "true")}
        scores |= {"random": float(np.mean([success[b] for b in PREFERENCE])), "oracle": float(any(success.values()))}
        pictures.append({"sample_id": choice["sample_id"], "instance": choice["instance"],
                         "category": choice["category"], "approach_deg": outcome["approach_deg"],
                         "picks": choice["picks"], "affordances": choice["affordances"], "success": success,
                         "scores": scores, "measures": outcome["measures"]})
    per_category = _per_category(pictures)
    per_behaviour = {b: float(np.mean([p["success"][b] for p in pictures])) for b in PREFERENCE}
    return {
        "metrics": {f"cleanup_{who}": {"mean": float(np.mean([p["scores"][who] for p in pictures])),
                                       "std": float(np.std([row[who] for row in per_category])), "paper": None,
                                       "folds": [row[who] for row in per_category]} for who in CHOOSERS},
        "online": {
            "views_per_instance": plan["views_per_instance"], "rig": plan["rig"], "region": plan["region"],
            "behaviours": plan["behaviours"], "preference": list(PREFERENCE), "fallback": FALLBACK,
            "session_seeds": plan["session_seeds"],
            "model_pictures": model.rows, "table": table, "failures": failures, "per_behaviour": per_behaviour,
            "per_category": per_category,
            "pictures": pictures, "seeds": plan["seeds"],
            "std": "population (ddof=0) over categories; mean pooled over all pictures",
        },
    }


def section(online: Mapping[str, Any]) -> str:
    """The results.md section: the task, the success rates, per category, then per picture what was chosen."""
    metrics, details = online["metrics"], online["online"]
    region = details["region"]
    lines = [
        SECTION, "",
        "The paper's motivating task (§I) and its online use of the classifiers (§VI): the robot looks at each new "
        "object once, predicts its affordances and picks the behaviour that should move it into a target region; "
        "the paper gives no success rate for it. Here: one new picture of each of the dataset's instances "
        f"({details['views_per_instance']} a instance, session seeds of their own), converted along the "
        f"perception path; the model fitted on all {details['model_pictures']} pictures of the dataset; the region "
        f"is the floor from {region['distance_m']:g} to {region['distance_m'] + region['depth_m']:g} m ahead of the "
        f"object's centre, {2 * region['half_width_m']:g} m wide; a clean-up succeeds if the object ends in it "
        "upright and the robot did not tip. Choice: the first of " + ", ".join(
            f"{b} ({details['behaviours'][b]})" for b in details["preference"]) + " whose affordance is predicted "
        f"present, {details['fallback']} when none is. Every behaviour is performed on every object, so "
        "random is its exact expectation and the oracle the share of objects some behaviour cleans up. Mean over "
        "all pictures ± std (population) over categories.", "",
        "| chooser | success |", "|---|---|",
        *(f"| {CHOOSERS[name.removeprefix('cleanup_')]} (`{name}`) | {100 * m['mean']:.1f} % ± {100 * m['std']:.1f} % |"
          for name, m in metrics.items()),
        "", "Each behaviour alone, performed on every object (the best of them is what always choosing it "
        "would do, without looking): " + ", ".join(f"{b} {100 * rate:.0f} %" for b, rate in
                                                   details["per_behaviour"].items()) + ".",
        "", "Per category (success rate):", "",
        "| category | pictures | " + " | ".join(CHOOSERS) + " |", "|---|---|" + "---|" * len(CHOOSERS),
        *(f"| {row['category']} | {row['n']} | " + " | ".join(f"{100 * row[who]:.0f} %" for who in CHOOSERS) + " |"
          for row in details["per_category"]),
        "", "Per picture: the behaviour each chooser picked (✓ it cleaned up, ✗ it did not), and which behaviours "
        "would have.", "",
        "| picture | approach | attribute | DP | true | behaviours that succeed |", "|---|---|---|---|---|---|",
    ]
    for p in details["pictures"]:
        marks = [f"{p['picks'][who]} {'✓' if p['success'][p['picks'][who]] else '✗'}" for who in ("attribute", "dp",
                                                                                                      "true")]
        working = ", ".join(b for b in details["preference"] if p["success"][b]) or "none"
        lines.append(f"| {p['instance']} | {p['approach_deg']:g}° | " + " | ".join(marks) + f" | {working} |")
    if details["failures"]:
        lines += ["", "Not converted (no clean-up): " + "; ".join(f"{f['source']}: {f['reason']}"
                                                                  for f in details["failures"])]
    lines += ["", f"![online clean-up]({FIGURE})"]
    return "\n".join(lines)


def write_figures(report: Path, online: Mapping[str, Any]) -> None:
    """The per-category success bar chart of ``online`` under the ``report`` directory."""
    _figure(Path(report) / FIGURE, online["online"]["per_category"], online["metrics"])


def _named(values: Sequence[int]) -> dict[str, bool]:
    return {name: bool(value) for name, value in zip(AFFORDANCES, values, strict=True)}


def _per_category(pictures: list[dict[str, Any]]) -> list[dict[str, Any]]:
    rows = []
    for category in dict.fromkeys(sorted(p["category"] for p in pictures)):
        mine = [p for p in pictures if p["category"] == category]
        rows.append({"category": category, "n": len(mine),
                     **{who: float(np.mean([p["scores"][who] for p in mine])) for who in CHOOSERS}})
    return rows


def _figure(path: Path, per_category: list[dict[str, Any]], metrics: Mapping[str, Any]) -> None:
    """Success rate per category and over all pictures, one bar per chooser."""
    from matplotlib.figure import Figure

    path.parent.mkdir(parents=True, exist_ok=True)
    groups = [*(row["category"] for row in per_category), "all"]
    values = {who: [*(row[who] for row in per_category), metrics[f"cleanup_{who}"]["mean"]] for who in CHOOSERS}
    fig = Figure(figsize=(max(6.0, 1.1 * len(groups) + 2.0), 4.2))
    ax = fig.add_subplot()
    width = 0.8 / len(CHOOSERS)
    for k, (who, title) in enumerate(CHOOSERS.items()):
        ax.bar(np.arange(len(groups)) + (k - (len(CHOOSERS) - 1) / 2) * width, values[who], width, label=title,
               color=f"C{k}")
    ax.set_xticks(np.arange(len(groups)), groups)
    ax.set(ylim=(0, 1.05), ylabel="clean-up success rate", title="Online clean-up: the behaviour each chooser picked")
    ax.legend(frameon=False, fontsize=7, loc="upper left", bbox_to_anchor=(1.02, 1.0))
    fig.savefig(path, dpi=120, bbox_inches="tight")
