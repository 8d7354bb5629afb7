"""``discbrake calibrate``: fit free brake parameters to where squeal was and was not observed.

    discbrake calibrate obs.csv --free A_piston
    discbrake calibrate obs.csv --free delta_mu,omega_s --bounds omega_s=15:40
    discbrake calibrate obs.csv --free k2 --parameters friction.ssv --set R_E=0.12

OBS.csv has one row per observation: pressure[MPa] or force[N]; speed[km/h] or rpm; noise
(1 squeal, 0 quiet); optional frequency[Hz]. Finds values of the --free parameters inside
their bounds (default x0.5..x2 of the current value) for which the linearized model is
unstable exactly at the noisy observations, with the largest margin (F - F_crit)/F_crit;
reports each observation's predicted verdict, margin, growth rate and frequency; with one
free parameter, the feasible interval(s). Writes calibration.json, calibration.ssv and
calibration.png to artifacts/calibration/ (or --output-dir).
"""
from __future__ import annotations

from harness import options, units
from harness.presentation.staging import final_path


def register(sub):
    p = sub.add_parser("calibrate", help="fit free parameters to noise observations (verdicts "
                                         "at pressure/speed points, optional frequencies)",
                       description=__doc__.split("\n\n")[0],
                       parents=[options.COMMON, options.OUTPUT, options.BRAKE_FMU, options.PARAMETERS,
                                options.RADIUS],
                       epilog="Exit codes: 0 every observation matched; 1 some cannot be matched "
                              "inside the bounds (named in the report), or the calibrated brake "
                              "fails the checks of the brake as a whole (named; not with "
                              "--allow-implausible); 2 unusable input; 3 "
                              "internal error. The model predicts where instability begins, not "
                              "the squeal's kHz frequency (its unstable mode is near 78 Hz).")
    p.add_argument("observations", metavar="OBS.csv", type=options.given_path("OBS.csv"),
                   help="the observations, one row each: pressure[MPa] (or bar, kPa, Pa) or "
                        "force[N]; speed[km/h] or rpm; noise (1/0, yes/no, true/false); optional "
                        "frequency[Hz] (blank where none was measured). ',' or ';' separated, "
                        "a UTF-8 BOM is fine")
    p.add_argument("--free", required=True, metavar="NAME[,NAME...]",
                   help="parameters to calibrate (FMU names, e.g. A_piston or delta_mu,omega_s)")
    p.add_argument("--bounds", action="append", default=[], metavar="NAME=LO:HI",
                   help="search range of a free parameter in SI (repeatable; default x0.5..x2 "
                        "of its current value)")
    p.add_argument("--frequency-tolerance", default=0.05, metavar="REL",
                   type=options.quantity("--frequency-tolerance", "", 0.0, strict=True),
                   help="relative tolerance of a frequency match (default 0.05)")
    p.set_defaults(func=_main)


def _main(args) -> int:
    from harness.analysis import calibration as C
    from harness.presentation import calibration_plots as out_files

    base_overrides = options.overrides(args)
    base = options.brake_parameters(args)
    free = C.parse_free(args.free)
    space = C.make_space(free, C.parse_bounds(args.bounds), base)
    obs = C.read_observations(args.observations, args.rolling_radius)
    out = options.output_dir(args, "calibration")
    cal = C.calibrate(obs, space, args.frequency_tolerance)
    files = out_files.write_calibration_files(cal, out, args.rolling_radius, base_overrides)

    print(f"calibrated {', '.join(f'{k} = {v:.6g}' for k, v in cal.values.items())} "
          f"(bounds {', '.join(f'{n} {a:.4g}..{b:.4g}' for n, a, b in zip(space.names, space.lower, space.upper))})")
    print(f"{cal.n_matched} of {len(obs)} observations matched; worst margin "
          f"{cal.worst_margin:+.4f}")
    if cal.feasible is not None:
        for name, ivs in cal.feasible.items():
            print(f"feasible {name}: " + (", ".join(f"[{a:.6g}, {b:.6g}]" for a, b in ivs)
                                          or "none inside the bounds"))
    for line in C.describe(cal):
        print(line)
    ident = C.identifiability(cal)
    if len(ident["names"]) > 1:
        print(f"condition number of the margins in ln({', '.join(ident['names'])}): "
              f"{ident['condition_number']:.3g}")
    for w in ident["warnings"]:
        print(f"warning: {w}")
    print("note: " + C.NOTE)
    for f in cal.findings:
        print(f"warning: the calibrated brake is not plausible: {f.message()}")
    for f in files:
        print(f"wrote {final_path(f)}")
    if cal.findings and not units.implausible_is_allowed():
        print("not a valid calibration: the calibrated brake fails the checks of the brake as a "
              "whole (the warnings above): look for a unit slip in the observations or the "
              "bounds; --allow-implausible accepts it")
        return 1
    return 0 if cal.n_matched == len(obs) else 1
