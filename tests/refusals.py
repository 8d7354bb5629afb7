"""Refusals of an FMU as a host sees them (fmpy, the FMI call's status and the logged reason),
shared by the native builds' tests (test_native.py, test_native_vehicle.py): each refused set,
parameter and step gives the pythonfmu build's reason."""
from __future__ import annotations

import pytest


def instance(path, name: str = "refusals"):
    """An fmpy FMUInstance of path with a name -> value reference table (inst.vr)."""
    from harness.simulation.fmu import FMUInstance

    inst = FMUInstance(path, name)
    inst.vr = {v.name: v.valueReference for v in inst.model_description.modelVariables}
    return inst


def refused(inst, call, *args) -> str:
    """Call an FMI function that must fail (fmi2Error, or fmi2Fatal from pythonfmu); return the
    error messages it logged."""
    from fmpy.fmi1 import FMICallException

    inst.messages.clear()
    with pytest.raises(FMICallException) as info:
        call(*args)
    assert info.value.status >= 3  # fmi2Error (pythonfmu: fmi2Fatal)
    return " ".join(m for m in inst.messages if m.startswith(("[ERROR]", "[FATAL]")))


def check_refusals(path, bad_sets, bad_parameters, bad_steps, name: str = "refusals") -> None:
    """Each (variable, value, reason) of bad_sets refused at fmi2SetReal, each of bad_parameters
    at fmi2ExitInitializationMode, each step of bad_steps at fmi2DoStep, every one on a fresh
    instance and with its reason logged."""
    for var, value, reason in bad_sets:
        inst = instance(path, name)
        f, vr = inst.fmu, inst.vr
        f.setupExperiment(startTime=0.0)
        assert reason in refused(inst, f.setReal, [vr[var]], [value])
        inst.close()
    for var, value, reason in bad_parameters:
        inst = instance(path, name)
        f, vr = inst.fmu, inst.vr
        f.setupExperiment(startTime=0.0)
        f.setReal([vr[var]], [value])
        f.enterInitializationMode()
        assert reason in refused(inst, f.exitInitializationMode)
        inst.close()
    for step in bad_steps:
        inst = instance(path, name)
        f = inst.fmu
        f.setupExperiment(startTime=0.0)
        f.enterInitializationMode()
        f.exitInitializationMode()
        assert "communication step size must be finite and > 0" in refused(inst, f.doStep, 0.0, step)
        inst.close()
