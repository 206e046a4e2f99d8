"""API keys: created by the CLI (shown once, stored hashed), required once one exists, scopes per route, a per-key
rate limit, and ``serve`` refusing a public address without keys."""

from __future__ import annotations

import hashlib

import pytest
import sqlalchemy as sa

from msf_gcs.cli import main
from tests.msf_gcs.api.helpers import client, scenario_doc


def _create(db: str, capsys: pytest.CaptureFixture[str], scopes: str) -> str:
    assert main(["keys", "create", "--name", f"test {scopes}", "--scopes", scopes, "--db", db]) == 0
    key = capsys.readouterr().out.splitlines()[0]
    assert key.startswith("msf_")
    return key


def test_keys_are_stored_as_hashes_and_enforced(sqlite_url: str, capsys: pytest.CaptureFixture[str]) -> None:
    reader = _create(sqlite_url, capsys, "read")
    planner = _create(sqlite_url, capsys, "read,plan")
    engine = sa.create_engine(sqlite_url)
    with engine.connect() as connection:
        stored = connection.execute(sa.text("SELECT sha256 FROM api_keys")).scalars().all()
    engine.dispose()
    assert hashlib.sha256(reader.encode()).hexdigest() in stored
    assert reader not in stored and planner not in stored
    with client(sqlite_url) as api:
        missing = api.get("/v1/scenarios")
        assert (missing.status_code, missing.headers["www-authenticate"]) == (401, "APIKey")
        assert missing.headers["content-type"] == "application/problem+json"
        assert api.get("/v1/scenarios", headers={"X-API-Key": "msf_wrong"}).status_code == 401
        assert api.get("/v1/scenarios", headers={"X-API-Key": reader}).status_code == 200
        denied = api.post("/v1/scenarios", json=scenario_doc(), headers={"X-API-Key": reader})
        assert (denied.status_code, denied.json()["type"]) == (403, "/problems/forbidden")
        assert api.post("/v1/scenarios", json=scenario_doc(), headers={"X-API-Key": planner}).status_code == 201
        assert api.get("/healthz").status_code == 200  # health stays open


def test_rate_limit_is_429_with_retry_after(sqlite_url: str, capsys: pytest.CaptureFixture[str]) -> None:
    key = _create(sqlite_url, capsys, "read")
    with client(sqlite_url, rate_per_s=1.0, rate_burst=3) as api:
        codes = [api.get("/v1/scenarios", headers={"X-API-Key": key}).status_code for _ in range(5)]
        assert codes == [200, 200, 200, 429, 429]
        limited = api.get("/v1/scenarios", headers={"X-API-Key": key})
        assert int(limited.headers["retry-after"]) >= 1
        assert limited.json()["type"] == "/problems/rate-limited"


def test_revoked_key_is_refused(sqlite_url: str, capsys: pytest.CaptureFixture[str]) -> None:
    key = _create(sqlite_url, capsys, "read")
    _create(sqlite_url, capsys, "admin")  # keys stay required after the revoke
    assert main(["keys", "list", "--db", sqlite_url]) == 0
    key_id = next(line.split()[0] for line in capsys.readouterr().out.splitlines() if "test read " in line)
    assert main(["keys", "revoke", key_id, "--db", sqlite_url]) == 0
    with client(sqlite_url) as api:
        assert api.get("/v1/scenarios", headers={"X-API-Key": key}).status_code == 401


def test_serve_refuses_a_public_address_without_keys(sqlite_url: str, capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["serve", "--http", "0.0.0.0:0", "--db", sqlite_url]) == 2
    error = capsys.readouterr().err
    assert "not a loopback address and no API key exists" in error
    assert main(["keys", "create", "--name", "x", "--scopes", "fly,teleport", "--db", sqlite_url]) == 2
    assert "--scopes: unknown scope 'teleport'" in capsys.readouterr().err
    assert main(["serve", "--http", "localhost:99999", "--db", sqlite_url]) == 2
    assert "--http" in capsys.readouterr().err


def test_post_plans_checks_keys_scopes_and_rate_as_every_route(
    sqlite_url: str, capsys: pytest.CaptureFixture[str]
) -> None:
    """``POST /v1/plans`` is answered by ``PlanFastPath`` (not FastAPI's dependencies): the same 401, 403, 429,
    422 and 201 answers, problem bodies naming the path, and a body the edge did not parse left to the route."""
    reader = _create(sqlite_url, capsys, "read")
    planner = _create(sqlite_url, capsys, "read,plan")
    with client(sqlite_url, rate_per_s=0.01, rate_burst=4) as api:  # 4 calls of the key, then 429
        scenario_id = api.post("/v1/scenarios", json=scenario_doc(), headers={"X-API-Key": planner}).json()["id"]
        missing = api.post("/v1/plans", json={"scenario_id": scenario_id})
        assert (missing.status_code, missing.headers["www-authenticate"]) == (401, "APIKey")
        assert missing.headers["content-type"] == "application/problem+json"
        assert missing.json() == {
            "type": "/problems/unauthorized",
            "title": "Unauthorized",
            "status": 401,
            "detail": "this route needs an API key in the X-API-Key header",
            "instance": "/v1/plans",
        }
        assert api.post("/v1/plans", json={"scenario_id": scenario_id}, headers={"X-API-Key": ""}).status_code == 401
        denied = api.post("/v1/plans", json={"scenario_id": scenario_id}, headers={"X-API-Key": reader})
        assert (denied.status_code, denied.json()["type"]) == (403, "/problems/forbidden")
        bad = api.post("/v1/plans", json={"scenario_id": scenario_id, "planner": 7}, headers={"X-API-Key": planner})
        assert (bad.status_code, bad.json()["errors"][0]["pointer"]) == (422, "/planner")
        created = api.post("/v1/plans", json={"scenario_id": scenario_id}, headers={"X-API-Key": planner})
        assert created.status_code == 201 and created.headers["location"].startswith("/v1/plans/")
        no_body = api.post("/v1/plans", headers={"X-API-Key": planner})  # to the route: its own body check
        assert (no_body.status_code, no_body.json()["detail"]) == (422, "/: a JSON body is required")
        limited = api.post("/v1/plans", json={"scenario_id": scenario_id}, headers={"X-API-Key": planner})
        assert (limited.status_code, limited.json()["type"]) == (429, "/problems/rate-limited")
        assert int(limited.headers["retry-after"]) >= 1
