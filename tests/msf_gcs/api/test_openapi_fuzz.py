"""schemathesis over the whole OpenAPI, bounded (``benchmarks/serve_schemathesis.py`` runs >= 5000 requests): no
server error, every answer matches its documented status, media type, headers and schema, auth is enforced."""

from __future__ import annotations

from pathlib import Path

from tests.msf_gcs.api.fuzz import run_schemathesis


def test_the_whole_api_keeps_its_contract(tmp_path: Path) -> None:
    result = run_schemathesis(tmp_path, max_examples=5, hooks="tests.msf_gcs.api.st_hooks", seed=7, timeout_s=600)
    assert result.exit_code == 0, result.output[-6000:]
    assert result.generated >= 200
