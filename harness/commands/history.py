"""``discbrake history``: time histories, phase plots and spectra through the FMU (paper Figs. 4-9).

Without an operating point it runs the paper's three cases. Output per case under
artifacts/history/<case>/ (or --output-dir): result.csv (units in its header), accelerations.png,
phase.png, spectrum.png, summary.json.

    discbrake history                                     # the paper's three cases
    discbrake history --pressure 2 --speed-kmh 3          # MPa and km/h
    discbrake history --force 1000 --rpm 150 --set m2=0.45 --from-equilibrium
    discbrake history --inputs ramp.csv                   # columns time, brake_pressure[MPa], disc_speed[rpm]
"""
from __future__ import annotations

import time
from pathlib import Path

from harness import options
from harness.options import ALL_SETTINGS
from harness.presentation.staging import final_path
from harness.errors import UsageError


def register(sub):
    p = sub.add_parser("history", help="time histories, phase plots and spectra through the FMU "
                                       "(default: the paper's three cases)",
                       description=__doc__.split("\n\n")[0],
                       parents=[options.COMMON, options.OUTPUT, options.FMU, options.INTERFACE, options.PARAMETERS,
                                options.POINT, options.RADIUS, options.span(stop_time=None)])
    p.add_argument("--inputs", metavar="CSV", type=options.given_path("--inputs"),
                   help="time-varying inputs: a CSV with columns time, brake_pressure, "
                        "disc_speed; SI (Pa, rad/s) unless the header gives the unit, e.g. "
                        "brake_pressure[MPa], disc_speed[rpm]")
    p.add_argument("--from-equilibrium", action="store_true",
                   help="start at the sliding equilibrium of eq. 9 instead of at rest")
    p.add_argument("--name", help="case folder name (default from the operating point)")
    p.set_defaults(func=_main, settings_apply=options.settings_by_interface(ALL_SETTINGS))


def _main(args) -> int:
    from harness.analysis import history  # noqa: F401  (before the fork: the renderer has it)
    from harness.presentation.render import Renderer

    # the renderer first: its matplotlib import runs while this process runs the FMU
    with Renderer(preload=("harness.analysis.history",)) as renderer:
        return _history(args, renderer)


def _history(args, renderer) -> int:
    from harness.analysis import history as H
    from harness.simulation.fmu import FMURunner, check_size

    p = options.brake_parameters(args)
    settings = options.fmu_settings(args)
    if args.from_equilibrium:
        if settings.get("start_at_equilibrium") is False:
            raise UsageError("--from-equilibrium and start_at_equilibrium = false "
                             f"({options.brake(args).setting_sources['start_at_equilibrium']}) "
                             "contradict each other: give one")
        settings["start_at_equilibrium"] = True
    from_eq = settings.get("start_at_equilibrium")
    op = options.operating_point(args, required=False)
    if args.inputs:
        if op is not None or args.force is not None or args.pressure is not None \
                or args.rpm is not None or args.speed_kmh is not None:
            raise UsageError("--inputs gives the inputs: it cannot be combined with --force, "
                             "--pressure, --rpm or --speed-kmh")
        cases = [H.inputs_case(Path(args.inputs), p, args.stop_time, args.output_interval,
                               from_eq, settings, args.name)]
    elif op is not None:
        cases = [H.point_case(op, args.stop_time or 3.0, args.output_interval,
                              from_eq, args.name)]
    else:
        if args.name:
            raise UsageError("--name needs an operating point "
                             "(--force/--pressure and --rpm/--speed-kmh) or --inputs")
        cases = H.paper_cases(p, args.output_interval, args.stop_time, settings)
    for case in cases:  # refuse a run too large to hold before any of them starts
        check_size(case.stop_time, case.output_interval, len(H.CSV_OUTPUTS), args.max_rows)
    fmu = options.interface_fmu_path(args)
    root = options.output_dir(args, "history")
    with FMURunner(fmu, interface=args.interface) as runner:
        for case in cases:
            t0 = time.perf_counter()
            hold = {}
            if case.inputs is not None:  # time-varying inputs: a step that converges
                from harness.simulation.held_inputs import steps_per_output

                held = steps_per_output(case.inputs, case.output_interval)
                print(f"{case.name}: {held.summary()}")
                hold = {"steps_per_output": held.steps}
            res = H.run_history(runner, case, max_rows=args.max_rows,
                                progress=False if args.no_progress else None, **hold)
            files = H.write_history(case, res, root / case.name, renderer=renderer,
                                    interface=args.interface)
            s = H.summarize(case, res)["signals"]["y1"]
            f = s["dominant_frequency_Hz"]
            print(f"{case.name}: {case.title}; RMS y1'' over the final window "
                  f"{s['rms_accel_final']:.4g} m/s2"
                  + (f" at {f:.2f} Hz" if f is not None else "")
                  + f" (wall time {time.perf_counter() - t0:.1f} s) -> {final_path(files['csv'].parent)}")
    renderer.wait()  # every figure written (or the reason why not: exit 3) before the commit
    return 0
