"""Plan-file fixtures for the ground-link tests."""

from __future__ import annotations

import copy
import json
from pathlib import Path
from typing import Any

FIXTURES = Path(__file__).resolve().parent / "fixtures"
PLAN_300 = FIXTURES / "plan-300.json"
PLAN_6 = FIXTURES / "plan-6.json"


def plan_dict(path: Path = PLAN_6) -> dict[str, Any]:
    data: dict[str, Any] = json.loads(path.read_text())
    return copy.deepcopy(data)
