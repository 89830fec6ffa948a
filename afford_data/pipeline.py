"""The pipeline layer: what chains recorder, converters and learners, and what the CLI dispatches on paths.

This is the one module that reaches all three parts (through ``afford_data.registry``), so the parts
themselves never import each other. Each function imports the modules it uses, so that ``afford info
TRIAL.mcap`` loads no Parquet or scikit-learn machinery and ``afford doctor TABLE`` no bag readers.
"""

from __future__ import annotations

import json
from inspect import signature
from pathlib import Path
from types import ModuleType
from typing import Any

from afford_data import registry
from afford_data.checks import Check
from afford_data.errors import AffordError, InputError

SESSION_FILE = "session.json"
DATASET_TABLE = "features.parquet"


def publish(table_path: Path, protocol: str, version: str, *, datasets_root: Path | None = None,
            commands: list[str] | None = None) -> Path:
    """Publish ``table_path`` as ``<datasets_root>/<protocol>/<version>`` with the protocol's splits."""
    from afford_data import datasets, tables

    learner = _splitting_learner(protocol)
    table = tables.read_table(table_path)
    learner.check_table(table)  # what learn refuses is never published
    splits = learner.published_splits(table)
    commands = list(commands or [])
    if not commands or not commands[-1].startswith("afford publish"):
        commands.append(f"afford publish {table_path} --protocol {protocol} --version {version}")
    card = {"commands": commands}
    return datasets.publish(table_path, protocol, version, datasets_root or datasets.PUBLISH_ROOT, splits, card)


def _splitting_learner(protocol: str) -> ModuleType:
    """The learners module of ``protocol``; InputError when it declares no ``published_splits``."""
    learner = registry.module(protocol, "learners")
    if not hasattr(learner, "published_splits"):
        raise InputError(f"protocol {protocol!r} has no published splits defined; "
                         f"protocols with splits: {', '.join(registry.declaring('learners', 'published_splits'))}")
    return learner


def learn(protocol: str, out: Path, *, dataset: Path | None = None, table: Path | None = None,
          quick: bool = False, seed: int = 0, **options: Any) -> dict[str, Any]:
    """Run ``protocol``'s experiment; by default on its latest published dataset version. ``options`` are
    the protocol learner's own keyword arguments (None: its default), refused when its ``learn`` has no such
    parameter: ``categories`` fixes mar2015's number of affordance categories; ``workers`` is ridge2013's and
    hermans2011's, ``phase_shift`` and ``class_discovery`` ridge2013's. A published ``dataset`` is used only
    when its files have the sha256s its data card lists (an edited split manifest is refused)."""
    from afford_data import datasets, progress

    module = registry.module(protocol, "learners")
    accepted = signature(module.learn).parameters
    chosen = {name: value for name, value in options.items() if value is not None}
    for name in chosen:
        if name not in accepted:
            users = [other for other in registry.available("learners")
                     if other != protocol and _learner_takes(other, name)]
            raise InputError(f"{protocol} learn has no --{name.replace('_', '-')}"
                             + (f"; it is for {', '.join(users)}" if users else ""))
    if chosen.get("categories", 2) < 2:
        raise InputError(f"--categories must be at least 2, got {chosen['categories']}")
    if chosen.get("workers", 1) < 1:
        raise InputError(f"--workers must be at least 1, got {chosen['workers']}")
    if dataset is None and table is None:
        published = datasets.versions(protocol)
        if not published:
            raise InputError(f"no published dataset of {protocol} under {datasets.default_root()}; pass "
                             f"--dataset or --table, or run `afford reproduce {protocol}`")
        dataset = datasets.default_root() / protocol / published[-1]
    if dataset is not None:
        datasets.verify_published(dataset)
    with progress.reporting():  # the learners' folds, discovery and grid search, on stderr
        return module.learn(Path(out), dataset=dataset, table=table, quick=quick, seed=seed, **chosen)


def _learner_takes(protocol: str, name: str) -> bool:
    """Whether ``protocol``'s learner's ``learn`` takes ``name``."""
    return name in signature(registry.module(protocol, "learners").learn).parameters


def reproduce(protocol: str, out: Path, *, quick: bool = False, seed: int = 0, workers: int = 1,
              executor: str = "local", address: str | None = None) -> Path:
    """Record → convert → publish → learn from nothing, under ``out``; returns the report's path.

    A protocol whose table comes from several sessions declares them in its recorder
    (``REPRODUCTION_SESSIONS``: name → options; hermans2011's viewing and behaviour sessions), each recorded under
    ``out/recordings/<protocol>-<name>`` and all converted together. A protocol with an online experiment
    (mar2015's, paper §III-C) ends the report with it (``afford_data.closed_loop``), its recordings under
    ``out/online``.
    """
    from afford_data import closed_loop

    out = Path(out)
    recorder = registry.module(protocol, "recorder")
    converter = registry.module(protocol, "converters")
    _splitting_learner(protocol)  # before the recording, not after it
    quick_options = getattr(recorder, "QUICK_REPRODUCTION", {}) if quick else {}
    sessions, commands = [], []
    for name, session_options in getattr(recorder, "REPRODUCTION_SESSIONS", {"": {}}).items():
        options = {**quick_options, **session_options}
        session = recorder.record_session(out / "recordings" / "-".join(filter(None, (protocol, name))), seed=seed,
                                          workers=workers, executor=executor, address=address, quick=quick,
                                          **options)
        sessions.append(session)
        commands.append(f"afford record {protocol} --out {session} --seed {seed}{_flags(quick, options)}")
    table_path = out / f"{protocol}.parquet"
    converter.convert(sessions, table_path, workers=workers, executor=executor, address=address)
    commands += [
        f"afford convert {' '.join(map(str, sessions))} --protocol {protocol} --out {table_path}",
        f"afford publish {table_path} --protocol {protocol} --version v1 --datasets {out / 'datasets'}",
    ]
    dataset = publish(table_path, protocol, "v1", datasets_root=out / "datasets", commands=commands)
    report = out / "report"
    learn(protocol, report, dataset=dataset, quick=quick, seed=seed)
    if closed_loop.has_online_experiment(protocol):
        online = closed_loop.run_online_experiment(protocol, dataset, out / "online", seed=seed, quick=quick,
                                                   rig=_read_session(sessions[0])["config"], workers=workers,
                                                   executor=executor, address=address)
        closed_loop.add_to_report(protocol, report, online)
    return report / "results.md"


def _flags(quick: bool, options: dict[str, Any]) -> str:
    """The command-line flags of ``afford record`` that give ``options`` (``True``: the bare flag)."""
    flags = [" --quick"] if quick else []
    for key, value in options.items():
        flag = f" --{key.replace('_', '-')}"
        flags.append(flag if value is True else f"{flag} {value}")
    return "".join(flags)


def format_metrics(results: dict[str, Any]) -> str:
    """The metrics of a results dict as aligned lines, ours (mean ± std) beside the paper's: first what a
    ``--quick`` run measured, online metrics (the closed loop's) marked as such, counts as integers."""
    from afford_data.closed_loop import online_metrics

    online = online_metrics(results["protocol"]) if "online" in results else set()
    lines = [results["note"]] if "note" in results else []
    for name, metric in results.get("metrics", {}).items():
        paper = metric.get("paper")
        paper_text = "—" if paper is None else f"{paper:.4g}"
        label = f"{name} (online)" if name in online else name
        folds = metric.get("folds") or [metric["mean"]]
        if all(isinstance(value, int) and not isinstance(value, bool) for value in folds):  # a count: k_best
            ours = f"{round(metric['mean']):<15d}"
        else:
            ours = f"{metric['mean']:.4f} ± {metric.get('std', 0.0):.4f}"
        lines.append(f"{label:<28} {ours}   paper {paper_text}")
    return "\n".join(lines)


# --- info and doctor ---------------------------------------------------------------------------------


def kind_of(path: Path) -> str:
    """What ``path`` is: session, dataset, table, split or bag (recordings and foreign bags alike)."""
    path = Path(path)
    if not path.exists():
        raise InputError(f"{path}: no such file or directory")
    if path.is_dir():
        if (path / SESSION_FILE).is_file():
            return "session"
        if (path / DATASET_TABLE).is_file():
            return "dataset"
        return "bag"
    if path.suffix == ".parquet":
        return "table"
    if path.suffix == ".json":
        return "split"
    return "bag"


def describe(path: Path) -> dict[str, Any]:
    """A JSON-able description of any path ``afford info`` accepts."""
    kind = kind_of(path)
    path = Path(path)
    if kind == "session":
        return _describe_session(path)
    if kind == "bag":
        from afford_data import inspect

        description = {"kind": "bag", **inspect.describe_bag(path)}
        span = description["duration_s"]
        for topic in description["topics"]:  # mean rate over the recording's span (exact for a topic spanning it)
            topic["rate_hz"] = round((topic["messages"] - 1) / span, 2) if span and topic["messages"] > 1 else None
        return description
    from afford_data import table_checks

    if kind == "dataset":
        description = {"kind": "dataset", "path": str(path),
                       "table": table_checks.describe_table(path / DATASET_TABLE)}
        description["splits"] = [table_checks.describe_split(p) for p in sorted((path / "splits").glob("*.json"))]
        return description
    if kind == "table":
        return table_checks.describe_table(path)
    return table_checks.describe_split(path)


def doctor(path: Path) -> list[Check]:
    """Every check ``afford doctor`` runs on ``path``."""
    kind = kind_of(path)
    path = Path(path)
    if kind == "session":
        return _check_session(path)
    if kind == "bag":
        from afford_data import inspect

        return inspect.check_recording(path)
    from afford_data import datasets, table_checks

    if kind == "dataset":
        checks = [*table_checks.check_table(path / DATASET_TABLE), *datasets.check_published(path)]
        for split in sorted((path / "splits").glob("*.json")):
            checks += table_checks.check_split(split, path / DATASET_TABLE)
        return checks
    if kind == "table":
        return table_checks.check_table(path)
    table = path.parent.parent / DATASET_TABLE
    return table_checks.check_split(path, table if table.is_file() else None)


def _read_session(path: Path) -> dict[str, Any]:
    try:
        return json.loads((path / SESSION_FILE).read_text())
    except (OSError, json.JSONDecodeError) as error:
        raise InputError(f"{path / SESSION_FILE}: not a readable session file ({error})") from None


def _describe_session(path: Path) -> dict[str, Any]:
    session = _read_session(path)
    trials = sorted(path.glob("trial-*.mcap"))
    partial = sorted(path.glob("trial-*.mcap.part"))
    return {"kind": "session", "path": str(path), "protocol": session.get("protocol"),
            "seed": session.get("seed"), "trials_finished": len(trials), "trials_partial": len(partial),
            "trials_planned": session.get("trials_planned", session.get("n_trials")),
            "config": session.get("config")}


def _check_session(path: Path) -> list[Check]:
    from afford_data import inspect

    session = _read_session(path)
    checks = [Check("session.json", True, f"protocol {session.get('protocol')}, seed {session.get('seed')}")]
    partial = sorted(path.glob("trial-*.mcap.part"))
    checks.append(Check("no unfinished trials", not partial,
                        "none" if not partial else f"{len(partial)} unfinished: {', '.join(p.name for p in partial)}"
                        " (rerun `afford record` to finish them, or `afford recover` to salvage)"))
    rates = _nominal_rates(session)
    for trial in sorted(path.glob("trial-*.mcap")):
        checks += [Check(c.name, c.ok, c.detail, trial.name) for c in inspect.check_recording(trial, rates)]
    return checks


def _nominal_rates(session: dict[str, Any]) -> dict[str, float] | None:
    """The session's topic rates from its recorder module, when the module declares them."""
    try:
        module = registry.module(str(session.get("protocol")), "recorder")
    except AffordError:
        return None
    rates = getattr(module, "nominal_rates", None)
    return rates(session.get("config") or {}) if rates else None
