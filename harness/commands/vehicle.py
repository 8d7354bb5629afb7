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

from harness import options
from harness.presentation.staging import final_path
from harness.errors import UsageError

TOOL_LOG = "tools.log"
"""The co-simulation tools' own messages, in the result folder (harness.simulation.tool_log)."""


def register(sub):
    p = sub.add_parser("vehicle", help="closed loop quarter vehicle + brake FMU: master loop, "
                                       "FMU container and SSP, agreement and onset speed",
                       description=__doc__.split("\n\n")[0],
                       parents=[options.COMMON, options.OUTPUT, options.FMU, options.PARAMETERS,
                                options.span(stop_time=3.5, output_interval=1e-4)])
    p.add_argument("--brake", choices=("pythonfmu", "native"), default="pythonfmu",
                   help="which build brakes the vehicle when --fmu is not given: the pythonfmu FMU "
                        "(default) or its native C twin, artifacts/DiscBrake7DOF-native.fmu "
                        "(built first if missing or stale; exit 2 without a C compiler)")
    p.add_argument("--vehicle-fmu", metavar="PATH", default=None, type=options.given_path("--vehicle-fmu"),
                   help="QuarterVehicle FMU; it must exist (default: the default build "
                        "artifacts/QuarterVehicle.fmu, built first if missing)")
    p.add_argument("--vehicle", choices=("pythonfmu", "native"), default=None,
                   help="which build of the quarter vehicle when --vehicle-fmu is not given: the "
                        "pythonfmu FMU or its native C build, "
                        "artifacts/QuarterVehicle-native.fmu (built first if missing or stale; exit 2 "
                        "without a C compiler). Default: native with a native brake (--brake native, "
                        "or an --fmu that is a native build), so that the SSP holds no Python FMU "
                        "and OMSimulator runs it under a bare env -i; pythonfmu otherwise")
    p.add_argument("--tolerance", type=options.quantity("--tolerance", "", 0.0), default=1e-9,
                   help="largest accepted relative difference between the runs (default 1e-9; measured: 0 "
                        "between master, container and SSP; 1.4e-13 for libcosim over 3.5 s)")
    p.add_argument("--exchange", choices=("jacobi", "gauss-seidel"), default="jacobi",
                   help="exchange order of the harness master: jacobi (default; the order of "
                        "the container, fmpy's SSP runner and libcosim, checked against "
                        "--tolerance) or gauss-seidel (OMSimulator's dependency order; then "
                        "also run and print how far it is from the Jacobi runs, unchecked)")
    p.set_defaults(func=_main, settings_apply=options.ALL_SETTINGS)


def _main(args) -> int:
    from harness.simulation import closed_loop, importers, ssp
    from harness.errors import require
    from harness.simulation.fmu import check_size

    for module in ("fmu_manipulation_toolbox.assembly", "xmlschema", "lxml.etree", "pyssp_standard"):
        require(module, "system", "discbrake vehicle")

    _check_steps(args.stop_time, args.output_interval)
    check_size(args.stop_time, args.output_interval, len(closed_loop.COLUMNS), args.max_rows)
    overrides = options.overrides(args)
    native = args.brake == "native"
    if native and args.fmu:
        raise UsageError("--brake native with --fmu: give one (--fmu names the brake FMU itself)")
    # the default pythonfmu build only when it is the brake that runs (fmu_path records it)
    brake = options.fmu_path(args) if args.fmu or not (overrides or native) else None
    out = options.output_dir(args, "system")
    if overrides and args.fmu:
        raise UsageError("--set/--parameters with --fmu: bake the set into that build instead "
                         "(python build_fmu.py --parameters FILE.ssv --output X.fmu), so that "
                         "every host runs the same brake")
    if overrides and not native:
        # every host (master, container, SSP, libcosim) must run the same brake: bake the
        # set into a brake FMU of its own rather than rely on each host's start values
        from harness.parameter_sets import write_ssv
        from harness.building.pythonfmu import build_fmu

        ssv = write_ssv(overrides, out / "brake_parameters.ssv", name="brake")
        brake = build_fmu(out / "DiscBrake7DOF_parameters.fmu", parameter_set=ssv)
        options.record_fmu(args, brake)
        print(f"brake parameters {', '.join(f'{k}={v:g}' for k, v in overrides.items())}: "
              f"baked into {final_path(brake)}")
    if args.vehicle is not None and args.vehicle_fmu:
        raise UsageError(f"--vehicle {args.vehicle} with --vehicle-fmu: give one (--vehicle-fmu names "
                         "the vehicle FMU itself)")
    if native:
        brake = _native_brake(overrides, out)
        options.record_fmu(args, brake)
    _require_fmi2(brake)
    if _vehicle_build(args, brake) == "native":
        vehicle = _native_vehicle()
        options.record_fmu(args, vehicle)
    else:
        vehicle = options.fmu_path(args, option="vehicle_fmu",
                                   default=closed_loop.DEFAULT_VEHICLE_FMU,
                                   ensure=closed_loop.ensure_vehicle_fmu)
    ways = ["master", "container", "ssp"]
    ok, why = importers.libcosim_available()
    if ok:
        ways.append("libcosim")
    else:
        print(f"libcosim skipped: {why}")
    from harness.simulation.interrupts import fmu_call
    from harness.simulation.tool_log import tool_output

    # the toolbox's, the container's, fmpy's and libcosim's own messages: into TOOL_LOG
    with fmu_call(), tool_output(out / TOOL_LOG):
        # Ctrl-C/SIGTERM inside either FMU's Python: an interrupt, not an FMU error
        loop = closed_loop.run_three_ways(brake, vehicle, out, stop_time=args.stop_time,
                                          step=args.output_interval, ways=tuple(ways),
                                          progress=False if args.no_progress else None)
    print(loop.summary())
    from harness.simulation.held_inputs import jump_summary

    m = loop.master
    print("brake " + jump_summary(m["time"], {"brake_pressure": m["vehicle.brake_pressure"],
                                             "disc_speed": m["vehicle.disc_speed"]}))
    if args.exchange == "gauss-seidel":
        import numpy as np

        from harness.simulation import cosim

        gs = closed_loop._common(cosim.run_closed_loop(brake, vehicle, stop_time=args.stop_time,
                                                       step=args.output_interval,
                                                       exchange="gauss-seidel",
                                                       progress=False if args.no_progress else None),
                                 closed_loop.COLUMNS)
        gap = cosim.compare(gs[1:], loop.results["master"][1:])
        print(f"  master gauss-seidel vs master jacobi: {gap.summary()}; vehicle_speed "
              f"{gap.max_rel['vehicle_speed']:.3g}, distance {gap.max_rel['distance']:.3g} "
              f"(the exchange order's O(h) difference, not checked against --tolerance)")
        path = out / "closed_loop_master_gauss_seidel.csv"
        np.savetxt(path, np.column_stack([gs[c] for c in gs.dtype.names]), delimiter=",",
                   header=closed_loop.csv_header(gs.dtype.names), comments="", fmt="%.17g")
        print(f"wrote {final_path(path)}")
    print(closed_loop.onset_words(loop.results["master"], options.brake_parameters(args)))
    problems = ssp.validate_ssp(loop.files["ssp"])
    print(f"SSP {final_path(loop.files['ssp'])}: " + ("valid" if not problems else "; ".join(problems)))
    if not _needs_python(brake) and not _needs_python(vehicle):
        print(f"  in OMSimulator (both FMUs native, no Python: runs under env -i): OMSimulator "
              f"--stopTime={args.stop_time:g} {final_path(loop.files['ssp'])}")
    else:
        print(f"  in OMSimulator: eval \"$(discbrake host-env)\"; OMSimulator --stopTime={args.stop_time:g} "
                f"{final_path(loop.files['ssp'])}  (its command line takes the stop time from --stopTime, "
              "default 1 s)")
    print(f"FMU container (the closed loop as one FMU) {final_path(loop.files['container'])}")
    for path in closed_loop.write_files(loop, out):
        print(f"wrote {final_path(path)}")
    print(f"the tools' own messages (fmu-manipulation-toolbox, the container, fmpy, libcosim): "
          f"{final_path(out / TOOL_LOG)}")
    ok = all(a.worst_rel <= args.tolerance for a in loop.agreement.values())
    return 0 if ok and not problems else 1


def _check_steps(stop_time: float, step: float) -> None:
    """UsageError naming the options unless --stop-time is a whole number of --output-interval
    steps (the closed loop exchanges every step: harness.simulation.cosim.n_steps)."""
    from harness.simulation.cosim import n_steps

    try:
        n_steps(stop_time, step)
    except UsageError:
        raise UsageError(f"--stop-time {stop_time:g} s is not a whole number of --output-interval "
                         f"{step:g} s steps (the closed loop exchanges its values every step): give "
                         "a --stop-time that is a multiple of --output-interval") from None


def _native_brake(overrides: dict, out: Path) -> Path:
    """--brake native: the default twin (built first if missing or stale), or one with the
    --set/--parameters values baked in."""
    from harness.building import native_build

    try:
        if overrides:
            from harness.parameter_sets import write_ssv

            ssv = write_ssv(overrides, out / "brake_parameters.ssv", name="brake")
            brake = native_build.ensure_native(out / "DiscBrake7DOF-native_parameters.fmu",
                                               parameter_set=ssv)
            print(f"brake parameters {', '.join(f'{k}={v:g}' for k, v in overrides.items())}: "
                  f"baked into the native twin")
        else:
            brake = native_build.ensure_native()
    except native_build.NativeBuildUnavailable as exc:
        raise UsageError(f"--brake native: the twin cannot be built here: {exc}") from exc
    print(f"brake: the native twin {final_path(brake)}")
    return brake


def _vehicle_build(args, brake: Path) -> str:
    """The vehicle build to couple: --vehicle-fmu's file ("file"), an explicit --vehicle, else
    the native vehicle for a native brake (no Python needed in the SSP's host), else pythonfmu."""
    if args.vehicle_fmu:
        return "file"
    if args.vehicle is not None:
        return args.vehicle
    return "pythonfmu" if _needs_python(brake) else "native"


def _native_vehicle() -> Path:
    """--vehicle native: the default native quarter vehicle (built first if missing or stale)."""
    from harness.building import native_build, native_vehicle

    try:
        vehicle = native_vehicle.ensure_native_vehicle()
    except native_build.NativeBuildUnavailable as exc:
        raise UsageError(f"--vehicle native: it cannot be built here: {exc}") from exc
    print(f"vehicle: the native C build {vehicle}")
    return vehicle


def _needs_python(fmu: Path) -> bool:
    """True for an FMU that needs an execution tool (a pythonfmu FMU: a Python in the host)."""
    from fmpy import read_model_description

    cs = read_model_description(str(fmu)).coSimulation
    return cs is None or bool(cs.needsExecutionTool)


def _require_fmi2(brake: Path) -> None:
    """The closed loop (master, container, SSP, libcosim) runs FMI 2.0 FMUs."""
    from fmpy import read_model_description

    if read_model_description(str(brake)).fmiVersion.startswith("3"):
        raise UsageError(f"--fmu {brake} is an FMI 3.0 FMU; the closed loop (master, container, SSP, "
                         "libcosim) is FMI 2.0: use the FMI 2.0 twin (--brake native)")
