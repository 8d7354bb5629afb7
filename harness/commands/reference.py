"""``discbrake reference``: (re)generate the reference traces with the independent scipy
integrator (harness.analysis.scipy_reference), never with the FMU."""
from __future__ import annotations

import time
from pathlib import Path

from harness import options
from harness.paths import reference_output_dir
from harness.errors import UsageError


def register(sub):
    p = sub.add_parser("reference", help="generate the reference traces (scipy solve_ivp, not the "
                                         "FMU) in the FMI cross-check layout",
                       parents=[options.COMMON])
    p.add_argument("--cases", nargs="+", metavar="CASE", help="only these cases (default: all)")
    p.add_argument("--output-dir", default=None, metavar="DIR", type=options.given_path("--output-dir"),
                   help="root folder, one sub-folder per case (default: artifacts/reference of "
                        "the checkout; an installed package's set is read-only)")
    p.add_argument("--rtol", type=float, default=None,
                   help="relative tolerance of solve_ivp (default 1e-10)")
    p.add_argument("--list", action="store_true", help="list the cases and exit")
    p.set_defaults(func=_main)


def _main(args) -> int:
    from harness.validation import reference_set

    if args.list:
        for c in reference_set.CASES:
            print(f"{c.name:28s} {c.kind:12s} {c.description}")
        return 0
    rtol = reference_set.REF_RTOL if args.rtol is None else args.rtol
    if not 0 < rtol < 1e-3:
        raise UsageError(f"--rtol must be in (0, 1e-3), got {rtol!r}")
    names = reference_set.select(args.cases, list(reference_set.CASES_BY_NAME))
    root = options.output_dir(args, "reference") if args.output_dir else reference_output_dir()
    for n in names:
        t0 = time.perf_counter()
        folder = reference_set.write_case(reference_set.CASES_BY_NAME[n], root, rtol=rtol)
        size = (folder / reference_set.REF_CSV).stat().st_size
        print(f"{n:28s} -> {folder} ({size / 1e3:.0f} kB, {time.perf_counter() - t0:.1f} s)")
    return 0
