"""Package rules: imports point one way (STYLE rule 1) and the public API is what ``__all__`` says."""

from __future__ import annotations

import ast
import importlib
import sys
from pathlib import Path

import vehicle_link

PACKAGE = Path(vehicle_link.__file__).resolve().parent
ALLOWED_THIRD_PARTY = {"pymavlink", "pymap3d"}


def _imported_roots(path: Path) -> set[str]:
    roots = set()
    for node in ast.walk(ast.parse(path.read_text(), str(path))):
        if isinstance(node, ast.Import):
            roots.update(alias.name.split(".")[0] for alias in node.names)
        elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
            roots.add(node.module.split(".")[0])
    return roots


def test_vehicle_link_imports_only_pymavlink_pymap3d_and_the_stdlib() -> None:
    modules = sorted(PACKAGE.glob("*.py"))
    assert len(modules) > 10
    for module in modules:
        forbidden = _imported_roots(module) - ALLOWED_THIRD_PARTY - set(sys.stdlib_module_names) - {"vehicle_link"}
        assert not forbidden, f"{module.name} imports {sorted(forbidden)}"


def test_the_import_checker_catches_a_forbidden_import(tmp_path: Path) -> None:
    bad = tmp_path / "bad.py"
    bad.write_text("import numpy\nfrom planners.scenario import Scenario\nfrom fastapi import FastAPI\n")
    assert _imported_roots(bad) == {"numpy", "planners", "fastapi"}


def test_public_api_matches_all() -> None:
    exported = set(vehicle_link.__all__)
    assert len(exported) == len(vehicle_link.__all__)
    assert all(hasattr(vehicle_link, name) for name in exported)
    for module in sorted(PACKAGE.glob("*.py")):
        if module.stem == "__init__":
            continue
        mod = importlib.import_module(f"vehicle_link.{module.stem}")
        assert hasattr(mod, "__all__"), f"{module.name} has no __all__"
        assert all(hasattr(mod, name) for name in mod.__all__), module.name
