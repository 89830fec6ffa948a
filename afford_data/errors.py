"""The project's exception hierarchy: the CLI turns any ``AffordError`` into one line and exit 2.

Exit codes of ``afford``: 0 success; 1 a check failed (``doctor``) or some trials failed (``convert``);
2 bad usage or input, refused with nothing written; 70 (``EX_SOFTWARE``) an unexpected exception, a bug;
130 interrupted.
"""

from __future__ import annotations

EX_SOFTWARE = 70
"""Exit status of an unexpected exception (sysexits.h), distinct from every status a verb answers."""


class AffordError(Exception):
    """Base class of every error the toolkit reports to a user (bad input, bad usage)."""

    exit_code = 2


class InputError(AffordError):
    """A file or directory that cannot be read as what it claims to be."""


class ProtocolUnavailable(AffordError):
    """A protocol id that is unknown, or whose module for a part is not implemented yet."""


class ValidationFailed(AffordError):
    """A table, split or recording that does not satisfy its contract."""
