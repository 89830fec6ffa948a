"""One progress convention for the long verbs: a tqdm bar on a terminal, plain lines in a redirected log.

A bar's carriage returns turn a log file into one unreadable line, and a bar hidden when stderr is not a
terminal leaves a long run silent. :func:`progress` draws the bar when stderr is a terminal and otherwise
writes one line per finished step (every ``ceil(total / MAX_LINES)`` steps for long runs, and the last).
"""

from __future__ import annotations

import math
import sys
import time
from collections.abc import Iterator
from contextlib import contextmanager
from typing import Protocol, TextIO

from tqdm import tqdm

MAX_LINES = 100
"""At most about this many lines for one redirected run."""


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


@contextmanager
def progress(total: int, desc: str, *, unit: str = "trial", initial: int = 0,
             stream: TextIO | None = None) -> Iterator[Progress]:
    """Report the ``total`` steps of a run (``initial`` already done) on ``stream`` (stderr)."""
    stream = stream or sys.stderr
    if stream.isatty():
        with tqdm(total=total, initial=initial, unit=unit, desc=desc, file=stream) as bar:
            yield bar
    else:
        yield _Lines(total, desc, unit, initial, stream)
