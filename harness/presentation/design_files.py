"""Files of the design verbs (modes, sensitivity, countermeasure).

``staged(out)`` yields the verb's result folder, which is whole or absent through the command
line's staging (harness.presentation.staging); ``write_json`` writes JSON with non-finite
numbers as null (JSON has no inf/nan).
"""
from __future__ import annotations

import contextlib
import json
import math
from pathlib import Path
from typing import Iterable


@contextlib.contextmanager
def staged(out: Path, owned: Iterable[str] = ()):
    """Yield the folder a design verb writes its result into.

    `out` is already this run's staging folder (harness.options.output_dir): the command line
    moves it into place whole when the verb has finished and removes it when the verb failed
    or was interrupted (harness.presentation.staging), so no earlier run's file stays beside
    the new ones. owned (the file names the verb can write) is kept for the callers."""
    yield Path(out)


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
