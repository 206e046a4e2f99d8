"""The JSON edge: size, media type, malformed JSON and non-finite numbers, all answered as problem+json."""

from __future__ import annotations

import pytest

from tests.msf_gcs.api.helpers import client, scenario_doc

PROBLEM = "application/problem+json"


@pytest.fixture(scope="module")
def api(tmp_path_factory: pytest.TempPathFactory):  # type: ignore[no-untyped-def]
    url = f"sqlite:///{tmp_path_factory.mktemp('edge') / 'edge.db'}"
    with client(url, max_body_bytes=64 * 1024) as test_client:
        yield test_client


@pytest.mark.parametrize(
    ("text", "pointer", "token"),
    [
        ('{"format": NaN}', "/format", "NaN"),
        ('{"a": {"b": [1, 2, Infinity]}}', "/a/b/2", "Infinity"),
        ('{"x": -Infinity}', "/x", "-Infinity"),
        ('{"obstacles": [{"radius": 1e999}]}', "/obstacles/0/radius", "inf"),
    ],
)
def test_non_finite_number_is_422_with_its_pointer(api, text: str, pointer: str, token: str) -> None:  # type: ignore[no-untyped-def]
    for route in ("/v1/scenarios", "/v1/plans"):
        response = api.post(route, content=text, headers={"content-type": "application/json"})
        assert response.status_code == 422
        assert response.headers["content-type"] == PROBLEM
        body = response.json()
        assert body["type"] == "/problems/non-finite-number"
        assert body["errors"] == [{"pointer": pointer, "detail": f"{token} is not a finite number"}]


def test_body_over_the_limit_is_413(api) -> None:  # type: ignore[no-untyped-def]
    big = b'{"name": "' + b"x" * 70_000 + b'"}'
    response = api.post("/v1/scenarios", content=big, headers={"content-type": "application/json"})
    assert (response.status_code, response.headers["content-type"]) == (413, PROBLEM)

    def chunks():  # type: ignore[no-untyped-def]
        for _ in range(20):
            yield b" " * 4096  # no Content-Length: counted while reading

    response = api.post("/v1/scenarios", content=chunks(), headers={"content-type": "application/json"})
    assert response.status_code == 413


def test_other_media_types_are_415_and_broken_json_400(api) -> None:  # type: ignore[no-untyped-def]
    response = api.post("/v1/scenarios", content=b"format: x", headers={"content-type": "text/yaml"})
    assert (response.status_code, response.json()["type"]) == (415, "/problems/unsupported-media-type")
    response = api.post("/v1/scenarios", content=b'{"format": ', headers={"content-type": "application/json"})
    assert (response.status_code, response.json()["type"]) == (400, "/problems/malformed-json")
    assert "Traceback" not in response.text


def test_unknown_routes_and_methods_are_problems(api) -> None:  # type: ignore[no-untyped-def]
    assert api.get("/v1/nothing").headers["content-type"] == PROBLEM
    response = api.put("/v1/scenarios", json=scenario_doc())
    assert (response.status_code, response.headers["content-type"]) == (405, PROBLEM)


def test_health_and_readiness(api) -> None:  # type: ignore[no-untyped-def]
    assert api.get("/healthz").json() == {"status": "ok"}
    ready = api.get("/readyz")
    assert ready.status_code == 200
    assert ready.json() == {"ready": True, "database": True, "planning_pool": True, "vehicles": {}}


def test_docs_page_uses_local_assets_only(api) -> None:  # type: ignore[no-untyped-def]
    page = api.get("/docs").text
    assert "/static/docs/swagger-ui-bundle.js" in page
    assert "cdn" not in page.lower() and "https://" not in page.replace("https://validator", "")
    assert api.get("/static/docs/swagger-ui-bundle.js").status_code == 200
    assert api.get("/openapi.json").json()["components"]["schemas"]["ScenarioDoc"]["properties"]["format"]
