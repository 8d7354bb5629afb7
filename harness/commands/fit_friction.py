"""``discbrake fit-friction``: fit the Stribeck law to your own friction measurements.

    discbrake fit-friction mu.csv                       # columns mu, rpm [, weight]
    discbrake fit-friction mu.csv --fix delta=1         # the paper's exponent
    discbrake fit-friction slip.csv --set R_E=0.12      # columns mu, slip[m/s]

Fits mu = mu_c + delta_mu exp(-(v / omega_s)^delta) (paper eq. 7, Table 1) by weighted
nonlinear least squares. Writes friction_fit.json (parameters, standard errors, covariance,
R^2, RMSE; SI under the FMU's names, omega_s in rad/s), friction.ssv (an SSP parameter
set for --parameters) and friction_fit.png to artifacts/friction/ (or --output-dir).
"""
from __future__ import annotations

from harness import options, units
from harness.presentation.staging import final_path


def register(sub):
    p = sub.add_parser("fit-friction", help="fit the Stribeck friction law (mu_c, delta_mu, omega_s, "
                                            "delta) to measured mu over speed",
                       description=__doc__.split("\n\n")[0],
                       parents=[options.COMMON, options.OUTPUT, options.BRAKE_FMU, options.PARAMETERS],
                       epilog="The CSV has a header; columns mu and one speed column: rpm (disc "
                              "speed, as the paper's Figure 3) or slip[m/s] (sliding speed, turned "
                              "into a disc speed with R_E of --parameters/--set); optional weight "
                              "(relative, > 0). Of the brake the fit reads only R_E: --set of "
                              "another parameter is refused (a Stribeck one: hold it with --fix). "
                              "friction.ssv carries R_E too when the slip speeds were converted "
                              "with it. Exit codes: 0 done; 2 unusable data (missing "
                              "column, non-finite values, mu <= 0, too few points or speeds, a fit "
                              "that does not converge, a --fix value in a likely wrong unit); 1 a fitted friction law that fails the "
                              "checks of the brake as a whole (unless --allow-implausible); 3 "
                              "internal error.")
    p.add_argument("data", metavar="DATA.csv", type=options.given_path("DATA.csv"),
                   help="the measurements, one row each: mu (a fraction, 0.35 not 35 %%) and the "
                        "speed as rpm (or disc_speed[rpm], disc_speed[rad/s]) or slip[m/s] "
                        "(sliding speed at R_E); optional weight. ',' or ';' separated, a UTF-8 "
                        "BOM is fine")
    p.add_argument("--fix", action="append", type=options._setting, default=[],
                   metavar="NAME=VALUE",
                   help="hold a Stribeck parameter at a value (SI: omega_s in rad/s), e.g. "
                        "--fix delta=1 (repeatable)")
    p.set_defaults(func=_main)


def _main(args) -> int:
    from harness.analysis import friction_fit as ff
    from harness.presentation import calibration_plots as out_files

    brake = options.brake(args)
    p = brake.parameters
    ff.check_set(args.overrides)
    fix = ff.parse_fix(args.fix)
    ff.check_fix(fix, p)
    data = ff.read_friction_csv(args.data, p)
    fit = ff.fit_stribeck(data, fix)
    out = options.output_dir(args, "friction")
    files = out_files.write_friction_files(fit, out)
    for line in _replaced(brake, fit):
        print(f"note: {line}")
    print(f"Stribeck fit of {fit.n_points} points ({len(fit.free)} free parameters): "
          f"R^2 = {fit.r2:.5f}, RMSE = {fit.rmse:.5g}")
    for name in ff.NAMES:
        v, se = fit.parameters[name], fit.std_errors[name]
        extra = ""
        if name == "omega_s":
            extra = (f"  (v_s = {units.rpm_from_rad_s(v):.4f} +- {units.rpm_from_rad_s(se):.4f} rpm"
                     f" = {units.slip_from_rad_s(v, p):.5g} m/s at R_E = {p.R_E:g} m)")
        tag = "fixed" if name in fit.fixed else f"+- {se:.5g}"
        print(f"  {name:9s} = {v:.6g} {ff.UNITS[name] if ff.UNITS[name] != '1' else ''} {tag}{extra}")
    r = fit.correlation
    if len(fit.free) > 1:
        print(f"  correlation of {', '.join(fit.free)} (condition number {fit.condition_number:.3g}):")
        for name, row in zip(fit.free, r):
            print(f"    {name:9s} " + " ".join(f"{x:+.3f}" for x in row))
    for w in fit.warnings():
        print(f"warning: {w}")
    # the fit proposes a brake (friction.ssv feeds --parameters): checked as a whole, as every
    # brake a verb proposes (harness.analysis.plausibility)
    from harness.analysis import plausibility

    fitted = p.with_values(**{n: float(fit.parameters[n]) for n in ff.NAMES})
    findings = plausibility.findings(fitted)
    for f in findings:
        print(f"warning: the fitted brake is not plausible: {f.message()}")
    print(_written(fit))
    for f in files:
        print(f"wrote {final_path(f)}")
    if findings and not units.implausible_is_allowed():
        print("not a valid fit: the brake with the fitted friction law fails the checks of the "
              "brake as a whole (the warnings above): look for a unit slip in the data (a speed "
              "in rpm given as rad/s, mu in percent); --allow-implausible accepts it")
        return 1
    return 0


def _replaced(brake, fit) -> list:
    """The brake's own Stribeck values (from --fmu or --parameters; a --set of one is refused)
    that the fitted or fixed ones replace, one line each: said, never dropped silently."""
    from harness.analysis.friction_fit import NAMES
    from harness.brake import PAPER_SOURCE

    return [f"{n} = {getattr(brake.parameters, n):.6g} of {brake.sources[n]} is replaced by the "
            f"{'fixed' if n in fit.fixed else 'fitted'} {fit.parameters[n]:.6g}"
            for n in NAMES if brake.sources.get(n, PAPER_SOURCE) != PAPER_SOURCE]


def _written(fit) -> str:
    """What friction.ssv carries, and why R_E is (or is not) among it."""
    values = fit.parameter_set()
    text = f"friction.ssv carries {', '.join(n for n in values if n != 'R_E')}"
    if "R_E" not in values:
        return text + " (omega_s from disc speeds does not depend on R_E)"
    why = ("the slip speeds [m/s] were turned into disc speeds with it: omega_s holds at this "
           "radius" if fit.data.speed_column == "slip" else "the brake's own radius, which the "
           "fit was checked at")
    return text + f" and R_E = {values['R_E']:g} m ({why})"
