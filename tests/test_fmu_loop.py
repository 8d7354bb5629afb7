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


def test_the_row_readers_fill_each_groups_rows_from_its_first_and_name_a_refused_call():
    """_RowReaders (run_cs2's and run_sampled's one way of reading outputs), against C
    callbacks standing in for an FMU's fmi2GetReal / fmi2GetInteger: each row lands in its
    place, a late group is not read before its first row, and the first call with a status
    above fmi2Warning is named with its status."""
    import ctypes
    from types import SimpleNamespace

    vp = ctypes.c_void_p
    proto = ctypes.CFUNCTYPE(ctypes.c_int, vp, vp, ctypes.c_size_t, vp)
    calls = []

    def get_real(component, vrs, n, out):
        assert component == 1234
        refs = (ctypes.c_uint32 * n).from_address(vrs)
        values = (ctypes.c_double * n).from_address(out)
        for j in range(n):
            values[j] = 10.0 * len(calls) + refs[j]
        calls.append("Real")
        return 0

    def get_integer(component, vrs, n, out):
        (ctypes.c_int * n).from_address(out)[0] = -len(calls)
        calls.append("Integer")
        return 3 if len(calls) > 4 else 0   # fmi2Error from the second row it reads

    functions = {"fmi2GetReal": proto(get_real), "fmi2GetInteger": proto(get_integer)}
    fake = SimpleNamespace(component=vp(1234), _functions=functions)
    r = F._RowReaders(fake, [("Real", [1, 2], 0), ("Integer", [7], 2)], 4)
    assert r.component == 1234
    assert r.read(0) is None and r.read(1) is None and calls == ["Real", "Real"]
    assert r.read(2) is None and calls[2:] == ["Real", "Integer"]
    assert r.read(3) == ("fmi2GetInteger", 3)
    assert r.arrays[0].tolist() == [[1.0, 2.0], [11.0, 12.0], [21.0, 22.0], [41.0, 42.0]]
    assert r.arrays[1].shape == (2, 1) and r.arrays[1][0, 0] == -3
