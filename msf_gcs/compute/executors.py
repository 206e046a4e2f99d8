"""``make_executor``: a ``concurrent.futures.Executor`` for CPU-bound work, local or on a Dask cluster.

- ``make_executor(workers=K)``: a process pool of K workers started with ``spawn`` (no fork of a process that may
  hold threads, sockets or numba state), each running ``initializer(*initargs)`` once when it starts, so that a
  warm-up (imports, numba kernels loaded from their cache) is paid before the first task, not inside its timing.
- ``make_executor(scheduler="tcp://host:8786")``: ``distributed.Client(address).get_executor()``, the same
  interface on a Dask cluster (the optional ``dask`` extra); the initializer runs on every worker present.
  Closing the executor closes the client.

Single-threaded BLAS in the workers: a multi-threaded OpenBLAS spinning on a shared machine measured 50x slower
on small linear algebra (30 x 30 ``eigh``: 8.3 ms against 0.16 ms), so the local pool starts its workers with
``OPENBLAS_NUM_THREADS``, ``OMP_NUM_THREADS`` and ``MKL_NUM_THREADS`` at 1 unless set (Dask's nanny does the same
by default). Tasks and their results must be picklable; results do not depend on the backend.
"""

from __future__ import annotations

import multiprocessing
import os
from collections.abc import Callable, Iterator
from concurrent.futures import Executor, ProcessPoolExecutor
from contextlib import contextmanager
from typing import Any

__all__ = ["make_executor", "single_threaded_blas"]

_BLAS_THREADS = ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS")


@contextmanager
def single_threaded_blas() -> Iterator[None]:
    """Set the BLAS thread counts to 1 (where unset) while the workers are spawned."""
    added = [name for name in _BLAS_THREADS if name not in os.environ]
    for name in added:
        os.environ[name] = "1"
    try:
        yield
    finally:
        for name in added:
            os.environ.pop(name, None)


class _DaskExecutor(Executor):
    """``Client.get_executor()`` that also closes its client on shutdown."""

    def __init__(self, client: Any) -> None:
        self._client = client
        self._executor = client.get_executor(pure=False)

    def submit(self, fn: Callable[..., Any], /, *args: Any, **kwargs: Any) -> Any:
        return self._executor.submit(fn, *args, **kwargs)

    def shutdown(self, wait: bool = True, *, cancel_futures: bool = False) -> None:
        self._executor.shutdown(wait=wait)
        self._client.close()


def make_executor(
    *,
    workers: int | None = None,
    scheduler: str | None = None,
    initializer: Callable[..., object] | None = None,
    initargs: tuple[Any, ...] = (),
) -> Executor:
    """A process pool of ``workers`` (default: the CPU count), or an executor on the Dask ``scheduler``.

    Raises ``ValueError`` naming the option for a bad worker count, both options at once, or a scheduler that
    cannot be reached, and ``ImportError`` when ``scheduler`` is given without ``dask.distributed`` installed.
    """
    if workers is not None and scheduler is not None:
        raise ValueError("workers: give either a worker count or a scheduler address, not both")
    if scheduler is not None:
        try:
            from distributed import Client
        except ImportError as error:
            raise ImportError("scheduler: dask.distributed is not installed (pip install -e '.[dask]')") from error
        try:
            client = Client(scheduler, timeout="10s")  # type: ignore[no-untyped-call]
        except (OSError, TimeoutError) as error:
            raise ValueError(f"scheduler: cannot connect to {scheduler!r}: {error}") from error
        if initializer is not None:
            client.run(initializer, *initargs)
        return _DaskExecutor(client)
    count = (os.cpu_count() or 1) if workers is None else workers
    if isinstance(count, bool) or not isinstance(count, int) or count < 1:
        raise ValueError(f"workers: must be an integer >= 1, got {workers!r}")
    with single_threaded_blas():
        pool = ProcessPoolExecutor(
            max_workers=count,
            mp_context=multiprocessing.get_context("spawn"),
            initializer=initializer,
            initargs=initargs,
        )
        # spawn the workers now, while the environment holds the BLAS settings
        for future in [pool.submit(os.getpid) for _ in range(count)]:
            future.result()
    return pool
