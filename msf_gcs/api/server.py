"""Running the app inside a program (the demo, tests, benchmarks): uvicorn in a thread on a port the OS picks."""

from __future__ import annotations

import threading
import time
from typing import Any

import uvicorn

__all__ = ["KEEP_ALIVE_S", "ServiceThread"]

# An idle keep-alive connection is closed by the server after this long. Longer than common clients' own expiry
# (httpx and requests: 5 s), so that the client drops an idle connection first: a server that closes it at the
# same moment the client reuses it gives that request a transport error (seen once in serve_load's overload run).
KEEP_ALIVE_S = 20


class ServiceThread:
    """``with ServiceThread(app) as base_url: ...`` for any ASGI app; its lifespan runs in the thread's loop."""

    def __init__(self, app: Any, *, host: str = "127.0.0.1", start_timeout_s: float = 120.0) -> None:
        config = uvicorn.Config(
            app, host=host, port=0, log_level="warning", lifespan="on", timeout_keep_alive=KEEP_ALIVE_S
        )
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
