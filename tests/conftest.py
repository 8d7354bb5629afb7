"""Shared fixtures: one fresh FMU build per test session, in its own folder.

The build runs in a subprocess: a process that already ran an FMU with the same
module name keeps running the old code.
"""
from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parent.parent


@pytest.fixture(scope="session")
def fmu_path(tmp_path_factory) -> Path:
    """A freshly built DiscBrake7DOF.fmu (built once per session)."""
    out = tmp_path_factory.mktemp("fmu") / "DiscBrake7DOF.fmu"
    proc = subprocess.run([sys.executable, str(REPO / "build_fmu.py"), "--output", str(out)],
                          capture_output=True, text=True)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    return out


@pytest.fixture(scope="session")
def runner(fmu_path):
    """One FMURunner (extracted FMU + instance) shared by a session's tests."""
    from harness.fmu import FMURunner

    r = FMURunner(fmu_path)
    yield r
    r.close()
