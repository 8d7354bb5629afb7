"""FMI 2.0 Co-Simulation adapter of the Hu & Liu (2017) 7-DOF disc-brake model (pythonfmu).

A thin adapter: it registers the variables of discbrake7dof.interface, checks what
the host sets, and delegates the physics to discbrake7dof.physics and the stepping
to discbrake7dof.stepper. Run-time code uses only the standard library.

Errors: pythonfmu 0.7.0 turns every Python exception into fmi2Fatal, so every
error is first logged with fmi2Error status and a reason naming the variable, then
raised. (pythonfmu only forwards log messages when the host enabled debug logging.)
Every FMI entry point goes through fmi_guard, which keeps pythonfmu 0.7.0's
over-release on exceptions from corrupting the host's heap.
"""
import hashlib
import importlib
import importlib.util
import math
import os
import sys

from pythonfmu import Boolean, Fmi2Causality, Fmi2Slave, Fmi2Variability, Integer, Real
from pythonfmu.default_experiment import DefaultExperiment
from pythonfmu.enums import Fmi2Initial, Fmi2Status


def _load_guard():
    """fmi_guard.py shipped beside this file, under a private name (see its docstring)."""
    path = os.path.join(os.path.dirname(os.path.abspath(__file__)), "fmi_guard.py")
    name = "_fmi_guard_fmu_" + hashlib.sha1(path.encode()).hexdigest()[:12]
    if name not in sys.modules:
        spec = importlib.util.spec_from_file_location(name, path)
        sys.modules[name] = importlib.util.module_from_spec(spec)
        spec.loader.exec_module(sys.modules[name])
    return sys.modules[name]


guard = _load_guard()
# the physics the FMU was built with, even if the host has another discbrake7dof imported
_core = guard.load_beside(__file__, "discbrake7dof").__name__
physics, stepper, interface, stability = (importlib.import_module(f"{_core}.{m}") for m in
                                          ("physics", "stepper", "interface", "stability"))
_FF1, _FF2 = stepper.OUTPUT_NAMES.index("Ff1"), stepper.OUTPUT_NAMES.index("Ff2")


@guard.guard_entry_points
class DiscBrake7DOF(Fmi2Slave):
    author = "DiscBrake7DOF developers"
    description = ("7-DOF fixed-caliper disc-brake vibration model with Stribeck friction and "
                   "stick-slip (Hu & Liu 2017, doi 10.1155/2017/6023809)")
    license = "MIT"
    version = "0.1.0"
    default_experiment = DefaultExperiment(start_time=0.0, stop_time=3.0, step_size=1e-4)

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        defaults = physics.Parameters().as_dict()
        self._par = {name: float(defaults[name]) for name in interface.PARAMETERS}
        self._set = {name: spec[2] for name, spec in interface.SETTINGS.items()}
        self._inp = {name: spec[2] for name, spec in interface.INPUTS.items()}
        self._warned_negative_pressure = False
        self._integ = None
        self._p = None
        self._dirty = True
        self._stab_key = None  # (F, Omega, Parameters) of the cached live stability outputs
        self._warm = {}  # this instance's starting roots for the live eigenvalues
        # The value of every variable by value reference (None where the type differs):
        # fmi2GetReal/fmi2GetInteger, called for every output at every step, index these.
        n_vars = len(interface.INPUTS) + len(interface.OUTPUTS) + len(interface.INTEGER_OUTPUTS) \
            + len(interface.PARAMETERS) + len(interface.SETTINGS)
        self._reals = [None] * n_vars
        self._ints = [None] * n_vars
        self._vr = {}

        for name, (_, _, start, desc) in interface.INPUTS.items():
            self._register(Real, name, self._inp, causality=Fmi2Causality.input, start=start,
                           description=desc, setter=self._input_setter(name))
        for name, (_, _, desc) in interface.OUTPUTS.items():
            self._register(Real, name, None, causality=Fmi2Causality.output, description=desc,
                           variability=Fmi2Variability.continuous)
        for name, desc in interface.INTEGER_OUTPUTS.items():
            self._register(Integer, name, None, causality=Fmi2Causality.output, description=desc,
                           variability=Fmi2Variability.discrete)
        for name, (_, _, desc) in interface.PARAMETERS.items():
            self._register(Real, name, self._par, causality=Fmi2Causality.parameter,
                           variability=Fmi2Variability.fixed, initial=Fmi2Initial.exact,
                           description=desc, setter=self._parameter_setter(self._par, name))
        for name, (kind, _, _, desc) in interface.SETTINGS.items():
            self._register(Real if kind == "Real" else Boolean, name, self._set,
                           causality=Fmi2Causality.parameter, variability=Fmi2Variability.fixed,
                           initial=Fmi2Initial.exact, description=desc,
                           setter=self._parameter_setter(self._set, name))
        # outputs are written as one slice per step, in interface.OUTPUTS order
        self._out0 = self._vr[next(iter(interface.OUTPUTS))]
        self._vr_growth, self._vr_freq = self._vr["growth_rate"], self._vr["unstable_frequency"]
        self._vr_stuck1, self._vr_stuck2 = self._vr["stuck1"], self._vr["stuck2"]
        self._vr_n_unstable = self._vr["n_unstable"]
        assert tuple(interface.OUTPUTS)[:self._vr_growth - self._out0] == \
            stepper.OUTPUT_NAMES + ("clamp_force", "brake_torque")

    # ------------------------------------------------------------------ accessors
    def _register(self, cls, name, store, **kwargs):
        """Register variable `name`; `store` (a dict, or None for outputs) holds its value by name."""
        vr = len(self.vars)  # pythonfmu numbers variables in registration order
        values = self._ints if cls is Integer else self._reals
        if store is not None:
            if cls is not Boolean:
                values[vr] = store[name]
            getter = lambda: store[name]  # noqa: E731
        else:
            def getter():
                if self._dirty:
                    self._update_outputs()
                return values[vr]
        self.register_variable(cls(name, getter=getter, **kwargs))
        assert self.vars[vr].name == name
        self._vr[name] = vr

    def _fail(self, message):
        """Log the reason with fmi2Error status, then raise (pythonfmu reports fmi2Fatal)."""
        guard.fail(self, message)

    def _input_setter(self, name):
        def set_input(value):
            value = float(value)
            if not math.isfinite(value):
                self._fail(f"input {name} must be finite, got {value!r}")
            if name == "brake_pressure" and value < 0.0 and not self._warned_negative_pressure:
                self._warned_negative_pressure = True
                self.log(f"brake_pressure {value!r} Pa < 0 is treated as 0 (brake released); "
                         "this warning is given once", Fmi2Status.warning)
            self._inp[name] = value
            self._reals[self._vr[name]] = value
            self._dirty = True
        return set_input

    def _parameter_setter(self, store, name):
        def set_parameter(value):
            if isinstance(store[name], bool):
                store[name] = bool(value)
                return
            value = float(value)
            if not math.isfinite(value):
                self._fail(f"parameter {name} must be finite, got {value!r}")
            store[name] = value
            self._reals[self._vr[name]] = value
        return set_parameter

    # ------------------------------------------------------------------ FMI calls
    def exit_initialization_mode(self):
        self._prepare()

    def _prepare(self):
        """Check parameters, create the integrator and place the initial state."""
        try:
            p = physics.Parameters(**self._par).validated()
            integ = stepper.StickSlipIntegrator(p, max_step=self._set["max_step"])
        except ValueError as exc:
            self._fail(f"invalid parameter: {exc}")
        F, Omega = self._inputs(p)
        if self._set["start_at_equilibrium"]:
            integ.set_initial(physics.equilibrium(F, Omega, p))
        else:
            integ.set_initial([0.0] * 14)
        self._p, self._integ = p, integ
        self._update_outputs()

    def _inputs(self, p):
        return (physics.clamp_force(self._inp["brake_pressure"], p), self._inp["disc_speed"])

    def do_step(self, current_time, step_size):
        if self._integ is None:
            self._prepare()
        if not (step_size > 0.0 and math.isfinite(step_size)):
            self._fail(f"communication step size must be finite and > 0, got {step_size!r}")
        F, Omega = self._inputs(self._p)
        try:
            self._integ.advance(step_size, F, Omega)
        except stepper.IntegrationError as exc:
            self._fail(f"do_step at t = {current_time!r} s, step {step_size!r} s: {exc}")
        self._update_outputs(F, Omega)
        return True

    def _update_outputs(self, F=None, Omega=None):
        """Bring the outputs up to date with the state and the inputs (F [N], Omega [rad/s])."""
        if self._integ is None:
            self._prepare()
            return
        p, integ = self._p, self._integ
        if F is None:
            F, Omega = self._inputs(p)
        row = integ.outputs(F, Omega)  # stepper.OUTPUT_NAMES, then clamp_force and brake_torque
        row += (F, (row[_FF1] + row[_FF2]) * p.R_E)
        self._reals[self._out0:self._vr_growth] = row
        self._ints[self._vr_stuck1] = int(integ.modes[0] == stepper.STICK and F > 0.0)
        self._ints[self._vr_stuck2] = int(integ.modes[1] == stepper.STICK and F > 0.0)
        if self._stab_key is None or self._stab_key[0] != F or self._stab_key[1] != Omega \
                or self._stab_key[2] is not p:  # eigenvalues only when the inputs changed
            self._stab_key = (F, Omega, p)
            self._set_stability(*stability.live_outputs(F, Omega, p, self._warm))
        self._dirty = False

    def _set_stability(self, n_unstable, growth_rate, unstable_frequency):
        self._ints[self._vr_n_unstable] = int(n_unstable)
        self._reals[self._vr_growth], self._reals[self._vr_freq] = growth_rate, unstable_frequency

    # ------------------------------------------------------------------ fast getters
    def get_real(self, vrs):
        """fmi2GetReal: the host reads every output each step, so this is a hot path.

        Indexes the flat value list (outputs brought up to date once per call) instead
        of one getter call per variable.
        """
        return self._get_values(vrs, self._reals, "Real")

    def get_integer(self, vrs):
        return self._get_values(vrs, self._ints, "Integer")

    def _get_values(self, vrs, values, kind):
        if self._dirty:
            self._update_outputs()
        try:
            got = [values[vr] for vr in vrs]
        except IndexError:
            got = [None]
        if None in got:
            bad = next(vr for vr in vrs if vr >= len(values) or values[vr] is None)
            raise TypeError(f"variable with valueReference={bad} is not of type {kind}")
        return got

    # ------------------------------------------------------------------ FMU state
    def _get_fmu_state(self):
        stab = None
        if self._stab_key is not None:
            stab = [self._stab_key[0], self._stab_key[1], self._ints[self._vr_n_unstable],
                    self._reals[self._vr_growth], self._reals[self._vr_freq]]
        return {"par": dict(self._par), "set": dict(self._set), "inp": dict(self._inp),
                "warned": self._warned_negative_pressure, "stab": stab,
                "warm": {str(n): [[z.real, z.imag] for z in roots] for n, roots in self._warm.items()},
                "integ": None if self._integ is None else self._integ.get_state()}

    def _set_fmu_state(self, state):
        self._par.update(state["par"])
        self._set.update(state["set"])
        self._inp.update(state["inp"])
        for store in (self._par, self._set, self._inp):
            for name, value in store.items():
                if not isinstance(value, bool):
                    self._reals[self._vr[name]] = value
        self._warned_negative_pressure = bool(state["warned"])
        if state["integ"] is None:
            self._integ = None
        else:
            if self._integ is None or self._p != physics.Parameters(**self._par):
                self._p = physics.Parameters(**self._par).validated()
                self._integ = stepper.StickSlipIntegrator(self._p, max_step=self._set["max_step"])
            self._integ.max_step = float(self._set["max_step"])
            self._integ.set_state(state["integ"])
        self._warm = {int(n): tuple(complex(re, im) for re, im in roots)
                      for n, roots in state["warm"].items()}
        self._stab_key = None
        if state["stab"] is not None and self._p is not None:
            F, Omega, n, g, f = state["stab"]
            self._stab_key = (F, Omega, self._p)
            self._set_stability(n, g, f)
        self._dirty = True
