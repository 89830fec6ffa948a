"""Topic maps: rename a foreign bag's topics onto the recording contract while reading.

A topic map is a YAML file with one required key, ``topics``, mapping each foreign topic name to the
contract name it stands for, and an optional ``version`` (only 1 exists)::

    # kinect-rig.yaml: a ROS 1 rig with openni2 topic names
    version: 1
    topics:
      /kinect/rgb/image_color: /camera/color/image_raw
      /kinect/depth_registered/image_raw: /camera/depth/image_raw
      kinect/rgb/camera_info: /camera/color/camera_info   # a ROS 1 relative name

Names are ROS names, absolute or relative: a relative name (``groundtruth``, as ROS 1 bags may record) is
taken from the root namespace (``/groundtruth``); a private name (``~name``) is refused, since it depends on
the node that recorded it. Read through a map, every topic of a bag has its absolute name. Topics the map
does not mention keep their names; a mapped topic that the bag lacks is ignored, so one map serves every bag
of a rig. A file that is not such a mapping, an entry without a target, two topics mapped onto one name, or
a target that collides with a topic the bag already has raise :class:`afford_data.errors.InputError`.

Whether a mapped topic's message type can serve the contract topic it is mapped onto depends on the
protocol that reads it: each converter module declares ``TOPICS`` (contract topic → the message types it
reads there) and ``GROUNDTRUTH_TOPICS`` (simulator truth it never reads); :func:`type_errors` compares a
bag with them, :func:`preview` shows a map applied to a bag (``afford info BAG --topic-map M``), and
:func:`contract_text` lists a protocol's topics (``afford convert --protocol P --list-topics``).
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import yaml

from afford_data import registry
from afford_data.errors import InputError

VERSION = 1


def absolute(name: object, source: str = "<topic map>") -> str:
    """``name`` as an absolute ROS name (a relative name is resolved in the root namespace)."""
    if not isinstance(name, str) or not name.strip("/ "):
        raise InputError(f"{source}: topic names must be non-empty strings, got {name!r}")
    if name.startswith("~"):
        raise InputError(f"{source}: {name!r} is a private name, which depends on the node that recorded "
                         "it; write it absolute or relative")
    return name if name.startswith("/") else f"/{name}"


@dataclass(frozen=True)
class TopicMap:
    """Foreign topic name → contract topic name (both kept absolute)."""

    renames: Mapping[str, str] = field(default_factory=dict)
    source: str = "<topic map>"

    def __post_init__(self) -> None:
        renames: dict[str, str] = {}
        for foreign, target in self.renames.items():
            name = absolute(foreign, self.source)
            if name in renames:
                raise InputError(f"{self.source}: {foreign!r} names {name} twice")
            renames[name] = absolute(target, self.source)
        targets = list(renames.values())
        if duplicates := sorted({name for name in targets if targets.count(name) > 1}):
            raise InputError(f"{self.source}: several topics map onto {', '.join(duplicates)}")
        object.__setattr__(self, "renames", renames)

    def apply(self, topics: Iterable[str]) -> dict[str, str]:
        """``{bag topic: contract topic}`` for ``topics``; raises when two topics end up with one name."""
        mapping: dict[str, str] = {}
        owners: dict[str, str] = {}
        for topic in topics:
            name = topic if topic.startswith(("/", "~")) or not topic else f"/{topic}"
            mapping[topic] = target = self.renames.get(name, name)
            other = owners.setdefault(target, topic)
            if other == topic:
                continue
            renamed = [t for t in (other, topic) if mapping[t] != (t if t.startswith("/") else f"/{t}")]
            if len(renamed) == 1:
                kept = other if renamed[0] == topic else topic
                raise InputError(f"{self.source}: {renamed[0]} maps onto {target}, which the bag already has"
                                 f"{'' if kept == target else f' (as {kept})'}")
            raise InputError(f"{self.source}: the bag has both {other} and {topic}, one name ({target}) "
                             "through the map")
        return mapping


def load_topic_map(path: str | Path) -> TopicMap:
    """Read a topic map YAML file (format in the module docstring)."""
    path = Path(path)
    try:
        document = yaml.safe_load(path.read_text(encoding="utf-8"))
    except OSError as exc:
        raise InputError(f"cannot read topic map {path}: {exc.strerror or exc}") from None
    except (yaml.YAMLError, UnicodeDecodeError) as exc:
        raise InputError(f"topic map {path} is not valid YAML: {_first_line(exc)}") from None
    if not isinstance(document, dict) or not isinstance(document.get("topics"), dict):
        raise InputError(f"topic map {path} must be a mapping with a 'topics' mapping "
                         "of foreign name → contract name")
    if unknown := sorted(set(document) - {"topics", "version"}):
        raise InputError(f"topic map {path}: unknown keys {', '.join(map(str, unknown))}")
    if document.get("version", VERSION) != VERSION:
        raise InputError(f"topic map {path}: version {document['version']!r} is not supported "
                         f"(only {VERSION})")
    topics = document["topics"]
    if missing := [str(name) for name, target in topics.items() if target in (None, "")]:
        raise InputError(f"topic map {path}: no target for {', '.join(missing)}")
    return TopicMap(renames=dict(topics), source=f"topic map {path}")


# --- the contract each protocol reads -------------------------------------------------------------


def type_errors(topics: Mapping[str, str], contract: Mapping[str, Sequence[str]],
                sources: Mapping[str, str] | None = None) -> list[str]:
    """Why each topic of ``topics`` (``{name: type}``, after the map) cannot serve the contract topic of
    that name; ``sources`` (``{contract name: bag name}``) names the bag's own topic of a renamed one."""
    sources = sources or {}
    errors = []
    for topic, accepted in contract.items():
        actual = topics.get(topic)
        if actual is None or actual in accepted:
            continue
        wanted = " or ".join(accepted)
        if sources.get(topic, topic) != topic:
            errors.append(f"{sources[topic]} ({actual}) cannot serve {topic} ({wanted})")
        else:
            errors.append(f"{topic} carries {actual}, not {wanted}")
    return errors


def contracts() -> dict[str, Any]:
    """``{protocol: converter module}`` of every protocol with a converter (each declares ``TOPICS``)."""
    return {protocol: registry.module(protocol, "converters") for protocol in registry.available("converters")}


def contract_text(protocol: str) -> str:
    """The topics ``protocol``'s converter reads, with their types, and the simulator-only ground truth."""
    module = registry.module(protocol, "converters")
    width = max(map(len, [*module.TOPICS, *module.GROUNDTRUTH_TOPICS]))
    lines = [f"{protocol} reads these topics (a bag carries them under these names, or renamed by --topic-map):"]
    lines += [f"  {topic:<{width}}  {' or '.join(types)}" for topic, types in module.TOPICS.items()]
    lines.append("simulator-only ground truth (recorded for the tests; never read, a real robot needs none):")
    lines += [f"  {topic:<{width}}  {typename}" for topic, typename in module.GROUNDTRUTH_TOPICS.items()]
    return "\n".join(lines)


def preview(bag_path: str | Path, map_path: str | Path) -> dict[str, Any]:
    """What reading ``bag_path`` through the topic map ``map_path`` gives: the renamed topics, the map's
    entries the bag lacks, and per protocol the contract topics still missing. Raises InputError when a
    renamed topic's type cannot serve its contract topic in a protocol that reads it."""
    from afford_data.reader import open_bag  # the reader imports this module

    topic_map = load_topic_map(map_path)
    with open_bag(bag_path) as bag:
        raw = dict(bag.topics)
    names = topic_map.apply(raw)
    mapped = {names[topic]: typename for topic, typename in raw.items()}
    sources = {names[topic]: topic for topic in raw}
    protocols = {}
    for protocol, module in contracts().items():
        if errors := type_errors(mapped, module.TOPICS, sources):
            raise InputError(f"{topic_map.source}: {errors[0]} (read by {protocol})")
        missing = [topic for topic in module.TOPICS if topic not in mapped]
        protocols[protocol] = {"ready": not missing, "missing": missing}
    present = {absolute(topic) for topic in raw}
    return {
        "path": str(map_path),
        "renamed": [{"topic": topic, "as": names[topic], "type": raw[topic]}
                    for topic in sorted(raw) if names[topic] != topic],
        "not_in_bag": sorted(name for name in topic_map.renames if name not in present),
        "protocols": protocols,
    }


def _first_line(exc: Exception) -> str:
    return str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
