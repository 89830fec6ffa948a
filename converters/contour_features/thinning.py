"""Zhang–Suen thinning and skeleton branch counting, as 8-neighbour lookup tables over flat indices.

Neighbours are numbered as in Zhang & Suen (1984): p2 = north, then clockwise p3 … p9 = north-west;
a pixel's code is ``sum(p_k << (k - 2))``.
"""

from __future__ import annotations

from itertools import pairwise

import numpy as np

# (row, column) offsets of p2 … p9.
_OFFSETS = ((-1, 0), (-1, 1), (0, 1), (1, 1), (1, 0), (1, -1), (0, -1), (-1, -1))


def _ring(code: int) -> list[int]:
    return [(code >> k) & 1 for k in range(8)]


def _deletable(code: int, step: int) -> bool:
    p2, p3, p4, p5, p6, p7, p8, p9 = _ring(code)
    neighbours = p2 + p3 + p4 + p5 + p6 + p7 + p8 + p9
    ring = [p2, p3, p4, p5, p6, p7, p8, p9, p2]
    transitions = sum(a == 0 and b == 1 for a, b in pairwise(ring))
    if not (2 <= neighbours <= 6 and transitions == 1):
        return False
    if step == 0:
        return p2 * p4 * p6 == 0 and p4 * p6 * p8 == 0
    return p2 * p4 * p8 == 0 and p2 * p6 * p8 == 0


def _background_components(code: int) -> int:
    """4-connected background components of the 3×3 window around a foreground centre.

    Inside the window only consecutive ring pixels are 4-adjacent, so the components are the circular
    runs of zeros in p2 … p9 (one run when all eight are background).
    """
    ring = _ring(code)
    if not any(ring):
        return 1
    return sum(ring[k - 1] == 1 and ring[k] == 0 for k in range(8))


_DELETE = tuple(np.array([_deletable(c, step) for c in range(256)]) for step in (0, 1))
BRANCHES = np.array([_background_components(c) for c in range(256)], dtype=np.int64)


def _codes(flat: np.ndarray, index: np.ndarray, width: int) -> np.ndarray:
    code = np.zeros(index.shape, dtype=np.int64)
    for bit, (dr, dc) in enumerate(_OFFSETS):
        code |= flat[index + dr * width + dc].astype(np.int64) << bit
    return code


def _interior(mask: np.ndarray) -> np.ndarray:
    """Flat indices of the foreground pixels not on the 1-pixel image border."""
    inner = np.zeros(mask.shape, dtype=bool)
    inner[1:-1, 1:-1] = mask[1:-1, 1:-1]
    return np.flatnonzero(inner)


def _as_binary(mask: np.ndarray) -> np.ndarray:
    image = np.asarray(mask)
    if image.ndim != 2:
        raise ValueError(f"mask must be a 2-D array, got shape {image.shape}")
    return image != 0


def zhang_suen(mask: np.ndarray) -> np.ndarray:
    """The Zhang–Suen skeleton of ``mask`` (nonzero = foreground) as a bool array of the same shape.

    Two sub-iterations per pass (A = 1, 2 ≤ B ≤ 6, then the p2·p4·p6 / p4·p6·p8 and p2·p4·p8 / p2·p6·p8
    conditions), repeated until a pass deletes nothing. Pixels on the 1-pixel image border are never
    deleted (they still count as neighbours). Only the frontier is examined: a pixel whose eight
    neighbours are all foreground (B = 8) cannot be deleted until one of them is.
    """
    image = _as_binary(mask)
    flat = image.ravel().astype(np.uint8)
    width = image.shape[1]
    interior = np.zeros(image.shape, dtype=bool)
    interior[1:-1, 1:-1] = True
    interior = interior.ravel()
    steps = np.array([dr * width + dc for dr, dc in _OFFSETS])
    frontier = _interior(image)
    idle = 0  # consecutive sub-iterations that deleted nothing
    step = 0
    while idle < 2:
        codes = _codes(flat, frontier, width)
        delete = _DELETE[step][codes]
        deleted = frontier[delete]
        flat[deleted] = 0
        marked = np.zeros(flat.shape, dtype=bool)
        marked[frontier[~delete & (codes != 255)]] = True
        marked[(deleted[:, None] + steps).ravel()] = True
        frontier = np.flatnonzero(marked & interior & (flat == 1))
        idle = 0 if len(deleted) else idle + 1
        step = 1 - step
    return flat.reshape(image.shape).astype(bool)


def branch_counts(skeleton: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(rows, columns) and branch counts of the interior skeleton pixels, as ``(coords (n, 2), counts (n,))``.

    A pixel's branch count is the number of 4-connected background components in its 3×3 window:
    ≥ 3 marks a joint, 1 an end point.
    """
    image = _as_binary(skeleton)
    index = _interior(image)
    counts = BRANCHES[_codes(image.ravel().astype(np.uint8), index, image.shape[1])]
    rows, cols = np.divmod(index, image.shape[1])
    return np.stack([rows, cols], axis=1), counts
