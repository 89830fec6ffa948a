"""Bad input through the real ``afford`` command line: one clear line, the right exit code, nothing written.

Each case is a command line built by a small function from a scratch directory (which may first write the
damaged inputs the case needs there). The command runs in a fresh interpreter with that directory as its
working directory, and every case asserts the same properties:

- exit 2 and exactly one line on stderr, ``afford: error: …``, holding the case's fragment; or, for
  ``doctor`` (``code=1``), the failed check on stdout and nothing on stderr;
- no ``internal error`` and no ``Traceback`` anywhere;
- nothing written: the scratch directory holds exactly what it held before the command.

To add a case, append a ``Case`` to ``CASES``; the builders below make damaged tables from the published
datasets (``edited_table``) and plain files (``write``).
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import pyarrow as pa
import pyarrow.parquet as pq
import pytest

from afford_data import registry
from afford_data.errors import EX_SOFTWARE

REPOSITORY = Path(__file__).resolve().parent.parent
PUBLISHED = REPOSITORY / "datasets"


@dataclass(frozen=True)
class Case:
    """One bad command line: ``args(directory)`` writes its inputs under ``directory`` and returns the
    arguments after ``afford``; the one error line must contain ``fragment``."""

    id: str
    args: Callable[[Path], list[str]]
    fragment: str
    code: int = 2


# --- builders ---------------------------------------------------------------------------------------------


MISSING_PART = next(((protocol, part) for part in registry.PARTS for protocol in registry.PROTOCOLS
                     if protocol not in registry.available(part)), None)
"""A registered protocol's part that has no module yet (while protocols are being built), or None."""


def missing_part_command(directory: Path) -> list[str]:
    """The verb that needs :data:`MISSING_PART`'s module, on ``directory``."""
    protocol, part = MISSING_PART or ("", "")
    return {"recorder": ["record", protocol, "--out", str(directory / "s")],
            "converters": ["convert", str(directory), "--protocol", protocol, "--out", str(directory / "t.parquet")],
            "learners": ["learn", protocol, "--out", str(directory / "r")]}[part]


def write(directory: Path, name: str, text: str) -> str:
    """A file ``name`` with ``text`` under ``directory``; its path."""
    path = directory / name
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(text)
    return str(path)


def edited_table(directory: Path, protocol: str, edit: Callable[[pa.Table], pa.Table], name: str = "t.parquet") -> str:
    """The published v1 table of ``protocol`` after ``edit``, written as ``name`` under ``directory``."""
    table = edit(pq.read_table(PUBLISHED / protocol / "v1" / "features.parquet"))
    path = directory / name
    pq.write_table(table, path)
    return str(path)


def drop(column: str) -> Callable[[pa.Table], pa.Table]:
    return lambda table: table.drop_columns([column])


def duplicate_first_row(table: pa.Table) -> pa.Table:
    return pa.concat_tables([table, table.slice(0, 1)])


def first_rows(n: int) -> Callable[[pa.Table], pa.Table]:
    return lambda table: table.slice(0, n)


def nan_in(column: str) -> Callable[[pa.Table], pa.Table]:
    def edit(table: pa.Table) -> pa.Table:
        values = table.column(column).to_pylist()
        values[3] = float("nan")
        return table.set_column(table.column_names.index(column), column, pa.array(values, pa.float64()))
    return edit


def views_as_list(table: pa.Table) -> pa.Table:
    meta = json.loads(table.schema.metadata[b"afford"])
    return table.replace_schema_metadata({b"afford": json.dumps({**meta, "views": list(meta["views"])})})


def ridge(edit: Callable[[pa.Table], pa.Table]) -> Callable[[Path], str]:
    return lambda directory: edited_table(directory, "ridge2009", edit)


def publish(table: Callable[[Path], str], protocol: str = "ridge2009") -> Callable[[Path], list[str]]:
    return lambda d: ["publish", table(d), "--protocol", protocol, "--version", "v9", "--datasets", str(d / "ds")]


def learn(table: Callable[[Path], str], protocol: str = "ridge2009") -> Callable[[Path], list[str]]:
    return lambda d: ["learn", protocol, "--table", table(d), "--quick", "--out", str(d / "report")]


def copied_dataset(directory: Path, edit: Callable[[Path], None]) -> str:
    """A copy of the published ridge2009 v1 under ``directory``, after ``edit(copy)``."""
    source = PUBLISHED / "ridge2009" / "v1"
    copy = directory / "v1"
    for path in source.rglob("*"):
        if path.is_file():
            target = copy / path.relative_to(source)
            target.parent.mkdir(parents=True, exist_ok=True)
            target.write_bytes(path.read_bytes())
    edit(copy)
    return str(copy)


def table_lost_a_row(copy: Path) -> None:
    edited_table(copy, "ridge2009", lambda table: table.slice(1), name="features.parquet")


def ids_moved_into_training(copy: Path) -> None:
    """Ten test ids of the first fold moved into its training set: test data leaking into training."""
    path = copy / "splits" / "leave-one-object-out.json"
    manifest = json.loads(path.read_text())
    fold = manifest["folds"][0]
    fold["train"], fold["test"] = sorted(fold["train"] + fold["test"][:10]), fold["test"][10:]
    path.write_text(json.dumps(manifest))


def learn_on(edit: Callable[[Path], None]) -> Callable[[Path], list[str]]:
    return lambda d: ["learn", "ridge2009", "--dataset", copied_dataset(d, edit), "--quick", "--out", str(d / "r")]


# --- the corpus ------------------------------------------------------------------------------------------

NOT_DESCRIBED = "not a feature table: columns named by its metadata are missing"
CASES = [
    # usage
    Case("no-verb", lambda d: [], "the following arguments are required: VERB"),
    Case("unknown-verb", lambda d: ["recrod"], "unknown verb 'recrod'; did you mean 'record'?"),
    Case("verb-error-names-the-verb-once", lambda d: ["convert", "x.mcap", "--protocol", "ridge2009", "--out",
                                                      "t.parquet", "--executor", "rey"],
         "convert: argument --executor: invalid choice: 'rey'"),
    Case("missing-required-option", lambda d: ["convert", "x.mcap"], "--protocol"),
    Case("learn-without-out", lambda d: ["learn", "ridge2009"], "learn: the following arguments are required: --out"),
    # protocols and options
    Case("unknown-protocol", lambda d: ["record", "nosuch", "--out", str(d / "s")], "unknown protocol 'nosuch'"),
    *([Case("unimplemented-part", lambda d: missing_part_command(d), "protocol '{}' has no {} module yet".format(
        *MISSING_PART))] if MISSING_PART else []),
    Case("convert-unknown-protocol", lambda d: ["convert", str(d), "--protocol", "nope", "--out", str(d / "t.parquet")],
         "unknown protocol 'nope'"),
    Case("unknown-object", lambda d: ["record", "ridge2009", "--out", str(d / "s"), "--objects", "teapot"],
         "unknown object id 'teapot'"),
    Case("unknown-tool", lambda d: ["record", "mar2015", "--out", str(d / "s"), "--quick", "--tools", "spoon"],
         "unknown tool 'spoon'"),
    Case("categories-for-ridge2009", lambda d: ["learn", "ridge2009", "--categories", "3", "--out", str(d / "r")],
         "ridge2009 learn has no --categories; it is for mar2015"),
    Case("categories-below-two", lambda d: ["learn", "mar2015", "--categories", "1", "--out", str(d / "r")],
         "--categories must be at least 2, got 1"),
    Case("phase-shift-for-mar2015", lambda d: ["learn", "mar2015", "--phase-shift", "0.5", "--out", str(d / "r")],
         "mar2015 learn has no --phase-shift; it is for ridge2013"),
    Case("phase-shift-not-a-fraction", lambda d: ["learn", "ridge2013", "--phase-shift", "1.5", "--out",
                                                  str(d / "r")], "--phase-shift must be a fraction in [0, 1), got 1.5"),
    Case("learn-workers-zero", lambda d: ["learn", "ridge2013", "--workers", "0", "--out", str(d / "r")],
         "--workers must be at least 1, got 0"),
    Case("publish-bad-version", lambda d: ["publish", str(PUBLISHED / "ridge2009" / "v1" / "features.parquet"),
                                           "--protocol", "ridge2009", "--version", "../v9",
                                           "--datasets", str(d / "ds")],
         "version '../v9' must match"),
    # paths
    Case("info-missing-path", lambda d: ["info", str(d / "absent.mcap")], "absent.mcap"),
    Case("record-into-a-file", lambda d: ["record", "ridge2009", "--quick", "--out", write(d, "file", "") + "/s"],
         "cannot write to output directory"),
    # tables (issue 10, items 10, 11, 14)
    Case("learn-duplicate-sample-id", learn(ridge(duplicate_first_row)), "1 repeated sample_ids, first"),
    Case("publish-duplicate-sample-id", publish(ridge(duplicate_first_row)), "1 repeated sample_ids, first"),
    Case("publish-nan-feature", publish(ridge(nan_in("effect_distance"))), "1 missing values in the effect view"),
    Case("learn-nan-feature", learn(ridge(nan_in("object_area"))), "1 missing values in the object view"),
    Case("publish-one-row", publish(ridge(first_rows(1))), "ridge2009 needs pushes of at least two objects"),
    Case("learn-one-row", learn(ridge(first_rows(1))), "ridge2009 needs pushes of at least two objects"),
    Case("publish-ridge2009-without-object", publish(ridge(drop("object"))), f"{NOT_DESCRIBED}: object"),
    Case("publish-mar2015-without-tool-pose",
         publish(lambda d: edited_table(d, "mar2015", drop("tool_pose")), "mar2015"), f"{NOT_DESCRIBED}: tool_pose"),
    Case("publish-mar2015-one-row", publish(lambda d: edited_table(d, "mar2015", first_rows(1)), "mar2015"),
         "mar2015 needs at least two tool-poses"),
    Case("learn-mar2015-one-row", learn(lambda d: edited_table(d, "mar2015", first_rows(1)), "mar2015"),
         "mar2015 needs at least two tool-poses"),
    Case("publish-a-table-of-another-protocol", publish(ridge(lambda table: table), "mar2015"),
         "a ridge2009 table, not mar2015"),
    Case("info-view-column-removed", lambda d: ["info", ridge(drop("effect_final_y"))(d)],
         f"{NOT_DESCRIBED}: effect_final_y"),
    Case("info-sample-id-removed", lambda d: ["info", ridge(drop("sample_id"))(d)], f"{NOT_DESCRIBED}: sample_id"),
    Case("info-views-a-list", lambda d: ["info", ridge(views_as_list)(d)],
         "views must map each view name to a list of column names"),
    Case("info-not-parquet", lambda d: ["info", write(d, "t.parquet", "sample_id,protocol\n")],
         "not a readable Parquet file"),
    Case("doctor-view-column-removed", lambda d: ["doctor", ridge(drop("effect_final_y"))(d)],
         f"FAIL  readable: {{d}}/t.parquet: {NOT_DESCRIBED}: effect_final_y", code=1),
    Case("doctor-sample-id-removed", lambda d: ["doctor", ridge(drop("sample_id"))(d)],
         f"{NOT_DESCRIBED}: sample_id", code=1),
    Case("doctor-views-a-list", lambda d: ["doctor", ridge(views_as_list)(d)],
         "views must map each view name to a list of column names", code=1),
    Case("doctor-duplicate-sample-id", lambda d: ["doctor", ridge(duplicate_first_row)(d)],
         "FAIL  sample_ids: 1 repeated sample_ids", code=1),
    # splits
    Case("learn-on-a-changed-dataset", learn_on(table_lost_a_row), "features.parquet has sha256"),
    Case("learn-on-an-edited-split-manifest", learn_on(ids_moved_into_training),
         "splits/leave-one-object-out.json has sha256"),
    Case("info-split-not-a-manifest", lambda d: ["info", write(d, "s.json", "[]")], "not a split manifest"),
]


def afford(args: list[str], cwd: Path, env: dict[str, str] | None = None) -> subprocess.CompletedProcess[str]:
    """``afford ARGS`` in a fresh interpreter, run from ``cwd``, as a user would."""
    environment = {key: value for key, value in os.environ.items() if key != "AFFORD_DEBUG"}
    return subprocess.run([sys.executable, "-m", "afford_data.cli", *args], cwd=cwd, capture_output=True,
                          text=True, timeout=300, env={**environment, **(env or {})})


def snapshot(directory: Path) -> dict[str, tuple[int, int]]:
    """Every path under ``directory`` with its size and modification time."""
    return {str(p.relative_to(directory)): (p.stat().st_size, p.stat().st_mtime_ns) for p in directory.rglob("*")}


@pytest.mark.parametrize("case", CASES, ids=[case.id for case in CASES])
def test_bad_input_is_one_clear_line_and_writes_nothing(case: Case, tmp_path: Path) -> None:
    args = case.args(tmp_path)
    before = snapshot(tmp_path)
    result = afford(args, tmp_path)
    assert "internal error" not in result.stderr + result.stdout
    assert "Traceback" not in result.stderr + result.stdout
    assert result.returncode == case.code, result.stderr
    fragment = case.fragment.replace("{d}", str(tmp_path))
    if case.code == 1:  # doctor: the failed check is its answer, on stdout
        assert result.stderr == ""
        assert fragment in result.stdout, result.stdout
    else:
        lines = result.stderr.splitlines()
        assert len(lines) == 1, result.stderr
        assert lines[0].startswith("afford: error: ") and not lines[0].startswith("afford: error: afford")
        assert fragment in lines[0]
    assert snapshot(tmp_path) == before


def test_an_unexpected_exception_exits_70_and_says_how_to_report_it(tmp_path: Path) -> None:
    """A bug (here: a verb that raises) is neither bad input (2) nor a failed check (1)."""
    program = ("import sys\nfrom afford_data import cli\n"
               "def broken(args):\n    raise RuntimeError('boom')\n"
               "cli._info = broken\nsys.exit(cli.main(['info', 'anything']))\n")
    result = subprocess.run([sys.executable, "-c", program], cwd=tmp_path, capture_output=True, text=True,
                            timeout=120, env={k: v for k, v in os.environ.items() if k != "AFFORD_DEBUG"})
    assert result.returncode == EX_SOFTWARE == 70
    (line,) = result.stderr.splitlines()
    assert line.startswith("afford: error: internal error") and "RuntimeError: boom" in line
    assert "please report it" in line and "AFFORD_DEBUG=1" in line
    debug = subprocess.run([sys.executable, "-c", program], cwd=tmp_path, capture_output=True, text=True,
                           timeout=120, env={**os.environ, "AFFORD_DEBUG": "1"})
    assert "Traceback" in debug.stderr and "RuntimeError: boom" in debug.stderr
