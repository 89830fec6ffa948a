"""Regeneration: a published version's first trial recorded and converted again from its data card's commands
at the current code, and compared with the published row, so that a rig or converter that drifted from what a
version was cut with fails a check instead of going unnoticed.

Part of the pipeline layer (with ``afford_data.pipeline``): it chains a protocol's recorder and converter,
found through ``afford_data.registry`` and imported lazily.
"""

from __future__ import annotations

import math
import shlex
import tempfile
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from afford_data import registry
from afford_data.checks import Check
from afford_data.errors import InputError

RTOL, ATOL = 1e-6, 1e-9
"""How close a regenerated feature must be to the published one: the same code on the same machine gives the
same bits; the tolerance only absorbs the last digits of floating point across CPUs."""


@dataclass(frozen=True)
class Difference:
    """One column whose regenerated value differs from the published row's."""

    column: str
    published: Any
    regenerated: Any

    def __str__(self) -> str:
        return f"{self.column}: published {_plain(self.published)!r}, regenerated {_plain(self.regenerated)!r}"


@dataclass(frozen=True)
class Regeneration:
    """The outcome of regenerating one trial of a published version."""

    sample_id: str
    compared: int
    """How many columns were compared (factors, labels and every feature)."""
    differences: list[Difference]


def record_arguments(dataset: Path) -> list[list[str]]:
    """The arguments of each ``afford record`` command that ``dataset``'s data card lists (several where its
    table joins sessions: hermans2011's pictures and behaviour attempts)."""
    from afford_data import datasets

    lines = [c for c in datasets.card_commands(dataset) if c.startswith("afford record ")]
    if not lines:
        raise InputError(f"{dataset}: its data card lists no `afford record` command to regenerate from")
    return [shlex.split(line)[1:] for line in lines]


def regenerate_first_trial(dataset: Path, work: Path | None = None) -> Regeneration:
    """Record the first trials of ``dataset``'s sessions with its card's record commands (their protocol, seed
    and options; not their output folders), convert them with the protocol's converter, and compare the rows of
    trial 0 (one, or one per picture) with the published ones.

    A session records its first trial, or as many as its recorder's ``regeneration_trials(options)`` says trial
    0 of the table needs (hermans2011's behaviour session: the first instance's 21 attempts)."""
    from afford_data import cli, tables
    from recorder.session import first_trials, session_id

    published = tables.read_table(Path(dataset) / "features.parquet")
    folders, session = [], None
    with tempfile.TemporaryDirectory(dir=work) as scratch:
        for index, record in enumerate(record_arguments(dataset)):
            args = cli.build_parser(record).parse_args(record)
            session = session or session_id(args.protocol, args.seed)
            recorder = registry.module(args.protocol, "recorder")
            options = {dest: getattr(args, dest) for dest in args.protocol_options}
            trials = getattr(recorder, "regeneration_trials", lambda _: 1)(options)
            with first_trials(trials):
                folders.append(recorder.record_session(Path(scratch) / f"session-{index}", seed=args.seed,
                                                       quick=args.quick, **options))
        registry.module(args.protocol, "converters").convert(folders, Path(scratch) / "trial.parquet")
        regenerated = tables.read_table(Path(scratch) / "trial.parquet")
    expected = _first_trial_rows(published, session)
    if not expected:
        raise InputError(f"{dataset}: no published row of session {session} trial 0 to compare with")
    got = _first_trial_rows(regenerated, session)
    if sorted(got) != sorted(expected):
        raise InputError(f"{dataset}: regenerating trial 0 gave the rows {sorted(got)}, not {sorted(expected)}")
    columns = [*published.factors, *published.labels,
               *(name for names in published.views.values() for name in names)]
    prefix = len(expected) > 1
    differences = [Difference(f"{sample_id} {name}" if prefix else name, published.column(name)[row],
                              regenerated.column(name)[got[sample_id]])
                   for sample_id, row in expected.items() for name in columns
                   if not same_value(published.column(name)[row], regenerated.column(name)[got[sample_id]])]
    return Regeneration(next(iter(expected)), len(columns) * len(expected), differences)


def _first_trial_rows(table: Any, session: str | None) -> dict[str, int]:
    """``{sample_id: row}`` of the rows of trial 0 of ``session`` in ``table``, in table order."""
    return {str(sample_id): row for row, (sample_id, s, t) in enumerate(zip(
        table.sample_ids, table.column("session"), table.column("trial_index"), strict=True))
        if s == session and int(t) == 0}


def same_value(published: Any, regenerated: Any) -> bool:
    """Whether two cells agree: numbers to :data:`RTOL`/:data:`ATOL` (NaN equals NaN), anything else exactly."""
    if isinstance(published, float) or isinstance(regenerated, float):
        if published is None or regenerated is None:
            return published is None and regenerated is None
        a, b = float(published), float(regenerated)
        return (math.isnan(a) and math.isnan(b)) or math.isclose(a, b, rel_tol=RTOL, abs_tol=ATOL)
    return bool(published == regenerated)


def _plain(value: Any) -> Any:
    """A numpy scalar as the Python value it holds (``0.17``, not ``np.float64(0.17)``)."""
    return value.item() if hasattr(value, "item") else value


def check_regeneration(dataset: Path) -> Check:
    """``afford doctor DATASET --regenerate``: the regenerated trial 0 as one check."""
    result = regenerate_first_trial(dataset)
    if not result.differences:
        return Check("regenerates", True, f"{result.sample_id} recorded and converted again: all {result.compared} "
                                          f"columns agree (rtol {RTOL:g}, atol {ATOL:g})")
    shown = "; ".join(str(d) for d in result.differences[:3])
    more = f" … ({len(result.differences)} of {result.compared} columns)" if len(result.differences) > 3 else ""
    return Check("regenerates", False, f"{result.sample_id} differs when recorded and converted again at this "
                                       f"code: {shown}{more}; a deliberate change of the rig or converter cuts "
                                       "a new version")
