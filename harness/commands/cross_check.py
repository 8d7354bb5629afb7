"""``discbrake cross-check``: each build of the brake FMU in the FMI cross-check layout.

For the pythonfmu FMU and its native twin, writes
``fmus/2.0/cs/linux64/<tool>/<tool version>/DiscBrake7DOF/`` (tool ``discbrake`` for the
pythonfmu build, ``discbrake-native`` for the twin) holding the FMU, its own results on one
committed reference case (``DiscBrake7DOF_ref.csv``), the case's ``_in.csv`` if it has
inputs, ``_ref.opt`` and a ReadMe, then checks the folder with fmpy's cross-check validation
(``fmpy.cross_check.validate_vendor_repo``). Exit 1 if it finds a problem.
"""
from __future__ import annotations

import math
import shutil
from pathlib import Path

from harness import options
from harness.presentation.staging import final_path
from harness.errors import UsageError

MODEL = "DiscBrake7DOF"
DEFAULT_CASE = "paper_150rpm_1000N"
MAX_CSV_BYTES = 900_000  # the cross-check rules allow 1 MB per file but the FMU


def register(sub):
    p = sub.add_parser("cross-check", help="each build (pythonfmu, native twin) in the FMI "
                                           "cross-check layout, checked by fmpy's validate_vendor_repo",
                       description=__doc__.split("\n\n")[0],
                       parents=[options.COMMON, options.OUTPUT, options.FMU])
    p.add_argument("--case", default=DEFAULT_CASE,
                   help=f"the committed reference case each build runs (default {DEFAULT_CASE})")
    p.add_argument("--native-fmu", metavar="PATH", default=None,
                   help="the native twin (default: artifacts/DiscBrake7DOF-native.fmu, built first if "
                        "missing or stale; left out, with the reason, where there is no C compiler)")
    p.add_argument("--no-native", action="store_true", help="the pythonfmu build only")
    p.set_defaults(func=_main)


def _readme(tool: str, fmu: Path, case, signals, sampled: str) -> str:
    rec = case.record
    what = ("the pythonfmu 0.7.0 build (needs a Python 3 in the host process; see docs/hosting.md)"
            if tool == "discbrake" else "the native C twin (FMI 2.0 CS, no Python needed)")
    return (f"# {MODEL} ({tool})\n\n"
            f"7-DOF fixed-caliper disc-brake vibration model with Stribeck friction and stick-slip "
            f"(Hu & Liu 2017, doi 10.1155/2017/6023809), {what}.\n\n"
            f"Experiment: reference case `{case.name}` of the discbrake project: {rec['description']}\n"
            f"{MODEL}_ref.csv holds this FMU's own results ({', '.join(signals)}) from "
            f"{rec.get('start_time', 0.0):g} s to {rec['stop_time']:g} s at a communication step of "
            f"{rec['step_size']:g} s, recorded at {sampled} (the rules' 1 MB limit); start values: "
            + ", ".join(f"{k} = {v!r}" for k, v in rec["start_values"].items()) + ".\n")


def _main(args) -> int:
    import discbrake7dof
    from fmpy.cross_check.validate_vendor_repo import validate_repo

    from harness.paths import REFERENCE_DIR
    from harness.simulation import native_build
    from harness.simulation.fmu import FMURunner
    from harness.validation import reference_set

    names = reference_set.list_cases(REFERENCE_DIR)
    if args.case not in names:
        raise UsageError(f"--case {args.case}: no such reference case (one of {', '.join(names)})")
    case = reference_set.load_case(REFERENCE_DIR / args.case)
    builds = [("discbrake", options.fmu_path(args))]
    if not args.no_native:
        if args.native_fmu:
            from harness.simulation.fmu import check_is_fmu

            twin = check_is_fmu(Path(args.native_fmu), "--native-fmu")
            builds.append(("discbrake-native", twin))
        elif native_build.unavailable_reason():
            print(f"native twin left out: {native_build.unavailable_reason()}")
        else:
            builds.append(("discbrake-native", native_build.ensure_native()))
    out = options.output_dir(args, "cross-check")
    rec = case.record
    signals = list(rec["signals"])
    for tool, fmu in builds:
        folder = out / "fmus" / "2.0" / "cs" / "linux64" / tool / discbrake7dof.__version__ / MODEL
        if folder.exists():
            shutil.rmtree(folder)
        folder.mkdir(parents=True)
        shutil.copy(fmu, folder / f"{MODEL}.fmu")
        with FMURunner(fmu) as runner:
            res = runner.run(dict(rec["start_values"]), stop_time=rec["stop_time"],
                             output_interval=rec["step_size"], input_signals=case.inputs,
                             outputs=signals, start_time=rec.get("start_time", 0.0))
        csv = folder / f"{MODEL}_ref.csv"
        columns = {"time": res["time"], **{n: res[n] for n in signals}}
        reference_set.write_cross_check_csv(csv, columns)
        every = math.ceil(csv.stat().st_size / MAX_CSV_BYTES)
        if every > 1:  # the rules' 1 MB limit: every k-th communication point
            reference_set.write_cross_check_csv(csv, {n: v[::every] for n, v in columns.items()})
        sampled = f"every {every}th communication point" if every > 1 else "every communication point"
        shutil.copy(case.folder / reference_set.OPT, folder / f"{MODEL}_ref.opt")
        if case.inputs is not None:
            shutil.copy(case.folder / reference_set.IN_CSV, folder / f"{MODEL}_in.csv")
        (folder / "ReadMe.md").write_text(_readme(tool, fmu, case, signals, sampled))
        print(f"{tool:17s} -> {final_path(folder)}")
    n_fmus, _, problems = validate_repo(str(out))
    for problem in problems:
        print(f"problem: {problem}")
    ok = not problems and n_fmus == len(builds)
    print(f"fmpy cross-check validation: {n_fmus} FMU folder(s), "
          + ("no problems" if ok else f"{len(problems)} problem(s)"))
    return 0 if ok else 1
