"""docs/scale-out.md on a real multi-node Ray cluster on this machine (a head and a second node, as
``ray start --head`` and ``ray start --address`` make them): the executor sees and uses both nodes, and
``record`` and ``convert`` with ``--executor ray --address`` give what they give locally."""

from __future__ import annotations

import json
from collections.abc import Iterator
from pathlib import Path

import pytest

from afford_data.cli import main
from afford_data.executors import make_executor
from afford_data.tables import read_table

from .test_executors import EXPECTED, ITEMS, outcomes

ray = pytest.importorskip("ray")
cluster_utils = pytest.importorskip("ray.cluster_utils")


@pytest.fixture(scope="module")
def cluster() -> Iterator[str]:
    """The address of a two-node cluster (one CPU each), shut down after the module."""
    nodes = cluster_utils.Cluster(initialize_head=True, head_node_args={"num_cpus": 1, "include_dashboard": False})
    try:
        nodes.add_node(num_cpus=1)
        nodes.wait_for_nodes()
        yield nodes.address
    finally:
        nodes.shutdown()


def test_the_executor_runs_on_every_node_of_the_cluster(cluster: str) -> None:
    with make_executor("ray", address=cluster) as executor:
        assert executor.workers == 2
        assert len([node for node in ray.nodes() if node["Alive"]]) == 2
        assert outcomes(list(executor.imap_unordered(json.loads, ITEMS))) == EXPECTED
    assert not ray.is_initialized()  # the executor disconnects; the cluster stays up


@pytest.mark.slow
def test_record_and_convert_on_the_cluster_give_the_local_rows(cluster: str, tmp_path: Path) -> None:
    pytest.importorskip("recorder.mar2015")
    options = ["--quick", "--tools", "hook,rake", "--poses", "front"]
    for where, execution in (("local", []), ("ray", ["--executor", "ray", "--address", cluster])):
        session = tmp_path / where / "s0"  # one session name: it is part of the sample ids
        assert main(["record", "mar2015", "--out", str(session), *options, *execution]) == 0
        assert main(["convert", str(session), "--protocol", "mar2015", "--out", str(tmp_path / where / "t.parquet"),
                     *execution]) == 0
    local, remote = (read_table(tmp_path / where / "t.parquet").table for where in ("local", "ray"))
    assert remote.num_rows == 2
    assert remote.to_pylist() == local.to_pylist()
