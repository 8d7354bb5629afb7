"""``discbrake validate [PATH.fmu]``: judge a build of the FMU against the reference set.

Exit 0 when every check passes, 1 when any fails, 2 on unusable input.
"""
from __future__ import annotations

import argparse
import json
from pathlib import Path

from harness import options
from harness.presentation.staging import final_path
from harness.paths import REFERENCE_DIR, ensure_dir
from harness.errors import UsageError


class _FmuPositional(argparse.Action):
    """PATH.fmu: kept, and stored as --fmu too when that is not given (so that the brake the
    command line resolves, and prints first, is that build's; a different --fmu is refused)."""

    def __call__(self, parser, namespace, values, option_string=None):
        setattr(namespace, self.dest, values)
        if values is not None and getattr(namespace, "fmu", None) is None:
            namespace.fmu = values


def register(sub):
    p = sub.add_parser("validate", help="run an FMU build against the committed reference traces "
                                        "(exit 0 pass, 1 fail, 2 unusable input)",
                       description=__doc__.split("\n\n")[0],
                       parents=[options.COMMON, options.OUTPUT, options.FMU, options.INTERFACE,
                                options.PARAMETERS])
    p.add_argument("fmu_positional", nargs="?", default=None, metavar="PATH.fmu",
                   action=_FmuPositional,
                   help="FMU to validate (same as --fmu; default: the default build)")
    p.add_argument("--reference-dir", default=None,
                   help="reference set, one folder per case (default: the committed set, "
                        "artifacts/reference)")
    p.add_argument("--cases", nargs="+", metavar="CASE", help="validate only these cases")
    p.add_argument("--workers", type=options.positive_int("--workers"), default=2,
                   help="FMU worker processes (default 2)")
    p.add_argument("--tolerances", default=None, help="tolerance file (default "
                                                      "harness/validation/tolerances.json)")
    p.epilog = ("--set NAME=VALUE (and --parameters) change the brake every case runs: a "
                "perturbed model must be rejected (exit 1). A case's own parameters (its "
                "case.json) run as the case defines them, over the brake, on every route (a "
                "baked build, --parameters, --set): the console and validation.json name any "
                "of the brake's values a case replaced.")
    p.set_defaults(func=_main, settings_apply=options.settings_by_interface(options.MAX_STEP_ONLY))


def stale_results(argv: list[str]) -> list[Path]:
    """The verdict files a run with these (unparseable) arguments would have replaced: in the
    folder argparse reads from them (abbreviations such as --output-d included), none when
    that folder is not certain; the folder's manifest too when validate wrote it."""
    out = _output_folder(argv)
    return [] if out is None else own_results(out)


def own_results(folder: Path) -> list[Path]:
    """What a validate run that gives no verdict removes from its result folder: the verdict
    files (CI must never read an earlier run's pass), and the manifest when it is validate's
    (without its verdict that folder is no whole result any more). Another verb's manifest
    stays: its folder is still whole."""
    from harness.validation.validate import VERDICT_FILES
    from harness.presentation.staging import MANIFEST

    folder = Path(folder)
    return [folder / name for name in VERDICT_FILES] + \
        ([folder / MANIFEST] if _written_by_validate(folder) else [])


def _written_by_validate(folder: Path) -> bool:
    """Whether folder's manifest (harness.presentation.staging) says validate wrote it."""
    from harness.presentation.staging import MANIFEST

    try:
        data = json.loads((folder / MANIFEST).read_text())
    except (OSError, ValueError):
        return False
    return isinstance(data, dict) and data.get("written_by") == "discbrake validate"


def _output_folder(argv: list[str]) -> Path | None:
    """The result folder argparse reads from validate's arguments argv (the default
    artifacts/validation without --output-dir); None when it is not certain."""
    import contextlib
    import io

    from harness import paths

    parser = _parser()
    try:  # its own parser: abbreviations, '=' and unknown options read as the command line does
        with contextlib.redirect_stderr(io.StringIO()), contextlib.redirect_stdout(io.StringIO()):
            args, _ = parser.parse_known_args(
                options.join_negative_values(list(argv), options.value_options(parser)))
    except SystemExit:  # another of its arguments is unusable: read --output-dir alone
        return _certain_output_folder(argv)
    return Path(args.output_dir) if args.output_dir else paths.ARTIFACTS / "validation"


def _parser() -> argparse.ArgumentParser:
    """validate's own sub-parser, on its own."""
    sub = argparse.ArgumentParser(prog="discbrake", add_help=False).add_subparsers()
    register(sub)
    return sub.choices["validate"]


def _certain_output_folder(argv: list[str]) -> Path | None:
    """The folder an argv that argparse refuses names for certain: the last --output-dir DIR
    (or --output-dir=DIR), the default without any; None when an abbreviation of
    --output-dir (--output-d, --out=...) or an empty or missing value leaves it open."""
    from harness import paths

    out = paths.ARTIFACTS / "validation"
    for i, tok in enumerate(argv):
        if tok == "--":
            break
        name, eq, value = tok.partition("=")
        if name == "--output-dir":
            if not eq:
                value = argv[i + 1] if i + 1 < len(argv) else ""
            if not value.strip():
                return None
            out = Path(value)
        elif len(name) > 2 and "--output-dir".startswith(name):
            return None
    return out


def _fmu(args) -> Path:
    """The FMU to validate: PATH.fmu or --fmu (not both; an explicit one must exist)."""
    if args.fmu_positional and args.fmu and args.fmu_positional != args.fmu:
        raise UsageError("give the FMU once: as PATH.fmu or as --fmu")
    args.fmu = args.fmu or args.fmu_positional
    return options.interface_fmu_path(args)


def _import_the_judge_meanwhile() -> None:
    """Import what judging the cases takes (fmpy's validate_signal: scipy.ndimage and
    scipy.interpolate, about half a second) in a thread while the worker processes run the
    FMU: this process only waits for them then (issue 25). The workers are spawned, not
    forked, so a thread here is safe; an import that fails here fails again, with its
    reason, where the judge needs it."""
    import threading

    def load():
        try:
            import fmpy.util  # noqa: F401
            import scipy.interpolate  # noqa: F401
            import scipy.ndimage  # noqa: F401
        except Exception:  # noqa: BLE001 - said again by the import that needs it
            pass

    threading.Thread(target=load, name="judge-imports", daemon=True).start()


def _main(args) -> int:
    from harness.presentation.results import remove_stale
    from harness.validation import validate as V

    # first of all: an earlier run's verdict must not outlive a run that gives none
    # (unusable input, a crash, an interrupt); nothing is created before the FMU is known
    final = options.result_path(args, "validation")
    if final.is_dir():
        remove_stale(own_results(final))
    overrides = options.overrides(args)
    args.fmu = str(_fmu(args))
    out = options.output_dir(args, "validation")
    args.reference_dir = args.reference_dir or str(REFERENCE_DIR)
    tol = V.load_tolerances(Path(args.tolerances)) if args.tolerances else None
    _import_the_judge_meanwhile()
    from harness.simulation.fmu import fmu_brake

    # the brake the build carries: the report names where it differs from the references'
    report = V.validate(Path(args.fmu), Path(args.reference_dir), cases=args.cases,
                        overrides=overrides, tolerances=tol, workers=args.workers,
                        interface=args.interface, brake=fmu_brake(args.fmu))
    ensure_dir(out)
    V.print_report(report)
    V.write_json(report, out / "validation.json")
    V.write_junit(report, out / "junit.xml")
    print(f"wrote {final_path(out / 'validation.json')} and {final_path(out / 'junit.xml')}")
    return 0 if report.passed else 1
