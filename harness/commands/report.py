"""``discbrake report``: the main job on built-in defaults.

Builds the FMU (in a fresh process), runs the paper's stability map with its
time-domain confirmation through the FMU, the paper's three time histories and the
validation against the committed reference traces, and writes a Markdown report
with the figures into artifacts/report/. Every step is one of the other verbs,
called with its defaults, so the report shows exactly what a user would get.
"""
from __future__ import annotations

import json
import math
import os
import sys
import time
from pathlib import Path

from harness.building.pythonfmu import build_fmu
from harness import options
from harness.presentation.staging import final_path
from harness.paths import ARTIFACTS, ensure_dir


class _Steps:
    """The report's verb steps, each a ``discbrake`` in a process of its own, at most `jobs` at
    a time (the machine's cores): the histories and the validations need one core or two each
    and do not depend on each other, so they run side by side instead of one after another.

    ``start`` begins a step when a slot is free (a step of `weight` 2, with two workers of its
    own, waits for both; one of weight 0, a small fraction of a core, starts at once beside
    the others); ``wait`` waits for every step. Each step's output is kept in a file and
    shown whole when the step ends, in the order the steps were started, so the report's
    "Output of the steps" reads as it did when they ran one by one (`shown` rewrites a step's
    paths as they are once the report's folder is in place). A step's stderr (warnings,
    errors, progress bars) goes to the terminal as it comes; progress bars of steps side by
    side would interleave, so only a step that runs alone shows one (with progress=True), and
    the argv recorded for the report is the one a user would type (without --no-progress). A
    Ctrl-C or SIGTERM (Terminated) while waiting ends every running step (SIGTERM: each removes
    what it staged) before it is raised on.
    """

    def __init__(self, log: list, jobs: int, progress: bool, shown=lambda text: text):
        import tempfile

        self.log, self.jobs, self.progress, self.shown = log, max(1, jobs), progress, shown
        self.running: list = []     # [title, argv, weight, Popen, t0, output file]
        self.done: dict = {}        # index -> (title, argv, code, wall, text)
        self.order: list = []
        self.tmp = tempfile.TemporaryDirectory(prefix="discbrake-report-")

    def _used(self) -> int:
        return sum(w for _, _, w, proc, _, _ in self.running if proc.poll() is None)

    def _reap(self, block: bool) -> None:
        import subprocess

        while True:
            for entry in list(self.running):
                title, argv, w, proc, t0, out = entry
                code = proc.poll()
                if code is None:
                    continue
                wall = time.perf_counter() - t0
                out.seek(0)
                text = out.read()
                out.close()
                self.running.remove(entry)
                # a step killed by a signal (negative code) is an internal error of the report
                self.done[id(entry)] = (title, argv, code if code >= 0 else 3, wall, text)
            self._flush()
            if not block or not self.running:
                return
            try:
                self.running[0][3].wait(timeout=0.05)
            except subprocess.TimeoutExpired:
                pass

    def _flush(self) -> None:
        """Show the finished steps at the head of the start order."""
        while self.order and self.order[0] in self.done:
            title, argv, code, wall, text = self.done.pop(self.order.pop(0))
            text = self.shown(text)
            print(f"\n== {title}: discbrake {' '.join(argv)} ({wall:.1f} s)", flush=True)
            sys.stdout.write(text)
            sys.stdout.flush()
            self.log.append((title, argv, code, wall, text))

    def start(self, title: str, argv: list, weight: int = 1) -> None:
        import subprocess

        from harness.simulation import interrupts

        weight = min(weight, self.jobs)
        while self._used() + weight > self.jobs:
            self._reap(block=False)
            if self._used() + weight > self.jobs:
                time.sleep(0.05)
        out = open(Path(self.tmp.name) / f"step{len(self.log) + len(self.order)}.txt", "w+",
                   encoding="utf-8", errors="replace")
        alone = weight >= self.jobs
        cmd = [sys.executable, "-m", "harness", *argv,
               *([] if self.progress and alone else ["--no-progress"])]
        # started and recorded, or neither: a signal meanwhile is acted on after (not a mask:
        # the child would inherit it and never see the SIGTERM that stop() sends)
        with interrupts.deferred():
            proc = subprocess.Popen(cmd, stdout=out, env={**os.environ, "PYTHONUNBUFFERED": "1"})
            entry = [title, argv, weight, proc, time.perf_counter(), out]
            self.running.append(entry)
            self.order.append(id(entry))
        print(f"== started: {title}", flush=True)

    def wait(self) -> None:
        self._reap(block=True)

    def stop(self) -> None:
        """End every running step (SIGTERM, then SIGKILL after 10 s) and wait for it."""
        import subprocess

        for _, _, _, proc, _, _ in self.running:
            if proc.poll() is None:
                proc.terminate()
        for _, _, _, proc, _, out in self.running:
            try:
                proc.wait(timeout=10)
            except subprocess.TimeoutExpired:
                proc.kill()
                proc.wait()
            out.close()
        self.running.clear()

    def __enter__(self):
        return self

    def __exit__(self, kind, exc, tb):
        if kind is not None:
            self.stop()
        self.tmp.cleanup()
        return False


def _figures(folder: Path, report_dir: Path) -> list:
    return [os.path.relpath(p, report_dir) for p in sorted(folder.rglob("*.png"))]


# --------------------------------------------------------------------------- report tables
# The result tables the documentation points at (docs/README.md: "current results"): built
# from what the steps wrote, so that no number in them is typed by hand.

def _md_table(header: list, rows: list) -> list:
    out = ["| " + " | ".join(str(h) for h in header) + " |", "|" + "---|" * len(header)]
    out += ["| " + " | ".join(str(c) for c in row) + " |" for row in rows]
    return out


def _g(x, digits: int = 4) -> str:
    if x is None or (isinstance(x, float) and not math.isfinite(x)):
        return "–" if x is None else str(x)
    return f"{x:.{digits}g}"


def table3_lines(p) -> list:
    """The model of brake p beside the paper's Table 3 (eigenvalues); for another brake than
    the paper's, one sentence saying why it is not compared (harness.paper.comparable)."""
    from harness.analysis import boundary
    from harness.paper import NOT_COMPARED, comparable

    if not comparable(p):
        return ["## Table 3", "", f"{NOT_COMPARED}.", ""]
    comp = boundary.compare_table3(p)
    grid, paper = comp.grid, comp.grid.paper()
    lines = ["## Table 3: the model beside the paper", "",
             f"Unstable eigenvalues of the linearization (default parameters): the model agrees "
             f"with the paper's Table 3 in **{comp.agree} of {comp.total} cells**. Each cell shows "
             "the model's count; where the paper differs, its count follows in parentheses.", ""]
    rows = []
    for i, v in enumerate(grid.speeds):
        cells = []
        for j in range(len(grid.forces)):
            m, q = int(grid.n_unstable[i, j]), int(paper[i, j])
            cells.append(str(m) if m == q else f"**{m}** ({q})")
        rows.append([f"{v:g}"] + cells)
    from harness import units

    lines += _md_table(["rpm \\ N (MPa)"] + [f"{f:g} ({units.mpa_from_pa(units.pressure_from_force(f, p)):.2f})"
                                             for f in grid.forces], rows) + [""]
    lines += ["The count is the number of eigenvalues with a positive real part: 0 stable; 2 one "
              "unstable mode (a complex pair, the in-phase tangential mode near 78 Hz); 4 and 6 "
              "a second and third mode unstable too. Columns: clamp force on each lining [N] and "
              "the line pressure that gives it with this brake's piston area.", ""]
    if comp.differing:
        lines += ["The differing cells, with the model's own boundary at that speed (the force "
                  "at which it reaches the larger of the two counts):", ""]
        rows = []
        for d in comp.differing:
            side = "above" if d.F > d.critical_force else "below"
            where = (f"{abs(d.margin) * 100:.1f} % {side}" if math.isfinite(d.margin) else "–")
            reach = (f"{d.level} unstable from {d.critical_force:.1f} N"
                     if math.isfinite(d.critical_force) and d.critical_force > 0
                     else boundary.boundary_words(d).removeprefix("the model "))
            rows.append([f"{d.rpm:g} rpm, {d.F:g} N", d.paper, d.model, f"{d.growth_rate:+.4g}",
                         reach, where])
        lines += _md_table(["cell", "paper", "model", "growth rate [1/s]", "model's boundary",
                            "cell vs boundary"], rows) + [""]
    return lines


def sensitivity_lines(p, F: float = 1000.0, rpm: float = 150.0, n_top: int = 6) -> list:
    """What moves the boundary of brake p at (F [N], rpm): the largest analytic sensitivities
    (harness.analysis.sensitivity; a few eigenvalue solves, well under a second)."""
    from harness.analysis import sensitivity as S
    from harness.analysis.braking import critical_force_words, critical_speed_words
    from harness.presentation.sensitivity_plots import table_rows

    s = S.at_point(F, rpm, p)
    lines = ["## What moves the boundary: sensitivities", "",
             f"At {F:g} N and {rpm:g} rpm (the paper's unstable case) the least stable eigenvalue "
             f"has real part {s.growth_rate:+.4g} 1/s at {s.frequency:.1f} Hz; "
             + (f"the critical force at this speed is {s.critical_force:.1f} N"
                if math.isfinite(s.critical_force) and s.critical_force > 0 else
                f"at this speed: {critical_force_words(s.critical_force)}")
             + (f" and the critical speed at this force {s.critical_speed:.1f} rpm"
                if math.isfinite(s.critical_speed) and s.critical_speed > 0 else
                f"; at this force: {critical_speed_words(s.critical_speed, F, p)}")
             + ". The largest first-order effects of the parameters "
             "(analytic, `discbrake sensitivity`), ranked by the critical force's elasticity "
             "(% per %; a positive one raises the force at which squeal begins):", ""]
    rows = [[f"`{n}`", _g(g, 4), _g(ef, 3), _g(ev, 3)] for _, n, _, _, g, ef, ev, _ in
            table_rows(s)[:n_top]]
    lines += _md_table(["parameter", "d Re λ / d ln p [1/s]", "elasticity of F_crit",
                        "elasticity of v_crit"], rows) + [""]
    return lines


def time_domain_lines(csv_path: Path) -> list:
    """Counts of the time-domain confirmation and every cell that is not a plain agreement."""
    import csv

    lines = ["## Time-domain confirmation through the FMU", ""]
    if not csv_path.is_file():
        return lines + [f"No `{csv_path.name}`: the time-domain sweep did not run.", ""]
    with open(csv_path, newline="") as f:
        rows = list(csv.reader(f))
    header, body = rows[0], rows[1:]
    if "agreement" not in header:
        return lines + [f"`{csv_path.name}` has no `agreement` column (columns: "
                        f"{', '.join(header)}).", ""]
    k = header.index("agreement")
    counts = {s: sum(1 for r in body if r[k] == s) for s in ("agree", "marginal", "disagree")}
    decided = len(body) - counts["marginal"]
    lines += [f"{len(body)} cells run through the FMU from rest: **{counts['agree']} of {decided} "
              f"decided cells agree** with the eigenvalue verdict, {counts['disagree']} disagree, "
              f"{counts['marginal']} are marginal (the eigenvalue growth rate is too small for the "
              "amplitude to change by 2x within the run; not forced into a verdict).", ""]
    odd = [r for r in body if r[k] != "agree"]
    if odd:
        keep = [i for i, h in enumerate(header) if any(r[i] for r in odd)]
        lines += [f"Cells that are not a plain agreement (columns as in `{csv_path.name}`):", ""]
        lines += _md_table([header[i] for i in keep],
                           [[_cell(r[i]) for i in keep] for r in odd]) + [""]
    return lines


def _cell(text: str) -> str:
    try:
        return _g(float(text), 5)
    except ValueError:
        return text.replace("|", "\\|")


VALIDATION_TABLE = "validation_checks.md"
"""The full validation tables (every check of every signal), beside the report's README.md."""


def _use_of_tolerance(c: dict) -> float:
    """How much of its tolerance a check uses: error / tolerance (a died-out signal: its final
    RMS over the floor; a run that failed or a signal missing: inf; a signal at rest: 0 if it
    stayed at rest, else inf). Below 1 passes."""
    if c.get("metric") == "run":
        return math.inf
    err = c.get("error")
    if err is None:
        err = c.get("result")
    tol = c.get("tolerance")
    if err is None or tol is None:
        return math.inf if not c.get("passed") else 0.0
    if tol == 0:
        return 0.0 if c.get("passed") else math.inf
    return float(err) / float(tol)


def validation_lines(json_path: Path, full_table: Path | None = None) -> list:
    """The verdict of every case and its check closest to its tolerance; the full tables
    (every check, the FMU's figures beside the reference's) go to full_table, linked by name
    (it lies beside the report), or follow when full_table is None."""
    lines = ["## Validation against the reference traces", ""]
    if not json_path.is_file():
        return lines + [f"No `{json_path.name}`: the validation did not run.", ""]
    data = json.loads(json_path.read_text())
    checks = data.get("checks", [])
    n_fail = sum(1 for c in checks if not c.get("passed"))
    verdict = "PASSED" if data.get("passed") else f"FAILED ({n_fail} of {len(checks)} checks)"
    tol = data.get("tolerances", {})
    cases = list(dict.fromkeys([*data.get("cases", []), *(c.get("case") for c in checks)]))
    lines += [f"**{verdict}**: {len(checks)} checks in {len(cases)} cases "
              f"against `{_shown_path(data.get('reference_dir', '?'))}`"
              + (f", overrides {data['overrides']}" if data.get("overrides") else "") + ". "
              "Per case: its verdict and the check that comes closest to its tolerance (error / "
              "tolerance; below 1 passes). Tolerances in `harness/validation/tolerances.json` "
              "(docs/numerics.md)."
              + (f" Every check of every signal, and the FMU beside the scipy reference: "
                 f"[{full_table.name}]({full_table.name})." if full_table is not None else ""), ""]
    if data.get("brake_note"):  # another brake than the references': its failure says so
        lines += [f"**{data['brake_note']}**", ""]
    rows = []
    for case in cases:
        own = [c for c in checks if c.get("case") == case]
        if not own:
            rows.append([case, "**no checks**", "", "", ""])
            continue
        failed = [c for c in own if not c.get("passed")]
        worst = max(own, key=_use_of_tolerance)
        u = _use_of_tolerance(worst)
        what = (f"`{worst.get('signal')}` {worst.get('metric')}"
                + (f": {worst.get('note')}" if worst.get("metric") == "run" else ""))
        rows.append([case, "passed" if not failed else f"**FAILED ({len(failed)})**",
                     f"{len(own) - len(failed)} of {len(own)}", what,
                     _g(u, 2) if math.isfinite(u) else "–"])
    lines += _md_table(["case", "verdict", "checks passed", "closest to its tolerance",
                        "error / tolerance"], rows) + [""]
    full = _validation_full_lines(checks, tol)
    if full_table is None:
        return lines + full
    full_table.write_text("\n".join(["# Validation against the reference traces: every check", "",
                                     f"**{verdict}** (`{_shown_path(data.get('reference_dir', '?'))}`)."
                                     " Each cell is the error and, for a failed check, the "
                                     "tolerance.", ""] + full))
    return lines


def _validation_full_lines(checks: list, tol: dict) -> list:
    """Every check of every signal, and the FMU beside the reference (the full tables)."""
    lines = ["The checks: "
             "**nrmse** the pointwise difference over the judged window, relative to the "
             "reference's range; **rms_final** the RMS over the final window; **frequency** the "
             "dominant frequency; **growth_rate** the envelope's growth rate [1/s]; **tube** "
             "fmpy's tube test (`fmpy.util.validate_signal`), reported but loose for vibration; "
             "'died out': the reference signal has decayed to rounding, so only its smallness is "
             "checked.", ""]
    metrics_order = []
    by = {}
    for c in checks:
        if c.get("metric") not in metrics_order:
            metrics_order.append(c.get("metric"))
        by.setdefault((c.get("case"), c.get("signal")), {})[c.get("metric")] = c
    rows = []
    for (case, signal), ms in by.items():
        cells = []
        for m in metrics_order:
            c = ms.get(m)
            if c is None:
                cells.append("")
                continue
            err = "died out" if c.get("error") is None and m != "run" else _g(c.get("error"), 2)
            if m == "run":
                err = c.get("note", "")
            cells.append(f"{err} ok" if c.get("passed") else f"**FAIL {err} > {_g(c.get('tolerance'), 2)}**")
        rows.append([case, signal] + cells)
    heads = [f"{m} (≤ {_g(_tolerance(tol, m), 2)})" if _tolerance(tol, m) is not None else m
             for m in metrics_order]
    lines += _md_table(["case", "signal"] + heads, rows) + [""]
    side = [(case, signal, ms) for (case, signal), ms in by.items()
            if ms.get("rms_final", {}).get("reference") is not None and "frequency" in ms]
    if side:
        lines += ["The FMU beside the scipy reference, for every signal that has not died out "
                  "(final-window RMS and dominant frequency; nrmse: the pointwise error, see "
                  "docs/numerics.md for its window):", ""]
        rows = []
        for case, signal, ms in side:
            r, f, e = ms["rms_final"], ms.get("frequency", {}), ms.get("nrmse", {})
            rows.append([case, signal, f"{_g(r.get('result'), 7)} / {_g(r.get('reference'), 7)}",
                         _g(r.get("error"), 2),
                         f"{_g(f.get('result'), 7)} / {_g(f.get('reference'), 7)}",
                         _g(f.get("error"), 2), _g(e.get("error"), 2)])
        lines += _md_table(["case", "signal", "RMS FMU / reference", "rel. diff.",
                            "frequency [Hz] FMU / reference", "rel. diff.", "nrmse"], rows) + [""]
    return lines


def _shown_path(path: str) -> str:
    """A path relative to the current folder when it lies inside it (the repository)."""
    try:
        return str(Path(path).resolve().relative_to(Path.cwd().resolve()))
    except ValueError:
        return str(path)


def _tolerance(tol: dict, metric: str):
    entry = tol.get(metric)
    if isinstance(entry, dict) and len(entry) == 1:
        return next(iter(entry.values()))
    return None


def _run_seconds(fmu: Path, repeat: int = 3) -> float:
    """Best wall time [s] of the paper's 1000 N / 150 rpm case, 3 s at 1e-4 s, recording the
    seven accelerations, through fmpy (one instance, runs after the first)."""
    from harness.simulation.fmu import FMURunner
    from harness.operating_point import OperatingPoint
    from harness.simulation.fmu import fmu_brake

    op = OperatingPoint.of(F=1000.0, rpm=150.0, parameters=fmu_brake(fmu))
    acc = ["a_y1", "a_y2", "a_yc", "a_x1", "a_x2", "a_xc", "a_xd"]
    best = math.inf
    with FMURunner(fmu) as runner:
        for _ in range(repeat):
            t0 = time.perf_counter()
            runner.run(op.start_values(), stop_time=3.0, output_interval=1e-4, outputs=acc)
            best = min(best, time.perf_counter() - t0)
    return best


def builds_lines(fmu: Path, twin: Path | None, why_not: str | None, out: Path,
                 seconds: dict | None = None) -> list:
    """The pythonfmu build beside its native twin: validation verdicts and speed (seconds:
    each build's _run_seconds where already measured, by path; the others are measured now)."""
    lines = ["## The two builds", ""]
    if twin is None:
        return lines + [f"The native twin was not built: {why_not or 'the report is on a given FMU'}.",
                        ""] if why_not else []
    seconds = dict(seconds or {})
    rows = []
    for label, path, folder in (("pythonfmu (reference build)", fmu, "validation"),
                                ("native twin (C)", twin, "validation-native")):
        js = out / folder / "validation.json"
        data = json.loads(js.read_text()) if js.is_file() else {}
        checks = data.get("checks", [])
        worst = max((c.get("error") or 0.0 for c in checks if c.get("metric") == "nrmse"),
                    default=math.nan)
        verdict = ("PASSED" if data.get("passed") else "**FAILED**") if data else "not run"
        rows.append([label, f"`{_shown_path(str(final_path(path)))}`", verdict,
                     f"{sum(1 for c in checks if c.get('passed'))} of {len(checks)}",
                     _g(worst, 2), f"{seconds.get(path) or _run_seconds(path):.3f}"])
    lines += ["The same model built twice: the pythonfmu FMU (the reference build, which needs a "
              "Python in every host) and its native twin, C generated from the same physics "
              "(docs/hosting.md says when to use which).", ""]
    lines += _md_table(["build", "FMU", "validation", "checks passed", "worst nrmse",
                        "1000 N / 150 rpm, 3 s at 1e-4 s through fmpy [s]"], rows) + [""]
    return lines


def predicts_lines(p) -> list:
    """What every reader of the results needs first (docs/limits.md has the reasons), with the
    frequency of brake p's own least-stable mode (at 1000 N, 150 rpm: the sensitivity
    section's point); the paper's brake: near 78 Hz."""
    from harness.analysis import linear
    from harness.paper import comparable

    mode = ("its unstable mode is the in-phase tangential mode near 78 Hz" if comparable(p) else
            f"for this brake its least-stable mode is at "
            f"{linear.spectrum(1000.0, 150.0, p).frequency:.1f} Hz (1000 N, 150 rpm)")
    return [
        "## What the model predicts", "",
        "The lumped 7-DOF model predicts *where* in pressure and speed the sliding equilibrium "
        "turns unstable (the tables below) and how the vibration then grows into stick-slip. It "
        f"does not predict the squeal's frequency: {mode}, while the "
        "paper's dynamometer squeal was at 11.1 kHz, a structural mode of disc and pads that "
        "four rigid bodies do not have (docs/limits.md). `discbrake calibrate` shows how far a "
        "measured frequency can be matched within a parameter's bounds.", ""]


def _jobs() -> int:
    """Steps run at once: the cores this process may use (at least 1)."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:  # pragma: no cover - not Linux
        return max(1, os.cpu_count() or 1)


def final_paths_in_records(out: Path) -> None:
    """The steps ran inside this run's staging folder and recorded its paths (the FMU in
    validation.json, their command lines in each folder's manifest); rewrite them to the
    paths they have once the run is in place, so that no record names a folder that is gone."""
    staged, final = Path(out).absolute(), final_path(out)
    if staged == final:
        return
    old, new = json.dumps(str(staged))[1:-1], json.dumps(str(final))[1:-1]
    for f in staged.rglob("*.json"):
        text = f.read_text()
        if old in text:
            tmp = f.with_name(f.name + ".part")
            tmp.write_text(text.replace(old, new))
            tmp.replace(f)


def make_report(out: Path = ARTIFACTS, fmu: Path | None = None, validate: bool = True,
                progress: bool = True) -> int:
    """Run the main job into folder `out`; return the worst exit code of its steps.

    The steps run in processes of their own, side by side where they can (_Steps);
    progress=False passes --no-progress to every step (steps side by side never show one)."""
    out = ensure_dir(out)
    report_dir = ensure_dir(out / "report")
    # an interrupted or failed main job must not leave an earlier run's report behind
    (report_dir / "README.md").unlink(missing_ok=True)
    (report_dir / VALIDATION_TABLE).unlink(missing_ok=True)
    given = bool(fmu)
    if fmu:  # the user's build: report on it, never rebuild or overwrite it
        fmu = Path(fmu)
        print(f"== FMU: {fmu} (given; not rebuilt)")
    else:
        fmu = out / "DiscBrake7DOF.fmu"
        print(f"== build: {build_fmu(fmu)}")
    from harness.brake import of_build

    carried = of_build(fmu)  # the brake the FMU was built with: every step runs it
    print(f"== {carried.headline()}", flush=True)
    log: list = []
    twin, twin_note, pending, seconds = None, None, None, {}
    # paths as they are once this run's folder is in place (not its staging folder)
    in_place = lambda text: text.replace(str(out), str(final_path(out)))  # noqa: E731
    try:
        if validate and not given:  # the twin of the default build, when a C compiler is there
            from harness.building import native_build

            twin_note = native_build.unavailable_reason()
            if twin_note is None:  # its first compile runs while the pythonfmu FMU is timed
                pending = native_build.start_native(out / native_build.DEFAULT_NATIVE_FMU.name,
                                                    one_at_a_time=True)
                seconds[fmu] = _run_seconds(fmu)
        with _Steps(log, jobs=_jobs(), progress=progress, shown=in_place) as steps:
            # the stability step has two workers of its own: it runs alone; the twin's build
            # goes on meanwhile
            steps.start("Stability map and time-domain confirmation",
                        ["stability", "--time-domain", "--fmu", str(fmu), "--output-dir",
                         str(out / "stability")], weight=2)
            if pending is not None:
                twin = pending.result()
                print(f"== native twin: {final_path(twin)}")
            steps.start("Time histories of the paper's cases",
                        ["history", "--fmu", str(fmu), "--output-dir", str(out / "history")])
            if validate:
                steps.start("Validation against the reference traces",
                            ["validate", "--fmu", str(fmu), "--output-dir", str(out / "validation")])
            if twin is not None:  # weight 0: the twin's runs are C, a few seconds of CPU in all;
                # beside the two steps above (not after them) both cores stay busy to the end
                steps.start("Validation of the native twin (C, FMI 2.0)",
                            ["validate", "--fmu", str(twin), "--output-dir",
                             str(out / "validation-native")], weight=0)
            steps.wait()
    finally:
        if pending is not None:
            pending.close()
    final_paths_in_records(out)

    from importlib.metadata import PackageNotFoundError, version

    def _version(dist):
        try:
            return version(dist)
        except PackageNotFoundError:
            return "missing"

    lines = ["# DiscBrake7DOF report", "",
             f"Generated by `discbrake report` on {time.strftime('%Y-%m-%d %H:%M:%S %Z')}: FMU "
             f"`{fmu}`; discbrake7dof {_version('discbrake7dof')}, fmpy {_version('fmpy')}, "
             f"pythonfmu {_version('pythonfmu')}, Python {sys.version.split()[0]}. Every table "
             "below is computed from the steps' own output files; nothing in it is kept by hand.",
             ""]
    lines += _md_table(["step", "command", "wall time", "result"],
                       [[title, f"`discbrake {' '.join(argv)}`", f"{wall:.1f} s",
                         "ok" if code == 0 else f"**exit code {code}**"]
                        for title, argv, code, wall, _ in log]) + [""]
    lines[4:4] = [f"The {carried.headline()}.", ""]  # after the first paragraph
    brake = carried.parameters
    lines += predicts_lines(brake)
    lines += table3_lines(brake)
    lines += sensitivity_lines(brake)
    lines += time_domain_lines(out / "stability" / "time_domain.csv")
    if validate:
        lines += validation_lines(out / "validation" / "validation.json",
                                  report_dir / VALIDATION_TABLE)
        lines += builds_lines(fmu, twin, twin_note, out, seconds)
    lines += ["## Output of the steps", ""]
    for title, argv, code, wall, text in log:
        verdict = "ok" if code == 0 else f"exit code {code}"
        shown = text.rstrip().splitlines()
        if argv and argv[0] == "validate" and len(shown) > 12:  # its table is linked above
            shown = shown[:3] + [f"... ({len(shown) - 6} lines of the check table: see "
                                 f"{VALIDATION_TABLE}) ..."] + shown[-3:]
        lines += [f"### {title}", "", f"`discbrake {' '.join(argv)}` ({wall:.1f} s, {verdict})", "",
                  "```", "\n".join(shown), "```", ""]
        folder = Path(argv[argv.index("--output-dir") + 1])
        lines += [f"![{Path(f).stem}]({f})" for f in _figures(folder, report_dir)] + [""]
    path = report_dir / "README.md"
    tmp = path.with_name(path.name + ".part")
    tmp.write_text(in_place("\n".join(lines)))
    tmp.replace(path)
    print(f"\nwrote {final_path(path)}")
    return max([code for _, _, code, _, _ in log] + [0])


def register(sub):
    p = sub.add_parser("report", help="main job: build the FMU, stability map, time histories, "
                                      "validation; report in artifacts/report/",
                       description=__doc__.split("\n\n")[0],
                       parents=[options.COMMON, options.OUTPUT, options.FMU])
    p.add_argument("--no-validate", action="store_true", help="skip the reference-trace validation")
    p.set_defaults(func=_main)


def _main(args) -> int:
    """Without --fmu the main job builds the default FMU afresh; with --fmu it reports on
    that build (which must exist) and builds nothing."""
    fmu = options.fmu_path(args, build=False) if args.fmu else None
    out = Path(args.output_dir) if args.output_dir else ARTIFACTS
    if args.output_dir:
        out = options.output_dir(args, "report").resolve()
    code = make_report(out, fmu=fmu, validate=not args.no_validate, progress=not args.no_progress)
    used = Path(fmu) if fmu else out / "DiscBrake7DOF.fmu"
    if used.is_file():  # the manifest records the brake the report is on, at the build's final path
        import dataclasses

        from harness.brake import of_build

        brake = of_build(used)
        args._brake_object = dataclasses.replace(
            brake, build=dataclasses.replace(brake.build, path=str(final_path(used).absolute())))
    return code
