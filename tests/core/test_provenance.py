"""Provenance records and content hashes."""

from __future__ import annotations

import hashlib
import json
import platform
import subprocess
from pathlib import Path

import afford_data
from afford_data.provenance import KEY_PACKAGES, collect, git_revision, sha256_bytes, sha256_file, write_atomic


def test_collect_records_versions_and_revision_deterministically() -> None:
    first, second = collect({"converter": {"window": 3}}), collect({"converter": {"window": 3}})
    assert json.dumps(first, sort_keys=True) == json.dumps(second, sort_keys=True)
    assert first["afford_data"] == afford_data.__version__
    assert first["python"] == platform.python_version()
    assert set(first["packages"]) == set(KEY_PACKAGES)
    assert first["packages"]["numpy"] and first["packages"]["pyarrow"] and first["packages"]["scikit-learn"]
    assert first["converter"] == {"window": 3}
    assert platform.node() not in json.dumps(first)
    package_dir = Path(afford_data.__file__).resolve().parent
    head = subprocess.run(["git", "rev-parse", "HEAD"], cwd=package_dir, capture_output=True, text=True)
    if head.returncode == 0:
        assert first["git"]["revision"] == head.stdout.strip()
        assert isinstance(first["git"]["dirty"], bool)


def test_git_revision_is_none_outside_a_checkout(tmp_path: Path) -> None:
    assert git_revision(tmp_path) is None


def test_hashes_and_atomic_writes(tmp_path: Path) -> None:
    data = bytes(range(256)) * 5000
    path = tmp_path / "sub" / "f.bin"
    assert write_atomic(path, data) == hashlib.sha256(data).hexdigest() == sha256_bytes(data) == sha256_file(path)
    assert write_atomic(path, b"x") == sha256_file(path)
    assert [p.name for p in path.parent.iterdir()] == ["f.bin"]
