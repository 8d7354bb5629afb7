#!/usr/bin/env python3
"""Speed of the native C twin (DiscBrake7DOF-native.fmu), all figures measured in one run.

Case: v0 = 150 rpm, F = 1000 N, from rest, 3 s at 1e-4 s (30 000 communication steps), the
seven accelerations read every step. Printed:

* through fmpy (simulate_fmu, the seven accelerations recorded): the twin's wall time and that
  of a do-nothing native FMU (the same FMU compiled with -DDBK_DO_NOTHING: the same variables,
  the same FMI plumbing, no model work), and the ratio twin / floor (target <= 1.3);
* in the C host (harness/simulation/c_host/fmi2_cs_host.c --time: set the inputs, step, read
  the seven accelerations every step): microseconds per step of the twin (target <= 0.5),
  of the do-nothing native FMU and of the pythonfmu FMU (with its libpython preloaded), and
  the ratio pythonfmu / twin (target >= 40);
* with --instructions (needs valgrind): instructions per step of the twin in the C host
  (cachegrind; the difference of a 1 s and a 3 s run, so start-up cancels).

Each wall time is the best of --repeat runs (each fmpy run in a fresh process, the twin's and
the floor's interleaved), so the machine's load matters little. Ratios, not absolute times, are the figures to compare.

    python benchmarks/bench_native.py [--repeat 3] [--instructions]
"""
from __future__ import annotations

import argparse
import json
import re
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

HERE = Path(__file__).resolve().parent
REPO = HERE.parent
sys.path.insert(0, str(REPO))

CASE = {"F": 1000.0, "rpm": 150.0, "stop_time": 3.0, "step": 1e-4}
ACC = ["a_y1", "a_y2", "a_yc", "a_x1", "a_x2", "a_xc", "a_xd"]

_FMPY_RUN = """
import json, os, sys, time
from fmpy import simulate_fmu
case = json.loads(sys.argv[2])
sv = case["start_values"]
t0 = time.perf_counter()
simulate_fmu(sys.argv[1], start_values=sv, stop_time=case["stop_time"], step_size=case["step"],
             output_interval=case["step"], output=case["outputs"])
print(time.perf_counter() - t0)
sys.stdout.flush()
os._exit(0)
"""


def start_values() -> dict:
    """The case's inputs for the paper's brake (its piston area turns F into the pressure)."""
    from discbrake7dof import physics

    p = physics.DEFAULT
    return {"brake_pressure": CASE["F"] / p.A_piston, "disc_speed": CASE["rpm"] * physics.RPM}


def fmpy_seconds(fmus: list, repeat: int) -> list:
    """Best wall time of each FMU, the runs interleaved (a, b, a, b, ...) so that a drift of
    the machine's load hits both alike."""
    case = dict(CASE, outputs=ACC, start_values=start_values())
    best = [float("inf")] * len(fmus)
    for _ in range(repeat):
        for i, fmu in enumerate(fmus):
            out = subprocess.run([sys.executable, "-c", _FMPY_RUN, str(fmu), json.dumps(case)],
                                 capture_output=True, text=True, check=True, cwd=REPO).stdout
            best[i] = min(best[i], float(out.split()[-1]))
    return best


def c_host_us(fmu: Path, host: Path, work: Path, repeat: int, env: dict, stop: float | None = None) -> float:
    from harness.simulation import importers

    sv = start_values()
    args = importers.c_host_command(fmu, sv, stop or CASE["stop_time"], CASE["step"], outputs=ACC,
                                    host=host, workdir=work, options=["--time"])
    best = float("inf")
    for _ in range(repeat):
        proc = subprocess.run(args, capture_output=True, text=True, env=env)
        if proc.returncode != 0:
            raise RuntimeError(f"C host failed on {fmu.name}: {proc.stderr[-1500:]}")
        best = min(best, float(proc.stdout.split()[-1]))
    return best


def instructions_per_step(fmu: Path, host: Path, work: Path) -> float | None:
    valgrind = shutil.which("valgrind")
    if valgrind is None:
        return None
    from harness.simulation import importers

    sv = start_values()
    counts = {}
    for stop in (1.0, 3.0):
        args = importers.c_host_command(fmu, sv, stop, CASE["step"], outputs=ACC, host=host,
                                        workdir=work / f"cg{stop}", options=["--time"])
        proc = subprocess.run([valgrind, "--tool=cachegrind", "--cache-sim=no",
                               f"--cachegrind-out-file={work / 'cg.out'}", *args],
                              capture_output=True, text=True, env={})
        m = re.search(r"I\s+refs:\s+([\d,]+)", proc.stderr)
        if proc.returncode != 0 or not m:
            return None
        counts[stop] = int(m.group(1).replace(",", ""))
    return (counts[3.0] - counts[1.0]) / (2.0 / CASE["step"])


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--instructions", action="store_true", help="also cachegrind instruction counts")
    args = ap.parse_args(argv)
    from harness.building import native_build
    from harness.simulation import importers
    from harness.building.pythonfmu import build_brake

    reason = native_build.unavailable_reason()
    if reason:
        print(f"cannot build the native twin: {reason}", file=sys.stderr)
        return 2
    with tempfile.TemporaryDirectory(prefix="bench_native_") as tmp:
        tmp = Path(tmp)
        twin = native_build.build_native(tmp / "twin" / "DiscBrake7DOF-native.fmu")
        floor = native_build.build_native(tmp / "floor" / "DiscBrake7DOF-native.fmu", do_nothing=True)
        py = build_brake(tmp / "py" / "DiscBrake7DOF.fmu")
        host = importers.compile_c_host(tmp / "host")
        t_twin, t_floor = fmpy_seconds([twin, floor], args.repeat)
        us_twin = c_host_us(twin, host, tmp / "h1", args.repeat, env={})
        us_floor = c_host_us(floor, host, tmp / "h2", args.repeat, env={})
        us_py = c_host_us(py, host, tmp / "h3", args.repeat, env=importers.c_host_environment(),
                          stop=0.5)  # 5000 steps are enough for a per-step figure
        ins = instructions_per_step(twin, host, tmp) if args.instructions else None
    steps = CASE["stop_time"] / CASE["step"]
    print(f"case: {CASE['rpm']:g} rpm, {CASE['F']:g} N, {CASE['stop_time']:g} s at "
          f"{CASE['step']:g} s ({steps:.0f} steps), seven accelerations read every step; "
          f"best of {args.repeat}")
    print("through fmpy (simulate_fmu):")
    print(f"  twin                      {t_twin:8.3f} s")
    print(f"  do-nothing native FMU     {t_floor:8.3f} s")
    print(f"  twin / do-nothing         {t_twin / t_floor:8.2f}   (target <= 1.3)")
    print("in the C host (fmi2_cs_host --time):")
    print(f"  twin                      {us_twin:8.3f} us/step   (target <= 0.5)")
    print(f"  do-nothing native FMU     {us_floor:8.3f} us/step")
    print(f"  pythonfmu FMU             {us_py:8.3f} us/step")
    print(f"  pythonfmu / twin          {us_py / us_twin:8.1f} x       (target >= 40)")
    if args.instructions:
        print(f"  twin, instructions/step   {ins:8.0f}" if ins else "  (no valgrind: no instruction counts)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
