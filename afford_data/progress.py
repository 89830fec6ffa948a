"""One progress convention for the long verbs: a tqdm bar on a terminal, plain lines in a redirected log.

A bar's carriage returns turn a log file into one unreadable line, and a bar hidden when stderr is not a
terminal leaves a long run silent. :func:`progress` draws the bar when stderr is a terminal and otherwise
writes one line per finished step (every ``ceil(total / MAX_LINES)`` steps for long runs, and the last), as
``"<verb> <what>: 3/8 trials (12.3 s)"``: never ``afford: ...``, the prefix of warnings and of the one error
line of a refused request. A run with nothing left to do reports nothing, so a request refused before any
work leaves stderr with its error line alone.

Library code that is not a verb of its own (the learners' folds, rounds and grid searches) reports through
:func:`steps`, which is silent unless the verb running it turned :func:`reporting` on: the learners stay quiet
when used as a library. :func:`labelled` names the runs started inside it (the closed loop's sessions by
tool-pose).
"""

from __future__ import annotations

import math
import sys
import time
from collections.abc import Iterable, Iterator
from contextlib import AbstractContextManager, contextmanager, nullcontext
from typing import Protocol, TextIO, TypeVar

from tqdm import tqdm

T = TypeVar("T")

MAX_LINES = 100
"""At most about this many lines for one redirected run."""


class _Switches:
    """What the running verb set: module-wide rather than context variables, so joblib's threads see it too."""

    reporting = False
    label = ""


class Progress(Protocol):
    """What a run reports its steps to."""

    def update(self, steps: int = 1) -> None:
        """``steps`` more steps are finished."""


class _Lines:
    """Progress as ``"<desc>: 3/8 trials (12.3 s)"`` lines."""

    def __init__(self, total: int, desc: str, unit: str, initial: int, stream: TextIO) -> None:
        self.total, self.desc, self.unit, self.done, self.stream = total, desc, unit, initial, stream
        self.every = max(1, math.ceil(total / MAX_LINES))
        self.started = time.monotonic()

    def update(self, steps: int = 1) -> None:
        before, self.done = self.done, self.done + steps
        if self.done // self.every > before // self.every or self.done == self.total:
            print(f"{self.desc}: {self.done}/{self.total} {self.unit}s ({time.monotonic() - self.started:.1f} s)",
                  file=self.stream, flush=True)


class _Silent:
    """Progress that reports nothing."""

    def update(self, steps: int = 1) -> None:
        """Ignore the steps."""


@contextmanager
def progress(total: int, desc: str, *, unit: str = "trial", initial: int = 0,
             stream: TextIO | None = None) -> Iterator[Progress]:
    """Report the ``total`` steps of a run (``initial`` already done) on ``stream`` (stderr)."""
    stream = stream or sys.stderr
    desc = f"{desc} {_Switches.label}" if _Switches.label else desc
    if total <= initial:
        yield _Silent()
    elif stream.isatty():
        with tqdm(total=total, initial=initial, unit=unit, desc=desc, file=stream) as bar:
            yield bar
    else:
        yield _Lines(total, desc, unit, initial, stream)


def steps(total: int, desc: str, *, unit: str) -> AbstractContextManager[Progress]:
    """:func:`progress` while a verb is :func:`reporting`, else a run that reports nothing."""
    return progress(total, desc, unit=unit) if _Switches.reporting else nullcontext(_Silent())


def tracked(items: Iterable[T], desc: str, *, unit: str, total: int | None = None) -> Iterator[T]:
    """Yield ``items``, each one a step of :func:`steps` once the loop's body for it is done (``total``:
    their number, when ``items`` has no length; a loop that breaks early stops the report there)."""
    if total is None:
        listed = list(items)
        items, total = listed, len(listed)
    with steps(total, desc, unit=unit) as bar:
        for item in items:
            yield item
            bar.update()


@contextmanager
def reporting() -> Iterator[None]:
    """Let the library code run inside report its :func:`steps` (a verb's own run, not a library call's)."""
    before, _Switches.reporting = _Switches.reporting, True
    try:
        yield
    finally:
        _Switches.reporting = before


@contextmanager
def labelled(label: str) -> Iterator[None]:
    """Add ``label`` to the description of each run started inside (``record mar2015 hammer-left``)."""
    before = _Switches.label
    _Switches.label = f"{before} {label}".strip()
    try:
        yield
    finally:
        _Switches.label = before
