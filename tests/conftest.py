"""Suite-wide hooks."""

from __future__ import annotations

import os
import signal
import sys

import pytest

_exit_status: list[int] = []

if signal.getsignal(signal.SIGINT) is signal.SIG_IGN:
    # A run started in the background without job control (``cmd &`` in a script, nohup) inherits SIGINT
    # ignored, and so would every process it starts: the interrupt tests, which send SIGINT as a terminal's
    # Ctrl-C does, would then test nothing. A handler (not SIG_IGN) becomes the default disposition in children.
    signal.signal(signal.SIGINT, signal.default_int_handler)


def pytest_sessionfinish(session: pytest.Session, exitstatus: int) -> None:
    _exit_status.append(int(exitstatus))


@pytest.hookimpl(trylast=True)
def pytest_unconfigure(config: pytest.Config) -> None:
    """Leave with pytest's own status once every report is written, skipping the interpreter's teardown:
    Arrow's native thread pools can abort it intermittently (SIGABRT, apache/arrow#34314), which would turn
    a green run red. ``afford_data.cli.console_main`` does the same for the command line."""
    if _exit_status:
        sys.stdout.flush()
        sys.stderr.flush()
        os._exit(_exit_status[-1])
