"""``sim`` imports only pymavlink, numpy, pymap3d and the standard library (never the planner or the link)."""

from __future__ import annotations

import ast
import sys
from pathlib import Path

import sim

ALLOWED = {"numpy", "pymavlink", "pymap3d", "sim"}


def _imported_roots(path: Path) -> set[str]:
    roots: set[str] = set()
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
        if isinstance(node, ast.Import):
            roots.update(alias.name.split(".")[0] for alias in node.names)
        elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
            roots.add(node.module.split(".")[0])
    return roots


def test_sim_imports_only_allowed_packages() -> None:
    package = Path(sim.__file__).parent
    files = sorted(package.glob("*.py"))
    assert len(files) >= 10
    for path in files:
        forbidden = {r for r in _imported_roots(path) if r not in ALLOWED and r not in sys.stdlib_module_names}
        assert not forbidden, f"{path.name} imports {sorted(forbidden)}"


def test_the_checker_sees_a_forbidden_import(tmp_path: Path) -> None:
    bad = tmp_path / "bad.py"
    bad.write_text("import planners.scenario\nfrom vehicle_link import x\n")
    assert _imported_roots(bad) == {"planners", "vehicle_link"}


def test_public_api_names_exist() -> None:
    for name in sim.__all__:
        assert hasattr(sim, name), name
