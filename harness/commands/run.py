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


#: growth of a case is fitted from this time on [s] (after the start-up transient)
GROWTH_START = 0.5
#: the late window of a case's RMS and frequency [s]
LATE = 0.5


def summary_line(case, res, name: str | None = None, *, p) -> str:
    """One line of a case's run on brake p (physics.Parameters); name: the case's name as
    shown (default: its own). RMS [m/s2] over the last LATE s, dominant frequency [Hz]
    there, envelope growth [1/s] from GROWTH_START s; where the signal holds no vibration to
    measure (metrics.no_vibration against the case's friction_acceleration: a run started at
    its equilibrium holds only round-off) the frequency and growth are "n/a", not numbers
    read from it."""
    from harness.analysis import metrics

    t = res["time"]
    a = res["a_y1"]
    late = t >= t[-1] - LATE
    fit = t >= GROWTH_START
    scale = metrics.friction_acceleration(case.F, p)
    r = metrics.rms(a[late])
    if metrics.no_vibration(a[late], scale):
        f_text = "f=   n/a"
    else:
        f_text = f"f={metrics.dominant_frequency(t[late], a[late]):6.2f} Hz"
    if metrics.no_vibration(a[fit], scale):
        g_text = "growth=     n/a    (no vibration to measure)"
    else:
        g_text = f"growth={metrics.growth_rate(t[fit], a[fit]):+8.3f} 1/s"
    return (f"{name or case.name:22s} F={case.F:6.0f} N  v0={case.rpm:5.0f} rpm  RMS a_y1(late)={r:10.4g} m/s2"
            f"  {f_text}  {g_text}  stuck at end={int(res['stuck1'][-1])}")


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
        print(summary_line(case, res, paper_case_name(case, p, settings), p=p))
    return 0
