#!/usr/bin/env python3
"""The long fuzz run of every native build (issue 24 section 6): the brake twin and the quarter
vehicle, FMI 2.0 and 3.0, each built from this checkout, tests/native_fuzz.c compiled with its
shipped sources/ under AddressSanitizer and UBSan (as the tests do, tests/hostile.py), then run
for --seconds per build from --seed. Printed per build: sequences, calls, calls that returned
OK, and the verdict; a failure prints the driver's report (the C calls that reproduce it).
Exit 0 if no build failed, 1 otherwise.

    python benchmarks/fuzz_native.py [--seconds 900] [--seed 24] [--only brake2,brake3,vehicle2,vehicle3]

The tests run the same driver for a few seconds per build (tests/test_native_hostile.py,
tests/test_native_vehicle_hostile.py); an hour in all is --seconds 900.
"""
from __future__ import annotations

import argparse
import sys
import tempfile
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
REPO = HERE.parent
sys.path.insert(0, str(REPO))
sys.path.insert(0, str(REPO / "tests"))

BUILDS = ("brake2", "brake3", "vehicle2", "vehicle3")


def build(name: str, folder: Path) -> Path:
    from harness.building import native_build, native_vehicle

    version = int(name[-1])
    out = folder / f"{name}.fmu"
    if name.startswith("brake"):
        return native_build.build_native(out, fmi_version=version, windows=False)
    return native_vehicle.build_native_vehicle(out, fmi_version=version)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seconds", type=float, default=900.0, help="per build (default 900: an hour in all)")
    ap.add_argument("--seed", type=int, default=24)
    ap.add_argument("--only", default=",".join(BUILDS), help="builds, comma-separated: " + ", ".join(BUILDS))
    args = ap.parse_args(argv)
    names = [n for n in args.only.split(",") if n]
    unknown = sorted(set(names) - set(BUILDS))
    if unknown:
        ap.error(f"--only: no build {', '.join(unknown)} (the builds: {', '.join(BUILDS)})")
    from harness.building import native_build
    from hostile import NoSanitizers, extract, fuzz, fuzz_driver

    reason = native_build.unavailable_reason()
    if reason:
        print(f"cannot build the native FMUs: {reason}", file=sys.stderr)
        return 2
    failed = 0
    with tempfile.TemporaryDirectory(prefix="fuzz_native_") as tmp:
        tmp = Path(tmp)
        for name in names:
            folder = tmp / name
            folder.mkdir()
            fmu = extract(build(name, folder), folder / "x")
            try:
                exe = fuzz_driver(fmu, folder)
            except NoSanitizers as exc:
                print(f"the C compiler has no AddressSanitizer/UBSan: {exc}", file=sys.stderr)
                return 2
            t0 = time.perf_counter()
            counts, failure = fuzz(exe, args.seed, args.seconds)
            wall = time.perf_counter() - t0
            if failure:
                failed += 1
                print(f"{name}: FAILED after {wall:.0f} s\n{failure}")
            else:
                print(f"{name}: {counts['sequences']} sequences, {counts['calls']} calls, {counts['ok']} OK, "
                      f"{wall:.0f} s (seed {args.seed}): no crash, hang, sanitizer report or OK with a "
                      "non-finite output", flush=True)
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
