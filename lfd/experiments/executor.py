"""Running independent cells: inline, in a local process pool, or as Ray tasks.

One interface, :func:`execute`, for the comparison's pipelines and the sweeps' cells: it runs
``fn(cell, report)`` for every cell and calls ``on_done(index, Outcome)`` in the calling
process as each finishes (in completion order); ``report`` sends progress events (picklable
objects) back to ``on_event`` while cells run. A cell that raises gives an
:class:`Outcome` with its error and the others go on.

* ``workers <= 1`` and no ``address``: inline, in this process (for debugging);
* ``backend="pool"``: a local :class:`~concurrent.futures.ProcessPoolExecutor`;
* ``backend="ray"``: Ray tasks (one CPU each), on a local Ray started with ``workers`` CPUs,
  or on the cluster at ``address`` (``ray start --head`` prints it). Ray is imported here only.
"""

from __future__ import annotations

import contextlib
import logging
import multiprocessing
import queue
import signal
import threading
import traceback
from collections.abc import Callable, Iterator, Sequence
from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor, wait
from dataclasses import dataclass
from typing import Any

from lfd.errors import is_bad_input

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class Outcome:
    """What a cell gave: its ``value``, or ``error`` (one line) and ``details`` (the traceback)."""

    value: Any = None
    error: str | None = None
    details: str | None = None
    #: the error is one of the project's own (bad input: a file, a setting), not a crash
    bad_input: bool = False

    @property
    def ok(self) -> bool:
        return self.error is None


def _guard(fn, cell, report) -> Outcome:
    try:
        return Outcome(fn(cell, report))
    except Exception as e:
        return Outcome(None, f"{type(e).__name__}: {e}", traceback.format_exc(), is_bad_input(e))


_EVENTS = None


def _quiet_worker(q=None) -> None:
    """A pool worker's initializer: Ctrl-C (sent to the whole process group) is the parent's to
    handle, and SIGTERM ends the worker at once, with no traceback (the CLI's own SIGTERM handler,
    inherited by fork, would raise ``KeyboardInterrupt`` in it)."""
    global _EVENTS
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, signal.SIG_DFL)
    _EVENTS = q


class WorkerPool:
    """A :class:`ProcessPoolExecutor` (``executor``) whose jobs are waited for with
    :meth:`as_completed` (:func:`worker_pool`)."""

    def __init__(self, executor: ProcessPoolExecutor, stop: threading.Event) -> None:
        self.executor, self._stop = executor, stop

    def submit(self, fn, /, *args, **kwargs) -> Future:
        return self.executor.submit(fn, *args, **kwargs)

    def as_completed(self, futures) -> Iterator[Future]:
        """The futures as they complete, as :func:`concurrent.futures.as_completed`; an
        interrupt that came meanwhile is raised here, between two waits, as
        ``KeyboardInterrupt``."""
        pending = set(futures)
        while pending:
            if self._stop.is_set():
                raise KeyboardInterrupt
            finished, pending = wait(pending, timeout=0.1, return_when=FIRST_COMPLETED)
            yield from finished
        if self._stop.is_set():
            raise KeyboardInterrupt


@contextlib.contextmanager
def worker_pool(workers: int, events=None) -> Iterator[WorkerPool]:
    """A pool of ``workers`` processes whose workers leave interrupts to this process: on Ctrl-C,
    or SIGTERM in the CLI, they are terminated and the pending jobs cancelled, and
    ``KeyboardInterrupt`` is raised here, so that an interrupt neither waits for the running jobs
    nor prints a traceback per worker. Their artifacts are written atomically, so a job stopped
    half-way leaves no half-written output (it may leave a hidden temporary file,
    ``.NAME.*.tmp``, beside it). ``events``: the queue for progress events (:func:`execute`).

    Inside the block, in the main thread, the signals whose handler raises (Python's Ctrl-C, the
    CLI's SIGTERM) only set a flag, which :meth:`WorkerPool.as_completed` turns into
    ``KeyboardInterrupt``: an interrupt is raised asynchronously, and one raised inside the
    executor's waits could leave a future's lock held, and the executor's thread waiting for it
    forever. (A signal ignored before, as in a background job, stays ignored.)"""
    stop = threading.Event()
    old: dict = {}
    if threading.current_thread() is threading.main_thread():
        for s in (signal.SIGINT, signal.SIGTERM):
            h = signal.getsignal(s)
            if callable(h):  # Python's default_int_handler, the CLI's handler: they raise
                old[s] = h
                signal.signal(s, lambda signum, frame: stop.set())
    ex = ProcessPoolExecutor(max_workers=workers, initializer=_quiet_worker, initargs=(events,))
    raised = False
    try:
        yield WorkerPool(ex, stop)
        if stop.is_set():  # it came after the last job
            raise KeyboardInterrupt
    except KeyboardInterrupt:
        raised = True
        if hasattr(ex, "terminate_workers"):  # Python 3.14
            ex.terminate_workers()
        elif isinstance(getattr(ex, "_processes", None), dict):
            for p in list(ex._processes.values()):
                p.terminate()
        else:  # neither: the running jobs are waited for
            log.warning("cannot stop the pool's workers at once; waiting for the running jobs")
        ex.shutdown(wait=True, cancel_futures=True)
        raise
    finally:
        for s, h in old.items():
            signal.signal(s, h)
        ex.shutdown(wait=True)
        if stop.is_set() and not raised:  # it came at the very end, before the handlers went back
            raise KeyboardInterrupt


def _pool_job(fn, cell) -> Outcome:
    return _guard(fn, cell, _EVENTS.put if _EVENTS is not None else None)


def execute(
    cells: Sequence[Any],
    fn: Callable[[Any, Callable | None], Any],
    workers: int = 1,
    backend: str = "pool",
    address: str | None = None,
    on_done: Callable[[int, Outcome], None] | None = None,
    on_event: Callable[[Any], None] | None = None,
) -> list[Outcome]:
    """Run ``fn(cell, report)`` for every cell (see the module docstring); the outcomes in cell order."""
    out: list[Outcome | None] = [None] * len(cells)

    def done(i: int, o: Outcome) -> None:
        out[i] = o
        if on_done is not None:
            on_done(i, o)

    if backend not in ("pool", "ray"):
        raise ValueError(f"backend must be pool or ray, got {backend!r}")
    if address is None and workers <= 1:
        for i, c in enumerate(cells):
            done(i, _guard(fn, c, on_event))
        return out  # type: ignore[return-value]
    if backend == "ray" or address is not None:
        _execute_ray(cells, fn, workers, address, done, on_event)
        return out  # type: ignore[return-value]
    q = multiprocessing.get_context().Queue()
    stop = threading.Event()

    def drain() -> None:
        while not stop.is_set() or not q.empty():
            try:
                ev = q.get(timeout=0.1)
            except queue.Empty:
                continue
            if on_event is not None:
                on_event(ev)

    listener = threading.Thread(target=drain, daemon=True)
    listener.start()
    try:
        with worker_pool(workers, q) as pool:
            futs = {pool.submit(_pool_job, fn, c): i for i, c in enumerate(cells)}
            for f in pool.as_completed(futs):
                done(futs[f], f.result())
    finally:
        stop.set()
        listener.join()
    return out  # type: ignore[return-value]


class RayStartError(RuntimeError):
    """Ray could not start a local cluster or reach the one at ``--address``."""


#: Seconds to wait for a TCP connection to ``--address`` before giving up on it.
PROBE_TIMEOUT_S = 5.0


def unreachable(address: str, timeout: float = PROBE_TIMEOUT_S) -> str | None:
    """Why nothing answers at a Ray ``address`` of the form ``HOST:PORT`` or ``ray://HOST:PORT``,
    or None if a TCP connection to it opens within ``timeout`` seconds (or the address has no
    port, such as ``auto``, and Ray's own lookup decides; a ``ray://`` address without one is
    refused, since gRPC would wait 30 s on port 443).

    Without this check, ``ray.init`` retries a dead address 20 times
    (``RAY_NUM_REDIS_GET_RETRIES``) in silence: a sweep on a port where nothing listened was
    still waiting after 10 minutes."""
    import socket

    host, sep, port = address.removeprefix("ray://").rpartition(":")
    if not sep or not host or not port.isdigit():
        if address.startswith("ray://"):
            # gRPC would try port 443 for 30 s; the Ray Client server listens on 10001 by default.
            return "a Ray Client address needs its port: ray://HOST:PORT (10001 unless the head set another)"
        return None
    host = host.strip("[]")  # [::1]:6379
    try:
        with socket.create_connection((host, int(port)), timeout=timeout):
            return None
    except socket.gaierror:
        return f"unknown host {host!r}"
    except ConnectionRefusedError:
        how = (
            "a Ray Client server (`ray start --head --ray-client-server-port " + port + "`)"
            if address.startswith("ray://")
            else f"a cluster (`ray start --head --port {port}`)"
        )
        return f"nothing listens on port {port} of {host} (connection refused; start {how} there)"
    except TimeoutError:
        return f"no answer from {host}:{port} within {timeout:g} s"
    except OSError as e:
        return f"{host}:{port} is unreachable ({e.strerror or e})"


def ray_init(workers: int, address: str | None) -> bool:
    """Connect to the Ray cluster at ``address``, or start a local one with ``workers`` CPUs.

    Returns whether this call connected (False if Ray was already initialised by the caller, whose
    session is then used and left alone)."""
    import os
    import signal
    import threading

    import ray

    if ray.is_initialized():
        return False
    if address is not None and (why := unreachable(address)) is not None:
        raise RayStartError(f"Ray could not reach the cluster at {address}: {why}")
    os.environ.setdefault("RAY_AUTH_MODE", "disabled")  # a local, single-user machine or a private cluster
    kw: dict = {"include_dashboard": False, "log_to_driver": False, "configure_logging": False}
    # ray.init installs its own SIGTERM handler, which prints a C++ stack trace and exits 1 without
    # shutting the local cluster down; the caller's handler (the CLI's: an interrupt) comes back.
    main = threading.current_thread() is threading.main_thread()
    saved = signal.getsignal(signal.SIGTERM) if main else None
    try:
        if address is not None:
            ray.init(address=address, **kw)
        else:
            # "local": always a new cluster of our own, never one that `ray start` left behind (a
            # stale /tmp/ray/ray_current_cluster would otherwise be joined, or fail to be)
            ray.init(address="local", num_cpus=max(1, workers), **kw)
    except Exception as e:  # ray raises ValueError, ConnectionError, RuntimeError, TimeoutError
        where = f"the cluster at {address}" if address is not None else "a local cluster"
        msg = " ".join(str(e).split())
        raise RayStartError(f"Ray could not start {where}: {type(e).__name__}: {msg}") from None
    finally:
        if saved is not None:
            signal.signal(signal.SIGTERM, saved)
    return True


def _execute_ray(cells, fn, workers, address, done, on_event) -> None:
    import ray

    started = ray_init(workers, address)
    try:
        _run_on_ray(cells, fn, done, on_event)
    finally:
        if started:  # a local cluster we started (or our connection) ends with the sweep
            ray.shutdown()


def _run_on_ray(cells, fn, done, on_event) -> None:
    import ray
    from ray.util.queue import Queue

    events = Queue() if on_event is not None else None

    @ray.remote(num_cpus=1, max_retries=1)
    def run(c, q):
        return _guard(fn, c, q.put if q is not None else None)

    pending = {run.remote(c, events): i for i, c in enumerate(cells)}

    def pump() -> None:
        while events is not None and not events.empty():
            on_event(events.get())

    while pending:
        ready, _ = ray.wait(list(pending), num_returns=1, timeout=0.5)
        pump()
        for ref in ready:
            i = pending.pop(ref)
            try:
                o = ray.get(ref)
            except Exception as e:
                o = Outcome(None, f"{type(e).__name__}: {str(e).splitlines()[0]}", str(e))
            done(i, o)
    pump()
