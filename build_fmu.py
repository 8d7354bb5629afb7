#!/usr/bin/env python3
"""Build the DiscBrake7DOF FMU (FMI 2.0 Co-Simulation) with pythonfmu.

    python build_fmu.py [--output artifacts/DiscBrake7DOF.fmu]

A thin command line over the build routine of the package, harness.simulation.build
(also ``python -m harness.simulation.build brake``): the slave fmu_src/DiscBrake7DOF.py
with the discbrake7dof package and the slave foundation fmu_src/fmi_slave.py, and
modelDescription.xml rewritten with units, display units, bounds and InitialUnknowns.
The result passes fmpy.validation.validate_fmu with no problems.
"""
from __future__ import annotations

import sys

from harness.simulation.build import (  # noqa: F401  (the build routine, for scripts)
    add_units, build_brake as build, build_slave, parse_bare, repack,
    patch_brake_description as patch_model_description)
from harness.simulation import build as _build


def main(argv=None) -> int:
    return _build.main(argv, target="brake")


if __name__ == "__main__":
    sys.exit(main())
