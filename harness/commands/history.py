"""``discbrake history``: time histories and phase plots of the FMU (paper Figures 4-9).

Without an operating point it runs the paper's three cases. Output per case under
artifacts/history/<case>/: result.csv (fmpy), accelerations.png, phase.png, summary.json.
"""
from __future__ import annotations

import time
from pathlib import Path

from harness.errors import UsageError
from harness.paths import DEFAULT_FMU


def register(sub):
    p = sub.add_parser("history", help="time histories, phase plots and spectra through the FMU "
                                       "(default: the paper's three cases)")
    p.add_argument("--fmu", default=str(DEFAULT_FMU), help="FMU to run (built if it is the "
                                                          "default path and missing)")
    g = p.add_mutually_exclusive_group()
    g.add_argument("--force", type=float, metavar="N", help="clamp force on each lining [N]")
    g.add_argument("--pressure", type=float, metavar="MPa", help="brake line pressure [MPa]")
    g.add_argument("--inputs", metavar="CSV", help="time-varying inputs: CSV with columns time, "
                                                   "brake_pressure [Pa], disc_speed [rad/s]")
    p.add_argument("--rpm", type=float, help="disc speed [rpm] (with --force or --pressure)")
    p.add_argument("--stop-time", type=float, default=None,
                   help="end of the run [s] (default 3, or the last time of --inputs)")
    p.add_argument("--output-interval", type=float, default=1e-4,
                   help="communication step [s] (default 1e-4)")
    p.add_argument("--from-equilibrium", action="store_true",
                   help="start at the sliding equilibrium of eq. 9 instead of at rest")
    p.add_argument("--set", dest="overrides", action="append", metavar="NAME=VALUE",
                   help="parameter start value (repeatable), e.g. --set k2=787500")
    p.add_argument("--name", help="case folder name (default from the operating point)")
    p.add_argument("--output-dir", default=None, help="root folder (default artifacts/history)")
    p.set_defaults(func=_main)


def _main(args) -> int:
    from harness.analysis import history as H
    from harness.simulation.build import ensure_fmu
    from harness.simulation.fmu import FMURunner
    from harness.validation.validate import parse_overrides

    params = parse_overrides(args.overrides)
    if args.rpm is not None and args.force is None and args.pressure is None:
        raise UsageError("--rpm needs --force or --pressure")
    if args.inputs:
        if args.rpm is not None:
            raise UsageError("--rpm cannot be combined with --inputs (the CSV gives disc_speed)")
        cases = [H.inputs_case(Path(args.inputs), args.stop_time, args.output_interval,
                               args.from_equilibrium, params, args.name)]
    elif args.force is not None or args.pressure is not None:
        cases = [H.operating_point_case(args.force, args.pressure, args.rpm,
                                        args.stop_time or 3.0, args.output_interval,
                                        args.from_equilibrium, params, args.name)]
    else:
        if args.from_equilibrium or params or args.name:
            raise UsageError("--from-equilibrium, --set and --name need an operating point "
                             "(--force/--pressure and --rpm) or --inputs")
        cases = H.paper_cases(args.output_interval, args.stop_time)
    fmu = Path(args.fmu)
    if fmu == DEFAULT_FMU:
        ensure_fmu(fmu)
    elif not fmu.is_file():
        raise FileNotFoundError(f"no FMU at {fmu}")
    root = Path(args.output_dir) if args.output_dir else H.HISTORY_DIR
    with FMURunner(fmu) as runner:
        for case in cases:
            t0 = time.perf_counter()
            res = H.run_history(runner, case)
            files = H.write_history(case, res, root / case.name)
            s = H.summarize(case, res)["signals"]["y1"]
            print(f"{case.name}: {case.title}; RMS y1'' over the final window "
                  f"{s['rms_accel_final']:.4g} m/s2 at {s['dominant_frequency_Hz']:.2f} Hz "
                  f"({time.perf_counter() - t0:.1f} s) -> {files['csv'].parent}")
    return 0
