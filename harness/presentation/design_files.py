"""Writing a design verb's result folder whole or not at all (modes, sensitivity, countermeasure).

``staged(out)`` gives a fresh staging folder beside `out`; the verb writes every file of its
result there, and only when the block ends without an exception are the files moved into
`out` (each by os.replace), so an interrupted or failed verb leaves the previous result
folder as it was and never a mix of old and new files. ``write_json`` writes JSON with
non-finite numbers as null (JSON has no inf/nan).
"""
from __future__ import annotations

import contextlib
import json
import math
import os
import shutil
import tempfile
from pathlib import Path
from typing import Iterable


@contextlib.contextmanager
def staged(out: Path, owned: Iterable[str] = ()):
    """Yield a staging folder; on success move its files into `out` (created if needed).

    owned: every file name the verb can write; one of them that this run did not write (an
    optional figure it skipped) is removed from `out`, so no earlier run's file stays beside
    the new ones."""
    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    stage = Path(tempfile.mkdtemp(prefix=f".{out.name}.", suffix=".staging", dir=out.parent))
    try:
        yield stage
        out.mkdir(exist_ok=True)
        written = {f.name for f in stage.iterdir()}
        for name in set(owned) - written:
            (out / name).unlink(missing_ok=True)
        for f in sorted(stage.iterdir()):
            os.replace(f, out / f.name)
    finally:
        shutil.rmtree(stage, ignore_errors=True)


def finite_or_none(x):
    """A float for JSON: None for inf/nan, the value otherwise (recursively for containers)."""
    if isinstance(x, dict):
        return {k: finite_or_none(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [finite_or_none(v) for v in x]
    if isinstance(x, bool) or x is None or isinstance(x, str):
        return x
    if isinstance(x, (int,)):
        return x
    x = float(x)
    return x if math.isfinite(x) else None


def write_json(data, path: Path) -> Path:
    path = Path(path)
    path.write_text(json.dumps(finite_or_none(data), indent=1) + "\n")
    return path
