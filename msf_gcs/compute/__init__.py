"""Where heavy work runs: a local process pool or a Dask cluster behind one ``concurrent.futures.Executor``."""

from __future__ import annotations

from msf_gcs.compute.executors import make_executor

__all__ = ["make_executor"]
