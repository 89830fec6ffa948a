"""Regeneration of published versions: trial 0 recorded and converted again from the data card's command.

The end-to-end check of the mechanism on a freshly published quick dataset, and of a drift it must catch, is in
tests/test_reproduce.py (it reuses that test's reproduction); here are the comparison rule and the latest
published version of each protocol, whose drift fails the default test run.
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


def _latest_versions() -> list[tuple[str, str]]:
    root = datasets.default_root()
    return [(protocol.name, datasets.versions(protocol.name)[-1]) for protocol in sorted(root.iterdir())
            if protocol.is_dir() and datasets.versions(protocol.name)]


@pytest.mark.parametrize("protocol, version", [  # a drifted version is slow to confirm and known: marked slow
    pytest.param(*key, marks=[pytest.mark.slow, pytest.mark.xfail(reason=DRIFTED[key], strict=True)])
    if key in DRIFTED else key for key in _latest_versions()])
def test_the_latest_published_version_regenerates_its_first_trial(protocol: str, version: str) -> None:
    result = regenerate_first_trial(datasets.default_root() / protocol / version)
    assert result.compared > 10
    assert not result.differences, "; ".join(map(str, result.differences[:5]))
