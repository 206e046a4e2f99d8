"""Architecture rules of STYLE.md: imports point one way, public names are declared."""

from __future__ import annotations

import ast
import importlib
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parent.parent

# package -> top-level modules it may import besides the standard library and itself
ALLOWED = {
    "planners": {"numpy", "scipy", "numba"},
    "vehicle_link": {"pymavlink", "pymap3d"},
    "sim": {"pymavlink", "numpy", "pymap3d"},
    "msf_gcs": {"planners", "vehicle_link", "sim", "numpy", "matplotlib", "mpl_toolkits", "fastapi", "uvicorn",
                "pydantic", "pydantic_settings", "pymap3d", "starlette", "python_motion_planning", "sqlalchemy",
                "alembic", "httpx", "scipy", "cma", "ompl", "distributed", "rvo23d"},
}  # fmt: skip

STDLIB = set(__import__("sys").stdlib_module_names)


def _imports(path: Path) -> set[str]:
    tree = ast.parse(path.read_text(encoding="utf-8"))
    found = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            found.update(alias.name.split(".")[0] for alias in node.names)
        elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
            found.add(node.module.split(".")[0])
    return found


@pytest.mark.parametrize("package", sorted(ALLOWED))
def test_imports_point_one_way(package: str) -> None:
    offenders = []
    for path in sorted((REPO / package).rglob("*.py")):
        for name in _imports(path) - STDLIB - {package, "__future__"}:
            if name not in ALLOWED[package]:
                offenders.append(f"{path.relative_to(REPO)} imports {name}")
    assert offenders == []


@pytest.mark.parametrize("module", ["planners", "vehicle_link", "sim", "msf_gcs"])
def test_public_names_exist(module: str) -> None:
    mod = importlib.import_module(module)
    names = getattr(mod, "__all__", None)
    assert isinstance(names, list)
    missing = [n for n in names if not hasattr(mod, n)]
    assert missing == []


def test_planners_exports_the_api() -> None:
    import planners

    for name in ("load_scenario", "plan", "PlanResult", "PlanStatus", "PLANNERS"):
        assert name in planners.__all__
    assert {"msf-mtpo", "astar", "bidir-astar"} <= set(planners.PLANNERS)
