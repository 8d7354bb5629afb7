"""Chunk functions and work items for tests/test_design_engine.py's spawned workers.

A module of its own with only the standard library, so a spawned worker imports it in a
moment (not the test module with numpy and pytest). ``MARK`` is set by the parent before a
pool starts: a worker started fresh ('spawn') sees the module's own value, a forked one the
parent's.
"""
from __future__ import annotations

import multiprocessing
import os
import signal
import tempfile

MARK = "fresh"


def where(chunk):
    """Per item: the worker's temporary folder, process name, MARK and pid."""
    return [(tempfile.gettempdir(), multiprocessing.current_process().name, MARK, os.getpid())
            for _ in chunk]


class ExitOnArrival:
    """An item whose unpickling ends the worker that receives it with exit code `code`
    (the worker dies holding the chunk, before the chunk function runs)."""

    def __init__(self, code: int):
        self.code = code

    def __reduce__(self):
        return os._exit, (self.code,)


class KilledOnArrival:
    """An item whose unpickling kills the receiving worker with SIGKILL (a crash in native
    code, as far as the parent can tell)."""

    def __reduce__(self):
        return signal.raise_signal, (signal.SIGKILL,)


def nap_or_fail(chunk):
    """Item (folder, "nap"): note SIGTERM in folder/terminated, say ready, sleep 60 s.
    Item (folder, "fail"): once the napping worker is ready, raise ValueError."""
    import time
    from pathlib import Path

    folder, role = chunk[0]
    folder = Path(folder)
    if role == "nap":
        def on_term(signum, frame):
            (folder / "terminated").write_text(str(os.getpid()))
            os._exit(0)

        signal.signal(signal.SIGTERM, on_term)
        (folder / "ready").write_text("")
        time.sleep(60)
        return [None]
    deadline = time.monotonic() + 30
    while not (folder / "ready").exists() and time.monotonic() < deadline:
        time.sleep(0.02)
    raise ValueError("failed while another worker is busy")


def remove_tempdir(chunk):
    """Remove this worker's temporary folder (the pool's scratch folder), return the chunk."""
    import shutil

    shutil.rmtree(tempfile.gettempdir())
    return list(chunk)


def touch(chunk):
    """Create each item (a file path); return the items."""
    for path in chunk:
        open(path, "w").close()
    return list(chunk)


def sleepy(chunk):
    """Sleep each item's seconds; return the items."""
    import time

    for s in chunk:
        time.sleep(s)
    return list(chunk)
