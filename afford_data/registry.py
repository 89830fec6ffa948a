"""The one place protocols are registered: their paper, and the module implementing each part.

``recorder``, ``converters`` and ``learners`` never import each other; the CLI finds a protocol's module
for a part here and imports it lazily, so a missing part is a clear message rather than an ImportError.
What is a protocol's own beyond its three modules is declared in them (optional attributes, found with
:func:`declaring`) or in companion modules ``<part>.<protocol>_<aspect>`` (:func:`companion`), never here.
"""

from __future__ import annotations

import importlib
import importlib.util
from dataclasses import dataclass
from types import ModuleType

from afford_data.errors import ProtocolUnavailable

PARTS = ("recorder", "converters", "learners")


@dataclass(frozen=True)
class Protocol:
    """A registered protocol: its id, the paper it rebuilds, and a one-line summary."""

    id: str
    paper: str
    summary: str


PROTOCOLS: dict[str, Protocol] = {
    p.id: p
    for p in (
        Protocol("ridge2009", "papers/ridge2009-unsupervised-object-affordances.txt",
                 "arm pushes 8 household objects; SOM on effects, SVM on object properties"),
        Protocol("ridge2013", "papers/ridge2013-action-grounded-push-affordances.txt",
                 "tracked fingertip pushes 5 objects from 5 contact regions; self-supervised multi-view LVQ"),
        Protocol("hermans2011", "papers/hermans2011-affordances-via-attributes.txt",
                 "mobile robot tries 7 behaviours on 6 object categories; attribute-based affordances"),
        Protocol("mar2015", "papers/mar2015-grasp-dependent-tool-affordances.txt",
                 "a hand pulls a cube with 7 tools in 3 grasps; k-means categories, SVM on 75 contour features"),
    )
}


def get(protocol_id: str) -> Protocol:
    """The registered protocol ``protocol_id``, or a ProtocolUnavailable naming the known ids."""
    try:
        return PROTOCOLS[protocol_id]
    except KeyError:
        raise ProtocolUnavailable(
            f"unknown protocol {protocol_id!r}; known protocols: {', '.join(PROTOCOLS)}"
        ) from None


def module(protocol_id: str, part: str) -> ModuleType:
    """The module ``<part>.<protocol_id>``, or ProtocolUnavailable saying which protocols have that part."""
    name = _module_name(protocol_id, part)
    try:
        return importlib.import_module(name)
    except ModuleNotFoundError as error:
        if error.name != name:
            raise
        raise ProtocolUnavailable(
            f"protocol {protocol_id!r} has no {part} module yet; available for {part}: "
            f"{', '.join(available(part)) or 'none'}"
        ) from None


def available(part: str) -> list[str]:
    """Protocol ids whose module for ``part`` exists."""
    return [pid for pid in PROTOCOLS if importlib.util.find_spec(f"{part}.{pid}") is not None]


def declaring(part: str, name: str) -> list[str]:
    """Protocol ids whose module for ``part`` declares the attribute ``name`` (each such module is imported)."""
    return [pid for pid in available(part) if hasattr(module(pid, part), name)]


def companion(protocol_id: str, part: str, aspect: str) -> ModuleType | None:
    """The optional module ``<part>.<protocol_id>_<aspect>`` (``recorder.mar2015_online``), None when the
    protocol has none."""
    name = _module_name(protocol_id, part, f"_{aspect}")
    return importlib.import_module(name) if importlib.util.find_spec(name) is not None else None


def _module_name(protocol_id: str, part: str, suffix: str = "") -> str:
    get(protocol_id)
    if part not in PARTS:
        raise ValueError(f"part must be one of {PARTS}, got {part!r}")
    return f"{part}.{protocol_id}{suffix}"
