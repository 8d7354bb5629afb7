"""``discbrake vehicle``: the quarter vehicle braked by the brake FMU, co-simulated three (four) ways.

Builds the QuarterVehicle FMU (and the brake FMU) if missing, writes the system as
an SSP archive and as an FMU container into artifacts/system/, runs the closed loop
with the harness master, the container, fmpy's SSP runner and (when libcosimpy is
installed) libcosim reading the SSP, and prints how well
they agree and where the vibration starts to grow during the stop. Exit code 1 if
the three runs differ by more than --tolerance (relative to each column's scale).
"""
from __future__ import annotations

from pathlib import Path

from harness.simulation import closed_loop, importers, ssp
from harness.simulation.build import ensure_fmu
from harness.paths import ARTIFACTS, DEFAULT_FMU


def register(sub):
    p = sub.add_parser("vehicle", help="closed loop quarter vehicle + brake FMU: master loop, "
                                       "FMU container and SSP, agreement and onset speed")
    p.add_argument("--fmu", default=str(DEFAULT_FMU), help="brake FMU (built if missing)")
    p.add_argument("--vehicle-fmu", default=str(closed_loop.DEFAULT_VEHICLE_FMU),
                   help="QuarterVehicle FMU (built if missing)")
    p.add_argument("--stop-time", type=float, default=3.5, help="simulated time [s]")
    p.add_argument("--step", type=float, default=1e-4, help="communication step [s]")
    p.add_argument("--tolerance", type=float, default=1e-9,
                   help="largest accepted relative difference between the runs (measured: 0 "
                        "between master, container and SSP; 1.4e-13 for libcosim over 3.5 s)")
    p.add_argument("--outdir", type=Path, default=ARTIFACTS / "system", help="output folder")
    p.set_defaults(func=_main)


def _main(args) -> int:
    brake = ensure_fmu(args.fmu)
    vehicle = closed_loop.ensure_vehicle_fmu(args.vehicle_fmu)
    ways = ["master", "container", "ssp"]
    ok, why = importers.libcosim_available()
    if ok:
        ways.append("libcosim")
    else:
        print(f"libcosim skipped: {why}")
    loop = closed_loop.run_three_ways(brake, vehicle, args.outdir, stop_time=args.stop_time,
                                      step=args.step, ways=tuple(ways))
    print(loop.summary())
    t_on, rpm, crit = closed_loop.onset(loop.results["master"])
    print(f"vibration starts to grow at t = {t_on:.3f} s, disc speed {rpm:.1f} rpm; eigenvalue "
          f"critical speed at 2 MPa {crit:.1f} rpm")
    problems = ssp.validate_ssp(loop.files["ssp"])
    print(f"SSP {loop.files['ssp']}: " + ("valid" if not problems else "; ".join(problems)))
    print(f"container {loop.files['container']}")
    for path in closed_loop.write_files(loop, args.outdir):
        print(f"wrote {path}")
    ok = all(a.worst_rel <= args.tolerance for a in loop.agreement.values())
    return 0 if ok and not problems else 1
