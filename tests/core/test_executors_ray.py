"""The Ray executor on a real local Ray instance, started once for this module."""

from __future__ import annotations

import json
from collections.abc import Iterator

import pytest

from afford_data.executors import Executor, make_executor

from .test_executors import EXPECTED, ITEMS, outcomes

ray = pytest.importorskip("ray")


@pytest.fixture(scope="module")
def ray_executor() -> Iterator[Executor]:
    with make_executor("ray", workers=2) as executor:
        yield executor
    assert not ray.is_initialized()


def test_ray_gives_the_same_outcomes_as_the_local_executors(ray_executor: Executor) -> None:
    assert ray_executor.workers == 2
    assert outcomes(list(ray_executor.imap_unordered(json.loads, ITEMS))) == EXPECTED
