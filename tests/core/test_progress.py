"""The progress convention: plain lines when the stream is not a terminal, one per step or per N; library code
reports only inside a verb that reports."""

from __future__ import annotations

import io
import re

import numpy as np
import pytest

from afford_data.progress import MAX_LINES, labelled, progress, reporting, tracked
from learners.grid_search import RecursiveGridSearchSVC
from learners.mar2015_categories import CategoryDiscovery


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


def test_a_run_with_nothing_left_to_do_reports_nothing() -> None:
    stream = io.StringIO()
    for total, initial in ((0, 0), (3, 3)):
        with progress(total, "convert ridge2009", initial=initial, stream=stream) as bar:
            bar.update(0)
    assert stream.getvalue() == ""


def test_a_labelled_run_names_its_part() -> None:
    stream = io.StringIO()
    with labelled("hammer-left"), progress(1, "record mar2015", stream=stream) as bar:
        bar.update()
    with progress(1, "record mar2015", stream=stream) as bar:
        bar.update()
    first, second = stream.getvalue().splitlines()
    assert first.startswith("record mar2015 hammer-left: 1/1 trials") and second.startswith("record mar2015: 1/1")


def test_the_learners_report_only_inside_a_verb_that_reports(capsys: pytest.CaptureFixture) -> None:
    rng = np.random.default_rng(0)
    X = np.concatenate([rng.normal(centre, 0.1, (10, 2)) for centre in (0.0, 3.0, 6.0)])
    y = np.repeat([0, 1, 2], 10)
    CategoryDiscovery(k_range=(2, 4), n_rounds=5, n_init=2, random_state=0).fit(X)
    RecursiveGridSearchSVC(n_points=3, max_rounds=1, random_state=0).fit(X, y)
    assert list(tracked(range(3), "learn ridge2009", unit="fold")) == [0, 1, 2]
    assert capsys.readouterr().err == ""  # a library call is silent
    with reporting():
        CategoryDiscovery(k_range=(2, 4), n_rounds=5, n_init=2, random_state=0).fit(X)
        RecursiveGridSearchSVC(n_points=3, max_rounds=1, random_state=0).fit(X, y)
        assert list(tracked(range(3), "learn ridge2009", unit="fold")) == [0, 1, 2]
    lines = [re.sub(r" \(\d+\.\d s\)$", "", line) for line in capsys.readouterr().err.splitlines()]
    assert lines == [*(f"category discovery (5 rounds): {i}/3 K values" for i in (1, 2, 3)),
                     "grid search: 1/1 rounds",
                     *(f"learn ridge2009: {i}/3 folds" for i in (1, 2, 3))]
    assert not any(line.startswith("afford: ") for line in lines)  # never taken for a warning or the error line
