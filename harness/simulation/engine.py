"""Parallel execution of sweeps: run a function over chunks of work items on all cores.

``map_chunks(func, items)`` cuts ``items`` into chunks, hands each chunk to
``func`` in a worker process and returns the concatenated results in the order
of ``items``. ``func`` must be a top-level (picklable) function that takes a list
of items and returns a list with one result per item, in order; it can set up an
expensive resource once per chunk (one FMU instance per chunk, for FMU sweeps).

Backends: ``"process"`` (default; multiprocessing with the 'spawn' start method,
so every worker is a fresh interpreter that loads the FMU's code anew, and no
state of the parent leaks into it) and ``"serial"`` (in this process; for
debugging and one-worker runs). Other backends can be added to ``BACKENDS``.

Dask: ``map_chunks(..., scheduler=...)`` picks the engine instead of ``backend``:
None, "process" or "processes" (local processes, as above), "serial", an int N or
"dask-local:N" (a dask.distributed LocalCluster on 127.0.0.1 with N worker processes,
one thread each, started for the call and stopped after it), "tcp://host:port" (an
existing Dask scheduler; the connection gives up after DASK_CONNECT_TIMEOUT s), or a
distributed.Client. ``session(scheduler)`` starts a cluster (or connects) once for
several sweeps and yields a Client to pass as ``scheduler``. Every engine gets the same
chunks and returns results in item order, so the numbers do not depend on the engine;
work that needs random numbers should take them from ``chunk_seeds(seed, n_chunks)``
(by chunk index, never by worker) or draw them in the parent.
"""
from __future__ import annotations

import contextlib
import logging
import math
import multiprocessing
import os
import re
from typing import Callable, Iterable, List, Sequence
from harness.errors import UsageError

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


def _serial(func, chunks, workers, progress):
    out = []
    for chunk in chunks:
        out.extend(_check(chunk, func(chunk)))
        progress.update(len(chunk))
    return out


def _process(func, chunks, workers, progress):
    if workers <= 1 or len(chunks) <= 1:
        return _serial(func, chunks, workers, progress)
    ctx = multiprocessing.get_context("spawn")
    out = []
    with ctx.Pool(processes=min(workers, len(chunks))) as pool:
        for chunk, result in zip(chunks, pool.imap(func, chunks)):
            out.extend(_check(chunk, result))
            progress.update(len(chunk))
    return out


#: backend name -> runner(func, chunks, workers, progress) -> flat list of results
BACKENDS = {"process": _process, "serial": _serial}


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
    """Raise ValueError if scheduler is not a valid spec (does not connect or start anything)."""
    parse_scheduler(scheduler)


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
    kind, value = parse_scheduler(scheduler)
    if kind == "dask-local":
        from distributed import Client, LocalCluster

        n = value or workers or default_workers()
        cluster = LocalCluster(n_workers=int(n), threads_per_worker=1, processes=True,
                               dashboard_address=None, host="127.0.0.1",
                               silence_logs=logging.ERROR)
        try:
            client = Client(cluster, set_as_default=False)
            try:
                yield client
            finally:
                client.close()
        finally:
            cluster.close()
    elif kind == "dask":
        client = _connect(value, DASK_CONNECT_TIMEOUT if connect_timeout is None
                          else connect_timeout)
        try:
            yield client
        finally:
            client.close()
    else:
        yield scheduler


def dask_workers(client) -> int:
    """Number of workers (threads) the Dask cluster has now."""
    info = client.scheduler_info().get("workers", {})
    return max(1, sum(int(w.get("nthreads", 1)) for w in info.values()))


def _dask(func, chunks, client, progress):
    from distributed import as_completed

    futures = client.map(func, chunks, pure=False)
    index = {f.key: i for i, f in enumerate(futures)}
    results = [None] * len(chunks)
    try:
        for fut in as_completed(futures, loop=client.loop):
            i = index[fut.key]
            results[i] = _check(chunks[i], fut.result())
            progress.update(len(chunks[i]))
    except BaseException:
        client.cancel(futures)
        raise
    return [r for part in results for r in part]


def chunk_seeds(seed, n_chunks: int):
    """One numpy SeedSequence per chunk index, spawned from seed (same on every engine)."""
    import numpy as np

    return np.random.SeedSequence(seed).spawn(int(n_chunks))


def map_chunks(func: Callable[[list], list], items: Iterable, workers: int | None = None,
               chunk_size: int | None = None, progress: bool = True, backend: str = "process",
               desc: str = "cells", scheduler=None) -> list:
    """Apply func to chunks of items in parallel; return all results in item order.

    func: top-level function, list of items -> list of results (same length, same order)
    workers: worker processes (default: all CPUs available to this process)
    chunk_size: items per chunk (default: about three chunks per worker)
    progress: show a progress bar (tqdm, on stderr)
    backend: "process" (multiprocessing, spawn) or "serial"
    scheduler: None (use backend), "process(es)", "serial", N or "dask-local:N",
        "tcp://host:port" or a distributed.Client (see the module docstring)
    """
    kind, value = parse_scheduler(scheduler)
    if scheduler is not None and kind in ("process", "serial"):
        backend = kind
    items = list(items)
    if kind in ("dask-local", "dask"):
        if not items:
            check_scheduler(scheduler)
            return []
        with session(scheduler, workers=workers) as client:
            return map_chunks(func, items, workers=None, chunk_size=chunk_size,
                              progress=progress, desc=desc, scheduler=client)
    if not items:
        return []
    if kind == "client":
        workers = dask_workers(value) if workers is None else int(workers)
    workers = default_workers() if workers is None else int(workers)
    if workers < 1:
        raise UsageError(f"workers must be >= 1, got {workers!r}")
    if chunk_size is None:
        chunk_size = default_chunk_size(len(items), workers)
    if backend not in BACKENDS:
        raise UsageError(f"unknown backend {backend!r}; choose from {', '.join(BACKENDS)}")
    chunks = chunked(items, int(chunk_size))
    bar = _Progress(len(items), progress, desc)
    try:
        if kind == "client":
            return _dask(func, chunks, value, bar)
        return BACKENDS[backend](func, chunks, workers, bar)
    finally:
        bar.close()
