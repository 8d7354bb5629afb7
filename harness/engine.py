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
"""
from __future__ import annotations

import math
import multiprocessing
import os
from typing import Callable, Iterable, List, Sequence


def default_workers() -> int:
    """Worker processes to use: the CPUs this process may run on."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except (AttributeError, OSError):
        return max(1, os.cpu_count() or 1)


def chunked(items: Sequence, chunk_size: int) -> List[list]:
    """items cut into consecutive lists of at most chunk_size."""
    if chunk_size < 1:
        raise ValueError(f"chunk_size must be >= 1, got {chunk_size!r}")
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


def map_chunks(func: Callable[[list], list], items: Iterable, workers: int | None = None,
               chunk_size: int | None = None, progress: bool = True, backend: str = "process",
               desc: str = "cells") -> list:
    """Apply func to chunks of items in parallel; return all results in item order.

    func: top-level function, list of items -> list of results (same length, same order)
    workers: worker processes (default: all CPUs available to this process)
    chunk_size: items per chunk (default: about three chunks per worker)
    progress: show a progress bar (tqdm, on stderr)
    backend: "process" (multiprocessing, spawn) or "serial"
    """
    items = list(items)
    if not items:
        return []
    workers = default_workers() if workers is None else int(workers)
    if workers < 1:
        raise ValueError(f"workers must be >= 1, got {workers!r}")
    if chunk_size is None:
        chunk_size = default_chunk_size(len(items), workers)
    if backend not in BACKENDS:
        raise ValueError(f"unknown backend {backend!r}; choose from {', '.join(BACKENDS)}")
    chunks = chunked(items, int(chunk_size))
    bar = _Progress(len(items), progress, desc)
    try:
        return BACKENDS[backend](func, chunks, workers, bar)
    finally:
        bar.close()
