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


def record_arguments(dataset: Path) -> list[str]:
    """The arguments of the ``afford record`` command that ``dataset``'s data card lists."""
    from afford_data import datasets

    line = next((c for c in datasets.card_commands(dataset) if c.startswith("afford record ")), None)
    if line is None:
        raise InputError(f"{dataset}: its data card lists no `afford record` command to regenerate from")
    return shlex.split(line)[1:]


def regenerate_first_trial(dataset: Path, work: Path | None = None) -> Regeneration:
    """Record trial 0 of ``dataset``'s session with its card's record command (its protocol, seed and options;
    not its output folder), convert it with the protocol's converter, and compare the row with the published
    one."""
    from afford_data import cli, tables
    from recorder.session import first_trials, session_id

    record = record_arguments(dataset)
    args = cli.build_parser(record).parse_args(record)
    published = tables.read_table(Path(dataset) / "features.parquet")
    session = session_id(args.protocol, args.seed)
    matches = [i for i, (s, t) in enumerate(zip(published.column("session"), published.column("trial_index"),
                                                strict=True)) if s == session and int(t) == 0]
    if not matches:
        raise InputError(f"{dataset}: no published row of session {session} trial 0 to compare with")
    recorder = registry.module(args.protocol, "recorder")
    converter = registry.module(args.protocol, "converters")
    options = {dest: getattr(args, dest) for dest in args.protocol_options}
    with tempfile.TemporaryDirectory(dir=work) as scratch:
        with first_trials(1):
            folder = recorder.record_session(Path(scratch) / "session", seed=args.seed, quick=args.quick, **options)
        converter.convert([folder], Path(scratch) / "trial.parquet")
        regenerated = tables.read_table(Path(scratch) / "trial.parquet")
    if len(regenerated) != 1:
        raise InputError(f"{dataset}: regenerating trial 0 gave {len(regenerated)} rows, not one")
    columns = [*published.factors, *published.labels,
               *(name for names in published.views.values() for name in names)]
    row = matches[0]
    differences = [Difference(name, published.column(name)[row], regenerated.column(name)[0])
                   for name in columns if not same_value(published.column(name)[row], regenerated.column(name)[0])]
    return Regeneration(str(published.sample_ids[row]), len(columns), differences)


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
