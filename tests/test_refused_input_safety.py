"""Refused inputs must not corrupt the host (pythonfmu 0.7.0 over-releases on exceptions).

Each cycle sends a NaN input (the FMU refuses it with an error status), then resets
the same instance with fmi2Reset and runs a normal case. Run in a child process so a
heap corruption shows up as a crash of the child, not of the test session. Both FMUs
of the project stand on the same foundation and its guard (fmu_src/fmi_slave.py), so both
are run.
"""
import subprocess
import sys
import textwrap

import pytest

CASES = {  # FMU fixture: (inputs of the normal run, refused input, output read back)
    "fmu_path": ({"brake_pressure": 2.0e6, "disc_speed": 10.0}, "brake_pressure", ["a_y1", "y1"]),
    "vehicle_fmu": ({"brake_torque": 300.0}, "brake_torque", ["disc_speed", "distance"]),
}


#: the refused call of each cycle: the entry points with a guard of their own (do_step and
#: get_real, the calls of every step) and one through the guard's wrapper (set_real)
REFUSALS = {
    "NaN input": 's.setReal([vr[{refused_input!r}]], [float("nan")])',
    "NaN step": 's.exitInitializationMode(); s.doStep(0.0, float("nan"))',
    "zero step": "s.exitInitializationMode(); s.doStep(0.0, 0.0)",
    "Integer read as Real": "s.exitInitializationMode(); s.getReal([INTEGER])",
}


@pytest.mark.parametrize("refusal", sorted(REFUSALS))
@pytest.mark.parametrize("fixture", sorted(CASES))
def test_many_refused_inputs_then_reset_and_run_normally(fixture, refusal, request):
    fmu = str(request.getfixturevalue(fixture))
    inputs, refused_input, outputs = CASES[fixture]
    refused_call = REFUSALS[refusal].format(refused_input=refused_input)
    code = textwrap.dedent(f"""
        import gc, sys
        from fmpy import read_model_description, extract
        from fmpy.fmi2 import FMU2Slave
        md = read_model_description({fmu!r})
        vr = {{v.name: v.valueReference for v in md.modelVariables}}
        INTEGER = next(v.valueReference for v in md.modelVariables if v.type != "Real")
        s = FMU2Slave(guid=md.guid, unzipDirectory=extract({fmu!r}),
                      modelIdentifier=md.coSimulation.modelIdentifier, instanceName="x")
        s.instantiate()
        inputs = {inputs!r}

        def run():
            s.setupExperiment(startTime=0.0)
            s.enterInitializationMode()
            s.setReal([vr[n] for n in inputs], list(inputs.values()))
            s.exitInitializationMode()
            t = 0.0
            for _ in range(200):
                s.doStep(t, 1e-4)
                t += 1e-4
            return s.getReal([vr[n] for n in {outputs!r}])

        base = run()
        refused = 0
        for k in range(40):
            s.reset()
            s.setupExperiment(startTime=0.0)
            s.enterInitializationMode()
            try:
                {refused_call}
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
