"""The FMU verbs' own Co-Simulation loop (harness.simulation.fmu.run_cs2, issue 25) gives what
fmpy's simulate_fmu gives, to the bit, for both builds: the same result array (columns, order,
dtypes, values), with and without input signals, with held inputs (steps_per_output), and a
last step clipped to stop_time; FMURunner.run takes it for FMI 2.0 CS and leaves input tables
it does not reproduce (time events) to fmpy."""
from __future__ import annotations

import numpy as np
import pytest

from harness.analysis import braking
from harness.analysis.history import CSV_OUTPUTS
from harness.operating_point import OperatingPoint, parameter_start_values
from harness.simulation import fmu as F

CASES = {
    "point, history outputs": dict(stop_time=0.4, outputs=list(CSV_OUTPUTS)),
    "point, every output": dict(stop_time=0.2),
    "clipped last step": dict(stop_time=0.00035),
    "stop inputs": dict(stop_time=0.4, inputs=True, outputs=list(braking.STOP_OUTPUTS)),
    "held inputs, k = 3": dict(stop_time=0.2, inputs=True, steps_per_output=3),
}


def _start(path, inputs):
    p = F.fmu_brake(path)
    if inputs:
        return parameter_start_values(p)
    return OperatingPoint.of(F=1000.0, rpm=150.0, parameters=p).start_values()


def _fmpy(path, case, monkeypatch):
    """The run through fmpy's simulate_fmu (the loop switched off)."""
    with monkeypatch.context() as m:
        m.setattr(F, "_fast_inputs_ok", lambda md, s: False)
        return _run(path, case)


def _run(path, case):
    case = dict(case)
    inputs = case.pop("inputs", False)
    with F.FMURunner(path) as r:
        return r.run(_start(path, inputs), output_interval=1e-4,
                     input_signals=braking.stop_signals(2e6, 50.0, 3.0) if inputs else None,
                     **case)


@pytest.mark.parametrize("name", list(CASES))
@pytest.mark.parametrize("build", ["pythonfmu", "native"])
def test_the_loop_gives_fmpys_result_to_the_bit(build, name, request, monkeypatch):
    path = request.getfixturevalue("fmu_path" if build == "pythonfmu" else "native_fmu")
    ref = _fmpy(path, CASES[name], monkeypatch)
    calls = []
    with monkeypatch.context() as m:   # FMURunner.run takes the loop, not simulate_fmu
        real = F.run_cs2
        m.setattr(F, "run_cs2", lambda *a, **k: calls.append(1) or real(*a, **k))
        got = _run(path, CASES[name])
    assert calls
    assert got.dtype == ref.dtype
    assert len(got) == len(ref) > 1
    assert got.tobytes() == ref.tobytes()


def test_time_events_in_the_inputs_stay_with_fmpy(native_fmu):
    md = F.FMURunner(native_fmu)
    try:
        ok = braking.stop_signals(2e6, 50.0, 3.0)
        assert F._fast_inputs_ok(md.model_description, ok)
        jump = np.array([(0.0, 1e6, 10.0), (0.1, 1e6, 10.0), (0.1, 2e6, 10.0), (0.2, 2e6, 10.0)],
                        dtype=braking.SIGNAL_DTYPE)
        assert not F._fast_inputs_ok(md.model_description, jump)
        assert not F._fast_inputs_ok(md.model_description, ok[["time", "disc_speed"]])
    finally:
        md.close()


def test_input_values_are_fmpys_interpolation():
    from fmpy.simulation import Input

    t = np.array([0.0, 0.3, 1.0, 2.5])
    table = np.array([[1.0, 2.0, -1.0, 7.0], [0.1, 0.7, 0.2, 0.0]])
    times = np.r_[np.linspace(0.0, 3.0, 301), 0.3, 1.0, 2.5, 1e-12]
    got = F._input_values(t, table, times)
    for i, x in enumerate(times):
        v, _ = Input.interpolate(time=x, t=t, table=table, after_event=True)
        assert got[i].tobytes() == np.asarray(v, dtype=float).tobytes()
