"""Running the app inside a program (the demo, tests, benchmarks): uvicorn in a thread on a port the OS picks."""

from __future__ import annotations

import threading
import time
from typing import Any

import uvicorn

__all__ = ["ServiceThread"]


class ServiceThread:
    """``with ServiceThread(app) as base_url: ...`` for any ASGI app; its lifespan runs in the thread's loop."""

    def __init__(self, app: Any, *, host: str = "127.0.0.1", start_timeout_s: float = 120.0) -> None:
        config = uvicorn.Config(app, host=host, port=0, log_level="warning", lifespan="on", timeout_keep_alive=5)
        self.server = uvicorn.Server(config)
        self.thread = threading.Thread(target=self.server.run, name="msf-gcs-service", daemon=True)
        self._timeout_s = start_timeout_s

    def __enter__(self) -> str:
        self.thread.start()
        deadline = time.monotonic() + self._timeout_s
        while not self.server.started:
            if not self.thread.is_alive() or time.monotonic() > deadline:
                raise RuntimeError("the service did not start")
            time.sleep(0.05)
        host, port = self.server.servers[0].sockets[0].getsockname()[:2]
        return f"http://{host}:{port}"

    def __exit__(self, *exc: object) -> None:
        self.server.should_exit = True
        self.thread.join(timeout=60)
