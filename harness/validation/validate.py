"""Validate a build of the FMU against the committed reference set.

For every case folder of the reference set (see harness.validation.reference_set) the FMU is run
through fmpy with the case's start values and inputs, and each reference signal is judged by

- tube: fmpy's cross-check band verdict (fmpy.util.validate_signal),
- nrmse: normalized RMS error (whole run for decaying cases, early window otherwise),
- rms_final: RMS over the final window,
- frequency: dominant frequency over the final window,
- growth_rate: log-RMS slope over the growth window,

each against a tolerance from validation/tolerances.json. The FMU runs in fresh
processes (multiprocessing 'spawn'): a process that already loaded an FMU with
the same module name would keep running the old code, and validate must judge
the given build. Verdict files (validation.json, junit.xml) are written atomically.

The brake a case runs is one rule on every route: the user's brake (the build's start values,
then --parameters and --set: the physics values of `overrides`) with the case's own start
values over it (its parameters, e.g. k2, mu_c, c6, and its operating point), then the user's
FMU settings (max_step). A brake baked into the build, the same brake in an .ssv and the same
values as --set therefore run the same numbers; where a case's parameter replaces a value of
the user's brake that is not the paper's, the report says so (case_parameters_over_the_brake).
"""
from __future__ import annotations

import json
import math
import time
import zipfile
from dataclasses import dataclass, field, asdict
from pathlib import Path
from typing import Mapping, Sequence
from xml.sax.saxutils import escape, quoteattr

import numpy as np

from discbrake7dof.physics import Parameters

from harness.analysis import metrics
from harness.validation import reference_set
from harness.paths import ARTIFACTS, REFERENCE_DIR
from harness.errors import UsageError
from harness.presentation.results import write_text_atomic
from harness.simulation.fmu import INTERFACE_NAMES

TOLERANCES_FILE = Path(__file__).with_name("tolerances.json")
METRICS = ("tube", "nrmse", "rms_final", "frequency", "growth_rate")


_TOLERANCE_KEYS = {"tube": "max_outlier_fraction", "nrmse": "max", "rms_final": "max_rel",
                   "frequency": "max_rel", "growth_rate": "max_abs", "negligible": "fraction_of_peak"}


def load_tolerances(path: Path = TOLERANCES_FILE) -> dict:
    """The tolerance table (raises ValueError naming a missing or bad entry)."""
    with open(path) as f:
        tol = json.load(f)
    tol = {k: v for k, v in tol.items() if not k.startswith("_")}
    for group, key in _TOLERANCE_KEYS.items():
        value = tol.get(group, {}).get(key) if isinstance(tol.get(group), dict) else None
        if not isinstance(value, (int, float)) or not value >= 0:
            raise UsageError(f"tolerance file {path}: needs {group}.{key} as a number >= 0")
    return tol


# --------------------------------------------------------------------------- input checks

class UnusableInput(UsageError):
    """The FMU or the reference set cannot be used (exit code 2)."""


def check_fmu(path: Path, needed: Sequence[str], interface: str = "cs") -> None:
    """Raise FileNotFoundError/UnusableInput unless path is an FMU with the variables needed."""
    from fmpy import read_model_description

    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"no FMU at {path} (build one with: python build_fmu.py --output PATH "
                                f"--output {path})")
    if not zipfile.is_zipfile(path):
        raise UnusableInput(f"{path} is not an FMU (not a zip archive)")
    try:
        md = read_model_description(str(path))
    except Exception as exc:
        raise UnusableInput(f"{path} is not a usable FMU: {exc}") from exc
    if interface == "cs" and md.coSimulation is None:
        raise UnusableInput(f"{path} has no Co-Simulation interface")
    if interface == "me":
        from harness.simulation.fmu import check_model_exchange

        try:
            check_model_exchange(path, md)
        except UsageError as exc:
            raise UnusableInput(str(exc)) from None
    names = {v.name for v in md.modelVariables}
    missing = [n for n in needed if n not in names]
    if missing:
        raise UnusableInput(f"{path} lacks the expected variable(s) {', '.join(missing)} "
                            f"(is it a DiscBrake7DOF FMU?)")


def parse_overrides(items: Sequence[str] | None) -> dict:
    """'name=value' strings -> {name: float}."""
    out = {}
    for item in items or ():
        name, sep, value = item.partition("=")
        if not sep or not name.strip():
            raise UnusableInput(f"--set expects NAME=VALUE, got {item!r}")
        try:
            v = float(value)
        except ValueError:
            raise UnusableInput(f"--set {item!r}: {value!r} is not a number") from None
        if not math.isfinite(v):
            raise UnusableInput(f"--set {item!r}: value must be finite")
        out[name.strip()] = v
    return out


# --------------------------------------------------------------------------- FMU runs

@dataclass(frozen=True)
class CaseRun:
    """One case to run: the FMU, the case record, its inputs and the overrides."""

    fmu_path: str
    record: dict
    inputs: object
    overrides: dict
    interface: str = "cs"


def case_start_values(record: dict, overrides: Mapping) -> dict:
    """The start values of a case's run (the module docstring's rule): the physics values of
    the user's layers, the case's own start values over them, the user's FMU settings last."""
    from harness.brake import PARAMETER_NAMES

    physics = {n: v for n, v in overrides.items() if n in PARAMETER_NAMES}
    settings = {n: v for n, v in overrides.items() if n not in PARAMETER_NAMES}
    return {**physics, **record["start_values"], **settings}


def _run_one(runner, task: CaseRun) -> dict:
    from harness.simulation.fmu import FMURunError, StartValuesRefused

    t0 = time.perf_counter()
    rec = task.record
    try:
        sv = case_start_values(rec, task.overrides)
        res = runner.run(sv, stop_time=rec["stop_time"], output_interval=rec["step_size"],
                         input_signals=task.inputs, outputs=list(rec["signals"]),
                         start_time=rec.get("start_time", 0.0))
    except StartValuesRefused as exc:
        if task.overrides:  # the user's --set/--parameters refused: unusable input (exit 2)
            raise
        return {"error": str(exc), "seconds": time.perf_counter() - t0}
    except Exception as exc:  # a build that cannot run a case fails that case, with the reason
        kind = "" if isinstance(exc, FMURunError) else f"{type(exc).__name__}: "
        return {"error": kind + str(exc), "seconds": time.perf_counter() - t0}
    out = {n: np.asarray(res[n], dtype=float) for n in res.dtype.names}
    out["seconds"] = time.perf_counter() - t0
    return out


def _interface(interface: str) -> dict:
    """The interface keyword of a call: none for Co-Simulation (the calls stay as they were)."""
    return {} if interface == "cs" else {"interface": interface}


def run_case_chunk(tasks: Sequence[CaseRun]) -> list[dict]:
    """Worker function for harness.simulation.engine.map_chunks: one FMU instance per chunk.

    Returns {'time': ..., signal: ...} or {'error': reason} per case, in order; an FMU
    that cannot even be instantiated fails every case of the chunk with the reason.
    """
    from harness.simulation.fmu import FMURunner

    if not tasks:
        return []
    try:
        runner = FMURunner(tasks[0].fmu_path, **_interface(tasks[0].interface))
    except Exception as exc:
        return [{"error": f"cannot load the FMU: {type(exc).__name__}: {exc}"}] * len(tasks)
    with runner:
        return [_run_one(runner, t) for t in tasks]


def _failed_chunk(tasks: Sequence[CaseRun], reason: str) -> list[dict]:
    """The results of a chunk whose worker process died or raised (engine.map_chunks on_error)."""
    return [{"error": f"worker process failed on {t.record['name']}: {reason}"} for t in tasks]


def run_cases(fmu_path: Path, loaded: Sequence[reference_set.LoadedCase], overrides: Mapping[str, float],
              workers: int = 2, chunk_size: int | None = None, interface: str = "cs") -> list[dict]:
    """Run every case in fresh spawned processes; results in the order of loaded.

    Always in worker processes (engine.map_chunks isolated=True), even for one case: a
    process that already loaded an FMU with the same model identifier would keep
    running that build's code. One FMU instance per chunk; a worker that crashes fails
    the cases of its chunk, not the whole run.
    """
    from harness.simulation import engine

    tasks = [CaseRun(str(fmu_path), c.record, c.inputs, dict(overrides), interface) for c in loaded]
    return engine.map_chunks(run_case_chunk, tasks, workers=max(1, min(workers, len(tasks))),
                             chunk_size=chunk_size, progress=False, desc="cases",
                             scheduler="processes", on_error=_failed_chunk, isolated=True)


# --------------------------------------------------------------------------- metrics

@dataclass
class Check:
    """One metric of one signal of one case."""

    case: str
    signal: str
    metric: str
    result: float | None
    reference: float | None
    error: float | None
    tolerance: float
    passed: bool
    note: str = ""


def at_reference_times(t_res: np.ndarray, y_res: np.ndarray, t_ref: np.ndarray) -> np.ndarray:
    """The result's samples at the reference times (exact when they are on its grid)."""
    dt = float(np.median(np.diff(t_res)))
    idx = np.rint((t_ref - t_res[0]) / dt).astype(int)
    if idx.min() >= 0 and idx.max() < t_res.size and np.allclose(t_res[idx], t_ref, rtol=0,
                                                                  atol=1e-3 * dt):
        return y_res[idx]
    return np.interp(t_ref, t_res, y_res)


def signal_metrics(t: np.ndarray, y: np.ndarray, windows: dict, stop_time: float) -> dict:
    final0 = stop_time - windows["final"]
    g0, g1 = windows["growth"]
    g1 = stop_time if g1 is None else g1
    late_t, late_y = metrics.window(t, t, final0), metrics.window(t, y, final0)
    gt, gy = metrics.window(t, t, g0, g1), metrics.window(t, y, g0, g1)
    return {"rms_final": metrics.rms(late_y),
            "frequency": metrics.dominant_frequency(late_t, late_y),
            "growth_rate": metrics.growth_rate(gt, gy),
            "peak": float(np.max(np.abs(y)))}


def judge_case(case: reference_set.LoadedCase, run: dict, tol: dict) -> list[Check]:
    """All checks of one case."""
    from fmpy.util import validate_signal

    rec = case.record
    name = rec["name"]
    if "error" in run:
        return [Check(name, "*", "run", None, None, None, 0.0, False, run["error"])]
    ref = case.reference
    t_ref = np.asarray(ref["time"], dtype=float)
    t_res = run["time"]
    windows = rec["windows"]
    stop = rec["stop_time"]
    if rec["kind"] == "decaying":
        pw = (0.0, stop)
    else:
        pw = tuple(windows["early"])
    checks = []
    for s in rec["signals"]:
        y_ref = np.asarray(ref[s], dtype=float)
        if s not in run:
            checks.append(Check(name, s, "run", None, None, None, 0.0, False, "signal missing"))
            continue
        y_full = run[s]
        y = at_reference_times(t_res, y_full, t_ref)
        # fmpy's cross-check band, on the FMU's full-rate result
        _, _, _, out = validate_signal(t=t_res, y=y_full, t_ref=t_ref.copy(), y_ref=y_ref)
        frac = float(np.sum(out)) / float(len(out))
        lim = tol["tube"]["max_outlier_fraction"]
        label = "pass" if frac <= 0 else ("warning" if frac <= 0.1 else "fail")
        checks.append(Check(name, s, "tube", frac, None, frac, lim, frac <= lim,
                            f"fraction of samples outside fmpy's band; cross-check label {label}"))
        # pointwise error
        e = metrics.normalized_rms_error(metrics.window(t_ref, y, *pw),
                                         metrics.window(t_ref, y_ref, *pw))
        lim = tol["nrmse"]["max"]
        checks.append(Check(name, s, "nrmse", e, None, e, lim, bool(e <= lim),
                            f"window {pw[0]:g}-{pw[1]:g} s"))
        # late-window physics
        m_res = signal_metrics(t_ref, y, windows, stop)
        m_ref = signal_metrics(t_ref, y_ref, windows, stop)
        floor = tol["negligible"]["fraction_of_peak"] * m_ref["peak"]
        if m_ref["peak"] == 0.0:
            # the reference is 0 throughout (a signal at rest, e.g. xc = xd = 0 of a
            # symmetric brake): it has no growth or frequency to compare (their fits of zeros
            # are nan, which failed every such case); the result must be 0 throughout too
            ok = bool(m_res["peak"] == 0.0)
            checks.append(Check(name, s, "rms_final", m_res["rms_final"], m_ref["rms_final"], None,
                                0.0, ok, "at rest: the reference is 0 throughout; so must the "
                                         "result be"))
            continue
        if m_ref["rms_final"] < floor:
            # the signal has died out in the reference: its late frequency and growth are
            # rounding noise; the result must have died out as well
            ok = bool(m_res["rms_final"] < floor)
            checks.append(Check(name, s, "rms_final", m_res["rms_final"], m_ref["rms_final"], None,
                                floor, ok, f"died out: final RMS must stay below {floor:.3g} "
                                           f"({tol['negligible']['fraction_of_peak']:g} x peak)"))
            continue
        for metric, key, rel in (("rms_final", "max_rel", True), ("frequency", "max_rel", True),
                                 ("growth_rate", "max_abs", False)):
            a, b = m_res[metric], m_ref[metric]
            err = metrics.relative_difference(a, b) if rel else abs(a - b)
            lim = tol[metric][key]
            checks.append(Check(name, s, metric, a, b, err, lim, bool(err <= lim),
                                "relative" if rel else "absolute [1/s]"))
    return checks


# --------------------------------------------------------------------------- driver

@dataclass
class Report:
    fmu: str
    reference_dir: str
    overrides: dict
    cases: list
    checks: list = field(default_factory=list)
    run_seconds: dict = field(default_factory=dict)
    seconds: float = 0.0
    tolerances: dict = field(default_factory=dict)
    #: {case: {name: (value run, value of the reference)}} of the physics parameters in which
    #: the brake that ran (the FMU's start values, the case's, --set) differs from the brake
    #: the case's reference trace was made for (brake_differences)
    brake_differences: dict = field(default_factory=dict)
    #: the FMI interface the cases ran through: "cs" (Co-Simulation) or "me" (Model Exchange)
    interface: str = "cs"
    #: {case: {name: (the case's value, the user's value)}}: the user's values (other than the
    #: paper's) that a case's own parameters replaced (case_parameters_over_the_brake)
    case_parameters: dict = field(default_factory=dict)

    @property
    def passed(self) -> bool:
        return bool(self.checks) and all(c.passed for c in self.checks)

    def failed(self) -> list[Check]:
        return [c for c in self.checks if not c.passed]


def required_variables(loaded: Sequence[reference_set.LoadedCase], overrides: Mapping[str, float]):
    names = {"brake_pressure", "disc_speed", *overrides}
    for c in loaded:
        names |= set(c.record["signals"]) | set(c.record["start_values"])
    return sorted(names)


def _user_brake(built: Parameters, overrides: Mapping[str, float]) -> Parameters:
    """The user's brake: the build's (its start values) with the physics values of the layers."""
    from harness.brake import PARAMETER_NAMES

    return built.with_values(**{n: float(v) for n, v in overrides.items() if n in PARAMETER_NAMES})


def brake_differences(built: Parameters, loaded: Sequence[reference_set.LoadedCase],
                      overrides: Mapping[str, float]) -> dict:
    """{case: {name: (value run, reference value)}} [SI] of each case whose brake as run differs
    from the one its reference trace was made for (the paper's with the case's parameters):
    the user's brake (the FMU's own, `built`: harness.simulation.fmu.fmu_brake, with the
    physics values of the overrides) with the case's parameters over it, as it runs
    (case_start_values), compared by harness.brake.Brake.differences."""
    from discbrake7dof.physics import DEFAULT as PAPER

    from harness.brake import Brake

    brake = _user_brake(built, overrides)
    out = {}
    for case in loaded:
        own = {n: float(v) for n, v in case.record.get("parameters", {}).items()}
        reference = PAPER.with_values(**own)
        diff = Brake.of(brake.with_values(**own)).differences(reference)
        if diff:
            out[case.name] = {n: (v, float(getattr(reference, n))) for n, v in diff.items()}
    return out


def case_parameters_over_the_brake(built: Parameters, loaded: Sequence[reference_set.LoadedCase],
                                   overrides: Mapping[str, float]) -> dict:
    """{case: {name: (the case's value, the user's value)}} [SI]: where a case's own parameter
    replaces a value of the user's brake that differs from the paper's (a case defines its
    parameters; the report says which of the user's values did not run in it)."""
    from discbrake7dof.physics import DEFAULT as PAPER

    brake = _user_brake(built, overrides)
    out = {}
    for case in loaded:
        own = {n: float(v) for n, v in case.record.get("parameters", {}).items()}
        replaced = {n: (v, float(getattr(brake, n))) for n, v in own.items()
                    if getattr(brake, n) != getattr(PAPER, n) and getattr(brake, n) != v}
        if replaced:
            out[case.name] = replaced
    return out


def brake_note(report: "Report") -> str:
    """The plain words for a run on a brake other than the references': which parameters
    differ, in which cases, and what a failure then means; "" when every case ran the
    references' brake."""
    from harness.brake import _value_text

    replaced = ""
    if report.case_parameters:
        replaced = ("Each case runs with its own parameters over the brake, so these of the "
                    "brake's values did not run: " + "; ".join(
                        f"{case} sets " + ", ".join(
                            f"{n} = {_value_text(n, v)} (the brake's {_value_text(n, b)})"
                            for n, (v, b) in diff.items())
                        for case, diff in report.case_parameters.items()) + ".")
    if not report.brake_differences:
        return replaced
    groups: dict = {}
    for case, diff in report.brake_differences.items():
        text = ", ".join(f"{n} = {_value_text(n, v)} (reference {_value_text(n, r)})"
                         for n, (v, r) in diff.items())
        groups.setdefault(text, []).append(case)
    parts = []
    for text, cases in groups.items():
        where = ("every case" if len(cases) == len(report.cases) else
                 "case" + ("s " if len(cases) > 1 else " ") + ", ".join(cases))
        parts.append(f"{text} in {where}")
    subject = ("the FMU's brake" if not report.overrides else "the brake run (the FMU's start "
               "values with --set/--parameters on top, each case's own parameters over them)")
    return (f"{subject} differs from the brake the reference traces were made for (the "
            "paper's, with each case's own parameters): " + "; ".join(parts)
            + ". The checks compare this brake with traces of another one: a failure says the "
            "brakes differ, not by itself that the build is broken (validate a build of the "
            "paper's brake to judge the build)." + (" " + replaced if replaced else ""))


def validate(fmu_path: Path, reference_dir: Path = REFERENCE_DIR,
             cases: Sequence[str] | None = None, overrides: Mapping[str, float] | None = None,
             tolerances: dict | None = None, workers: int = 2, interface: str = "cs",
             brake: Parameters | None = None) -> Report:
    """Run the FMU against the reference set; return the Report (raises on unusable input).
    interface: "cs" (Co-Simulation) or "me" (Model Exchange through fmpy's CVode: the twin).
    brake: the brake the FMU carries (harness.simulation.fmu.fmu_brake, read at the edge):
    the Report then names where each case's brake differs from its reference's
    (brake_differences); None: not compared."""
    t0 = time.perf_counter()
    overrides = dict(overrides or {})
    tol = tolerances or load_tolerances()
    names = reference_set.select(cases, reference_set.list_cases(reference_dir))
    if not names:
        raise FileNotFoundError(f"no reference cases in {reference_dir}")
    loaded = [reference_set.load_case(Path(reference_dir) / n) for n in names]
    check_fmu(Path(fmu_path), required_variables(loaded, overrides), **_interface(interface))
    runs = run_cases(Path(fmu_path), loaded, overrides, workers=workers, **_interface(interface))
    report = Report(str(fmu_path), str(reference_dir), overrides, names, tolerances=tol,
                    brake_differences=(brake_differences(brake, loaded, overrides)
                                       if brake is not None else {}), interface=interface,
                    case_parameters=(case_parameters_over_the_brake(brake, loaded, overrides)
                                     if brake is not None else {}))
    for c, r in zip(loaded, runs):
        report.checks.extend(judge_case(c, r, tol))
        report.run_seconds[c.name] = round(float(r.get("seconds", float("nan"))), 2)
    report.seconds = time.perf_counter() - t0
    return report


# --------------------------------------------------------------------------- output

def _num(x) -> str:
    if x is None:
        return "-"
    if isinstance(x, float) and math.isnan(x):
        return "n/a"
    return f"{x:.3g}"


def _console():
    """A rich Console for the report whose closed pipe (``discbrake validate | head -1``) is a
    BrokenPipeError, as for every other verb, so the command line ends with 141 and writes no
    verdict. rich's own Console.on_broken_pipe raises SystemExit(1): exit 1, a failed check
    to CI, which bypasses the command line's handling of a closed pipe."""
    import errno
    import os

    from rich.console import Console

    class PipeConsole(Console):
        def on_broken_pipe(self) -> None:
            self.quiet = True  # nothing more to a reader that has gone
            raise BrokenPipeError(errno.EPIPE, os.strerror(errno.EPIPE))

    return PipeConsole(width=None if Console().is_terminal else 140)


def print_report(report: Report, console=None, tolerances: dict | None = None) -> None:
    """One row per case and signal; each cell is the error, green within tolerance, red not."""
    from rich.table import Table

    tol = tolerances or report.tolerances or load_tolerances()
    console = console or _console()
    table = Table(caption=f"through its {INTERFACE_NAMES[report.interface]} interface",
                  title=f"validate {report.fmu}"
                  + (f"  (overrides: {report.overrides})" if report.overrides else ""))
    heads = {"tube": f"tube\n<= {tol['tube']['max_outlier_fraction']:g}",
             "nrmse": f"nrmse\n<= {tol['nrmse']['max']:g}",
             "rms_final": f"rms_final\n<= {tol['rms_final']['max_rel']:g}",
             "frequency": f"frequency\n<= {tol['frequency']['max_rel']:g}",
             "growth_rate": f"growth [1/s]\n<= {tol['growth_rate']['max_abs']:g}"}
    table.add_column("case", no_wrap=True)
    table.add_column("signal", no_wrap=True)
    for m in METRICS:
        table.add_column(heads[m], justify="right", no_wrap=True)
    by = {}
    for c in report.checks:
        by.setdefault((c.case, c.signal), {})[c.metric] = c
    last = None
    for (case, sig), ms in by.items():
        shown = case if case != last else ""
        last = case
        if "run" in ms:
            from rich.markup import escape as rich_escape

            table.add_row(shown, sig, f"[red]RUN FAILED: {rich_escape(ms['run'].note)}[/red]")
            continue
        cells = []
        for m in METRICS:
            c = ms.get(m)
            if c is None:
                cells.append("[dim]n/a[/dim]")
                continue
            colour = "green" if c.passed else "bold red"
            text = (("at rest" if c.note.startswith("at rest") else "died out")
                    if c.error is None else _num(c.error))
            cells.append(f"[{colour}]{text}[/{colour}]")
        table.add_row(shown, sig, *cells)
    console.print(table)
    console.print("errors: tube = fraction outside fmpy's band; nrmse, rms_final, frequency "
                  "relative; growth rate absolute. 'died out': the reference signal has decayed "
                  "below the negligible level and so has the result; 'at rest': the reference "
                  "signal is 0 throughout and so is the result; n/a: not compared then.")
    n_fail = len(report.failed())
    verdict = "[green]PASSED[/green]" if report.passed else f"[bold red]FAILED[/bold red] ({n_fail} checks)"
    console.print(f"{verdict}: {len(report.checks)} checks in {len(report.cases)} cases, "
                  f"{report.seconds:.1f} s")
    note = brake_note(report)
    if note:
        console.print(f"[bold yellow]note:[/bold yellow] {note}", highlight=False)
    for c in report.failed()[:20]:
        if c.metric == "run":
            from rich.markup import escape as rich_escape

            console.print(f"  [red]fail[/red] {c.case}: {rich_escape(c.note)}", highlight=False)
            continue
        console.print(f"  [red]fail[/red] {c.case} {c.signal} {c.metric}: result {_num(c.result)}, "
                      f"reference {_num(c.reference)}, error {_num(c.error)} > {_num(c.tolerance)}"
                      + (f" ({c.note})" if c.note else ""))
    if n_fail > 20:
        console.print(f"  ... and {n_fail - 20} more (see the JSON summary)")


def write_json(report: Report, path: Path) -> None:
    def clean(x):
        if isinstance(x, float) and not math.isfinite(x):
            return None
        return x

    data = {"fmu": report.fmu, "interface": INTERFACE_NAMES[report.interface],
            "reference_dir": report.reference_dir,
            "overrides": report.overrides, "passed": report.passed, "cases": report.cases,
            "seconds": round(report.seconds, 2), "run_seconds": report.run_seconds,
            "n_checks": len(report.checks), "n_failed": len(report.failed()),
            "tolerances": report.tolerances,
            "brake_differences": {case: {n: {"value": v, "reference": r}
                                         for n, (v, r) in diff.items()}
                                  for case, diff in report.brake_differences.items()},
            "case_parameters_over_the_brake": {
                case: {n: {"case": v, "brake": b} for n, (v, b) in diff.items()}
                for case, diff in report.case_parameters.items()},
            "brake_note": brake_note(report),
            "checks": [{k: clean(v) for k, v in asdict(c).items()} for c in report.checks]}
    write_text_atomic(path, json.dumps(data, indent=1) + "\n")


def write_junit(report: Report, path: Path) -> None:
    lines = ['<?xml version="1.0" encoding="UTF-8"?>',
             f'<testsuites name="discbrake validate" tests="{len(report.checks)}" '
             f'failures="{len(report.failed())}" time="{report.seconds:.2f}">']
    for case in report.cases:
        cs = [c for c in report.checks if c.case == case]
        nf = sum(not c.passed for c in cs)
        lines.append(f'  <testsuite name={quoteattr(case)} tests="{len(cs)}" failures="{nf}" '
                     f'time="{report.run_seconds.get(case, 0.0)}">')
        diff = report.brake_differences.get(case)
        lines += ["    <properties>",
                  f'      <property name="interface" value={quoteattr(INTERFACE_NAMES[report.interface])}/>']
        if diff:
            from harness.brake import _value_text

            text = ("the brake run differs from the reference's: " + ", ".join(
                f"{n} = {_value_text(n, v)} (reference {_value_text(n, r)})"
                for n, (v, r) in diff.items()))
            lines += [f'      <property name="brake_differs" value={quoteattr(text)}/>']
        lines += ["    </properties>"]
        for c in cs:
            lines.append(f'    <testcase classname={quoteattr("validate." + case)} '
                         f'name={quoteattr(c.signal + "." + c.metric)}>')
            msg = (f"{c.metric} of {c.signal}: result {_num(c.result)}, reference "
                   f"{_num(c.reference)}, error {_num(c.error)}, tolerance {_num(c.tolerance)}"
                   + (f" ({c.note})" if c.note else ""))
            if not c.passed:
                lines.append(f'      <failure message={quoteattr(msg)}>{escape(msg)}</failure>')
            else:
                lines.append(f"      <system-out>{escape(msg)}</system-out>")
            lines.append("    </testcase>")
        lines.append("  </testsuite>")
    lines.append("</testsuites>")
    write_text_atomic(path, "\n".join(lines) + "\n")


#: the files a validate run writes; removed when a run starts, so only a finished run leaves them
VERDICT_FILES = ("validation.json", "junit.xml")


def default_output_dir() -> Path:
    return ARTIFACTS / "validation"
