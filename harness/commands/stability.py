"""``discbrake stability``: eigenvalue maps, Table 3 comparison, boundary, FMU time-domain check.

    discbrake stability                              # the paper's 9 forces x 8 speeds
    discbrake stability --forces 300,500,1000 --speeds 15,150
    discbrake stability --forces 200:1500:14 --speeds 0:300:31 --set m2=0.45
    discbrake stability --pressures 1.0,1.5,2.0 --speeds-kmh 3,5,10,30 [--rolling-radius 0.318]
    discbrake stability --time-domain [--workers 2] [--output-interval 1e-3]

Writes CSV files and PNG figures to artifacts/stability/ (or --output-dir).
"""
from __future__ import annotations

import contextlib

from harness import options
from harness.presentation.staging import final_path
from harness.paper import NOT_COMPARED, PAPER_FORCES, PAPER_SPEEDS


def register(sub):
    p = sub.add_parser("stability", help="eigenvalue stability maps, Table 3 comparison, boundary "
                                         "curve and (optionally) FMU time-domain confirmation",
                       description=__doc__.split("\n\n")[0],
                       parents=[options.COMMON, options.OUTPUT, options.FMU, options.PARAMETERS,
                                options.GRID, options.RADIUS, options.WORKERS,
                                options.span(stop_time=3.0, output_interval=1e-3)],
                       epilog="Exit codes: 0 done; 1 with --time-domain, if any decided cell's "
                              "time-domain verdict disagrees with its eigenvalue verdict; 2 bad "
                              "input (empty, non-numeric grid values, an --fmu that does not "
                              "exist, ...); 3 internal error.")
    p.add_argument("--boundary-max-rpm", type=options.quantity("--boundary-max-rpm", "rpm", 0.0, True),
                   default=300.0,
                   help="upper end of the boundary curve's speed range [rpm] (default 300)")
    p.add_argument("--time-domain", action="store_true",
                   help="also run every cell through the FMU (--stop-time s from rest; "
                        "communication step --output-interval, default 1e-3 s: the FMU substeps "
                        "at its max_step 1e-4 s inside) and compare verdicts")
    p.set_defaults(func=_main, settings_apply=options.SettingsWhen("time_domain", True))


def grid_from_args(args):
    """(forces [N], speeds [rpm], parameters) from the parsed arguments."""
    p = options.brake_parameters(args)
    forces, speeds = options.grid(args, PAPER_FORCES, PAPER_SPEEDS, p)
    return forces, speeds, p


def _main(args) -> int:
    from harness.presentation import stability_plots  # noqa: F401  (the renderer has it)
    from harness.presentation.render import Renderer

    # the renderer first, before the time domain's workers and threads: it imports matplotlib
    # while the grid is computed and draws each figure while the verb goes on (render.py)
    with Renderer(preload=("harness.presentation.stability_plots",)) as renderer:
        rc, files = _stability(args, renderer.draw)
        renderer.wait()
    for f in files:   # every figure is drawn now
        print(f"wrote {final_path(f)}")
    return rc


def _stability(args, draw):

    forces, speeds, p = grid_from_args(args)
    brake = options.brake(args)
    fmu = None
    if args.time_domain:
        from harness.analysis import time_domain
        from harness.simulation import engine

        from harness.analysis import verdict

        verdict.check_span(args.stop_time, args.output_interval)
        engine.check_scheduler(args.scheduler)
        fmu = options.fmu_path(args)
    out = options.output_dir(args, "stability")
    with contextlib.ExitStack() as stack:
        pending = None
        if args.time_domain:
            # the FMU runs need only the cells and the brake: they start now, in the workers,
            # and run while this process computes the eigenvalue map, Table 3 and the figures
            sched = stack.enter_context(engine.session(args.scheduler, workers=args.workers))
            pending = stack.enter_context(time_domain.start_time_domain_sweep(
                fmu, forces, speeds, p=p, stop_time=args.stop_time,
                output_interval=args.output_interval, workers=args.workers,
                progress=not args.no_progress, scheduler=sched, settings=brake.settings))
        return _report(args, forces, speeds, p, out, pending, draw)


def _report(args, forces, speeds, p, out, pending, draw):
    """The eigenvalue part, then (pending: the time-domain sweep under way) the comparison."""
    import numpy as np

    from harness.analysis import boundary
    from harness.presentation import stability_plots as plots, tables

    grid = boundary.evaluate_grid(forces, speeds, p=p)
    files = [tables.write_grid_csv(grid, out / "grid.csv"),
             draw(plots.plot_count_map, grid, out / "unstable_counts.png"),
             draw(plots.plot_growth_map, grid, out / "growth_rate.png")]
    print(f"grid: {len(forces)} forces x {len(speeds)} speeds, "
          f"{int(np.sum(grid.n_unstable > 0))} unstable cells")

    if grid.has_paper_cells:
        comp = boundary.compare_table3(p, grid)
        files.append(tables.write_table3_csv(comp, out / "table3_differences.csv"))
        print(f"Table 3: model agrees with the paper in {comp.agree} of {comp.total} cells")
        for d in comp.differing:
            print("  differs: " + boundary.describe_difference(d))
    elif grid.touches_table3:
        print(NOT_COMPARED)

    fb, sb = boundary.boundary_curves(forces, speeds, p, max_rpm=args.boundary_max_rpm)
    files += [tables.write_boundary_csv(fb, out / "boundary_force_vs_speed.csv"),
              tables.write_boundary_csv(sb, out / "boundary_speed_vs_force.csv"),
              draw(plots.plot_boundary, fb, grid, out / "boundary.png", sb)]
    crit = boundary.critical_forces(speeds, (2, 4, 6), p=p)
    for i, v in enumerate(speeds):
        print(f"  critical force at {v:7.2f} rpm: " + ", ".join(
            _critical_force_text(k, crit[k][i]) for k in (2, 4, 6)))
    if sb.bands is not None:
        # delta > 1: stable at vanishing speed, possibly unstable in a band of speeds (the
        # boundary_speed_vs_force.csv's bands), said for each force of the grid
        at = boundary.speed_boundary(forces, (2, 4, 6), p=p)
        for i, F in enumerate(forces):
            texts = [_critical_speed_text(k, at.critical[k][i], at.bands[k][0][i],
                                          at.bands[k][1][i]) for k in (2, 4, 6)]
            band = any(np.isfinite(at.bands[k][0][i]) for k in (2, 4, 6))
            print(f"  critical speed at {F:7.1f} N: " + ", ".join(texts)
                  + ("; stable at vanishing speed (delta > 1): no critical speed below which "
                     "it is unstable" if band else ""))

    rc = 0
    if pending is not None:
        td = pending.comparison(grid)
        pending.close()  # the workers end now, before the files are written
        files += [tables.write_time_domain_csv(td, out / "time_domain.csv"),
                  draw(plots.plot_agreement_map, td, out / "time_domain_agreement.png")]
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
    return rc, files


def _critical_speed_text(level: int, rpm_crit: float, lo: float, hi: float) -> str:
    """"n>=2: unstable from 20.2 to 125.6 rpm" (a band: lo, hi [rpm], hi inf when still
    unstable at boundary.RPM_MAX), else the critical speed [rpm] or what boundary's
    convention says in words (0: stable at every speed, inf: unstable at every speed)."""
    import math

    from harness.analysis import boundary

    if not math.isnan(lo):
        to = f"to {hi:.1f} rpm" if math.isfinite(hi) else f"rpm up to {boundary.RPM_MAX:g} rpm"
        return f"n>={level}: unstable from {lo:.1f} {to}"
    if 0.0 < rpm_crit < math.inf:
        return f"n>={level}: below {rpm_crit:.1f} rpm"
    if rpm_crit == 0.0:
        return f"n>={level}: stable at every speed up to {boundary.RPM_MAX:g} rpm"
    return f"n>={level}: unstable at every speed up to {boundary.RPM_MAX:g} rpm"


def _critical_force_text(level: int, F_crit: float) -> str:
    """"n>=2:    488.1 N", or in words where boundary's convention gives 0 or inf."""
    from harness.analysis import boundary

    if 0.0 < F_crit < float("inf"):
        return f"n>={level}: {F_crit:8.1f} N"
    if F_crit == 0.0:
        return f"n>={level}: already at 0 N"
    return f"n>={level}: none up to {boundary.F_MAX:g} N"
