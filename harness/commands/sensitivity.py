"""``discbrake sensitivity``: which parameter moves the least stable eigenvalue and the boundary.

    discbrake sensitivity                             # the paper's brake at 1000 N, 150 rpm
    discbrake sensitivity --pressure 1.5 --speed-kmh 3
    discbrake sensitivity --pressures 1.0,1.5 --speeds-kmh 3,10 --parameters calibration.ssv

First-order, analytic sensitivities to every FMU parameter: d Re lambda / d ln p of the least
stable eigenvalue (left and right eigenvectors), and the elasticities (% per %) of the critical
force at the point's speed and of the critical speed at its force (implicit function theorem).
Over an envelope (sweep options) they are given at its least stable point, with the largest
effect of each parameter over all points. Writes sensitivity.json, sensitivity.csv (ranked) and
tornado.png to artifacts/sensitivity/ (or --output-dir).
"""
from __future__ import annotations

from harness import options
from harness.presentation.staging import final_path
from harness.commands.modes import DEFAULT_CASE


def register(sub):
    p = sub.add_parser("sensitivity", help="analytic sensitivities of the growth rate, critical "
                                           "force and critical speed to every parameter; tornado",
                       description=__doc__.split("\n\n")[0],
                       parents=[options.COMMON, options.OUTPUT, options.BRAKE_FMU, options.PARAMETERS,
                                options.POINT,
                                options.GRID, options.RADIUS],
                       epilog="A load given as a pressure is held as a pressure (A_piston then "
                              "moves the clamp force). Exit codes: 0 done; 2 unusable input (a "
                              "disc speed <= 0, ...); 3 internal error.")
    p.set_defaults(func=_main)


def _main(args) -> int:
    from harness.presentation import sensitivity_plots  # noqa: F401  (the renderer has it)
    from harness.presentation.render import Renderer

    # the renderer imports matplotlib while the sensitivities are computed (render.py)
    with Renderer(preload=("harness.presentation.sensitivity_plots",)) as renderer:
        return _sensitivity(args, renderer.draw, renderer.wait)


def _sensitivity(args, draw, drawn) -> int:
    from harness.analysis import sensitivity as S
    from harness.presentation import sensitivity_plots as out_files
    from harness.presentation.design_files import staged

    p = options.brake_parameters(args)
    forces, speeds = options.sweep_points(args, p, DEFAULT_CASE.F, DEFAULT_CASE.rpm)
    held = args.pressure is not None or args.pressures is not None
    worst, pts = S.over_envelope(forces, speeds, p, pressure_held=held)
    out = options.output_dir(args, "sensitivity")
    with staged(out) as stage:
        files = [out_files.write_sensitivity_json(worst, pts, stage / "sensitivity.json"),
                 out_files.write_sensitivity_csv(worst, stage / "sensitivity.csv"),
                 draw(out_files.plot_tornado, worst, stage / "tornado.png")]
        drawn()   # the figure is in the folder before it moves into place
    if len(pts) > 1:
        print(f"{len(pts)} operating points; the least stable one:")
    for line in out_files.summary_lines(worst):
        print(line)
    for f in files:
        print(f"wrote {final_path(out / f.name)}")
    return 0
