"""``WorkerPool``: jobs and their failures come back through the event loop, each worker holds at most ``depth`` jobs
(the rest wait in the pool), a worker that dies fails its jobs and is replaced, and ``shutdown`` fails what is left."""

from __future__ import annotations

import asyncio
import os
import pickle
import time
from concurrent.futures.process import BrokenProcessPool
from pathlib import Path

import pytest

from msf_gcs.compute.workers import WorkerPool


def _fail(text: str) -> None:
    raise ValueError(text)


def _exit() -> None:
    os._exit(3)


def _wait_for(path: str) -> int:
    """Block until ``path`` exists (the test's gate), then answer this worker's pid."""
    while not os.path.exists(path):
        time.sleep(0.01)
    return os.getpid()


def test_results_and_exceptions_come_back_through_the_loop() -> None:
    async def scenario() -> None:
        pool = WorkerPool(1)
        try:
            assert await pool.run(pow, 2, 10) == 1024
            assert await asyncio.wrap_future(pool.submit(divmod, 7, 2)) == (3, 1)
            assert await asyncio.get_running_loop().run_in_executor(pool, len, "x" * 100_000) == 100_000
            assert await asyncio.to_thread(lambda: pool.submit(max, 3, 4).result(timeout=30)) == 4  # another thread
            with pytest.raises(ValueError, match="no good"):
                await pool.run(_fail, "no good")
            with pytest.raises((AttributeError, TypeError, pickle.PicklingError)):
                await pool.run(lambda: 1)  # not picklable: fails alone
            assert await pool.run(abs, -5) == 5
        finally:
            await asyncio.to_thread(pool.shutdown)

    asyncio.run(scenario())


def test_each_worker_holds_at_most_depth_jobs_and_the_rest_wait(tmp_path: Path) -> None:
    gate = str(tmp_path / "open")

    async def scenario() -> None:
        pool = WorkerPool(1, depth=2)
        try:
            jobs = [pool.run(_wait_for, gate) for _ in range(3)]
            assert pool.load() == [2]  # the third waits in the pool, not in the worker's socket
            Path(gate).touch()
            assert len(set(await asyncio.gather(*jobs))) == 1
            assert pool.load() == [0]
        finally:
            await asyncio.to_thread(pool.shutdown)

    asyncio.run(scenario())


def test_a_worker_that_dies_fails_its_job_and_is_replaced() -> None:
    async def scenario() -> None:
        pool = WorkerPool(1)
        try:
            first = await pool.run(os.getpid)
            with pytest.raises(BrokenProcessPool):
                await pool.run(_exit)
            second = await pool.run(os.getpid)  # waits for the replacement
            assert second != first and pool.replaced == 1
        finally:
            await asyncio.to_thread(pool.shutdown)

    asyncio.run(scenario())


def test_shutdown_fails_the_jobs_not_answered(tmp_path: Path) -> None:
    async def scenario() -> None:
        pool = WorkerPool(1, depth=1)
        gate = tmp_path / "later"
        stuck = [pool.run(_wait_for, str(gate)) for _ in range(2)]  # one in the worker, one waiting
        await asyncio.to_thread(pool.shutdown, wait=False)
        for job in stuck:
            with pytest.raises(RuntimeError, match="shut down"):
                await job
        with pytest.raises(RuntimeError):
            pool.submit(abs, 1)
        gate.touch()  # the worker ends its job, finds its socket closed and exits

    asyncio.run(scenario())


def test_first_use_must_be_on_an_event_loop() -> None:
    pool = WorkerPool(1)
    try:
        with pytest.raises(RuntimeError, match="coroutine"):
            pool.run(abs, 1)
        with pytest.raises(RuntimeError, match="event loop"):
            pool.submit(abs, 1)
    finally:
        pool.shutdown(wait=False)
