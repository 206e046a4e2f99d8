"""The simulator embedded in the service's process (``msf-gcs serve --sim``, ``make demo``): a ``sim.Simulator`` in a
thread, sending to a loopback UDP port the service's vehicle link listens on (``udpin:127.0.0.1:PORT``)."""

from __future__ import annotations

import socket
import threading
from pathlib import Path
from types import TracebackType

from sim import Simulator, parse_url, read_scenario

__all__ = ["EmbeddedSim", "free_udp_port"]


def free_udp_port() -> int:
    """A loopback UDP port the OS handed out a moment ago."""
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as sock:
        sock.bind(("127.0.0.1", 0))
        port: int = sock.getsockname()[1]
        return port


class EmbeddedSim:
    """``with EmbeddedSim(scenario_path, speedup) as sim: ... sim.vehicle_url``. A new simulator on the ``port`` of
    one that was closed is the same vehicle reset to the scenario's start (``make demo`` flies twice from there)."""

    def __init__(
        self,
        scenario_path: str | Path,
        *,
        speedup: float = 1.0,
        log_path: str | Path | None = None,
        port: int | None = None,
    ) -> None:
        self.port = free_udp_port() if port is None else port
        self.vehicle_url = f"udpin:127.0.0.1:{self.port}"
        self.simulator = Simulator(
            read_scenario(scenario_path),
            [parse_url(f"udpout:127.0.0.1:{self.port}")],
            speedup=speedup,
            log_path=log_path,
        )
        self._thread = threading.Thread(target=self.simulator.run, name="embedded-sim", daemon=True)

    def __enter__(self) -> EmbeddedSim:
        self._thread.start()
        return self

    def __exit__(self, kind: type[BaseException] | None, error: BaseException | None, tb: TracebackType | None) -> None:
        self.close()

    def close(self) -> None:
        self.simulator.stop()
        if self._thread.is_alive():
            self._thread.join(timeout=10)
        self.simulator.close()
