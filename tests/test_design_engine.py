"""The parallel engine's bookkeeping (harness/simulation/engine.py), fast (issue 23 s.7).

Chunking, the scheduler specs, the serial path, results in item order whatever the engine,
on_error, a chunk function that breaks its contract, and the spawned-process path with
builtins as chunk functions (``list`` returns its chunk; ``dict`` on numbers raises in the
worker), so no test module has to be imported by a worker. The Dask engines need the
'dask' extra and a cluster: tests/test_engine.py runs them.
"""
from __future__ import annotations

import os

import numpy as np
import pytest

from harness.errors import UsageError
from harness.simulation import engine as E


def test_chunked_is_consecutive_and_complete():
    items = list(range(10))
    assert E.chunked(items, 3) == [[0, 1, 2], [3, 4, 5], [6, 7, 8], [9]]
    assert E.chunked(items, 10) == [items] and E.chunked(items, 11) == [items]
    assert E.chunked(items, 1) == [[i] for i in items]
    assert E.chunked([], 2) == []
    assert E.chunked((1, 2, 3), 2) == [[1, 2], [3]]
    for bad in (0, -1):
        with pytest.raises(UsageError, match=f"chunk_size must be >= 1, got {bad}"):
            E.chunked(items, bad)


@pytest.mark.parametrize("n, workers, per, expect", [
    (100, 4, 3, 9), (12, 4, 3, 1), (13, 4, 3, 2), (1, 8, 3, 1), (0, 4, 3, 1), (10, 0, 3, 4),
    (10, 1, 1, 10), (30, 2, 5, 3)])
def test_default_chunk_size(n, workers, per, expect):
    assert E.default_chunk_size(n, workers, per) == expect
    # about `per` chunks per worker: never more than that, at least one item each
    size = E.default_chunk_size(n, workers, per)
    assert size >= 1 and (n == 0 or len(E.chunked(list(range(n)), size)) <= max(1, workers) * per)


def test_default_chunk_size_default_is_three_chunks_per_worker():
    assert E.default_chunk_size(60, 4) == 5


def test_default_workers_is_the_affinity():
    assert E.default_workers() == len(os.sched_getaffinity(0))


@pytest.mark.parametrize("spec, expect", [
    (None, ("process", None)), ("process", ("process", None)), ("processes", ("process", None)),
    ("local", ("process", None)), (" serial ", ("serial", None)), ("serial", ("serial", None)),
    (3, ("dask-local", 3)), (1, ("dask-local", 1)), ("4", ("dask-local", 4)),
    ("dask-local", ("dask-local", None)), ("dask-local:", ("dask-local", None)),
    ("dask-local:2", ("dask-local", 2)), ("tcp://10.0.0.1:8786", ("dask", "tcp://10.0.0.1:8786")),
    ("tls://h:1", ("dask", "tls://h:1")), ("inproc://x", ("dask", "inproc://x")),
    ("ucx://h:2", ("dask", "ucx://h:2"))])
def test_parse_scheduler(spec, expect):
    assert E.parse_scheduler(spec) == expect


@pytest.mark.parametrize("spec, message", [
    (True, "bad scheduler True"), (False, "bad scheduler False"),
    (0, "a local Dask cluster needs >= 1 workers, got 0"), (-2, "needs >= 1 workers, got -2"),
    ("0", "needs >= 1 workers, got 0"),
    ("dask-local:0", "bad scheduler 'dask-local:0': use dask-local:N with N >= 1 workers"),
    ("dask-local:x", "use dask-local:N"), ("dask-local:-1", "use dask-local:N"),
    ("http://h:1", "unknown scheduler 'http://h:1': use processes, serial, dask-local:N, an integer N or tcp://host:port"),
    ("tcp://h:1/x", "unknown scheduler"), ("tcp:// h", "unknown scheduler"), ("xserial", "unknown scheduler"),
    ("dask-localx", "unknown scheduler"), (2.5, "bad scheduler 2.5"), (object, "bad scheduler")])
def test_parse_scheduler_refusals(spec, message):
    with pytest.raises(UsageError) as e:
        E.parse_scheduler(spec)
    assert message in str(e.value)


def test_a_client_like_object_is_a_client():
    class Client:
        def map(self):
            pass

        def scheduler_info(self):
            return {"workers": {"a": {"nthreads": 2}, "b": {"nthreads": 3}, "c": {}}}

    c = Client()
    assert E.parse_scheduler(c) == ("client", c)
    assert E.dask_workers(c) == 6

    class Empty(Client):
        def scheduler_info(self):
            return {}
    assert E.dask_workers(Empty()) == 1

    class MapOnly:
        def map(self):
            pass
    with pytest.raises(UsageError):
        E.parse_scheduler(MapOnly())


def test_check_scheduler():
    E.check_scheduler(None)
    E.check_scheduler("serial")
    with pytest.raises(UsageError, match="unknown scheduler"):
        E.check_scheduler("nope")


def test_check_is_one_result_per_item():
    assert E._check([1, 2], (3, 4)) == [3, 4]
    with pytest.raises(RuntimeError, match=r"returned list of length 1 for 2 items; it must return one"):
        E._check([1, 2], [3])
    with pytest.raises(RuntimeError, match=r"returned int of length \? for 1 items"):
        E._check([1], 5)
    with pytest.raises(RuntimeError, match=r"returned str of length 1 for 1 items"):
        E._check([1], "a")


def _double(chunk):
    return [2 * x for x in chunk]


def _fail_on_three(chunk):
    if 3 in chunk:
        raise ValueError("three")
    return [-x for x in chunk]


class _Count:
    def __init__(self):
        self.n = 0

    def update(self, n):
        self.n += n


def test_serial_in_order_with_progress_and_on_error():
    bar = _Count()
    assert E._serial(_double, [[1, 2], [3]], 1, bar) == [2, 4, 6] and bar.n == 3
    seen = []

    def on_error(chunk, reason):
        seen.append((chunk, reason))
        return [None] * len(chunk)

    bar = _Count()
    assert E._serial(_fail_on_three, [[1, 2], [3, 4], [5]], 1, bar, on_error) == [-1, -2, None, None, -5]
    assert seen == [([3, 4], "ValueError: three")] and bar.n == 5
    with pytest.raises(ValueError, match="three"):
        E._serial(_fail_on_three, [[3]], 1, _Count())
    with pytest.raises(RuntimeError, match="one result per item"):
        E._serial(lambda c: [], [[1]], 1, _Count())
    with pytest.raises(RuntimeError, match="one result per item"):
        E._serial(_fail_on_three, [[3]], 1, _Count(), lambda c, r: [])


@pytest.mark.parametrize("scheduler", [None, "serial", "processes"])
def test_map_chunks_in_this_process_keeps_the_order(scheduler):
    items = list(range(23))
    assert E.map_chunks(_double, items, workers=1, chunk_size=4, progress=False,
                        scheduler=scheduler) == [2 * i for i in items]
    assert E.map_chunks(_double, iter(items), workers=1, progress=False, scheduler=scheduler) == \
        [2 * i for i in items]
    assert E.map_chunks(_double, [], progress=False, scheduler=scheduler) == []


def test_map_chunks_serial_uses_the_chunks_and_on_error():
    calls = []

    def record(chunk):
        calls.append(list(chunk))
        return chunk

    assert E.map_chunks(record, range(7), workers=1, chunk_size=3, progress=False) == list(range(7))
    assert calls == [[0, 1, 2], [3, 4, 5], [6]]
    calls.clear()
    E.map_chunks(record, range(12), workers=2, progress=False, scheduler="serial")
    assert calls == [[0, 1], [2, 3], [4, 5], [6, 7], [8, 9], [10, 11]]  # 12 / (2 * 3)
    calls.clear()
    E.map_chunks(record, range(5), workers=8, chunk_size=5, progress=False)  # one chunk: here
    assert calls == [[0, 1, 2, 3, 4]]
    out = E.map_chunks(_fail_on_three, range(6), workers=1, chunk_size=2, progress=False,
                       on_error=lambda chunk, reason: [reason] * len(chunk))
    assert out == [0, -1, "ValueError: three", "ValueError: three", -4, -5]


def test_map_chunks_refuses_no_workers():
    for bad in (0, -1):
        with pytest.raises(UsageError, match=f"workers must be >= 1, got {bad}"):
            E.map_chunks(_double, [1], workers=bad, progress=False)
    with pytest.raises(UsageError, match="unknown scheduler"):
        E.map_chunks(_double, [1], progress=False, scheduler="bogus")


def test_map_chunks_with_a_client_uses_dask_in_item_order(monkeypatch):
    got = {}

    class Client:
        def map(self):
            pass

        def scheduler_info(self):
            return {"workers": {"a": {"nthreads": 2}}}

    def fake_dask(func, chunks, client, progress, on_error=None):
        got["chunks"] = chunks
        return [r for c in chunks for r in func(c)]

    monkeypatch.setattr(E, "_dask", fake_dask)
    assert E.map_chunks(_double, range(12), progress=False, scheduler=Client()) == [2 * i for i in range(12)]
    assert got["chunks"] == E.chunked(list(range(12)), 2)  # 2 threads -> 12 / 6
    E.map_chunks(_double, range(12), workers=1, progress=False, scheduler=Client())
    assert got["chunks"] == E.chunked(list(range(12)), 4)
    assert E.map_chunks(_double, [], progress=False, scheduler=Client()) == []


def test_map_chunks_with_a_dask_spec_opens_a_session(monkeypatch):
    import contextlib

    opened = []

    class Client:
        def map(self):
            pass

        def scheduler_info(self):
            return {"workers": {"a": {"nthreads": 1}, "b": {"nthreads": 1}}}

    @contextlib.contextmanager
    def fake_session(scheduler, workers=None):
        opened.append((scheduler, workers))
        yield Client()

    monkeypatch.setattr(E, "session", fake_session)
    monkeypatch.setattr(E, "_dask", lambda func, chunks, client, progress, on_error=None:
                        [r for c in chunks for r in func(c)])
    assert E.map_chunks(_double, range(5), workers=3, progress=False, scheduler="dask-local:2") == \
        [0, 2, 4, 6, 8]
    assert opened == [("dask-local:2", 3)]
    assert E.map_chunks(_double, [], progress=False, scheduler="tcp://h:1") == []
    assert len(opened) == 1  # nothing to do: no cluster


def test_session_passes_process_specs_through():
    with E.session(None) as s:
        assert s is None
    with E.session("serial") as s:
        assert s == "serial"
    with pytest.raises(UsageError):
        with E.session("bogus"):
            pass


def test_chunk_seeds_are_by_index():
    a = E.chunk_seeds(7, 4)
    b = E.chunk_seeds(7, 6)
    assert len(a) == 4 and len(b) == 6
    for x, y in zip(a, b):
        assert np.array_equal(np.random.default_rng(x).random(3), np.random.default_rng(y).random(3))
    assert not np.array_equal(np.random.default_rng(a[0]).random(3), np.random.default_rng(a[1]).random(3))
    c = E.chunk_seeds(8, 1)
    assert not np.array_equal(np.random.default_rng(a[0]).random(3), np.random.default_rng(c[0]).random(3))


def test_exit_reason():
    assert E._exit_reason(-9) == "killed by SIGKILL"
    assert E._exit_reason(-11) == "killed by SIGSEGV"
    assert E._exit_reason(-1000) == "killed by signal 1000"
    assert E._exit_reason(3) == "exit code 3" and E._exit_reason(0) == "exit code 0"
    assert E._exit_reason(None) == "exit code None"


def test_progress_disabled_is_silent(capsys):
    p = E._Progress(5, False, "x")
    p.update(3)
    p.close()
    assert p.bar is None and capsys.readouterr().err == ""
    q = E._Progress(5, True, "cells")
    q.update(5)
    assert q.bar.n == 5
    q.close()
    assert "cells" in capsys.readouterr().err


# --------------------------------------------------------------------------- spawned workers

def test_processes_return_results_in_item_order():
    items = list(range(11))
    bar = _Count()
    out = E._process(list, E.chunked(items, 2), 2, bar)
    assert out == items and bar.n == 11
    # isolated: a worker process even for one chunk and one worker
    assert E.map_chunks(list, [5, 6], workers=1, progress=False, isolated=True) == [5, 6]


def test_an_error_in_a_worker_is_raised_or_handed_to_on_error():
    with pytest.raises(TypeError) as e:
        E._process(dict, [[1], [2]], 2, _Count())
    assert "RemoteTraceback" in repr(e.value.__cause__) or e.value.__cause__ is not None
    out = E._process(dict, [[1], [2]], 1, _Count(), on_error=lambda chunk, reason: [reason])
    assert len(out) == 2 and all(r.startswith("TypeError: ") for r in out)
    # a result of the wrong length (set of two equal items) is refused in the parent
    with pytest.raises(RuntimeError, match="returned set of length 1 for 2 items"):
        E._process(set, [[1, 1]], 1, _Count())


def test_default_workers_on_one_cpu_and_without_affinity(monkeypatch):
    monkeypatch.setattr(os, "sched_getaffinity", lambda pid: {0})
    assert E.default_workers() == 1
    monkeypatch.delattr(os, "sched_getaffinity")
    monkeypatch.setattr(os, "cpu_count", lambda: 5)
    assert E.default_workers() == 5
    monkeypatch.setattr(os, "cpu_count", lambda: None)
    assert E.default_workers() == 1


def test_check_scheduler_requires_the_dask_extra_for_dask_specs(monkeypatch):
    from harness import errors

    asked = []
    monkeypatch.setattr(errors, "require", lambda *a: asked.append(a))
    E.check_scheduler("dask-local:2")
    E.check_scheduler("tcp://h:1")
    E.check_scheduler(3)
    E.check_scheduler("serial")
    E.check_scheduler(None)
    assert asked == [("distributed", "dask", "--scheduler dask-local:2"),
                     ("distributed", "dask", "--scheduler tcp://h:1"),
                     ("distributed", "dask", "--scheduler 3")]


# --------------------------------------------------------------------------- the worker, in this process
# _worker runs in spawned processes, which mutmut's coverage (recorded in the test process)
# cannot see: here it runs in the test process on a real pipe, with its os._exit and its
# worker_setup (SIGINT ignored, death with the parent) stood in.

import multiprocessing
import pickle
import signal
import subprocess
import sys
import tempfile
import threading
import time
import types
from pathlib import Path

sys.path.insert(0, str(Path(__file__).parent))
import design_engine_chunks as chunks  # noqa: E402


class _Exited(BaseException):
    def __init__(self, code):
        super().__init__(code)
        self.code = code


@pytest.fixture
def in_process_worker(monkeypatch, tmp_path):
    """run(messages, func) -> (exit code, replies, worker_setup's calls) of _worker run here."""
    from harness.simulation import interrupts

    setups = []

    def fake_exit(code):
        raise _Exited(code)

    monkeypatch.setattr(os, "_exit", fake_exit)
    monkeypatch.setattr(interrupts, "worker_setup", lambda pid: setups.append(pid))
    monkeypatch.setattr(tempfile, "tempdir", tempfile.tempdir)  # restored after the test

    def run(messages, func, close=False):
        parent, child = multiprocessing.Pipe()
        for m in messages:
            parent.send(m)
        if close:
            parent.close()
        with pytest.raises(_Exited) as e:
            E._worker(child, func, str(tmp_path), 4242)
        replies = []
        if not close:
            while parent.poll(0.1):
                replies.append(parent.recv())
        return e.value.code, replies, setups

    return run


def _tempdir_and_double(chunk):
    return [(tempfile.gettempdir(), 2 * x) for x in chunk]


def test_worker_answers_each_chunk_by_its_index_and_ends_with_0_when_told(in_process_worker, tmp_path):
    code, replies, setups = in_process_worker([(4, [1, 2]), (0, [5]), None], _tempdir_and_double)
    assert code == 0
    assert replies == [(4, "ok", [(str(tmp_path), 2), (str(tmp_path), 4)]),
                       (0, "ok", [(str(tmp_path), 10)])]
    assert setups == [4242]  # SIGINT ignored and death with this parent (pid 4242) first


def test_worker_ends_with_0_when_the_parent_is_gone(in_process_worker):
    code, _, setups = in_process_worker([], _double, close=True)
    assert code == 0 and setups == [4242]


def test_worker_sends_an_error_with_its_traceback_and_goes_on(in_process_worker):
    code, replies, _ = in_process_worker([(1, [3]), (2, [4]), None], _fail_on_three)
    assert code == 0
    (i, kind, (exc, tb)), second = replies
    assert (i, kind) == (1, "error") and type(exc) is ValueError and str(exc) == "three"
    assert tb.startswith("Traceback") and "_fail_on_three" in tb and tb.rstrip().endswith("ValueError: three")
    assert second == (2, "ok", [-4])


def _unpicklable(chunk):
    return [threading.Lock() for _ in chunk]


def test_worker_reports_a_result_it_cannot_send(in_process_worker):
    with pytest.raises(Exception) as why:
        pickle.dumps(threading.Lock())
    code, replies, _ = in_process_worker([(7, [1]), None], _unpicklable)
    assert code == 0
    (i, kind, (exc, tb)), = replies
    assert (i, kind) == (7, "error") and type(exc) is RuntimeError
    assert str(exc) == f"cannot send the result of chunk 7: {type(why.value).__name__}: {why.value}"
    assert type(why.value).__name__ in tb


def test_worker_ends_with_1_when_its_loop_breaks(in_process_worker):
    code, replies, _ = in_process_worker(["not an (index, chunk) pair"], _double)
    assert code == 1 and replies == []


# --------------------------------------------------------------------------- spawned workers: death, scratch, spawn

def test_a_worker_that_dies_fails_its_chunk_only_and_is_replaced():
    bar = _Count()
    reasons = []

    def on_error(chunk, reason):
        reasons.append((len(chunk), reason))
        return [reason] * len(chunk)

    out = E._process(list, [[1, 2], [chunks.ExitOnArrival(7), 0], [3], [chunks.KilledOnArrival()], [4]],
                     1, bar, on_error)
    first = "worker process died (exit code 7) while running chunk 1 of 5"
    second = "worker process died (killed by SIGKILL) while running chunk 3 of 5"
    assert out == [1, 2, first, first, 3, second, 4]
    assert reasons == [(2, first), (1, second)] and bar.n == 7


def test_a_dead_worker_without_on_error_is_an_error_naming_its_chunk():
    with pytest.raises(RuntimeError) as e:
        E._process(list, [[0], [chunks.ExitOnArrival(3)]], 2, _Count())
    assert str(e.value) == "worker process died (exit code 3) while running chunk 1 of 2"


def test_workers_are_fresh_named_processes_with_a_scratch_folder_removed_after(monkeypatch):
    monkeypatch.setattr(chunks, "MARK", "the parent's")
    out = E._process(chunks.where, [[0], [1], [2]], 2, _Count())
    folders = {f for f, _, _, _ in out}
    assert len(folders) == 1
    folder = folders.pop()
    assert os.path.dirname(folder) == tempfile.gettempdir()
    assert os.path.basename(folder).startswith("discbrake_pool_")
    assert not os.path.exists(folder)
    assert {name for _, name, _, _ in out} == {"discbrake-worker"}
    assert {mark for _, _, mark, _ in out} == {"fresh"}  # spawned, not forked
    assert os.getpid() not in {pid for _, _, _, pid in out}


# --------------------------------------------------------------------------- stopping workers

class _FakeProc:
    """A worker process: stops `stops_in` seconds after it was asked or terminated (None: never)."""

    def __init__(self, log, name, stops_in=0.01, dead=False, close_fails=False):
        self.log, self.name, self.stops_in, self.close_fails = log, name, stops_in, close_fails
        self.exitcode = 0 if dead else None
        self.asked = False

    def terminate(self):
        self.log.append((self.name, "terminate"))
        self.asked = True

    def join(self, timeout=None):
        self.log.append((self.name, "join", timeout))
        if (self.exitcode is None and self.asked and self.stops_in is not None
                and timeout is not None and timeout >= self.stops_in):
            self.exitcode = 0

    def kill(self):
        self.log.append((self.name, "kill"))
        self.exitcode = -9

    def close(self):
        self.log.append((self.name, "close"))
        if self.close_fails:
            raise ValueError("Cannot close a process while it is still running")


class _FakeConn:
    def __init__(self, proc, broken=False):
        self.proc, self.broken = proc, broken

    def send(self, msg):
        if self.broken:
            raise BrokenPipeError("the worker is gone")
        self.proc.log.append((self.proc.name, "send", msg))
        if msg is None:
            self.proc.asked = True

    def close(self):
        self.proc.log.append((self.proc.name, "conn closed"))


def _pool(log, *specs):
    out = []
    for name, kw, broken in specs:
        p = _FakeProc(log, name, **kw)
        out.append((p, _FakeConn(p, broken)))
    return out


def test_stopping_gracefully_asks_each_worker_and_waits_within_the_grace():
    log = []
    procs = _pool(log, ("a", {}, False), ("b", {"stops_in": 0.3}, False))
    E._stop_workers(procs, graceful=True, grace=1.0)
    assert [e for e in log if e[1] == "send"] == [("a", "send", None), ("b", "send", None)]
    assert not [e for e in log if e[1] in ("terminate", "kill")]  # both stopped in time
    waits = [e[2] for e in log if e[1] == "join"]
    assert len(waits) == 2 and all(isinstance(w, float) and 0.5 < w <= 1.0 for w in waits)
    assert [e for e in log if e[1] in ("conn closed", "close")] == [
        ("a", "conn closed"), ("a", "close"), ("b", "conn closed"), ("b", "close")]


def test_a_worker_that_does_not_stop_within_the_grace_is_killed_and_reaped():
    log = []
    procs = _pool(log, ("a", {"stops_in": None}, False), ("b", {}, False))
    t0 = time.monotonic()
    E._stop_workers(procs, graceful=True, grace=0.2)
    assert time.monotonic() - t0 < 1.0
    assert [e for e in log if e[1] == "kill"] == [("a", "kill")]
    after_kill = log[log.index(("a", "kill")) + 1]
    assert after_kill[:2] == ("a", "join") and 0 < after_kill[2] <= 1.0
    assert all(e[2] <= 0.2 for e in log if e[1] == "join" and e != after_kill)
    assert procs[0][0].exitcode == -9 and procs[1][0].exitcode == 0


def test_stopping_at_once_terminates_the_live_workers_only():
    log = []
    procs = _pool(log, ("live", {}, False), ("dead", {"dead": True}, False))
    E._stop_workers(procs, graceful=False, grace=0.5)
    assert ("live", "terminate") in log and ("dead", "terminate") not in log
    assert not [e for e in log if e[1] in ("send", "kill")]
    assert ("dead", "conn closed") in log and ("live", "conn closed") in log


def test_stopping_survives_a_broken_pipe_and_a_process_that_will_not_close():
    log = []
    procs = _pool(log, ("gone", {"stops_in": None, "close_fails": True}, True), ("b", {}, False))
    E._stop_workers(procs, graceful=True, grace=0.05)
    assert ("b", "send", None) in log and ("gone", "kill") in log and ("b", "kill") not in log
    assert ("gone", "close") in log and ("b", "close") in log


# --------------------------------------------------------------------------- Dask: a real in-process cluster

@pytest.fixture(scope="module")
def dask_threads(tmp_path_factory):
    """A Client of an in-process Dask cluster: one worker with two threads (no processes)."""
    distributed = pytest.importorskip("distributed")
    import logging

    cluster = distributed.LocalCluster(n_workers=1, threads_per_worker=2, processes=False,
                                       dashboard_address=None, silence_logs=logging.ERROR,
                                       scheduler_kwargs={"dashboard_address": None},
                                       local_directory=str(tmp_path_factory.mktemp("dask")))
    client = distributed.Client(cluster, set_as_default=False)
    yield client
    client.close()
    cluster.close()


def _slow_first(chunk):
    time.sleep(0.3 if chunk[0] == 0 else 0.0)
    return [2 * x for x in chunk]


class _Spy:
    """A client that records what it is asked to cancel."""

    def __init__(self, client):
        self._client = client
        self.cancelled = []

    def __getattr__(self, name):
        return getattr(self._client, name)

    def cancel(self, futures):
        self.cancelled.append([f.key for f in futures])
        return self._client.cancel(futures)


def test_dask_returns_results_in_item_order_whatever_order_they_finish(dask_threads):
    bar = _Count()
    assert E._dask(_slow_first, [[0, 1], [2], [3, 4]], dask_threads, bar) == [0, 2, 4, 6, 8]
    assert bar.n == 5


#: the chunks _record ran (Dask pickles a task's function even in this process: a closure's
#: list would be a copy, a module's function and its global are not)
_SEEN = []


def _record(chunk):
    _SEEN.append(list(chunk))
    if 3 in chunk:
        raise ValueError("three")
    return [(x, len(_SEEN)) for x in chunk]


def test_dask_runs_equal_chunks_each(dask_threads, monkeypatch):
    monkeypatch.setattr(sys.modules[__name__], "_SEEN", [])
    out = E._dask(_record, [[1], [1], [1]], dask_threads, _Count())
    assert len(_SEEN) == 3 and sorted(out) == [(1, 1), (1, 2), (1, 3)]  # not one task for three


def test_dask_hands_a_failed_chunk_to_on_error(dask_threads):
    seen = []

    def on_error(chunk, reason):
        seen.append((chunk, reason))
        return ["failed"] * len(chunk)

    bar = _Count()
    out = E._dask(_fail_on_three, [[1], [3, 4], [5]], dask_threads, bar, on_error)
    assert out == [-1, "failed", "failed", -5] and seen == [([3, 4], "ValueError: three")]
    assert bar.n == 4
    with pytest.raises(RuntimeError, match="returned list of length 1 for 2 items"):
        E._dask(_fail_on_three, [[3, 4]], dask_threads, _Count(), lambda c, r: [r])


def test_dask_raises_the_error_and_cancels_the_work_left(dask_threads):
    spy = _Spy(dask_threads)

    def slow_or_fail(chunk):
        if 3 in chunk:
            raise ValueError("three")
        time.sleep(0.5)
        return chunk

    with pytest.raises(ValueError, match="three"):
        E._dask(slow_or_fail, [[1], [3], [5]], spy, _Count())
    assert len(spy.cancelled) == 1 and len(set(spy.cancelled[0])) == 3


def test_map_chunks_on_a_client_sizes_chunks_by_its_threads_and_leaves_it_open(dask_threads, capsys,
                                                                               monkeypatch):
    monkeypatch.setattr(sys.modules[__name__], "_SEEN", [])
    monkeypatch.setattr(E, "default_workers", lambda: 5)  # this machine's CPUs are not the cluster's
    items = [0, 1, 2, 4, 5, 6, 7, 8, 9, 10, 11, 12]
    assert [x for x, _ in E.map_chunks(_record, items, scheduler=dask_threads, desc="sweep")] == items
    assert sorted(_SEEN) == [[0, 1], [2, 4], [5, 6], [7, 8], [9, 10], [11, 12]]  # 2 threads: 12 / 6
    err = capsys.readouterr().err
    assert "sweep" in err and "12/12" in err
    assert dask_threads.status == "running"  # a client the user passed stays open
    assert [x for x, _ in E.map_chunks(_record, [1, 2], scheduler=dask_threads, progress=False)] == [1, 2]


def test_map_chunks_with_a_dask_spec_runs_in_the_session_with_its_options(dask_threads, monkeypatch, capsys):
    import contextlib

    opened = []

    @contextlib.contextmanager
    def fake_session(scheduler, workers=None):
        opened.append((scheduler, workers))
        yield dask_threads

    monkeypatch.setattr(E, "session", fake_session)
    monkeypatch.setattr(sys.modules[__name__], "_SEEN", [])
    out = E.map_chunks(_record, range(5), workers=4, chunk_size=2, scheduler="tcp://h:1", desc="grid",
                       on_error=lambda chunk, reason: [reason] * len(chunk))
    assert [r if isinstance(r, str) else r[0] for r in out] == [0, 1, "ValueError: three",
                                                               "ValueError: three", 4]
    assert sorted(_SEEN) == [[0, 1], [2, 3], [4]] and opened == [("tcp://h:1", 4)]
    err = capsys.readouterr().err
    assert "grid" in err and "5/5" in err
    assert [r[0] for r in E.map_chunks(_record, [1, 2], scheduler="tcp://h:1", progress=False)] == [1, 2]
    assert capsys.readouterr().err == ""  # no bar when none is asked for


def test_map_chunks_shows_a_progress_bar_of_cells_by_default(capsys):
    import re

    assert E.map_chunks(_double, range(3), workers=1) == [0, 2, 4]
    err = capsys.readouterr().err
    assert re.search(r"(?<![A-Za-z])cells: ", err) and "3/3" in err


# --------------------------------------------------------------------------- Dask: the session's cluster, stood in

class _Nanny:
    """A LocalCluster's nanny: the pid of its worker process and the worker's queues."""

    def __init__(self, pid, queues=True):
        self.pid = pid
        self.status = "running"
        ctx = multiprocessing.get_context("spawn")
        self.process = (types.SimpleNamespace(init_result_q=ctx.Queue(), child_stop_q=ctx.Queue())
                        if queues else None)


def _registered(locks) -> int:
    """How many of these multiprocessing locks still have their cleanup pending."""
    from multiprocessing import util

    ids = {id(lock) for lock in locks}
    n = 0
    for fin in list(util._finalizer_registry.values()):
        ref = getattr(fin, "_weakref", None)
        obj = ref() if ref is not None else None
        if obj is not None and id(obj) in ids:
            n += 1
    return n


def _locks(nanny):
    return [getattr(q, name) for q in (nanny.process.init_result_q, nanny.process.child_stop_q)
            for name in ("_rlock", "_wlock", "_sem")]


@pytest.fixture
def fake_dask(monkeypatch):
    """distributed's LocalCluster and Client stood in; yields the log of what was done."""
    distributed = pytest.importorskip("distributed")
    import dask
    import logging

    log = types.SimpleNamespace(events=[], clusters=[], clients=[], fail=set(), workers=[])

    class Cluster:
        def __init__(self, **kw):
            if "cluster" in log.fail:
                raise OSError("no ports left")
            self.kw = kw
            self.temporary_directory = dask.config.get("temporary-directory")
            self.sigint = signal.getsignal(signal.SIGINT)
            self.workers = {f"w{i}": w for i, w in enumerate(log.workers)}
            log.clusters.append(self)
            log.events.append("cluster started")

        def close(self):
            log.events.append(("cluster closed", logging.root.manager.disable))
            if "cluster close" in log.fail:
                raise RuntimeError("cluster close failed")

    class Client:
        def __init__(self, target, **kw):
            if "client" in log.fail:
                raise OSError("connection refused")
            self.target, self.kw = target, kw
            log.clients.append(self)

        def run(self, func, *args):
            log.events.append(("run", func.__name__))
            func(*args)

        def close(self):
            log.events.append(("client closed", logging.root.manager.disable))
            if "client close" in log.fail:
                raise RuntimeError("client close failed")

    monkeypatch.setattr(distributed, "LocalCluster", Cluster)
    monkeypatch.setattr(distributed, "Client", Client)
    monkeypatch.setattr(tempfile, "tempdir", tempfile.tempdir)
    return log


@pytest.fixture
def worker_process():
    """A real process standing for a Dask worker (killed, or ended by the test)."""
    proc = subprocess.Popen(["sleep", "60"])
    yield proc
    if proc.poll() is None:
        proc.kill()
    proc.wait()


def test_session_starts_a_local_cluster_and_closes_it(fake_dask, worker_process, monkeypatch):
    import logging

    nanny = _Nanny(worker_process.pid)
    fake_dask.workers = [nanny]
    was = logging.root.manager.disable
    with E.session("dask-local:3", workers=5) as client:
        cluster, = fake_dask.clusters
        scratch = cluster.kw["local_directory"]
        assert client is fake_dask.clients[0] and client.target is cluster
        assert client.kw == {"set_as_default": False}  # not the user's default Dask scheduler
        assert cluster.kw == {"n_workers": 3, "threads_per_worker": 1, "processes": True,
                              "dashboard_address": None, "host": "127.0.0.1",
                              "scheduler_kwargs": {"dashboard_address": "127.0.0.1:0"},
                              "local_directory": scratch, "silence_logs": logging.ERROR}
        assert os.path.basename(scratch).startswith("discbrake_dask_") and os.path.isdir(scratch)
        assert cluster.temporary_directory == scratch  # Dask's own lock files go there too
        assert cluster.sigint is signal.SIG_IGN  # its workers start ignoring Ctrl-C
        assert fake_dask.events[-1] == ("run", "_use_tempdir")
        assert tempfile.gettempdir() == scratch  # what client.run made each worker do
        assert signal.getsignal(signal.SIGINT) is not signal.SIG_IGN
    assert fake_dask.events[1:] == [("run", "_use_tempdir"), ("client closed", was), ("cluster closed", was)]
    assert not os.path.exists(scratch)
    assert worker_process.poll() is None and nanny.status == "running"  # a clean close kills nothing
    assert _registered(_locks(nanny)) == 6  # left to the queues' own clean-up


@pytest.mark.parametrize("spec, workers, expect", [("dask-local", 5, 5), ("dask-local", None, 7),
                                                   (2, 5, 2), ("4", None, 4)])
def test_session_cluster_size(fake_dask, monkeypatch, spec, workers, expect):
    monkeypatch.setattr(E, "default_workers", lambda: 7)
    with E.session(spec, workers=workers):
        assert fake_dask.clusters[0].kw["n_workers"] == expect


def test_an_interrupted_session_kills_its_workers_and_releases_their_semaphores(fake_dask, worker_process):
    import logging
    from distributed.core import Status

    nanny, idle = _Nanny(worker_process.pid), _Nanny(None)
    fake_dask.workers = [nanny, idle, _Nanny(None, queues=False)]
    other = multiprocessing.get_context("spawn").Queue()  # not the cluster's
    was = logging.root.manager.disable
    with pytest.raises(KeyboardInterrupt):
        with E.session("dask-local:2") as client:
            scratch = fake_dask.clusters[0].kw["local_directory"]
            raise KeyboardInterrupt
    assert worker_process.wait(5) == -signal.SIGKILL
    assert nanny.status == Status.closing_gracefully == idle.status  # no restart of the worker
    assert fake_dask.events[2:] == [("client closed", logging.CRITICAL), ("cluster closed", logging.CRITICAL)]
    assert logging.root.manager.disable == was
    assert _registered(_locks(nanny)) == 0 and _registered(_locks(idle)) == 0
    assert _registered([other._rlock, other._wlock, other._sem]) == 3
    assert not os.path.exists(scratch) and client is fake_dask.clients[0]


def test_a_session_whose_cluster_does_not_start_leaves_no_folder(fake_dask, monkeypatch):
    made = []
    mkdtemp = tempfile.mkdtemp
    monkeypatch.setattr(tempfile, "mkdtemp", lambda **kw: made.append(mkdtemp(**kw)) or made[-1])
    fake_dask.fail.add("cluster")
    with pytest.raises(OSError, match="no ports left"):
        with E.session("dask-local:2"):
            pass
    assert len(made) == 1 and not os.path.exists(made[0])


def test_a_session_whose_client_does_not_start_closes_its_cluster(fake_dask):
    fake_dask.fail.add("client")
    with pytest.raises(OSError, match="connection refused"):
        with E.session("dask-local:2"):
            pass
    assert fake_dask.events[-1][0] == "cluster closed"
    assert not os.path.exists(fake_dask.clusters[0].kw["local_directory"])


@pytest.mark.parametrize("failing", ["client close", "cluster close"])
def test_closing_a_session_goes_on_when_one_step_fails(fake_dask, worker_process, failing):
    import logging

    nanny = _Nanny(worker_process.pid)
    fake_dask.workers = [nanny]
    fake_dask.fail.add(failing)
    was = logging.root.manager.disable
    with pytest.raises(RuntimeError, match=f"{failing} failed"):
        with E.session("dask-local:1"):
            scratch = fake_dask.clusters[0].kw["local_directory"]
            raise KeyboardInterrupt  # interrupted: workers killed, semaphores released
    assert [e[0] for e in fake_dask.events[2:]] == ["client closed", "cluster closed"]
    assert not os.path.exists(scratch) and logging.root.manager.disable == was
    assert _registered(_locks(nanny)) == 0


def test_closing_a_cluster_without_workers_or_one_never_made(tmp_path):
    for cluster in (None, types.SimpleNamespace(close=lambda: None),
                    types.SimpleNamespace(workers={}, close=lambda: None)):
        folder = tmp_path / "scratch"
        folder.mkdir()
        E._close_local_cluster(cluster, None, str(folder), interrupted=True)
        assert not folder.exists()


def test_session_connects_to_a_scheduler_and_disconnects(fake_dask):
    with E.session("tcp://10.0.0.1:8786") as client:
        assert client.target == "tcp://10.0.0.1:8786"
        assert client.kw == {"timeout": E.DASK_CONNECT_TIMEOUT, "set_as_default": False}
        assert fake_dask.events == []
    assert fake_dask.events == [("client closed", 0)]
    with pytest.raises(ValueError):
        with E.session("tcp://h:1", connect_timeout=0.5) as client:
            assert client.kw["timeout"] == 0.5
            raise ValueError
    assert fake_dask.events[-1][0] == "client closed" and not fake_dask.clusters


@pytest.mark.parametrize("error", [OSError("connection refused"), TimeoutError("timed out")])
def test_a_scheduler_that_does_not_answer_is_a_usage_error(monkeypatch, error):
    distributed = pytest.importorskip("distributed")

    def refuse(address, **kw):
        raise error

    monkeypatch.setattr(distributed, "Client", refuse)
    with pytest.raises(UsageError) as e:
        with E.session("tcp://h:1", connect_timeout=0.5):
            pass
    assert str(e.value) == f"cannot connect to the Dask scheduler at tcp://h:1 within 0.5 s ({error})"


class _StubbornNanny:
    """A nanny that refuses the status change (its restart cannot be switched off)."""

    def __init__(self, pid):
        self.pid = pid
        self.process = None

    @property
    def status(self):
        return "running"

    @status.setter
    def status(self, value):
        raise RuntimeError("the nanny is closing")


def test_an_interrupted_cluster_kills_every_worker_it_can(tmp_path, worker_process):
    gone = subprocess.Popen(["true"])
    gone.wait()  # a worker that has ended already: no such process
    closed = []
    cluster = types.SimpleNamespace(
        workers={"gone": _Nanny(gone.pid, queues=False), "bare": types.SimpleNamespace(),
                 "stubborn": _StubbornNanny(worker_process.pid)},
        close=lambda: closed.append(True))
    folder = tmp_path / "scratch"
    folder.mkdir()
    E._close_local_cluster(cluster, None, str(folder), interrupted=True)
    assert worker_process.wait(5) == -signal.SIGKILL and closed == [True] and not folder.exists()


def test_an_error_ends_the_call_and_terminates_the_busy_workers(tmp_path):
    """Not waited for: the busy worker gets SIGTERM at once (it notes it), not a stop message
    it would read after its 60 s chunk, nor a SIGKILL after the grace."""
    t0 = time.monotonic()
    with pytest.raises(ValueError, match="failed while another worker is busy"):
        E._process(chunks.nap_or_fail, [[(str(tmp_path), "fail")], [(str(tmp_path), "nap")]], 2, _Count())
    assert time.monotonic() - t0 < 40
    assert (tmp_path / "terminated").exists()


@pytest.mark.skipif(threading.current_thread() is not threading.main_thread(),
                    reason="the main thread runs Python's signal handlers")
def test_a_ctrl_c_another_thread_took_ends_the_call_within_a_poll(tmp_path):
    """The main thread blocks SIGINT here, so the kernel hands the signal to the other thread:
    Python's flag is set but the main thread's wait is not woken; the engine acts on it at its
    next poll (WAIT_POLL s), not when the 60 s chunk ends, and the busy worker is terminated."""
    def interrupt_when_napping():
        deadline = time.monotonic() + 30
        while not (tmp_path / "ready").exists() and time.monotonic() < deadline:
            time.sleep(0.02)
        signal.pthread_sigmask(signal.SIG_UNBLOCK, {signal.SIGINT})
        os.kill(os.getpid(), signal.SIGINT)
        sent.append(time.monotonic())

    sent = []
    old = signal.pthread_sigmask(signal.SIG_BLOCK, {signal.SIGINT})
    try:
        threading.Thread(target=interrupt_when_napping, daemon=True).start()
        with pytest.raises(KeyboardInterrupt):
            E._process(chunks.nap_or_fail, [[(str(tmp_path), "nap")]], 1, _Count())
        ended = time.monotonic()
    finally:
        signal.pthread_sigmask(signal.SIG_SETMASK, old)
    assert sent and ended - sent[0] < 20
    assert (tmp_path / "terminated").exists()


def test_a_scratch_folder_already_gone_is_no_error(fake_dask):
    assert E._process(chunks.remove_tempdir, [[1, 2]], 1, _Count()) == [1, 2]
    with E.session("dask-local:1"):
        scratch = fake_dask.clusters[0].kw["local_directory"]
        os.rmdir(scratch)
    assert fake_dask.events[-1][0] == "cluster closed"


def test_releasing_semaphores_copes_with_the_rest_of_the_registry(fake_dask, worker_process):
    """The registry also holds finalizers without an object (exit-time ones) and a cleanup
    may fail (a semaphore someone unlinked already): the other semaphores are released."""
    import _multiprocessing
    from multiprocessing import resource_tracker, util

    nanny = _Nanny(worker_process.pid)
    fake_dask.workers = [nanny]
    exit_only = util.Finalize(None, lambda: None, exitpriority=1)
    first = nanny.process.init_result_q._rlock
    _multiprocessing.sem_unlink(first._semlock.name)  # its cleanup now fails
    try:
        with pytest.raises(KeyboardInterrupt):
            with E.session("dask-local:1"):
                raise KeyboardInterrupt
        assert _registered(_locks(nanny)[1:]) == 0
    finally:
        exit_only.cancel()
        resource_tracker.unregister(first._semlock.name, "semaphore")


def test_map_chunks_uses_all_cpus_by_default_and_worker_processes_for_several(monkeypatch):
    calls = []

    def record(chunk):
        calls.append(list(chunk))
        return chunk

    monkeypatch.setattr(E, "default_workers", lambda: 4)
    assert E.map_chunks(record, range(24), progress=False, scheduler="serial") == list(range(24))
    assert calls == [[2 * i, 2 * i + 1] for i in range(12)]  # 4 workers, 3 chunks each
    out = E.map_chunks(chunks.where, range(3), workers=2, chunk_size=1, progress=False)
    assert len(out) == 3 and os.getpid() not in {pid for *_, pid in out}
    assert {mark for _, _, mark, _ in out} == {"fresh"}
