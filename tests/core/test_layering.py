"""DESIGN.md's layering: `recorder`, `converters` and `learners` depend on `afford_data`, never on each other
(only the pipeline layer in `afford_data` chains them)."""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
PARTS = ("recorder", "converters", "learners")


def imported_packages(path: Path) -> set[str]:
    """The top-level packages ``path`` imports, at module level or inside functions."""
    names: set[str] = set()
    for node in ast.walk(ast.parse(path.read_text(), filename=str(path))):
        if isinstance(node, ast.Import):
            names |= {alias.name.split(".")[0] for alias in node.names}
        elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
            names.add(node.module.split(".")[0])
    return names


def test_the_scan_sees_imports_inside_functions(tmp_path: Path) -> None:
    module = tmp_path / "m.py"
    module.write_text("import numpy\n\ndef f():\n    from learners.kernels import X\n    import recorder.scene\n")
    assert imported_packages(module) == {"numpy", "learners", "recorder"}


@pytest.mark.parametrize("part", PARTS)
def test_a_part_never_imports_another(part: str) -> None:
    others = set(PARTS) - {part}
    offenders = {str(path.relative_to(ROOT)): sorted(imported_packages(path) & others)
                 for path in sorted((ROOT / part).rglob("*.py"))}
    assert {path: found for path, found in offenders.items() if found} == {}
