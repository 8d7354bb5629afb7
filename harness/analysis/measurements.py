"""A user's measurement table: a CSV with ``name[unit]`` headers, read into SI columns.

The calibration verbs (fit-friction, calibrate) read one row per measurement. Each
column is converted to SI with harness.units (``column_factor``); a column may be one
of several alternatives (``pressure[MPa]`` or ``force[N]``), optional (``weight``), and
may allow blank cells (``frequency[Hz]`` given for some rows only, NaN elsewhere).
Everything unusable raises UsageError naming the file, the line and the column.
"""
from __future__ import annotations

import csv
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Dict, Mapping, Optional, Sequence, Tuple

import numpy as np

from harness import units
from harness.errors import UsageError


@dataclass
class Table:
    """SI columns of a measurement CSV (numpy arrays by column name)."""

    path: Path
    columns: Dict[str, np.ndarray]
    units: Dict[str, Optional[str]]     #: unit declared in the header (None: bare)
    headers: Dict[str, str]             #: the header as written
    lines: np.ndarray                   #: file line number of each row

    def __len__(self) -> int:
        return len(self.lines)

    def has(self, name: str) -> bool:
        return name in self.columns


def read_columns(path, required: Sequence[Tuple[str, ...]], optional: Sequence[str] = (),
                 blank_ok: Sequence[str] = (), bare_units: Mapping[str, str] | None = None) -> Table:
    """Read `path`: every group of `required` must be present exactly once (one of its
    alternative names), the `optional` columns may be; cells of `blank_ok` columns may be
    empty (NaN). `bare_units` gives the unit of a column written without one (e.g.
    ``{"rpm": "rpm"}``: a column named rpm is in rpm, not rad/s)."""
    path = Path(path)
    bare_units = dict(bare_units or {})
    if not path.is_file():
        raise UsageError(f"no input file {path}")
    with path.open(newline="") as fh:
        rows = [(i, r) for i, r in enumerate(csv.reader(fh), start=1)
                if r and any(c.strip() for c in r) and not r[0].lstrip().startswith("#")]
    need = " and ".join(" or ".join(g) for g in required)
    if not rows:
        raise UsageError(f"{path}: empty file (need a header with the columns {need})")
    head_line, header = rows[0]
    parsed = [units.split_header(h) for h in header]
    names = [n for n, _ in parsed]
    dup = sorted({n for n in names if names.count(n) > 1})
    if dup:
        raise UsageError(f"{path}: column {dup[0]} is given twice")
    wanted = []
    for group in required:
        present = [n for n in group if n in names]
        if not present:
            raise UsageError(f"{path}: missing column {' or '.join(group)} (need {need}; "
                             f"found {', '.join(header)})")
        if len(present) > 1:
            raise UsageError(f"{path}: give one of the columns {' or '.join(present)}, not both")
        wanted.append(present[0])
    wanted += [n for n in optional if n in names]
    if len(rows) < 2:
        raise UsageError(f"{path}: no rows after the header")
    cols, declared, headers = {}, {}, {}
    for name in wanted:
        k = names.index(name)
        unit = parsed[k][1]
        factor = units.column_factor(name, unit if unit else bare_units.get(name))
        values = []
        for line, r in rows[1:]:
            cell = r[k].strip() if k < len(r) else ""
            if cell == "" and name in blank_ok:
                values.append(math.nan)
                continue
            try:
                v = float(cell)
            except ValueError:
                raise UsageError(f"{path}, line {line}: column {header[k]} is not a number "
                                 f"({cell!r})") from None
            if not math.isfinite(v):
                raise UsageError(f"{path}, line {line}: column {header[k]} is not finite ({cell})")
            values.append(v * factor)
        cols[name] = np.array(values, dtype=float)
        declared[name] = unit if unit else bare_units.get(name)
        headers[name] = header[k].strip()
    return Table(path, cols, declared, headers, np.array([line for line, _ in rows[1:]]))
