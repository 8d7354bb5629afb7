"""Build the FMU from the harness, in a fresh process (a process that already ran an
FMU of the same name would keep running the old code)."""
from __future__ import annotations

import subprocess
import sys
from pathlib import Path

from .paths import DEFAULT_FMU, REPO


def build_fmu(output: str | Path = DEFAULT_FMU) -> Path:
    """Run build_fmu.py in a new interpreter; return the FMU path."""
    output = Path(output)
    proc = subprocess.run([sys.executable, str(REPO / "build_fmu.py"), "--output", str(output)],
                          capture_output=True, text=True)
    if proc.returncode != 0:
        raise RuntimeError(f"build_fmu.py failed:\n{proc.stdout}{proc.stderr}")
    return output


def ensure_fmu(path: str | Path = DEFAULT_FMU, rebuild: bool = False) -> Path:
    """The FMU at path, built first if it is missing (or rebuild is set)."""
    path = Path(path)
    if rebuild or not path.is_file():
        build_fmu(path)
    return path
