"""``discbrake modes``: complex eigenvalue analysis, all 14 modes with their shapes.

    discbrake modes                                   # the paper's unstable case, 1000 N, 150 rpm
    discbrake modes --pressure 1.5 --speed-kmh 3
    discbrake modes --pressures 0.5:3:26 --rpm 25     # a pressure sweep at one speed
    discbrake modes --force 1000 --speeds 0:300:31 --parameters friction.ssv

Writes modes.json, modes.csv, stability_diagram.png (frequency against real part along the
sweep), mode_shape.png and mode_animation.gif (the least stable mode at the least stable
point) to artifacts/modes/ (or --output-dir). A sweep of one variable (3 points or more)
also gets each mode tracked by MAC: mode_tracking.png (frequency and real part against the
swept variable, onsets and coalescences marked) and mode_tracking.json; every sweep
writes unstable_modes.csv (every unstable mode at every point).
"""
from __future__ import annotations

import math

from harness import options
from harness.presentation.staging import final_path
from harness.paper import PAPER_CASES

#: the operating point without load or speed options: the paper's unstable case (Figs. 6-7)
DEFAULT_CASE = next(c for c in PAPER_CASES if c.name == "paper_150rpm_1000N")
#: every file the verb writes (the GIF only without --no-animation)
FILES = ("modes.json", "modes.csv", "stability_diagram.png", "mode_shape.png",
         "mode_animation.gif", "mode_tracking.png", "mode_tracking.json", "unstable_modes.csv")
#: a sweep of one variable with at least this many points is tracked (MAC)
TRACK_MIN_POINTS = 3


def register(sub):
    p = sub.add_parser("modes", help="complex eigenvalue analysis: all 14 eigenvalues, mode "
                                     "shapes, stability diagram, animation of the least stable mode",
                       description=__doc__.split("\n\n")[0],
                       parents=[options.COMMON, options.OUTPUT, options.BRAKE_FMU, options.PARAMETERS,
                                options.POINT,
                                options.GRID, options.RADIUS],
                       epilog="One point (--force/--pressure with --rpm/--speed-kmh) or a sweep "
                              "(--forces/--pressures and/or --speeds/--speeds-kmh; every "
                              "combination). Default: 1000 N at 150 rpm. Exit codes: 0 done; 2 "
                              "unusable input; 3 internal error.")
    p.add_argument("--no-animation", action="store_true", help="skip the GIF")
    p.set_defaults(func=_main)


def _main(args) -> int:
    from harness.presentation import modes_plots  # noqa: F401  (the renderer has it)
    from harness.presentation.render import Renderer

    # the renderer imports matplotlib while the modes are computed (render.py)
    with Renderer(preload=("harness.presentation.modes_plots",)) as renderer:
        return _modes(args, renderer.draw, renderer.wait)


def _modes(args, draw, drawn) -> int:
    from harness.analysis import modes as M
    from harness.presentation import modes_plots as out_files
    from harness.presentation.design_files import staged

    p = options.brake_parameters(args)
    forces, speeds = options.sweep_points(args, p, DEFAULT_CASE.F, DEFAULT_CASE.rpm)
    points = M.sweep(forces, speeds, p)
    out = options.output_dir(args, "modes")
    worst = M.least_stable_point(points)
    with staged(out, owned=FILES) as stage:
        files = [out_files.write_modes_json(points, stage / "modes.json"),
                 out_files.write_modes_csv(points, p, args.rolling_radius, stage / "modes.csv"),
                 draw(out_files.plot_stability_diagram, points, stage / "stability_diagram.png", p),
                 draw(out_files.plot_mode_shape, worst, stage / "mode_shape.png", p)]
        if not args.no_animation:
            files.append(draw(out_files.animate_mode, worst, stage / "mode_animation.gif"))
        tracking = _tracking(points)
        if tracking is not None:
            files += [draw(out_files.plot_tracking, tracking, stage / "mode_tracking.png", p),
                      out_files.write_tracking_json(tracking, stage / "mode_tracking.json")]
        if len(points) > 1:
            files.append(out_files.write_unstable_csv(points, p, args.rolling_radius,
                                                      stage / "unstable_modes.csv", tracking))
        drawn()   # the figures are in the folder before it moves into place
    print(f"{len(points)} operating point(s): {len(forces)} force(s) x {len(speeds)} speed(s); "
          f"{sum(pt.n_unstable > 0 for pt in points)} unstable")
    for pt in points[:1] if len(points) > 1 else points:
        _print_point(pt)
    if len(points) > 1:
        print("least stable point:")
        _print_point(worst)
    if tracking is not None:
        _print_tracking(tracking, p)
    for f in files:
        print(f"wrote {final_path(out / f.name)}")
    return 0


def _tracking(points):
    """The modes tracked along a sweep of one variable (force or speed), else None."""
    from harness.analysis import modes as M
    from harness.presentation.modes_plots import swept_variable

    what, values = swept_variable(points)
    if what == "point" or len(points) < TRACK_MIN_POINTS:
        return None
    order = sorted(range(len(points)), key=lambda k: values[k])
    return M.track([points[k] for k in order], [values[k] for k in order], what)


def _print_tracking(tr, p=None):
    """The tracking's onsets in words; with the brake p a force is also given as the line
    pressure (F = P A_piston)."""
    from harness import units
    from harness.analysis import modes as M

    unit = "N" if tr.variable == "force" else "rpm"
    print(f"modes tracked by MAC along the {tr.variable} ({len(tr.tracks)} modes, worst match "
          f"{tr.min_mac:.4f}):")
    if tr.min_mac < M.MAC_DOUBTFUL:
        print(f"  a match is doubtful (MAC {tr.min_mac:.3f} < {M.MAC_DOUBTFUL:g}): refine the sweep")
    if not tr.onsets:
        print("  no mode turns unstable within the sweep")
    for o in tr.onsets:
        side = "above" if o.above else "below"
        mpa = (f" ({units.mpa_from_pa(units.pressure_from_force(o.value, p)):.4g} MPa)"
               if p is not None and tr.variable == "force" else "")
        head = (f"  mode {o.track} ({o.frequency:.2f} Hz) is unstable {side} {o.value:.6g} "
                f"{unit}{mpa}: ")
        if o.partner is None:
            print(head + "negative damping (no other mode moves its coordinates)")
        elif o.coalescence:
            print(head + f"coalescence with mode {o.partner} (frequencies within "
                         f"{_percent(o.gap)} %, {_percent(o.gap_before)} % at the stable end; "
                         "the real parts split after it)")
        else:
            print(head + f"negative damping, no coalescence (the nearest mode on its "
                         f"coordinates, {o.partner}, is {_percent(o.gap)} % away in frequency, "
                         f"{_percent(o.gap_before)} % at the stable end)")


def _percent(gap: float) -> str:
    """A relative gap [-] in percent, two significant digits (100 % and more whole)."""
    v = 100.0 * gap
    return f"{v:.0f}" if math.isfinite(v) and v >= 99.5 else f"{v:.2g}"


def _print_point(pt):
    from harness.analysis import modes as M

    stuck = (" (the linings stick to the disc at rest: the stuck brake's 10 modes, y1 and y2 "
             "held, as in stability and the FMU)" if pt.stuck else "")
    print(f"  {pt.F:g} N, {pt.rpm:g} rpm: {pt.n_unstable} unstable eigenvalue(s){stuck}")
    print(f"    {'#':>2} {'real [1/s]':>12} {'freq [Hz]':>10} {'damping':>9}  largest DOFs")
    for k, m in enumerate(pt.modes):
        if m.imag < 0:
            continue  # the conjugate of the line above
        top = sorted(range(len(M.DOFS)), key=lambda i: -m.magnitude[i])[:3]
        dofs = ", ".join(f"{M.DOFS[i]} {m.magnitude[i]:.2f}@{m.phase_deg[i]:+.0f}deg"
                         for i in top if m.magnitude[i] > 0.05)
        flag = "  UNSTABLE" if m.unstable else ""
        print(f"    {k:>2} {m.real:>+12.5g} {m.frequency:>10.3f} {m.damping_ratio:>+9.4f}  "
              f"{dofs}{flag}")
