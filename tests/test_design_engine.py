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
