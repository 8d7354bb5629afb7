"""Result files that are either complete or absent.

A verdict file (junit.xml, validation.json) read by CI must never be half-written
by an interrupted run, nor left over from an earlier run when this one could not
produce a verdict. ``write_text_atomic`` writes to a temporary file in the same
folder and renames it over the target (os.replace: atomic on POSIX and Windows);
``remove_stale`` deletes an earlier run's files before a new run starts.
"""
from __future__ import annotations

import os
import tempfile
from pathlib import Path
from typing import Iterable


def write_text_atomic(path: Path, text: str, encoding: str = "utf-8") -> Path:
    """Write text to path so that readers see the old file, or no file, or all of the new one."""
    path = Path(path)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        with os.fdopen(fd, "w", encoding=encoding) as f:
            f.write(text)
            f.flush()
            os.fsync(f.fileno())
        os.chmod(tmp, 0o644)
        os.replace(tmp, path)
    except BaseException:
        try:
            os.unlink(tmp)
        except FileNotFoundError:
            pass
        raise
    return path


def remove_stale(paths: Iterable[Path]) -> list[Path]:
    """Delete these files if they exist (an earlier run's verdict must not outlive this run);
    returns those that exist but could not be removed.

    A file whose folder does not exist or is no folder (``--output-dir`` names a file, or a
    path below one) is no earlier result: nothing to remove. One that cannot be removed (no
    permission, a folder of that name) stays and is returned: this is called while a refusal
    is being reported (exit 2), which must stay one line, not become a traceback."""
    left = []
    for p in paths:
        try:
            Path(p).unlink()
        except (FileNotFoundError, NotADirectoryError):
            pass
        except OSError:
            left.append(Path(p))
    return left
