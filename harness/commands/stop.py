"""``discbrake stop``: an SAE J2521-like deceleration stop through the FMU.

Constant pressure (default 2 MPa), disc speed falling linearly from 50 km/h to rest
(rolling radius 0.318 m) in 3 s. Prints the speed at which the vibration starts to
grow (time-domain envelope) beside the eigenvalue critical speed, and writes
stop.csv, stop_envelope.csv and stop.png (time history, growth rates,
spectrogram of a_y1) into artifacts/stop/.
"""
from __future__ import annotations

from harness import options
from harness.presentation.staging import final_path
from harness.analysis import braking_defaults as braking
from harness.errors import UsageError


def register(sub):
    p = sub.add_parser("stop", help="deceleration stop: onset speed of growth vs eigenvalue "
                                    "critical speed, time history and spectrogram",
                       description=__doc__.split("\n\n")[0],
                       parents=[options.COMMON, options.OUTPUT, options.FMU, options.PARAMETERS,
                                options.RADIUS])
    options.brake_pressure(p, braking.STOP_PRESSURE)
    p.add_argument("--speed-kmh", type=options.quantity("--speed-kmh", "km/h", 0.0, True),
                   default=braking.STOP_SPEED_KMH, metavar="KMH",
                   help="initial vehicle speed [km/h] (default 50)")
    p.add_argument("--duration", type=options.quantity("--duration", "s", 0.0, True),
                   default=braking.STOP_DURATION, metavar="S", help="time to rest [s] (default 3)")
    p.add_argument("--output-interval", type=options.quantity("--output-interval", "s", 0.0, True),
                   default=1e-4, metavar="S", help="communication step [s] (default 1e-4)")
    p.set_defaults(func=_main, settings_apply=options.ALL_SETTINGS)


def _main(args) -> int:
    from harness.presentation import stop_and_drag  # noqa: F401  (before the fork: the renderer has it)
    from harness.presentation.render import Renderer

    # the renderer first: its matplotlib import runs while this process runs the FMU
    with Renderer(preload=("harness.presentation.stop_and_drag",)) as renderer:
        return _run(args, renderer)


def _run(args, renderer) -> int:
    from harness.analysis import braking
    from harness.presentation import stop_and_drag
    from harness.simulation.fmu import FMURunner

    from harness import units

    p = options.brake_parameters(args)
    if args.output_interval >= args.duration:
        raise UsageError(f"--output-interval {args.output_interval:g} s must be shorter than "
                         f"--duration {args.duration:g} s")
    fmu = options.fmu_path(args)
    out = options.output_dir(args, "stop")
    from harness.simulation.held_inputs import steps_per_output

    held = steps_per_output(braking.stop_signals(units.pa_from_mpa(args.pressure), args.speed_kmh,
                                                 args.duration, args.rolling_radius),
                            args.output_interval)
    print(held.summary())
    with FMURunner(fmu) as runner:
        stop = braking.run_stop(runner, pressure=units.pa_from_mpa(args.pressure),
                                v0_kmh=args.speed_kmh, duration=args.duration,
                                rolling_radius=args.rolling_radius,
                                output_interval=args.output_interval, p=p,
                                settings=options.fmu_settings(args),
                                steps_per_output=held.steps)
    print(stop.summary())
    paths = stop_and_drag.write_stop_files(stop, out, renderer=renderer)
    renderer.wait()  # the figure written (or the reason why not: exit 3) before the commit
    for path in paths:
        print(f"wrote {final_path(path)}")
    return 0
