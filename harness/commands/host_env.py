"""``discbrake host-env``: the two export lines a C host (fmuCheck, OMSimulator, your own) needs.

The FMU's binary is pythonfmu's: it embeds the Python of the process it is loaded
into and does not link libpython itself, so a C host needs that libpython preloaded
(LD_PRELOAD) and PYTHONHOME set to the same Python (else the embedded interpreter may
take another Python's standard library and fail in an extension module). The Python
is the one the FMU is built with: the interpreter running this command (the harness
builds the FMU with it), or --python.

    eval "$(discbrake host-env)"
    fmuCheck.linux64 artifacts/DiscBrake7DOF.fmu
    OMSimulator artifacts/system/BrakingQuarterVehicle.ssp

The lines replace any LD_PRELOAD / PYTHONHOME of the shell. No PYTHONPATH is needed:
pythonfmu's package is inside the FMU and the FMU's code is standard library only.
"""
from __future__ import annotations

import shlex
import subprocess
import sys

from harness import options
from harness.errors import UsageError

_QUERY = ("import sys, sysconfig, pathlib; d = sysconfig.get_config_var('LIBDIR'); "
          "n = sysconfig.get_config_var('INSTSONAME') or sysconfig.get_config_var('LDLIBRARY'); "
          "print(pathlib.Path(d or '') / (n or '')); print(sys.base_prefix)")


def register(sub):
    p = sub.add_parser("host-env", help="print the export lines (LD_PRELOAD, PYTHONHOME) a C host "
                                        "needs to load the FMU: eval \"$(discbrake host-env)\"",
                       description=__doc__.split("\n\n")[0], parents=[options.COMMON])
    p.add_argument("--python", metavar="EXE", default=None, type=options.given_path("--python"),
                   help="the Python the FMU was built with, if not the one running this command")
    p.set_defaults(func=_main)


def lines(python: str | None = None) -> list[str]:
    """The two export lines for this interpreter (or the Python executable ``python``)."""
    from pathlib import Path

    if python is None:
        from harness.simulation.importers import libpython

        lib, home = str(libpython()), sys.base_prefix
    else:
        try:
            proc = subprocess.run([python, "-c", _QUERY], capture_output=True, text=True, timeout=60)
        except OSError as exc:
            raise UsageError(f"--python {python}: cannot run it ({exc})") from exc
        if proc.returncode != 0:
            raise UsageError(f"--python {python}: exit {proc.returncode}: {proc.stderr.strip()}")
        answer = proc.stdout.splitlines()
        if len(answer) < 2 or not answer[1].strip():  # /bin/true, /bin/echo: ran, but no Python
            raise UsageError(f"--python {python}: not a Python interpreter (asked for its "
                             f"libpython and prefix, it printed {len(answer)} line(s), not those two)")
        lib, home = answer[:2]
        if not Path(lib).is_file():
            raise UsageError(f"--python {python}: no shared libpython ({lib}); a Python built with "
                             "--enable-shared is needed for C hosts")
    return [f"export LD_PRELOAD={shlex.quote(lib)}", f"export PYTHONHOME={shlex.quote(home)}"]


def _main(args) -> int:
    try:
        out = lines(args.python)
    except FileNotFoundError as exc:  # this interpreter has no shared libpython
        raise UsageError(str(exc)) from exc
    print("\n".join(out))
    return 0
