"""A pythonfmu slave with the DiscBrake7DOF interface and a do_step that does nothing.

Benchmarks run it beside the real FMU, with the same inputs, outputs and steps, to
measure the floor that fmpy and pythonfmu impose on every communication step.

With the parameter flat_getters = true (the default) its fmi2GetReal/fmi2GetInteger
index a flat value list, as the real FMU's do: the lowest floor, not inflated by
pythonfmu's one-getter-call-per-variable default (flat_getters = false).
"""
import os
import sys

from pythonfmu import Boolean, Fmi2Causality, Fmi2Slave, Fmi2Variability, Integer, Real

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from discbrake7dof import interface  # noqa: E402


class Trivial7DOF(Fmi2Slave):
    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self._v = {}
        self._flat = None  # the values by value reference (outputs never change here)
        for name, spec in interface.INPUTS.items():
            self._v[name] = spec[2]
            self.register_variable(Real(name, causality=Fmi2Causality.input, start=spec[2],
                                        getter=self._get(name), setter=self._put(name)))
        for name in interface.OUTPUTS:
            self._v[name] = 0.0
            self.register_variable(Real(name, causality=Fmi2Causality.output, getter=self._get(name)))
        for name in interface.INTEGER_OUTPUTS:
            self._v[name] = 0
            self.register_variable(Integer(name, causality=Fmi2Causality.output,
                                           variability=Fmi2Variability.discrete, getter=self._get(name)))
        self.flat_getters = True
        self.register_variable(Boolean("flat_getters", causality=Fmi2Causality.parameter,
                                       variability=Fmi2Variability.fixed))

    def _get(self, name):
        return lambda: self._v[name]

    def _put(self, name):
        def put(value):
            self._v[name] = value
            self._flat = None
        return put

    def get_real(self, vrs):
        return self._values(vrs) if self.flat_getters else super().get_real(vrs)

    def get_integer(self, vrs):
        return self._values(vrs) if self.flat_getters else super().get_integer(vrs)

    def _values(self, vrs):
        if self._flat is None:
            self._flat = [var.getter() for var in self.vars.values()]
        flat = self._flat
        return [flat[vr] for vr in vrs]

    def do_step(self, current_time, step_size):
        return True
