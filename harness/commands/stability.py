"""``discbrake stability``: eigenvalue maps, Table 3 comparison, boundary, FMU time-domain check.

    discbrake stability                              # the paper's 9 forces x 8 speeds
    discbrake stability --forces 300,500,1000 --speeds 15,150
    discbrake stability --pressures 1.0,1.5,2.0 --speeds-kmh 3,5,10,30 [--rolling-radius 0.318]
    discbrake stability --time-domain [--workers 2] [--output-interval 1e-3]

Writes CSV files and PNG figures to artifacts/stability/ (or --output-dir).
"""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from discbrake7dof.physics import DEFAULT

from harness.analysis import stability_map as st
from harness.errors import UsageError
from harness.paths import ARTIFACTS, DEFAULT_FMU, ensure_dir


def parse_list(text: str, name: str, unit: str) -> list:
    """Comma/space-separated numbers; raise UsageError with a clear message otherwise."""
    parts = [s for s in text.replace(",", " ").split() if s]
    if not parts:
        raise UsageError(f"--{name} is empty: give at least one value in {unit}, e.g. --{name} 300,500")
    values = []
    for s in parts:
        try:
            v = float(s)
        except ValueError:
            raise UsageError(f"--{name}: {s!r} is not a number (values in {unit})") from None
        if not math.isfinite(v):
            raise UsageError(f"--{name}: {s!r} is not a finite number (values in {unit})")
        if v < 0:
            raise UsageError(f"--{name}: {s} {unit} is negative; values must be >= 0")
        values.append(v)
    return values


def register(sub):
    p = sub.add_parser("stability", help="eigenvalue stability maps, Table 3 comparison, boundary "
                                         "curve and (optionally) FMU time-domain confirmation",
                       description=__doc__.split("\n\n")[0],
                       epilog="Exit codes: 0 done; 1 with --time-domain, if any decided cell's "
                              "time-domain verdict disagrees with its eigenvalue verdict; 2 bad "
                              "input (empty, negative or non-numeric grid values, ...).")
    g = p.add_mutually_exclusive_group()
    g.add_argument("--forces", help="clamp forces F [N], comma-separated (default: Table 3's)")
    g.add_argument("--pressures", help="line pressures [MPa], comma-separated; F = p * A_piston")
    h = p.add_mutually_exclusive_group()
    h.add_argument("--speeds", help="disc speeds [rpm], comma-separated (default: Table 3's)")
    h.add_argument("--speeds-kmh", help="vehicle speeds [km/h], comma-separated (with --rolling-radius)")
    p.add_argument("--rolling-radius", type=float, default=st.ROLLING_RADIUS,
                   help=f"tyre rolling radius [m] for --speeds-kmh (default {st.ROLLING_RADIUS})")
    p.add_argument("--A-piston", dest="A_piston", type=float, default=DEFAULT.A_piston,
                   help=f"effective piston area [m2] for --pressures (default {DEFAULT.A_piston})")
    p.add_argument("--boundary-max-rpm", type=float, default=300.0,
                   help="upper end of the boundary curve's speed range [rpm] (default 300)")
    p.add_argument("--time-domain", action="store_true",
                   help="also run every cell through the FMU (3 s from rest) and compare verdicts")
    p.add_argument("--fmu", default=str(DEFAULT_FMU), help="FMU for --time-domain (built if missing)")
    p.add_argument("--workers", type=int, default=None, help="worker processes (default: all cores)")
    p.add_argument("--scheduler", default=None,
                   help="engine for --time-domain: processes (default), serial, dask-local:N, an "
                        "integer N (local Dask cluster) or tcp://host:port")
    p.add_argument("--output-interval", type=float, default=1e-3,
                   help="communication step of the time-domain runs [s] (default 1e-3: the FMU "
                        "still substeps at its max_step 1e-4 s inside, and its results do not "
                        "depend on the communication step; 10 fewer fmpy steps per cell)")
    p.add_argument("--stop-time", type=float, default=3.0, help="time-domain run length [s]")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.add_argument("--output-dir", default=str(ARTIFACTS / "stability"),
                   help="where to write CSV and PNG files (default artifacts/stability)")
    p.set_defaults(func=_main)


def grid_from_args(args):
    """(forces [N], speeds [rpm], parameters) from the parsed arguments."""
    if not (args.A_piston > 0 and math.isfinite(args.A_piston)):
        raise UsageError(f"--A-piston must be a finite number > 0 m2, got {args.A_piston!r}")
    p = DEFAULT.with_values(A_piston=args.A_piston)
    if args.pressures is not None:
        forces = st.forces_from_pressures(parse_list(args.pressures, "pressures", "MPa"), p)
    elif args.forces is not None:
        forces = parse_list(args.forces, "forces", "N")
    else:
        forces = list(st.PAPER_FORCES)
    if args.speeds_kmh is not None:
        if not (args.rolling_radius > 0 and math.isfinite(args.rolling_radius)):
            raise UsageError(f"--rolling-radius must be a finite number > 0 m, got {args.rolling_radius!r}")
        speeds = st.rpm_from_kmh(parse_list(args.speeds_kmh, "speeds-kmh", "km/h"), args.rolling_radius)
    elif args.speeds is not None:
        speeds = parse_list(args.speeds, "speeds", "rpm")
    else:
        speeds = list(st.PAPER_SPEEDS)
    return forces, speeds, p


def _main(args) -> int:
    forces, speeds, p = grid_from_args(args)
    if args.time_domain:
        if not (args.output_interval > 0 and math.isfinite(args.output_interval)):
            raise UsageError(f"--output-interval must be > 0 s, got {args.output_interval!r}")
        if not (args.stop_time > 0 and math.isfinite(args.stop_time)):
            raise UsageError(f"--stop-time must be > 0 s, got {args.stop_time!r}")
        if args.workers is not None and args.workers < 1:
            raise UsageError(f"--workers must be >= 1, got {args.workers}")
    out = ensure_dir(Path(args.output_dir))

    grid = st.evaluate_grid(forces, speeds, p)
    files = [st.write_grid_csv(grid, out / "grid.csv"), st.plot_count_map(grid, out / "unstable_counts.png"),
             st.plot_growth_map(grid, out / "growth_rate.png")]
    print(f"grid: {len(forces)} forces x {len(speeds)} speeds, "
          f"{int(np.sum(grid.n_unstable > 0))} unstable cells")

    if np.any(grid.paper() >= 0):
        comp = st.compare_table3(p)
        files.append(st.write_table3_csv(comp, out / "table3_differences.csv"))
        print(f"Table 3: model agrees with the paper in {comp.agree} of {comp.total} cells")
        for d in comp.differing:
            print("  differs: " + st.describe_difference(d))

    v_max = max(args.boundary_max_rpm, max(speeds))
    fb = st.force_boundary(np.linspace(0.0, v_max, 301), p=p)
    f_hi = max(max(forces), float(np.nanmax(fb.critical[2])) if np.any(np.isfinite(fb.critical[2])) else 0.0)
    sb = st.speed_boundary(np.linspace(0.0, f_hi, 201), p=p)
    files += [st.write_boundary_csv(fb, out / "boundary_force_vs_speed.csv"),
              st.write_boundary_csv(sb, out / "boundary_speed_vs_force.csv"),
              st.plot_boundary(fb, grid, out / "boundary.png", sb)]
    for v in speeds:
        print(f"  critical force at {v:7.2f} rpm: " + ", ".join(
            f"n>={k}: {st.critical_force(v, k, p):8.1f} N" for k in (2, 4, 6)))

    rc = 0
    if args.time_domain:
        from harness.simulation.build import ensure_fmu
        from harness.simulation import engine

        engine.check_scheduler(args.scheduler)
        fmu = ensure_fmu(args.fmu)
        with engine.session(args.scheduler, workers=args.workers) as sched:
            td = st.time_domain_sweep(fmu, p=p, stop_time=args.stop_time,
                                      output_interval=args.output_interval, workers=args.workers,
                                      progress=not args.no_progress, grid=grid, scheduler=sched)
        files += [st.write_time_domain_csv(td, out / "time_domain.csv"),
                  st.plot_agreement_map(td, out / "time_domain_agreement.png")]
        decided = len(td.cells) - td.count("marginal")
        print(f"time domain ({args.stop_time:g} s from rest, output interval {args.output_interval:g} s): "
              f"{td.count('agree')} of {decided} decided cells agree with the eigenvalues; "
              f"{td.count('marginal')} marginal (|growth rate| < {td.marginal_rate:.3f} 1/s)")
        marg = [c for c in td.cells if c.status == "marginal"]
        if marg:
            same = sum(1 for c in marg if c.td.td_rate * c.growth_rate > 0)
            print(f"  in {same} of {len(marg)} marginal cells the fitted envelope rate has the sign "
                  "of the eigenvalue growth rate")
        for c in td.cells:
            if c.status == "marginal":
                print(f"  marginal: {c.rpm:g} rpm, {c.F:g} N: growth rate {c.growth_rate:+.4g} 1/s, "
                      f"time domain {c.td.verdict} (envelope rate {c.td.td_rate:+.3g} 1/s)")
        for c in td.disagreements:
            print(f"  DISAGREES: {c.rpm:g} rpm, {c.F:g} N: eigenvalues {c.eigen} (growth rate "
                  f"{c.growth_rate:+.4g} 1/s), time domain {c.td.verdict} (envelope rate "
                  f"{c.td.td_rate:+.3g} 1/s){' ' + c.td.error if c.td.error else ''}")
        rc = 1 if td.disagreements else 0
    for f in files:
        print(f"wrote {f}")
    return rc
