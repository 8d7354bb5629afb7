"""The FMI adapter (fmu_src/DiscBrake7DOF.py, fmi_slave.py) driven in-process (tests/slave_in_process.py).

Fast tests of what the slave publishes and refuses: the fast tier of mutmut's `outside`
suite (benchmarks/mutation_score.py --suite outside); the same behaviour through fmpy is
tested in test_fmu.py. No FMU is built: the tests call the slave's methods as pythonfmu's
C layer does. Expected values come from the core run directly on the same parameters and
inputs (discbrake7dof.stepper / physics / stability, the modules the adapter loaded), from
the interface tables, or by hand (F = max(p, 0) * A_piston, T = (Ff1 + Ff2) * R_E).
The foundation (fmi_slave.TableSlave, the guard, load_beside) is also tested on a small
slave of its own (``_toy_class``) for the variable kinds the brake does not use.

The references the guard adds on a refused call (for pythonfmu's C layer, which releases
them once too often) are left in place here, where no C layer releases them: each refused
call keeps its test's slave alive. Releasing them by hand would crash the test process
under a mutant that took none; only the test that counts them releases what it counted.
"""
from __future__ import annotations

import ctypes
import hashlib
import json
import math
import os
import sys

import pytest

from slave_in_process import Driven, load

DT = 1e-4


def _core():
    """(physics, stepper, stability, interface) as the adapter loaded them."""
    _, adapter = load()
    return adapter.physics, adapter.stepper, adapter.stability, adapter.interface


def _real_outputs():
    """Names of the Real outputs that come from the integrator row, clamp force, torque."""
    *_, interface = _core()
    names = list(interface.OUTPUTS)
    return names[:names.index("growth_rate")]


def _core_run(pressure, Omega, n, dt=DT, max_step=1e-4, z0=None, **params):
    """The core's own run: (Parameters, integrator, F, last row + [F, T])."""
    physics, stepper, _, _ = _core()
    p = physics.Parameters(**params).validated()
    integ = stepper.StickSlipIntegrator(p, max_step=max_step)
    integ.set_initial([0.0] * 14 if z0 is None else z0)
    F = max(pressure, 0.0) * p.A_piston
    row = integ.outputs(F, Omega)
    for _ in range(n):
        row = integ.advance_outputs(dt, F, Omega)
    names = stepper.OUTPUT_NAMES
    Ff1, Ff2 = row[names.index("Ff1")], row[names.index("Ff2")]
    return p, integ, F, list(row) + [F, (Ff1 + Ff2) * p.R_E]


def _published(d):
    return d.slave.get_real([d.vr[n] for n in _real_outputs()])


def _all_outputs(d):
    """Every output (Real and Integer), read as a host reads them."""
    *_, interface = _core()
    reals = d.slave.get_real([d.vr[n] for n in interface.OUTPUTS])
    ints = d.slave.get_integer([d.vr[n] for n in interface.INTEGER_OUTPUTS])
    return reals + ints


def _errors(d):
    return [m for s, m in d.log() if s.name == "error"]


# ============================================================================ the foundation

def test_the_adapter_runs_on_the_fmi_slave_under_test():
    """The adapter must stand on the fmi_slave module the tests import (under mutmut: the
    mutated one), not on a private copy."""
    fmi_slave, adapter = load()
    assert issubclass(adapter.DiscBrake7DOF, fmi_slave.TableSlave)


_TOYS = {}


def _toy_class():
    """A small TableSlave: a Real input u, a Real parameter gain, an Integer and a Boolean
    parameter (group "opts"), and outputs y = gain * u (Real), count = n0 + steps (Integer),
    on = flag (Boolean). Made once per fmi_slave module object (under mutmut: the mutant's)."""
    fmi_slave, _ = load()
    if fmi_slave not in _TOYS:
        class Toy(fmi_slave.TableSlave):
            def __init__(self, **kwargs):
                super().__init__(**kwargs)
                self.seen = []  # values on_set received, with the value stored at the time
                self.add_variables("input", [("u", 1.5, "an input")],
                                   on_set={"u": lambda v: self.seen.append((v, self.value("u")))})
                self.add_variables("parameter", [("gain", 2.0, "a gain")])
                self.add_variables("parameter", [("n0", 3, "first count")], kind="Integer",
                                   group="opts")
                self.add_variables("parameter", [("flag", False, "a flag")], kind="Boolean",
                                   group="opts")
                self.add_variables("output", [("y", None, "gain * u")])
                self.add_variables("output", [("count", None, "n0 + steps")], kind="Integer")
                self.add_variables("output", [("on", None, "flag")], kind="Boolean")
                self.starts = 0

            def _start(self):
                self.starts += 1
                self._model = {"steps": 0}

            def _update_outputs(self):
                vr = self._vr
                self._reals[vr["y"]] = self.value("gain") * self.value("u")
                self._ints[vr["count"]] = self.value("n0") + self._model["steps"]
                self._bools[vr["on"]] = self.value("flag")

            def _advance(self, current_time, step_size):
                self._model["steps"] += 1
                self._update_outputs()

        _TOYS[fmi_slave] = Toy
    return _TOYS[fmi_slave]


def _toy():
    slave = _toy_class()(instance_name="toy")
    return slave, dict(slave._vr)


def _toy_log(slave):
    out = [(r.status.name, r.msg) for r in slave.log_queue]
    slave.log_queue.clear()
    return out


def test_fail_logs_the_reason_as_error_then_raises_fmu_error():
    """fail() must log exactly the message with error status and raise FMUError with it."""
    fmi_slave, _ = load()
    slave, _ = _toy()
    with pytest.raises(fmi_slave.FMUError) as info:
        fmi_slave.fail(slave, "input u must be finite")
    assert str(info.value) == "input u must be finite"
    assert isinstance(info.value, ValueError)
    assert _toy_log(slave) == [("error", "input u must be finite")]


def test_entry_failed_logs_a_foreign_exception_but_not_an_fmu_error_again():
    """An FMUError was logged by fail(); any other exception is logged with the entry point."""
    fmi_slave, _ = load()
    slave, _ = _toy()
    fmi_slave.entry_failed(slave, "do_step", fmi_slave.FMUError("already logged"))
    assert _toy_log(slave) == []
    fmi_slave.entry_failed(slave, "get_real", KeyError(7))
    assert _toy_log(slave) == [("error", "get_real failed: KeyError(7)")]


def test_entry_failed_keeps_one_extra_reference_to_class_instance_and_log_queue():
    """pythonfmu 0.7.0 releases the class, the instance and the log queue once too often
    after an exception: the guard must add exactly one reference to each."""
    fmi_slave, _ = load()
    slave, _ = _toy()
    objs = (type(slave), slave, slave.log_queue)
    before = [sys.getrefcount(o) for o in objs]
    fmi_slave.entry_failed(slave, "set_real", fmi_slave.FMUError("x"))
    after = [sys.getrefcount(o) for o in objs]
    for o, a, b in zip(objs, after, before):  # release what was taken (none if none was)
        for _ in range(a - b):
            ctypes.pythonapi.Py_DecRef(ctypes.py_object(o))
    assert [a - b for a, b in zip(after, before)] == [1, 1, 1]


def test_fmi_entry_passes_the_result_through_and_marks_the_wrapper():
    """The guard must not change what a method returns, its name, or wrap a guarded one twice."""
    fmi_slave, _ = load()

    def get_thing(self, a, b):
        return (self, a, b)

    entry = fmi_slave.fmi_entry(get_thing)
    assert entry is not get_thing and entry.guarded is True
    assert entry.__name__ == "get_thing"
    assert entry("s", 1, 2) == ("s", 1, 2)
    assert fmi_slave.fmi_entry(entry) is entry
    own = fmi_slave.guarded(lambda self: 5)
    assert own.guarded is True and fmi_slave.fmi_entry(own) is own


def test_fmi_entry_logs_a_failure_under_the_method_name_and_re_raises_it():
    """An exception leaving a guarded entry point is logged (error) and raised unchanged."""
    fmi_slave, _ = load()
    slave, _ = _toy()

    def set_thing(self, value):
        raise KeyError(value)

    before = sys.getrefcount(slave)
    with pytest.raises(KeyError):
        fmi_slave.fmi_entry(set_thing)(slave, "v")
    assert sys.getrefcount(slave) - before == 1
    assert _toy_log(slave) == [("error", "set_thing failed: KeyError('v')")]


def test_every_entry_point_of_a_slave_class_is_guarded():
    """Each method pythonfmu's C layer calls must go through the guard (own or wrapper)."""
    fmi_slave, adapter = load()
    Fmi2Slave = fmi_slave.Fmi2Slave
    for cls in (adapter.DiscBrake7DOF, _toy_class()):
        for name in fmi_slave.ENTRY_POINTS:
            assert getattr(cls, name).guarded is True, (cls, name)
        assert cls.set_real is not Fmi2Slave.set_real  # wrapped: pythonfmu's own is unguarded
        assert cls.set_real.__wrapped__ is Fmi2Slave.set_real
        assert cls.get_real is fmi_slave.TableSlave.get_real  # guards itself: no wrapper
    guarded_cls = fmi_slave.guard_entry_points(type("Bare", (Fmi2Slave,), {}))
    assert all(getattr(guarded_cls, n).guarded for n in fmi_slave.ENTRY_POINTS)


def test_a_wrong_type_through_an_inherited_entry_point_is_logged_and_raised():
    """set_integer (pythonfmu's, wrapped by the guard) on a Real refuses with a logged reason."""
    slave, vr = _toy()
    with pytest.raises(TypeError):
        slave.set_integer([vr["gain"]], [4])
    (status, msg), = _toy_log(slave)
    assert status == "error" and msg.startswith("set_integer failed: TypeError(")


def test_load_beside_imports_a_module_under_a_private_name_once(tmp_path):
    """A module beside the slave is imported under _<name>_fmu_<sha1 of its path> and reused."""
    fmi_slave, _ = load()
    (tmp_path / "helper_mod.py").write_text("VALUE = 41\n")
    slave_file = str(tmp_path / "Slave.py")
    path = os.path.join(str(tmp_path), "helper_mod")
    private = "_helper_mod_fmu_" + hashlib.sha1(path.encode()).hexdigest()[:12]
    try:
        mod = fmi_slave.load_beside(slave_file, "helper_mod")
        assert mod.__name__ == private and sys.modules[private] is mod and mod.VALUE == 41
        (tmp_path / "helper_mod.py").write_text("VALUE = 42\n")
        assert fmi_slave.load_beside(slave_file, "helper_mod") is mod  # not imported again
        assert mod.VALUE == 41
    finally:
        sys.modules.pop(private, None)


def test_load_beside_imports_a_package_with_its_submodules(tmp_path):
    """A package folder beside the slave is imported with relative imports working."""
    fmi_slave, _ = load()
    pkg = tmp_path / "helper_pkg"
    pkg.mkdir()
    (pkg / "__init__.py").write_text("from .inner import X\n")
    (pkg / "inner.py").write_text("X = 'inner'\n")
    path = os.path.join(str(tmp_path), "helper_pkg")
    private = "_helper_pkg_fmu_" + hashlib.sha1(path.encode()).hexdigest()[:12]
    try:
        mod = fmi_slave.load_beside(str(tmp_path / "Slave.py"), "helper_pkg")
        assert mod.__name__ == private and mod.X == "inner"
        assert sys.modules[private + ".inner"].X == "inner"
    finally:
        for name in (private, private + ".inner"):
            sys.modules.pop(name, None)


def test_variables_are_registered_in_table_order_with_their_fmi_attributes():
    """Value references follow registration order; causality, variability, initial and start
    per causality and type are what modelDescription.xml advertises."""
    fmi_slave, _ = load()
    C, V, Initial = fmi_slave.Fmi2Causality, fmi_slave.Fmi2Variability, fmi_slave.Fmi2Initial
    slave, vr = _toy()
    assert vr == {"u": 0, "gain": 1, "n0": 2, "flag": 3, "y": 4, "count": 5, "on": 6}
    var = slave.vars
    assert [type(var[i]).__name__ for i in range(7)] == \
        ["Real", "Real", "Integer", "Boolean", "Real", "Integer", "Boolean"]
    assert var[0].causality == C.input and var[0].start == 1.5
    assert var[0].description == "an input"
    for i in (1, 2, 3):
        assert (var[i].causality, var[i].variability, var[i].initial) == \
            (C.parameter, V.fixed, Initial.exact)
    assert [var[i].variability for i in (4, 5, 6)] == [V.continuous, V.discrete, V.discrete]
    assert all(var[i].causality == C.output for i in (4, 5, 6))
    assert slave.values("input") == {"u": 1.5}
    assert slave.values("parameter") == {"gain": 2.0}
    assert slave.values("opts") == {"n0": 3, "flag": False}
    assert slave.values("output") == {"y": None, "count": None, "on": None}
    assert var[0].getter() == 1.5 and var[3].getter() is False


def test_the_brake_registers_the_interface_tables():
    """Every interface variable is registered, in table order, with its start value."""
    physics, _, _, interface = _core()
    d = Driven()
    names = (list(interface.INPUTS) + list(interface.OUTPUTS) + list(interface.INTEGER_OUTPUTS)
             + list(interface.PARAMETERS) + ["max_step", "start_at_equilibrium"])
    assert [d.slave.vars[i].name for i in range(len(names))] == names
    assert d.kind["stuck1"] == "Integer" and d.kind["start_at_equilibrium"] == "Boolean"
    assert d.slave.values("input") == {"brake_pressure": 0.0, "disc_speed": 0.0}
    assert d.slave.values("parameter") == physics.Parameters().as_dict()
    assert d.slave.values("settings") == {"max_step": 1e-4, "start_at_equilibrium": False}
    assert d.slave.vars[d.vr["k2"]].description == interface.PARAMETERS["k2"][2]
    assert d.slave.vars[d.vr["disc_speed"]].description == interface.INPUTS["disc_speed"][3]
    assert d.slave.vars[d.vr["a_y1"]].description == interface.OUTPUTS["a_y1"][2]


def test_setters_convert_to_the_variable_type():
    """Integers are stored as int, Booleans as bool, Reals as float (not the host's object)."""
    slave, vr = _toy()
    slave.set_integer([vr["n0"]], [True])
    slave.set_boolean([vr["flag"]], [1])
    slave.set_real([vr["gain"]], [3])
    n0, flag, gain = slave.value("n0"), slave.value("flag"), slave.value("gain")
    assert (type(n0), n0) == (int, 1)
    assert flag is True
    assert (type(gain), gain) == (float, 3.0)


@pytest.mark.parametrize("bad", [math.nan, math.inf, -math.inf])
def test_a_non_finite_real_parameter_is_refused_naming_it(bad):
    """A non-finite Real is refused with the causality, the name and the value; not stored."""
    fmi_slave, _ = load()
    slave, vr = _toy()
    with pytest.raises(fmi_slave.FMUError):
        slave.set_real([vr["gain"]], [bad])
    assert _toy_log(slave) == [("error", f"parameter gain must be finite, got {bad!r}")]
    assert slave.value("gain") == 2.0


def test_on_set_sees_the_checked_value_before_it_is_stored():
    """on_set receives the converted value while the old one is still stored."""
    slave, vr = _toy()
    slave.set_real([vr["u"]], [4])
    assert slave.seen == [(4.0, 1.5)] and type(slave.seen[0][0]) is float
    assert slave.value("u") == 4.0


def test_setting_an_input_brings_the_outputs_up_to_date_on_the_next_read():
    """A read after an input change must reflect it; a parameter change alone does not
    (parameters are fixed once initialized), and the model is started only once."""
    slave, vr = _toy()
    slave.exit_initialization_mode()
    assert slave.get_real([vr["y"]]) == [3.0]  # 2.0 * 1.5
    slave.set_real([vr["gain"]], [10.0])
    assert slave.get_real([vr["y"]]) == [3.0]
    slave.set_real([vr["u"]], [0.5])
    assert slave.get_real([vr["y"]]) == [5.0]  # 10 * 0.5
    assert slave.starts == 1


def test_each_getter_starts_the_model_on_a_first_read_before_initialization_ended():
    """Reading an output of a slave that was never initialized starts it first."""
    slave, vr = _toy()
    assert slave.value("y") is None
    assert slave.get_integer([vr["count"]]) == [3]
    slave2, _ = _toy()
    assert slave2.get_boolean([vr["on"]]) == [False]
    slave3, _ = _toy()
    assert slave3.get_real([vr["y"], vr["u"]]) == [3.0, 1.5]
    slave4, _ = _toy()
    assert slave4.vars[vr["y"]].getter() == 3.0
    assert [s.starts for s in (slave, slave2, slave3, slave4)] == [1, 1, 1, 1]


def test_the_output_getter_refreshes_only_when_the_inputs_changed():
    """pythonfmu's per-variable getter of an output must bring it up to date after an input
    change and not restart the model."""
    slave, vr = _toy()
    slave.exit_initialization_mode()
    slave.do_step(0.0, 0.1)
    slave.set_real([vr["u"]], [2.0])
    assert slave.vars[vr["y"]].getter() == 4.0
    assert slave.vars[vr["count"]].getter() == 4  # 3 + one step
    assert slave.starts == 1


def test_do_step_starts_an_uninitialized_slave_and_reports_success():
    """do_step without exit_initialization_mode starts the model, steps it, returns True."""
    slave, vr = _toy()
    assert slave.do_step(0.0, 0.5) is True
    assert slave.do_step(0.5, 0.5) is True
    assert slave.get_integer([vr["count"]]) == [5]
    assert slave.starts == 1


@pytest.mark.parametrize("bad", [0.0, -1e-4, math.inf, math.nan])
def test_a_non_positive_or_non_finite_step_is_refused(bad):
    """The communication step must be finite and > 0; the refusal is logged once, the model
    is not advanced."""
    fmi_slave, _ = load()
    slave, vr = _toy()
    slave.exit_initialization_mode()
    with pytest.raises(fmi_slave.FMUError):
        slave.do_step(0.0, bad)
    assert _toy_log(slave) == [
        ("error", f"communication step size must be finite and > 0, got {bad!r}")]
    assert slave.get_integer([vr["count"]]) == [3]


def test_a_tiny_positive_step_is_accepted():
    """The smallest positive float is a valid step (the check is > 0, not a magnitude)."""
    slave, vr = _toy()
    assert slave.do_step(0.0, 5e-324) is True
    assert slave.get_integer([vr["count"]]) == [4]


@pytest.mark.parametrize("getter,kind,vrs,bad", [
    ("get_real", "Real", ["y", "count", "on"], "count"),
    ("get_integer", "Integer", ["count", "flag"], "flag"),
    ("get_boolean", "Boolean", ["on", "flag", "gain"], "gain"),
])
def test_reading_a_variable_of_another_type_names_its_value_reference(getter, kind, vrs, bad):
    """fmi2Get<Type> on a variable of another type raises TypeError naming the first one."""
    slave, vr = _toy()
    slave.exit_initialization_mode()
    with pytest.raises(TypeError) as info:
        getattr(slave, getter)([vr[n] for n in vrs])
    expected = f"variable with valueReference={vr[bad]} is not of type {kind}"
    assert str(info.value) == expected
    assert _toy_log(slave) == [("error", f"{getter} failed: TypeError({expected!r})")]


def test_pending_outputs_are_formed_once_and_only_when_one_of_them_is_read():
    """Outputs formed on the first read: reading other variables must not form them, reading
    one of them (by any getter) forms them before the value is returned."""
    def form(slave):
        slave.formed += 1
        slave._reals[slave._vr["y"]] = -1.0
        slave._ints[slave._vr["count"]] = -2
        slave._bools[slave._vr["on"]] = True
        slave._pending = None

    for read in ("get_real", "get_integer", "get_boolean", "getter"):
        slave, vr = _toy()
        slave.exit_initialization_mode()
        slave.formed = 0
        slave._pending = (frozenset((vr["y"], vr["count"], vr["on"])), form)
        assert slave.get_real([vr["u"]]) == [1.5] and slave.get_integer([vr["n0"]]) == [3]
        assert slave.get_boolean([vr["flag"]]) == [False]
        assert slave.formed == 0
        if read == "get_real":
            assert slave.get_real([vr["u"], vr["y"]]) == [1.5, -1.0]
        elif read == "get_integer":
            assert slave.get_integer([vr["count"]]) == [-2]
        elif read == "get_boolean":
            assert slave.get_boolean([vr["on"]]) == [True]
        else:
            assert slave.vars[vr["y"]].getter() == -1.0
        assert slave.get_real([vr["y"]]) == [-1.0]
        assert slave.formed == 1, read


def test_the_fmu_state_restores_inputs_and_parameters_and_marks_outputs_stale():
    """The state holds every input and parameter value (not outputs); restoring it puts them
    back and the next read recomputes the outputs from them."""
    slave, vr = _toy()
    slave.exit_initialization_mode()
    state = slave._get_fmu_state()
    assert state == {"values": {"u": 1.5, "gain": 2.0, "n0": 3, "flag": False}, "adapter": None}
    slave.set_real([vr["u"], vr["gain"]], [7.0, 3.0])
    slave.set_boolean([vr["flag"]], [True])
    assert slave.get_real([vr["y"]]) == [21.0]
    slave._set_fmu_state(json.loads(json.dumps(state)))
    assert slave.values("input") == {"u": 1.5} and slave.values("parameter") == {"gain": 2.0}
    assert slave.get_real([vr["y"]]) == [3.0]
    assert slave.get_boolean([vr["on"]]) == [False]


def test_an_adapter_without_the_model_hooks_fails_loudly():
    """A TableSlave subclass that does not implement _start fails at initialization, logged."""
    fmi_slave, _ = load()

    class Hollow(fmi_slave.TableSlave):
        pass

    slave = Hollow(instance_name="hollow")
    with pytest.raises(NotImplementedError):
        slave.exit_initialization_mode()
    assert _toy_log(slave) == [("error", "exit_initialization_mode failed: NotImplementedError()")]
    with pytest.raises(NotImplementedError):
        fmi_slave.TableSlave._update_outputs(slave)
    with pytest.raises(NotImplementedError):
        fmi_slave.TableSlave._advance(slave, 0.0, 1.0)
    assert slave._adapter_state() is None


# ============================================================================ the brake adapter

def test_the_adapter_loads_its_foundation_beside_itself_under_a_private_name(monkeypatch):
    """_foundation() imports fmi_slave.py from the adapter's folder under
    _fmi_slave_fmu_<sha1 of the path>, once."""
    fmi_slave, adapter = load()
    path = os.path.join(os.path.dirname(os.path.abspath(adapter.__file__)), "fmi_slave")
    name = "_fmi_slave_fmu_" + hashlib.sha1(path.encode()).hexdigest()[:12]
    assert adapter._foundation() is sys.modules[name] is fmi_slave
    monkeypatch.delitem(sys.modules, name)
    fresh = adapter._foundation()
    assert fresh is not fmi_slave and fresh.__name__ == name and sys.modules[name] is fresh
    assert os.path.samefile(fresh.__file__, path + ".py")
    assert adapter._foundation() is fresh


def test_outputs_after_steps_equal_the_core_integrator_row():
    """Every Real output after 30 steps equals the core's row at the same F and Omega, with
    clamp_force = p * A_piston and brake_torque = (Ff1 + Ff2) * R_E appended."""
    d = Driven(brake_pressure=2.0e6, disc_speed=10.0).start()
    d.step(DT, 30)
    *_, expected = _core_run(2.0e6, 10.0, 30)
    assert _published(d) == expected
    assert d.get("clamp_force") == 720.0
    assert d.get("brake_torque") == pytest.approx((d.get("Ff1") + d.get("Ff2")) * 0.118, rel=1e-15)


def test_outputs_at_initialization_are_those_of_the_state_at_rest():
    """After exit_initialization_mode (no step) the outputs are the core's at rest."""
    d = Driven(brake_pressure=1.0e6, disc_speed=5.0).start()
    *_, expected = _core_run(1.0e6, 5.0, 0)
    assert _published(d) == expected
    assert d.get("y1") == 0.0 and d.get("clamp_force") == 360.0


def test_an_input_changed_between_steps_is_published_before_the_next_step():
    """Outputs read after an input change (no step) are those at the new inputs."""
    physics, stepper, _, _ = _core()
    d = Driven(brake_pressure=2.0e6, disc_speed=10.0).start().step(DT, 5)
    d.set("brake_pressure", 1.0e6)
    p, integ, F, _ = _core_run(2.0e6, 10.0, 5)
    row = integ.outputs(360.0, 10.0)
    assert _published(d)[:len(row)] == list(row)
    assert d.get("clamp_force") == 360.0
    d.step(DT)
    row = integ.advance_outputs(DT, 360.0, 10.0)
    assert _published(d)[:len(row)] == list(row)


def test_starting_at_equilibrium_places_the_sliding_equilibrium():
    """start_at_equilibrium = true starts at physics.equilibrium(F, Omega) of the inputs."""
    physics, *_ = _core()
    d = Driven(brake_pressure=2.0e6, disc_speed=10.0, start_at_equilibrium=True).start()
    z = physics.equilibrium(720.0, 10.0, physics.Parameters())
    assert any(v != 0.0 for v in z)
    *_, expected = _core_run(2.0e6, 10.0, 0, z0=z)
    assert _published(d) == expected
    assert [d.get(q) for q in ("y1", "x1", "xd")] == [z[0], z[3], z[6]]
    d.step(DT, 3)
    *_, expected = _core_run(2.0e6, 10.0, 3, z0=z)
    assert _published(d) == expected


def test_the_clamp_force_follows_every_pressure_change():
    """clamp_force = max(p, 0) * A_piston after each change of the pressure."""
    d = Driven(disc_speed=10.0).start()
    for pressure, F in ((1.0e6, 360.0), (2.5e6, 900.0), (1.0e6, 360.0), (0.0, 0.0)):
        d.set("brake_pressure", pressure)
        d.step(DT)
        assert d.get("clamp_force") == pytest.approx(F, rel=1e-15)


def test_a_negative_pressure_counts_as_zero_and_warns_once():
    """Negative pressure: clamp force 0 (brake released), one warning naming the value; a
    zero pressure is no warning."""
    d = Driven(disc_speed=10.0).start()
    d.set("brake_pressure", 0.0)
    assert d.log() == []
    d.set("brake_pressure", -3.0e5)
    (status, msg), = d.log()
    assert status.name == "warning"
    assert msg == ("brake_pressure -300000.0 Pa < 0 is treated as 0 (brake released); "
                   "this warning is given once")
    d.step(DT, 3)
    assert d.get("clamp_force") == 0.0 and d.get("brake_torque") == 0.0
    d.set("brake_pressure", -1.0)
    assert d.log() == []
    *_, expected = _core_run(0.0, 10.0, 3)
    assert _published(d) == expected


def test_stuck_flags_follow_each_lining_mode():
    """stuck1/stuck2 are 1 exactly while the inner/outer lining sticks (integrator modes),
    each lining on its own (an asymmetric brake, m2 = 2 m1, sticks one at a time)."""
    _, stepper, _, _ = _core()
    d = Driven(brake_pressure=2.0e6, disc_speed=0.5, m2=0.7).start()
    p, integ, F, _ = _core_run(2.0e6, 0.5, 0, m2=0.7)
    seen = set()
    for _ in range(160):
        d.step(DT)
        integ.advance_outputs(DT, F, 0.5)
        flags = (d.get("stuck1"), d.get("stuck2"))
        assert flags == tuple(int(m == stepper.STICK) for m in integ.modes)
        seen.add(flags)
    assert {(1, 0), (0, 1)} <= seen


def test_linings_held_by_a_small_clamp_force_at_standstill_are_stuck():
    """At Omega = 0 any F > 0 holds the linings (stuck = 1); with F = 0 nothing sticks."""
    d = Driven(brake_pressure=1000.0, disc_speed=0.0).start()  # F = 0.36 N
    d.step(DT, 2)
    assert (d.get("stuck1"), d.get("stuck2")) == (1, 1)
    d.set("brake_pressure", 0.0)
    d.step(DT)
    assert (d.get("stuck1"), d.get("stuck2")) == (0, 0)
    assert (d.get("mu1"), d.get("mu2")) == (0.27090 + 0.14479, 0.27090 + 0.14479)


def test_live_stability_outputs_equal_the_core_for_each_new_input():
    """growth_rate, unstable_frequency, n_unstable equal stability.live_outputs at the inputs
    of the last step, recomputed (with this instance's warm roots) only when they change."""
    physics, _, stability, _ = _core()
    p = physics.Parameters()
    warm = {}
    d = Driven(brake_pressure=2.0e6, disc_speed=10.0).start()
    seq = [(2.0e6, 10.0), (2.0e6, 10.0), (2.0e6, 10.5), (2.5e6, 10.5), (2.5e6, 11.0),
           (2.5e6, 11.0), (2.0e6, 10.0)]
    last = None
    for pressure, Omega in seq:
        d.set("brake_pressure", pressure)
        d.set("disc_speed", Omega)
        d.step(DT)
        F = pressure * p.A_piston
        if (F, Omega) != last:
            expected = stability.live_outputs(F, Omega, p, warm)
            last = (F, Omega)
        assert (d.get("n_unstable"), d.get("growth_rate"), d.get("unstable_frequency")) == expected
    assert expected[0] == 2 and expected[2] > 0.0


def test_live_stability_read_through_any_getter_is_formed():
    """The eigenvalue outputs are formed on the first read by get_integer or by the
    per-variable getter as well as by get_real."""
    physics, _, stability, _ = _core()
    expected = stability.live_outputs(720.0, 10.0, physics.Parameters(), {})
    d = Driven(brake_pressure=2.0e6, disc_speed=10.0).start()
    assert d.slave.get_integer([d.vr["n_unstable"]]) == [expected[0]]
    assert d.get("growth_rate") == expected[1]
    d2 = Driven(brake_pressure=2.0e6, disc_speed=10.0).start()
    assert d2.slave.vars[d2.vr["unstable_frequency"]].getter() == expected[2]
    assert type(d.get("n_unstable")) is int


def test_live_stability_at_standstill_is_that_of_the_stuck_system():
    """At Omega = 0 with F > 0: no unstable eigenvalue, negative growth rate, frequency 0."""
    physics, _, stability, _ = _core()
    d = Driven(brake_pressure=2.0e6, disc_speed=0.0).start().step(DT)
    n, g, f = stability.live_outputs(720.0, 0.0, physics.Parameters(), {})
    assert (d.get("n_unstable"), d.get("growth_rate"), d.get("unstable_frequency")) == (n, g, f)
    assert n == 0 and g < 0.0 and f == 0.0


def _bake(tmp_path, values):
    (tmp_path / "parameter_set.json").write_text(json.dumps({"source": "test.ssv", "values": values}))
    return str(tmp_path)


def test_a_baked_parameter_set_gives_the_start_values(tmp_path):
    """parameter_set.json in the resources folder sets the parameters' and settings' start
    values (names outside the tables ignored); the others keep the paper's values."""
    physics, *_ = _core()
    res = _bake(tmp_path, {"A_piston": 4.0e-4, "k2": 8.0e5, "max_step": 5e-5,
                           "start_at_equilibrium": True, "not_a_parameter": 1.0})
    d = Driven(resources=res)
    assert d.slave.values("parameter") == physics.Parameters(A_piston=4.0e-4, k2=8.0e5).as_dict()
    assert d.slave.values("settings") == {"max_step": 5e-5, "start_at_equilibrium": True}
    assert d.slave.vars[d.vr["k2"]].getter() == 8.0e5
    d.set("brake_pressure", 1.0e6)
    d.set("disc_speed", 10.0)
    d.start().step(DT, 2)
    z = physics.equilibrium(400.0, 10.0, physics.Parameters(A_piston=4.0e-4, k2=8.0e5))
    *_, expected = _core_run(1.0e6, 10.0, 2, max_step=5e-5, z0=z, A_piston=4.0e-4, k2=8.0e5)
    assert _published(d) == expected
    assert d.get("clamp_force") == pytest.approx(400.0, rel=1e-15)


def test_without_a_baked_file_the_start_values_are_the_papers(tmp_path):
    """A resources folder without parameter_set.json: the paper's brake."""
    _, adapter = load()
    assert adapter._baked_values(str(tmp_path)) == {}
    physics, *_ = _core()
    d = Driven(resources=str(tmp_path))
    assert d.slave.values("parameter") == physics.Parameters().as_dict()


def test_without_a_resources_folder_the_file_beside_the_module_is_read(tmp_path, monkeypatch):
    """resources None (a host that passes none): parameter_set.json beside the slave module."""
    _, adapter = load()
    _bake(tmp_path, {"m1": 0.4})
    monkeypatch.setattr(adapter, "__file__", str(tmp_path / "DiscBrake7DOF.py"))
    assert adapter._baked_values(None) == {"m1": 0.4}
    assert Driven().slave.value("m1") == 0.4


@pytest.mark.parametrize("name,value,reason", [
    ("m1", 0.0, "parameter m1 must be > 0, got 0.0"),
    ("k2", -1.0, "parameter k2 must be >= 0, got -1.0"),
    ("max_step", 1e-2, "max_step = 0.01 s is beyond the RK4 stability limit"),
    ("max_step", 1e-9, "max_step = 1e-09 s is below 1e-07 s"),
])
def test_a_bad_parameter_is_refused_at_initialization_naming_it(name, value, reason):
    """A parameter the core refuses fails exit_initialization_mode with a logged reason."""
    fmi_slave, _ = load()
    d = Driven(**{name: value})
    with pytest.raises(fmi_slave.FMUError) as info:
        d.start()
    (msg,) = _errors(d)
    assert msg == str(info.value) and msg.startswith("invalid parameter: " + reason)


@pytest.mark.parametrize("name", ["brake_pressure", "disc_speed"])
def test_a_non_finite_input_is_refused_naming_it(name):
    """NaN on an input is refused with the input's name; the stored value is kept."""
    fmi_slave, _ = load()
    d = Driven(brake_pressure=2.0e6, disc_speed=10.0).start()
    with pytest.raises(fmi_slave.FMUError):
        d.set(name, math.nan)
    assert _errors(d) == [f"input {name} must be finite, got nan"]
    assert d.slave.values("input") == {"brake_pressure": 2.0e6, "disc_speed": 10.0}


def test_a_non_positive_step_is_refused_with_a_logged_reason():
    """The brake's do_step refuses a zero step with an error logged before the raise."""
    d = Driven().start()
    d.log()
    with pytest.raises(ValueError, match="step size"):
        d.slave.do_step(0.0, 0.0)
    (status, msg), = d.log()
    assert status.name == "error" and "got 0.0" in msg


def test_a_state_that_blows_up_fails_the_step_with_time_and_step_in_the_reason():
    """An IntegrationError of the core becomes a logged FMUError naming t and the step."""
    fmi_slave, _ = load()
    d = Driven(brake_pressure=2.0e6, disc_speed=10.0).start()
    state = d.slave._get_fmu_state()
    state["adapter"]["integ"]["x"][0] = 1e308
    d.slave._set_fmu_state(state)
    with pytest.raises(fmi_slave.FMUError):
        d.slave.do_step(0.25, DT)
    assert _errors(d) == ["do_step at t = 0.25 s, step 0.0001 s: "
                          "the state became non-finite at t = 0.0001 s"]


def _replay(d, steps, changes=()):
    """Outputs after each of `steps` steps (inputs changed before the step numbers in
    `changes`: {step: (pressure, Omega)})."""
    out = []
    for k in range(steps):
        if k in dict(changes):
            pressure, Omega = dict(changes)[k]
            d.set("brake_pressure", pressure)
            d.set("disc_speed", Omega)
        d.step(DT)
        out.append(_all_outputs(d))
    return out


def _through_json(slave, state):
    return slave._fmu_state_from_bytes(slave._fmu_state_to_bytes(state))


def test_the_fmu_state_replays_bit_identically():
    """Get state, run, set state, run again: identical outputs, the live eigenvalues
    (warm roots) included, through pythonfmu's JSON serialization."""
    d = Driven(brake_pressure=2.0e6, disc_speed=10.0).start().step(DT, 5)
    _all_outputs(d)
    state = _through_json(d.slave, d.slave._get_fmu_state())
    changes = {2: (2.2e6, 10.5), 4: (2.4e6, 11.0)}
    first = _replay(d, 6, changes)
    d.slave._set_fmu_state(state)  # the inputs of the state come back too
    assert d.slave.values("input") == {"brake_pressure": 2.0e6, "disc_speed": 10.0}
    assert _replay(d, 6, changes) == first


def test_a_state_restored_in_another_instance_replays_identically():
    """A fresh instance given a state continues exactly as the original (warm roots, modes,
    the pending eigenvalue outputs) and reads the saved eigenvalue outputs before a step."""
    d = Driven(brake_pressure=2.0e6, disc_speed=10.0).start().step(DT, 4)
    _all_outputs(d)
    d.set("disc_speed", 10.5)
    d.step(DT)  # eigenvalues pending (inputs changed, not read yet)
    state = _through_json(d.slave, d.slave._get_fmu_state())
    e = Driven()
    e.slave._set_fmu_state(state)
    e.t = d.t
    assert _all_outputs(e) == _all_outputs(d)
    changes = {1: (2.3e6, 10.5)}
    assert _replay(e, 3, changes) == _replay(d, 3, changes)


def test_a_restored_state_keeps_the_eigenvalue_outputs_of_the_saved_read():
    """A state saved after a read restores the outputs read then, with nothing left to form
    (no eigenvalue computation pending for inputs that did not change)."""
    d = Driven(brake_pressure=2.0e6, disc_speed=10.0).start().step(DT)
    for Omega in (10.5, 11.0, 10.0):
        d.set("disc_speed", Omega)
        d.step(DT)
        saved = _all_outputs(d)
    state = _through_json(d.slave, d.slave._get_fmu_state())
    e = Driven()
    e.slave._set_fmu_state(state)
    assert e.slave._pending is None
    assert _all_outputs(e) == saved


def test_a_state_saved_before_any_eigenvalue_read_restores_and_forms_them():
    """A state taken before the eigenvalue outputs were ever formed restores, and the first
    read forms them for the saved inputs."""
    physics, _, stability, _ = _core()
    d = Driven(brake_pressure=2.0e6, disc_speed=10.0).start().step(DT, 2)
    state = _through_json(d.slave, d.slave._get_fmu_state())
    e = Driven()
    e.slave._set_fmu_state(state)
    n, g, f = stability.live_outputs(720.0, 10.0, physics.Parameters(), {})
    assert (e.get("n_unstable"), e.get("growth_rate"), e.get("unstable_frequency")) == (n, g, f)
    assert _all_outputs(e) == _all_outputs(d)


def test_a_state_of_an_unstarted_slave_restarts_from_its_values():
    """Restoring a state saved before initialization forgets the running model; the next
    step starts again at rest from the restored inputs."""
    d = Driven(brake_pressure=1.0e6, disc_speed=5.0)
    state = _through_json(d.slave, d.slave._get_fmu_state())
    assert state["adapter"]["integ"] is None and state["adapter"]["stab"] is None
    d.set("brake_pressure", 2.0e6)
    d.start().step(DT, 3)
    d.slave._set_fmu_state(state)
    assert d.slave._model is None
    d.t = 0.0
    d.step(DT, 2)
    *_, expected = _core_run(1.0e6, 5.0, 2)
    assert _published(d) == expected


def test_a_state_with_other_parameters_rebuilds_the_model_for_them():
    """A state saved by an instance with other parameters (A_piston, k2, max_step) runs with
    those: clamp force and outputs equal the core's for them."""
    src = Driven(brake_pressure=2.0e6, disc_speed=10.0, A_piston=4.0e-4, k2=8.0e5,
                 max_step=5e-5).start()
    state = _through_json(src.slave, src.slave._get_fmu_state())
    d = Driven(brake_pressure=2.0e6, disc_speed=10.0).start().step(DT, 2)
    _all_outputs(d)
    d.slave._set_fmu_state(state)
    assert d.get("clamp_force") == pytest.approx(800.0, rel=1e-15)
    d.t = 0.0
    d.step(DT, 3)
    *_, expected = _core_run(2.0e6, 10.0, 3, max_step=5e-5, A_piston=4.0e-4, k2=8.0e5)
    assert _published(d) == expected
    physics, _, stability, _ = _core()
    n, g, f = stability.live_outputs(2.0e6 * 4.0e-4, 10.0,
                                     physics.Parameters(A_piston=4.0e-4, k2=8.0e5), {})
    assert (d.get("n_unstable"), d.get("growth_rate")) == (n, g)


def test_a_state_with_another_max_step_keeps_the_model_and_uses_its_max_step():
    """Only max_step differs: the model is reused with the saved max_step."""
    src = Driven(brake_pressure=2.0e6, disc_speed=10.0, max_step=5e-5).start()
    state = _through_json(src.slave, src.slave._get_fmu_state())
    d = Driven(brake_pressure=2.0e6, disc_speed=10.0).start()
    model = d.slave._model
    d.slave._set_fmu_state(state)
    assert d.slave._model is model and model.max_step == 5e-5
    d.step(DT, 3)
    *_, expected = _core_run(2.0e6, 10.0, 3, max_step=5e-5)
    assert _published(d) == expected


def test_the_negative_pressure_warning_is_part_of_the_state():
    """Restoring a state saved before the warning lets it be given again (and after: not)."""
    d = Driven(disc_speed=10.0).start()
    before = d.slave._get_fmu_state()
    d.set("brake_pressure", -1.0)
    assert len(d.log()) == 1
    after = _through_json(d.slave, d.slave._get_fmu_state())
    d.slave._set_fmu_state(_through_json(d.slave, before))
    d.set("brake_pressure", -2.0)
    assert [s.name for s, _ in d.log()] == ["warning"]
    d.slave._set_fmu_state(after)
    d.set("brake_pressure", -3.0)
    assert d.log() == []


# ---------------------------------------------------------------- written against survivors

def test_outputs_are_brought_up_to_date_once_not_on_every_read():
    """Reads between input changes must not recompute the outputs (the host reads every
    output each step): one _update_outputs per initialization or input change."""
    Toy = _toy_class()

    class Counting(Toy):
        def _update_outputs(self):
            self.updates = getattr(self, "updates", 0) + 1
            super()._update_outputs()

    slave = Counting(instance_name="counting")
    vr = slave._vr
    slave.exit_initialization_mode()
    assert slave.updates == 1
    for _ in range(3):
        assert slave.get_real([vr["y"]]) == [3.0]
        assert slave.get_integer([vr["count"]]) == [3]
    assert slave.updates == 1
    slave.set_real([vr["u"]], [2.0])
    for _ in range(3):
        assert slave.get_real([vr["y"]]) == [4.0]
        assert slave.get_boolean([vr["on"]]) == [False]
    assert slave.updates == 2
    slave.do_step(0.0, 0.1)  # the toy's _advance writes the outputs itself
    for _ in range(3):
        assert slave.get_integer([vr["count"]]) == [4]
    assert slave.updates == 3


#: inputs where the live eigenvalues depend on the warm roots in the last bits: at
#: (1.5 MPa, 5 rad/s) reached from (1.0 MPa, 5 rad/s) the growth rate differs from the one
#: computed again from the roots of (1.5 MPa, 5 rad/s) itself
_FROM, _AT = (1.0e6, 5.0), (1.5e6, 5.0)


def _stability_first_and_again():
    """(eigenvalue outputs at _AT reached from _FROM, the same computed once more), by the core."""
    physics, _, stability, _ = _core()
    p = physics.Parameters()
    warm = {}
    stability.live_outputs(_FROM[0] * p.A_piston, _FROM[1], p, warm)
    first = stability.live_outputs(_AT[0] * p.A_piston, _AT[1], p, warm)
    again = stability.live_outputs(_AT[0] * p.A_piston, _AT[1], p, warm)
    assert first != again  # else the tests below could not tell the two apart
    return first, again


def _stability_of(d):
    return d.get("n_unstable"), d.get("growth_rate"), d.get("unstable_frequency")


def _stepped_to_the_second_inputs():
    """A slave stepped at _FROM, read, then stepped at _AT and read: (slave, the eigenvalue
    outputs at _AT, which equal those of the warm-started sequence)."""
    first, _ = _stability_first_and_again()
    d = Driven(brake_pressure=_FROM[0], disc_speed=_FROM[1]).start().step(DT)
    _stability_of(d)
    d.set("brake_pressure", _AT[0])
    d.step(DT)
    assert _stability_of(d) == first
    return d, first


def test_live_stability_is_not_recomputed_while_the_inputs_stay_the_same():
    """Steps at unchanged inputs keep the published eigenvalue outputs bit-identical (computed
    again they would jitter in the last bits, and cost 0.1-0.5 ms per step)."""
    d, first = _stepped_to_the_second_inputs()
    for _ in range(3):
        d.step(DT)
        assert _stability_of(d) == first
    d.step(DT)
    d.get("y1")  # a read of another output forms nothing either
    assert d.slave._pending is None


def test_a_restored_state_publishes_the_saved_eigenvalue_outputs_not_recomputed_ones():
    """The eigenvalue outputs of the saved read come back with the state (in another instance
    too), not recomputed from the restored warm roots."""
    d, first = _stepped_to_the_second_inputs()
    state = _through_json(d.slave, d.slave._get_fmu_state())
    for target in (d, Driven()):
        target.slave._set_fmu_state(state)
        target.get("y1")
        assert target.slave._pending is None
        assert _stability_of(target) == first
        target.t = d.t
        target.step(DT)
        assert _stability_of(target) == first
