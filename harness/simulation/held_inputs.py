"""Time-varying inputs are held over a communication step: the step that converges.

FMI 2.0 Co-Simulation gives the FMU its inputs at the start of each step and holds
them to its end (the FMU declares canInterpolateInputs="false": pythonfmu 0.7.0's
fmi2SetRealInputDerivatives answers fmi2Error, "FMI function not supported"). A
ramp becomes a staircase, and every stair is a small step input that excites the
brake's modes (78 Hz). The spurious response is proportional to the jump per step,
i.e. to rate x h. Measured (benchmarks/bench_held_inputs.py; docs/system-tools.md):
0 -> 2 MPa over 0.5 s at 100 rpm, RMS a_y1 over 0.3-0.5 s is 0.764 / 0.148 / 0.1274 /
0.1272 m/s^2 at h = 1e-3 / 1e-4 / 1e-5 / 3e-6 s, and mean a_x1 (0 in the limit)
2.04 / 0.206 / 0.021 / 0.006 m/s^2.

``steps_per_output`` picks, for an input table, how many communication steps the
harness takes per output interval so that no input jumps by more than JUMP_LIMIT in
one step: brake_pressure 40 Pa (the ramp above at h = 1e-5 s: RMS a_y1 within 0.2 %
of the h -> 0 value), disc_speed 1.5e-3 rad/s (the default stop, 50 km/h to rest in
3 s, at h = 1e-4 s; its onset speed is the same from h = 1e-3 to 3e-5 s).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

JUMP_LIMIT = {"brake_pressure": 40.0, "disc_speed": 1.5e-3}
"""Largest change of each input over one communication step [Pa, rad/s]."""

JUMP_UNIT = {"brake_pressure": "Pa", "disc_speed": "rad/s"}
"""The unit of each JUMP_LIMIT, for messages."""

MAX_STEPS_PER_OUTPUT = 100
"""More sub-steps than this per output interval are not taken (the choice says so)."""


@dataclass(frozen=True)
class HeldInputs:
    """The communication step chosen for an input table."""

    output_interval: float
    steps: int                   # communication steps per output interval
    rates: dict                  # input -> largest |du/dt| of the table (piecewise linear)

    @property
    def step(self) -> float:
        return self.output_interval / self.steps

    def jumps(self) -> dict:
        return {k: r * self.step for k, r in self.rates.items()}

    def converged(self) -> bool:
        return all(self.jumps()[k] <= JUMP_LIMIT[k] * (1 + 1e-9) for k in self.rates)

    def summary(self) -> str:
        jumps = ", ".join(f"{k} {v:.3g} {JUMP_UNIT[k]} (limit {JUMP_LIMIT[k]:g} {JUMP_UNIT[k]})"
                          for k, v in self.jumps().items())
        text = (f"inputs held over communication steps of {self.step:.3g} s ({self.steps} per output "
                f"interval {self.output_interval:g} s); largest jump per step: {jumps}")
        if not self.converged():
            text += (f"; NOT converged: more than {MAX_STEPS_PER_OUTPUT} steps per output interval "
                     "would be needed, shorten --output-interval")
        return text


def rates(signals: np.ndarray) -> dict:
    """Largest |du/dt| of each known input of a structured table (time + input columns),
    interpolated linearly between rows as fmpy does; a jump (repeated time) counts as
    infinitely fast."""
    t = np.asarray(signals["time"], dtype=float)
    out = {}
    for name in JUMP_LIMIT:
        if name not in (signals.dtype.names or ()):
            continue
        u = np.asarray(signals[name], dtype=float)
        du, dt = np.abs(np.diff(u)), np.diff(t)
        r = np.where(dt > 0, du / np.where(dt > 0, dt, 1.0), np.where(du > 0, np.inf, 0.0))
        out[name] = float(r.max()) if len(r) else 0.0
    return out


def steps_per_output(signals: np.ndarray, output_interval: float) -> HeldInputs:
    """The number of communication steps per output interval that keeps every input's jump
    per step within JUMP_LIMIT (at most MAX_STEPS_PER_OUTPUT)."""
    r = rates(signals)
    need = 1
    for name, rate in r.items():
        if rate > 0:
            k = math.ceil(rate * output_interval / JUMP_LIMIT[name] * (1 - 1e-9)) if math.isfinite(rate) \
                else MAX_STEPS_PER_OUTPUT
            need = max(need, k)
    return HeldInputs(output_interval, min(need, MAX_STEPS_PER_OUTPUT), r)


def jump_summary(time: np.ndarray, inputs: dict) -> str:
    """What a run's held inputs did: the largest jump per communication step of each input
    (a closed loop's inputs come from the other FMU), against JUMP_LIMIT, and until when
    each was above it."""
    t = np.asarray(time, dtype=float)
    parts = []
    for name, u in inputs.items():
        d = np.abs(np.diff(np.asarray(u, dtype=float)))
        if not len(d):
            continue
        over = np.nonzero(d > JUMP_LIMIT[name])[0]
        unit = JUMP_UNIT[name]
        text = f"{name} {d.max():.3g} {unit} (limit {JUMP_LIMIT[name]:g} {unit}"
        text += f"; above it until t = {t[over[-1] + 1]:.3g} s)" if len(over) else ")"
        parts.append(text)
    h = float(t[1] - t[0]) if len(t) > 1 else float("nan")
    return f"inputs held over communication steps of {h:.3g} s; largest jump per step: " + ", ".join(parts)
