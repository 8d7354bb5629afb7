"""Command line of the harness: ``discbrake VERB ...`` or ``python -m harness VERB ...``.

Each verb lives in its own module under harness/commands/ and provides
``register(subparsers)``, which adds a sub-parser whose ``func(args)`` returns the
exit code. Verbs are thin: they parse, call library functions, print, write files.

Exit codes (harness.errors): 0 done, 1 a check failed, 2 unusable input, 3 internal
error (a bug: one line, the traceback with --debug), 130 SIGINT, 143 SIGTERM, 141 the reader
of the output closed the pipe (``| head``: no message).
"""
from __future__ import annotations

import argparse
import importlib
import os
import pkgutil
import re
import signal
import sys
import threading
import traceback
from pathlib import Path

from harness import commands
from harness.options import join_negative_values, value_options


from harness.errors import (EXIT_SIGINT, EXIT_SIGPIPE, EXIT_SIGTERM, INTERNAL_ERROR,
                            UNUSABLE_INPUT, Terminated, UsageError)

__all__ = ["main", "run", "build_parser", "UsageError"]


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


class _VersionAction(argparse.Action):
    """--version, read from the installed metadata only when asked (importlib.metadata is a
    tenth of a second of every start-up otherwise)."""

    def __call__(self, parser, namespace, values, option_string=None):
        print(_version())
        parser.exit()


def build_parser(verb: str | None = None) -> argparse.ArgumentParser:
    """The command line's parser: every verb's sub-parser, or with `verb` (the first word of
    a command line) that verb's only, without importing the other verbs' modules (a fifth of
    the parser's time at each start, issue 25). A `verb` that names no verb module gets every
    verb's parser, so that its error lists them all."""
    parser = argparse.ArgumentParser(
        prog="discbrake",
        description="DiscBrake7DOF: build, run and check the 7-DOF disc-brake squeal FMU.")
    parser.add_argument("--version", action=_VersionAction, nargs=0,
                        help="show the versions of discbrake, fmpy and pythonfmu and exit")
    sub = parser.add_subparsers(dest="verb", metavar="VERB")
    sub.required = True
    names = sorted(info.name for info in pkgutil.iter_modules(commands.__path__))
    own = verb.replace("-", "_") if verb else None
    for name in ([own] if own in names else names):
        module = importlib.import_module(f"{commands.__name__}.{name}")
        module.register(sub)
    if verb is not None and own in names and verb not in sub.choices:
        return build_parser()  # the module registers another name: the whole parser
    for verb_parser in sub.choices.values():  # the modules' docstrings: ``discbrake VERB``: ...
        text = re.sub(r"^``discbrake [^`]*``:\s*", "", verb_parser.description or "")
        verb_parser.description = text[:1].upper() + text[1:]
    return parser



def _remove_stale_results(argv: list[str]) -> None:
    """After a usage error, delete the verdict files an earlier run of the verb left where
    this run would have written them (a verb module's ``stale_results(argv)``), so that a
    CI step that exits 2 never leaves a stale passing junit.xml behind."""
    if not argv:
        return
    try:
        module = importlib.import_module(f"{commands.__name__}.{argv[0].replace('-', '_')}")
    except ImportError:
        return
    from harness.presentation.results import remove_stale

    if hasattr(module, "stale_results"):
        remove_stale(module.stale_results(argv[1:]))


def _silence_stdout() -> None:
    """Point stdout at /dev/null so that flushing it at exit raises no second BrokenPipeError."""
    try:
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
    except (OSError, ValueError, AttributeError):  # no real file behind stdout (tests)
        pass


def run_record(args, argv) -> dict:
    """What a result folder's manifest records of the run: the command line, the versions,
    the brake (every value with its source: harness.brake.Brake.record) and the FMU builds
    the verb ran (path, GUID, pythonfmu or native, FMI version)."""
    import platform
    from importlib.metadata import PackageNotFoundError, version

    def _v(dist):
        try:
            return version(dist)
        except PackageNotFoundError:
            return None

    rec = {"command_line": ["discbrake", *argv],
           "versions": {"discbrake7dof": _v("discbrake7dof"), "fmpy": _v("fmpy"),
                        "pythonfmu": _v("pythonfmu"), "numpy": _v("numpy"), "scipy": _v("scipy"),
                        "python": platform.python_version()}}
    brake = getattr(args, "_brake_object", None)
    if brake is not None:
        rec["brake"] = brake.record()
    fmus = []
    from harness.presentation.staging import staged_path

    for path in getattr(args, "_fmus_used", ()):
        from harness.brake import Build

        try:  # a build the verb wrote into its result folder is still in the staging folder
            rec_fmu = {**Build.read(staged_path(path)).record(), "path": str(Path(path).absolute())}
        except Exception:  # noqa: BLE001 - a build that went away: its path is still worth keeping
            fmus.append({"path": str(path)})
            continue
        try:  # the brake the build carries in its start values (a vehicle FMU carries none)
            from harness.brake import Brake
            from harness.simulation.fmu import fmu_brake

            carried = Brake.of(fmu_brake(staged_path(path)))
            rec_fmu["brake"] = {"is_paper": carried.is_paper, "differs": carried.differences()}
        except Exception:  # noqa: BLE001 - not a brake FMU
            pass
        fmus.append(rec_fmu)
    rec["fmus"] = fmus
    return rec


#: the signals this process's handlers saw during a run: one whose exception Python dropped
#: (raised inside a callback it ignores, an import that turned it into an ImportError) still
#: ends the run as interrupted, before its results are committed
_SEEN: list = []


def _on_sigterm(signum, frame):
    _SEEN.append(signum)
    raise Terminated()


def _on_sigint(signum, frame):
    _SEEN.append(signum)
    raise KeyboardInterrupt


def _interrupted_code(what: str, signum: int, after_commit: bool, code: int) -> int:
    """The exit code and the one line for an interruption; after_commit: the signal came when
    the result folders were already in place (whole): the run is done, and says so."""
    name = "SIGINT" if signum == signal.SIGINT else "SIGTERM"
    if after_commit:
        print(f"{what}: {name} arrived after the result was written; the run is complete",
              file=sys.stderr)
        return code
    verb = "interrupted" if signum == signal.SIGINT else "terminated"
    print(f"{what}: {verb} ({name}); workers stopped, no result written", file=sys.stderr)
    return EXIT_SIGINT if signum == signal.SIGINT else EXIT_SIGTERM


def main(argv=None) -> int:
    """Parse argv, run the verb, return its exit code (see the module docstring).

    SIGTERM is turned into ``Terminated`` in the main thread, so that a CI timeout
    unwinds the verb like Ctrl-C does: every ``with`` block closes its pool, cluster
    and temporary folder on the way out, and no result file is left half-written.
    """
    argv = sys.argv[1:] if argv is None else list(argv)
    parser = build_parser(argv[0] if argv and not argv[0].startswith("-") else None)
    try:
        args = parser.parse_args(join_negative_values(argv, value_options(parser)))
    except SystemExit as exc:  # argparse's usage errors (2) and --help/--version (0)
        code = int(exc.code or 0) if not isinstance(exc.code, str) else UNUSABLE_INPUT
        if code != 0:
            _remove_stale_results(argv)
        return code
    debug = getattr(args, "debug", False)
    previous = {}
    _SEEN.clear()
    if threading.current_thread() is threading.main_thread():
        previous = {signal.SIGTERM: signal.signal(signal.SIGTERM, _on_sigterm)}
        if signal.getsignal(signal.SIGINT) is signal.default_int_handler:
            previous[signal.SIGINT] = signal.signal(signal.SIGINT, _on_sigint)
    what = f"discbrake {args.verb}"
    moved: list = []   # staging.commit: the result folders are in place
    code = 0
    from harness.presentation import staging

    from harness import units
    from harness.options import check_plausible

    try:
        if getattr(args, "output_dir", None):  # an impossible output is refused before any work
            from harness.options import result_path

            result_path(args, args.verb)
        check_plausible(args)
        with units.implausible_allowed(getattr(args, "allow_implausible", False)):
            if hasattr(args, "overrides"):  # a verb that works on a brake: resolved here, once
                from harness.brake import resolve

                print(resolve(args, args.verb).headline(), flush=True)
            code = int(args.func(args) or 0)
        if _SEEN:  # a signal whose exception was dropped on the way: the run was interrupted
            raise KeyboardInterrupt if _SEEN[0] == signal.SIGINT else Terminated()
        # the run is whole (done, or a check failed): its result folders move into place
        staging.commit(getattr(args, "_stages", ()), args.verb, record=run_record(args, argv),
                       moved=moved)
        return code
    except UsageError as exc:
        # an earlier run's verdict must not outlive a run that gives none (validate's junit.xml
        # and validation.json), also when the input is refused before the verb starts
        _remove_stale_results(argv)
        print(f"{what}: error: {exc}", file=sys.stderr)
        if debug:
            traceback.print_exc()
        return UNUSABLE_INPUT
    except FileNotFoundError as exc:  # an input file named on the command line
        print(f"{what}: error: {exc.strerror or exc}: {exc.filename}" if exc.filename else
              f"{what}: error: {exc}", file=sys.stderr)
        return UNUSABLE_INPUT
    except KeyboardInterrupt:
        return _interrupted_code(what, signal.SIGINT, bool(moved), code)
    except BrokenPipeError:
        # the reader of our output went away (discbrake ... | head -1): end quietly, as a
        # command killed by SIGPIPE does; what the run staged is discarded (it did not finish)
        _silence_stdout()
        return EXIT_SIGPIPE
    except Terminated:
        return _interrupted_code(what, signal.SIGTERM, bool(moved), code)
    except Exception as exc:  # a bug of this tool, not the user's input
        if _SEEN:  # what an interruption turned into (numpy's import: an ImportError)
            return _interrupted_code(what, _SEEN[0], False, 0)
        print(f"{what}: internal error: {type(exc).__name__}: {exc} (a bug: please report it; "
              "--debug shows the traceback)", file=sys.stderr)
        if debug:
            traceback.print_exc()
        return INTERNAL_ERROR
    finally:
        # an error or an interrupt: what this run staged goes, earlier results stay as they were
        staging.discard(getattr(args, "_stages", ()))
        for s, handler in previous.items():
            signal.signal(s, handler)


def exit_process(code: int):
    """End the process with exit code `code`, skipping native library destructors.

    pythonfmu 0.7.0's export library runs a destructor at process exit that reads
    freed memory (NTNU-IHB/PythonFMU#229): a process that loaded a pythonfmu FMU may
    abort at exit ("free(): corrupted ...", rc 134) after all its work succeeded,
    which would turn a passed validation into a failed CI step. So the command line
    flushes its streams and leaves with os._exit: the exit code is the verdict.
    """
    fmu = sys.modules.get("harness.simulation.fmu")
    if fmu is not None:  # os._exit runs no finalizer: extracted FMUs go here
        fmu.remove_extracted()
    for stream in (sys.stdout, sys.stderr):
        try:
            stream.flush()
        except (BrokenPipeError, OSError, ValueError):  # a reader that went away
            pass
    os._exit(code)


#: the variables OpenBLAS reads for its number of threads, in its order of precedence
BLAS_THREAD_VARIABLES = ("OPENBLAS_NUM_THREADS", "GOTO_NUM_THREADS", "OMP_NUM_THREADS")


def one_blas_thread(environ=os.environ) -> None:
    """OpenBLAS (numpy's and scipy's BLAS from PyPI) on one thread in the tool's processes,
    unless the user set its thread count: set before numpy is first imported, and inherited
    by the workers, the report's steps and the figure processes.

    The tool's linear algebra is small: 14 x 14 eigenproblems, least-squares fits over a few
    thousand samples, which OpenBLAS computes on one thread whatever it has. Its other threads
    spin after each call, waiting for work, and at start-up: on two cores every process that
    imported numpy spent a tenth of a second of CPU on them (the import 0.23 -> 0.11 s of CPU,
    a time-domain worker's start 0.35 -> 0.22 s; docs/benchmarks.md, issue 25's fifth round)
    taken from the verb's own work running beside it. The parallelism is the tool's own (one
    process per worker). The results are the same numbers."""
    if not any(environ.get(name) for name in BLAS_THREAD_VARIABLES):
        environ["OPENBLAS_NUM_THREADS"] = "1"


def run():
    """Console-script entry point: main() and a clean exit code (see exit_process). A signal
    before main's own handlers are in place (while the arguments are parsed) is one line too,
    not a traceback."""
    one_blas_thread()
    if threading.current_thread() is threading.main_thread():
        signal.signal(signal.SIGTERM, _on_sigterm)
    what = f"discbrake {sys.argv[1]}" if len(sys.argv) > 1 and not sys.argv[1].startswith("-") \
        else "discbrake"
    try:
        code = main()
    except KeyboardInterrupt:
        code = _interrupted_code(what, signal.SIGINT, False, 0)
    except Terminated:
        code = _interrupted_code(what, signal.SIGTERM, False, 0)
    exit_process(code)


if __name__ == "__main__":
    run()
