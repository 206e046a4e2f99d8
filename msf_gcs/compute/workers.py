"""``WorkerPool``: warm worker processes that an asyncio event loop talks to directly, one socket pair each.

Why not ``ProcessPoolExecutor`` for the service's plans: its round trip crosses four thread hand-offs in the service
process (the loop, the executor's management thread, the call queue's feeder thread, back to the management thread
and then to the loop), and on a loaded two-core machine each hand-off waits for the interpreter lock and a core.
Measured with the service under the other engineers' load (load average ~7): a 2.2 ms plan took 9.4 ms through the
pool. Here the loop writes the pickled job straight into the worker's socket and reads the answer with
``loop.add_reader``: no thread in the service process is woken.

Each worker holds up to ``depth`` (2) jobs: the one it runs and the next, already in its socket, so under
concurrency a worker never idles while the loop sends its next job; beyond that the jobs wait in one backlog and go
to the first worker that answers. A job whose caller gave up (a deadline) still occupies its worker until it ends, so
the pool's load is the workers' real load. A worker that dies fails its jobs with ``BrokenProcessPool`` and is
replaced.

It is a ``concurrent.futures.Executor`` (``submit`` works from any thread while its loop runs), for an asyncio
program only: the loop that first uses it (``run`` or ``submit`` from a coroutine) serves it. Batch work with no event
loop (sweeps, ``msf-gcs compare``) keeps ``make_executor``. Workers are spawned (no fork of a process with threads and
sockets) with single-threaded BLAS, as ``make_executor``'s are, and run ``initializer(*initargs)`` before their first
job. Wire format both ways: a 4-byte big-endian length, then a pickle (jobs: ``(id, fn, args, kwargs)``; answers:
``(id, ok, value)``).
"""

from __future__ import annotations

import asyncio
import contextlib
import logging
import multiprocessing
import pickle
import signal
import socket
import struct
import threading
from collections import deque
from collections.abc import Callable
from concurrent.futures import Executor, Future
from concurrent.futures.process import BrokenProcessPool
from dataclasses import dataclass, field
from multiprocessing.process import BaseProcess
from typing import Any

from msf_gcs.compute.executors import single_threaded_blas

__all__ = ["WorkerPool"]

_log = logging.getLogger(__name__)
_HEADER = struct.Struct("!I")
_RECV_BYTES = 1 << 20


def _recv_exact(sock: socket.socket, size: int) -> bytes | None:
    """``size`` bytes from a blocking socket, or None at end of stream."""
    data = bytearray(size)
    view = memoryview(data)
    got = 0
    while got < size:
        n = sock.recv_into(view[got:])
        if n == 0:
            return None
        got += n
    return bytes(data)


def _answer(job_id: int, fn: Callable[..., Any], args: tuple[Any, ...], kwargs: dict[str, Any]) -> bytes:
    try:
        result: tuple[int, bool, Any] = (job_id, True, fn(*args, **kwargs))
    except BaseException as error:  # every failure goes back to the caller, as a Future would
        result = (job_id, False, error)
    try:
        return pickle.dumps(result, protocol=pickle.HIGHEST_PROTOCOL)
    except Exception as error:  # an unpicklable result or exception
        return pickle.dumps((job_id, False, RuntimeError(f"cannot return the result: {error!r}")))


def _worker_main(sock: socket.socket, initializer: Callable[..., object] | None, initargs: tuple[Any, ...]) -> None:
    """A worker: run the initializer, then answer jobs in order until the service closes its end (Ctrl-C in a
    terminal reaches the whole process group: the service stops the workers itself, so they ignore SIGINT)."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    if initializer is not None:
        initializer(*initargs)
    while True:
        header = _recv_exact(sock, _HEADER.size)
        if header is None:
            return
        payload = _recv_exact(sock, _HEADER.unpack(header)[0])
        if payload is None:
            return
        job_id, fn, args, kwargs = pickle.loads(payload)
        answer = _answer(job_id, fn, args, kwargs)
        try:
            sock.sendall(_HEADER.pack(len(answer)) + answer)
        except OSError:  # the service went away
            return


@dataclass(eq=False)
class _Job:
    id: int
    fn: Callable[..., Any]
    args: tuple[Any, ...]
    kwargs: dict[str, Any]
    deliver: Callable[[bool, Any], None]
    wanted: Callable[[], bool]


@dataclass(eq=False)
class _Worker:
    process: BaseProcess
    sock: socket.socket
    pending: dict[int, _Job] = field(default_factory=dict)
    inbox: bytearray = field(default_factory=bytearray)
    outbox: bytearray = field(default_factory=bytearray)
    writing: bool = False
    alive: bool = True


def _asyncio_delivery(future: asyncio.Future[Any]) -> tuple[Callable[[bool, Any], None], Callable[[], bool]]:
    def deliver(ok: bool, value: Any) -> None:
        if not future.done():
            if ok:
                future.set_result(value)
            else:
                future.set_exception(value)

    return deliver, lambda: not future.done()


def _thread_delivery(future: Future[Any]) -> tuple[Callable[[bool, Any], None], Callable[[], bool]]:
    def deliver(ok: bool, value: Any) -> None:
        if future.done():
            return
        if ok:
            future.set_result(value)
        else:
            future.set_exception(value)

    return deliver, lambda: future.set_running_or_notify_cancel()


class WorkerPool(Executor):
    """``workers`` spawned processes, each running ``initializer(*initargs)`` once; see the module docstring."""

    def __init__(
        self,
        workers: int,
        *,
        initializer: Callable[..., object] | None = None,
        initargs: tuple[Any, ...] = (),
        depth: int = 2,
    ) -> None:
        if isinstance(workers, bool) or not isinstance(workers, int) or workers < 1:
            raise ValueError(f"workers: must be an integer >= 1, got {workers!r}")
        if depth < 1:
            raise ValueError(f"depth: must be >= 1, got {depth!r}")
        self.depth = depth
        self._initializer = initializer
        self._initargs = initargs
        self._context = multiprocessing.get_context("spawn")
        self._loop: asyncio.AbstractEventLoop | None = None
        self._backlog: deque[_Job] = deque()
        self._next_id = 0
        self._closed = False
        self._replacing = 0
        self.replaced = 0
        self._workers: list[_Worker] = [self._start_worker() for _ in range(workers)]

    @property
    def workers(self) -> int:
        return len(self._workers)

    def load(self) -> list[int]:
        """Jobs held by each worker (running or waiting in its socket)."""
        return [len(w.pending) for w in self._workers]

    # -- starting and replacing workers --------------------------------------------------------------------------

    def _spawn(self) -> tuple[BaseProcess, socket.socket]:
        ours, theirs = socket.socketpair()
        with single_threaded_blas():
            process = self._context.Process(
                target=_worker_main, args=(theirs, self._initializer, self._initargs), daemon=True, name="msf-worker"
            )
            process.start()
        theirs.close()
        ours.setblocking(False)
        return process, ours

    def _replace(self, gone: BaseProcess) -> tuple[BaseProcess, socket.socket]:
        """(In a thread.) Reap a worker that exited and spawn its successor."""
        gone.join(timeout=5)
        _log.warning("planning worker %s exited (code %s); starting a new one", gone.pid, gone.exitcode)
        return self._spawn()

    def _start_worker(self) -> _Worker:
        process, sock = self._spawn()
        return _Worker(process=process, sock=sock)

    def _bind(self) -> asyncio.AbstractEventLoop:
        """The loop that serves the pool: the running one at first use."""
        if self._loop is None:
            try:
                self._loop = asyncio.get_running_loop()
            except RuntimeError:
                raise RuntimeError("WorkerPool: first use must be in a coroutine (it runs on an event loop)") from None
            for worker in self._workers:
                if worker.alive:
                    self._loop.add_reader(worker.sock.fileno(), self._on_readable, worker)
        return self._loop

    def _lost(self, worker: _Worker) -> None:
        """A worker's socket closed: fail its jobs and start a replacement (in a thread: spawning takes a while)."""
        if not worker.alive:
            return
        worker.alive = False
        self._unwatch(worker)
        worker.sock.close()
        jobs = list(worker.pending.values())
        worker.pending.clear()
        for job in jobs:
            job.deliver(False, BrokenProcessPool("a planning worker exited while running this job"))
        if self._closed or self._loop is None:
            return
        index = self._workers.index(worker)
        self._replacing += 1
        started = self._loop.run_in_executor(None, self._replace, worker.process)
        started.add_done_callback(lambda done: self._adopt(index, done))

    def _adopt(self, index: int, done: asyncio.Future[tuple[BaseProcess, socket.socket]]) -> None:
        self._replacing -= 1
        if done.cancelled() or done.exception() is not None:
            _log.error("could not start a planning worker: %s", None if done.cancelled() else done.exception())
            self._fail_backlog_if_dead()
            return
        process, sock = done.result()
        if self._closed:
            sock.close()
            process.join(timeout=5)
            return
        worker = _Worker(process=process, sock=sock)
        self._workers[index] = worker
        self.replaced += 1
        if self._loop is not None:
            self._loop.add_reader(sock.fileno(), self._on_readable, worker)
        self._fill()

    def _fail_backlog_if_dead(self) -> None:
        if self._replacing == 0 and not any(w.alive for w in self._workers):
            while self._backlog:
                self._backlog.popleft().deliver(False, BrokenProcessPool("no planning worker is running"))

    def _unwatch(self, worker: _Worker) -> None:
        if self._loop is None or self._loop.is_closed():
            return
        with contextlib.suppress(ValueError, OSError):
            self._loop.remove_reader(worker.sock.fileno())
            if worker.writing:
                self._loop.remove_writer(worker.sock.fileno())
        worker.writing = False

    # -- sending jobs --------------------------------------------------------------------------------------------

    def run(self, fn: Callable[..., Any], /, *args: Any, **kwargs: Any) -> asyncio.Future[Any]:
        """``fn(*args, **kwargs)`` in a worker, as an asyncio future of this loop (call it on the loop)."""
        loop = self._bind()
        future: asyncio.Future[Any] = loop.create_future()
        if self._closed:
            future.set_exception(RuntimeError("cannot schedule new jobs after shutdown"))
            return future
        deliver, wanted = _asyncio_delivery(future)
        self._enqueue(fn, args, kwargs, deliver, wanted)
        return future

    def submit(self, fn: Callable[..., Any], /, *args: Any, **kwargs: Any) -> Future[Any]:
        """The ``Executor`` interface: from the pool's loop thread directly, from any other thread through it."""
        if self._closed:
            raise RuntimeError("cannot schedule new futures after shutdown")
        future: Future[Any] = Future()
        deliver, wanted = _thread_delivery(future)
        try:
            running = asyncio.get_running_loop()
        except RuntimeError:
            running = None
        if running is not None and (self._loop is None or running is self._loop):
            self._bind()
            self._enqueue(fn, args, kwargs, deliver, wanted)
        elif self._loop is not None and self._loop.is_running():
            self._loop.call_soon_threadsafe(self._enqueue, fn, args, kwargs, deliver, wanted)
        else:
            raise RuntimeError("WorkerPool.submit: the pool's event loop is not running")
        return future

    def _enqueue(
        self,
        fn: Callable[..., Any],
        args: tuple[Any, ...],
        kwargs: dict[str, Any],
        deliver: Callable[[bool, Any], None],
        wanted: Callable[[], bool],
    ) -> None:
        self._next_id += 1
        self._backlog.append(_Job(self._next_id, fn, args, kwargs, deliver, wanted))
        self._fill()
        self._fail_backlog_if_dead()

    def _fill(self) -> None:
        """Hand waiting jobs to the least loaded live workers, up to ``depth`` each."""
        while self._backlog:
            live = [w for w in self._workers if w.alive and len(w.pending) < self.depth]
            if not live:
                return
            worker = min(live, key=lambda w: len(w.pending))
            job = self._backlog.popleft()
            if not job.wanted():  # cancelled while it waited
                continue
            try:
                payload = pickle.dumps((job.id, job.fn, job.args, job.kwargs), protocol=pickle.HIGHEST_PROTOCOL)
            except Exception as error:  # an unpicklable job fails alone
                job.deliver(False, error)
                continue
            worker.pending[job.id] = job
            worker.outbox += _HEADER.pack(len(payload))
            worker.outbox += payload
            self._flush(worker)

    def _flush(self, worker: _Worker) -> None:
        while worker.outbox and worker.alive:
            try:
                sent = worker.sock.send(worker.outbox)
            except (BlockingIOError, InterruptedError):
                break
            except OSError:
                self._lost(worker)
                return
            del worker.outbox[:sent]
        if not worker.alive or self._loop is None:
            return
        if worker.outbox and not worker.writing:
            self._loop.add_writer(worker.sock.fileno(), self._flush, worker)
            worker.writing = True
        elif not worker.outbox and worker.writing:
            self._loop.remove_writer(worker.sock.fileno())
            worker.writing = False

    # -- receiving answers ---------------------------------------------------------------------------------------

    def _on_readable(self, worker: _Worker) -> None:
        try:
            chunk = worker.sock.recv(_RECV_BYTES)
        except (BlockingIOError, InterruptedError):
            return
        except OSError:
            chunk = b""
        if not chunk:
            self._lost(worker)
            self._fill()
            return
        inbox = worker.inbox
        inbox += chunk
        while len(inbox) >= _HEADER.size:
            (size,) = _HEADER.unpack_from(inbox)
            end = _HEADER.size + size
            if len(inbox) < end:
                break
            job_id, ok, value = pickle.loads(memoryview(inbox)[_HEADER.size : end])
            del inbox[:end]
            job = worker.pending.pop(job_id, None)
            if job is not None:
                job.deliver(ok, value)
        self._fill()

    # -- stopping ------------------------------------------------------------------------------------------------

    def shutdown(self, wait: bool = True, *, cancel_futures: bool = False) -> None:
        """Close every worker's socket (a worker ends after its current job), fail the jobs not answered, and with
        ``wait`` join the processes (terminating any that has not ended within 10 s)."""
        if self._closed:
            return
        self._closed = True
        loop = self._loop
        if loop is not None and loop.is_running() and not _on_loop(loop):
            done = threading.Event()

            def close_on_loop() -> None:
                try:
                    self._close_sockets()
                finally:
                    done.set()

            loop.call_soon_threadsafe(close_on_loop)
            if not done.wait(timeout=10):
                self._close_sockets()
        else:
            self._close_sockets()
        if wait:
            for worker in self._workers:
                worker.process.join(timeout=10)
                if worker.process.is_alive():
                    worker.process.terminate()
                    worker.process.join(timeout=5)

    def _close_sockets(self) -> None:
        gone = RuntimeError("the worker pool was shut down")
        for worker in self._workers:
            if worker.alive:
                worker.alive = False
                self._unwatch(worker)
                worker.sock.close()
            for job in worker.pending.values():
                job.deliver(False, gone)
            worker.pending.clear()
        while self._backlog:
            self._backlog.popleft().deliver(False, gone)


def _on_loop(loop: asyncio.AbstractEventLoop) -> bool:
    try:
        return asyncio.get_running_loop() is loop
    except RuntimeError:
        return False
