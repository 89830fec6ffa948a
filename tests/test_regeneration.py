"""Regeneration of published versions: trial 0 recorded and converted again from the data card's command.

The end-to-end check of the mechanism on a freshly published quick dataset, and of a drift it must catch, is in
tests/test_reproduce.py (it reuses that test's reproduction); here are the comparison rule and every
published version: the latest of each protocol in the default test run, whose drift fails it; the older ones slow.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from afford_data import datasets
from afford_data.regeneration import ATOL, RTOL, regenerate_first_trial, same_value

DRIFTED = {
    ("ridge2009", "v1"): "recorded before the variability model (the rig's defaults changed); v2 supersedes it",
    ("mar2015", "v1"): "recorded with our own tools (its card's command now records the paper's) before the "
                       "compliant hand, real contact and the variability model",
}
"""Published versions known not to regenerate at the current code, each with the change that explains it.
A published version never changes: a deliberate change of a rig cuts a new version, and the old one is listed
here (the test is strict: a listed version that regenerates again fails it)."""


def test_numbers_agree_to_the_stated_tolerance_and_everything_else_exactly() -> None:
    assert same_value(np.float64(0.1), np.float64(0.1 * (1 + RTOL / 2)))
    assert not same_value(np.float64(0.1), np.float64(0.1 * (1 + 3 * RTOL)))
    assert same_value(0.0, ATOL / 2) and not same_value(0.0, 3 * ATOL)
    assert same_value(math.nan, np.float64("nan")) and not same_value(math.nan, 0.0)
    assert same_value(None, None) and not same_value(None, 0.0)
    assert same_value("book", "book") and not same_value("book", "can")
    assert same_value(np.int64(3), 3) and not same_value(np.int64(3), 4)
    assert same_value(np.bool_(True), True) and not same_value(np.bool_(True), False)


def _published_versions() -> list[object]:
    """Every published version; the latest of each protocol in the default run, the older ones (and the known
    drifted, strict xfail) slow."""
    root, params = datasets.default_root(), []
    for protocol in sorted(p.name for p in root.iterdir() if p.is_dir()):
        published = datasets.versions(protocol)
        for version in published:
            key = (protocol, version)
            marks = [pytest.mark.slow] if key in DRIFTED or version != published[-1] else []
            if key in DRIFTED:
                marks.append(pytest.mark.xfail(reason=DRIFTED[key], strict=True))
            params.append(pytest.param(*key, marks=marks, id=f"{protocol}-{version}"))
    return params


@pytest.mark.parametrize("protocol, version", _published_versions())
def test_a_published_version_regenerates_its_first_trial(protocol: str, version: str) -> None:
    result = regenerate_first_trial(datasets.default_root() / protocol / version)
    assert result.compared > 10
    assert not result.differences, "; ".join(map(str, result.differences[:5]))
