"""harness.simulation.engine.map_chunks on local processes: order, failures, interrupts.

The chunk functions are top-level here so that spawned workers can import them.
"""
from __future__ import annotations

import os
import signal
import threading
import time
from pathlib import Path

import pytest

from harness.simulation import engine


def _square_pid(chunk):
    return [(x * x, os.getpid()) for x in chunk]


def _die_on_3(chunk):
    if 3 in chunk:
        os.kill(os.getpid(), signal.SIGKILL)
    return [x * x for x in chunk]


def _raise_on_3(chunk):
    if 3 in chunk:
        raise ValueError("three is refused")
    return [x * x for x in chunk]


def _sigint_self(chunk):
    os.kill(os.getpid(), signal.SIGINT)  # what Ctrl-C in a terminal does to every worker
    time.sleep(0.2)
    return ["still running"] * len(chunk)


def _sleep_forever(chunk):
    folder = Path(chunk[0])
    (folder / f"{os.getpid()}.pid").write_text("")
    time.sleep(120)
    return [None] * len(chunk)


def _alive(pid: int) -> bool:
    try:
        stat = Path(f"/proc/{pid}/stat").read_text()
    except OSError:
        return False
    return stat[stat.rindex(")") + 2] != "Z"


def test_results_in_item_order_from_several_workers():
    out = engine.map_chunks(_square_pid, range(20), workers=2, chunk_size=3, progress=False)
    assert [v for v, _ in out] == [x * x for x in range(20)]
    pids = {p for _, p in out}
    assert os.getpid() not in pids and len(pids) == 2


def test_isolated_runs_a_single_chunk_in_a_worker():
    (_, pid), = engine.map_chunks(_square_pid, [1], workers=1, progress=False, isolated=True)
    assert pid != os.getpid()
    (_, pid), = engine.map_chunks(_square_pid, [1], workers=1, progress=False)
    assert pid == os.getpid()  # not isolated: one chunk runs here


def test_a_dead_worker_fails_its_chunk_only():
    out = engine.map_chunks(_die_on_3, range(8), workers=2, chunk_size=2, progress=False,
                            on_error=lambda chunk, why: [why] * len(chunk))
    assert out[:2] == [0, 1] and out[4:] == [16, 25, 36, 49]
    assert out[2] == out[3] and "worker process died (killed by SIGKILL)" in out[2]
    with pytest.raises(RuntimeError, match="worker process died"):
        engine.map_chunks(_die_on_3, range(8), workers=2, chunk_size=2, progress=False)


def test_an_exception_in_a_worker_is_raised_or_handed_to_on_error():
    with pytest.raises(ValueError, match="three is refused"):
        engine.map_chunks(_raise_on_3, range(8), workers=2, chunk_size=2, progress=False)
    out = engine.map_chunks(_raise_on_3, range(8), workers=2, chunk_size=2, progress=False,
                            on_error=lambda chunk, why: [why] * len(chunk))
    assert out[2] == out[3] == "ValueError: three is refused"
    assert out[4:] == [16, 25, 36, 49]


def test_workers_ignore_sigint():
    out = engine.map_chunks(_sigint_self, range(4), workers=2, chunk_size=2, progress=False)
    assert out == ["still running"] * 4


def test_backend_keyword_is_gone():
    with pytest.raises(TypeError):
        engine.map_chunks(_square_pid, [1], backend="serial", progress=False)


@pytest.mark.skipif(threading.current_thread() is not threading.main_thread(),
                    reason="needs the main thread for SIGINT")
def test_interrupt_terminates_the_workers(tmp_path):
    """KeyboardInterrupt in the parent: map_chunks returns at once and no worker survives."""
    def interrupt_when_running():
        deadline = time.monotonic() + 60
        while len(list(tmp_path.glob("*.pid"))) < 2 and time.monotonic() < deadline:
            time.sleep(0.02)
        # to the main thread itself: a process-directed signal may be handed to this thread,
        # which sets Python's flag without waking the main thread's wait (the engine polls
        # every WAIT_POLL s for that case, which test_engine_acts_on_a_signal_another_thread_got
        # covers)
        signal.pthread_kill(threading.main_thread().ident, signal.SIGINT)

    threading.Thread(target=interrupt_when_running, daemon=True).start()
    t0 = time.monotonic()
    with pytest.raises(KeyboardInterrupt):
        engine.map_chunks(_sleep_forever, [str(tmp_path)] * 2, workers=2, chunk_size=1,
                          progress=False)
    assert time.monotonic() - t0 < 15  # not the 120 s the chunks would take
    pids = [int(p.stem) for p in tmp_path.glob("*.pid")]
    assert len(pids) == 2 and not [p for p in pids if _alive(p)]


@pytest.mark.skipif(threading.current_thread() is not threading.main_thread(),
                    reason="needs the main thread for SIGINT")
def test_a_signal_while_a_worker_starts_leaves_no_worker_traceback(monkeypatch, capfd):
    """SIGINT taken by another thread just after a worker was spawned and before its start-up
    data was written (the moment test_interrupts::test_ctrl_c_while_workers_start hit only under
    load): Python ran the handler in the main thread inside Process.start(), the child read an
    empty pipe and printed "EOFError: Ran out of input". Made deterministic here: the spawn
    itself is followed by the signal, taken by a thread that does not block it."""
    import multiprocessing.util

    spawned = []
    spawn = multiprocessing.util.spawnv_passfds

    def spawn_then_signal(*args, **kwargs):
        pid = spawn(*args, **kwargs)
        if "spawn_main" not in " ".join(map(str, args[1])):
            return pid  # the resource tracker
        spawned.append(pid)
        if len(spawned) == 1:
            def deliver():
                signal.pthread_sigmask(signal.SIG_UNBLOCK, {signal.SIGINT})
                os.kill(os.getpid(), signal.SIGINT)
            t = threading.Thread(target=deliver)
            t.start()
            t.join()  # the C-level handler has run: Python acts at the next bytecode
        return pid

    monkeypatch.setattr(multiprocessing.util, "spawnv_passfds", spawn_then_signal)
    with pytest.raises(KeyboardInterrupt):
        engine.map_chunks(_square_pid, range(4), workers=2, chunk_size=1, progress=False)
    deadline = time.monotonic() + 20
    while any(_alive(pid) for pid in spawned) and time.monotonic() < deadline:
        for pid in spawned:
            try:
                os.waitpid(pid, os.WNOHANG)  # a child the pool never recorded is ours to reap
            except ChildProcessError:
                pass
        time.sleep(0.05)
    assert spawned and not [pid for pid in spawned if _alive(pid)]
    err = capfd.readouterr().err
    assert "Traceback" not in err and "EOFError" not in err, err


def test_the_interrupt_tests_hold_when_pytest_starts_with_sigint_ignored(tmp_path):
    """A pytest started in the background by a non-interactive shell inherits SIGINT ignored;
    the session (tests/conftest.py) takes a terminal's disposition back, so the Ctrl-C these
    tests send is not lost (it was: no KeyboardInterrupt, the 120 s chunks ran on)."""
    import subprocess
    import sys

    code = ("import signal, subprocess, sys; signal.signal(signal.SIGINT, signal.SIG_IGN); "
            "sys.exit(subprocess.run(sys.argv[1:]).returncode)")
    proc = subprocess.run([sys.executable, "-c", code, sys.executable, "-m", "pytest", "-q",
                           "-p", "no:cacheprovider", "--basetemp", str(tmp_path / "inner"),
                           f"{__file__}::test_interrupt_terminates_the_workers"],
                          capture_output=True, text=True, timeout=90,
                          cwd=Path(__file__).resolve().parents[1])
    assert proc.returncode == 0, proc.stdout[-2000:] + proc.stderr[-2000:]
    assert "1 passed" in proc.stdout


def test_engine_acts_on_a_signal_another_thread_got(tmp_path):
    """SIGINT delivered to another thread (os.kill of the process from a thread that does not
    block it, as a host application's thread may get it): map_chunks still ends at once."""
    def interrupt_when_running():
        deadline = time.monotonic() + 60
        while len(list(tmp_path.glob("*.pid"))) < 2 and time.monotonic() < deadline:
            time.sleep(0.02)
        signal.pthread_sigmask(signal.SIG_UNBLOCK, {signal.SIGINT})
        os.kill(os.getpid(), signal.SIGINT)

    threading.Thread(target=interrupt_when_running, daemon=True).start()
    t0 = time.monotonic()
    with pytest.raises(KeyboardInterrupt):
        engine.map_chunks(_sleep_forever, [str(tmp_path)] * 2, workers=2, chunk_size=1,
                          progress=False)
    assert time.monotonic() - t0 < 15
