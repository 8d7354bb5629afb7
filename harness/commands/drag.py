"""``discbrake drag``: constant-speed drags at one pressure over a set of speeds.

Each drag starts from rest; the envelope growth rate of a_y1 after the start-up
transient is set beside the largest real part of the eigenvalues, and the speed
where the measured growth changes sign is compared with the eigenvalue critical
speed. Writes drag.csv and drag.png into artifacts/drag/.
"""
from __future__ import annotations

import math
from harness import options
from harness.presentation.staging import final_path
from harness.analysis import braking_defaults as braking


def register(sub):
    p = sub.add_parser("drag", help="constant-speed drags: envelope growth vs eigenvalues, "
                                    "onset speed vs critical speed",
                       description=__doc__.split("\n\n")[0],
                       parents=[options.COMMON, options.OUTPUT, options.FMU, options.PARAMETERS,
                                options.RADIUS])
    options.brake_pressure(p, braking.STOP_PRESSURE)
    g = p.add_mutually_exclusive_group()
    g.add_argument("--speeds", type=options.values_type("speed", "rpm", 0.0, "--speeds 25:250:10"),
                   default=None, metavar="LIST",
                   help=f"drag speeds [rpm] (default {','.join(f'{v:g}' for v in braking.DRAG_RPMS)})")
    g.add_argument("--speeds-kmh", type=options.values_type("speed", "km/h", 0.0, "--speeds-kmh 3,10"),
                   default=None, metavar="LIST", help="drag speeds as vehicle speeds [km/h]")
    p.add_argument("--duration", type=options.quantity("--duration", "s", 0.0, True), default=1.5,
                   metavar="S", help="length of each drag [s] (default 1.5)")
    p.add_argument("--output-interval", type=options.quantity("--output-interval", "s", 0.0, True),
                   default=1e-4, metavar="S", help="communication step [s] (default 1e-4)")
    p.set_defaults(func=_main, settings_apply=options.ALL_SETTINGS)


def _main(args) -> int:
    from harness.presentation import stop_and_drag  # noqa: F401  (before the fork: the renderer has it)
    from harness.presentation.render import Renderer

    # the renderer first: its matplotlib import runs while this process runs the FMU
    with Renderer(preload=("harness.presentation.stop_and_drag",)) as renderer:
        return _run(args, renderer)


def measured(sweep):
    """The sweep with no number where there is no vibration: a drag whose a_y1 holds no
    vibration to measure (metrics.no_vibration against the sweep's friction_acceleration;
    a drag started at its equilibrium holds only round-off) has growth [1/s] and frequency
    [Hz] nan (drag.csv writes "nan", its word for a missing value), over its growth window
    (after the start-up transient) and its late window respectively; the onset is searched
    again on what is left."""
    import dataclasses
    import inspect

    import numpy as np

    from harness.analysis import braking, metrics

    skip = inspect.signature(braking.run_drag).parameters["skip"].default  # the growth fit's start [s]
    scale = metrics.friction_acceleration(sweep.clamp_force, sweep.params)
    points = []
    for pt, res in zip(sweep.points, sweep.results):
        t, a = np.asarray(res["time"], dtype=float), np.asarray(res["a_y1"], dtype=float)
        changes = {}
        if metrics.negligible(pt.rms_late, scale):
            changes["frequency"] = math.nan
        if metrics.no_vibration(a[t >= t[0] + skip], scale):
            changes["growth"] = math.nan
        points.append(dataclasses.replace(pt, **changes) if changes else pt)
    if all(a is b for a, b in zip(points, sweep.points)):
        return sweep
    return dataclasses.replace(sweep, points=points, onset_rpm=braking.drag_onset(points))


def _run(args, renderer) -> int:
    from harness.analysis import braking
    from harness.presentation import stop_and_drag
    from harness.simulation.fmu import FMURunner

    from harness import units

    p = options.brake_parameters(args)
    if args.speeds_kmh is not None:
        rpms = [units.rpm_from_kmh(v, args.rolling_radius) for v in args.speeds_kmh]
    else:
        rpms = list(args.speeds) if args.speeds is not None else list(braking.DRAG_RPMS)
    fmu = options.fmu_path(args)
    out = options.output_dir(args, "drag")
    with FMURunner(fmu) as runner:
        sweep = braking.run_drag_sweep(runner, pressure=units.pa_from_mpa(args.pressure), rpms=rpms,
                                       duration=args.duration, output_interval=args.output_interval,
                                       p=p, settings=options.fmu_settings(args))
    sweep = measured(sweep)
    for pt in sweep.points:
        growth = (f"{pt.growth:+7.3f} 1/s" if math.isfinite(pt.growth)
                  else "n/a (no vibration to measure)")
        f = f"{pt.frequency:6.2f} Hz" if math.isfinite(pt.frequency) else "n/a"
        print(f"  {pt.rpm:7.1f} rpm: envelope growth {growth}, eigenvalue "
              f"{pt.linear_growth:+7.3f} 1/s ({pt.n_unstable} unstable), f = {f}, "
              f"late RMS a_y1 = {pt.rms_late:.4g} m/s2"
              + (f", stick-slip limit cycle (stuck {100 * pt.stick_fraction:.0f} % of the time: "
                 "growth saturated)" if pt.stick_fraction > 0 else ""))
    print(sweep.summary())
    paths = stop_and_drag.write_drag_files(sweep, out, renderer=renderer)
    renderer.wait()  # the figure written (or the reason why not: exit 3) before the commit
    for path in paths:
        print(f"wrote {final_path(path)}")
    return 0
