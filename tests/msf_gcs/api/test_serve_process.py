"""``msf-gcs serve`` as a process: it says where it listens, answers, and stops cleanly on SIGTERM."""

from __future__ import annotations

import re
import signal
import subprocess
import sys
import time
from pathlib import Path

import httpx


def test_serve_starts_answers_and_stops_on_sigterm(tmp_path: Path) -> None:
    command = [
        sys.executable,
        "-m",
        "msf_gcs",
        "serve",
        "--http",
        "127.0.0.1:0",
        "--db",
        f"sqlite:///{tmp_path / 'serve.db'}",
        "--workers",
        "1",
    ]
    process = subprocess.Popen(command, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        assert process.stdout is not None
        base = None
        deadline = time.monotonic() + 120
        while base is None and time.monotonic() < deadline:
            line = process.stdout.readline()
            found = re.search(r"ready at (http://127\.0\.0\.1:\d+)", line)
            base = found.group(1) if found else None
        assert base is not None, process.stderr.read() if process.stderr else ""
        assert httpx.get(f"{base}/readyz").json()["ready"] is True
        process.send_signal(signal.SIGTERM)
        out, err = process.communicate(timeout=60)
        assert process.returncode == 0, err
        assert "msf-gcs serve: stopped" in out
        assert "Traceback" not in err
    finally:
        if process.poll() is None:
            process.kill()
            process.wait()
