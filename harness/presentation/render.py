"""Figures drawn beside the work: renderer processes that import matplotlib while a verb
computes, and draw each figure it asks for while it goes on.

Importing matplotlib takes about a second on a small machine, more than the eigenvalue
work of a verb on a small grid, and drawing a figure takes a few tenths more. A verb that
draws opens ``pool()`` when it starts: its renderer processes (by default two, at most the
cores) import matplotlib at once, beside the verb's own work, and ``draw`` hands each figure
to them and returns at once. The block waits for every figure at its end.

    with render.pool():
        grid = boundary.evaluate_grid(...)
        files = [render.draw(plots.plot_count_map, grid, out / "unstable_counts.png"), ...]
    # every figure is drawn here

``draw(fn, *args, **kwargs)`` takes a figure function of this package (it writes one PNG
whose path is among its arguments: ``path=`` or the first positional argument that is a
``.png`` or ``.gif`` path, and returns that path) and returns the path; ``wait()`` waits for
the figures asked for so far (before a staged folder of the verb's own moves into place). Outside a pool (a user calling
the library from Python, or ``DISCBRAKE_RENDERERS=0``) it draws at once, in this process.

Errors and interrupts: a figure that fails raises its exception from the block's end (the
command line turns it into an internal error, exit 3); a renderer that dies raises
``BrokenProcessPool``. Renderers ignore Ctrl-C (worker_setup: their parent decides) and die
with their parent; when the block ends by an exception (KeyboardInterrupt, Terminated, an
error), the figures not yet drawn are cancelled and the renderers terminated before the
exception goes on, so no renderer outlives the verb and no figure is written after it (the
files already written are in the verb's staging folder, which the command line discards).

The figures are byte for byte those drawn in-process: the same functions, the same
matplotlib, the Agg backend in both.
"""
from __future__ import annotations

import contextlib
import os
from pathlib import Path

#: environment variable: renderer processes of a pool (0: draw in the verb's own process)
RENDERERS_ENV = "DISCBRAKE_RENDERERS"
DEFAULT_RENDERERS = 2

_current: list = []          # the innermost open pool: [executor, futures]


def renderers() -> int:
    """Renderer processes a pool starts: DISCBRAKE_RENDERERS if set (0 = none), else two,
    at most the cores this process may use; 0 on a single core (drawing here costs less
    than a second interpreter)."""
    raw = os.environ.get(RENDERERS_ENV, "").strip()
    if raw:
        try:
            n = int(raw)
        except ValueError:
            from harness.errors import UsageError

            raise UsageError(f"{RENDERERS_ENV}={raw!r}: a whole number of renderer processes "
                             "(0 draws the figures in the verb's own process)") from None
        if n < 0:
            from harness.errors import UsageError

            raise UsageError(f"{RENDERERS_ENV}={raw!r}: at least 0")
        return n
    try:
        cores = len(os.sched_getaffinity(0))
    except AttributeError:  # pragma: no cover - not Linux
        cores = os.cpu_count() or 1
    return 0 if cores < 2 else min(DEFAULT_RENDERERS, cores)


def _renderer_setup(parent_pid: int) -> None:
    """In a renderer: ignore Ctrl-C, die with the parent, import matplotlib now (Agg)."""
    from harness.simulation.interrupts import worker_setup

    worker_setup(parent_pid)
    from harness.presentation import figures

    figures.pyplot()


def _ready() -> int:
    return os.getpid()


_SUFFIXES = (".png", ".gif")


def _figure_path(args, kwargs) -> Path:
    if "path" in kwargs:
        return Path(kwargs["path"])
    for a in args:
        if isinstance(a, (str, os.PathLike)) and str(a).lower().endswith(_SUFFIXES):
            return Path(a)
    raise TypeError("render.draw: the figure's .png/.gif path is not among the arguments")


def draw(fn, *args, **kwargs) -> Path:
    """Draw the figure fn(*args, **kwargs) in the open pool (at once here if there is none);
    return the PNG's path (see the module docstring)."""
    path = _figure_path(args, kwargs)   # checked in both cases: a call that works here works there
    if not _current:
        return Path(fn(*args, **kwargs))
    executor, futures = _current[-1]
    futures.append(executor.submit(fn, *args, **kwargs))
    return path


def wait() -> None:
    """Wait until every figure asked for in the open pool is drawn (the first error raised);
    nothing outside a pool. For a verb whose files must be whole before a block of its own
    ends (a staged folder that moves into place)."""
    if _current:
        futures = _current[-1][1]
        while futures:
            futures.pop(0).result()


def _stop(executor) -> None:
    """Cancel what is queued and end every renderer now (SIGTERM, then wait)."""
    procs = list((getattr(executor, "_processes", None) or {}).values())  # shutdown drops them
    executor.shutdown(wait=False, cancel_futures=True)
    for p in procs:
        if p.is_alive():
            p.terminate()
    for p in procs:
        p.join(timeout=5)
        if p.is_alive():
            p.kill()
            p.join()


@contextlib.contextmanager
def pool(workers: int | None = None, at_most: int | None = None):
    """Renderer processes for the block (workers: how many, default renderers(); at_most: no
    more than this, e.g. the figures the verb draws); see the module docstring. With 0
    renderers the block draws in this process."""
    n = renderers() if workers is None else workers
    if at_most is not None:
        n = min(n, at_most)
    if n <= 0:
        yield
        return
    import multiprocessing
    from concurrent.futures import ProcessPoolExecutor

    from harness.simulation import interrupts

    # spawn (not fork): a clean interpreter on every platform, no copy of this process's
    # threads or open FMU libraries; started with the signals held, so that a Ctrl-C
    # cannot fall between starting a renderer and recording it (it lands after, below)
    executor, entry = None, None
    try:
        with interrupts.signals_blocked():
            executor = ProcessPoolExecutor(max_workers=n,
                                           mp_context=multiprocessing.get_context("spawn"),
                                           initializer=_renderer_setup,
                                           initargs=(os.getpid(),))
            warm = [executor.submit(_ready) for _ in range(n)]   # start them all now
        entry = (executor, [])
        _current.append(entry)
        yield
        for f in warm + entry[1]:   # every figure drawn, the first error raised
            f.result()
    except BaseException:
        if executor is not None:
            _stop(executor)
        raise
    finally:
        if entry is not None:
            _current.remove(entry)
    executor.shutdown(wait=True)
