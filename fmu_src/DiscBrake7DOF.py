"""FMI 2.0 Co-Simulation adapter of the Hu & Liu (2017) 7-DOF disc-brake model (pythonfmu).

A thin adapter on fmi_slave.TableSlave (shipped beside this file: the variable
store, the checks of what the host sets, the FMU state and the FMI-boundary guard).
It registers the variables of discbrake7dof.interface and delegates the physics to
discbrake7dof.physics, the stepping to discbrake7dof.stepper and the live
eigenvalues to discbrake7dof.stability. Run-time code uses only the standard library.
"""
import hashlib
import importlib
import importlib.util
import os
import sys

from pythonfmu.default_experiment import DefaultExperiment
from pythonfmu.enums import Fmi2Status


def _foundation():
    """fmi_slave.py shipped beside this file, under a private name (see its docstring)."""
    path = os.path.join(os.path.dirname(os.path.abspath(__file__)), "fmi_slave")
    name = "_fmi_slave_fmu_" + hashlib.sha1(path.encode()).hexdigest()[:12]
    if name not in sys.modules:
        spec = importlib.util.spec_from_file_location(name, path + ".py")
        sys.modules[name] = importlib.util.module_from_spec(spec)
        spec.loader.exec_module(sys.modules[name])
    return sys.modules[name]


base = _foundation()
# the physics the FMU was built with, even if the host has another discbrake7dof imported
_core = base.load_beside(__file__, "discbrake7dof").__name__
physics, stepper, interface, stability = (importlib.import_module(f"{_core}.{m}") for m in
                                          ("physics", "stepper", "interface", "stability"))
_FF1, _FF2 = stepper.OUTPUT_NAMES.index("Ff1"), stepper.OUTPUT_NAMES.index("Ff2")
_STICK = stepper.STICK
_clamp_force, _brake_torque = physics.clamp_force, physics.brake_torque
#: a parameter set baked in at build time (build --parameters FILE.ssv): {"source", "values"}
BAKED = "parameter_set.json"


def _baked_values(resources) -> dict:
    """Start values of the parameters the FMU was built with (empty: the paper's brake).

    Read from this instance's resources folder, not from beside this module: a host that
    loads two builds of this FMU runs the module of the first one for both (pythonfmu
    imports the slave by its name), while each instance gets its own resources path."""
    folder = resources or os.path.dirname(os.path.abspath(__file__))
    path = os.path.join(folder, BAKED)
    if not os.path.isfile(path):
        return {}
    import json

    with open(path, encoding="utf-8") as fh:
        return dict(json.load(fh)["values"])


class DiscBrake7DOF(base.TableSlave):
    author = "DiscBrake7DOF developers"
    description = ("7-DOF fixed-caliper disc-brake vibration model with Stribeck friction and "
                   "stick-slip (Hu & Liu 2017, doi 10.1155/2017/6023809)")
    license = "MIT"
    version = "0.1.0"
    default_experiment = DefaultExperiment(start_time=0.0, stop_time=3.0, step_size=1e-4)

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        baked = _baked_values(self.resources)
        defaults = physics.Parameters(**{k: v for k, v in baked.items()
                                         if k in interface.PARAMETERS}).as_dict()
        self._warned_negative_pressure = False
        self._p = None  # the validated Parameters of the running model (self._model)
        self._stab_key = None  # (F, Omega, Parameters) of the cached live stability outputs
        self._warm = {}  # this instance's starting roots for the live eigenvalues
        self._clamp = (None, None, 0.0)  # (pressure, Parameters, clamp force) of the last step
        self.add_variables("input", [(n, s[2], s[3]) for n, s in interface.INPUTS.items()],
                           on_set={"brake_pressure": self._check_pressure})
        self.add_variables("output", [(n, None, s[2]) for n, s in interface.OUTPUTS.items()])
        self.add_variables("output", [(n, None, d) for n, d in interface.INTEGER_OUTPUTS.items()],
                           kind="Integer")
        self.add_variables("parameter", [(n, float(defaults[n]), s[2])
                                         for n, s in interface.PARAMETERS.items()])
        for kind in ("Real", "Boolean"):
            self.add_variables("parameter", [(n, baked.get(n, s[2]), s[3])
                                             for n, s in interface.SETTINGS.items()
                                             if s[0] == kind], kind=kind, group="settings")
        vr = self._vr
        self._vr_p, self._vr_omega = vr["brake_pressure"], vr["disc_speed"]
        # outputs are written as one slice per step, in interface.OUTPUTS order
        self._out0 = vr[next(iter(interface.OUTPUTS))]
        self._vr_growth, self._vr_freq = vr["growth_rate"], vr["unstable_frequency"]
        self._vr_stuck1, self._vr_stuck2 = vr["stuck1"], vr["stuck2"]
        self._vr_n_unstable = vr["n_unstable"]
        # the live eigenvalues (~0.1-0.5 ms, every step while the inputs change): on the first read
        self._stability_pending = (frozenset((self._vr_growth, self._vr_freq, self._vr_n_unstable)),
                                   DiscBrake7DOF._form_stability)  # not bound: no cycle
        assert tuple(interface.OUTPUTS)[:self._vr_growth - self._out0] == \
            stepper.OUTPUT_NAMES + ("clamp_force", "brake_torque")

    def _check_pressure(self, value):
        if value < 0.0 and not self._warned_negative_pressure:
            self._warned_negative_pressure = True
            self.log(f"brake_pressure {value!r} Pa < 0 is treated as 0 (brake released); "
                     "this warning is given once", Fmi2Status.warning)

    # ------------------------------------------------------------------ the model
    def _integrator(self):
        """(validated Parameters, a new integrator) from the stored parameters and settings."""
        try:
            p = physics.Parameters(**self.values("parameter")).validated()
            return p, stepper.StickSlipIntegrator(p, max_step=self.value("max_step"))
        except ValueError as exc:
            self._fail(f"invalid parameter: {exc}")

    def _start(self):
        """Check parameters, create the integrator and place the initial state."""
        p, integ = self._integrator()
        F, Omega = self._inputs(p)
        if self.value("start_at_equilibrium"):
            integ.set_initial(physics.equilibrium(F, Omega, p))
        else:
            integ.set_initial([0.0] * 14)
        self._p, self._model = p, integ

    def _inputs(self, p):
        """(clamp force F [N], disc speed Omega [rad/s]) from the stored inputs.

        Hot path (every step): the clamp force is recomputed only when the pressure or
        the parameters changed."""
        reals = self._reals
        pressure = reals[self._vr_p]
        last = self._clamp
        if pressure != last[0] or p is not last[1]:
            last = self._clamp = (pressure, p, _clamp_force(pressure, p))
        return last[2], reals[self._vr_omega]

    def _advance(self, current_time, step_size):
        p, integ = self._p, self._model
        F, Omega = self._inputs(p)
        try:
            row = integ.advance_outputs(step_size, F, Omega)
        except stepper.IntegrationError as exc:
            self._fail(f"do_step at t = {current_time!r} s, step {step_size!r} s: {exc}")
        self._publish(row, p, integ, F, Omega)

    def _update_outputs(self, F=None, Omega=None):
        """Write the outputs for the state and the inputs (F [N], Omega [rad/s])."""
        p = self._p
        if F is None:
            F, Omega = self._inputs(p)
        self._publish(self._model.outputs(F, Omega), p, self._model, F, Omega)

    def _publish(self, row, p, integ, F, Omega):
        """Store an output row of the integrator (stepper.OUTPUT_NAMES), then clamp_force and
        brake_torque, the stuck flags and the live eigenvalue outputs (computed again only
        when the inputs changed)."""
        row += (F, _brake_torque(row[_FF1], row[_FF2], p))
        self._reals[self._out0:self._vr_growth] = row
        ints, (mode1, mode2) = self._ints, integ.modes
        ints[self._vr_stuck1] = 1 if mode1 == _STICK and F > 0.0 else 0
        ints[self._vr_stuck2] = 1 if mode2 == _STICK and F > 0.0 else 0
        key = self._stab_key
        if key is None or key[0] != F or key[1] != Omega or key[2] is not p:
            # eigenvalues only when the inputs changed, and only once they are read
            self._stab_key = (F, Omega, p)
            self._pending = self._stability_pending

    def _form_stability(self):
        """Write the live stability outputs for the inputs of the last step (see _publish)."""
        F, Omega, p = self._stab_key
        self._pending = None
        self._set_stability(*stability.live_outputs(F, Omega, p, self._warm))

    def _set_stability(self, n_unstable, growth_rate, unstable_frequency):
        self._ints[self._vr_n_unstable] = int(n_unstable)
        self._reals[self._vr_growth], self._reals[self._vr_freq] = growth_rate, unstable_frequency

    # ------------------------------------------------------------------ FMU state
    def _adapter_state(self):
        stab = None
        if self._stab_key is not None:  # with the values of the last read, and whether the
            # inputs changed since (pending: formed on the next read, from the same warm roots)
            stab = [self._stab_key[0], self._stab_key[1], self._ints[self._vr_n_unstable],
                    self._reals[self._vr_growth], self._reals[self._vr_freq],
                    self._pending is not None]
        return {"warned": self._warned_negative_pressure, "stab": stab,
                "warm": {str(n): [[z.real, z.imag] for z in roots] for n, roots in self._warm.items()},
                "integ": None if self._model is None else self._model.get_state()}

    def _restore_adapter_state(self, state):
        self._warned_negative_pressure = bool(state["warned"])
        if state["integ"] is None:
            self._model = None
        else:
            if self._model is None or self._p != physics.Parameters(**self.values("parameter")):
                self._p, self._model = self._integrator()
            self._model.max_step = float(self.value("max_step"))
            self._model.set_state(state["integ"])
        self._warm = {int(n): tuple(complex(re, im) for re, im in roots)
                      for n, roots in state["warm"].items()}
        self._stab_key, self._pending = None, None
        if state["stab"] is not None and self._p is not None:
            F, Omega, n, g, f, pending = state["stab"]
            self._stab_key = (F, Omega, self._p)
            if n is not None:  # None: never formed yet
                self._set_stability(n, g, f)
            if pending:
                self._pending = self._stability_pending
