"""The ``afford`` command line: one verb per step of the data flow, plus info, doctor and recover.

Every failure is one line on stderr and a non-zero exit: 2 for bad usage or input, 1 when ``doctor``
finds a failed check. Protocol-specific work is delegated to the protocol's module in ``recorder``,
``converters`` or ``learners`` (found through ``afford_data.registry``); the pipeline layer
(``afford_data.pipeline``) is the one place that chains them.
"""

from __future__ import annotations

import argparse
import difflib
import json
import os
import signal
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from afford_data import __version__, registry
from afford_data.errors import EX_SOFTWARE, AffordError, InputError, ProtocolUnavailable

PROG = "afford"


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``afford`` console script."""
    argv = list(sys.argv[1:] if argv is None else argv)
    try:
        parser = build_parser(argv)
        args = parser.parse_args(argv)
        return int(args.handler(args) or 0)
    except AffordError as error:
        _fail(str(error))
        return error.exit_code
    except KeyboardInterrupt as error:  # Ctrl-C, or SIGTERM (afford_data.interrupts.Terminated)
        _fail("interrupted; finished work was kept")
        return getattr(error, "exit_code", 130)
    except BrokenPipeError:  # the reader of our output went away (`afford info X | head`): end quietly
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())  # so the exit's flush cannot fail again
        return 128 + signal.SIGPIPE
    except (OSError, MemoryError) as error:
        _fail(_describe_os_error(error))
        return 2
    except Exception as error:  # the last line of defence: a bug, still one line, with a way to see more
        if os.environ.get("AFFORD_DEBUG"):
            raise
        detail = " ".join(f"{type(error).__name__}: {error}".split())
        _fail(f"internal error (a bug in afford-data {__version__}): {detail}; please report it with the "
              "command line and the traceback that AFFORD_DEBUG=1 prints")
        return EX_SOFTWARE


def _fail(message: str) -> None:
    print(f"{PROG}: error: {message}", file=sys.stderr)


def _describe_os_error(error: BaseException) -> str:
    if isinstance(error, OSError) and error.filename:
        return f"{error.filename}: {error.strerror or error}"
    return f"{type(error).__name__}: {error}"


class _Parser(argparse.ArgumentParser):
    """argparse with usage errors as one line and exit 2 (argparse prints usage plus the line); a verb's
    errors name the verb, an unknown verb gets the closest ones."""

    def error(self, message: str) -> None:  # type: ignore[override]
        verb = self.prog.removeprefix(PROG).strip()
        _fail(f"{verb}: {message}" if verb else message)
        raise SystemExit(2)

    verbs: Sequence[str] = ()
    """The verbs of the top-level parser (empty for a verb's own parser)."""

    def parse_known_args(self, args: Sequence[str] | None = None,
                         namespace: argparse.Namespace | None = None) -> tuple[argparse.Namespace, list[str]]:
        word = next((arg for arg in args or () if not arg.startswith("-")), None)
        if self.verbs and word is not None and word not in self.verbs:  # argparse lists every verb, unranked
            close = difflib.get_close_matches(word, self.verbs, n=1)
            self.error(f"unknown verb {word!r}; " + (f"did you mean {close[0]!r}?" if close else
                                                     f"verbs: {', '.join(self.verbs)}"))
        return super().parse_known_args(args, namespace)


def build_parser(argv: Sequence[str] = ()) -> argparse.ArgumentParser:
    """The full parser; protocol options of ``record`` are added for the protocol named in ``argv``."""
    parser = _Parser(prog=PROG, description="Record, convert and learn from robot affordance experiments.")
    parser.add_argument("--version", action="version", version=f"afford-data {__version__}")
    verbs = parser.add_subparsers(title="verbs", metavar="VERB", required=True, parser_class=_Parser)

    record = verbs.add_parser("record", help="record a simulated session to MCAP",
                              description=_available_text("recorder"))
    record.add_argument("protocol", metavar="PROTOCOL")
    record.add_argument("--out", type=Path, required=True, help="session directory")
    record.add_argument("--seed", type=int, default=0, help="session seed (default 0)")
    _add_execution_options(record)
    record.add_argument("--quick", action="store_true", help="a small low-resolution session")
    record.set_defaults(handler=_record, protocol_options=[])
    protocol_id = _protocol_after(argv, "record")
    if protocol_id is not None:
        before = {action.dest for action in record._actions}
        registry.module(protocol_id, "recorder").add_arguments(record)
        record.set_defaults(protocol_options=[a.dest for a in record._actions if a.dest not in before])

    convert = verbs.add_parser("convert", help="convert recordings or bags to a Parquet feature table",
                               description=_available_text("converters"))
    convert.add_argument("inputs", nargs="*", type=Path, metavar="INPUT",
                         help="session directories, trial MCAP files or ROS 1 / ROS 2 bags")
    convert.add_argument("--protocol", required=True)
    convert.add_argument("--out", type=Path, help="output table (.parquet); required with INPUT")
    convert.add_argument("--list-topics", action="store_true",
                         help="print the topics the protocol reads (with types) and its simulator-only ones")
    convert.add_argument("--topic-map", type=Path, help="YAML file renaming a bag's topics onto the contract")
    convert.add_argument("--allow-failures", action="store_true",
                         help="exit 0 even if some trials could not be converted")
    convert.add_argument("--force", action="store_true",
                         help="replace an existing table made from other inputs (a rerun on the same ones resumes)")
    _add_execution_options(convert)
    convert.set_defaults(handler=_convert)

    publish = verbs.add_parser("publish", help="publish a table with its splits and data card")
    publish.add_argument("table", type=Path, metavar="TABLE")
    publish.add_argument("--protocol", required=True)
    publish.add_argument("--version", required=True, dest="dataset_version", metavar="V")
    publish.add_argument("--datasets", "--root", type=Path, dest="datasets", metavar="DIR",
                         help="datasets root to publish into (default: out/datasets under the current directory; "
                              "the repository's datasets/ only when named)")
    publish.add_argument("--command", action="append", dest="commands", metavar="CMD",
                         help="a command that produced the table, for the data card (repeatable, in order)")
    publish.set_defaults(handler=_publish)

    learn = verbs.add_parser("learn", help="run a protocol's experiment on a published split",
                             description=_available_text("learners"))
    learn.add_argument("protocol", metavar="PROTOCOL")
    source = learn.add_mutually_exclusive_group()
    source.add_argument("--dataset", type=Path,
                        help="published dataset directory (default: the protocol's latest published version)")
    source.add_argument("--table", type=Path, help="a feature table; splits are generated on the fly")
    learn.add_argument("--out", type=Path, required=True, help="report directory")
    learn.add_argument("--seed", type=int, default=0)
    learn.add_argument("--quick", action="store_true")
    learn.add_argument("--categories", type=int, metavar="K",
                       help="mar2015: use K affordance categories instead of the discovered K_best")
    learn.add_argument("--workers", type=int, metavar="N",
                       help="ridge2013, hermans2011: processes sharing the folds (results do not depend on it)")
    learn.add_argument("--phase-shift", type=float, metavar="FRACTION",
                       help="ridge2013: fraction of training before SSLVQ starts (default 0.1, the paper; "
                            "0.5: the authors' code)")
    learn.add_argument("--class-discovery", choices=("xmeans", "vote"),
                       help="ridge2013: X-means (default, the paper) or the validity-index vote (the code)")
    learn.set_defaults(handler=_learn)

    reproduce = verbs.add_parser("reproduce", help="record, convert, publish and learn from nothing")
    reproduce.add_argument("protocol", metavar="PROTOCOL")
    reproduce.add_argument("--out", type=Path, required=True)
    reproduce.add_argument("--seed", type=int, default=0)
    reproduce.add_argument("--quick", action="store_true")
    _add_execution_options(reproduce)
    reproduce.set_defaults(handler=_reproduce)

    info = verbs.add_parser("info", help="describe a recording, session, bag, table, split or dataset")
    info.add_argument("path", type=Path, metavar="PATH")
    info.add_argument("--json", action="store_true", help="machine-readable output")
    info.add_argument("--topic-map", type=Path, metavar="MAP", help="preview a bag's topics read through MAP")
    info.add_argument("--verbose", action="store_true", help="every entry of long listings (e.g. source hashes)")
    info.set_defaults(handler=_info)

    doctor = verbs.add_parser("doctor", help="validate a recording, bag, table, split or dataset")
    doctor.add_argument("path", type=Path, metavar="PATH")
    doctor.add_argument("--json", action="store_true", help="machine-readable output")
    doctor.add_argument("--verbose", action="store_true",
                        help="every check of every trial (default: a session's passing checks counted per name)")
    doctor.add_argument("--regenerate", action="store_true",
                        help="for a published dataset: record and convert its trial 0 again from its data card's "
                             "commands and compare every column with the published row (slow: one trial)")
    doctor.set_defaults(handler=_doctor)

    recover = verbs.add_parser("recover", help="salvage a truncated or corrupt recording")
    recover.add_argument("source", type=Path, metavar="IN.mcap")
    recover.add_argument("dest", type=Path, metavar="OUT.mcap")
    recover.add_argument("--force", action="store_true", help="replace OUT.mcap if it exists")
    recover.set_defaults(handler=_recover)
    parser.verbs = list(verbs.choices)
    return parser


def _add_execution_options(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--workers", type=int, default=1, help="parallel trials (default 1)")
    parser.add_argument("--executor", choices=("local", "ray"), default="local")
    parser.add_argument("--address", help="Ray cluster address (with --executor ray)")


def _protocol_after(argv: Sequence[str], verb: str) -> str | None:
    """The positional protocol id following ``verb`` in ``argv``, if it names a registered protocol."""
    if verb not in argv:
        return None
    rest = list(argv)[list(argv).index(verb) + 1:]
    candidates = [a for a in rest if not a.startswith("-")]
    if not candidates or candidates[0] not in registry.PROTOCOLS:
        return None
    if "-h" in rest or "--help" in rest:
        try:
            registry.module(candidates[0], "recorder")
        except ProtocolUnavailable:
            return None
    return candidates[0]


def _available_text(part: str) -> str:
    ids = registry.available(part)
    return f"Protocols available: {', '.join(ids) if ids else 'none yet'}. Known: {', '.join(registry.PROTOCOLS)}."


# --- verbs --------------------------------------------------------------------------------------------


def _record(args: argparse.Namespace) -> int:
    module = registry.module(args.protocol, "recorder")
    options = {dest: getattr(args, dest) for dest in args.protocol_options}
    session = module.record_session(args.out, seed=args.seed, workers=args.workers, executor=args.executor,
                                    address=args.address, quick=args.quick, **options)
    print(f"session written to {session}")
    return 0


def _convert(args: argparse.Namespace) -> int:
    if args.list_topics:
        from afford_data.topicmap import contract_text

        print(contract_text(args.protocol))
        return 0
    if missing := [name for name, given in (("INPUT", args.inputs), ("--out", args.out)) if not given]:
        raise InputError(f"convert: the following arguments are required: {', '.join(missing)}")
    module = registry.module(args.protocol, "converters")
    summary = module.convert(args.inputs, args.out, topic_map=args.topic_map, workers=args.workers,
                             executor=args.executor, address=args.address, allow_failures=args.allow_failures,
                             force=args.force)
    print(summary)
    return summary.exit_code


def _publish(args: argparse.Namespace) -> int:
    from afford_data import pipeline
    from afford_data.datasets import PUBLISH_ROOT

    root = args.datasets or PUBLISH_ROOT
    existed = (root / args.protocol / args.dataset_version).exists()
    directory = pipeline.publish(args.table, args.protocol, args.dataset_version, datasets_root=root,
                                 commands=args.commands)
    print(f"already published (same table and splits): {directory}" if existed else f"published {directory}")
    return 0


def _learn(args: argparse.Namespace) -> int:
    from afford_data import pipeline

    results = pipeline.learn(args.protocol, args.out, dataset=args.dataset, table=args.table,
                             quick=args.quick, seed=args.seed, categories=args.categories, workers=args.workers,
                             phase_shift=args.phase_shift, class_discovery=args.class_discovery)
    print(pipeline.format_metrics(results))
    print(f"report: {args.out / 'results.md'}")
    return 0


def _reproduce(args: argparse.Namespace) -> int:
    from afford_data import pipeline

    report = pipeline.reproduce(args.protocol, args.out, quick=args.quick, seed=args.seed,
                                workers=args.workers, executor=args.executor, address=args.address)
    print(pipeline.format_metrics(json.loads((report.parent / "results.json").read_text())))
    print(f"report: {report}")
    return 0


def _info(args: argparse.Namespace) -> int:
    from afford_data import pipeline

    description = pipeline.describe(args.path)
    if args.topic_map is not None:
        from afford_data.topicmap import preview

        description["topic_map"] = preview(args.path, args.topic_map)
    print(json.dumps(description, indent=2, default=str) if args.json
          else "\n".join(_description_lines(description, 0, args.verbose)))
    if description.get("complete") is False:
        _fail(f"{args.path}: damaged; what was readable is described above (`afford recover` salvages it)")
        return 1
    return 0


def _doctor(args: argparse.Namespace) -> int:
    from afford_data import pipeline

    checks = pipeline.doctor(args.path)
    if args.regenerate:
        if pipeline.kind_of(args.path) != "dataset":
            raise InputError(f"{args.path}: --regenerate is for a published dataset folder")
        from afford_data.regeneration import check_regeneration

        checks.append(check_regeneration(args.path))
    failed = [c for c in checks if not c.ok]
    if args.json:
        print(json.dumps({"path": str(args.path), "ok": not failed,
                          "checks": [{"name": c.name, "ok": c.ok, "skipped": c.skipped, "detail": c.detail,
                                      **({"subject": c.subject} if c.subject else {})} for c in checks]},
                         indent=2))
        return 1 if failed else 0
    for line in _check_lines(checks, args.verbose):
        print(line)
    hidden = "" if args.verbose or all(c.subject is None for c in checks) else " (--verbose lists every check)"
    skipped = sum(c.skipped for c in checks)
    print(f"{len(checks) - len(failed) - skipped} passed, " + (f"{skipped} skipped, " if skipped else "")
          + f"{len(failed)} failed{hidden}")
    return 1 if failed else 0


def _check_lines(checks: list[Any], verbose: bool) -> list[str]:
    """One line per check; without ``verbose`` the passing checks of many subjects (a session's trials) are
    counted per check name, and only the failing ones are listed."""
    def line(check: Any) -> str:
        return f"{'skip' if check.skipped else 'ok  ' if check.ok else 'FAIL'}  {check.label}: {check.detail}"

    if verbose:
        return [line(check) for check in checks]
    lines, groups = [], {}
    for check in checks:
        if check.subject is None:
            lines.append(line(check))
        else:
            groups.setdefault(check.name, []).append(check)
    for name, group in groups.items():
        passed = sum(check.ok and not check.skipped for check in group)
        skipped = sum(check.skipped for check in group)
        lines += [line(check) for check in group if not check.ok]
        if passed:
            lines.append(f"ok    {name}: passed for {passed} of {len(group)} trials")
        if skipped:
            lines.append(f"skip  {name}: nothing to check in {skipped} of {len(group)} trials")
    return lines


def _recover(args: argparse.Namespace) -> int:
    from afford_data.recover import recover

    report = recover(args.source, args.dest, force=args.force)
    print(report)
    return 0


SUMMARY_ENTRIES = 12
"""Longer mappings of plain values (a table's source hashes) show their first entries without --verbose."""


def _description_lines(mapping: dict[str, Any], indent: int, verbose: bool) -> list[str]:
    """``info``'s human-readable text: YAML-like, nested mappings and lists indented, strings that hold
    JSON or YAML (MCAP metadata values, rosbag2's serialized metadata) expanded in place."""
    pad = "  " * indent
    items = [(key, _structured(value)) for key, value in mapping.items()]
    shown = items
    if not verbose and len(items) > SUMMARY_ENTRIES and not any(isinstance(v, dict | list) for _, v in items):
        shown = items[:3]
    lines = []
    for key, value in shown:
        if isinstance(value, dict) and value:
            lines += [f"{pad}{key}:", *_description_lines(value, indent + 1, verbose)]
        elif isinstance(value, list) and any(isinstance(_structured(item), dict) for item in value):
            lines.append(f"{pad}{key}:")
            for item in map(_structured, value):
                if isinstance(item, dict) and not any(isinstance(_structured(v), dict | list) for v in item.values()):
                    lines.append(f"{pad}  - " + ", ".join(f"{k}={_text(v)}" for k, v in item.items()))
                elif isinstance(item, dict):
                    nested = _description_lines(item, indent + 2, verbose)
                    lines += [f"{pad}  - {nested[0].lstrip()}", *nested[1:]]
                else:
                    lines.append(f"{pad}  - {item}")
        elif isinstance(value, str) and "\n" in value:
            lines += [f"{pad}{key}: |", *(f"{pad}  {text}" for text in value.splitlines())]
        else:
            lines.append(f"{pad}{key}: {_text(value)}")
    if len(shown) < len(items):
        lines.append(f"{pad}… {len(items) - len(shown)} more ({len(items)} in all; --verbose lists them)")
    return lines


def _text(value: Any) -> str:
    """A plain value as ``info`` prints it: nothing as ``–``, the empty string and mapping visibly."""
    return "–" if value is None else repr(value) if value in ("", {}) else str(value)


def _structured(value: Any) -> Any:
    """``value``, or the mapping or list a string value holds as JSON (``{…}``, ``[…]``) or YAML (several
    lines), so that it prints nested rather than as one long line."""
    if not isinstance(value, str) or not (value[:1] in "{[" or "\n" in value) or not value:
        return value
    import yaml  # a YAML reader is loaded for topic maps anyway; JSON is YAML

    try:
        parsed = yaml.safe_load(value)
    except yaml.YAMLError:
        return value
    return parsed if isinstance(parsed, dict | list) else value


def console_main() -> None:
    """The process entry (console script and ``python -m``): :func:`main`, then leave without the
    interpreter's teardown.

    By the time ``main`` returns every file is finished and closed, but Arrow's native thread pools may
    still be torn down during interpreter finalisation, which intermittently aborts the process with
    ``terminate called without an active exception`` (SIGABRT, apache/arrow#34314) and turns a finished
    run's exit status into -6. Flushing our streams and ``os._exit`` keep the status that ``main`` chose.
    """
    try:
        code = main()
    except SystemExit as exit_request:  # argparse's --help and usage errors
        code = exit_request.code if isinstance(exit_request.code, int) else 0 if exit_request.code is None else 1
        if isinstance(exit_request.code, str):
            print(exit_request.code, file=sys.stderr)
    try:
        sys.stdout.flush()
    except BrokenPipeError:  # the reader went away after our last write
        code = code or 128 + signal.SIGPIPE
    sys.stderr.flush()
    os._exit(code)


if __name__ == "__main__":
    console_main()
