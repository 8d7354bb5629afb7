"""Command line of the harness: ``discbrake VERB ...`` or ``python -m harness VERB ...``.

Each verb lives in its own module under harness/commands/ and provides
``register(subparsers)``, which adds a sub-parser whose ``func(args)`` returns the
exit code. Verbs are thin: they parse, call library functions, print, write files.

Exit codes: 0 success, 1 a check failed (e.g. validation), 2 unusable input.
"""
from __future__ import annotations

import argparse
import importlib
import pkgutil
import sys

from . import commands


class UsageError(Exception):
    """Bad input from the command line: printed as 'discbrake: error: ...', exit code 2."""


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="discbrake",
        description="DiscBrake7DOF: build, run and check the 7-DOF disc-brake squeal FMU.")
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


if __name__ == "__main__":
    sys.exit(main())
