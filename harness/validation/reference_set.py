"""The reference set: named validation cases and their traces in the FMI cross-check layout.

Every case folder under ``artifacts/reference/<case>/`` holds

- ``DiscBrake7DOF_ref.csv``: the reference trace (time first, a few signals, < 1 MB),
  computed by ``harness.analysis.scipy_reference.solve`` (scipy ``solve_ivp``, DOP853, located
  stick/slip events): an integrator independent of the FMU's own.
- ``DiscBrake7DOF_in.csv``: the FMU inputs (time, brake_pressure [Pa], disc_speed
  [rad/s]) when they vary in time.
- ``DiscBrake7DOF_ref.opt``: StartTime, StopTime, StepSize (the FMU's communication
  step) and RelTol, as in the FMI cross-check repository.
- ``case.json``: what ``validate`` needs to run the FMU (start values, inputs, metric
  windows) and how the trace was made.
- ``README.md``: what the case is.

The CSV is sampled more coarsely than the FMU's communication step (csv_interval is
an integer multiple of step_size), so the FMU's samples at the reference times are
exact samples of its own result, not interpolations.
"""
from __future__ import annotations

import json
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Mapping, Sequence

import numpy as np

from discbrake7dof.physics import DEFAULT as PAPER, RPM, Parameters

from harness.paths import REFERENCE_DIR, ensure_dir
from harness.errors import UsageError

MODEL = "DiscBrake7DOF"
REF_CSV = f"{MODEL}_ref.csv"
IN_CSV = f"{MODEL}_in.csv"
OPT = f"{MODEL}_ref.opt"
CASE_JSON = "case.json"

#: the signals stored in every reference CSV (after time)
SIGNALS = ("a_y1", "a_y2", "a_yc", "a_x1", "a_x2", "y1", "yc", "v_y1")

#: rtol of the reference integration (tests show that 1e-8 agrees with it far inside
#: the validation tolerances)
REF_RTOL = 1e-10


@dataclass(frozen=True)
class RefCase:
    """One validation case.

    Constant inputs from clamp force F [N] (or pressure_mpa) and rpm, or breakpoints
    of piecewise linear inputs (times [s], pressure [Pa], disc speed [rad/s]).
    parameters: parameter start values that differ from the defaults.
    kind: 'decaying' (pointwise comparison over the whole run is meaningful) or
    'limit_cycle' (only the early part is compared pointwise; the final window by
    RMS, frequency and growth rate) or 'transient' (time-varying inputs that end in
    a limit cycle: the same as 'limit_cycle').
    """

    name: str
    description: str
    kind: str
    F: float | None = None
    rpm: float | None = None
    pressure_mpa: float | None = None
    breakpoints: tuple | None = None
    parameters: Mapping[str, float] = field(default_factory=dict)
    start: str = "rest"
    stop_time: float = 3.0
    step_size: float | None = None
    csv_interval: float = 1e-3
    early_window: tuple = (0.0, 0.5)
    final_window: float = 0.5
    growth_window: tuple = (0.5, None)

    def __post_init__(self):
        # the FMU's communication step: 1 ms with constant inputs (its internal substeps stay
        # at max_step = 0.1 ms); 0.1 ms when the inputs vary, because the FMU holds its inputs
        # over a communication step while the reference follows them linearly
        if self.step_size is None:
            object.__setattr__(self, "step_size", 1e-3 if self.breakpoints is None else 1e-4)

    def params(self) -> Parameters:
        # a reference case is defined as the paper's brake with the case's changes
        return PAPER.with_values(**dict(self.parameters)).validated()

    def input_profile(self):
        from harness.analysis.scipy_reference import InputProfile

        p = self.params()
        if self.breakpoints is not None:
            t, P, W = (np.asarray(c, dtype=float) for c in zip(*self.breakpoints))
            return InputProfile(t, P, W)
        from harness.operating_point import OperatingPoint

        op = OperatingPoint.of(F=self.F, pressure_mpa=self.pressure_mpa, rpm=self.rpm, parameters=p)
        return InputProfile.constant(op.pressure, op.Omega)

    def start_values(self) -> dict:
        """FMU start values: parameter overrides, start option and constant inputs."""
        sv = {k: float(v) for k, v in self.parameters.items()}
        sv["start_at_equilibrium"] = self.start == "equilibrium"
        if self.breakpoints is None:
            prof = self.input_profile()
            sv["brake_pressure"] = float(prof.brake_pressure[0])
            sv["disc_speed"] = float(prof.disc_speed[0])
        return sv


RPM420 = 420.0 * RPM
#: a brake unlike the paper's in every way the FMU's paths depend on: unequal linings and a
#: Stribeck exponent delta != 1 (the stepper's general friction branch)
ASYMMETRIC_BRAKE = {"m1": 0.30, "m2": 0.42, "mu_c": 0.31, "delta_mu": 0.18,
                    "omega_s": 200.0 * RPM, "delta": 1.4}

CASES: tuple[RefCase, ...] = (
    RefCase("paper_150rpm_500N", "Paper Figs. 4-5: F = 500 N, 150 rpm, from rest. Stable: all "
            "vibrations decay and the phase trajectories spiral into the equilibrium of eq. 9.",
            "decaying", F=500.0, rpm=150.0),
    RefCase("paper_150rpm_1000N", "Paper Figs. 6-7: F = 1000 N, 150 rpm, from rest. Unstable: the "
            "y-motions grow into a stick-slip limit cycle near 78 Hz; the x-motions decay.",
            "limit_cycle", F=1000.0, rpm=150.0),
    RefCase("paper_15rpm_500N", "Paper Figs. 8-9: F = 500 N, 15 rpm, from rest. Unstable, at a "
            "lower amplitude than 150 rpm / 1000 N.", "limit_cycle", F=500.0, rpm=15.0),
    RefCase("ramp_83rpm_1to3MPa", "Pressure ramp at constant 83 rpm (10 km/h): brake pressure "
            "rises linearly from 1.0 MPa (360 N) to 3.0 MPa (1080 N) in 3 s, crossing the "
            "stability boundary (about 612 N, 1.7 MPa, at t = 1.05 s); the y-motion then grows "
            "into a limit cycle.", "transient",
            breakpoints=((0.0, 1.0e6, 83.0 * RPM), (3.0, 3.0e6, 83.0 * RPM)),
            growth_window=(1.5, None)),
    RefCase("decel_stop_2MPa", "Deceleration stop at 2 MPa (720 N): the disc speed falls linearly "
            "from 420 rpm (50 km/h) to 0 in 3 s. The equilibrium turns unstable below about "
            "125 rpm (t > 2.1 s): the vibration excited by the step decays until about 2 s and "
            "grows again in the final, low-speed stage of the stop (a_y1 RMS 2.1 m/s2 at "
            "2.0-2.25 s, 4.4 m/s2 at 2.75-3 s).",
            "transient", breakpoints=((0.0, 2.0e6, RPM420), (3.0, 2.0e6, 0.0)),
            growth_window=(2.0, None)),
    RefCase("offpaper_42rpm_700N", "Off-paper operating point F = 700 N, 42 rpm (5 km/h), from "
            "rest: unstable (2 eigenvalues with positive real part in this model; the paper's "
            "Table 3 says 4), stick-slip limit cycle.",
            "limit_cycle", F=700.0, rpm=42.0),
    RefCase("offpaper_250rpm_1000N", "Off-paper operating point F = 1000 N, 250 rpm (30 km/h), "
            "from rest: stable, the vibrations decay.", "decaying", F=1000.0, rpm=250.0),
    RefCase("params_k2_mu_c_100rpm_800N", "Non-default parameters passed as FMU start values: "
            "k2 = 6.0e5 N/m (-20 %), mu_c = 0.30, c6 = 80 N.s/m; F = 800 N, 100 rpm, from rest. "
            "Stable with these parameters (it would be unstable with the defaults): the vibrations "
            "decay.", "decaying", F=800.0, rpm=100.0,
            parameters={"k2": 6.0e5, "mu_c": 0.30, "c6": 80.0}),
    RefCase("asym_delta1.4_100rpm_300N", "An asymmetric brake with another friction law (a "
            "brake of a user's own, not the paper's): m1 = 0.30 kg, m2 = 0.42 kg, mu_c = 0.31, "
            "Delta mu = 0.18, v_s = 200 rpm, Stribeck exponent delta = 1.4; F = 300 N, 100 rpm, "
            "from rest. Stable (growth rate -0.82 1/s): the vibrations decay. Exercises the "
            "FMU's m1 != m2 rows and its delta != 1 friction path.", "decaying", F=300.0,
            rpm=100.0, parameters=ASYMMETRIC_BRAKE),
    RefCase("asym_delta1.4_100rpm_500N", "The same asymmetric brake (m1 = 0.30 kg, m2 = 0.42 kg, "
            "delta = 1.4, ...) at F = 500 N, 100 rpm, from rest: unstable (two eigenvalues, "
            "growth rate +1.26 1/s at 77.2 Hz), growing towards stick-slip.", "limit_cycle",
            F=500.0, rpm=100.0, parameters=ASYMMETRIC_BRAKE),
)

CASES_BY_NAME = {c.name: c for c in CASES}


# --------------------------------------------------------------------------- writing

def _fmt(x: float) -> str:
    return f"{x:.9g}"


def write_cross_check_csv(path: Path, columns: Mapping[str, np.ndarray], fmt=_fmt) -> None:
    """CSV as in the FMI cross-check rules: quoted header, time first."""
    names = list(columns)
    data = np.column_stack([np.asarray(columns[n], dtype=float) for n in names])
    with open(path, "w") as f:
        f.write(",".join(f'"{n}"' for n in names) + "\n")
        for row in data:
            f.write(",".join(fmt(v) for v in row) + "\n")


def solve_case(case: RefCase, rtol: float = REF_RTOL, output_interval: float | None = None) -> dict:
    """The reference solution of a case (harness.analysis.scipy_reference.solve), sampled at csv_interval."""
    from harness.analysis.scipy_reference import solve

    return solve(inputs=case.input_profile(), stop_time=case.stop_time,
                 output_interval=output_interval or case.csv_interval, p=case.params(),
                 start=case.start, rtol=rtol)


def case_record(case: RefCase, rtol: float = REF_RTOL) -> dict:
    """The machine-readable description written as case.json."""
    return {
        "name": case.name,
        "description": case.description,
        "kind": case.kind,
        "model": MODEL,
        "operating_point": (None if case.breakpoints is not None else
                            {"F_N": case.F, "rpm": case.rpm, "pressure_MPa": case.pressure_mpa}),
        "inputs_file": IN_CSV if case.breakpoints is not None else None,
        "input_breakpoints": ([list(b) for b in case.breakpoints]
                              if case.breakpoints is not None else None),
        "parameters": dict(case.parameters),
        "start": case.start,
        "start_values": case.start_values(),
        "start_time": 0.0,
        "stop_time": case.stop_time,
        "step_size": case.step_size,
        "csv_interval": case.csv_interval,
        "signals": list(SIGNALS),
        "windows": {"early": list(case.early_window), "final": case.final_window,
                    "growth": list(case.growth_window)},
        "reference": {"integrator": "harness.analysis.scipy_reference.solve: scipy solve_ivp DOP853 with "
                                    "terminal stick/slip events", "rtol": rtol},
    }


def write_case(case: RefCase, root: Path | None = None, rtol: float = REF_RTOL) -> Path:
    """Solve one case and write its folder under root (default: paths.reference_output_dir(),
    never an installed package's read-only data); return the folder."""
    from harness.paths import reference_output_dir

    out = ensure_dir(Path(root if root is not None else reference_output_dir()) / case.name)
    sol = solve_case(case, rtol=rtol)
    write_cross_check_csv(out / REF_CSV, {"time": sol["time"], **{s: sol[s] for s in SIGNALS}})
    if case.breakpoints is not None:
        t, P, W = zip(*case.breakpoints)
        write_cross_check_csv(out / IN_CSV, {"time": np.array(t), "brake_pressure": np.array(P),
                                             "disc_speed": np.array(W)}, fmt=lambda v: repr(float(v)))
    elif (out / IN_CSV).exists():
        (out / IN_CSV).unlink()
    with open(out / OPT, "w") as f:
        f.write(f"StartTime, 0.0\nStopTime, {case.stop_time!r}\nStepSize, {case.step_size!r}\n"
                f"RelTol, {rtol!r}\n")
    with open(out / CASE_JSON, "w") as f:
        json.dump(case_record(case, rtol), f, indent=2)
        f.write("\n")
    (out / "README.md").write_text(_readme(case, rtol))
    return out


def _readme(case: RefCase, rtol: float) -> str:
    p = case.params()
    if case.breakpoints is not None:
        rows = "\n".join(f"| {t:g} | {P / 1e6:g} | {P * p.A_piston:g} | {W / RPM:g} |"
                         for t, P, W in case.breakpoints)
        inputs = ("Time-varying inputs, linear between these breakpoints (also in "
                  f"`{IN_CSV}`: time [s], brake_pressure [Pa], disc_speed [rad/s]):\n\n"
                  "| time [s] | pressure [MPa] | clamp force [N] | disc speed [rpm] |\n"
                  "|---|---|---|---|\n" + rows + "\n")
    else:
        prof = case.input_profile()
        inputs = (f"Constant inputs: brake_pressure = {prof.brake_pressure[0]:.10g} Pa "
                  f"(clamp force {prof.brake_pressure[0] * p.A_piston:g} N with A_piston = "
                  f"{p.A_piston:g} m2), disc_speed = {prof.disc_speed[0]:.10g} rad/s "
                  f"({case.rpm:g} rpm).\n")
    params = ("Parameters: the defaults" if not case.parameters else
              "Parameter start values that differ from the defaults: "
              + ", ".join(f"{k} = {v:g}" for k, v in case.parameters.items()))
    return f"""# Reference case `{case.name}`

{case.description}

{inputs}
{params}. Start: {'at rest (z = 0), inputs applied as a step at t = 0' if case.start == 'rest'
                   else 'at the sliding equilibrium of eq. 9'}. 0 to {case.stop_time:g} s.

`{REF_CSV}` holds time and {', '.join(SIGNALS)} every {case.csv_interval:g} s (SI units, the
FMU's output names). It was computed by `harness/analysis/scipy_reference.py` (scipy `solve_ivp`, DOP853,
rtol = {rtol:g}, every stick/slip switch located as a terminal event), not by the FMU.
`{OPT}` gives the FMU run: StepSize is its communication step.
Class: `{case.kind}` ({'compared pointwise over the whole run' if case.kind == 'decaying' else
'compared pointwise over the early window; the final window by RMS, dominant frequency and growth rate'}).
Regenerate with `discbrake reference --cases {case.name}`; check a build with `discbrake validate`.
"""


# --------------------------------------------------------------------------- reading

@dataclass
class LoadedCase:
    """A case folder read back: its record, reference trace and (optional) input table."""

    folder: Path
    record: dict
    reference: np.ndarray
    inputs: np.ndarray | None

    @property
    def name(self) -> str:
        return self.record["name"]


def list_cases(root: Path = REFERENCE_DIR) -> list[str]:
    root = Path(root)
    if not root.is_dir():
        raise FileNotFoundError(f"no reference set at {root} (generate it with: discbrake reference)")
    return sorted(d.name for d in root.iterdir() if (d / CASE_JSON).is_file())


def load_case(folder: Path) -> LoadedCase:
    from fmpy.util import read_csv

    folder = Path(folder)
    for f in (CASE_JSON, REF_CSV, OPT):
        if not (folder / f).is_file():
            raise FileNotFoundError(f"reference case {folder.name}: missing {folder / f}")
    record = json.loads((folder / CASE_JSON).read_text())
    # the cross-check .opt is authoritative for the run; case.json must agree with it
    opt = read_opt(folder / OPT)
    for key, field_name in (("StartTime", "start_time"), ("StopTime", "stop_time"),
                            ("StepSize", "step_size")):
        if key not in opt:
            raise UsageError(f"reference case {folder.name}: {OPT} has no {key}")
        if not math.isclose(opt[key], record.get(field_name, 0.0), rel_tol=1e-12, abs_tol=1e-15):
            raise UsageError(f"reference case {folder.name}: {OPT} {key} = {opt[key]} but "
                             f"{CASE_JSON} {field_name} = {record.get(field_name)}")
    ref = read_csv(folder / REF_CSV)
    inputs = read_csv(folder / IN_CSV) if record.get("inputs_file") else None
    return LoadedCase(folder, record, ref, inputs)


def read_opt(path: Path) -> dict:
    """The StartTime/StopTime/StepSize/RelTol lines of a cross-check .opt file."""
    out = {}
    for line in Path(path).read_text().splitlines():
        if "," in line:
            k, v = line.split(",", 1)
            out[k.strip()] = float(v)
    return out


def select(names: Sequence[str] | None, available: Sequence[str]) -> list[str]:
    """The requested case names (all when None), checked against what exists."""
    if not names:
        return list(available)
    unknown = [n for n in names if n not in available]
    if unknown:
        raise UsageError(f"unknown case(s) {', '.join(unknown)}; available: {', '.join(available)}")
    return list(names)
