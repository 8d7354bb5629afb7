#!/usr/bin/env python3
"""Build the QuarterVehicle FMU (FMI 2.0 Co-Simulation) with pythonfmu.

    python build_vehicle_fmu.py [--output artifacts/QuarterVehicle.fmu]
    python build_vehicle_fmu.py --native [--output artifacts/QuarterVehicle-native.fmu]

(--native: the native C build, harness.building.native_vehicle; no Python in the host.)

A thin command line over the build routine of the package, harness.building
(also ``python -m harness.building vehicle``). The quarter-vehicle model
(fmu_src/vehicle/) drives the DiscBrake7DOF brake FMU: its disc_speed and
brake_pressure outputs feed the brake FMU's inputs, the brake FMU's brake_torque feeds
back. As for the brake FMU, the modelDescription.xml written by pythonfmu 0.7.0 is
post-processed: units and display units on every Real, lower bounds on the parameters,
and the ModelStructure with explicit output dependencies and InitialUnknowns, so that
fmpy.validation.validate_fmu reports no problems.
"""
from __future__ import annotations

import sys

from harness.building import cli as _cli
from harness.building.description import (  # noqa: F401  (the build routine, for scripts)
    patch_vehicle_description as patch_model_description)
from harness.building.pythonfmu import build_vehicle as build  # noqa: F401


def main(argv=None) -> int:
    return _cli.main(argv, target="vehicle")


if __name__ == "__main__":
    sys.exit(main())
