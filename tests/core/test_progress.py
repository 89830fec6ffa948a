"""The progress convention: plain lines when the stream is not a terminal, one per step or per N."""

from __future__ import annotations

import io
import re

from afford_data.progress import MAX_LINES, progress


def lines_of(total: int, initial: int = 0) -> list[str]:
    stream = io.StringIO()
    with progress(total, "record ridge2009", initial=initial, stream=stream) as bar:
        for _ in range(total - initial):
            bar.update()
    text = stream.getvalue()
    assert "\r" not in text
    return [re.sub(r" \(\d+\.\d s\)$", "", line) for line in text.splitlines()]


def test_a_redirected_run_gets_one_line_per_finished_step() -> None:
    assert lines_of(3) == [f"record ridge2009: {i}/3 trials" for i in (1, 2, 3)]
    assert lines_of(3, initial=1) == ["record ridge2009: 2/3 trials", "record ridge2009: 3/3 trials"]


def test_a_long_redirected_run_gets_at_most_about_max_lines() -> None:
    lines = lines_of(1000)
    assert len(lines) <= MAX_LINES + 1 and lines[-1] == "record ridge2009: 1000/1000 trials"
