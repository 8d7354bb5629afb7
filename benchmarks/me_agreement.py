"""ME against CS of one twin build on every reference case (issue 26), and the ME events.

For the FMU given (the FMI 2.0 or the FMI 3.0 build, one build per process: two builds share a
model identifier), per case of the reference set (artifacts/reference): the CS run and the ME run
(fmpy's CVode at fmu.ME_RELATIVE_TOLERANCE, the harness's settings: the case's output grid, its
input table) and

  nrmse     RMS(ME - CS) / RMS(CS) of each of the case's signals over the whole run;
  events    the state events fmpy's CVode stopped for (record_events: a repeated time);
  cs_steps  the stick/slip transitions of the CS stepper (discbrake7dof.stepper, which the twin's C
            is line for line) over the same run, its inputs held over each communication step.

    python benchmarks/me_agreement.py --fmu DiscBrake7DOF-fmi3.fmu [--cases ...] [--json OUT]
"""
from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from discbrake7dof import physics, stepper  # noqa: E402
from harness.paths import REFERENCE_DIR  # noqa: E402
from harness.simulation.fmu import ME_RELATIVE_TOLERANCE, FMURunner  # noqa: E402
from harness.validation import reference_set  # noqa: E402


def nrmse(a, b) -> float:
    rms = float(np.sqrt(np.mean(b ** 2)))
    return float(np.sqrt(np.mean((a - b) ** 2)) / rms) if rms > 0 else float(np.max(np.abs(a)))


def stepper_transitions(loaded: reference_set.LoadedCase) -> int:
    """The CS stepper's stick/slip transitions over the case (inputs held per communication step)."""
    rec = loaded.record
    p = reference_set.CASES_BY_NAME[loaded.name].params() if loaded.name in reference_set.CASES_BY_NAME \
        else physics.DEFAULT
    h, T = rec["step_size"], rec["stop_time"]
    sv = rec["start_values"]
    n = int(round(T / h))
    t = np.arange(n) * h
    if loaded.inputs is not None:
        P = np.interp(t, loaded.inputs["time"], loaded.inputs["brake_pressure"])
        W = np.interp(t, loaded.inputs["time"], loaded.inputs["disc_speed"])
    else:
        P, W = np.full(n, sv["brake_pressure"]), np.full(n, sv["disc_speed"])
    it = stepper.StickSlipIntegrator(p, max_step=1e-4)
    F0 = physics.clamp_force(float(P[0]), p)
    it.set_initial(physics.equilibrium(F0, float(W[0]), p) if sv.get("start_at_equilibrium") else [0.0] * 14)
    for k in range(n):
        it.advance(h, physics.clamp_force(float(P[k]), p), float(W[k]))
    return it.n_events


def main(argv=None):
    from fmpy import simulate_fmu

    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--fmu", required=True)
    ap.add_argument("--cases", nargs="*")
    ap.add_argument("--json")
    a = ap.parse_args(argv)
    names = reference_set.select(a.cases, reference_set.list_cases(REFERENCE_DIR))
    out = {}
    with FMURunner(a.fmu) as cs_runner:
        md = cs_runner.model_description
        for name in names:
            loaded = reference_set.load_case(REFERENCE_DIR / name)
            rec = loaded.record
            signals = list(rec["signals"])
            kw = dict(stop_time=rec["stop_time"], output_interval=rec["step_size"])
            cs = cs_runner.run(dict(rec["start_values"]), input_signals=loaded.inputs, outputs=signals, **kw)
            me = simulate_fmu(cs_runner.unzipdir, fmi_type="ModelExchange", solver="CVode",
                              relative_tolerance=ME_RELATIVE_TOLERANCE, start_values=dict(rec["start_values"]),
                              input=loaded.inputs, output=signals, record_events=True,
                              model_description=md, **kw)
            t = me["time"]
            events = int(np.count_nonzero(np.diff(t) == 0.0))
            on_grid = me[np.searchsorted(t, cs["time"], side="right") - 1]
            assert np.allclose(on_grid["time"], cs["time"], rtol=0, atol=1e-12)
            out[name] = {"fmi": md.fmiVersion, "nrmse": {s: nrmse(on_grid[s], cs[s]) for s in signals},
                         "events": events, "cs_steps": stepper_transitions(loaded)}
            r = out[name]
            print(f"{name:28s} FMI {md.fmiVersion}  worst nrmse {max(r['nrmse'].values()):.2e} "
                  f"({max(r['nrmse'], key=r['nrmse'].get)})  ME events {events:4d}  CS stepper transitions "
                  f"{r['cs_steps']:4d}", flush=True)
    if a.json:
        Path(a.json).write_text(json.dumps(out, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
