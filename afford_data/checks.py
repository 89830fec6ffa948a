"""The result of one validation check, as ``afford doctor`` reports it."""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class Check:
    """One named check: whether it passed, and a one-line detail."""

    name: str
    ok: bool
    detail: str
