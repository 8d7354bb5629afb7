"""The build command line: every FMU the project builds, pythonfmu or native.

    python -m harness.building {brake,vehicle} [--output PATH.fmu] [--native [--fmi-version 3]]

(build_fmu.py and build_vehicle_fmu.py at the top of a checkout are the same command line
for one FMU each.) ``--native`` builds the native C build of either instead (no Python in
the host): ``brake --native`` the twin (harness.building.native_build), ``vehicle --native``
QuarterVehicle-native.fmu (harness.building.native_vehicle).
"""
from __future__ import annotations

import argparse
import functools
import sys
from pathlib import Path

from harness.building.pythonfmu import build_brake, build_vehicle
from harness.paths import DEFAULT_FMU, DEFAULT_VEHICLE_FMU

#: FMU -> (in-process build routine, default output, one-line description)
TARGETS = {
    "brake": (build_brake, DEFAULT_FMU, "Build the DiscBrake7DOF FMU (FMI 2.0 Co-Simulation) "
                                        "with pythonfmu."),
    "vehicle": (build_vehicle, DEFAULT_VEHICLE_FMU, "Build the QuarterVehicle FMU (FMI 2.0 "
                                                    "Co-Simulation) with pythonfmu."),
}


def check_baked(values: dict, label: str, allow_implausible: bool = False) -> None:
    """UsageError when the brake of a parameter set to bake (on the paper's other values) fails
    the checks of the brake as a whole (harness.analysis.plausibility) or a parameter's range
    (harness.units.check_parameter), unless allow_implausible; or when its max_step is one the
    FMU of this brake would refuse (beyond its RK4 stability limit: harness.brake.check_max_step,
    never overridden)."""
    from dataclasses import fields

    from harness import units
    from harness.analysis import plausibility
    from harness.brake import check_max_step
    from harness.operating_point import parameters_from, split_overrides
    from harness.paper import PARAMETERS

    physics, settings = split_overrides(values)
    p = parameters_from(physics, PARAMETERS)
    with units.implausible_allowed(allow_implausible):  # the whole first: it names every finding
        plausibility.check(p, label)
        for f in fields(p):
            units.check_parameter(f.name, getattr(p, f.name), label)
    if "max_step" in settings:
        check_max_step(settings["max_step"], p, f"{label}: parameter")


def main(argv=None, target: str | None = None) -> int:
    """The build command line: [TARGET] --output PATH.fmu (TARGET fixed by the scripts).

    SIGTERM ends a build as Ctrl-C does, by an exception (exit 143): the native build's
    compilers are ended and its temporary folder removed on the way out, and no FMU is
    written (a verb that builds a default FMU in a new interpreter asks it to stop so)."""
    import signal
    import threading

    def terminated(signum, frame):
        raise SystemExit(128 + signum)

    previous = None
    if threading.current_thread() is threading.main_thread():
        previous = signal.signal(signal.SIGTERM, terminated)
    try:
        return _main(argv, target)
    finally:
        if previous is not None:
            signal.signal(signal.SIGTERM, previous)


def _main(argv=None, target: str | None = None) -> int:
    description = TARGETS[target][2] if target else __doc__.splitlines()[0]
    parser = argparse.ArgumentParser(
        description=description, prog=None if target else "python -m harness.building")
    if target is None:
        parser.add_argument("target", choices=sorted(TARGETS), help="which FMU to build")
    parser.add_argument("--output", "-o", type=Path, default=None,
                        help="where to write the FMU (default: artifacts/<name>.fmu, see "
                             "harness.paths.ARTIFACTS)")
    if target in (None, "brake"):
        parser.add_argument("--native", action="store_true",
                            help="build the native C twin instead (artifacts/DiscBrake7DOF-native.fmu; "
                                 "vehicle: artifacts/QuarterVehicle-native.fmu): "
                                 "FMI 2.0 CS compiled here with the system C compiler, no Python "
                                 "needed by the host; exit 2 if no compiler)")
    if target == "vehicle":
        parser.add_argument("--native", action="store_true",
                            help="build the native C quarter vehicle instead "
                                 "(artifacts/QuarterVehicle-native.fmu: FMI 2.0 CS compiled here "
                                 "with the system C compiler, no Python needed by the host; exit 2 "
                                 "if no compiler)")
        parser.add_argument("--fmi-version", type=int, choices=(2, 3), default=2,
                            help="with --native: 2 (default, QuarterVehicle-native.fmu) or 3 (FMI 3.0 "
                                 "Co-Simulation, artifacts/QuarterVehicle-fmi3.fmu)")
    if target in (None, "brake"):
        parser.add_argument("--fmi-version", type=int, choices=(2, 3), default=2,
                            help="with --native: 2 (default, DiscBrake7DOF-native.fmu) or 3 (FMI 3.0 "
                                 "Co-Simulation, artifacts/DiscBrake7DOF-fmi3.fmu)")
        parser.add_argument("--parameters", metavar="FILE.ssv", type=Path, default=None,
                            help="bake this SSP parameter set in as the brake FMU's start values "
                                 "(a new GUID; the description names the file); needs --output, "
                                 "not a default build's path")
        parser.add_argument("--allow-implausible", action="store_true",
                            help="bake a parameter set that fails the checks of the brake as a "
                                 "whole (docs/cli.md, 'The brake checked as a whole') anyway")
    args = parser.parse_args(argv)
    which = target or args.target
    build, default_output, _ = TARGETS[which]
    if getattr(args, "native", False) and which == "vehicle":
        from harness.building import native_build, native_vehicle

        if getattr(args, "parameters", None) is not None:
            parser.error("--parameters is the brake FMU's: not with vehicle --native")
        version = args.fmi_version
        build = functools.partial(native_vehicle.build_native_vehicle, fmi_version=version)
        default_output = (native_vehicle.DEFAULT_NATIVE_VEHICLE_FMU if version == 2
                          else native_vehicle.DEFAULT_FMI3_VEHICLE_FMU)
        reason = native_build.unavailable_reason()
        if reason:
            print(f"{parser.prog}: error: cannot build the native vehicle: {reason}", file=sys.stderr)
            return 2
    elif getattr(args, "native", False):
        from harness.building import native_build

        version = args.fmi_version
        build = functools.partial(native_build.build_native, fmi_version=version)
        default_output = native_build.DEFAULT_NATIVE_FMU if version == 2 else native_build.DEFAULT_FMI3_FMU
        reason = native_build.unavailable_reason()
        if reason:
            print(f"{parser.prog}: error: cannot build the native twin: {reason}", file=sys.stderr)
            return 2
    if getattr(args, "fmi_version", 2) != 2 and not getattr(args, "native", False):
        parser.error("--fmi-version 3 is the native builds': give --native too")
    baked = getattr(args, "parameters", None)
    if baked is not None and which != "brake":
        parser.error("--parameters bakes a brake parameter set: build the brake FMU")
    if baked is not None:
        # a build with a parameter set never takes a default build's place: the verbs run
        # the default builds without --fmu (vehicle --brake native, cross-check)
        named = f"{default_output.with_name(f'{default_output.stem}-{baked.stem}.fmu')}"
        if args.output is None:
            parser.error(f"--parameters {baked} needs --output: a build with a parameter set never "
                         f"replaces the default build {default_output}, which the verbs run "
                         f"without --fmu (e.g. --output {named})")
        if args.output.absolute() in {p.absolute() for p in default_builds()}:
            parser.error(f"--output {args.output}: that is where a default build goes, which the "
                         f"verbs run without --fmu; a build with --parameters {baked} goes "
                         f"elsewhere (e.g. --output {named})")
    output = args.output or default_output
    if output.suffix != ".fmu":
        parser.error(f"--output must end in .fmu, got {output}")
    from harness.options import unwritable

    why = "is a folder, not a file" if output.is_dir() else unwritable(output, create_parents=True)
    if why:
        print(f"{parser.prog}: error: --output {output}: {why}", file=sys.stderr)
        return 2
    if getattr(args, "parameters", None) is not None:
        from harness.errors import UsageError
        from harness.parameter_sets import read_ssv

        if which != "brake":
            parser.error("--parameters bakes a brake parameter set: build the brake FMU")
        try:
            values = read_ssv(args.parameters)
            check_baked(values, str(args.parameters), args.allow_implausible)
        except UsageError as exc:
            print(f"{parser.prog}: error: {exc}", file=sys.stderr)
            return 2
        print(f"wrote {build(output, values, source=args.parameters.name)}")
        return 0
    print(f"wrote {build(output)}")
    return 0


def default_builds() -> tuple:
    """The FMUs the verbs build and run when no --fmu names one (none of them may be a build
    with a baked parameter set)."""
    from harness.paths import DEFAULT_NATIVE_FMU, DEFAULT_NATIVE_VEHICLE_FMU
    from harness.building.native_build import DEFAULT_FMI3_FMU
    from harness.building.native_vehicle import DEFAULT_FMI3_VEHICLE_FMU

    return (DEFAULT_FMU, DEFAULT_VEHICLE_FMU, DEFAULT_NATIVE_FMU, DEFAULT_FMI3_FMU,
            DEFAULT_NATIVE_VEHICLE_FMU, DEFAULT_FMI3_VEHICLE_FMU)
