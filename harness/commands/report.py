"""``discbrake report``: the main job on built-in defaults.

Builds the FMU (in a fresh process), runs the paper's stability map with its
time-domain confirmation through the FMU, the paper's three time histories and the
validation against the committed reference traces, and writes a Markdown report
with the figures into artifacts/report/. Every step is one of the other verbs,
called with its defaults, so the report shows exactly what a user would get.
"""
from __future__ import annotations

import contextlib
import io
import os
import sys
import time
from pathlib import Path

from harness.simulation.build import build_fmu
from harness.paths import ARTIFACTS, ensure_dir


class _Tee(io.TextIOBase):
    """Write to the terminal and keep a copy for the report."""

    def __init__(self, stream):
        self.stream, self.copy = stream, io.StringIO()

    def write(self, s):
        self.stream.write(s)
        self.copy.write(s)
        return len(s)

    def flush(self):
        self.stream.flush()


def _step(title: str, argv: list, log: list) -> int:
    from harness.cli import main

    print(f"\n== {title}: discbrake {' '.join(argv)}", flush=True)
    tee = _Tee(sys.stdout)
    t0 = time.perf_counter()
    with contextlib.redirect_stdout(tee):
        code = main(argv)
    log.append((title, argv, code, time.perf_counter() - t0, tee.copy.getvalue()))
    return code


def _figures(folder: Path, report_dir: Path) -> list:
    return [os.path.relpath(p, report_dir) for p in sorted(folder.rglob("*.png"))]


def make_report(out: Path = ARTIFACTS, fmu: Path | None = None, validate: bool = True) -> int:
    """Run the main job into folder `out`; return the worst exit code of its steps."""
    out = ensure_dir(out)
    report_dir = ensure_dir(out / "report")
    fmu = Path(fmu) if fmu else out / "DiscBrake7DOF.fmu"
    print(f"== build: {build_fmu(fmu)}")
    log: list = []
    _step("Stability map and time-domain confirmation",
          ["stability", "--time-domain", "--fmu", str(fmu), "--output-dir", str(out / "stability")], log)
    _step("Time histories of the paper's cases", ["history", "--fmu", str(fmu), "--output-dir",
                                                   str(out / "history")], log)
    if validate:
        _step("Validation against the reference traces",
              ["validate", str(fmu), "--output-dir", str(out / "validation")], log)

    lines = ["# DiscBrake7DOF report", "",
             f"FMU: `{fmu}`, built {time.strftime('%Y-%m-%d %H:%M:%S %Z')}.", ""]
    for title, argv, code, wall, text in log:
        verdict = "ok" if code == 0 else f"exit code {code}"
        lines += [f"## {title}", "", f"`discbrake {' '.join(argv)}` ({wall:.1f} s, {verdict})", "",
                  "```", text.rstrip(), "```", ""]
        folder = Path(argv[argv.index("--output-dir") + 1])
        lines += [f"![{Path(f).stem}]({f})" for f in _figures(folder, report_dir)] + [""]
    path = report_dir / "README.md"
    path.write_text("\n".join(lines))
    print(f"\nwrote {path}")
    return max([code for _, _, code, _, _ in log] + [0])


def register(sub):
    p = sub.add_parser("report", help="main job: build the FMU, stability map, time histories, "
                                      "validation; report in artifacts/report/")
    p.add_argument("--output-dir", type=Path, default=ARTIFACTS,
                   help="root folder of the outputs (default artifacts/)")
    p.add_argument("--no-validate", action="store_true", help="skip the reference-trace validation")
    p.set_defaults(func=_main)


def _main(args) -> int:
    return make_report(args.output_dir, validate=not args.no_validate)
