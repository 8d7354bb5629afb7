"""``discbrake reference``: (re)generate the reference traces with the independent scipy
integrator (harness.analysis.scipy_reference), never with the FMU."""
from __future__ import annotations

import os
import time
from pathlib import Path

from harness import options
from harness.paths import reference_output_dir
from harness.errors import UsageError


def register(sub):
    p = sub.add_parser("reference", help="generate the reference traces (scipy solve_ivp, not the "
                                         "FMU) in the FMI cross-check layout",
                       parents=[options.COMMON])
    p.add_argument("--cases", nargs="+", metavar="CASE",
                   help="only these cases, each once (default: all)")
    p.add_argument("--output-dir", default=None, metavar="DIR", type=options.given_path("--output-dir"),
                   help="root folder, one sub-folder per case (default: artifacts/reference of "
                        "the checkout; an installed package's set is read-only)")
    p.add_argument("--rtol", type=float, default=None,
                   help="relative tolerance of solve_ivp (default 1e-10)")
    p.add_argument("--list", action="store_true", help="list the cases and exit")
    p.set_defaults(func=_main)


def _main(args) -> int:
    from harness.presentation.staging import discard, final_path, stage_into
    from harness.validation import reference_set

    if args.list:
        for c in reference_set.CASES:
            print(f"{c.name:28s} {c.kind:12s} {c.description}")
        return 0
    rtol = reference_set.REF_RTOL if args.rtol is None else args.rtol
    if not 0 < rtol < 1e-3:
        raise UsageError(f"--rtol must be in (0, 1e-3), got {rtol!r}")
    twice = sorted({n for n in args.cases or () if args.cases.count(n) > 1})
    if twice:
        raise UsageError(f"--cases {', '.join(twice)} given twice: give each case once")
    names = reference_set.select(args.cases, list(reference_set.CASES_BY_NAME))
    if args.output_dir:  # a result folder of its own: staged, committed by the command line
        root, stages = options.output_dir(args, "reference"), None
    else:  # the set itself: staged beside it, its cases replaced only when all are computed
        target = reference_output_dir()
        why = options.unwritable(target, create_parents=True) or \
            options.unwritable(target / names[0], create_parents=True)
        if why:
            raise UsageError(f"the reference set {target}: {why} (give --output-dir DIR)")
        target.parent.mkdir(parents=True, exist_ok=True)
        stages = []
        root = stage_into(stages, target)
    print("brake: each case's own, the paper's with the case's parameters (its case.json: "
          "'parameters'); the traces are scipy's, not an FMU's", flush=True)
    try:
        for n in names:
            t0 = time.perf_counter()
            folder = reference_set.write_case(reference_set.CASES_BY_NAME[n], root, rtol=rtol)
            size = (folder / reference_set.REF_CSV).stat().st_size
            shown = final_path(folder) if stages is None else target / n
            print(f"{n:28s} -> {shown} ({size / 1e3:.0f} kB, {time.perf_counter() - t0:.1f} s)")
        if stages is not None:
            _replace_cases(root, target, names)
            rest = len(reference_set.CASES) - len(names)
            print(f"reference set {target}: {len(names)} case(s) replaced"
                  + (f", the other {rest} as they were" if rest else ""))
    finally:
        if stages is not None:
            discard(stages)
    return 0


def _replace_cases(staged: Path, target: Path, names) -> None:
    """Move the case folders computed in `staged` into the set `target`, each replacing its
    namesake, the set's other cases untouched; SIGINT/SIGTERM held back meanwhile (moves
    only: milliseconds), so an interrupt finds the set all old or all new."""
    import shutil
    import signal
    import tempfile
    import threading

    main_thread = threading.current_thread() is threading.main_thread()
    mask = signal.pthread_sigmask(signal.SIG_BLOCK, {signal.SIGINT, signal.SIGTERM}) \
        if main_thread else None
    try:
        target.mkdir(exist_ok=True)
        trash = Path(tempfile.mkdtemp(dir=target.parent, prefix=f".{target.name}.old-"))
        try:
            for n in names:
                if (target / n).exists():
                    os.replace(target / n, trash / n)
                os.replace(staged / n, target / n)
        finally:
            shutil.rmtree(trash, ignore_errors=True)
    finally:
        if mask is not None:
            signal.pthread_sigmask(signal.SIG_SETMASK, mask)
