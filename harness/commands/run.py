"""``discbrake run``: the paper's three cases through the FMU, one line each."""
from __future__ import annotations

from harness import options
from harness.paper import PAPER_CASES

#: what run records of each case: its line reads a_y1 and stuck1 (summary_line)
RUN_OUTPUTS = ("a_y1", "stuck1")


def run_paper_cases(fmu_path, p, output_interval: float = 1e-4, settings=None):
    """Run the paper's operating points on brake p (physics.Parameters; settings: FMU
    settings such as max_step); return a list of (case, result array of RUN_OUTPUTS)."""
    from harness.operating_point import OperatingPoint
    from harness.simulation.fmu import FMURunner

    out = []
    with FMURunner(fmu_path) as runner:
        for case in PAPER_CASES:
            op = OperatingPoint.of(F=case.F, rpm=case.rpm, overrides=settings, parameters=p)
            res = runner.run(op.start_values(), stop_time=case.stop_time,
                             output_interval=output_interval, outputs=list(RUN_OUTPUTS))
            out.append((case, res))
    return out


def summary_line(case, res, name: str | None = None) -> str:
    """One line of a case's run; name: the case's name as shown (default: its own)."""
    from harness.analysis import metrics

    t = res["time"]
    late = t >= t[-1] - 0.5
    r = metrics.rms(res["a_y1"][late])
    f = metrics.dominant_frequency(t[late], res["a_y1"][late])
    g = metrics.growth_rate(t[t >= 0.5], res["a_y1"][t >= 0.5])
    return (f"{name or case.name:22s} F={case.F:6.0f} N  v0={case.rpm:5.0f} rpm  RMS a_y1(late)={r:10.4g} m/s2"
            f"  f={f:6.2f} Hz  growth={g:+8.3f} 1/s  stuck at end={int(res['stuck1'][-1])}")


def register(sub):
    p = sub.add_parser("run", help="run the paper's three time-history cases through the FMU",
                       parents=[options.COMMON, options.FMU, options.PARAMETERS],
                       description=__doc__)
    p.add_argument("--output-interval", type=options.quantity("--output-interval", "s", 0.0, True),
                   default=1e-4, help="communication step [s] (default 1e-4)")
    p.set_defaults(func=_main, settings_apply=options.ALL_SETTINGS)


def _main(args) -> int:
    from harness.analysis.history import paper_case_name

    fmu = options.fmu_path(args)
    p = options.brake_parameters(args)
    settings = options.fmu_settings(args)
    for case, res in run_paper_cases(fmu, p, args.output_interval, settings):
        # another brake's run is not named paper_... (as history names it)
        print(summary_line(case, res, paper_case_name(case, p, settings)))
    return 0
