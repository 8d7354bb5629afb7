"""Where things live: the FMU sources, the reference set, the built FMUs and the artifacts.

Read-only inputs (the FMU sources, the committed reference set, the C host source) come
with the package: in a wheel they are package data (harness/fmu_src/, harness/reference/,
harness/simulation/c_host/); in a checkout (editable install, or run from the checkout)
they are the checkout's fmu_src/, artifacts/reference/ and harness/simulation/c_host/.
Generated files go to $DISCBRAKE_ARTIFACTS if set, else to ./artifacts of the current
working directory (at the root of a checkout: the checkout's artifacts/).
"""
from __future__ import annotations

import os
from pathlib import Path

PACKAGE = Path(__file__).resolve().parent
"""The harness package folder."""


def _checkout() -> Path | None:
    root = PACKAGE.parent
    if (root / "pyproject.toml").is_file() and (root / "fmu_src").is_dir():
        return root
    return None


REPO = _checkout()
"""The repository checkout the harness runs from, or None for an installed package."""


def _data(packaged: str, in_checkout: str) -> Path:
    """Package data `packaged` (under the harness folder) of a wheel, else the checkout's."""
    path = PACKAGE / packaged
    if path.is_dir() or REPO is None:
        return path
    return REPO / in_checkout


FMU_SRC = _data("fmu_src", "fmu_src")
"""The FMU sources: the slaves, the foundation they share, the discbrake7dof package and
the vehicle model."""

REFERENCE_DIR = _data("reference", "artifacts/reference")
"""The committed reference traces, one folder per case (FMI cross-check layout)."""

ARTIFACTS = Path(os.environ.get("DISCBRAKE_ARTIFACTS") or Path.cwd() / "artifacts").absolute()
"""Output folder for generated files: $DISCBRAKE_ARTIFACTS, else ./artifacts."""

DEFAULT_FMU = ARTIFACTS / "DiscBrake7DOF.fmu"
"""Where the brake FMU is built by default."""

DEFAULT_NATIVE_FMU = ARTIFACTS / "DiscBrake7DOF-native.fmu"
"""Where the native C twin of the brake FMU is built by default (build_fmu.py --native)."""

DEFAULT_VEHICLE_FMU = ARTIFACTS / "QuarterVehicle.fmu"
"""Where the quarter-vehicle FMU is built by default."""

DEFAULT_NATIVE_VEHICLE_FMU = ARTIFACTS / "QuarterVehicle-native.fmu"
"""Where the native C build of the quarter vehicle goes by default (build_vehicle_fmu.py --native)."""


def reference_output_dir() -> Path:
    """Where `discbrake reference` writes by default: the checkout's committed set, or
    artifacts/reference for an installed package (whose data is read-only)."""
    return REFERENCE_DIR if REPO is not None else ARTIFACTS / "reference"


def ensure_dir(path: Path) -> Path:
    path = Path(path)
    path.mkdir(parents=True, exist_ok=True)
    return path
