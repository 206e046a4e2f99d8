"""``/v1/scenarios``, and the one definition of a valid scenario: the API's verdict is ``load_scenario``'s."""

from __future__ import annotations

import copy
import json
import math
from typing import Any

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from msf_gcs.api.validation import DEFAULT_LIMITS, MAX_GRID_CELLS, MAX_OBSTACLES
from planners import load_scenario
from planners.admission import lattice_size
from tests.msf_gcs.api.helpers import SCENARIOS, client, scenario_doc
from tests.planners.test_scenario import BAD_INPUTS, _mutated


@pytest.fixture(scope="module")
def api(tmp_path_factory: pytest.TempPathFactory):  # type: ignore[no-untyped-def]
    with client(f"sqlite:///{tmp_path_factory.mktemp('scenarios') / 's.db'}") as test_client:
        yield test_client


def test_store_is_idempotent_by_content(api) -> None:  # type: ignore[no-untyped-def]
    doc = scenario_doc("paper-map2")
    first = api.post("/v1/scenarios", json=doc)
    assert first.status_code == 201
    assert first.headers["location"] == f"/v1/scenarios/{first.json()['id']}"
    again = api.post("/v1/scenarios", json=doc)
    assert (again.status_code, again.json()["id"]) == (200, first.json()["id"])
    stored = api.get(first.headers["location"])
    assert load_scenario(stored.json()) == load_scenario(doc)
    assert first.json()["id"] in [s["id"] for s in api.get("/v1/scenarios").json()["items"]]


def test_delete_refuses_while_a_plan_uses_it(api) -> None:  # type: ignore[no-untyped-def]
    created = api.post("/v1/scenarios", json=scenario_doc("paper-map1")).json()
    plan = api.post("/v1/plans", json={"scenario_id": created["id"], "planner": "astar"})
    assert plan.status_code == 201
    refused = api.delete(f"/v1/scenarios/{created['id']}")
    assert (refused.status_code, refused.json()["type"]) == (409, "/problems/scenario-in-use")
    doc = scenario_doc("paper-map3")
    other = api.post("/v1/scenarios", json=doc).json()
    assert api.delete(f"/v1/scenarios/{other['id']}").status_code == 204
    assert api.get(f"/v1/scenarios/{other['id']}").status_code == 404


def _verdict_api(api: Any, doc: Any) -> tuple[bool, str | None]:
    """The API's verdict; a valid scenario over the service's resource limits (``scenario-too-large``: grid cells,
    obstacle count) counts as valid here, and the limit itself is checked to be the reason."""
    response = api.post("/v1/scenarios", json=doc)
    if response.status_code in (200, 201):
        return True, None
    assert response.status_code == 422, response.text
    assert response.headers["content-type"] == "application/problem+json"
    problem = response.json()
    if problem["type"] == "/problems/scenario-too-large":
        scenario = load_scenario(doc)
        size = lattice_size(scenario)
        too_big = size.nodes > MAX_GRID_CELLS or size.bytes > DEFAULT_LIMITS.max_bytes
        assert too_big or len(scenario.obstacles) > MAX_OBSTACLES, problem
        return True, None
    return False, problem["errors"][0]["pointer"]


def _verdict_core(doc: Any) -> tuple[bool, str | None]:
    from msf_gcs.api.body import field_pointer

    try:
        load_scenario(doc)
    except ValueError as error:
        return False, field_pointer(str(error).partition(": ")[0])
    return True, None


def test_corpus_gets_the_same_verdict_as_load_scenario(api) -> None:  # type: ignore[no-untyped-def]
    base = scenario_doc("paper-map1")
    corpus = [json.loads(p.read_text()) for p in sorted(SCENARIOS.glob("*.json"))]
    finite = [
        (path, value) for path, value, _ in BAD_INPUTS if not (isinstance(value, float) and not math.isfinite(value))
    ]
    corpus += [_mutated(base, path, value) for path, value in finite]  # NaN and Infinity: test_edge.py
    assert len(corpus) >= 25
    for doc in corpus:
        assert _verdict_api(api, doc) == _verdict_core(doc), doc.get("name")


_FIELDS = [
    ("resolution_m",),
    ("start",),
    ("goal",),
    ("bounds", "max"),
    ("home", "lat_deg"),
    ("vehicle", "radius_m"),
    ("vehicle", "max_pitch_deg"),
    ("obstacles", 0, "radius"),
    ("obstacles", 0, "type"),
    ("name",),
    ("frame",),
]
_VALUES = st.one_of(
    st.none(),
    st.booleans(),
    st.integers(-100, 100),
    st.floats(-1e3, 1e3, allow_nan=False),
    st.text(max_size=5),
    st.lists(st.floats(-30, 60, allow_nan=False), max_size=4),
)


@settings(max_examples=60, deadline=None, derandomize=True, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(field=st.sampled_from(_FIELDS), value=_VALUES)
def test_random_mutations_get_the_same_verdict(api, field: tuple[Any, ...], value: Any) -> None:  # type: ignore[no-untyped-def]
    doc = _mutated(copy.deepcopy(scenario_doc("paper-map1")), field, value)
    assert _verdict_api(api, doc) == _verdict_core(doc)


HOSTILE = [
    (
        {"obstacles": [{"type": "box", "min": [5, 5, 0], "max": [8, 8, 1e308]}]},
        "invalid-scenario",
        "/obstacles/0/max/2",
    ),
    ({"resolution_m": 1e-6}, "invalid-scenario", "/resolution_m"),
    ({"bounds": {"min": [0, 0, 0], "max": [1e12, 1e12, 20]}}, "invalid-scenario", "/bounds/max/0"),
    ({"bounds": {"min": [0, 0, 0], "max": [100_000, 100_000, 100]}}, "scenario-too-large", "/resolution_m"),
]


@pytest.mark.parametrize(("change", "slug", "where"), HOSTILE)
def test_hostile_scenarios_are_422_with_the_pointer(api, change: dict[str, Any], slug: str, where: str) -> None:  # type: ignore[no-untyped-def]
    doc = {**scenario_doc("paper-map1"), **change}
    for route, body, prefix in (("/v1/scenarios", doc, ""), ("/v1/plans", {"scenario": doc}, "/scenario")):
        response = api.post(route, json=body)
        assert response.status_code == 422, response.text
        problem = response.json()
        assert problem["type"] == f"/problems/{slug}"
        assert problem["errors"][0]["pointer"] == prefix + where
        assert "\n" not in problem["detail"]


def test_lattice_limit_is_a_setting(tmp_path: Any) -> None:
    with client(f"sqlite:///{tmp_path / 'l.db'}", max_lattice_nodes=1000) as small:
        response = small.post("/v1/scenarios", json=scenario_doc("paper-map1"))
        assert response.status_code == 422
        problem = response.json()
        assert problem["type"] == "/problems/scenario-too-large"
        assert problem["errors"][0]["pointer"] == "/resolution_m"
        assert "exceeds the limit of 1000 nodes" in problem["detail"]


def test_nan_in_the_text_gets_the_detail_load_scenario_gives(api, tmp_path: Any) -> None:  # type: ignore[no-untyped-def]
    text = json.dumps(scenario_doc("paper-map1")).replace('"start": [', '"start": [2.0, NaN, ', 1)
    path = tmp_path / "nan.json"
    path.write_text(text)
    with pytest.raises(ValueError) as info:
        load_scenario(path)
    field, _, detail = str(info.value).partition(": ")
    response = api.post("/v1/scenarios", content=text, headers={"content-type": "application/json"})
    assert response.status_code == 422
    assert response.json()["errors"] == [{"pointer": "/start/1", "detail": detail}]
    assert field == "start[1]"


def test_serve_options_set_the_budget_and_the_lattice_limit() -> None:
    from msf_gcs.cli import build_parser
    from msf_gcs.cli.serve_cmd import build_settings

    args = build_parser().parse_args(["serve", "--plan-budget-s", "3", "--max-lattice-nodes", "5000"])
    settings = build_settings(args)
    assert (settings.plan_budget_s, settings.lattice_limits.max_nodes) == (3.0, 5000)
    with pytest.raises(ValueError, match=r"^--max-lattice-nodes: Input should be greater than or equal to 1000"):
        build_settings(build_parser().parse_args(["serve", "--max-lattice-nodes", "5"]))
