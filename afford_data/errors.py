"""The project's exception hierarchy: the CLI turns any ``AffordError`` into one line and exit 2."""

from __future__ import annotations


class AffordError(Exception):
    """Base class of every error the toolkit reports to a user (bad input, bad usage)."""

    exit_code = 2


class InputError(AffordError):
    """A file or directory that cannot be read as what it claims to be."""


class ProtocolUnavailable(AffordError):
    """A protocol id that is unknown, or whose module for a part is not implemented yet."""


class ValidationFailed(AffordError):
    """A table, split or recording that does not satisfy its contract."""

    exit_code = 1
