"""Shared fixtures: the repository's scenario files; the hypothesis profile of the test run.

The property tests run derandomized (the same examples on every run, so a CI run can be repeated exactly); the
long fuzz runs with fresh random examples are the benchmarks (``benchmarks/planner_fuzz.py``, ``gateway_fuzz.py``).
``HYPOTHESIS_PROFILE=explore`` runs the suite with random examples instead."""

from __future__ import annotations

import json
import os
from pathlib import Path
from typing import Any

import pytest
from hypothesis import settings

settings.register_profile("ci", derandomize=True, print_blob=True)
settings.register_profile("explore", derandomize=False, print_blob=True)
settings.load_profile(os.environ.get("HYPOTHESIS_PROFILE", "ci"))

REPO = Path(__file__).resolve().parent.parent
SCENARIOS = REPO / "scenarios"


@pytest.fixture
def scenario_dir() -> Path:
    return SCENARIOS


@pytest.fixture
def map1_dict() -> dict[str, Any]:
    data: dict[str, Any] = json.loads((SCENARIOS / "paper-map1.json").read_text())
    return data
