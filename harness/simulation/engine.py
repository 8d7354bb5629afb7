"""Parallel execution of sweeps: run a function over chunks of work items on all cores.

``map_chunks(func, items)`` cuts ``items`` into chunks, hands each chunk to
``func`` in a worker process and returns the concatenated results in the order
of ``items``. ``func`` must be a top-level (picklable) function that takes a list
of items and returns a list with one result per item, in order; it can set up an
expensive resource once per chunk (one FMU instance per chunk, for FMU sweeps).

Engines, picked by ``scheduler``: None, "process" or "processes" (default; worker
processes started with the 'spawn' method, so every worker is a fresh interpreter
that loads the FMU's code anew and no state of the parent leaks into it; with one
worker or one chunk the work runs in this process unless ``isolated=True``),
"serial" (in this process; for debugging), an int N or "dask-local:N" (a
dask.distributed LocalCluster on 127.0.0.1 with N worker processes, one thread each,
started for the call and stopped after it), "tcp://host:port" (an existing Dask
scheduler; the connection gives up after DASK_CONNECT_TIMEOUT s), or a
distributed.Client. ``session(scheduler)`` starts a cluster (or connects) once for
several sweeps and yields a Client to pass as ``scheduler``. ``submit_chunks(...)`` is
map_chunks begun now and finished by ``.results()``: local workers start at once and a
feeder thread keeps them busy while this process does other work. Every engine gets the same
chunks and returns results in item order, so the numbers do not depend on the engine;
work that needs random numbers should take them from ``chunk_seeds(seed, n_chunks)``
(by chunk index, never by worker) or draw them in the parent.

Failure and interruption: an exception raised by ``func`` ends the call with that
exception, unless ``on_error(chunk, reason)`` is given, which then supplies that
chunk's results (a sweep can record a failed chunk and go on); a worker process that
dies (a crash in native code) fails exactly the chunk it held. However the call is
left (KeyboardInterrupt, ``harness.errors.Terminated`` included), local workers have
ended when it returns: they are terminated, not waited for. Spawned workers ignore
SIGINT (Ctrl-C reaches the whole process group; the parent decides) and are killed by
the kernel if the parent dies. A LocalCluster started by ``session`` is closed on the
way out.
"""
from __future__ import annotations

import contextlib
import logging
import math
import multiprocessing
import os
import re
import shutil
import signal
import tempfile
from typing import Callable, Iterable, List, Sequence
from harness.errors import UsageError
from harness.simulation.interrupts import deferred, sigint_ignored, signals_blocked

#: seconds to wait for an existing Dask scheduler (tcp://...) before giving up
DASK_CONNECT_TIMEOUT = float(os.environ.get("DISCBRAKE_DASK_TIMEOUT", "3"))


def default_workers() -> int:
    """Worker processes to use: the CPUs this process may run on."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except (AttributeError, OSError):
        return max(1, os.cpu_count() or 1)


def chunked(items: Sequence, chunk_size: int) -> List[list]:
    """items cut into consecutive lists of at most chunk_size."""
    if chunk_size < 1:
        raise UsageError(f"chunk_size must be >= 1, got {chunk_size!r}")
    return [list(items[i:i + chunk_size]) for i in range(0, len(items), chunk_size)]


def default_chunk_size(n_items: int, workers: int, chunks_per_worker: int = 3) -> int:
    """A chunk size giving each worker a few chunks (load balance vs per-chunk set-up)."""
    return max(1, math.ceil(n_items / (max(1, workers) * chunks_per_worker)))


class _Progress:
    """A tqdm progress bar counting items (a no-op when disabled or tqdm is missing)."""

    def __init__(self, total: int, enabled: bool, desc: str):
        self.bar = None
        if enabled:
            try:
                from tqdm import tqdm
                self.bar = tqdm(total=total, desc=desc, unit="item", dynamic_ncols=True)
            except ImportError:  # pragma: no cover - tqdm is a declared dependency
                self.bar = None

    def update(self, n: int):
        if self.bar is not None:
            self.bar.update(n)

    def close(self):
        if self.bar is not None:
            self.bar.close()


def _check(chunk, result):
    if not isinstance(result, (list, tuple)) or len(result) != len(chunk):
        raise RuntimeError(f"chunk function returned {type(result).__name__} of length "
                           f"{len(result) if hasattr(result, '__len__') else '?'} for "
                           f"{len(chunk)} items; it must return one result per item")
    return list(result)


def _serial(func, chunks, workers, progress, on_error=None):
    out = []
    for chunk in chunks:
        try:
            result = func(chunk)
        except Exception as exc:
            if on_error is None:
                raise
            result = on_error(chunk, f"{type(exc).__name__}: {exc}")
        out.extend(_check(chunk, result))
        progress.update(len(chunk))
    return out


def _worker(conn, func, scratch: str, parent_pid: int):
    """A spawned worker: run func on each (index, chunk) received; reply (index, kind, payload).

    It ignores SIGINT, dies with its parent, makes its temporary folders in the pool's
    scratch folder and ends with os._exit (pythonfmu's export library can abort at
    interpreter exit, see harness.cli.exit_process) once told to stop (None) or orphaned.
    """
    import sys
    import tempfile
    import traceback

    from harness.simulation.interrupts import worker_setup

    worker_setup(parent_pid)
    tempfile.tempdir = scratch
    code = 1  # unless the loop ends as asked (or orphaned)
    try:
        while True:
            try:
                msg = conn.recv()
            except (EOFError, OSError):
                code = 0
                break
            if msg is None:
                code = 0
                break
            index, chunk = msg
            try:
                reply = (index, "ok", func(chunk))
            except Exception as exc:
                reply = (index, "error", (exc, traceback.format_exc()))
            try:
                conn.send(reply)
            except Exception as exc:  # an unpicklable result or exception
                conn.send((index, "error", (RuntimeError(f"cannot send the result of chunk "
                                                         f"{index}: {type(exc).__name__}: {exc}"),
                                            traceback.format_exc())))
    finally:
        sys.stdout.flush()
        sys.stderr.flush()
        os._exit(code)


def _exit_reason(code) -> str:
    if code is not None and code < 0:
        try:
            return f"killed by {signal.Signals(-code).name}"
        except ValueError:
            return f"killed by signal {-code}"
    return f"exit code {code}"


#: longest the parent waits for its workers before it looks at pending signals again [s]
WAIT_POLL = 0.25


def _stop_workers(procs, graceful: bool, grace: float = 2.0) -> None:
    """End every worker: ask (graceful) or SIGTERM, then SIGKILL what is left; reap all."""
    import time

    if graceful:
        for proc, conn in procs:
            try:
                conn.send(None)
            except (OSError, ValueError):
                pass
    else:
        for proc, _ in procs:
            if proc.exitcode is None:
                proc.terminate()
    deadline = time.monotonic() + grace
    for proc, _ in procs:
        proc.join(max(0.0, deadline - time.monotonic()))
    for proc, conn in procs:
        if proc.exitcode is None:
            proc.kill()
            proc.join(1.0)
        conn.close()
        with contextlib.suppress(Exception):
            proc.close()


def _process(func, chunks, workers, progress, on_error=None):
    """Chunks on `workers` spawned processes, one chunk per worker at a time.

    Each worker is a fresh interpreter (the 'spawn' start method), so it loads the
    FMU's code anew and no state of the parent leaks into it. The parent knows which
    chunk each worker holds: a worker that dies (a crash in native code) fails exactly
    that chunk and is replaced. Whatever way this function is left (a result, an
    error, KeyboardInterrupt, harness.errors.Terminated), every worker has ended and
    the scratch folder holding the workers' temporary files is removed.
    """
    pool = _Pool(func, chunks, workers, on_error)
    try:
        pool.start()
        return pool.collect(progress)
    finally:
        pool.close()


class _Pool:
    """The worker processes of _process: start() spawns them and hands each its first chunk,
    collect() hands out the rest and gathers every result, close() ends every worker and
    removes the scratch folder (gracefully once collect() has finished, else terminated).

    start(feed=True) returns at once with the workers running (submit_chunks): a thread of
    this process, the feeder, then hands each worker its next chunk as it finishes one, so
    the workers stay busy while the caller does other work. The feeder only passes chunks
    and keeps results; anything else (a chunk's error, a worker that died, a result of the
    wrong length) stops it, and collect(), in the calling thread, deals with it as it always
    did (on_error, replacing the worker, raising)."""

    def __init__(self, func, chunks, workers, on_error=None):
        import collections

        self.func, self.chunks, self.on_error = func, chunks, on_error
        self.ctx = multiprocessing.get_context("spawn")
        self.n = min(workers, len(chunks))
        self.results: list = [None] * len(chunks)
        self.todo = collections.deque(range(len(chunks)))
        self.idle, self.busy = [], {}   # busy: connection -> (process, chunk index)
        self.procs = []
        self.scratch = None
        self.graceful = False
        self.closed = False
        self.feeder = None
        self.stop_feeding = None
        self.events = []      # what the feeder left for collect(): (process, conn, index, kind, payload)
        self.fed_items = 0    # items whose results the feeder kept

    def _start_one(self):
        parent, child = self.ctx.Pipe()
        proc = self.ctx.Process(target=_worker, args=(child, self.func, self.scratch, os.getpid()),
                                daemon=True, name="discbrake-worker")
        # a signal now takes effect once the worker is recorded. Blocking it in this thread
        # is not enough: the kernel hands a process-directed signal to any thread that does
        # not block it (tqdm's monitor, a host's), and Python then runs the handler here,
        # at the next bytecode, possibly inside start() between spawning the child and
        # writing its start-up data: the child read an empty pipe and printed an EOFError
        # traceback. Nor does the block hold: multiprocessing's resource tracker, started with
        # the first worker, unblocks SIGINT and SIGTERM when it has spawned its process.
        # deferred() replaces the handlers by ones that only note the signal.
        with deferred(), signals_blocked():
            proc.start()
            self.procs.append((proc, parent))
        child.close()
        return proc, parent

    def _hand_out(self):
        while self.todo and self.idle:
            proc, conn = self.idle.pop()
            i = self.todo.popleft()
            conn.send((i, self.chunks[i]))
            self.busy[conn] = (proc, i)

    def _ready(self):
        """The busy workers that replied or died (waits up to WAIT_POLL s for one)."""
        from multiprocessing.connection import wait

        busy = self.busy
        # with a timeout: a Ctrl-C the kernel hands to another thread of this process
        # (a host application's, a test's) sets Python's flag but does not wake a wait
        # without one; the main thread then acts on it within WAIT_POLL seconds
        ready = wait(list(busy) + [p.sentinel for p, _ in busy.values()], timeout=WAIT_POLL)
        return [c for c in busy if c in ready or busy[c][0].sentinel in ready]

    def _receive(self, conn):
        proc, i = self.busy.pop(conn)
        try:
            index, kind, payload = conn.recv()
        except (EOFError, OSError):  # the worker died holding chunk i
            kind, payload = "died", None
        return proc, conn, i, kind, payload

    def start(self, feed: bool = False):
        import threading
        from multiprocessing import resource_tracker

        # multiprocessing's resource tracker, started with the first worker, unblocks SIGINT
        # and SIGTERM when it has spawned its process (it does not restore the mask): started
        # here, before any worker, it leaves the block of _start_one whole, so that no worker
        # starts with the signals unblocked (a Ctrl-C then broke its imports: a traceback)
        resource_tracker.ensure_running()
        self.scratch = tempfile.mkdtemp(prefix="discbrake_pool_")
        for _ in range(self.n):
            self.idle.append(self._start_one())
        self._hand_out()
        if feed:
            self.stop_feeding = threading.Event()
            self.feeder = threading.Thread(target=self._feed, name="discbrake-feeder", daemon=True)
            self.feeder.start()

    def _feed(self):
        """The feeder thread (see the class docstring)."""
        try:
            while not self.stop_feeding.is_set() and (self.todo or self.busy):
                for conn in self._ready():
                    event = self._receive(conn)
                    proc, conn, i, kind, payload = event
                    if kind != "ok":
                        self.events.append(event)
                        return
                    self.idle.append((proc, conn))
                    self.results[i] = _check(self.chunks[i], payload)
                    self.fed_items += len(self.chunks[i])
                self._hand_out()
        except BaseException as exc:  # noqa: BLE001 - raised again by collect()
            self.events.append((None, None, None, "raise", exc))

    def _stop_feeder(self):
        if self.feeder is not None:
            self.stop_feeding.set()
            self.feeder.join()
            self.feeder = None

    def collect(self, progress):
        from multiprocessing.pool import RemoteTraceback

        chunks, results = self.chunks, self.results
        self._stop_feeder()
        if self.fed_items:
            progress.update(self.fed_items)
            self.fed_items = 0

        def failed(i, message):
            if self.on_error is None:
                raise RuntimeError(message)
            results[i] = _check(chunks[i], self.on_error(chunks[i], message))
            progress.update(len(chunks[i]))

        def handle(proc, conn, i, kind, payload):
            if kind == "raise":
                raise payload
            if kind == "died":
                proc.join(1.0)
                failed(i, f"worker process died ({_exit_reason(proc.exitcode)}) while "
                          f"running chunk {i} of {len(chunks)}")
                if self.todo:
                    self.idle.append(self._start_one())
                return
            self.idle.append((proc, conn))
            if kind == "ok":
                results[i] = _check(chunks[i], payload)
                progress.update(len(chunks[i]))
                return
            exc, tb = payload
            if self.on_error is None:
                exc.__cause__ = RemoteTraceback(tb)
                raise exc
            failed(i, f"{type(exc).__name__}: {exc}")

        while self.events:
            handle(*self.events.pop(0))
        while self.todo or self.busy:
            self._hand_out()
            for conn in self._ready():
                handle(*self._receive(conn))
        self.graceful = True
        return [r for part in results for r in part]

    def close(self):
        if self.closed:
            return
        self.closed = True
        # a second Ctrl-C/SIGTERM must not cut the clean-up short (that left discbrake_pool_*
        # folders behind): it waits until every worker has ended and the scratch folder is gone
        with signals_blocked():
            self._stop_feeder()
            _stop_workers(self.procs, self.graceful)
            if self.scratch is not None:
                shutil.rmtree(self.scratch, ignore_errors=True)
                if os.path.exists(self.scratch):  # a worker still writing when it was killed
                    shutil.rmtree(self.scratch, ignore_errors=True)


# --------------------------------------------------------------------------- Dask

_DASK_LOCAL = re.compile(r"^dask-local(?::(.*))?$")


def parse_scheduler(scheduler):
    """(kind, value) of a scheduler spec; raises ValueError for a bad one.

    kinds: ("process", None), ("serial", None), ("dask-local", N or None),
    ("dask", "tcp://host:port"), ("client", distributed.Client)
    """
    if scheduler is None:
        return "process", None
    if isinstance(scheduler, bool):
        raise UsageError(f"bad scheduler {scheduler!r}")
    if isinstance(scheduler, int):
        if scheduler < 1:
            raise UsageError(f"a local Dask cluster needs >= 1 workers, got {scheduler}")
        return "dask-local", scheduler
    if isinstance(scheduler, str):
        s = scheduler.strip()
        if s in ("process", "processes", "local"):
            return "process", None
        if s == "serial":
            return "serial", None
        if s.isdigit():
            return parse_scheduler(int(s))
        m = _DASK_LOCAL.match(s)
        if m:
            if m.group(1) is None or m.group(1) == "":
                return "dask-local", None
            if not m.group(1).isdigit() or int(m.group(1)) < 1:
                raise UsageError(f"bad scheduler {s!r}: use dask-local:N with N >= 1 workers")
            return "dask-local", int(m.group(1))
        if re.match(r"^(tcp|tls|inproc|ucx)://[^\s/]+$", s):
            return "dask", s
        raise UsageError(f"unknown scheduler {s!r}: use processes, serial, dask-local:N, an "
                         "integer N or tcp://host:port")
    if hasattr(scheduler, "map") and hasattr(scheduler, "scheduler_info"):
        return "client", scheduler
    raise UsageError(f"bad scheduler {scheduler!r}")


def check_scheduler(scheduler) -> None:
    """Raise UsageError if scheduler is not a valid spec, or names Dask while the 'dask'
    extra is not installed (does not connect or start anything)."""
    kind, _ = parse_scheduler(scheduler)
    if kind in ("dask-local", "dask"):
        from harness.errors import require

        require("distributed", "dask", f"--scheduler {scheduler}")


def _connect(address: str, timeout: float):
    from distributed import Client

    try:
        return Client(address, timeout=timeout, set_as_default=False)
    except (OSError, TimeoutError) as exc:
        raise UsageError(f"cannot connect to the Dask scheduler at {address} within "
                         f"{timeout:g} s ({exc})") from None


@contextlib.contextmanager
def session(scheduler=None, workers: int | None = None,
            connect_timeout: float | None = None):
    """Start a local Dask cluster or connect to one once; yield what to pass as scheduler.

    For process/serial specs and Clients this yields scheduler unchanged. A
    "dask-local[:N]"/int spec starts LocalCluster(n_workers=N (default: workers, else
    all CPUs), threads_per_worker=1, processes=True) on 127.0.0.1 without a dashboard,
    and closes it on exit. "tcp://..." connects with connect_timeout (default
    DASK_CONNECT_TIMEOUT) and disconnects on exit.
    """
    check_scheduler(scheduler)
    kind, value = parse_scheduler(scheduler)
    if kind == "dask-local":
        import dask
        from distributed import Client, LocalCluster

        n = value or workers or default_workers()
        # the workers' files (Dask's and the FMUs' extracted to temporary folders) go to one
        # scratch folder, removed on the way out even if a worker was killed mid-run; no
        # dashboard, and the scheduler's HTTP server (always started) on a free port, not on
        # 8787 with a "Port 8787 is already in use" warning when another cluster runs
        scratch = tempfile.mkdtemp(prefix="discbrake_dask_")
        cluster = client = None
        done = False
        try:
            # SIGTERM during start-up acts once there is a cluster to close. SIGINT is
            # ignored meanwhile (the Dask workers inherit that and keep ignoring it):
            # Ctrl-C reaches the whole process group, and a Dask worker hit by it while
            # starting fails the start-up with a traceback; a Ctrl-C in these 1-3 s is lost
            # Dask's own work space (its lock files) goes there too, not to the system temp
            # folder, where it would stay behind
            with dask.config.set({"temporary-directory": scratch}):
                with deferred(), sigint_ignored():
                    cluster = LocalCluster(n_workers=int(n), threads_per_worker=1, processes=True,
                                           dashboard_address=None, host="127.0.0.1",
                                           scheduler_kwargs={"dashboard_address": "127.0.0.1:0"},
                                           local_directory=scratch, silence_logs=logging.ERROR)
                    client = Client(cluster, set_as_default=False)
                    client.run(_use_tempdir, scratch)
                yield client
                done = True
        finally:
            _close_local_cluster(cluster, client, scratch, interrupted=not done)
    elif kind == "dask":
        client = _connect(value, DASK_CONNECT_TIMEOUT if connect_timeout is None
                          else connect_timeout)
        try:
            yield client
        finally:
            client.close()
    else:
        yield scheduler


def _close_local_cluster(cluster, client, scratch: str, interrupted: bool) -> None:
    """Close client and cluster and remove the scratch folder (each step even if one fails).

    interrupted (or failed): the work in flight is disposable, so the workers are killed
    first instead of waiting for busy ones (see _kill_dask_workers), and Dask's logging
    is off while the cluster goes down (its comms to the killed workers break, which it
    logs with tracebacks: noise after the one line that says the run was interrupted).
    """
    semaphores = []
    logging_was = logging.root.manager.disable
    if interrupted:
        logging.disable(logging.CRITICAL)
    try:
        if interrupted and cluster is not None:
            semaphores = _nanny_semaphores(cluster)
            _kill_dask_workers(cluster)
        if client is not None:
            client.close()
    finally:
        try:
            if cluster is not None:
                cluster.close()
        finally:
            shutil.rmtree(scratch, ignore_errors=True)
            _release_semaphores(semaphores)
            logging.disable(logging_was)


def _nanny_semaphores(cluster) -> list:
    """The multiprocessing semaphores of the nannies' worker-process queues (see below)."""
    found = []
    for nanny in list(getattr(cluster, "workers", {}).values()):
        wp = getattr(nanny, "process", None)
        for q in (getattr(wp, "init_result_q", None), getattr(wp, "child_stop_q", None)):
            for name in ("_rlock", "_wlock", "_sem"):
                lock = getattr(q, name, None)
                if lock is not None and hasattr(lock, "_semlock"):
                    found.append(lock)
    return found


def _release_semaphores(locks) -> None:
    """Run the cleanup (unlink, unregister) of these semaphores now, not at garbage collection.

    On an interrupt the unwinding traceback keeps the closed cluster's nanny queues alive
    until the command line ends with os._exit; their semaphores then stay registered and
    the resource tracker prints "There appear to be N leaked semaphore objects" on stderr.
    """
    from multiprocessing import util

    wanted = {id(lock) for lock in locks}
    for key, fin in list(getattr(util, "_finalizer_registry", {}).items()):
        ref = getattr(fin, "_weakref", None)
        obj = ref() if ref is not None else None
        if obj is not None and id(obj) in wanted:
            with contextlib.suppress(Exception):
                fin()


def _use_tempdir(folder: str) -> None:
    """On a Dask worker: make temporary files and folders in folder."""
    import tempfile

    tempfile.tempdir = folder


def _kill_dask_workers(cluster) -> None:
    """SIGKILL the worker processes of a LocalCluster, with their nannies' restart off.

    A worker in the middle of a long FMU run does not answer a graceful close: closing
    would wait for it and fill stderr with heartbeat errors. Its results are no longer
    wanted, so it ends now; cluster.close() then closes the nannies and the scheduler.
    """
    from distributed.core import Status

    for nanny in list(getattr(cluster, "workers", {}).values()):
        pid = getattr(nanny, "pid", None)
        with contextlib.suppress(Exception):
            # a nanny restarts a worker that died, unless it is closing gracefully; then
            # it closes itself (the path of a retired worker)
            nanny.status = Status.closing_gracefully
        if pid:
            with contextlib.suppress(OSError):
                os.kill(pid, signal.SIGKILL)


def dask_workers(client) -> int:
    """Number of workers (threads) the Dask cluster has now."""
    info = client.scheduler_info().get("workers", {})
    return max(1, sum(int(w.get("nthreads", 1)) for w in info.values()))


def _dask(func, chunks, client, progress, on_error=None):
    return _dask_gather(client.map(func, chunks, pure=False), chunks, client, progress, on_error)


def _dask_gather(futures, chunks, client, progress, on_error=None):
    """The results of _dask's futures (one per chunk), in chunk order."""
    from distributed import as_completed

    index = {f.key: i for i, f in enumerate(futures)}
    results = [None] * len(chunks)
    try:
        for fut in as_completed(futures, loop=client.loop):
            i = index[fut.key]
            try:
                result = fut.result()
            except Exception as exc:  # func raised, or its worker died too often (KilledWorker)
                if on_error is None:
                    raise
                result = on_error(chunks[i], f"{type(exc).__name__}: {exc}")
            results[i] = _check(chunks[i], result)
            progress.update(len(chunks[i]))
    except BaseException:
        client.cancel(futures)
        raise
    return [r for part in results for r in part]


def chunk_seeds(seed, n_chunks: int):
    """One numpy SeedSequence per chunk index, spawned from seed (same on every engine)."""
    import numpy as np

    return np.random.SeedSequence(seed).spawn(int(n_chunks))


def _plan(kind: str, value, items: list, workers, chunk_size):
    """(workers, chunks) of a call of map_chunks or submit_chunks: the workers asked for (a
    distributed.Client's own count, else all CPUs available) and items cut into chunks
    (about three a worker unless chunk_size is given)."""
    if kind == "client":
        workers = dask_workers(value) if workers is None else int(workers)
    workers = default_workers() if workers is None else int(workers)
    if workers < 1:
        raise UsageError(f"workers must be >= 1, got {workers!r}")
    if chunk_size is None:
        chunk_size = default_chunk_size(len(items), workers)
    return workers, chunked(items, int(chunk_size))


def map_chunks(func: Callable[[list], list], items: Iterable, workers: int | None = None,
               chunk_size: int | None = None, progress: bool = True, desc: str = "cells",
               scheduler=None, on_error: Callable[[list, str], list] | None = None,
               isolated: bool = False) -> list:
    """Apply func to chunks of items in parallel; return all results in item order.

    func: top-level function, list of items -> list of results (same length, same order)
    workers: worker processes (default: all CPUs available to this process)
    chunk_size: items per chunk (default: about three chunks per worker)
    progress: show a progress bar (tqdm, on stderr)
    scheduler: None or "process(es)" (local spawned processes), "serial", N or
        "dask-local:N", "tcp://host:port" or a distributed.Client (see the module docstring)
    on_error: (chunk, reason) -> that chunk's results, for a chunk whose func raised an
        Exception or whose worker died; None: the call raises instead
    isolated: with local processes, run in worker processes even with one worker or one
        chunk (never in this process: e.g. to run a given FMU build's own code)
    """
    kind, value = parse_scheduler(scheduler)
    items = list(items)
    if kind in ("dask-local", "dask"):
        if not items:
            return []
        with session(scheduler, workers=workers) as client:
            return map_chunks(func, items, workers=None, chunk_size=chunk_size,
                              progress=progress, desc=desc, scheduler=client,
                              on_error=on_error)
    if not items:
        return []
    workers, chunks = _plan(kind, value, items, workers, chunk_size)
    bar = _Progress(len(items), progress, desc)
    try:
        if kind == "client":
            return _dask(func, chunks, value, bar, on_error)
        if kind == "serial" or (not isolated and (workers <= 1 or len(chunks) <= 1)):
            return _serial(func, chunks, workers, bar, on_error)
        return _process(func, chunks, workers, bar, on_error)
    finally:
        bar.close()


class Submitted:
    """Chunks handed to an engine by submit_chunks; results() waits for them (once).

    A context manager: however its block is left, the local workers have ended when it
    exits (terminated unless results() has returned) and a Dask client's futures that are
    still running are cancelled.
    """

    def __init__(self, n_items, progress, desc, pool=None, futures=None, client=None,
                 chunks=None, on_error=None, later=None):
        self._n, self._progress, self._desc = n_items, progress, desc
        self._pool, self._futures, self._client = pool, futures, client
        self._chunks, self._on_error, self._later = chunks, on_error, later
        self._done = False

    def results(self) -> list:
        """All results in item order (as map_chunks returns them); the progress bar runs here."""
        if self._done:
            raise RuntimeError("results() of submitted chunks can be taken once")
        self._done = True
        if self._later is not None:
            return self._later()
        bar = _Progress(self._n, self._progress, self._desc)
        try:
            if self._pool is not None:
                try:
                    return self._pool.collect(bar)
                finally:
                    self._pool.close()
            if self._futures is None:
                return []
            return _dask_gather(self._futures, self._chunks, self._client, bar, self._on_error)
        finally:
            bar.close()

    def close(self) -> None:
        if self._pool is not None:
            self._pool.close()
        if self._futures is not None and not self._done:
            with contextlib.suppress(Exception):
                self._client.cancel(self._futures)
        self._done = True

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()
        return False


def submit_chunks(func: Callable[[list], list], items: Iterable, workers: int | None = None,
                  chunk_size: int | None = None, progress: bool = True, desc: str = "cells",
                  scheduler=None, on_error: Callable[[list, str], list] | None = None,
                  isolated: bool = False) -> Submitted:
    """map_chunks begun now and finished by .results(), so the work runs while this process
    does something else (the stability verb's FMU runs beside its eigenvalue map).

    The arguments and the results are map_chunks'. Local worker processes are started and
    each is handed its first chunk before this returns (the rest as they finish, inside
    results()); a distributed.Client is given every chunk at once. What runs in this process
    (serial; one worker or one chunk, unless isolated) and a "dask-local:N" or
    "tcp://host:port" spec (a cluster of the call's own; start one with session() to share
    it) run inside results(), as map_chunks would. Use the handle as a context manager:

        with submit_chunks(func, items, workers=2) as pending:
            ...                       # other work
            results = pending.results()
    """
    kind, value = parse_scheduler(scheduler)
    items = list(items)
    lazy = dict(workers=workers, chunk_size=chunk_size, progress=progress, desc=desc,
                scheduler=scheduler, on_error=on_error, isolated=isolated)
    if kind in ("dask-local", "dask", "serial") or not items:
        return Submitted(len(items), progress, desc,
                         later=lambda: map_chunks(func, items, **lazy))
    workers, chunks = _plan(kind, value, items, workers, chunk_size)
    if kind == "client":
        return Submitted(len(items), progress, desc, chunks=chunks, client=value,
                         futures=value.map(func, chunks, pure=False), on_error=on_error)
    if not isolated and (workers <= 1 or len(chunks) <= 1):
        return Submitted(len(items), progress, desc,
                         later=lambda: map_chunks(func, items, **lazy))
    pool = _Pool(func, chunks, workers, on_error)
    try:
        pool.start(feed=True)
    except BaseException:
        pool.close()
        raise
    return Submitted(len(items), progress, desc, pool=pool)
