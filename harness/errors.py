"""What can end a harness run, and the exit code of each (defined once, here).

    0  done
    1  a check failed (validation, time-domain disagreement, a gate of a verb)
    2  unusable input (a missing file, a bad value, a run too large to hold, a missing extra)
    3  internal error: a bug of this tool (one line; the traceback with --debug)
  130  interrupted by SIGINT (Ctrl-C)
  141  the reader of the output closed the pipe (``discbrake ... | head``; no message)
  143  terminated by SIGTERM (what a CI timeout sends)

Library code raises ``UsageError`` (or a subclass) for input it cannot use and
``CheckFailed`` never: a failed check is a result, returned as data. Anything
else that escapes a verb is an internal error.
"""
from __future__ import annotations

import signal

OK, CHECK_FAILED, UNUSABLE_INPUT, INTERNAL_ERROR = 0, 1, 2, 3
EXIT_SIGINT, EXIT_SIGTERM = 128 + signal.SIGINT, 128 + signal.SIGTERM
#: the reader of stdout closed the pipe (discbrake ... | head -1): ended quietly, as by SIGPIPE
EXIT_SIGPIPE = 128 + signal.SIGPIPE


class UsageError(ValueError):
    """Input the tool cannot use: printed as 'discbrake VERB: error: ...', exit code 2.

    A subclass of ValueError so that library callers who catch ValueError keep working.
    """


class MissingExtra(UsageError):
    """A verb needs an optional dependency group that is not installed (exit code 2)."""

    def __init__(self, extra: str, module: str, what: str):
        super().__init__(f"{what} needs the '{extra}' extra ({module} is not installed): "
                         f"pip install 'discbrake7dof[{extra}]'")
        self.extra, self.module = extra, module


class Terminated(BaseException):
    """Raised in the main thread by the SIGTERM handler (a BaseException, like
    KeyboardInterrupt, so that ``except Exception`` blocks do not swallow it)."""


def require(module: str, extra: str, what: str):
    """Import and return `module`, or raise MissingExtra naming the extra that brings it."""
    import importlib

    try:
        return importlib.import_module(module)
    except ImportError:
        raise MissingExtra(extra, module, what) from None
