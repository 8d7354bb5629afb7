"""``discbrake drag``: constant-speed drags at one pressure over a set of speeds.

Each drag starts from rest; the envelope growth rate of a_y1 after the start-up
transient is set beside the largest real part of the eigenvalues, and the speed
where the measured growth changes sign is compared with the eigenvalue critical
speed. Writes drag.csv and drag.png into artifacts/system/.
"""
from __future__ import annotations

from pathlib import Path

from harness.analysis import braking
from harness.simulation.build import ensure_fmu
from harness.simulation.fmu import FMURunner
from harness.paths import ARTIFACTS, DEFAULT_FMU


def register(sub):
    p = sub.add_parser("drag", help="constant-speed drags: envelope growth vs eigenvalues, "
                                    "onset speed vs critical speed")
    p.add_argument("--fmu", default=str(DEFAULT_FMU), help="FMU to run (built if missing)")
    p.add_argument("--pressure", type=float, default=braking.STOP_PRESSURE / 1e6,
                   help="brake pressure [MPa] (default 2)")
    p.add_argument("--rpm", type=float, nargs="+", default=list(braking.DRAG_RPMS),
                   help="drag speeds [rpm] (default %(default)s)")
    p.add_argument("--duration", type=float, default=1.5, help="length of each drag [s]")
    p.add_argument("--output-interval", type=float, default=1e-4, help="communication step [s]")
    p.add_argument("--outdir", type=Path, default=ARTIFACTS / "system", help="output folder")
    p.set_defaults(func=_main)


def _main(args) -> int:
    fmu = ensure_fmu(args.fmu)
    with FMURunner(fmu) as runner:
        sweep = braking.run_drag_sweep(runner, pressure=args.pressure * 1e6, rpms=args.rpm,
                                      duration=args.duration, output_interval=args.output_interval)
    for pt in sweep.points:
        print(f"  {pt.rpm:7.1f} rpm: envelope growth {pt.growth:+7.3f} 1/s, eigenvalue "
              f"{pt.linear_growth:+7.3f} 1/s ({pt.n_unstable} unstable), f = {pt.frequency:6.2f} Hz, "
              f"late RMS a_y1 = {pt.rms_late:.4g} m/s2"
              + (f", stick-slip limit cycle (stuck {100 * pt.stick_fraction:.0f} % of the time: "
                 "growth saturated)" if pt.stick_fraction > 0 else ""))
    print(sweep.summary())
    for path in braking.write_drag_files(sweep, args.outdir):
        print(f"wrote {path}")
    return 0
