"""valgrind memcheck of a C host command in a bare environment (env -i), for the native FMUs'
tests (test_native.py, test_native_vehicle.py): no memcheck error, no definite or indirect leak."""
from __future__ import annotations

import os
import shutil
import subprocess

import pytest


def memcheck(args, timeout: float = 600) -> subprocess.CompletedProcess:
    """Run args under valgrind memcheck in `env -i` (skip the test without valgrind); assert a
    clean exit and 0 errors; return the process (its stdout is the host's)."""
    valgrind = shutil.which("valgrind") or ("/usr/bin/valgrind" if os.path.exists("/usr/bin/valgrind")
                                            else None)
    if valgrind is None:
        pytest.skip("valgrind is not installed")
    proc = subprocess.run(["env", "-i", valgrind, "--error-exitcode=99", "--leak-check=full",
                           "--errors-for-leak-kinds=definite,indirect", *args],
                          capture_output=True, text=True, timeout=timeout)
    assert proc.returncode == 0, proc.stderr[-3000:]
    assert "ERROR SUMMARY: 0 errors" in proc.stderr
    return proc
