"""The native twin's win64 DLL, run by the win64 C host under wine (Debian's wine64).

There is no Windows machine here: this is how the Windows binary is exercised. A throw-away
wine prefix (``Prefix``: WINEPREFIX in a temporary folder, created by ``wineboot --init``,
its wineserver ended with ``wineserver -k`` when done, the folder removed), a clean environment
(``environment``: PATH, WINEPREFIX, WINEDEBUG=-all, WINEDLLOVERRIDES turning off the Mono and
Gecko installers, TMPDIR inside the temporary folder for wineserver's socket; nothing
inherited), and ``run_c_host`` runs ``importers.c_host_command(..., windows=True)``
through wine and reads its CSV like importers.run_c_host.
"""
from __future__ import annotations

import shutil
import subprocess
import tempfile
import time
from pathlib import Path
from typing import Mapping, Sequence

import numpy as np

#: where Debian's wine64 package puts the loader (it ships no /usr/bin/wine64; the wine
#: package's /usr/bin/wine wrapper is not needed)
DEBIAN_WINE64 = Path("/usr/lib/wine/wine64")
#: the first start of a prefix (wineboot) can take 30-60 s on a slow or busy machine
BOOT_TIMEOUT = 180.0


def wine64() -> str | None:
    """The 64-bit wine loader: wine64 on PATH, Debian's /usr/lib/wine/wine64, or None."""
    found = shutil.which("wine64")
    if found:
        return found
    return str(DEBIAN_WINE64) if DEBIAN_WINE64.is_file() else None


def unavailable_reason() -> str | None:
    """Why the win64 twin cannot be built and run here (None: it can)."""
    from harness.building import native_build

    why = native_build.unavailable_reason()
    if why:
        return why
    if native_build.cross_compiler() is None:
        return f"no {native_build.MINGW} on PATH (apt-get install gcc-mingw-w64-x86-64)"
    if wine64() is None:
        return "no wine64 (apt-get install wine64)"
    return None


def environment(prefix: str | Path, tmpdir: str | Path | None = None) -> dict:
    """All of wine's environment, nothing inherited: the prefix, quiet, no Mono/Gecko prompts;
    tmpdir: where wineserver puts its socket folder (default /tmp, where it would stay)."""
    env = {"PATH": "/usr/bin:/bin", "WINEPREFIX": str(prefix), "WINEDEBUG": "-all",
           "WINEDLLOVERRIDES": "mscoree,mshtml="}
    if tmpdir is not None:
        env["TMPDIR"] = str(tmpdir)
    return env


class Prefix:
    """A wine prefix in a temporary folder, booted on entry (boot_seconds: how long wineboot
    took), its wineserver ended and the folder removed on exit."""

    def __init__(self, boot_timeout: float = BOOT_TIMEOUT):
        self.boot_timeout = boot_timeout
        self.wine = wine64()
        if self.wine is None:
            raise FileNotFoundError("no wine64 (apt-get install wine64)")
        self.boot_seconds = None

    def __enter__(self) -> "Prefix":
        self._tmp = tempfile.TemporaryDirectory(prefix="wineprefix_")
        self.path = Path(self._tmp.name) / "prefix"
        (Path(self._tmp.name) / "tmp").mkdir()
        self.env = environment(self.path, Path(self._tmp.name) / "tmp")
        t0 = time.perf_counter()
        try:
            proc = subprocess.run([self.wine, "wineboot", "--init"], env=self.env, capture_output=True,
                                  text=True, timeout=self.boot_timeout)
        except BaseException:
            self.__exit__(None, None, None)
            raise
        self.boot_seconds = time.perf_counter() - t0
        if proc.returncode != 0:
            self.__exit__(None, None, None)
            raise RuntimeError(f"wineboot failed (exit {proc.returncode}):\n{proc.stderr[-2000:]}")
        return self

    def run(self, args: Sequence[str], timeout: float = 120.0) -> subprocess.CompletedProcess:
        """args (a Windows program and its arguments) under wine in this prefix."""
        return subprocess.run([self.wine, *args], env=self.env, capture_output=True, text=True,
                              timeout=timeout)

    def __exit__(self, *exc) -> None:
        server = Path(self.wine).with_name("wineserver")
        server = str(server) if server.is_file() else shutil.which("wineserver")
        if server:  # this prefix's server only (it lingers a few seconds otherwise)
            subprocess.run([server, "-k"], env=self.env, capture_output=True, timeout=60)
        self._tmp.cleanup()


def run_c_host(prefix: Prefix, fmu_path, start: Mapping[str, float], stop_time: float, step: float,
               outputs: Sequence[str], host: str | Path | None = None,
               workdir: str | Path | None = None) -> np.ndarray:
    """The FMU's binaries/win64 DLL in the win64 C host under wine (host compiled into workdir
    if not given); the table of importers.run_c_host."""
    from harness.simulation import importers

    args = importers.c_host_command(fmu_path, start, stop_time, step, outputs, host, workdir,
                                    windows=True)
    proc = prefix.run(args)
    if proc.returncode != 0:
        raise RuntimeError(f"win64 C host failed under wine (exit {proc.returncode}):\n"
                           f"{proc.stderr[-2000:]}")
    data = np.loadtxt(proc.stdout.splitlines(), delimiter=",", ndmin=2)
    return importers._table(data[:, 0], {k: data[:, i + 1] for i, k in enumerate(outputs)})
