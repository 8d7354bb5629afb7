#!/usr/bin/env python3
"""Build the DiscBrake7DOF FMU (FMI 2.0 Co-Simulation) with pythonfmu.

    python build_fmu.py [--output artifacts/DiscBrake7DOF.fmu]
    python build_fmu.py --native [--output artifacts/DiscBrake7DOF-native.fmu]
    python build_fmu.py [--native] --parameters FILE.ssv --output MINE.fmu

A build with --parameters needs an --output that is no default build's path: the verbs run
the default builds when no --fmu names one. --output is checked before anything is built
(exit 2 if its folder is a file or cannot be written).

A thin command line over the build routine of the package, harness.building
(also ``python -m harness.building brake``): the slave fmu_src/DiscBrake7DOF.py
with the discbrake7dof package and the slave foundation fmu_src/fmi_slave.py, and
modelDescription.xml rewritten with units, display units, bounds and InitialUnknowns.
The result passes fmpy.validation.validate_fmu with no problems.

--native builds the brake's native C twin instead (harness.building.native_build): the
same variables, its equations generated from the same physics.py, compiled here with the
system C compiler (exit 2 naming what is missing if there is none).
"""
from __future__ import annotations

import sys

from harness.building import cli as _cli
from harness.building.description import (  # noqa: F401  (the build routine, for scripts)
    add_units, parse_bare, patch_brake_description as patch_model_description)
from harness.building.pythonfmu import build_brake as build, build_slave, repack  # noqa: F401


def main(argv=None) -> int:
    return _cli.main(argv, target="brake")


if __name__ == "__main__":
    sys.exit(main())
