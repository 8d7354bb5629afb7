#!/usr/bin/env python3
"""Speed of the DiscBrake7DOF FMU against the floor that fmpy + pythonfmu impose.

Case: v0 = 150 rpm, F = 1000 N, from rest, 3 s, output_interval 1e-4 s (30 000
communication steps) through fmpy.simulate_fmu. Printed, all measured in this run:

* the FMU's wall time;
* the wall time of Trivial7DOF, a pythonfmu FMU with the same variables whose
  do_step does nothing and whose getters index a flat list like the FMU's (the
  floor), with the same inputs and the same outputs recorded, and the ratio FMU /
  floor, for three recorded sets: the seven accelerations (what a host that records
  the vibration sees; the headline, target <= 2.0, aim 1.7), three outputs, and all
  outputs (fmpy's default; its cost per recorded variable lowers the ratio); also
  Trivial7DOF with pythonfmu's default one-call-per-variable getters, for comparison;
* the same with the pressure ramped (an fmpy input signal, half to twice the case's
  pressure over the run), the seven accelerations recorded: inputs that change every step,
  as in a co-simulation (the FMU then forms its live eigenvalue outputs only if read);
* the FMU's integrator (discbrake7dof.stepper) run in process, without FMI, through the
  call the FMU's do_step makes (advance_outputs: the step and the output row);
* the in-process scipy solutions: harness.analysis.scipy_reference (solve_ivp DOP853 with located
  stick/slip events) at the tolerance that meets the FMU's accuracy requirement
  (late-window RMS within 1 %), and the speed-ups over it (target >= 5).

Each figure is the best of --repeat runs, each run in a fresh process (a process
that already ran an FMU keeps its module), so the machine's load matters little.

With --instructions (needs valgrind) it also counts the machine instructions per
communication step of the FMU and of the floor (cachegrind, the difference of a 0.5 s and
a 1.5 s run, so start-up cancels): a figure that does not drift with the machine's load.

    python benchmarks/bench_fmu.py [--repeat 3] [--instructions]
"""
from __future__ import annotations

import argparse
import json
import os
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

HERE = Path(__file__).resolve().parent
REPO = HERE.parent
CASE = {"F": 1000.0, "rpm": 150.0, "stop_time": 3.0, "output_interval": 1e-4}
RECORDED = {  # what the host records: name -> fmpy's output list (None: all outputs)
    "seven accelerations": ["a_y1", "a_y2", "a_yc", "a_x1", "a_x2", "a_xc", "a_xd"],
    "3 outputs": ["a_y1", "y1", "brake_torque"],
    "all outputs": None,
}
HEADLINE = "seven accelerations"

_RUN_FMU = r"""
import json, sys, time
import fmpy
from discbrake7dof.physics import RPM, DEFAULT
case = json.loads(sys.argv[2])
sv = {"brake_pressure": case["F"] / DEFAULT.A_piston, "disc_speed": case["rpm"] * RPM}
sv.update(json.loads(sys.argv[3]) if len(sys.argv) > 3 else {})
signal = None
if case.get("ramp"):  # the pressure ramps from half to twice the case's over the run
    import numpy as np
    t = np.linspace(0.0, case["stop_time"], 11)
    p0 = sv.pop("brake_pressure")
    signal = np.array(list(zip(t, np.linspace(0.5 * p0, 2.0 * p0, 11), np.full(11, sv.pop("disc_speed")))),
                      dtype=[("time", float), ("brake_pressure", float), ("disc_speed", float)])
t0 = time.perf_counter()
r = fmpy.simulate_fmu(sys.argv[1], stop_time=case["stop_time"], output_interval=case["output_interval"],
                      start_values=sv, output=case.get("output"), input=signal)
wall = time.perf_counter() - t0
assert abs(r["time"][-1] - case["stop_time"]) < 1e-9, "truncated run"
print(json.dumps({"wall": wall, "rows": len(r)}), flush=True)
# pythonfmu 0.7.0's export library can abort the process at exit (NTNU-IHB/PythonFMU#229,
# see tests/conftest.py): the figure is out, so end without the interpreter's finalization
import os
os._exit(0)
"""

_RUN_STEPPER = r"""
import json, sys, time
from discbrake7dof import physics, stepper
case = json.loads(sys.argv[1])
F, W = case["F"], case["rpm"] * physics.RPM
integ = stepper.StickSlipIntegrator(physics.DEFAULT)
integ.set_initial([0.0] * 14)
n = int(round(case["stop_time"] / case["output_interval"]))
t0 = time.perf_counter()
for _ in range(n):
    integ.advance_outputs(case["output_interval"], F, W)  # the step and the row the FMU publishes
print(json.dumps({"wall": time.perf_counter() - t0}))
"""

_RUN_SCIPY = r"""
import json, sys, time
import numpy as np
from harness.analysis import scipy_reference as reference, metrics
case = json.loads(sys.argv[1]); rtol = float(sys.argv[2])
t0 = time.perf_counter()
from harness.paper import PARAMETERS
r = reference.solve(case["F"], case["rpm"], stop_time=case["stop_time"],
                    output_interval=case["output_interval"], p=PARAMETERS, rtol=rtol)
wall = time.perf_counter() - t0
late = r["time"] >= case["stop_time"] - 0.5
print(json.dumps({"wall": wall, "rms": metrics.rms(r["a_y1"][late])}))
"""


def _fresh(code: str, *args: str) -> dict:
    out = subprocess.run([sys.executable, "-c", code, *args], capture_output=True, text=True,
                         check=True, cwd=REPO)
    return json.loads(out.stdout.strip().splitlines()[-1])


def build_trivial(dest: Path) -> Path:
    """Build the Trivial7DOF FMU with the same modelDescription patching as the real one."""
    sys.path.insert(0, str(REPO))
    import build_fmu
    from pythonfmu.builder import FmuBuilder

    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        shutil.copy(HERE / "Trivial7DOF.py", tmp)
        shutil.copytree(REPO / "fmu_src" / "discbrake7dof", tmp / "discbrake7dof",
                        ignore=shutil.ignore_patterns("__pycache__"))
        raw = FmuBuilder.build_FMU(tmp / "Trivial7DOF.py", dest=tmp / "raw.fmu",
                                   project_files=[tmp / "discbrake7dof"])
        build_fmu.repack(raw, dest, build_fmu.patch_model_description)
    return dest


def instructions_per_step(fmu: Path, case: dict) -> tuple:
    """(instructions, L1 data misses) per communication step of fmpy.simulate_fmu on `fmu`,
    counted by valgrind's cachegrind as the difference of a 0.5 s and a 1.5 s run."""
    counts = []
    for stop in (0.5, 1.5):
        with tempfile.NamedTemporaryFile(suffix=".out") as out:
            run = subprocess.run(
                ["valgrind", "--tool=cachegrind", "--cache-sim=yes", f"--cachegrind-out-file={out.name}",
                 sys.executable, "-c", _RUN_FMU, str(fmu), json.dumps(dict(case, stop_time=stop))],
                capture_output=True, text=True, check=True, cwd=REPO)
        found = {}
        for line in run.stderr.splitlines():
            for key in ("I   refs:", "D1  misses:"):
                if key in line:
                    found[key] = int(line.split(key)[1].split()[0].replace(",", ""))
        counts.append((found["I   refs:"], found["D1  misses:"]))
    steps = round(1.0 / case["output_interval"])
    return tuple((b - a) / steps for a, b in zip(*counts))


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description="FMU speed against the fmpy/pythonfmu floor and scipy")
    ap.add_argument("--repeat", type=int, default=3, help="runs per figure (best is kept)")
    ap.add_argument("--instructions", action="store_true",
                    help="also count instructions per step with valgrind (cachegrind)")
    args = ap.parse_args(argv)
    if args.instructions and shutil.which("valgrind") is None:
        print("--instructions needs valgrind on PATH", file=sys.stderr)
        return 2
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        fmu = tmp / "DiscBrake7DOF.fmu"
        subprocess.run([sys.executable, str(REPO / "build_fmu.py"), "--output", str(fmu)],
                       check=True, capture_output=True)
        trivial = build_trivial(tmp / "Trivial7DOF.fmu")
        cases = {k: json.dumps(dict(CASE, output=v)) for k, v in RECORDED.items()}
        case = cases[HEADLINE]
        # interleaved, so that a slow phase of a shared machine hits every figure alike
        coarse = json.dumps(dict(CASE, output_interval=1e-3, output=RECORDED[HEADLINE]))
        ramp = json.dumps(dict(CASE, output=RECORDED[HEADLINE], ramp=True))
        walls = {"default": [], "step": [], "coarse": [], "ramp": [], "ramp floor": []}
        walls.update({(w, k): [] for k in RECORDED for w in ("fmu", "floor")})
        loads = []
        for _ in range(args.repeat):
            loads.append(os.getloadavg()[0])
            walls["coarse"].append(_fresh(_RUN_FMU, str(fmu), coarse)["wall"])
            for k, c in cases.items():
                walls[("fmu", k)].append(_fresh(_RUN_FMU, str(fmu), c)["wall"])
                walls[("floor", k)].append(_fresh(_RUN_FMU, str(trivial), c)["wall"])
            walls["default"].append(_fresh(_RUN_FMU, str(trivial), case,
                                           json.dumps({"flat_getters": False}))["wall"])
            walls["step"].append(_fresh(_RUN_STEPPER, case)["wall"])
            walls["ramp"].append(_fresh(_RUN_FMU, str(fmu), ramp)["wall"])
            walls["ramp floor"].append(_fresh(_RUN_FMU, str(trivial), ramp)["wall"])
        t_fmu, t_floor = min(walls[("fmu", HEADLINE)]), min(walls[("floor", HEADLINE)])
        t_default, t_step = min(walls["default"]), min(walls["step"])
        ratios = {k: sorted(f / t for f, t in zip(walls[("fmu", k)], walls[("floor", k)]))
                  for k in RECORDED}
        t_coarse = min(walls["coarse"])
        if args.instructions:
            counted = {name: instructions_per_step(path, dict(CASE, output=RECORDED[HEADLINE]))
                       for name, path in (("FMU", fmu), ("floor", trivial))}
    ref = _fresh(_RUN_SCIPY, json.dumps(CASE), "1e-10")
    # the loosest tolerance whose late-window RMS is within 1 % of the tight solution
    chosen = None
    for rtol in ("1e-4", "1e-5", "1e-6", "1e-7", "1e-8"):
        r = _fresh(_RUN_SCIPY, json.dumps(CASE), rtol)
        if abs(r["rms"] - ref["rms"]) <= 0.01 * ref["rms"]:
            chosen = (rtol, min([r["wall"]] + [_fresh(_RUN_SCIPY, json.dumps(CASE), rtol)["wall"]
                                             for _ in range(args.repeat - 1)]))
            break
    print(f"case: v0 = {CASE['rpm']:g} rpm, F = {CASE['F']:g} N, {CASE['stop_time']:g} s, "
          f"output_interval {CASE['output_interval']:g} s "
          f"({int(round(CASE['stop_time'] / CASE['output_interval']))} steps), best of {args.repeat}")
    print(f"load average during the runs: {', '.join(f'{x:.2f}' for x in loads)} "
          f"({os.cpu_count()} cores)")
    print(f"{'recorded':22s} {'FMU [s]':>8s} {'floor [s]':>9s} {'FMU/floor':>9s}   per-run ratios")
    for k in RECORDED:
        f, t = min(walls[("fmu", k)]), min(walls[("floor", k)])
        mark = "   <- headline (target <= 2.0, aim 1.7)" if k == HEADLINE else ""
        print(f"{k:22s} {f:8.3f} {t:9.3f} {f / t:9.2f}   "
              f"{', '.join(f'{r:.2f}' for r in ratios[k])}{mark}")
    t_ramp, t_ramp_floor = min(walls["ramp"]), min(walls["ramp floor"])
    print(f"{'ramped pressure (7 acc.)':22s} {t_ramp:8.3f} {t_ramp_floor:9.3f} "
          f"{t_ramp / t_ramp_floor:9.2f}   inputs change every step")
    print(f"Trivial7DOF, pythonfmu's default getters ({HEADLINE}): {t_default:.3f} s "
          f"(FMU / this = {t_fmu / t_default:.2f})")
    print(f"FMU compute above the floor         : {t_fmu - t_floor:8.3f} s")
    print(f"FMU's integrator in process (no FMI): {t_step:8.3f} s")
    print(f"scipy reference rtol 1e-10          : {ref['wall']:8.3f} s")
    if chosen:
        rtol, wall = chosen
        print(f"scipy reference rtol {rtol:5s} (1 %)   : {wall:8.3f} s")
        print(f"scipy(1 %) / FMU through fmpy       : {wall / t_fmu:8.2f}   (target >= 5)")
        print(f"scipy(1 %) / FMU compute            : {wall / max(t_fmu - t_floor, 1e-9):8.2f}")
        print(f"scipy(1 %) / integrator in process  : {wall / t_step:8.2f}")
    # not the target case: what a user gains with a coarser communication step, which keeps
    # RMS and frequency within 0.1 % (the FMU still substeps at max_step = 1e-4 s)
    if args.instructions:
        (i_fmu, d_fmu), (i_floor, d_floor) = counted["FMU"], counted["floor"]
        print(f"instructions per step ({HEADLINE}): FMU {i_fmu:,.0f}, floor {i_floor:,.0f}, "
              f"FMU/floor {i_fmu / i_floor:.2f}; the model's own {i_fmu - i_floor:,.0f}")
        print(f"L1 data-cache misses per step      : FMU {d_fmu:,.0f}, floor {d_floor:,.0f}")
    sc = _fresh(_RUN_SCIPY, coarse, chosen[0] if chosen else "1e-10")
    print(f"at output_interval 1e-3 (3000 steps): FMU {t_coarse:.3f} s, scipy "
          f"{sc['wall']:.3f} s, scipy / FMU = {sc['wall'] / t_coarse:.2f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
