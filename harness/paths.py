"""Where things live: the repository, the built FMU, the reference set and the artifacts."""
from __future__ import annotations

import os
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent
"""The repository checkout (the harness is installed editable, or run from the checkout)."""

ARTIFACTS = Path(os.environ.get("DISCBRAKE_ARTIFACTS", REPO / "artifacts"))
"""Output folder for generated files (override with DISCBRAKE_ARTIFACTS)."""

DEFAULT_FMU = ARTIFACTS / "DiscBrake7DOF.fmu"
"""Where build_fmu.py writes the FMU by default."""

REFERENCE_DIR = REPO / "artifacts" / "reference"
"""The committed reference traces, one folder per case (FMI cross-check layout)."""


def ensure_dir(path: Path) -> Path:
    path = Path(path)
    path.mkdir(parents=True, exist_ok=True)
    return path
