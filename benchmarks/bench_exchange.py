"""How far the two exchange orders of the closed loop are apart, and how that shrinks with h.

The harness master (harness.simulation.cosim.run_closed_loop) runs the braking quarter
vehicle with Jacobi exchange (the container's, fmpy's SSP runner's and libcosim's order)
and with Gauss-Seidel exchange (dependency order, OMSimulator's oms-ma), at several
communication steps h, over the whole stop. Printed per h:

* gap J-GS: max |jacobi - gauss-seidel| / max |jacobi| per column (the price of a host's
  choice of order at that step), and for a_y1 also after the start-up transient (0.1 s);
* J err / GS err: each order's distance from the Jacobi run at the finest h, on the
  time points common to all steps (multiples of the coarsest h), same scaling;
* the onset of growth (closed_loop.onset) of both orders.

    .venv/bin/python benchmarks/bench_exchange.py [--steps 4e-4,2e-4,1e-4,5e-5] [--stop-time 3.5]

Costs ~2 x 35000 / (h / 1e-4) FMU steps per h: about a minute of CPU for the default set.
"""
from __future__ import annotations

import argparse
import os
import tempfile
import time

import numpy as np

from harness.paper import PARAMETERS
from harness.simulation import closed_loop, cosim

COLS = ("vehicle_speed", "distance", "brake_torque", "a_y1")
SETTLE = 0.1
"""[s] the start-up transient (line pressure rising with the vehicle's hydraulic lag)."""


def _rel(a, b):
    return float(np.max(np.abs(a - b)) / np.max(np.abs(b)))


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--steps", default="4e-4,2e-4,1e-4,5e-5")
    ap.add_argument("--stop-time", type=float, default=3.5)
    ap.add_argument("--fmu", default=None, help="brake FMU (default: a fresh build)")
    ap.add_argument("--vehicle-fmu", default=None, help="vehicle FMU (default: a fresh build)")
    args = ap.parse_args(argv)
    steps = sorted((float(x) for x in args.steps.split(",")), reverse=True)
    tmp = tempfile.mkdtemp(prefix="bench_exchange_")
    from harness.building.pythonfmu import build_brake, build_vehicle

    brake = args.fmu or str(build_brake(os.path.join(tmp, "DiscBrake7DOF.fmu")))
    vehicle = args.vehicle_fmu or str(build_vehicle(os.path.join(tmp, "QuarterVehicle.fmu")))
    print(f"load average {os.getloadavg()[0]:.2f} at start")
    runs = {}
    for h in steps:
        t0 = time.perf_counter()
        runs[h] = {ex: closed_loop._common(cosim.run_closed_loop(
            brake, vehicle, stop_time=args.stop_time, step=h, exchange=ex), closed_loop.COLUMNS)
            for ex in cosim.EXCHANGES}
        print(f"h = {h:g} s: both orders in {time.perf_counter() - t0:.1f} s")
    coarse, fine = steps[0], steps[-1]
    ref = runs[fine]["jacobi"][::int(round(coarse / fine))]
    print(f"\nclosed loop, {args.stop_time:g} s stop; relative to max |column| of the Jacobi run; "
          f"reference: Jacobi at h = {fine:g} s on multiples of {coarse:g} s")
    head = "| h [s] | " + " | ".join(f"J-GS {c}" for c in COLS) + \
           f" | J-GS a_y1 after {SETTLE:g} s | J err speed | GS err speed | J err a_y1 | GS err a_y1 " \
           "| onset J / GS [s] |"
    print(head)
    print("|" + "---|" * (head.count("|") - 1))
    for h in steps:
        j, g = runs[h]["jacobi"], runs[h]["gauss-seidel"]
        gap = [_rel(g[c][1:], j[c][1:]) for c in COLS]
        late = j["time"] >= SETTLE  # after the hydraulic lag's pressure rise (20 kPa per 1e-4 s)
        gap.append(float(np.max(np.abs(g["a_y1"][late] - j["a_y1"][late])) / np.max(np.abs(j["a_y1"]))))
        k = int(round(coarse / h))
        jc, gc = j[::k], g[::k]
        err = [_rel(jc["vehicle_speed"], ref["vehicle_speed"]), _rel(gc["vehicle_speed"], ref["vehicle_speed"]),
               _rel(jc["a_y1"], ref["a_y1"]), _rel(gc["a_y1"], ref["a_y1"])]
        on = [closed_loop.onset(r, PARAMETERS)[0] for r in (j, g)]
        print(f"| {h:g} | " + " | ".join(f"{x:.2g}" for x in gap) + " | " +
              " | ".join(f"{x:.2g}" for x in err) + f" | {on[0]:.3f} / {on[1]:.3f} |")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
