"""``discbrake validate [PATH.fmu]``: judge a build of the FMU against the reference set.

Exit 0 when every check passes, 1 when any fails, 2 on unusable input.
"""
from __future__ import annotations

from pathlib import Path

from harness.paths import DEFAULT_FMU, REFERENCE_DIR, ensure_dir
from harness.errors import UsageError


def register(sub):
    p = sub.add_parser("validate", help="run an FMU build against the committed reference traces "
                                        "(exit 0 pass, 1 fail, 2 unusable input)")
    p.add_argument("fmu", nargs="?", default=str(DEFAULT_FMU),
                   help=f"FMU to validate (default {DEFAULT_FMU})")
    p.add_argument("--reference-dir", default=str(REFERENCE_DIR),
                   help="reference set, one folder per case (default artifacts/reference)")
    p.add_argument("--cases", nargs="+", metavar="CASE", help="validate only these cases")
    p.add_argument("--set", dest="overrides", action="append", metavar="NAME=VALUE",
                   help="override an FMU parameter start value in every case (repeatable), "
                        "e.g. --set k2=787500: a perturbed model must be rejected")
    p.add_argument("--output-dir", default=None,
                   help="where to write validation.json and junit.xml (default artifacts/validation)")
    p.add_argument("--workers", type=int, default=2, help="FMU worker processes (default 2)")
    p.add_argument("--tolerances", default=None, help="tolerance file (default "
                                                      "harness/validation/tolerances.json)")
    p.set_defaults(func=_main)


def _main(args) -> int:
    from harness.validation import validate as V

    if args.workers < 1:
        raise UsageError("--workers must be >= 1")
    overrides = V.parse_overrides(args.overrides)
    tol = V.load_tolerances(Path(args.tolerances)) if args.tolerances else None
    report = V.validate(Path(args.fmu), Path(args.reference_dir), cases=args.cases,
                        overrides=overrides, tolerances=tol, workers=args.workers)
    out = ensure_dir(Path(args.output_dir) if args.output_dir else V.default_output_dir())
    V.print_report(report)
    V.write_json(report, out / "validation.json")
    V.write_junit(report, out / "junit.xml")
    print(f"wrote {out / 'validation.json'} and {out / 'junit.xml'}")
    return 0 if report.passed else 1
