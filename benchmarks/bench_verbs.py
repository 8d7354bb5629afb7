#!/usr/bin/env python3
"""Every verb beside the floor of its own work: what the user waits for is the tool or the model.

    python benchmarks/bench_verbs.py [--repeat 3]
                                     [--only help,eigen,history,run,drag,stop,validate,td,report]
                                     [--fmu PATH] [--native-fmu PATH]

Each verb runs as the user runs it, ``discbrake VERB ...`` in a fresh process (cold start,
its files written, its figures drawn), and its wall time is set beside a floor measured in
the same run:

* start-up: ``discbrake --help`` and ``discbrake history --help`` against a bare
  ``python -c pass`` (target: <= 0.3 s each);
* eigenvalue verbs (``stability`` without ``--time-domain``, ``modes``, ``sensitivity``) on a
  3 x 3 grid, figures included (target: <= 1.0 s wall);
* FMU verbs: ``history --force 1000 --rpm 150`` (3 s at 1e-4 s) against fmpy's
  ``simulate_fmu`` of the same case recording the same outputs, in a process of its own,
  timed around the call (target: wall <= 1.5 x floor + 0.5 s), for the pythonfmu FMU and the
  native twin;
* ``run``, ``drag``, ``stop``, ``validate`` at their defaults against simulate_fmu of their
  own runs one after another (start values, span, step, inputs and the outputs each records;
  validate: the reference set's cases), same target;
* ``stability --time-domain`` (72 cells, 2 workers) against the 72 ``simulate_fmu`` calls one
  after another (target: <= 0.5 x that sequential floor), for both builds;
* ``report`` (the main job), wall time and the sum of its steps.

Each figure is the best of --repeat runs (the machine's speed drifts); the table prints the
wall time, the floor, the ratio and whether the target is met, and the load average
before and after (a shared machine: compare ratios measured in one run, not runs).

The eigenvalue verbs' floor is the import of what they draw with (numpy and
matplotlib.pyplot in a fresh process): the part of their wall time that is not their
work. ``--baseline CMD`` also runs every verb with CMD instead of ``discbrake`` (e.g. a
script running an older checkout) in the same run, interleaved, and prints before/after.
benchmarks/compare_outputs.py compares the two runs' CSV and JSON files.
"""
from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
BIN = Path(sys.executable).with_name("discbrake")

_FLOOR = r"""
import json, sys, time
from fmpy import simulate_fmu, read_model_description
from harness.operating_point import OperatingPoint
from harness.simulation.fmu import fmu_brake
fmu, cases, stop, dt, outputs = sys.argv[1], json.loads(sys.argv[2]), float(sys.argv[3]), float(sys.argv[4]), json.loads(sys.argv[5])
p = fmu_brake(fmu)
md = read_model_description(fmu)
t0 = time.perf_counter()
for F, rpm in cases:
    sv = OperatingPoint.of(F=F, rpm=rpm, parameters=p).start_values()
    simulate_fmu(fmu, model_description=md, start_values=sv, stop_time=stop, output_interval=dt,
                 output=outputs or None, fmi_type="CoSimulation")
print(json.dumps(time.perf_counter() - t0))
"""


#: the floor of the FMU verbs run, drag, stop, validate: simulate_fmu of their cases one after
#: another, each with its own start values, span, step, inputs and recorded outputs (a JSON
#: file of cases, written by _fmu_verb_cases)
_FLOOR_CASES = r"""
import json, sys, time
import numpy as np
from fmpy import simulate_fmu, read_model_description
fmu, cases = sys.argv[1], json.load(open(sys.argv[2]))
md = read_model_description(fmu)
dtype = [("time", float), ("brake_pressure", float), ("disc_speed", float)]
t0 = time.perf_counter()
for c in cases:
    inputs = None if c["inputs"] is None else np.array([tuple(r) for r in c["inputs"]], dtype=dtype)
    simulate_fmu(fmu, model_description=md, start_values=c["start"], stop_time=c["stop"],
                 start_time=c.get("start_time", 0.0), output_interval=c["dt"], input=inputs,
                 output=c["outputs"], fmi_type="CoSimulation")
print(json.dumps(time.perf_counter() - t0))
"""


def _fmu_verb_cases(verb: str, fmu) -> list[dict]:
    """The FMU runs of a verb at its defaults, as the verb does them (start values, span,
    step, inputs, the outputs it records) for _FLOOR_CASES."""
    from harness.operating_point import OperatingPoint, parameter_start_values
    from harness.simulation.fmu import fmu_brake

    p = fmu_brake(fmu)

    def run(sv, stop, dt, outputs, inputs=None, start_time=0.0):
        return {"start": {k: (bool(v) if isinstance(v, bool) else float(v)) for k, v in sv.items()},
                "stop": float(stop), "dt": float(dt), "outputs": list(outputs) if outputs else None,
                "inputs": None if inputs is None else [list(map(float, r)) for r in inputs.tolist()],
                "start_time": float(start_time)}

    if verb == "run":
        from harness.commands.run import RUN_OUTPUTS
        from harness.paper import PAPER_CASES

        return [run(OperatingPoint.of(F=c.F, rpm=c.rpm, parameters=p).start_values(),
                    c.stop_time, 1e-4, RUN_OUTPUTS) for c in PAPER_CASES]
    if verb == "drag":
        from harness.analysis import braking

        return [run(OperatingPoint.of(pressure=braking.STOP_PRESSURE, rpm=r,
                                      parameters=p).start_values(), 1.5, 1e-4,
                    braking.DRAG_OUTPUTS) for r in braking.DRAG_RPMS]
    if verb == "stop":
        from harness.analysis import braking

        sig = braking.stop_signals(braking.STOP_PRESSURE, braking.STOP_SPEED_KMH,
                                   braking.STOP_DURATION)
        return [run(parameter_start_values(p), braking.STOP_DURATION, 1e-4,
                    braking.STOP_OUTPUTS, sig)]
    if verb == "validate":
        from harness.paths import REFERENCE_DIR
        from harness.validation import reference_set

        out = []
        for name in reference_set.list_cases(REFERENCE_DIR):
            c = reference_set.load_case(REFERENCE_DIR / name)
            rec = c.record
            out.append(run(rec["start_values"], rec["stop_time"], rec["step_size"],
                           rec["signals"], c.inputs, rec.get("start_time", 0.0)))
        return out
    raise ValueError(verb)


def _floor_cases(fmu, cases, tmp: Path) -> float:
    spec = tmp / "floor_cases.json"
    spec.write_text(json.dumps(cases))
    proc = subprocess.run([sys.executable, "-c", _FLOOR_CASES, str(fmu), str(spec)],
                          capture_output=True, text=True)
    if proc.returncode != 0:
        raise SystemExit(proc.stderr[-2000:])
    return float(proc.stdout.strip().splitlines()[-1])


def _wall(cmd, cwd, env=None) -> float:
    t0 = time.perf_counter()
    proc = subprocess.run(cmd, cwd=cwd, env=env, capture_output=True, text=True)
    wall = time.perf_counter() - t0
    if proc.returncode not in (0, 1):
        raise SystemExit(f"{' '.join(map(str, cmd))} failed ({proc.returncode}):\n{proc.stderr[-2000:]}")
    return wall


def _floor(fmu, cases, stop, dt, outputs) -> float:
    proc = subprocess.run([sys.executable, "-c", _FLOOR, str(fmu), json.dumps(cases), str(stop),
                           str(dt), json.dumps(outputs)], capture_output=True, text=True)
    if proc.returncode != 0:
        raise SystemExit(proc.stderr[-2000:])
    return float(proc.stdout.strip().splitlines()[-1])


def _best(fn, repeat):
    return min(fn() for _ in range(repeat))


def _bytecode_state() -> str:
    """How many of the tool's modules have current bytecode (the README's install compiles
    them; without it, where PYTHONDONTWRITEBYTECODE is set, every process compiles them)."""
    import importlib.util

    sources = [p for d in ("harness", "fmu_src") for p in (ROOT / d).rglob("*.py")]
    current = 0
    for src in sources:
        pyc = Path(importlib.util.cache_from_source(str(src)))
        current += pyc.exists() and pyc.stat().st_mtime >= src.stat().st_mtime
    return (f"the tool's bytecode: {current} of {len(sources)} modules compiled "
            f"(PYTHONDONTWRITEBYTECODE={os.environ.get('PYTHONDONTWRITEBYTECODE', '')!r})")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--only", default="help,eigen,history,run,drag,stop,validate,td,report")
    ap.add_argument("--fmu", default=None, help="the pythonfmu build (default: a fresh one)")
    ap.add_argument("--native-fmu", default=None, help="the native twin (default: a fresh one)")
    ap.add_argument("--baseline", default=None,
                    help="a command run like discbrake for before/after (e.g. an older checkout)")
    ap.add_argument("--keep", default=None, metavar="DIR",
                    help="run in DIR (a new folder) and keep every verb's output folder there "
                         "(o1, o2, ... in the order run) for benchmarks/compare_outputs.py")
    args = ap.parse_args(argv)
    if args.keep and Path(args.keep).exists():
        ap.error(f"--keep {args.keep}: exists (a new folder is made, none is overwritten)")
    print(f"load average before: {' '.join(f'{x:.2f}' for x in os.getloadavg())}")
    print(_bytecode_state())
    only = set(args.only.split(","))
    rows = []
    import contextlib

    keep = contextlib.nullcontext(args.keep) if args.keep else \
        tempfile.TemporaryDirectory(prefix="bench_verbs_")
    with keep as tmp:
        tmp = Path(tmp)
        tmp.mkdir(parents=True, exist_ok=True)
        from harness.building.pythonfmu import build_fmu

        builds = {"pythonfmu": Path(args.fmu) if args.fmu else build_fmu(tmp / "DiscBrake7DOF.fmu")}
        try:
            from harness.building import native_build

            builds["native"] = (Path(args.native_fmu) if args.native_fmu else
                                native_build.build_native(tmp / "DiscBrake7DOF-native.fmu"))
        except Exception as exc:  # noqa: BLE001 - no C compiler: the twin is left out, said so
            print(f"native twin left out: {exc}")
        work = tmp / "work"
        work.mkdir()
        k = [0]

        def out():
            k[0] += 1
            return str(work / f"o{k[0]}")

        def _cmd(exe, a):
            if a[0] == "--help" or "--help" in a:
                return [exe, *a]
            o = out()
            with open(tmp / "runs.txt", "a") as log:   # which folder is whose (--keep)
                log.write(f"{Path(o).name}\t{'before' if exe == args.baseline else 'after'}"
                          f"\t{' '.join(a)}\n")
            return [exe, *a, "--output-dir", o, "--no-progress"]

        before = {}

        def verb(*a):
            if args.baseline is None:
                return _best(lambda: _wall(_cmd(str(BIN), a), work), args.repeat)
            new, old = [], []
            for _ in range(args.repeat):   # interleaved: both see the same load
                old.append(_wall(_cmd(args.baseline, a), work))
                new.append(_wall(_cmd(str(BIN), a), work))
            before[" ".join(a)] = (min(old), min(new))
            return min(new)

        if "help" in only:
            bare = _best(lambda: _wall([sys.executable, "-c", "pass"], work), args.repeat)
            for a in (["--help"], ["history", "--help"]):
                w = verb(*a)
                rows.append((f"discbrake {' '.join(a)}", w, bare, "<= 0.3 s", w <= 0.3))
        if "eigen" in only:
            grid = ["--forces", "500,1000,1500", "--speeds", "25,100,250"]
            imports = _best(lambda: _wall([sys.executable, "-c", "import numpy, matplotlib.pyplot"],
                                          work), args.repeat)
            for a in (["stability", *grid], ["modes", "--no-animation", *grid],
                      ["sensitivity", *grid]):
                w = verb(*a)
                rows.append((f"discbrake {a[0]} (3 x 3)", w, imports, "<= 1.0 s", w <= 1.0))
        if "history" in only:
            from harness.analysis.history import CSV_OUTPUTS

            for kind, fmu in builds.items():
                w = verb("history", "--fmu", str(fmu), "--force", "1000", "--rpm", "150")
                f = _best(lambda: _floor(fmu, [[1000.0, 150.0]], 3.0, 1e-4, list(CSV_OUTPUTS)),
                          args.repeat)
                rows.append((f"history 1000 N 150 rpm ({kind})", w, f, "<= 1.5 floor + 0.5 s",
                             w <= 1.5 * f + 0.5))
        for name in ("run", "drag", "stop", "validate"):   # the other FMU verbs, at their defaults
            if name not in only:
                continue
            for kind, fmu in builds.items():
                a = [name, "--fmu", str(fmu)]
                if name == "run":  # no output folder: run prints its lines only
                    w = _best(lambda: _wall([str(BIN), *a], work), args.repeat) \
                        if args.baseline is None else None
                    if args.baseline is not None:
                        old, new = [], []
                        for _ in range(args.repeat):
                            old.append(_wall([args.baseline, *a], work))
                            new.append(_wall([str(BIN), *a], work))
                        before[" ".join(a)] = (min(old), min(new))
                        w = min(new)
                else:
                    w = verb(*a)
                cases = _fmu_verb_cases(name, fmu)
                f = _best(lambda: _floor_cases(fmu, cases, tmp), args.repeat)
                rows.append((f"{name} ({len(cases)} runs, {kind})", w, f, "<= 1.5 floor + 0.5 s",
                             w <= 1.5 * f + 0.5))
        if "td" in only:
            from harness.analysis.time_domain import OUTPUTS
            from harness.paper import PAPER_FORCES, PAPER_SPEEDS

            cells = [[f, v] for v in PAPER_SPEEDS for f in PAPER_FORCES]
            for kind, fmu in builds.items():
                w = verb("stability", "--time-domain", "--fmu", str(fmu), "--workers", "2")
                f = _best(lambda: _floor(fmu, cells, 3.0, 1e-3, list(OUTPUTS)), 1)
                rows.append((f"stability --time-domain, 72 cells ({kind})", w, f,
                             "<= 0.5 sequential floor", w <= 0.5 * f))
        if "report" in only:
            env = {**os.environ, "DISCBRAKE_ARTIFACTS": str(work)}
            w = _wall([str(BIN), "report", "--output-dir", out(), "--no-progress"], work, env)
            if args.baseline:
                before["report"] = (_wall([args.baseline, "report", "--output-dir", out(),
                                           "--no-progress"], work, env), w)
            old = before.get("report", (None,))[0]
            rows.append(("discbrake report", w, old, "2x faster than before (floor: before)",
                         None if old is None else w <= 0.5 * old))
    print(f"load average after: {' '.join(f'{x:.2f}' for x in os.getloadavg())}")
    print(f"{'what the user runs':48s} {'wall [s]':>9s} {'floor [s]':>9s} {'ratio':>6s}  target")
    for name, w, f, target, ok in rows:
        ratio = f"{w / f:6.2f}" if f else "     -"
        fl = f"{f:9.3f}" if f else "        -"
        verdict = "" if ok is None else ("met" if ok else "NOT met")
        print(f"{name:48s} {w:9.3f} {fl} {ratio}  {target} {verdict}")
    if before:
        print(f"\n{'before/after (--baseline, same run)':60s} {'before':>8s} {'after':>8s} {'x':>6s}")
        for a, (o, n) in before.items():
            print(f"{a[:60]:60s} {o:8.2f} {n:8.2f} {o / n:6.2f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
