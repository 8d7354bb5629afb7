"""The FMU's slave (fmu_src/DiscBrake7DOF.py on fmi_slave.TableSlave) driven in this process.

pythonfmu's C layer does nothing but call the slave's methods (``set_real``, ``do_step``,
``get_real``, ...); calling them here tests the adapter without building an FMU, in
milliseconds, which is what lets mutmut run the adapter's tests once per mutant
(benchmarks/mutation_score.py --suite outside). Tests that need the FMU as a host sees it
(fmpy, the C layer, a zip) stay in test_fmu.py and friends.

Both files are imported from fmu_src/ (in a mutmut stage, where there is none: from the path,
the stage's mutated copies first) under their own names, never taken from sys.modules: an FMU
that fmpy ran in this process earlier left its own DiscBrake7DOF module there (pythonfmu
imports the slave by name). The slave imports fmi_slave under a private name
(``_fmi_slave_fmu_<hash of its path>``); ``load()`` puts the fmi_slave module it imported in
that place first, so that the adapter's base is the very module object the tests use (under
mutmut: the mutated one), and checks that it is (a change of the naming rule fails here,
instead of testing a copy).
"""
from __future__ import annotations

import hashlib
import importlib
import importlib.machinery
import importlib.util
import os
import sys
from pathlib import Path

FMU_SRC = Path(__file__).resolve().parents[1] / "fmu_src"


_LOADED = {}


def _module(name: str):
    """Module `name` (name.py) imported from FMU_SRC in the checkout, or from the path (a
    mutmut stage's mutants/ first) where there is no fmu_src/, under its own name: the name
    mutmut's trampolines key on. Not taken from sys.modules, where pythonfmu may have put the
    DiscBrake7DOF module of an FMU extracted by another test; whatever stood there before is
    put back, so that FMUs loaded later in the process run their own code."""
    if name in _LOADED:
        return _LOADED[name]
    if FMU_SRC.is_dir():
        spec = importlib.util.spec_from_file_location(name, FMU_SRC / f"{name}.py")
    else:
        spec = importlib.machinery.PathFinder.find_spec(name, sys.path)
    module = importlib.util.module_from_spec(spec)
    before = sys.modules.get(name)
    sys.modules[name] = module
    try:
        spec.loader.exec_module(module)
    finally:
        if before is None:
            del sys.modules[name]
        else:
            sys.modules[name] = before
    _LOADED[name] = module
    return module


def load():
    """(fmi_slave module, DiscBrake7DOF module), imported in this process."""
    if "DiscBrake7DOF" in _LOADED:
        return _LOADED["fmi_slave"], _LOADED["DiscBrake7DOF"]
    fmi_slave = _module("fmi_slave")
    origin = FMU_SRC / "DiscBrake7DOF.py" if FMU_SRC.is_dir() else \
        Path(importlib.machinery.PathFinder.find_spec("DiscBrake7DOF", sys.path).origin)
    path = os.path.join(os.path.dirname(os.path.abspath(origin)), "fmi_slave")
    sys.modules.setdefault("_fmi_slave_fmu_" + hashlib.sha1(path.encode()).hexdigest()[:12], fmi_slave)
    adapter = _module("DiscBrake7DOF")
    assert adapter.base is fmi_slave, "the adapter's foundation is not the fmi_slave under test"
    return fmi_slave, adapter


class Driven:
    """One slave instance with name-based access (value references from its own table)."""

    def __init__(self, resources=None, **settings):
        _, adapter = load()
        self.slave = adapter.DiscBrake7DOF(instance_name="in-process", resources=resources)
        self.vr = {v.name: vr for vr, v in self.slave.vars.items()}
        self.kind = {v.name: type(v).__name__ for v in self.slave.vars.values()}
        for name, value in settings.items():
            self.set(name, value)

    def set(self, name, value):
        kind = self.kind[name]
        getattr(self.slave, {"Real": "set_real", "Integer": "set_integer",
                             "Boolean": "set_boolean"}[kind])([self.vr[name]], [value])

    def get(self, name):
        kind = self.kind[name]
        return getattr(self.slave, {"Real": "get_real", "Integer": "get_integer",
                                    "Boolean": "get_boolean"}[kind])([self.vr[name]])[0]

    def start(self):
        self.slave.setup_experiment(0.0, None, None)
        self.slave.enter_initialization_mode()
        self.slave.exit_initialization_mode()
        self.t = 0.0
        return self

    def step(self, dt, n=1):
        for _ in range(n):
            assert self.slave.do_step(self.t, dt)
            self.t += dt
        return self

    def log(self):
        """[(status, message)] logged so far (pythonfmu's log queue), emptied."""
        out = [(getattr(r, "status", None), getattr(r, "msg", str(r))) for r in self.slave.log_queue]
        self.slave.log_queue.clear()
        return out
