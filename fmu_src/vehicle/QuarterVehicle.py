"""FMI 2.0 Co-Simulation adapter of the quarter-vehicle model (pythonfmu, stdlib run-time).

The model and its variable tables live in quarter_vehicle.py beside this file
(shipped as a project file); this adapter only registers the variables and
forwards do_step. Errors are logged with fmi2Error status before raising
(pythonfmu turns exceptions into fmi2Fatal), and every FMI entry point goes through
fmi_guard, which keeps pythonfmu 0.7.0's over-release on exceptions from corrupting
the host's heap.
"""
import hashlib
import importlib.util
import math
import os
import sys

from pythonfmu import Fmi2Causality, Fmi2Slave, Fmi2Variability, Integer, Real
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
qv = guard.load_beside(__file__, "quarter_vehicle")


@guard.guard_entry_points
class QuarterVehicle(Fmi2Slave):
    author = "DiscBrake7DOF developers"
    description = ("Quarter-vehicle / wheel longitudinal model (rigid rolling, first-order brake "
                   "hydraulics) that drives the DiscBrake7DOF brake FMU")
    license = "MIT"
    version = "0.1.0"
    default_experiment = DefaultExperiment(start_time=0.0, stop_time=3.5, step_size=1e-4)

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self._par = {name: spec[2] for name, spec in qv.PARAMETERS.items()}
        self._inp = {name: spec[2] for name, spec in qv.INPUTS.items()}
        self._model = None
        self._warned_adhesion = False
        for name, (_, _, start, desc) in qv.INPUTS.items():
            self.register_variable(Real(name, causality=Fmi2Causality.input, start=start,
                                        description=desc, getter=self._getter(self._inp, name),
                                        setter=self._input_setter(name)))
        for name, (_, _, desc, _) in qv.OUTPUTS.items():
            self.register_variable(Real(name, causality=Fmi2Causality.output, description=desc,
                                        variability=Fmi2Variability.continuous,
                                        getter=self._output_getter(name)))
        for name, desc in qv.INTEGER_OUTPUTS.items():
            self.register_variable(Integer(name, causality=Fmi2Causality.output, description=desc,
                                           variability=Fmi2Variability.discrete,
                                           getter=self._output_getter(name)))
        for name, (_, _, _, _, desc) in qv.PARAMETERS.items():
            self.register_variable(Real(name, causality=Fmi2Causality.parameter,
                                        variability=Fmi2Variability.fixed, initial=Fmi2Initial.exact,
                                        description=desc, getter=self._getter(self._par, name),
                                        setter=self._parameter_setter(name)))

    @staticmethod
    def _getter(store, name):
        return lambda: store[name]

    def _fail(self, message):
        """Log the reason with fmi2Error status, then raise (pythonfmu reports fmi2Fatal)."""
        guard.fail(self, message)

    def _input_setter(self, name):
        def set_input(value):
            value = float(value)
            if not math.isfinite(value):
                self._fail(f"input {name} must be finite, got {value!r}")
            self._inp[name] = value
        return set_input

    def _parameter_setter(self, name):
        def set_parameter(value):
            value = float(value)
            if not math.isfinite(value):
                self._fail(f"parameter {name} must be finite, got {value!r}")
            self._par[name] = value
        return set_parameter

    def _output_getter(self, name):
        def get():
            m = self._ensure_model()
            if name == "disc_speed":
                return m.omega
            if name == "brake_pressure":
                return m.line_pressure(self._inp["driver_pressure"])
            if name == "vehicle_speed":
                return m.omega * m.rolling_radius
            if name == "distance":
                return m.distance
            if name == "deceleration":
                return m.deceleration
            if name == "tyre_force":
                return m.tyre_force
            if name == "adhesion_utilization":
                return m.adhesion_utilization()
            if name == "stopped":
                return int(m.stopped)
            raise KeyError(name)
        return get

    def _ensure_model(self):
        if self._model is None:
            try:
                self._model = qv.QuarterVehicleModel(**self._par)
            except ValueError as exc:
                self._fail(f"invalid parameter: {exc}")
            self._model.reset(self._inp["driver_pressure"])
        return self._model

    def exit_initialization_mode(self):
        self._model = None
        self._ensure_model()

    def do_step(self, current_time, step_size):
        if not (step_size > 0.0 and math.isfinite(step_size)):
            self._fail(f"communication step size must be finite and > 0, got {step_size!r}")
        m = self._ensure_model()
        m.step(step_size, self._inp["brake_torque"], self._inp["driver_pressure"])
        if not self._warned_adhesion and m.adhesion_utilization() > 1.0:
            self._warned_adhesion = True
            self.log(f"t = {current_time + step_size!r} s: the tyre force needs "
                     f"{m.adhesion_utilization():.3g} x the road adhesion; the wheel would lock and "
                     "the rigid-rolling model is no longer valid (warning given once)",
                     Fmi2Status.warning)
        return True

    def _get_fmu_state(self):
        m = self._model
        return {"par": dict(self._par), "inp": dict(self._inp), "warned": self._warned_adhesion,
                "model": None if m is None else
                (m.omega, m.distance, m.pressure, m.deceleration, m.tyre_force, m.stopped)}

    def _set_fmu_state(self, state):
        self._par.update(state["par"])
        self._inp.update(state["inp"])
        self._warned_adhesion = bool(state["warned"])
        if state["model"] is None:
            self._model = None
        else:
            m = qv.QuarterVehicleModel(**self._par)
            (m.omega, m.distance, m.pressure, m.deceleration, m.tyre_force,
             m.stopped) = state["model"]
            self._model = m
