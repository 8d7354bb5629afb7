"""Interrupts (Ctrl-C, SIGTERM) around FMU calls and in worker processes.

Two things stand between a signal and a clean stop:

- pythonfmu runs the slave's Python code in the interpreter that loaded the FMU and
  turns *any* exception raised there into fmi2Fatal ("unknown error"): the
  KeyboardInterrupt of Ctrl-C, or ``harness.errors.Terminated`` raised by the command
  line's SIGTERM handler, reaches the caller as an FMU error, which a sweep records as a
  failed cell and goes on. ``fmu_call()`` notes SIGINT/SIGTERM around a call into the
  FMU and re-raises the interruption itself after the call.
- spawned worker processes share the terminal's process group, so Ctrl-C reaches each
  of them too. ``worker_setup()`` makes a worker ignore SIGINT (its parent decides) and
  die with its parent; ``signals_blocked()`` keeps SIGINT/SIGTERM blocked in the parent
  while it starts a worker, so that the worker inherits the block and cannot be
  interrupted in the moment before worker_setup runs.
- ``deferred()`` holds both signals back during a start-up that cannot be undone
  half-way (a Dask LocalCluster), and acts on them right after; ``sigint_ignored()``
  makes processes started meanwhile by others (Dask's workers) ignore Ctrl-C.
"""
from __future__ import annotations

import contextlib
import ctypes
import ctypes.util
import os
import signal
import threading

_SIGNALS = (signal.SIGINT, signal.SIGTERM)
_PR_SET_PDEATHSIG = 1


def _redeliver(signum: int, handler, frame=None):
    """Act on signum as its handler would (raise KeyboardInterrupt/Terminated, or die)."""
    if callable(handler):
        handler(signum, frame)
    else:  # SIG_DFL: the default action, i.e. the process ends by this signal
        signal.signal(signum, signal.SIG_DFL)
        os.kill(os.getpid(), signum)


@contextlib.contextmanager
def fmu_call():
    """Around a call into a pythonfmu FMU in this process: an interruption comes out as itself.

    Inside the block SIGINT and SIGTERM are noted before their own handler runs (which
    still raises at once, so a long FMU run stops now, not at its end). If one arrived,
    the block ends by re-raising it through the same handler, in place of the FMU error
    or ctypes-callback message it turned into. Signals set to SIG_IGN stay ignored.
    Outside the main thread (where Python runs no signal handlers) this does nothing.
    """
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    noted: list[int] = []
    previous = {}

    def note(signum, frame):
        noted.append(signum)
        _redeliver(signum, previous[signum], frame)

    for s in _SIGNALS:
        handler = signal.getsignal(s)
        if handler is signal.SIG_IGN or handler is None:
            continue
        previous[s] = handler
        signal.signal(s, note)
    try:
        try:
            yield
        except Exception:
            if not noted:
                raise
    finally:
        for s, handler in previous.items():
            signal.signal(s, handler)
    if noted:  # outside the except block: no "during handling of ..." chain
        _redeliver(noted[0], previous[noted[0]])


@contextlib.contextmanager
def signals_blocked(signals=_SIGNALS):
    """Block signals (default SIGINT and SIGTERM) in this thread while starting workers.

    A worker process (and a thread) started meanwhile inherits the mask, so it cannot
    be interrupted before worker_setup runs (which ignores SIGINT and unblocks SIGTERM),
    and the parent cannot be interrupted between starting a worker and recording it. A
    signal that arrives meanwhile stays pending and takes effect when the block ends.
    """
    if not hasattr(signal, "pthread_sigmask"):  # pragma: no cover - not POSIX
        yield
        return
    old = signal.pthread_sigmask(signal.SIG_BLOCK, set(signals))
    try:
        yield
    finally:
        signal.pthread_sigmask(signal.SIG_SETMASK, old)


@contextlib.contextmanager
def deferred():
    """Hold SIGINT/SIGTERM back until the block ends, then act on the first one.

    For a start-up that must not be cut in half (a Dask LocalCluster half-started has
    no handle to close it by): the handlers are replaced by ones that only note the
    signal; at the end of the block the noted signal is acted on as its own handler
    would (KeyboardInterrupt, Terminated), where the caller can clean up. Main thread
    only (elsewhere this does nothing).
    """
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    noted: list[int] = []
    previous = {}
    for s in _SIGNALS:
        handler = signal.getsignal(s)
        if handler is signal.SIG_IGN or handler is None:
            continue
        previous[s] = handler
        signal.signal(s, lambda signum, frame: noted.append(signum))
    try:
        yield
    finally:
        for s, handler in previous.items():
            signal.signal(s, handler)
    if noted:
        _redeliver(noted[0], previous[noted[0]])


@contextlib.contextmanager
def sigint_ignored():
    """Ignore SIGINT in the whole process during the block (main thread only).

    For starting processes this module does not control (Dask's workers): SIG_IGN is
    the one disposition a child keeps across exec, and Python leaves an inherited
    SIG_IGN alone, so the children ignore Ctrl-C from the start, even while importing.
    The price: a Ctrl-C during the block is lost for this process too.
    """
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    previous = signal.signal(signal.SIGINT, signal.SIG_IGN)
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, previous)


def _die_with_parent(parent_pid: int) -> None:
    """Linux: have the kernel SIGKILL this process when its parent ends (prctl PDEATHSIG)."""
    try:
        libc = ctypes.CDLL(ctypes.util.find_library("c") or None, use_errno=True)
        libc.prctl(_PR_SET_PDEATHSIG, int(signal.SIGKILL), 0, 0, 0)
    except (OSError, AttributeError):  # pragma: no cover - not Linux
        pass
    if os.getppid() != parent_pid:  # the parent died before prctl took effect
        os._exit(1)


def worker_setup(parent_pid: int) -> None:
    """In a spawned worker: ignore SIGINT, keep SIGTERM fatal, die with the parent.

    SIGTERM keeps its default action (no Python handler): the parent's terminate()
    ends a worker at once, even in the middle of an FMU step.
    """
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, signal.SIG_DFL)
    if hasattr(signal, "pthread_sigmask"):
        signal.pthread_sigmask(signal.SIG_UNBLOCK, set(_SIGNALS))  # a pending SIGINT is dropped
    _die_with_parent(parent_pid)
