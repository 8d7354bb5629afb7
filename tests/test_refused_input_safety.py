"""Refused inputs must not corrupt the host (pythonfmu 0.7.0 over-releases on exceptions).

Each cycle sends a NaN input (the FMU refuses it with an error status), then resets
the same instance with fmi2Reset and runs a normal case. Run in a child process so a
heap corruption shows up as a crash of the child, not of the test session.
"""
import subprocess
import sys
import textwrap


def test_many_refused_inputs_then_reset_and_run_normally(fmu_path):
    code = textwrap.dedent(f"""
        import gc, math, sys
        import numpy as np
        from fmpy import read_model_description, extract
        from fmpy.fmi2 import FMU2Slave
        md = read_model_description({str(fmu_path)!r})
        vr = {{v.name: v.valueReference for v in md.modelVariables}}
        s = FMU2Slave(guid=md.guid, unzipDirectory=extract({str(fmu_path)!r}),
                      modelIdentifier=md.coSimulation.modelIdentifier, instanceName="x")
        s.instantiate()

        def run():
            s.setupExperiment(startTime=0.0)
            s.enterInitializationMode()
            s.setReal([vr["brake_pressure"], vr["disc_speed"]], [2.0e6, 10.0])
            s.exitInitializationMode()
            t = 0.0
            for _ in range(200):
                s.doStep(t, 1e-4)
                t += 1e-4
            return s.getReal([vr["a_y1"], vr["y1"]])

        base = run()
        refused = 0
        for k in range(40):
            s.reset()
            s.setupExperiment(startTime=0.0)
            s.enterInitializationMode()
            try:
                s.setReal([vr["brake_pressure"]], [float("nan")])
            except Exception:
                refused += 1
            s.reset()
            assert run() == base
            junk = [list(range(50)) for _ in range(2000)]  # churn the allocator
            del junk
            gc.collect()
        s.terminate()
        s.freeInstance()
        print("ok", refused)
        sys.stdout.flush()
    """)
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=300)
    assert "ok 40" in proc.stdout, (proc.returncode, proc.stdout[-500:], proc.stderr[-2000:])
