"""Running schemathesis over the service's whole OpenAPI (used by a bounded test and by the benchmark).

The server runs in this process with one admin key in its database; ``st run`` gets the key as a header and also
tries without a key and with a wrong one (auth checks). Excluded checks and why: ``not_a_server_error`` is replaced
by ``no_unexpected_server_error`` (the hooks module: no 5xx, and every error a problem+json body), and
``positive_data_acceptance`` because JSON Schema cannot state ``load_scenario``'s cross-field rules (start inside
the bounds and clear of every obstacle), so a schema-valid scenario may rightly be a 422.
"""

from __future__ import annotations

import os
import re
import subprocess
import sys
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from pathlib import Path

from msf_gcs.api import create_app
from msf_gcs.api.security import generate_key, hash_key
from msf_gcs.api.server import ServiceThread
from msf_gcs.settings import Settings
from msf_gcs.store import Store, migrate, open_engine

__all__ = ["FuzzResult", "run_schemathesis"]


@dataclass(frozen=True, kw_only=True)
class FuzzResult:
    exit_code: int
    generated: int
    failures: int
    output: str


def run_schemathesis(
    folder: Path, *, max_examples: int, hooks: str, seed: int = 1, timeout_s: float = 1800
) -> FuzzResult:
    """Serve on a fresh database in ``folder`` and run ``st run`` with ``max_examples`` per operation and phase."""
    url = f"sqlite:///{folder / 'fuzz.db'}"
    engine = open_engine(url)
    migrate(engine)
    key = generate_key()
    Store(engine).add_api_key("fuzz", hash_key(key), ["admin"])
    engine.dispose()
    settings = Settings(db_url=url, rate_per_s=1e6, rate_burst=1_000_000)
    app = create_app(settings, executor_factory=lambda n: ThreadPoolExecutor(max_workers=n))
    st = Path(sys.executable).with_name("st")
    with ServiceThread(app) as base:
        command = [str(st), "run", f"{base}/openapi.json", "-n", str(max_examples), "--seed", str(seed),
                   "-H", f"X-API-Key: {key}", "--exclude-checks", "not_a_server_error,positive_data_acceptance",
                   "--phases", "examples,coverage,fuzzing", "--no-color"]  # fmt: skip
        environment = {**os.environ, "SCHEMATHESIS_HOOKS": hooks}
        done = subprocess.run(command, capture_output=True, text=True, timeout=timeout_s, env=environment)
    output = done.stdout + done.stderr
    generated = re.search(r"(\d+) generated", output)
    failures = re.search(r"(\d+) unique failures", output)
    return FuzzResult(
        exit_code=done.returncode, generated=int(generated.group(1)) if generated else 0,
        failures=int(failures.group(1)) if failures else 0, output=output,
    )  # fmt: skip
