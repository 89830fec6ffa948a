"""What produced an artefact, and content hashes: recorded so every file says where it came from.

``collect()`` is deterministic on one machine for one checkout: it records versions, the platform and the
git revision, never timestamps or host names, so the same inputs give the same bytes.
"""

from __future__ import annotations

import hashlib
import os
import platform
import subprocess
import tempfile
from importlib import metadata
from pathlib import Path
from typing import Any

import afford_data

KEY_PACKAGES = (
    "mcap", "rosbags", "numpy", "pyarrow", "open3d", "opencv-python-headless", "scikit-learn", "scipy",
    "sapien",
)
_CHUNK = 1 << 20


def collect(extra: dict[str, Any] | None = None) -> dict[str, Any]:
    """Provenance of the running toolkit; ``extra`` (e.g. converter parameters) is merged on top."""
    record: dict[str, Any] = {
        "afford_data": afford_data.__version__,
        "python": platform.python_version(),
        "platform": platform.platform(),
        "packages": {name: package_version(name) for name in KEY_PACKAGES},
        "git": git_revision(Path(afford_data.__file__).resolve().parent),
    }
    record.update(extra or {})
    return record


def package_version(name: str) -> str | None:
    """The installed version of distribution ``name``, or None when it is not installed."""
    try:
        return metadata.version(name)
    except metadata.PackageNotFoundError:
        return None


def git_revision(directory: Path) -> dict[str, Any] | None:
    """``{"revision": sha, "dirty": bool}`` of the git checkout holding ``directory``, or None."""
    try:
        revision = _git(directory, "rev-parse", "HEAD")
        status = _git(directory, "status", "--porcelain", "--untracked-files=no")
    except (OSError, subprocess.CalledProcessError):
        return None
    return {"revision": revision, "dirty": bool(status)}


def _git(directory: Path, *args: str) -> str:
    result = subprocess.run(
        ["git", *args], cwd=directory, capture_output=True, text=True, check=True, timeout=30,
        env={**os.environ, "GIT_OPTIONAL_LOCKS": "0"},
    )
    return result.stdout.strip()


def sha256_bytes(data: bytes) -> str:
    """Hex sha256 of ``data``."""
    return hashlib.sha256(data).hexdigest()


def sha256_file(path: str | os.PathLike[str]) -> str:
    """Hex sha256 of the file at ``path``, read in chunks."""
    digest = hashlib.sha256()
    with open(path, "rb") as stream:
        while chunk := stream.read(_CHUNK):
            digest.update(chunk)
    return digest.hexdigest()


def write_atomic(path: str | os.PathLike[str], data: bytes) -> str:
    """Write ``data`` to ``path`` through a temporary file in the same directory and a rename.

    A reader never sees a partial file. Returns the sha256 of ``data``.
    """
    target = Path(path)
    target.parent.mkdir(parents=True, exist_ok=True)
    descriptor, temporary = tempfile.mkstemp(prefix=f".{target.name}.", suffix=".tmp", dir=target.parent)
    try:
        with os.fdopen(descriptor, "wb") as stream:
            stream.write(data)
            stream.flush()
            os.fsync(stream.fileno())
        os.chmod(temporary, 0o644)
        os.replace(temporary, target)
    except BaseException:
        Path(temporary).unlink(missing_ok=True)
        raise
    return sha256_bytes(data)
