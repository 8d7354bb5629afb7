"""Figures drawn beside the work: a renderer process forked when a verb starts (issue 25).

Every verb that draws (history, drag, stop, stability, modes, sensitivity) opens one
``Renderer()`` when it starts, before its own threads and workers: it forks one child at
once, which imports matplotlib (about a second) and the figures' modules while the parent
computes or runs the FMU. ``draw(fn, *args)`` hands it a figure, ``fn(*args)`` (a
module-level function writing one PNG or GIF whose path is among its arguments, with
picklable arguments), and returns that path at once; ``submit(fn, *args, label=...)`` is the
same without a path. The child forks a process of its own for each figure (matplotlib already
imported and warmed up: nothing to import again), so that the figures are drawn side by side
while the parent writes its CSVs and goes on. ``wait()`` returns when every figure is written
and raises ``FigureError`` with the reason when one failed (the command line: exit 3,
internal error, with that reason), or when the renderer ended without saying so.

    with Renderer(preload=("harness.presentation.stability_plots",)) as r:
        grid = boundary.evaluate_grid(...)
        files = [r.draw(plots.plot_count_map, grid, stage / "unstable_counts.png"), ...]
        r.wait()      # every figure written, before the staged folder moves into place

Fail-safe: ``close()`` (also on Ctrl-C, SIGTERM and any error, through ``with``) ends the
renderer and every figure process; the renderer and its figure processes ignore SIGINT (the
parent ends them; a Ctrl-C reaches the whole process group) and, on Linux, are killed when
their parent dies (PR_SET_PDEATHSIG), so none outlives the verb. A figure not finished is
never committed: the verb's result folder is staged (harness.presentation.staging) and only
moved into place after wait() returned.

The figures are byte for byte those drawn in the verb's own process (the same functions, the
same matplotlib, the Agg backend). Where os.fork is missing (Windows) or
DISCBRAKE_SERIAL_FIGURES=1, draw() and submit() draw the figure at once in the calling
process (the serial fallback).
"""
from __future__ import annotations

import os
import pickle
import signal
import sys
import traceback
from pathlib import Path

#: figure processes drawing at once (two cores: two or three keep both busy)
MAX_RUNNING = 3


class FigureError(RuntimeError):
    """A figure could not be drawn (or the renderer ended without a word)."""


_SUFFIXES = (".png", ".gif")


def figure_path(args, kwargs) -> Path:
    """The file a figure function writes: its path= or its first .png/.gif argument."""
    if "path" in kwargs:
        return Path(kwargs["path"])
    for a in args:
        if isinstance(a, (str, os.PathLike)) and str(a).lower().endswith(_SUFFIXES):
            return Path(a)
    raise TypeError("Renderer.draw: the figure's .png/.gif path is not among the arguments")


def _die_with_parent() -> None:
    """Linux: SIGKILL this process when its parent ends (no orphaned renderers)."""
    if sys.platform.startswith("linux"):
        try:
            import ctypes

            ctypes.CDLL(None, use_errno=True).prctl(1, signal.SIGKILL)  # PR_SET_PDEATHSIG
        except (OSError, AttributeError):
            pass


_HELD = {signal.SIGINT, signal.SIGTERM}


def _hold_signals():
    """Block SIGINT and SIGTERM around a fork (returns the mask to put back). A signal that
    falls between fork() and the child's own handlers would otherwise run the parent's
    handler in the child (a KeyboardInterrupt or Terminated raised there returns into the
    caller's code in a copy of the verb), or, in the parent, leave a child unrecorded."""
    return signal.pthread_sigmask(signal.SIG_BLOCK, _HELD)


def _release_signals(mask) -> None:
    signal.pthread_sigmask(signal.SIG_SETMASK, mask)


def _child_signals(mask) -> None:
    """In a forked child, before it can see a signal: Ctrl-C ignored (the parent ends it),
    SIGTERM ends it (the default), then the parent's mask back."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, signal.SIG_DFL)
    _release_signals(mask)


def forking_available() -> bool:
    return hasattr(os, "fork") and os.environ.get("DISCBRAKE_SERIAL_FIGURES", "") not in ("1", "true")


def _figure_process(job: bytes, write_fd: int) -> None:
    """In a figure process: draw one figure; write nothing (ok) or the reason; never return."""
    code = 0
    try:
        fn, args, kwargs = pickle.loads(job)
        fn(*args, **kwargs)
    except BaseException as exc:  # noqa: BLE001 - the reason goes to the parent
        code = 1
        msg = f"{type(exc).__name__}: {exc}"
        tb = traceback.format_exc(limit=4)
        try:
            os.write(write_fd, (msg + "\n" + tb).encode("utf-8", "replace")[:60000])
        except OSError:
            pass
    finally:
        try:
            os.close(write_fd)
        except OSError:
            pass
        os._exit(code)


def _warm_up(plt) -> None:
    """Draw a small figure once (fonts loaded, text layout and tick machinery cached, the PNG
    writer imported): each figure process forked afterwards starts with it done (about a
    quarter of a second less each)."""
    import io

    fig, (ax, bx) = plt.subplots(1, 2, figsize=(3, 2))
    ax.semilogy([1, 2], [1, 10], lw=0.5, label="y1'' 1.0")
    ax.plot([1, 2], [2, 3], "o", ms=3, label="start")
    ax.set_xlabel("time [s]")
    ax.set_ylabel("PSD [(m/s²)²/Hz]")
    ax.set_title("spectrum", fontsize=10)
    ax.legend(fontsize=8, loc="best")
    ax.grid(True, lw=0.3, which="both")
    fig.colorbar(bx.imshow([[0.0, 1.0]], cmap="viridis"), cax=bx.inset_axes([1.02, 0, 0.05, 1]),
                 label="dB")
    fig.suptitle("warm-up", y=0.98, va="top")
    fig.savefig(io.BytesIO(), format="png", dpi=40)
    plt.close(fig)


def _serve(conn, preload=()) -> None:
    """The renderer: import matplotlib and the modules of `preload` (the figures' own), then
    fork a figure process per job until "finish"."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    running: dict[int, tuple[int, str]] = {}   # pid -> (read fd of its reason, label)
    errors: list[str] = []

    def on_term(signum, frame):
        for pid in running:
            try:
                os.kill(pid, signal.SIGKILL)
            except OSError:
                pass
        os._exit(1)

    signal.signal(signal.SIGTERM, on_term)
    _die_with_parent()
    try:
        from harness.presentation import figures

        figures.pyplot_without_docstrings()  # this process and its children only draw
        import importlib

        for name in preload:
            importlib.import_module(name)
        if not conn.poll(0):  # nothing to draw yet: warm up what every figure process needs
            _warm_up(figures.pyplot())
    except BaseException as exc:  # noqa: BLE001
        errors.append(f"cannot import the figures' modules: {type(exc).__name__}: {exc}")

    def reap_one() -> None:
        """Wait for one figure process; keep its reason if it failed."""
        pid, status = os.waitpid(-1, 0)
        fd, label = running.pop(pid, (None, ""))
        if fd is None:
            return
        chunks = []
        while True:
            b = os.read(fd, 65536)
            if not b:
                break
            chunks.append(b)
        os.close(fd)
        text = b"".join(chunks).decode("utf-8", "replace").strip()
        if text or status != 0:
            why = text or (f"killed by signal {os.WTERMSIG(status)}" if os.WIFSIGNALED(status)
                           else f"exit status {os.WEXITSTATUS(status)}")
            errors.append(f"{label}: {why}")

    try:
        while True:
            try:
                msg = conn.recv_bytes()
            except (EOFError, OSError):
                break                               # the parent went away: stop
            if msg == b"finish":
                while running:
                    reap_one()
                conn.send(errors)
                break
            label, _, job = msg.partition(b"\0")
            while len(running) >= MAX_RUNNING:
                reap_one()
            if errors and errors[0].startswith("cannot import"):
                continue
            r, w = os.pipe()
            sys.stdout.flush()
            sys.stderr.flush()
            mask = _hold_signals()   # on_term must know every figure process
            pid = os.fork()
            if pid == 0:
                _child_signals(mask)
                os.close(r)
                conn.close()
                _die_with_parent()
                _figure_process(job, w)
            os.close(w)
            running[pid] = (r, label.decode("utf-8", "replace"))
            _release_signals(mask)
    finally:
        for pid in running:  # the parent went away mid-run: the figures are not wanted
            try:
                os.kill(pid, signal.SIGKILL)
            except OSError:
                pass
        os._exit(0)


class Renderer:
    """See the module docstring. Use as a context manager: leaving it ends the renderer."""

    def __init__(self, preload=(), forked: bool | None = None):
        """preload: modules the figures are drawn by (imported in the renderer once, while
        the caller runs the FMU, not in each figure process)."""
        self.pid = None
        self.conn = None
        self.forked = forking_available() if forked is None else forked
        if self.forked:
            import multiprocessing.connection as mpc

            parent, child = mpc.Pipe(duplex=True)
            for stream in (sys.stdout, sys.stderr):
                try:
                    stream.flush()
                except (OSError, ValueError):
                    pass
            mask = _hold_signals()
            try:
                pid = os.fork()
                if pid == 0:  # the renderer; leaves with os._exit (no atexit, no finalizers)
                    try:
                        _child_signals(mask)
                        parent.close()
                        _serve(child, tuple(preload))
                    finally:
                        os._exit(0)
                child.close()
                self.pid, self.conn = pid, parent
                # jobs go out through a thread: the renderer reads them only once its
                # matplotlib import is done, and the caller must not wait for that (it runs
                # the FMU meanwhile); started with the signals held, so that close() finds
                # everything it ends
                import queue
                import threading

                self._queue = queue.Queue()
                self._send_error = None
                self._sender = threading.Thread(target=self._send_jobs, name="figure-jobs",
                                                daemon=True)
                self._sender.start()
            finally:
                try:   # a signal held meanwhile is handled here (pthread_sigmask runs the
                    _release_signals(mask)   # handlers before it returns): end the renderer
                except BaseException:
                    self.close()
                    raise

    def _send_jobs(self) -> None:
        while True:
            msg = self._queue.get()
            if msg is None:
                return
            try:
                self.conn.send_bytes(msg)
            except (BrokenPipeError, OSError, AttributeError) as exc:
                self._send_error = exc
                return

    def submit(self, fn, *args, label: str = "", **kwargs) -> None:
        """Draw fn(*args, **kwargs) (in a figure process; serial fallback: now, here)."""
        if not self.forked:
            fn(*args, **kwargs)
            return
        if self.conn is None:
            raise FigureError("the renderer is closed")
        if self._send_error is not None:
            raise FigureError(f"the figure process ended before drawing {label or fn}: "
                              f"{self._send_error}")
        job = pickle.dumps((fn, args, kwargs), protocol=pickle.HIGHEST_PROTOCOL)
        self._queue.put((label or getattr(fn, "__name__", "figure")).encode() + b"\0" + job)

    def draw(self, fn, *args, **kwargs) -> Path:
        """Draw the figure fn(*args, **kwargs) (see submit) and return the path it writes."""
        path = figure_path(args, kwargs)   # checked on both paths: what works here works there
        self.submit(fn, *args, label=path.name, **kwargs)
        return path

    def wait(self) -> None:
        """Every submitted figure written; FigureError naming the ones that failed."""
        if not self.forked or self.conn is None:
            return
        try:
            self._queue.put(b"finish")
            self._queue.put(None)
            self._sender.join()
            errors = self.conn.recv()
        except (EOFError, BrokenPipeError, OSError):
            errors = ["the figure process ended without a result"]
        finally:
            self._reap()
        if errors:
            raise FigureError("figures not drawn: " + "; ".join(e.splitlines()[0] for e in errors))

    def _reap(self) -> None:
        if self.conn is not None:
            sender = getattr(self, "_sender", None)
            if sender is not None and sender.is_alive():   # blocked on a renderer that is gone: let it go
                self._queue.put(None)
            self.conn.close()
            self.conn = None
        if self.pid is not None:
            try:
                os.waitpid(self.pid, 0)
            except ChildProcessError:
                pass
            self.pid = None

    def close(self) -> None:
        """End the renderer and its figure processes now (no-op after wait())."""
        if self.pid is not None:
            try:
                os.kill(self.pid, signal.SIGTERM)
            except ProcessLookupError:
                pass
            import time

            deadline = time.monotonic() + 2.0
            while time.monotonic() < deadline:
                pid, _ = os.waitpid(self.pid, os.WNOHANG)
                if pid:
                    self.pid = None
                    break
                time.sleep(0.01)
            if self.pid is not None:
                try:
                    os.kill(self.pid, signal.SIGKILL)
                except ProcessLookupError:
                    pass
        self._reap()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()
