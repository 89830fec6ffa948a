"""The closed loop: a model learned from a published dataset chooses the action of new trials, the simulator
performs it, and the report shows what happened beside the paper's numbers (mar2015: paper §III-C, Table II).

The loop is generic; a protocol takes part by declaring two companion modules, found through
``afford_data.registry.companion(protocol, part, "online")``:

- ``recorder/<p>_online.py``: ``plan(table, *, seed, quick, rig, trials) -> OnlinePlan``, the new sessions to
  record for the dataset ``table`` (their ``record_session`` options; ``rig`` is the dataset's recorder config,
  ``trials`` the new trials per situation, None for the protocol's default) and the trial that performs each
  chosen action;
- ``learners/<p>_online.py``: ``fit(*, dataset, quick, seed, **options)`` (the model acting online),
  ``choose(model, table) -> list[dict]`` (per row of the new trials: its ``"action"`` and what the report
  shows of the choice), ``results(model, choices, outcomes, *, plan, table, failures) -> {"metrics",
  "online"}``, ``TITLES`` {online metric: title}, and for the report ``SECTION`` (its heading),
  ``section(online) -> str`` and ``write_figures(report, online)``.

Like ``afford_data.pipeline`` this module chains recorder, converters and learners, through
``afford_data.registry`` and lazily.
"""

from __future__ import annotations

import json
import re
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from pathlib import Path
from types import ModuleType
from typing import Any

from afford_data import registry
from afford_data.errors import InputError

TABLE_FILE, RECORDINGS_DIR = "online.parquet", "recordings"
ASPECT = "online"


@dataclass(frozen=True)
class OnlinePlan:
    """What a protocol's recorder plans for its online experiment."""

    sessions: dict[str, dict[str, Any]]
    """Session directory name under ``out/recordings`` → its ``record_session`` options (``seed`` among them)."""
    perform: Callable[[Any, list[Any]], list[dict[str, Any]]]
    """(the new trials' feature table, one chosen action per row) → per row, what performing it did."""
    details: dict[str, Any]
    """What the report keeps of the plan (JSON-able)."""


def has_online_experiment(protocol: str) -> bool:
    """Whether ``protocol`` declares both halves of a closed loop."""
    return all(registry.companion(protocol, part, ASPECT) is not None for part in ("recorder", "learners"))


def online_metrics(protocol: str) -> set[str]:
    """The names of the metrics ``protocol``'s online experiment adds to a report (none without one)."""
    chooser = registry.companion(protocol, "learners", ASPECT)
    return set(chooser.TITLES) if chooser else set()


def run_online_experiment(protocol: str, dataset: Path, out: Path, *, trials: int | None = None, seed: int = 0,
                          quick: bool = False, rig: Mapping[str, Any] | None = None, workers: int = 1,
                          executor: str = "local", address: str | None = None, **model_options: Any) -> dict[str, Any]:
    """The online experiment of ``protocol`` on its published ``dataset``; recordings and table under ``out``.

    ``trials`` new trials per situation (None: the protocol's default; ``quick`` selects fewer, the quick
    model budget and, without ``rig``, the quick rig); ``rig`` is the recorder config the dataset was
    recorded with (a ``session.json``'s ``config``), repeated by the new trials; ``model_options`` go to
    the learner's ``fit`` (mar2015: ``categories``). One pool of workers records every new session, the
    converter reads them along the real perception path (a trial that does not convert is listed under
    ``failures`` and gets no action). Returns ``{"metrics": {name: {"mean", "std", "paper", "folds"}},
    "online": {...}}``, JSON-able; the same inputs and seed give the same result.
    """
    from afford_data.progress import labelled
    from afford_data.tables import read_table
    from recorder.session import recording_executor

    performer, chooser = _halves(protocol)
    recorder, converter = registry.module(protocol, "recorder"), registry.module(protocol, "converters")
    dataset, out = Path(dataset), Path(out)
    plan = performer.plan(read_table(dataset / "features.parquet"), seed=seed, quick=quick, rig=rig, trials=trials)
    model = chooser.fit(dataset=dataset, quick=quick, seed=seed, **model_options)
    with recording_executor(executor, workers, address) as pool:  # one pool (and its start-up) for all
        sessions = []
        for name, options in plan.sessions.items():
            with labelled(name):  # each session's progress names its situation
                sessions.append(recorder.record_session(out / RECORDINGS_DIR / name, workers=workers,
                                                        executor=executor, address=address, quick=quick,
                                                        pool=pool, **options))
    summary = converter.convert(sessions, out / TABLE_FILE, workers=workers, executor=executor, address=address,
                                allow_failures=True)
    table = read_table(out / TABLE_FILE)
    choices = chooser.choose(model, table)
    outcomes = plan.perform(table, [choice["action"] for choice in choices])
    return chooser.results(model, choices, outcomes, plan=plan.details,
                           table={"sha256": table.sha256, "rows": len(table)},
                           failures=[{"source": f.source, "reason": f.reason} for f in summary.failures])


def add_to_report(protocol: str, report: Path, online: Mapping[str, Any]) -> None:
    """Merge ``online`` (from :func:`run_online_experiment`) into the ``learn`` report at ``report``:
    its metrics into ``results.json`` → ``metrics`` (and the rest as ``online``), the protocol's section in
    ``results.md`` (replacing an earlier one) and its figures."""
    from afford_data.provenance import write_atomic

    chooser = _halves(protocol)[1]
    report = Path(report)
    try:
        results = json.loads((report / "results.json").read_text())
        markdown = (report / "results.md").read_text()
    except (OSError, json.JSONDecodeError) as error:
        raise InputError(f"{report}: not a readable learn report ({error})") from None
    results["metrics"].update(online["metrics"])
    results["online"] = online["online"]
    chooser.write_figures(report, online)
    write_atomic(report / "results.json", (json.dumps(results, indent=2, allow_nan=False) + "\n").encode())
    kept = re.split(f"^{re.escape(chooser.SECTION)}$", markdown, maxsplit=1, flags=re.MULTILINE)[0].rstrip("\n")
    write_atomic(report / "results.md", (kept + "\n\n" + chooser.section(online) + "\n").encode())


def _halves(protocol: str) -> tuple[ModuleType, ModuleType]:
    """The recorder's and the learner's online modules of ``protocol``; InputError when it has no closed loop."""
    performer, chooser = (registry.companion(protocol, part, ASPECT) for part in ("recorder", "learners"))
    if performer is None or chooser is None:
        raise InputError(f"protocol {protocol!r} has no online experiment (recorder/{protocol}_{ASPECT}.py and "
                         f"learners/{protocol}_{ASPECT}.py)")
    return performer, chooser
