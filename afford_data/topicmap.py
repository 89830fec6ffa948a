"""Topic maps: rename a foreign bag's topics onto the recording contract while reading.

A topic map is a YAML file with one required key, ``topics``, mapping each foreign topic name to the
contract name it stands for, and an optional ``version`` (only 1 exists)::

    # kinect-rig.yaml: a ROS 1 rig with openni2 topic names
    version: 1
    topics:
      /kinect/rgb/image_color: /camera/color/image_raw
      /kinect/depth_registered/image_raw: /camera/depth/image_raw
      /kinect/rgb/camera_info: /camera/color/camera_info

Names are absolute ROS names. Topics the map does not mention keep their names; a mapped topic that the
bag lacks is ignored, so one map serves every bag of a rig. A file that is not such a mapping, an entry
without a target, two topics mapped onto one name, or a target that collides with a topic the bag already
has raise :class:`afford_data.errors.InputError`.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field
from pathlib import Path

import yaml

from afford_data.errors import InputError

VERSION = 1


@dataclass(frozen=True)
class TopicMap:
    """Foreign topic name → contract topic name."""

    renames: Mapping[str, str] = field(default_factory=dict)
    source: str = "<topic map>"

    def __post_init__(self) -> None:
        for foreign, target in self.renames.items():
            for name in (foreign, target):
                if not isinstance(name, str) or not name.startswith("/"):
                    raise InputError(f"{self.source}: topic names must be absolute strings, "
                                     f"got {name!r} in entry {foreign!r}")
        targets = list(self.renames.values())
        if duplicates := sorted({name for name in targets if targets.count(name) > 1}):
            raise InputError(f"{self.source}: several topics map onto {', '.join(duplicates)}")

    def apply(self, topics: Iterable[str]) -> dict[str, str]:
        """``{bag topic: contract topic}`` for ``topics``; raises when a rename collides."""
        topics = list(topics)
        present = set(topics)
        mapping = {topic: self.renames.get(topic, topic) for topic in topics}
        for foreign, target in mapping.items():
            if target != foreign and target in present and target not in self.renames:
                raise InputError(f"{self.source}: {foreign} maps onto {target}, which the bag already has")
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


def _first_line(exc: Exception) -> str:
    return str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
