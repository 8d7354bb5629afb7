"""FMI 2.0 Co-Simulation adapter of the quarter-vehicle model (pythonfmu, stdlib run-time).

The model and its variable tables live in quarter_vehicle.py beside this file
(shipped as a project file). This adapter stands on fmi_slave.TableSlave (shipped
beside it too: the variable store, the checks of what the host sets, the FMU state
and the FMI-boundary guard); it registers the variables and forwards do_step.
"""
import hashlib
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
qv = base.load_beside(__file__, "quarter_vehicle")


class QuarterVehicle(base.TableSlave):
    author = "DiscBrake7DOF developers"
    description = ("Quarter-vehicle / wheel longitudinal model (rigid rolling, first-order brake "
                   "hydraulics) that drives the DiscBrake7DOF brake FMU")
    license = "MIT"
    version = "0.1.0"
    default_experiment = DefaultExperiment(start_time=0.0, stop_time=3.5, step_size=1e-4)

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self._warned_adhesion = False
        self.add_variables("input", [(n, s[2], s[3]) for n, s in qv.INPUTS.items()])
        self.add_variables("output", [(n, None, s[2]) for n, s in qv.OUTPUTS.items()])
        self.add_variables("output", [(n, None, d) for n, d in qv.INTEGER_OUTPUTS.items()],
                           kind="Integer")
        self.add_variables("parameter", [(n, s[2], s[4]) for n, s in qv.PARAMETERS.items()])
        self._vr_torque, self._vr_demand = self._vr["brake_torque"], self._vr["driver_pressure"]
        # the real outputs, written as one slice, in qv.OUTPUTS order
        self._out0 = self._vr["disc_speed"]
        self._out1 = self._out0 + len(qv.OUTPUTS)
        self._vr_stopped = self._vr["stopped"]
        assert tuple(self.vars[vr].name for vr in range(self._out0, self._out1)) == \
            ("disc_speed", "brake_pressure", "vehicle_speed", "distance", "deceleration",
             "tyre_force", "adhesion_utilization")

    def _start(self):
        try:
            m = qv.QuarterVehicleModel(**self.values("parameter"))
        except ValueError as exc:
            self._fail(f"invalid parameter: {exc}")
        m.reset(self._reals[self._vr_demand])
        self._model = m

    def _update_outputs(self):
        m = self._model
        self._reals[self._out0:self._out1] = (
            m.omega, m.line_pressure(self._reals[self._vr_demand]), m.omega * m.rolling_radius,
            m.distance, m.deceleration, m.tyre_force, m.adhesion_utilization())
        self._ints[self._vr_stopped] = int(m.stopped)

    def _advance(self, current_time, step_size):
        m = self._model
        m.step(step_size, self._reals[self._vr_torque], self._reals[self._vr_demand])
        if not self._warned_adhesion and m.adhesion_utilization() > 1.0:
            self._warned_adhesion = True
            self.log(f"t = {current_time + step_size!r} s: the tyre force needs "
                     f"{m.adhesion_utilization():.3g} x the road adhesion; the wheel would lock and "
                     "the rigid-rolling model is no longer valid (warning given once)",
                     Fmi2Status.warning)
        self._update_outputs()

    def _adapter_state(self):
        m = self._model
        return {"warned": self._warned_adhesion, "model": None if m is None else
                (m.omega, m.distance, m.pressure, m.deceleration, m.tyre_force, m.stopped)}

    def _restore_adapter_state(self, state):
        self._warned_adhesion = bool(state["warned"])
        if state["model"] is None:
            self._model = None
        else:
            m = qv.QuarterVehicleModel(**self.values("parameter"))
            (m.omega, m.distance, m.pressure, m.deceleration, m.tyre_force,
             m.stopped) = state["model"]
            self._model = m
