"""Scale-out benchmark of harness.simulation.engine: cells per second on 1 and 2 workers.

Two kinds of work:
  * time-domain cells: one FMU run from rest per (force, speed) cell, the stability
    grid's sweep (harness.analysis.time_domain.run_time_domain_chunk, one FMU instance per chunk);
  * Monte Carlo cells: (sample, cell) pairs of the batched eigenvalue analysis
    (harness.analysis.uncertainty.monte_carlo).
Engines: local processes (multiprocessing, spawn) and a Dask LocalCluster on 127.0.0.1
with worker processes (1 and 2 workers). For every engine the time for N = 16, 32, 64
... cells is measured, so the fixed cost (pool start, FMU extraction) and the cost per
cell can be read off a straight-line fit t = t0 + N / rate.

    python benchmarks/bench_scale.py [--cells 16,32,64] [--stop-time 1.0] [--samples 4000]

"processes, 1 worker" runs in the calling process (the engine starts no pool for one
worker). The process pool is started inside every call (that is what a sweep costs); the Dask
cluster is started once per worker count (its start-up is printed separately), then
warmed up with one small sweep, as a long-lived cluster would be.
"""
from __future__ import annotations

import argparse
import os
import shutil
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from harness.simulation import engine
from harness.analysis import time_domain
from harness.paper import PAPER_FORCES, PAPER_SPEEDS, PARAMETERS as PAPER
from harness.analysis import uncertainty as unc
from harness.building.pythonfmu import ensure_fmu  # noqa: E402


def tasks(n: int, fmu: str, stop_time: float):
    cells = [(f, v) for v in PAPER_SPEEDS for f in PAPER_FORCES]
    return [time_domain.TimeDomainTask(fmu, float(f), float(v), stop_time, 1e-3, parameters=PAPER)
            for f, v in (cells[i % len(cells)] for i in range(n))]


def cpu_chunk(work):
    """run_time_domain_chunk, plus the worker's CPU seconds per cell (the machine is shared)."""
    t = time.process_time()
    out = time_domain.run_time_domain_chunk(work)
    dt = (time.process_time() - t) / max(1, len(work))
    return [(r, dt) for r in out]


def timed(fn):
    t = time.perf_counter()
    out = fn()
    return time.perf_counter() - t, out


def fit(ns, ts):
    """t = t0 + n / rate by least squares; returns (t0 [s], rate [cells/s])."""
    slope, t0 = np.polyfit(np.asarray(ns, float), np.asarray(ts, float), 1)
    return t0, (1.0 / slope if slope > 0 else float("inf"))


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--cells", default="16,32,64", help="numbers of time-domain cells")
    ap.add_argument("--stop-time", type=float, default=1.0, help="simulated seconds per cell")
    ap.add_argument("--samples", type=int, default=4000, help="Monte Carlo samples (x 72 cells)")
    ap.add_argument("--chunk-size", type=int, default=500,
                    help="Monte Carlo samples per chunk (default 500: several chunks per worker)")
    ap.add_argument("--fmu", default=None,
                    help="FMU to run (default: build one from this checkout into a temp folder)")
    args = ap.parse_args(argv)
    ns = [int(x) for x in args.cells.split(",")]
    tmp = Path(tempfile.mkdtemp(prefix="bench_scale_"))
    # a private copy: the shared artifacts/ FMU may be rebuilt by others during the run
    fmu = str(tmp / "DiscBrake7DOF.fmu")
    if args.fmu:
        shutil.copyfile(args.fmu, fmu)
    else:
        ensure_fmu(fmu)
    print(f"{os.cpu_count()} CPUs, load average {os.getloadavg()[0]:.2f} at start; "
          f"time-domain cell = {args.stop_time:g} s simulated from rest, output every 1 ms")

    rows = []  # (engine, workers, n, seconds)
    reference = None

    def record(name, w, n, t, pairs):
        nonlocal reference
        out = [r for r, _ in pairs]
        cpu = sum(c for _, c in pairs)
        verdicts = [r.verdict for r in out]
        if n == max(ns):
            if reference is None:
                reference = verdicts
            elif verdicts != reference:
                for a, b in zip(reference, out):
                    if a != b.verdict:
                        print(f"    differs at {b.F:g} N {b.rpm:g} rpm: {a} vs {b.verdict}")
                raise SystemExit(f"{name} with {w} workers gave other verdicts than the first "
                                 "engine: engines disagree")
        rows.append((name, w, n, t))
        print(f"  {name:9s} {w} worker(s) {n:4d} cells {t:7.2f} s  {n / t:6.2f} cells/s  "
              f"(worker CPU {cpu:6.2f} s = {n / cpu:5.2f} cells per CPU-s, load "
              f"{os.getloadavg()[0]:.1f})", flush=True)

    print("time-domain sweep (harness.analysis.time_domain.run_time_domain_chunk):")
    for w in (1, 2):
        for n in ns:
            work = tasks(n, fmu, args.stop_time)
            sched = "serial" if w == 1 else "processes"
            t, out = timed(lambda: engine.map_chunks(cpu_chunk, work,
                                                     workers=w, scheduler=sched,
                                                     progress=False))
            record("processes", w, n, t, out)
    for w in (1, 2):
        t_start, cm = timed(lambda: engine.session(f"dask-local:{w}"))
        t_enter, client = timed(cm.__enter__)
        try:
            print(f"  dask-local:{w} cluster start {t_start + t_enter:.2f} s", flush=True)
            engine.map_chunks(cpu_chunk, tasks(w, fmu, 0.1),
                              scheduler=client, chunk_size=1, progress=False)  # warm-up
            for n in ns:
                work = tasks(n, fmu, args.stop_time)
                t, out = timed(lambda: engine.map_chunks(cpu_chunk, work,
                                                         scheduler=client, progress=False))
                record("dask", w, n, t, out)
        finally:
            cm.__exit__(None, None, None)

    print("time-domain summary: t = t0 + N / rate (least squares over N = "
          f"{', '.join(map(str, ns))}):")
    summary = {}
    for name in ("processes", "dask"):
        for w in (1, 2):
            sel = [(n, t) for e, ww, n, t in rows if e == name and ww == w]
            t0, rate = fit(*zip(*sel))
            summary[(name, w)] = rate
            print(f"  {name:9s} {w} worker(s): {rate:6.2f} cells/s, fixed cost {t0:5.2f} s; "
                  f"{max(ns)} cells in {dict(sel)[max(ns)]:.2f} s")
    for name in ("processes", "dask"):
        print(f"  speed-up 2 vs 1 workers ({name}): "
              f"{summary[(name, 2)] / summary[(name, 1)]:.2f}x")

    print(f"Monte Carlo eigenvalues ({args.samples} samples x 72 cells, "
          f"chunks of {args.chunk_size} samples):")
    for label, sched, w in (("serial", "serial", 1), ("processes", "processes", 2)):
        t, res = timed(lambda: unc.monte_carlo(args.samples, 0, base=PAPER, scheduler=sched, workers=w,
                                                    chunk_size=args.chunk_size))
        print(f"  {label:9s} {w} worker(s) {t:6.2f} s  {args.samples * 72 / t:9.0f} "
              "sample-cells/s", flush=True)
        ref = res.k_unstable
    for w in (1, 2):
        with engine.session(f"dask-local:{w}") as client:
            unc.monte_carlo(200, 0, base=PAPER, scheduler=client)  # warm-up
            t, res = timed(lambda: unc.monte_carlo(args.samples, 0, base=PAPER, scheduler=client,
                                                   chunk_size=args.chunk_size))
        same = np.array_equal(res.k_unstable, ref)
        print(f"  dask      {w} worker(s) {t:6.2f} s  {args.samples * 72 / t:9.0f} "
              f"sample-cells/s  (same counts as serial: {same})", flush=True)
        if not same:
            raise SystemExit("Dask Monte Carlo differs from the serial one")
    print("Monte Carlo growth with the number of samples (serial, x 72 cells):")
    mc_n, mc_t = [], []
    for n in (args.samples // 4, args.samples // 2, args.samples, 2 * args.samples):
        t, _ = timed(lambda: unc.monte_carlo(n, 0, base=PAPER, scheduler="serial"))
        mc_n.append(n * 72)
        mc_t.append(t)
        print(f"  {n:6d} samples {t:6.2f} s  {n * 72 / t:9.0f} sample-cells/s", flush=True)
    t0, rate = fit(mc_n, mc_t)
    print(f"  t = {t0:.2f} s + cells / {rate:.0f} per s")
    print(f"load average {os.getloadavg()[0]:.2f} at the end")
    shutil.rmtree(tmp, ignore_errors=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
