"""Transforms that change over a trial (``/tf``: the eye turns, the hand moves) on top of the static ones
(``/tf_static``), looked up as they were at a given log time."""

from __future__ import annotations

import bisect
from typing import Any

import numpy as np

from converters.perception.geometry import TransformTree, quaternion_matrix, rigid


class TransformBuffer:
    """Every ``TransformStamped`` of a trial, by edge and log time; :meth:`lookup` uses the static edges
    and, for each dynamic edge, its latest transform at or before the time asked for."""

    def __init__(self) -> None:
        self._static: list[tuple[str, str, np.ndarray]] = []
        self._dynamic: dict[tuple[str, str], tuple[list[int], list[np.ndarray]]] = {}

    def add_static(self, tf_msg: Any) -> None:
        """Add the transforms of a ``/tf_static`` message."""
        self._static += [(parent, child, matrix) for parent, child, matrix in _edges(tf_msg)]

    def add(self, log_time: int, tf_msg: Any) -> None:
        """Add the transforms of a ``/tf`` message logged at ``log_time`` (messages in log-time order)."""
        for parent, child, matrix in _edges(tf_msg):
            times, matrices = self._dynamic.setdefault((parent, child), ([], []))
            times.append(log_time)
            matrices.append(matrix)

    def lookup(self, target: str, source: str, log_time: int) -> np.ndarray:
        """``T_target_source`` at ``log_time``; raises :class:`converters.perception.geometry.FrameError`."""
        tree = TransformTree()
        for parent, child, matrix in self._static:
            tree.add(parent, child, matrix)
        for (parent, child), (times, matrices) in self._dynamic.items():
            at = bisect.bisect_right(times, log_time)
            if at:
                tree.add(parent, child, matrices[at - 1])
        return tree.lookup(target, source)


def _edges(tf_msg: Any) -> list[tuple[str, str, np.ndarray]]:
    edges = []
    for stamped in tf_msg.transforms:
        t, q = stamped.transform.translation, stamped.transform.rotation
        matrix = rigid(quaternion_matrix((q.w, q.x, q.y, q.z)), (t.x, t.y, t.z))
        edges.append((stamped.header.frame_id.lstrip("/"), stamped.child_frame_id.lstrip("/"), matrix))
    return edges
