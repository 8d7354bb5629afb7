#!/usr/bin/env python3
"""Wall time of the 72-cell time-domain sweep (Table 3 grid) through the FMU.

    python benchmarks/bench_sweep.py [--workers N] [--output-interval 1e-3] [--fmu PATH]

Builds a fresh FMU into a temporary folder (unless --fmu is given), then runs every
cell of the paper's 9 x 8 grid for 3 s from rest with harness.analysis.time_domain.time_domain_sweep
(one FMU instance per worker process and chunk) and prints the wall time, cells per
second and the agreement with the eigenvalue verdicts. Target: <= 15 s on 2 cores.
"""
from __future__ import annotations

import argparse
import os
import resource
import sys
import tempfile
import time
from pathlib import Path


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--workers", type=int, default=None, help="worker processes (default: all cores)")
    ap.add_argument("--output-interval", type=float, default=1e-3,
                    help="communication step [s] (default 1e-3; the FMU substeps at 1e-4 inside)")
    ap.add_argument("--stop-time", type=float, default=3.0, help="run length [s]")
    ap.add_argument("--fmu", default=None, help="use this FMU instead of a fresh build")
    args = ap.parse_args(argv)

    from harness.analysis import boundary, time_domain
    from harness.paper import PARAMETERS as PAPER
    from harness.building.pythonfmu import build_fmu
    from harness.simulation.engine import default_workers

    workers = args.workers or default_workers()
    with tempfile.TemporaryDirectory(prefix="bench_sweep_") as tmp:
        fmu = Path(args.fmu) if args.fmu else build_fmu(Path(tmp) / "DiscBrake7DOF.fmu")
        grid = boundary.evaluate_grid(p=PAPER)
        cpu0 = resource.getrusage(resource.RUSAGE_CHILDREN)
        t0 = time.perf_counter()
        comp = time_domain.time_domain_sweep(fmu, p=PAPER, grid=grid, workers=workers,
                                             stop_time=args.stop_time,
                                             output_interval=args.output_interval, progress=True)
        wall = time.perf_counter() - t0
        cpu1 = resource.getrusage(resource.RUSAGE_CHILDREN)  # the pool's workers, reaped
    cpu = (cpu1.ru_utime + cpu1.ru_stime) - (cpu0.ru_utime + cpu0.ru_stime)
    n = len(comp.cells)
    decided = n - comp.count("marginal")
    print(f"cells: {n}, workers: {workers}, stop time {args.stop_time:g} s, "
          f"output interval {args.output_interval:g} s")
    print(f"wall time: {wall:.2f} s  ({n / wall:.2f} cells/s)")
    load = os.getloadavg()[0]
    if cpu > 0:
        print(f"worker CPU time: {cpu:.1f} s ({cpu / n:.2f} CPU-s per cell); on {workers} otherwise "
              f"idle cores that is about {cpu / workers:.1f} s wall ({n * workers / cpu:.2f} cells/s); "
              f"load average now {load:.1f}")
    print(f"target <= 15 s on 2 cores: {'met' if wall <= 15.0 else 'NOT met'}")
    print(f"agreement: {comp.count('agree')} of {decided} decided cells, "
          f"{comp.count('marginal')} marginal, {comp.count('disagree')} disagree")
    return 0


if __name__ == "__main__":
    sys.exit(main())
