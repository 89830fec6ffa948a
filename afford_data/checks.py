"""The result of one validation check, as ``afford doctor`` reports it."""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class Check:
    """One named check: whether it passed, and a one-line detail. ``subject`` names the file a check of a
    whole (a session's trial) is about, so that a summary can count the checks of one name."""

    name: str
    ok: bool
    detail: str
    subject: str | None = None
    skipped: bool = False
    """True when there was nothing to check (``ok`` then asserts nothing; ``detail`` says why)."""

    @property
    def label(self) -> str:
        """``subject: name``, or the name alone."""
        return f"{self.subject}: {self.name}" if self.subject else self.name
