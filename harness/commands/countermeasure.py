"""``discbrake countermeasure``: the smallest parameter change that makes an envelope quiet.

    discbrake countermeasure --free c6,k2                 # the paper's dyno drags, 30 %, 10 %
    discbrake countermeasure --free A_piston --margin 15%
    discbrake countermeasure --free c2,k2 --bounds k2=6e5:9e5 --max-change 50%
    discbrake countermeasure --free c6 --pressures 1:2:5 --speeds-kmh 3,5,10 --parameters calibration.ssv
    discbrake countermeasure --free c6 --envelope points.csv     # pressure[MPa], speed[km/h]

At every envelope point the critical force at its speed must be at least (1 + margin) times
its clamp force (F = P A_piston). Finds the change of the --free parameters inside their
limits with the smallest Euclidean norm of the relative changes, checks it in the FMU's time
domain at the envelope's worst points before and after, and writes countermeasure.json,
countermeasure.ssv (for --parameters and build_fmu.py --parameters), boundary.png and
maps.png to artifacts/countermeasure/ (or --output-dir).
"""
from __future__ import annotations

import argparse

from harness import options, units
from harness.presentation.staging import final_path
from harness.commands.uncertainty import seed_type
from harness.errors import UsageError
from harness.limits import DEFAULT_MAX_MEMORY_GIB


def fraction(what: str, lo: float | None = None, hi: float | None = None,
             lo_open: bool = False, hi_open: bool = False, why_lo: str = "", why_hi: str = ""):
    """argparse type of a relative quantity: '30%' or '0.3' -> 0.3.

    The spellings are unambiguous: a number with '%' is a percentage, a bare number a fraction
    (0.3 = 30 %). The value must lie in [lo, hi] (open ends with lo_open/hi_open); a bare number
    above 1 is refused with the reading the user likely meant ('--margin 200' is 20000 %: did
    you mean 200 %?), why_lo/why_hi say why an end is there."""
    def parse(text: str) -> float:
        t = text.strip()
        pct = t.endswith("%")
        v = options.number(t[:-1].strip() if pct else t, what)
        x = v / 100.0 if pct else v
        shown = f"{text.strip()}" if pct else f"{v:g} ({100 * v:g} %)"
        below = lo is not None and (x <= lo if lo_open else x < lo)
        above = hi is not None and (x >= hi if hi_open else x > hi)
        if not pct and v > 1.0 and above:
            alt = (f"write {v:g}% or {v / 100:g}" if v / 100 <= hi else
                   f"that is above the largest, {100 * hi:g} %")
            raise argparse.ArgumentTypeError(
                f"{what} {v:g} is read as a fraction, {100 * v:g} %: did you mean {v:g} %? "
                f"{alt} ({what} is a fraction, 0.1 = 10 %, or a percentage with %, 10%"
                + (f"; at most {100 * hi:g} %{': ' + why_hi if why_hi else ''}" if hi is not None
                   else "") + ")")
        if below:
            op = ">" if lo_open else ">="
            raise argparse.ArgumentTypeError(f"{what} must be {op} {100 * lo:g} %, got {shown}"
                                             + (f": {why_lo}" if why_lo else ""))
        if above:
            op = "<" if hi_open else "<="
            raise argparse.ArgumentTypeError(f"{what} must be {op} {100 * hi:g} %, got {shown}"
                                             + (f": {why_hi}" if why_hi else ""))
        return x
    parse.__name__ = what
    return parse


#: the options' ranges (as fractions) and why
MARGIN_TYPE = fraction("--margin", lo=0.0, hi=1.0,
                       why_lo="a negative margin accepts a brake that is unstable at the envelope "
                              "(F_crit < F)",
                       why_hi="100 % asks F_crit >= 2 F at every point")
MAX_CHANGE_TYPE = fraction("--max-change", lo=0.0, hi=1.0, lo_open=True,
                           why_hi="100 % is the largest change (a parameter at -100 % is 0); for "
                                  "a larger increase give --bounds NAME=LO:HI")
PROBABILITY_TYPE = fraction("--probability", lo=0.0, hi=1.0, lo_open=True, hi_open=True)


def register(sub):
    p = sub.add_parser("countermeasure",
                       help="smallest change of free parameters that makes an envelope of "
                            "pressures x speeds quiet with a margin, checked through the FMU",
                       description=__doc__.split("\n\n")[0],
                       parents=[options.COMMON, options.OUTPUT, options.FMU, options.PARAMETERS,
                                options.GRID, options.RADIUS,
                                options.span(stop_time=3.0, output_interval=1e-3)],
                       epilog="Default envelope: the paper's dynamometer drags in the model's "
                              "range (3 km/h at 1.0 and 1.5 MPa, 10 km/h at 1.5 MPa). Exit "
                              "codes: 0 done (the change works, and the FMU agrees at the points "
                              "it ran); 1 no change inside the limits reaches the margin (the "
                              "blocking points and the best reachable margin are named), the "
                              "FMU still shows instability after the change, or the changed "
                              "brake fails the checks of the brake as a whole (named; not with "
                              "--allow-implausible); 2 unusable input; 3 internal error.")
    p.add_argument("--free", required=True, metavar="NAME[,NAME...]",
                   help="parameters that may change (FMU names, e.g. c6,k2,A_piston)")
    p.add_argument("--max-change", type=MAX_CHANGE_TYPE, default=0.30, metavar="PCT",
                   help="largest relative change of a free parameter, e.g. 30%% (default) or 0.3")
    p.add_argument("--bounds", action="append", default=[], metavar="NAME=LO:HI",
                   help="absolute range of a free parameter in SI (repeatable; wins over "
                        "--max-change for that parameter)")
    p.add_argument("--margin", type=MARGIN_TYPE, default=0.10, metavar="PCT",
                   help="required margin: F_crit >= (1 + margin) F at every point (default 10%%)")
    p.add_argument("--hold-torque", action="store_true",
                   help="keep the brake torque per line pressure, 2 mu_c A_piston R_E [N m/MPa], "
                        "as it is (a constraint on the free ones of A_piston, R_E, mu_c): the "
                        "pedal feel and the brake balance stay")
    p.add_argument("--envelope", metavar="FILE.csv", default=None,
                   type=options.given_path("--envelope"),
                   help="envelope points: pressure[MPa] and speed[km/h] or rpm per row")
    p.add_argument("--fmu-points", type=options.positive_int("--fmu-points"), default=3,
                   metavar="N", help="run the FMU at the N worst points before and the N worst "
                                     "after the change (default 3)")
    p.add_argument("--no-fmu", action="store_true", help="skip the FMU's time-domain check")
    g = p.add_argument_group("robust option")
    g.add_argument("--probability", type=PROBABILITY_TYPE, default=None, metavar="PCT",
                   help="also require P(unstable) <= PCT at every point under the Stribeck "
                        "fit's uncertainty (Monte Carlo as discbrake uncertainty does), e.g. 5%%")
    g.add_argument("--covariance", metavar="friction_fit.json", default=None,
                   type=options.given_path("--covariance"),
                   help="sample mu_c, delta_mu, omega_s from this fit's covariance (what "
                        "discbrake fit-friction writes), centred on every value the fit records, "
                        "delta included (--set/--parameters win), as discbrake uncertainty does; "
                        "default: "
                        "Table 1's standard errors")
    g.add_argument("--samples", type=options.positive_int("--samples"), default=2000,
                   help="Monte Carlo samples of the robust option (default 2000)")
    g.add_argument("--seed", type=seed_type("--seed"), default=0,
                   help="random seed of the samples, a whole number >= 0 (default 0)")
    g.add_argument("--max-memory", type=options.quantity("--max-memory", "GiB", 0.0, True),
                   default=DEFAULT_MAX_MEMORY_GIB, metavar="GIB",
                   help="refuse a Monte Carlo that would hold more memory than this "
                        f"(default {DEFAULT_MAX_MEMORY_GIB:g} GiB), as discbrake uncertainty does")
    p.set_defaults(func=_main, settings_apply=options.SettingsWhen("no_fmu", False))


def envelope_from_args(args, p):
    from harness.analysis import countermeasure as C

    grid_given = args.pressures is not None or args.speeds is not None or args.speeds_kmh is not None
    if args.forces is not None:
        raise UsageError("give the envelope in line pressures (--pressures MPa): with a clamp "
                         "force held fixed, A_piston could not act")
    if args.envelope and grid_given:
        raise UsageError("give the envelope as --envelope FILE.csv or as --pressures/--speeds, "
                         "not both")
    if args.envelope:
        return C.read_envelope(args.envelope, args.rolling_radius)
    if grid_given:
        if args.pressures is None or (args.speeds is None and args.speeds_kmh is None):
            raise UsageError("an envelope grid needs --pressures and --speeds or --speeds-kmh")
        speeds = (args.speeds if args.speeds is not None else
                  [units.rpm_from_kmh(v, args.rolling_radius) for v in args.speeds_kmh])
        return C.grid_envelope([units.pa_from_mpa(x) for x in args.pressures], speeds)
    return C.default_envelope(args.rolling_radius)


def fmu_verdicts(fmu, cm, indices, stop_time, output_interval, settings=None) -> dict:
    """{point index: (verdict before, verdict after)} of runs from rest through the FMU."""
    from harness.analysis.time_domain import run_verdict
    from harness.simulation.fmu import FMURunner

    out = {}
    with FMURunner(fmu) as runner:
        for i in indices:
            pt = cm.points[i]
            pair = []
            for p in (cm.limits.base, cm.parameters):
                v, _ = run_verdict(runner, pt.force(p), pt.rpm, p=p, stop_time=stop_time,
                                   output_interval=output_interval, settings=settings)
                pair.append(v.verdict)
            out[i] = tuple(pair)
    return out


def _main(args) -> int:
    from harness.analysis import calibration
    from harness.analysis import countermeasure as C
    from harness.analysis.verdict import UNSTABLE
    from harness.presentation import countermeasure_plots as out_files
    from harness.presentation.design_files import staged

    if args.covariance and args.probability is None:
        raise UsageError("--covariance belongs to the robust option: give --probability too")
    cov = None
    if args.covariance:  # as discbrake uncertainty: centred on the fit (--set/--parameters win)
        from harness.analysis import uncertainty as unc
        fitted, cov, _ = unc.read_covariance(args.covariance)
    # the brake: the --fmu build's (or the paper's), the fit's values, --parameters, --set
    base = options.brake_parameters(args)
    free = calibration.parse_free(args.free)
    if not args.max_change > 0:
        raise UsageError(f"--max-change must be > 0, got {args.max_change:g}")
    limits = C.make_limits(free, base, args.max_change, calibration.parse_bounds(args.bounds))
    points = envelope_from_args(args, base)
    C.check_envelope(points)
    robust = None
    if args.probability is not None:
        robust = C.Robust(args.probability, args.samples, args.seed, cov, args.max_memory)
        # a Monte Carlo too large to hold is refused before any work (at most one force per
        # point: the design moves A_piston, not the number of distinct clamp forces)
        from harness.analysis import uncertainty as unc

        unc.check_memory(args.samples, len({pt.rpm for pt in points}),
                         len({pt.force(base) for pt in points}), 2000, 1, args.max_memory)
    fmu = None if args.no_fmu else options.fmu_path(args)
    if fmu is not None:
        from harness.analysis import verdict

        verdict.check_span(args.stop_time, args.output_interval)
    cm = (C.design(points, limits, args.margin, hold_torque=args.hold_torque) if robust is None
          else C.design_robust(points, limits, args.margin, robust, hold_torque=args.hold_torque))
    out = options.output_dir(args, "countermeasure")
    verdicts = {}
    if fmu is not None:
        verdicts = fmu_verdicts(fmu, cm, C.worst_points(cm, args.fmu_points), args.stop_time,
                                args.output_interval, options.fmu_settings(args))
    with staged(out) as stage:
        files = [out_files.write_countermeasure_json(cm, verdicts, args.rolling_radius,
                                                     stage / "countermeasure.json"),
                 out_files.write_countermeasure_ssv(cm, stage / "countermeasure.ssv"),
                 out_files.plot_boundary(cm, stage / "boundary.png", args.rolling_radius),
                 out_files.plot_maps(cm, stage / "maps.png")]
    for line in out_files.summary_lines(cm, verdicts, args.rolling_radius):
        print(line)
    for f in files:
        print(f"wrote {final_path(out / f.name)}")
    implausible = bool(cm.findings) and not units.implausible_is_allowed()
    if not cm.feasible:
        print("blocking: " + "; ".join(cm.points[i].describe(args.rolling_radius)
                                       for i in cm.blocking))
        return 1
    still = [i for i, (_, after) in verdicts.items() if after in UNSTABLE]
    if still:
        print("the FMU still shows instability after the change at: " + "; ".join(
            cm.points[i].describe(args.rolling_radius) for i in still))
        return 1
    if implausible:
        print("not a valid countermeasure: the changed brake fails the checks of the brake as a "
              "whole (the warnings above); --allow-implausible accepts it")
        return 1
    return 0
