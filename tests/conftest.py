"""Shared fixtures: the repository's scenario files."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import pytest

REPO = Path(__file__).resolve().parent.parent
SCENARIOS = REPO / "scenarios"


@pytest.fixture
def scenario_dir() -> Path:
    return SCENARIOS


@pytest.fixture
def map1_dict() -> dict[str, Any]:
    data: dict[str, Any] = json.loads((SCENARIOS / "paper-map1.json").read_text())
    return data
