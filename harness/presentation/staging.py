"""A verb's result folder is whole or absent: staged, then moved into place in one step.

A verb asks ``harness.options.output_dir(args, name)`` for its folder D and gets a staging
folder S next to it (``D.parent/.D.name.partial-PID-XXXX``). Everything the run writes goes
to S. When the verb has returned (exit 0, or 1: a failed check is a whole result too), the
command line commits S into D; when the run ends in an error or an interrupt, S is removed
and D is left exactly as it was.

Commit:

* D absent: S is renamed to D (one rename).
* D holds only what an earlier run of the tool put there (everything in it is listed in its
  manifest ``.discbrake-result.json``): D is swapped for S (two renames; the old folder is
  then removed), so no file of the earlier run survives beside the new ones.
* D holds files of the user's own too: each new file replaces its namesake, the earlier
  run's files that this run did not write are removed (they are in the old manifest), the
  user's own files stay; the old manifest is removed first and the new one written last, so
  a folder with a manifest is always one whole run.

SIGINT/SIGTERM are held back while a commit runs (milliseconds), so an interrupt lands before
it (nothing moved) or after it (all moved).
"""
from __future__ import annotations

import json
import os
import shutil
import signal
import tempfile
import threading
import time
from pathlib import Path

MANIFEST = ".discbrake-result.json"
_PARTIAL = ".partial-"
#: staging folder -> final folder, for every stage of this process not yet committed or discarded
_ACTIVE: dict[Path, Path] = {}


def stage(final: Path) -> Path:
    """A new empty staging folder beside `final` (whose parent must exist)."""
    final = Path(final).absolute()
    s = Path(tempfile.mkdtemp(dir=final.parent, prefix=f".{final.name}{_PARTIAL}{os.getpid()}-"))
    # mkdtemp makes it private (0700); the result folder it becomes gets the usual mode
    umask = os.umask(0)
    os.umask(umask)
    os.chmod(s, 0o777 & ~umask)
    _ACTIVE[s] = final
    return s


def final_path(path) -> Path:
    """The path a file written at `path` (inside a staging folder) has after the commit; any
    other path unchanged. For messages: 'wrote D/grid.csv', not the staging folder."""
    return _moved(path, to_final=True)


def staged_path(path) -> Path:
    """The reverse of final_path: where a file named at its final place (inside a result
    folder not committed yet) is now, in its staging folder; any other path unchanged."""
    return _moved(path, to_final=False)


def _moved(path, to_final: bool) -> Path:
    path = Path(path)
    ap = path.absolute()
    for s, d in _ACTIVE.items():
        here, there = (s, d) if to_final else (d, s)
        try:
            return there / ap.relative_to(here)
        except ValueError:
            continue
    return path


def _read_manifest(folder: Path) -> list[str] | None:
    """The entries of folder's manifest (plain names only), or None without a usable one."""
    try:
        data = json.loads((folder / MANIFEST).read_text())
        names = [str(n) for n in data["entries"]]
    except (OSError, ValueError, KeyError, TypeError):
        return None
    if any(n in ("", ".", "..") or "/" in n or "\\" in n for n in names):
        return None
    return names


def _remove(path: Path) -> None:
    if path.is_dir() and not path.is_symlink():
        shutil.rmtree(path)
    elif path.exists() or path.is_symlink():
        path.unlink()


def _write_manifest(folder: Path, entries: list[str], verb: str, record: dict | None = None) -> None:
    tmp = folder / f"{MANIFEST}.tmp"
    data = {"written_by": f"discbrake {verb}".strip(),
            "time": time.strftime("%Y-%m-%dT%H:%M:%S%z"),
            "entries": sorted(entries)}
    data.update(record or {})
    tmp.write_text(json.dumps(data, indent=1, default=str) + "\n")
    os.replace(tmp, folder / MANIFEST)


def _commit(s: Path, d: Path, verb: str, record: dict | None = None) -> None:
    entries = sorted(p.name for p in s.iterdir() if p.name != MANIFEST)
    if not d.exists():
        _write_manifest(s, entries, verb, record)
        os.replace(s, d)
        return
    old = _read_manifest(d)
    present = [p.name for p in d.iterdir() if p.name != MANIFEST]
    if old is not None and set(present) <= set(old) or not present:
        # only an earlier run's files (or nothing): swap the whole folder
        _write_manifest(s, entries, verb, record)
        trash = Path(tempfile.mkdtemp(dir=d.parent, prefix=f".{d.name}.old-"))
        os.replace(d, trash / d.name)
        os.replace(s, d)
        shutil.rmtree(trash, ignore_errors=True)
        return
    # the user's own files are in D too: file by file, manifest removed first, written last
    (d / MANIFEST).unlink(missing_ok=True)
    for name in old or ():
        if name not in entries:
            _remove(d / name)
    for name in entries:
        target = d / name
        if target.is_dir() and not target.is_symlink():
            shutil.rmtree(target)
        os.replace(s / name, target)
    _write_manifest(d, entries, verb, record)
    shutil.rmtree(s, ignore_errors=True)


def _held_signals():
    """Block SIGINT/SIGTERM in this thread (main thread only); returns the old mask or None."""
    if threading.current_thread() is not threading.main_thread():
        return None
    return signal.pthread_sigmask(signal.SIG_BLOCK, {signal.SIGINT, signal.SIGTERM})


class _Held:
    """SIGINT/SIGTERM held back for a block, acted on after it: blocked in this thread, and the
    Python handlers replaced by ones that only note (interrupts.deferred), since the kernel
    hands a process-directed signal to any thread that does not block it (a progress bar's
    monitor, a host's) and Python then runs the handler in the main thread at once."""

    def __enter__(self):
        from harness.simulation.interrupts import deferred

        self.mask = _held_signals()
        self.deferred = deferred()
        self.deferred.__enter__()
        return self

    def __exit__(self, kind, exc, tb):
        try:
            self.deferred.__exit__(kind, exc, tb)   # a noted signal is acted on here
        finally:
            if self.mask is not None:
                signal.pthread_sigmask(signal.SIG_SETMASK, self.mask)
        return False


def stage_into(stages: list, final: Path) -> Path:
    """stage(final), appended to `stages` (a run's list of its staging folders) with
    SIGINT/SIGTERM held back in between: a signal lands before the folder exists or after it
    is on the list that the run's end discards, never in between (a folder left behind)."""
    with _Held():
        s = stage(final)
        stages.append(s)
        return s


def commit(stages, verb: str = "", record: dict | None = None, moved: list | None = None) -> None:
    """Move each (staging, final) folder into place (see the module docstring); record: what
    the manifest records of the run besides its files (the command line, versions, the brake
    and the builds: harness.cli.run_record); moved: a list that gets True once every folder is
    in place, before a signal held back meanwhile is acted on (the caller then knows the
    result is whole)."""
    with _Held():
        for s in stages:
            d = _ACTIVE.pop(s)
            _commit(s, d, verb, record)
        if moved is not None:
            moved.append(True)


def discard(stages) -> None:
    """Remove staging folders (a run that ended without a whole result)."""
    for s in stages:
        _ACTIVE.pop(s, None)
        shutil.rmtree(s, ignore_errors=True)
