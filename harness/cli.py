"""Command line of the harness: ``discbrake VERB ...`` or ``python -m harness VERB ...``.

Each verb lives in its own module under harness/commands/ and provides
``register(subparsers)``, which adds a sub-parser whose ``func(args)`` returns the
exit code. Verbs are thin: they parse, call library functions, print, write files.

Exit codes: 0 success, 1 a check failed (e.g. validation), 2 unusable input.
"""
from __future__ import annotations

import argparse
import importlib
import os
import pkgutil
import sys

from harness import commands


class UsageError(Exception):
    """Bad input from the command line: printed as 'discbrake: error: ...', exit code 2."""


def _version() -> str:
    from importlib.metadata import PackageNotFoundError, version

    try:
        own = version("discbrake7dof")
    except PackageNotFoundError:  # run from a checkout without installing
        own = "unknown"
    parts = [f"discbrake {own}"]
    for dist in ("fmpy", "pythonfmu"):
        try:
            parts.append(f"{dist} {version(dist)}")
        except PackageNotFoundError:
            parts.append(f"{dist} missing")
    return ", ".join(parts)


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="discbrake",
        description="DiscBrake7DOF: build, run and check the 7-DOF disc-brake squeal FMU.")
    parser.add_argument("--version", action="version", version=_version())
    sub = parser.add_subparsers(dest="verb", metavar="VERB")
    sub.required = True
    for info in sorted(pkgutil.iter_modules(commands.__path__), key=lambda i: i.name):
        module = importlib.import_module(f"{commands.__name__}.{info.name}")
        module.register(sub)
    return parser


def main(argv=None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return int(args.func(args) or 0)
    except (UsageError, ValueError, FileNotFoundError) as exc:
        print(f"discbrake {args.verb}: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        return 130


def exit_process(code: int):
    """End the process with exit code `code`, skipping native library destructors.

    pythonfmu 0.7.0's export library runs a destructor at process exit that reads
    freed memory (NTNU-IHB/PythonFMU#229): a process that loaded a pythonfmu FMU may
    abort at exit ("free(): corrupted ...", rc 134) after all its work succeeded,
    which would turn a passed validation into a failed CI step. So the command line
    flushes its streams and leaves with os._exit: the exit code is the verdict.
    """
    sys.stdout.flush()
    sys.stderr.flush()
    os._exit(code)


def run():
    """Console-script entry point: main() and a clean exit code (see exit_process)."""
    exit_process(main())


if __name__ == "__main__":
    run()
