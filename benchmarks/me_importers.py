"""The twin's Model Exchange interface in two importers that are not fmpy, against fmpy's ME.

For each FMU (the native twin, FMI 2.0 and/or 3.0: ``build_fmu.py --native [--fmi-version 3]``)
and each of the paper's three cases (150 rpm / 500 N stable, 150 rpm / 1000 N and 15 rpm /
500 N stick-slip; from rest, 3 s, 1 ms output grid), the case runs

* in fmi4c (robbr48/fmi4c: benchmarks/fmi4c_me_driver.c compiled against its library; fixed-step
  RK4, state events located by bisection), FMI 2.0 and 3.0;
* in OMSimulator (its Lua scripting, a strongly coupled system with its own CVODE), FMI 2.0 only;

each in an empty environment (``env -i``: subprocess env={}), and in fmpy's ME (CVode at
harness.simulation.fmu.ME_RELATIVE_TOLERANCE), with the start values of
OperatingPoint.of(F, rpm, parameters=<the FMU's brake>).start_values(from_equilibrium=False).
Printed per run: nrmse = RMS(other - fmpy) / RMS(fmpy) per output (the measure of
``discbrake validate``) over the whole 3 s ("all") and over validate's window of the case
("val": the whole run for the decaying case, 0-0.5 s for the stick-slip ones), the events of
both, the wall time of the other importer; and the worst nrmse of each (the other importer and
fmpy) against the reference set's trace of the case (scipy DOP853 at rtol 1e-10). Exit 1 if
an nrmse over validate's window exceeds validate's tolerance (tolerances.json: nrmse.max) or
the events differ by more than --max-event-difference.

    .venv/bin/python benchmarks/me_importers.py --fmi4c /path/to/fmi4c \\
        --omsimulator /path/to/OMSimulator --fmu twin2.fmu twin3.fmu [--json out.json]

--fmi4c: a built fmi4c tree (include/, 3rdparty/, build/libfmi4c.so); --omsimulator: the
OMSimulator binary. Either may be left out (that importer is then not run). The versions
tested: docs/hosting.md, "Model Exchange in OMSimulator and fmi4c". Cost: ~1 s per fmi4c run,
~0.5 s per OMSimulator run, ~3-8 s per fmpy run (once per FMU and case).
"""
from __future__ import annotations

import argparse
import json
import os
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from harness.errors import UsageError  # noqa: E402
from harness.simulation import importers  # noqa: E402

#: (reference case name, F [N], rpm): the paper's three cases
CASES = (("paper_150rpm_500N", 500.0, 150.0), ("paper_150rpm_1000N", 1000.0, 150.0),
         ("paper_15rpm_500N", 500.0, 15.0))


def start_values(fmu, F: float, rpm: float) -> dict:
    from harness.operating_point import OperatingPoint
    from harness.simulation.fmu import fmu_brake

    return OperatingPoint.of(F=F, rpm=rpm, parameters=fmu_brake(fmu)).start_values(from_equilibrium=False)


def validation_window(case_name: str) -> tuple[float, float]:
    """validate's nrmse window of the reference case: the whole run if decaying, else 'early'."""
    from harness.validation import reference_set

    case = reference_set.CASES_BY_NAME[case_name]
    return (0.0, case.stop_time) if case.kind == "decaying" else tuple(case.early_window)


def reference_trace(case_name: str):
    """The reference set's trace of the case (scipy DOP853, rtol 1e-10, located stick/slip
    events: harness.validation.reference_set), as a result table, or None if it is not there."""
    import numpy as np

    from harness.paths import REFERENCE_DIR
    from harness.validation import reference_set

    path = Path(REFERENCE_DIR) / case_name / reference_set.REF_CSV
    if not path.is_file():
        return None
    ref = np.genfromtxt(path, delimiter=",", names=True)
    return importers._table(ref["time"], {k: ref[k] for k in importers.ME_SIGNALS
                                          if k in ref.dtype.names})


def compare_case(fmu, importer: str, case: tuple, run, stop_time: float, output_interval: float,
                 fmpy_runs: dict) -> dict:
    """Run one case in `importer` (run(fmu, start, stop_time, output_interval) -> (table, stats))
    and in fmpy's ME (cached in fmpy_runs); the row of the comparison."""
    name, F, rpm = case
    sv = start_values(fmu, F, rpm)
    key = (str(fmu), name, stop_time, output_interval)
    if key not in fmpy_runs:
        fmpy_runs[key] = importers.run_fmpy_me(fmu, sv, stop_time, output_interval)
    ref, ref_events = fmpy_runs[key]
    t0 = time.perf_counter()
    res, stats = run(fmu, sv, stop_time, output_interval)
    wall = time.perf_counter() - t0
    window = validation_window(name)
    trace = reference_trace(name)
    # each against the reference trace, on its samples (a multiple of the output grid)
    vs_ref = {}
    if trace is not None and len(trace) == len(res):
        try:
            vs_ref = {importer: max(importers.me_nrmse(res, trace).values()),
                      "fmpy": max(importers.me_nrmse(ref, trace).values())}
        except UsageError:  # another grid than the trace's
            pass
    return {"fmu": str(fmu), "fmi": importers.fmi_version(fmu), "importer": importer, "case": name,
            "nrmse_all": importers.me_nrmse(res, ref),
            "nrmse_validate": importers.me_nrmse(res, ref, window), "window": list(window),
            "events": stats.get("events"), "fmpy_events": ref_events, "stats": stats,
            "wall_s": wall, "worst_nrmse_vs_reference": vs_ref}


def main(argv=None) -> int:
    from harness.validation.validate import load_tolerances

    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--fmi4c", help="a built fmi4c tree (include/, build/libfmi4c.so)")
    ap.add_argument("--omsimulator", help="the OMSimulator binary (v2.1.3)")
    ap.add_argument("--fmu", nargs="+", required=True, help="native twin FMU(s), FMI 2.0 and/or 3.0")
    ap.add_argument("--cases", default=",".join(c[0] for c in CASES),
                    help="comma-separated subset of the paper's three cases")
    ap.add_argument("--stop-time", type=float, default=3.0)
    ap.add_argument("--output-interval", type=float, default=1e-3)
    ap.add_argument("--fmi4c-step", type=float, default=1e-5, help="the fmi4c driver's RK4 step [s]")
    ap.add_argument("--oms-max-step", type=float, default=None,
                    help="OMSimulator's SC step [s] (default the output interval: its result rows "
                         "are then the grid; a smaller one is interpolated onto it)")
    ap.add_argument("--max-event-difference", type=int, default=2)
    ap.add_argument("--json", help="write the rows here")
    args = ap.parse_args(argv)
    if not (args.fmi4c or args.omsimulator):
        ap.error("give --fmi4c and/or --omsimulator")
    by_name = {c[0]: c for c in CASES}
    unknown = [c for c in args.cases.split(",") if c not in by_name]
    if unknown:
        ap.error(f"unknown case(s) {', '.join(unknown)}; the cases: {', '.join(by_name)}")
    cases = [by_name[c] for c in args.cases.split(",")]
    limit = load_tolerances()["nrmse"]["max"]
    tmp = Path(tempfile.mkdtemp(prefix="me_importers_"))
    runners = []
    if args.fmi4c:
        driver = importers.compile_fmi4c_driver(args.fmi4c, tmp / "fmi4c_me_driver")

        def fmi4c(fmu, sv, T, dt):
            return importers.run_fmi4c_me(fmu, sv, T, dt, driver, step=args.fmi4c_step)
        runners.append(("fmi4c", fmi4c, (2, 3)))
    if args.omsimulator:
        def oms(fmu, sv, T, dt):
            return importers.run_omsimulator_me(fmu, sv, T, dt, args.omsimulator,
                                                max_step=args.oms_max_step)
        runners.append(("OMSimulator", oms, (2,)))
    print(f"load average {os.getloadavg()[0]:.2f} at start; nrmse limit (validate) {limit:g}")
    rows, fmpy_runs, failed = [], {}, False
    for fmu in args.fmu:
        version = importers.fmi_version(fmu)
        for importer, run, versions in runners:
            if version not in versions:
                print(f"{importer}: skips {fmu} (FMI {version}.0 ME not imported)")
                continue
            for case in cases:
                row = compare_case(fmu, importer, case, run, args.stop_time, args.output_interval,
                                   fmpy_runs)
                rows.append(row)
                worst_all = max(row["nrmse_all"].values())
                worst_val = max(row["nrmse_validate"].values())
                ok = worst_val <= limit and (row["events"] is None or abs(
                    row["events"] - row["fmpy_events"]) <= args.max_event_difference)
                failed |= not ok
                print(f"{importer:11s} FMI {version}.0 {case[0]:19s} events {row['events']} "
                      f"(fmpy {row['fmpy_events']}) nrmse worst all {worst_all:.2e} val "
                      f"{worst_val:.2e} {'ok' if ok else 'FAIL'}  {row['wall_s']:.1f} s  {row['stats']}")
                print("    all: " + "  ".join(f"{k} {v:.1e}" for k, v in row["nrmse_all"].items()))
                if row["worst_nrmse_vs_reference"]:
                    print("    vs the reference trace (worst, all): " + "  ".join(
                        f"{k} {v:.1e}" for k, v in row["worst_nrmse_vs_reference"].items()))
    if args.json:
        Path(args.json).write_text(json.dumps(rows, indent=1))
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
