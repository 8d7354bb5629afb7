"""Closed loop of the brake FMU and the QuarterVehicle FMU: a fixed-step master over fmpy.

The system (also written as an SSP by harness.simulation.ssp and packed into one FMU
container by harness.simulation.container)::

    vehicle.disc_speed      -> brake.disc_speed
    vehicle.brake_pressure  -> brake.brake_pressure
    brake.brake_torque      -> vehicle.brake_torque
    vehicle.driver_pressure: the vehicle FMU's start value (default 2 MPa) or a set value

Master algorithm (``run_closed_loop``): fixed communication step h, Jacobi
scheduling (both FMUs step from t to t + h with the inputs of time t, then all
connections are exchanged), the same scheme as fmu-manipulation-toolbox's
container in its default (non-sequential) mode and as fmpy.ssp.simulate_ssp.
After initialization the outputs are exchanged once in dependency order
(vehicle -> brake, then brake -> vehicle), so the inputs at t = 0 are consistent.

``exchange="gauss-seidel"`` keeps the step (both FMUs step from t to t + h) but
exchanges in dependency order after it, as OMSimulator's fixed-step master (oms-ma,
SystemWC::doStep then updateInputs over the sorted connections) does: the vehicle's
outputs at t + h go to the brake first, then ``brake_torque`` is read again (it has
direct feedthrough of disc_speed and brake_pressure) and passed to the vehicle. The
two orders differ by O(h); see docs/system-tools.md for how far at which step.

Result: a structured array with 'time' and one column '<component>.<variable>'
per recorded variable. At t = 0 it is sampled after the initial exchange; at every
later communication point t + h (Jacobi) right after the step, before the exchange, i.e. the
outputs computed with the inputs held from t, which are the values passed on
(Gauss-Seidel: after the exchange, the values passed on in that order, as OMSimulator
records them). This
is what the container and fmpy.ssp.simulate_ssp report too (the brake's outputs
have direct feedthrough of its inputs, so sampling after the exchange would differ).
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Mapping, Sequence

import numpy as np

from harness.simulation.fmu import FMUInstance, progress_bar
from harness.errors import UsageError

CONNECTIONS = (
    ("vehicle", "disc_speed", "brake", "disc_speed"),
    ("vehicle", "brake_pressure", "brake", "brake_pressure"),
    ("brake", "brake_torque", "vehicle", "brake_torque"),
)
"""(start component, start variable, end component, end variable), in dependency order."""

EXCHANGES = ("jacobi", "gauss-seidel")
"""Exchange orders of the master loop (see the module docstring)."""

RECORDED = (
    ("vehicle", "disc_speed"), ("vehicle", "brake_pressure"), ("vehicle", "vehicle_speed"),
    ("vehicle", "distance"), ("vehicle", "deceleration"), ("vehicle", "stopped"),
    ("brake", "brake_torque"), ("brake", "clamp_force"), ("brake", "a_y1"), ("brake", "a_y2"),
    ("brake", "a_yc"), ("brake", "Ff1"), ("brake", "Ff2"), ("brake", "stuck1"),
    ("brake", "y1"), ("brake", "v_y1"),
)
"""Variables recorded by default (component, variable)."""


class CosimError(RuntimeError):
    """An FMU call failed in the master loop; ``messages`` holds the FMUs' log."""

    def __init__(self, message: str, messages: Sequence[str] = ()):
        self.messages = list(messages)
        detail = "; ".join(m for m in self.messages if "[ERROR]" in m or "[FATAL]" in m)
        super().__init__(message + (f" -- FMU says: {detail}" if detail else ""))


class _Component(FMUInstance):
    """One FMU instance of the system, driven through fmpy's FMU2Slave."""

    def __init__(self, name: str, fmu_path: Path, messages: list):
        super().__init__(fmu_path, name, messages, log_prefix=f"{name}: ")
        self.name = name

    def vr(self, name: str) -> int:
        if name not in self.variables:
            raise UsageError(f"FMU {self.name} has no variable {name!r}")
        return self.variables[name].valueReference

    def get(self, name: str):
        v = self.variables[name]
        if v.type == "Real":
            return self.fmu.getReal([v.valueReference])[0]
        if v.type in ("Integer", "Enumeration"):
            return self.fmu.getInteger([v.valueReference])[0]
        if v.type == "Boolean":
            return int(self.fmu.getBoolean([v.valueReference])[0])
        raise UsageError(f"unsupported type {v.type} of {self.name}.{name}")

    def set(self, name: str, value):
        v = self.variables.get(name)
        if v is None:
            raise UsageError(f"FMU {self.name} has no variable {name!r}")
        if v.type == "Real":
            self.fmu.setReal([v.valueReference], [float(value)])
        elif v.type in ("Integer", "Enumeration"):
            self.fmu.setInteger([v.valueReference], [int(value)])
        elif v.type == "Boolean":
            self.fmu.setBoolean([v.valueReference], [bool(value)])
        else:
            raise UsageError(f"unsupported type {v.type} of {self.name}.{name}")


def n_steps(stop_time: float, step: float) -> int:
    """Number of communication steps; stop_time must be a whole number of steps."""
    if not (math.isfinite(step) and step > 0):
        raise UsageError(f"step must be finite and > 0, got {step!r}")
    if not (math.isfinite(stop_time) and stop_time > 0):
        raise UsageError(f"stop_time must be finite and > 0, got {stop_time!r}")
    n = int(round(stop_time / step))
    if abs(n * step - stop_time) > 1e-9 * max(stop_time, 1.0):
        raise UsageError(f"stop_time {stop_time!r} is not a whole number of steps {step!r}")
    return n


def run_closed_loop(brake_fmu: str | Path, vehicle_fmu: str | Path, *, stop_time: float = 3.5,
                    step: float = 1e-4,
                    brake_start: Mapping[str, float] | None = None,
                    vehicle_start: Mapping[str, float] | None = None,
                    record: Sequence[tuple[str, str]] = RECORDED,
                    stop_when_stopped: bool = False,
                    exchange: str = "jacobi", progress: bool | None = False) -> np.ndarray:
    """Co-simulate the closed loop from 0 to stop_time with communication step ``step``.

    brake_start / vehicle_start: start values (parameters, and inputs that are not
    connected, e.g. vehicle ``driver_pressure`` in Pa). stop_when_stopped: end the run at
    the first communication point after the vehicle came to rest. exchange: "jacobi"
    (outputs of t + h all read, then all passed on) or "gauss-seidel" (dependency
    order, re-reading each output after its FMU's inputs were set; OMSimulator's order).
    progress: a tqdm bar over simulated time for runs of more than fmu.PROGRESS_STEPS steps
    (None: only on a terminal, True: always, False: never).
    """
    if exchange not in EXCHANGES:
        raise UsageError(f"exchange must be one of {', '.join(EXCHANGES)}, got {exchange!r}")
    n = n_steps(stop_time, step)
    messages: list[str] = []
    comps = {}
    bar = progress_bar(n, progress, stop_time, desc="closed loop")
    try:
        comps["vehicle"] = _Component("vehicle", Path(vehicle_fmu), messages)
        comps["brake"] = _Component("brake", Path(brake_fmu), messages)
        for cname, var in record:
            comps[cname].vr(var)
        for a, av, b, bv in CONNECTIONS:
            comps[a].vr(av)
            comps[b].vr(bv)
        starts = {"vehicle": dict(vehicle_start or {}), "brake": dict(brake_start or {})}
        try:
            for cname in ("vehicle", "brake"):
                c = comps[cname]
                c.fmu.setupExperiment(startTime=0.0, stopTime=stop_time)
                for k, v in starts[cname].items():
                    c.set(k, v)
                c.fmu.enterInitializationMode()
            for cname in ("vehicle", "brake"):
                comps[cname].fmu.exitInitializationMode()
            # initial exchange in dependency order: vehicle outputs do not depend on brake_torque
            for a, av, b, bv in CONNECTIONS:
                comps[b].set(bv, comps[a].get(av))
            sample = _sampler(comps, record)
            rows = [(0.0, *sample())]
            # all connected variables are Reals: one getReal/setReal per component and step
            src = {name: [comps[a].vr(av) for a, av, b, bv in CONNECTIONS if a == name]
                   for name in comps}
            dst = {name: [comps[b].vr(bv) for a, av, b, bv in CONNECTIONS if b == name]
                   for name in comps}
            order = [(a, b) for a, av, b, bv in CONNECTIONS]
            # Gauss-Seidel: runs of consecutive connections between the same two FMUs,
            # exchanged one run after the other (get from a, set on b)
            runs = []
            for a, av, b, bv in CONNECTIONS:
                if runs and runs[-1][0] == a and runs[-1][1] == b:
                    runs[-1][2].append(comps[a].vr(av))
                    runs[-1][3].append(comps[b].vr(bv))
                else:
                    runs.append((a, b, [comps[a].vr(av)], [comps[b].vr(bv)]))
            runs = [(comps[a].fmu, comps[b].fmu, s, d) for a, b, s, d in runs]
            jacobi = exchange == "jacobi"
            brake, vehicle = comps["brake"].fmu, comps["vehicle"].fmu
            for k in range(n):
                t = k * step
                for c in (vehicle, brake):  # both step with the inputs of time t
                    c.doStep(currentCommunicationPoint=t, communicationStepSize=step)
                if jacobi:
                    # outputs at t + h, computed with the inputs held from t: these are
                    # recorded and passed on (the brake's outputs have direct feedthrough)
                    rows.append(((k + 1) * step, *sample()))
                    out = {name: list(comps[name].fmu.getReal(src[name])) if src[name] else []
                           for name in comps}
                    inp = {name: [] for name in comps}
                    for a, b in order:
                        inp[b].append(out[a].pop(0))
                    for name, vrs in dst.items():
                        if vrs:
                            comps[name].fmu.setReal(vrs, inp[name])
                else:
                    for fa, fb, s_vrs, d_vrs in runs:
                        fb.setReal(d_vrs, list(fa.getReal(s_vrs)))
                    rows.append(((k + 1) * step, *sample()))
                if bar is not None:
                    bar.step((k + 1) * step, None)
                if stop_when_stopped and comps["vehicle"].get("stopped"):
                    break
        except ValueError:
            raise
        except Exception as exc:
            raise CosimError(f"closed-loop co-simulation failed: {exc}", messages) from exc
    finally:
        if bar is not None:
            bar.close()
        for c in comps.values():
            c.close()
    dtype = [("time", float)]
    for cname, var in record:
        kind = comps_type(cname, var, vehicle_fmu, brake_fmu)
        dtype.append((f"{cname}.{var}", kind))
    return np.array(rows, dtype=dtype)


def _sampler(comps, record):
    """A function returning the recorded values in record order (batched per component/type)."""
    plan = []  # (component, type, [vr], [positions])
    for cname in comps:
        for kind in ("Real", "Integer", "Boolean"):
            pos = [i for i, (c, v) in enumerate(record)
                   if c == cname and comps[c].variables[v].type == kind]
            if pos:
                plan.append((comps[cname].fmu, kind,
                             [comps[cname].vr(record[i][1]) for i in pos], pos))
    size = len(record)

    def sample():
        row = [0.0] * size
        for fmu, kind, vrs, pos in plan:
            if kind == "Real":
                vals = fmu.getReal(vrs)
            elif kind == "Integer":
                vals = fmu.getInteger(vrs)
            else:
                vals = [int(x) for x in fmu.getBoolean(vrs)]
            for i, x in zip(pos, vals):
                row[i] = x
        return row
    return sample


def comps_type(cname: str, var: str, vehicle_fmu, brake_fmu):
    from fmpy import read_model_description

    md = read_model_description(str(vehicle_fmu if cname == "vehicle" else brake_fmu))
    v = next(x for x in md.modelVariables if x.name == var)
    return float if v.type == "Real" else np.int32


@dataclass
class Agreement:
    """Largest differences of two closed-loop results over the common columns."""

    max_abs: dict
    max_rel: dict  # max |a - b| / max |b| per column (relative to the column's scale)

    @property
    def worst_rel(self) -> float:
        return max(self.max_rel.values()) if self.max_rel else 0.0

    def summary(self) -> str:
        worst = max(self.max_rel, key=self.max_rel.get) if self.max_rel else "-"
        return f"worst relative difference {self.worst_rel:.3g} (column {worst})"


def compare(a: np.ndarray, b: np.ndarray, columns: Sequence[str] | None = None) -> Agreement:
    """Compare two results sample by sample (same length required)."""
    if len(a) != len(b):
        raise UsageError(f"results have {len(a)} and {len(b)} samples")
    cols = columns or [c for c in a.dtype.names if c != "time" and c in b.dtype.names]
    max_abs, max_rel = {}, {}
    for c in cols:
        x = np.asarray(a[c], dtype=float)
        y = np.asarray(b[c], dtype=float)
        d = float(np.max(np.abs(x - y)))
        scale = float(np.max(np.abs(y)))
        max_abs[c] = d
        max_rel[c] = d / scale if scale > 0 else d
    return Agreement(max_abs, max_rel)
