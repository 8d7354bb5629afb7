"""Build the FMU from the harness, in a fresh process (a process that already ran an
FMU of the same name would keep running the old code)."""
from __future__ import annotations

import subprocess
import sys
from pathlib import Path

from harness.paths import DEFAULT_FMU, REPO


def run_builder(script: str, output: str | Path) -> Path:
    """Run a build script of the repository (build_fmu.py, ...) in a new interpreter."""
    output = Path(output)
    proc = subprocess.run([sys.executable, str(REPO / script), "--output", str(output)],
                          capture_output=True, text=True)
    if proc.returncode != 0:
        raise RuntimeError(f"{script} failed:\n{proc.stdout}{proc.stderr}")
    return output


def build_fmu(output: str | Path = DEFAULT_FMU) -> Path:
    """Run build_fmu.py in a new interpreter; return the FMU path."""
    return run_builder("build_fmu.py", output)


def ensure_built(script: str, path: str | Path, rebuild: bool = False) -> Path:
    """The FMU at path, built by script first if it is missing (or rebuild is set)."""
    path = Path(path)
    if rebuild or not path.is_file():
        run_builder(script, path)
    return path


def ensure_fmu(path: str | Path = DEFAULT_FMU, rebuild: bool = False) -> Path:
    """The brake FMU at path, built first if it is missing (or rebuild is set)."""
    return ensure_built("build_fmu.py", path, rebuild)
