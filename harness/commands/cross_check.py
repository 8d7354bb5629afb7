"""``discbrake cross-check``: each build of the brake FMU in the FMI cross-check layout.

For the pythonfmu FMU and its native twin, writes
``fmus/<FMI version>/cs/<platform>/<tool>/<tool version>/DiscBrake7DOF/`` (tool ``discbrake``
for the pythonfmu build, ``discbrake-native`` for the twin, read from the FMU; platform
``linux64`` for FMI 2.0, ``x86_64-linux`` for FMI 3.0) holding the FMU, its own results on one
committed reference case (``DiscBrake7DOF_ref.csv``), the case's ``_in.csv`` if it has
inputs, ``_ref.opt`` and a ReadMe, then checks the folder with fmpy's cross-check validation
(``fmpy.cross_check.validate_vendor_repo``; FMI 3.0 folders, which its validate_repo counts
but skips, with its validate_test_fmu). Exit 1 if it finds a problem.

The ReadMe names the brake the build carries (the paper's, or the parameters that differ and
where they came from) and describes the run on that brake: the clamp force the case's
pressure gives on its piston, and what the run showed (decays, grows, limit cycle, measured
from it). Builds whose modelDescriptions start from different brakes or settings are not one
model: exit 2 before anything is written.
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
    p.add_argument("--native-fmu", metavar="PATH", default=None, type=options.given_path("--native-fmu"),
                   help="the native twin (default: artifacts/DiscBrake7DOF-native.fmu, built first if "
                        "missing or stale; left out, with the reason, where there is no C compiler)")
    p.add_argument("--no-native", action="store_true", help="the pythonfmu build only")
    p.set_defaults(func=_main)


#: the binaries/ platform of each FMI version's layout (FMI 3.0 names platforms by tuple)
PLATFORM = {"2.0": "linux64", "3.0": "x86_64-linux"}


def _build_of(fmu: Path) -> tuple[str, str]:
    """(tool, FMI version) of a brake FMU: tool ``discbrake`` for the pythonfmu build,
    ``discbrake-native`` for the native twin (either FMI version), read from the FMU itself."""
    import zipfile

    from fmpy import read_model_description

    version = "3.0" if read_model_description(str(fmu)).fmiVersion.startswith("3") else "2.0"
    with zipfile.ZipFile(fmu) as z:
        pythonfmu = f"resources/{MODEL}.py" in z.namelist()
    return ("discbrake" if pythonfmu else "discbrake-native"), version


def _starts(fmu: Path) -> dict:
    """{name: start} of the FMU's parameters (the brake and the settings), as numbers."""
    from fmpy import read_model_description

    out = {}
    for v in read_model_description(str(fmu)).modelVariables:
        if v.causality == "parameter" and v.start is not None:
            text = str(v.start).strip().lower()
            out[v.name] = {"true": 1.0, "false": 0.0}.get(text) if text in ("true", "false") \
                else float(text)
    return out


def _differences(a: dict, b: dict) -> list[str]:
    """Names whose start values differ between two builds (or that one of them lacks)."""
    return [n for n in sorted(set(a) | set(b))
            if n not in a or n not in b or not math.isclose(a[n], b[n], rel_tol=1e-12, abs_tol=0.0)]


def check_same_brake(builds) -> None:
    """UsageError unless every build carries the same brake and settings (the start values of
    their modelDescriptions): builds of two brakes are not one model to cross-check."""
    from harness.building.description import baked_source

    (tool0, fmu0), rest = builds[0], builds[1:]
    s0 = _starts(fmu0)
    for tool, fmu in rest:
        s = _starts(fmu)
        diff = _differences(s0, s)
        if not diff:
            continue
        shown = ", ".join(f"{n} = {s0.get(n, 'absent')!s} in {fmu0.name} but "
                          f"{s.get(n, 'absent')!s} in {fmu.name}" for n in diff[:6])
        more = f" and {len(diff) - 6} more" if len(diff) > 6 else ""
        baked = baked_source(fmu0) or baked_source(fmu)
        hint = (f"build the twin with the same parameter set (build_fmu.py --native --parameters "
                f"{baked} --output ...) and give it as --native-fmu, or use --no-native"
                if baked else "give builds of one brake, or use --no-native")
        raise UsageError(f"{fmu0} ({tool0}) and {fmu} ({tool}) carry different brakes, so they "
                         f"are not builds of one model: {shown}{more}; {hint}")


def brake_words(p, source: str | None, case_parameters: dict) -> str:
    """Whose brake a run is, in one sentence: the paper's, or which parameters differ (with
    their units) and where they came from."""
    from dataclasses import fields

    from discbrake7dof import interface
    from discbrake7dof.physics import DEFAULT as PAPER

    changed = [f.name for f in fields(p) if getattr(p, f.name) != getattr(PAPER, f.name)]
    if not changed:
        return "the paper's (Hu & Liu 2017, Table 1)"
    where = []
    if source:
        where.append(f"the parameter set {source} baked into this build")
    if case_parameters:
        where.append("the reference case's start values (" + ", ".join(sorted(case_parameters)) + ")")
    parts = []
    for n in changed:
        unit = interface.PARAMETERS[n][0]
        unit = "" if unit == "1" else f" {unit}"
        parts.append(f"{n} = {getattr(p, n):.6g}{unit} (paper: {getattr(PAPER, n):.6g}{unit})")
    return (f"not the paper's: {len(changed)} parameter(s) differ, from {' and '.join(where)}: "
            + ", ".join(parts))


def run_words(res, p, rec, inputs) -> str:
    """What the run shows, measured from it: the inputs as force [N] and speed [rpm] on this
    brake, then decays / grows / limit cycle (harness.analysis.verdict on a_y1 and the stick
    flags) with the frequency of the last 0.5 s."""
    import numpy as np

    from discbrake7dof.physics import RPM
    from harness.analysis import metrics, verdict as V

    sv = rec["start_values"]
    start = "at the equilibrium" if sv.get("start_at_equilibrium") else "from rest"
    if inputs is None:
        F = float(sv["brake_pressure"]) * p.A_piston
        rpm = float(sv["disc_speed"]) / RPM
        point = (f"clamp force F = {F:.4g} N (brake_pressure {float(sv['brake_pressure']) / 1e6:.4g} "
                 f"MPa on A_piston = {p.A_piston:.4g} m2), {rpm:.4g} rpm, {start}")
    else:
        P = np.asarray(inputs["brake_pressure"], dtype=float)
        W = np.asarray(inputs["disc_speed"], dtype=float) / RPM

        def span(x, fmt):
            return fmt(x.min()) if x.min() == x.max() else f"{fmt(x.min())} to {fmt(x.max())}"
        point = (f"clamp force {span(P * p.A_piston, lambda x: f'{x:.4g}')} N (brake_pressure "
                 f"{span(P / 1e6, lambda x: f'{x:.4g}')} MPa on A_piston = {p.A_piston:.4g} m2), "
                 f"{span(W, lambda x: f'{x:.4g}')} rpm ({MODEL}_in.csv), {start}")
    t = np.asarray(res["time"], dtype=float)
    a = np.asarray(res["a_y1"], dtype=float)
    t0 = float(rec.get("start_time", 0.0))
    if t[-1] - t0 <= V.MIN_RUN:
        return point + ": too short a run to say whether the vibration grows"
    if inputs is not None:  # varying inputs: how the envelope went, not a from-rest verdict
        centres, env = metrics.envelope(t, a, V.ENVELOPE_WINDOW)
        k = int(np.argmax(env))
        near = np.abs(t - centres[k]) <= 0.25
        f = metrics.dominant_frequency(t[near], a[near])
        return (f"{point}: the RMS envelope of a_y1 goes from {env[0]:.3g} m/s2 (first "
                f"{V.ENVELOPE_WINDOW:g} s) to {env[-1]:.3g} m/s2 (last {V.ENVELOPE_WINDOW:g} s), "
                f"largest {env[k]:.3g} m/s2 at t = {centres[k]:.3g} s, near {f:.0f} Hz there "
                "(measured from this FMU's run)")
    stuck = np.maximum(np.asarray(res["stuck1"]), np.asarray(res["stuck2"]))
    v = V.time_domain_verdict(t, a, stuck, fit_start=t0 + V.FIT_START)
    late = t >= t[-1] - V.LATE_WINDOW
    f = metrics.dominant_frequency(t[late], a[late])
    rms = metrics.rms(a[late])
    said = {"limit cycle": f"the y-vibration grows into a stick-slip limit cycle near {f:.0f} Hz "
                           f"(a lining sticks in {100 * v.stick_fraction:.2g} % of the last "
                           f"{V.LATE_WINDOW:g} s)",
            "growing": f"the y-vibration grows (near {f:.0f} Hz)",
            "decaying": "the vibrations decay",
            "marginal": "the vibration neither grows nor decays markedly"}[v.verdict]
    return (f"{point}: {said}; a_y1 envelope rate {v.rate:+.3g} 1/s from t = {t0 + V.FIT_START:g} s, "
            f"RMS {rms:.3g} m/s2 over the last {V.LATE_WINDOW:g} s (measured from this FMU's run)")


def _readme(tool: str, version: str, case, signals, sampled: str, brake: str, ran: str,
            paper_case: bool) -> str:
    rec = case.record
    what = ("the pythonfmu 0.7.0 build (needs a Python 3 in the host process; see docs/hosting.md)"
            if tool == "discbrake" else f"the native C twin (FMI {version} CS, no Python needed)")
    if paper_case:
        experiment = (f"Experiment: reference case `{case.name}` of the discbrake project, on the "
                      f"brake the case is defined for: {rec['description']}\n")
    else:
        experiment = (f"Experiment: the inputs and start values of reference case `{case.name}` "
                      "of the discbrake project, run on this build's brake (the case's own "
                      "description is of the paper's brake and does not apply).\n")
    return (f"# {MODEL} ({tool})\n\n"
            f"7-DOF fixed-caliper disc-brake vibration model with Stribeck friction and stick-slip "
            f"(Hu & Liu 2017, doi 10.1155/2017/6023809), {what}.\n\n"
            f"Brake: {brake}.\n\n" + experiment +
            f"The run: {ran}.\n\n"
            f"{MODEL}_ref.csv holds this FMU's own results ({', '.join(signals)}) from "
            f"{rec.get('start_time', 0.0):g} s to {rec['stop_time']:g} s at a communication step of "
            f"{rec['step_size']:g} s, recorded at {sampled} (the rules' 1 MB limit); start values: "
            + ", ".join(f"{k} = {v!r}" for k, v in rec["start_values"].items()) + ".\n")


def _main(args) -> int:
    import discbrake7dof
    from fmpy.cross_check.validate_vendor_repo import validate_repo, validate_test_fmu

    from discbrake7dof.physics import DEFAULT as PAPER
    from harness.operating_point import split_overrides
    from harness.paths import REFERENCE_DIR
    from harness.building import native_build
    from harness.building.description import baked_source
    from harness.simulation.fmu import FMURunner, fmu_brake
    from harness.validation import reference_set

    names = reference_set.list_cases(REFERENCE_DIR)
    if args.case not in names:
        raise UsageError(f"--case {args.case}: no such reference case (one of {', '.join(names)})")
    case = reference_set.load_case(REFERENCE_DIR / args.case)
    options.result_path(args, "cross-check")  # an output that cannot be written: before any build
    builds = [options.fmu_path(args)]
    # the brake the builds carry (check_same_brake: one for all), recorded and said first
    from harness.brake import of_build

    args._brake_object = of_build(builds[0])
    print(args._brake_object.headline(), flush=True)
    if not args.no_native:
        if args.native_fmu:
            from harness.simulation.fmu import check_is_fmu

            builds.append(check_is_fmu(Path(args.native_fmu), "--native-fmu"))
        elif native_build.unavailable_reason():
            print(f"native twin left out: {native_build.unavailable_reason()}")
        else:
            builds.append(native_build.ensure_native())
        if len(builds) > 1:
            options.record_fmu(args, builds[1])
    builds = [(*_build_of(fmu), fmu) for fmu in builds]
    seen = {}
    for tool, version, fmu in builds:
        if (tool, version) in seen:
            raise UsageError(f"{seen[tool, version]} and {fmu} are both {tool} FMI {version} builds: "
                             "the layout has one folder for each (give one of them, e.g. --no-native)")
        seen[tool, version] = fmu
    check_same_brake([(tool, fmu) for tool, _, fmu in builds])
    out = options.output_dir(args, "cross-check")
    rec = case.record
    signals = list(rec["signals"])
    case_parameters, _ = split_overrides({k: v for k, v in rec["start_values"].items()
                                          if k not in ("brake_pressure", "disc_speed")})
    extra = [n for n in ("a_y1", "stuck1", "stuck2") if n not in signals]
    own_checks = []  # fmpy's validate_repo counts FMI 3.0 folders but checks only 1.0 and 2.0
    for tool, version, fmu in builds:
        folder = out / "fmus" / version / "cs" / PLATFORM[version] / tool / discbrake7dof.__version__ / MODEL
        if folder.exists():
            shutil.rmtree(folder)
        folder.mkdir(parents=True)
        shutil.copy(fmu, folder / f"{MODEL}.fmu")
        with FMURunner(fmu) as runner:
            res = runner.run(dict(rec["start_values"]), stop_time=rec["stop_time"],
                             output_interval=rec["step_size"], input_signals=case.inputs,
                             outputs=signals + extra, start_time=rec.get("start_time", 0.0))
        p = fmu_brake(fmu).with_values(**case_parameters)
        brake = brake_words(p, baked_source(fmu), case_parameters)
        ran = run_words(res, p, rec, case.inputs)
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
        paper_case = p == PAPER.with_values(**case_parameters)
        (folder / "ReadMe.md").write_text(_readme(tool, version, case, signals, sampled, brake, ran,
                                                  paper_case))
        print(f"{tool:17s} -> {final_path(folder)}")
        if fmu == builds[0][2]:  # one brake for every build (check_same_brake)
            print(f"{'':17s}    brake: {brake}")
        print(f"{'':17s}    ran: {ran}")
        if version not in ("1.0", "2.0"):
            own_checks.append(folder)
    n_fmus, _, problems = validate_repo(str(out))
    for folder in own_checks:
        problems += validate_test_fmu(str(folder))
    staging, final = str(out.absolute()), str(final_path(out.absolute()))
    for problem in problems:
        print(f"problem: {problem.replace(staging, final)}")
    ok = not problems and n_fmus == len(builds)
    checked = (f" (FMI 3.0 folders with fmpy's validate_test_fmu, which validate_repo skips)"
               if own_checks else "")
    print(f"fmpy cross-check validation: {n_fmus} FMU folder(s){checked}, "
          + ("no problems" if ok else f"{len(problems)} problem(s)"))
    return 0 if ok else 1
