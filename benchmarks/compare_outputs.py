#!/usr/bin/env python3
"""Compare a verb's output files before/after a change: CSV and JSON cell by cell.

    python benchmarks/compare_outputs.py OLD_DIR NEW_DIR [--rtol 1e-9] [--atol 1e-9]

Every CSV and JSON file of OLD_DIR must exist in NEW_DIR with the same header, the same
rows and the same text cells; numbers may differ by rtol (relative) or atol (absolute).
Prints each file's largest difference (absolute and relative) and exits 1 on a mismatch.
PNG/GIF files are only listed (look at them).
"""
from __future__ import annotations

import argparse
import csv
import json
import math
import sys
from pathlib import Path


def _num(x):
    try:
        return float(x)
    except (TypeError, ValueError):
        return None


def _cells(a, b, where, st, rtol, atol):
    if isinstance(a, dict) and isinstance(b, dict):
        if set(a) != set(b):
            st["bad"].append(f"{where}: keys {sorted(set(a) ^ set(b))}")
        for k in a.keys() & b.keys():
            _cells(a[k], b[k], f"{where}.{k}", st, rtol, atol)
        return
    if isinstance(a, list) and isinstance(b, list):
        if len(a) != len(b):
            st["bad"].append(f"{where}: {len(a)} vs {len(b)} items")
        for i, (x, y) in enumerate(zip(a, b)):
            _cells(x, y, f"{where}[{i}]", st, rtol, atol)
        return
    fa, fb = (_num(a), _num(b)) if not isinstance(a, bool) else (None, None)
    if fa is not None and fb is not None:
        if fa == fb or (math.isnan(fa) and math.isnan(fb)):
            return
        d = abs(fa - fb)
        r = d / max(abs(fa), abs(fb))
        st["abs"] = max(st["abs"], d)
        if max(abs(fa), abs(fb)) > atol:  # the relative difference of values above the noise
            st["rel"] = max(st["rel"], r)
        if not (d <= atol or r <= rtol):
            st["bad"].append(f"{where}: {a} vs {b}")
    elif a != b:
        st["bad"].append(f"{where}: {a!r} vs {b!r}")


def compare(old: Path, new: Path, rtol=1e-9, atol=1e-9, ignore=()) -> list[str]:
    bad = []
    for f in sorted(old.rglob("*")):
        rel = f.relative_to(old)
        if f.is_dir() or f.suffix not in (".csv", ".json") or rel.name in ignore:
            continue
        g = new / rel
        if not g.exists():
            bad.append(f"{rel}: missing")
            continue
        st = {"abs": 0.0, "rel": 0.0, "bad": []}
        if f.suffix == ".csv":
            a = list(csv.reader(f.open()))
            b = list(csv.reader(g.open()))
        else:
            a, b = json.loads(f.read_text()), json.loads(g.read_text())
        _cells(a, b, str(rel), st, rtol, atol)
        same = "identical" if f.read_bytes() == g.read_bytes() else (
            f"largest difference {st['abs']:.3g} abs, {st['rel']:.3g} rel (of values > atol)")
        print(f"{rel}: {same}" + (f"; {len(st['bad'])} MISMATCHES" if st["bad"] else ""))
        bad += st["bad"]
    return bad


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("old", type=Path)
    ap.add_argument("new", type=Path)
    ap.add_argument("--rtol", type=float, default=1e-9)
    ap.add_argument("--atol", type=float, default=1e-9)
    ap.add_argument("--ignore", default="manifest.json,.discbrake-result.json", help="file names left out, comma-separated")
    a = ap.parse_args(argv)
    bad = compare(a.old, a.new, a.rtol, a.atol, tuple(a.ignore.split(",")))
    for b in bad[:30]:
        print("  " + b)
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
