"""Helpers for the service tests: an app in a TestClient, a throwaway PostgreSQL server, scenario documents."""

from __future__ import annotations

import contextlib
import json
import os
import shutil
import socket
import subprocess
import tempfile
from collections.abc import Iterator
from concurrent.futures import Executor, ThreadPoolExecutor
from glob import glob
from pathlib import Path
from typing import Any

from fastapi.testclient import TestClient

from msf_gcs.api import create_app
from msf_gcs.settings import Settings

REPO = Path(__file__).resolve().parents[3]
SCENARIOS = REPO / "scenarios"


def scenario_doc(name: str = "paper-map1") -> dict[str, Any]:
    data: dict[str, Any] = json.loads((SCENARIOS / f"{name}.json").read_text())
    return data


def thread_executor(workers: int) -> Executor:
    """For tests of the HTTP surface only: planning in a private thread pool of the test process (the service
    itself always plans in worker processes; test_plans.py uses those)."""
    return ThreadPoolExecutor(max_workers=workers)


@contextlib.contextmanager
def client(db_url: str, *, executor: Any = thread_executor, **settings: Any) -> Iterator[TestClient]:
    app = create_app(Settings(db_url=db_url, **settings), executor_factory=executor)
    with TestClient(app) as test_client:
        yield test_client


def _free_tcp_port() -> int:
    with socket.socket() as sock:
        sock.bind(("127.0.0.1", 0))
        port: int = sock.getsockname()[1]
        return port


def _pg_bin() -> Path | None:
    found = sorted(glob("/usr/lib/postgresql/*/bin/initdb"))
    if found:
        return Path(found[-1]).parent
    initdb = shutil.which("initdb")
    return Path(initdb).parent if initdb else None


@contextlib.contextmanager
def postgres_server() -> Iterator[str | None]:
    """A throwaway PostgreSQL server on a free loopback port (as user ``postgres`` when running as root); yields its
    URL, or None with the reason in ``postgres_server.reason`` when none can be started."""
    binaries = _pg_bin()
    if binaries is None:
        postgres_server.reason = "no PostgreSQL binaries (apt-get install postgresql; make test does it as root)"  # type: ignore[attr-defined]
        yield None
        return
    folder = Path(tempfile.mkdtemp(prefix="msf-gcs-pg-"))
    data = folder / "data"
    run_as: list[str] = []
    if os.geteuid() == 0:
        shutil.chown(folder, "postgres", "postgres")
        run_as = ["runuser", "-u", "postgres", "--"]
    port = _free_tcp_port()
    try:
        subprocess.run(
            [*run_as, str(binaries / "initdb"), "-D", str(data), "-U", "postgres", "--auth=trust", "-E", "UTF8"],
            check=True,
            capture_output=True,
            timeout=120,
        )
        options = f"-p {port} -k {folder} -c listen_addresses=127.0.0.1 -c fsync=off"
        subprocess.run(
            [
                *run_as,
                str(binaries / "pg_ctl"),
                "-D",
                str(data),
                "-o",
                options,
                "-l",
                str(folder / "log"),
                "-w",
                "-t",
                "60",
                "start",
            ],
            check=True,
            capture_output=True,
            timeout=90,
        )
    except (subprocess.CalledProcessError, subprocess.TimeoutExpired, OSError, KeyError, LookupError) as error:
        detail = getattr(error, "stderr", b"") or b""
        postgres_server.reason = f"cannot start PostgreSQL: {error} {detail.decode(errors='replace')[-300:]}"  # type: ignore[attr-defined]
        shutil.rmtree(folder, ignore_errors=True)
        yield None
        return
    try:
        yield f"postgresql://postgres@127.0.0.1:{port}/postgres"
    finally:
        subprocess.run(
            [*run_as, str(binaries / "pg_ctl"), "-D", str(data), "-m", "immediate", "-w", "stop"],
            capture_output=True,
            timeout=60,
        )
        shutil.rmtree(folder, ignore_errors=True)
