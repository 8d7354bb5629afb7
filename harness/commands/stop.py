"""``discbrake stop``: an SAE J2521-like deceleration stop through the FMU.

Constant pressure (default 2 MPa), disc speed falling linearly from 50 km/h to rest
(rolling radius 0.318 m) in 3 s. Prints the speed at which the vibration starts to
grow (time-domain envelope) beside the eigenvalue critical speed, and writes
stop.csv, stop_envelope.csv and stop.png (time history, growth rates,
spectrogram of a_y1) into artifacts/system/.
"""
from __future__ import annotations

from pathlib import Path

from harness.analysis import braking
from harness.simulation.build import ensure_fmu
from harness.simulation.fmu import FMURunner
from harness.paths import ARTIFACTS, DEFAULT_FMU


def register(sub):
    p = sub.add_parser("stop", help="deceleration stop: onset speed of growth vs eigenvalue "
                                    "critical speed, time history and spectrogram")
    p.add_argument("--fmu", default=str(DEFAULT_FMU), help="FMU to run (built if missing)")
    p.add_argument("--pressure", type=float, default=braking.STOP_PRESSURE / 1e6,
                   help="brake pressure [MPa] (default 2)")
    p.add_argument("--speed", type=float, default=braking.STOP_SPEED_KMH,
                   help="initial vehicle speed [km/h] (default 50)")
    p.add_argument("--duration", type=float, default=braking.STOP_DURATION,
                   help="time to rest [s] (default 3)")
    p.add_argument("--rolling-radius", type=float, default=braking.ROLLING_RADIUS,
                   help="tyre rolling radius [m] (default 0.318)")
    p.add_argument("--output-interval", type=float, default=1e-4, help="communication step [s]")
    p.add_argument("--outdir", type=Path, default=ARTIFACTS / "system", help="output folder")
    p.set_defaults(func=_main)


def _main(args) -> int:
    fmu = ensure_fmu(args.fmu)
    with FMURunner(fmu) as runner:
        stop = braking.run_stop(runner, pressure=args.pressure * 1e6, v0_kmh=args.speed,
                               duration=args.duration, rolling_radius=args.rolling_radius,
                               output_interval=args.output_interval)
    print(stop.summary())
    for path in braking.write_stop_files(stop, args.outdir):
        print(f"wrote {path}")
    return 0
