"""The co-simulation tools' own messages go to a log file, not between the verb's results.

fmu-manipulation-toolbox (its logger: "Input 'Port .../driver_pressure' is not connected"),
the FMU container's C runtime (printf to file descriptor 1: "[ERROR] Solver configure...."),
fmpy (its default FMU logger prints with ``print``), libcosim (C++ logging to fd 1/2) and
Python warnings raised inside them are written to one log file while ``tool_output`` is
active. Python's ``sys.stderr`` keeps pointing at the terminal, so a progress bar (tqdm)
still shows; the verb prints its own lines after the block.
"""
from __future__ import annotations

import contextlib
import ctypes
import io
import logging
import os
import sys
import warnings
from pathlib import Path

LOGGERS = ("fmu_manipulation_toolbox", "fmpy", "libcosimpy", "OMSimulator", "pyssp_standard")
"""Python loggers of the tools that are routed into the log."""


def _flush_c_stdio() -> None:
    """Flush the C library's stdio buffers (a container's printf output waits in them)."""
    try:
        ctypes.CDLL(None).fflush(None)
    except (OSError, AttributeError):  # pragma: no cover - no libc symbol table (not Linux/macOS)
        pass


def _fd_of(stream) -> int | None:
    try:
        return stream.fileno()
    except (AttributeError, OSError, ValueError, io.UnsupportedOperation):
        return None


@contextlib.contextmanager
def tool_output(log_path: str | Path):
    """Inside the block: fds 1 and 2, ``sys.stdout``, the tools' loggers (LOGGERS) and
    warnings write to log_path (appended); ``sys.stderr`` still reaches the terminal."""
    log_path = Path(log_path)
    log_path.parent.mkdir(parents=True, exist_ok=True)
    for s in (sys.stdout, sys.stderr):
        with contextlib.suppress(Exception):
            s.flush()
    _flush_c_stdio()
    log = open(log_path, "a", buffering=1, encoding="utf-8", errors="replace")
    saved = {fd: os.dup(fd) for fd in (1, 2)}
    old_stdout, old_stderr = sys.stdout, sys.stderr
    terminal_err = None
    handler = logging.StreamHandler(log)
    handler.setFormatter(logging.Formatter("[%(levelname)s] %(name)s: %(message)s"))
    loggers = {name: logging.getLogger(name) for name in LOGGERS}
    old_state = {name: (lg.propagate, lg.level) for name, lg in loggers.items()}
    try:
        for fd in (1, 2):
            os.dup2(log.fileno(), fd)
        sys.stdout = log
        if _fd_of(old_stderr) == 2:
            # the terminal's stderr through the saved descriptor: tqdm bars, our own errors
            terminal_err = open(saved[2], "w", buffering=1, closefd=False,
                                encoding=getattr(old_stderr, "encoding", None) or "utf-8",
                                errors="backslashreplace")
            sys.stderr = terminal_err
        for lg in loggers.values():
            lg.addHandler(handler)
            lg.propagate = False
            lg.setLevel(logging.INFO)
        with warnings.catch_warnings():
            warnings.showwarning = lambda message, category, filename, lineno, file=None, line=None: \
                log.write(warnings.formatwarning(message, category, filename, lineno, line))
            yield log_path
    finally:
        with contextlib.suppress(Exception):
            log.flush()
        _flush_c_stdio()
        sys.stdout, sys.stderr = old_stdout, old_stderr
        if terminal_err is not None:
            with contextlib.suppress(Exception):
                terminal_err.flush()
            terminal_err.close()
        for fd, keep in saved.items():
            os.dup2(keep, fd)
            os.close(keep)
        for name, lg in loggers.items():
            lg.removeHandler(handler)
            lg.propagate, level = old_state[name]
            lg.setLevel(level)
        log.close()
