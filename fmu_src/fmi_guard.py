"""What every pythonfmu 0.7.0 slave of this project needs at its FMI boundary (stdlib only).

Shipped inside each FMU beside its slave and imported under a private module name,
so that two FMUs of different builds in one host process never share it.

* ``guard_entry_points(cls)`` wraps every method that pythonfmu's C layer calls on a
  slave instance. An exception leaving one is logged with fmi2Error status and its
  reason, and the objects that pythonfmu 0.7.0 then releases once too often are kept
  alive: its handle_py_exception decrements the slave class, the instance and the
  log queue without clearing its pointers, and releases them again at
  fmi2FreeInstance/fmi2Reset. Without the compensating reference every refused input
  corrupts the host's heap (segfaults in later, unrelated code, aborts at exit).
* ``FMUError``: an input, parameter or step the FMU refuses, raised after its reason
  was logged (pythonfmu reports the call as fmi2Fatal).
* ``load_beside(slave_file, name)``: import the module or package ``name`` shipped
  beside the slave under a private name (a host may already hold another copy).
"""
import ctypes
import functools
import hashlib
import importlib.util
import os
import sys

from pythonfmu import Fmi2Slave
from pythonfmu.enums import Fmi2Status

#: the Fmi2Slave methods pythonfmu 0.7.0's C layer calls on an instance
ENTRY_POINTS = ("setup_experiment", "enter_initialization_mode", "exit_initialization_mode",
                "do_step", "terminate", "_get_fmu_state", "_set_fmu_state",
                "get_real", "get_integer", "get_boolean", "get_string",
                "set_real", "set_integer", "set_boolean", "set_string")


class FMUError(ValueError):
    """An input, parameter or step the FMU refuses; the reason was logged as fmi2Error."""


def fail(slave: Fmi2Slave, message: str):
    """Log `message` with fmi2Error status on `slave`, then raise FMUError."""
    slave.log(message, Fmi2Status.error)
    raise FMUError(message)


def fmi_entry(method):
    """Guard one FMI entry point (see the module docstring)."""
    @functools.wraps(method)
    def entry(self, *args):
        try:
            return method(self, *args)
        except Exception as exc:
            if not isinstance(exc, FMUError):
                self.log(f"{method.__name__} failed: {exc!r}", Fmi2Status.error)
            for obj in (type(self), self, self.log_queue):
                ctypes.pythonapi.Py_IncRef(ctypes.py_object(obj))
            raise
    return entry


def guard_entry_points(cls):
    """Class decorator: every method in ENTRY_POINTS of `cls` (own or inherited) goes through
    fmi_entry."""
    for name in ENTRY_POINTS:
        setattr(cls, name, fmi_entry(getattr(cls, name)))
    return cls


def load_beside(slave_file: str, name: str):
    """Import module `name` (name.py) or package `name` (name/) from the folder of
    `slave_file` under a private name derived from its path; return it."""
    path = os.path.join(os.path.dirname(os.path.abspath(slave_file)), name)
    private = f"_{name}_fmu_" + hashlib.sha1(path.encode()).hexdigest()[:12]
    if private not in sys.modules:
        if os.path.isdir(path):
            spec = importlib.util.spec_from_file_location(
                private, os.path.join(path, "__init__.py"), submodule_search_locations=[path])
        else:
            spec = importlib.util.spec_from_file_location(private, path + ".py")
        module = importlib.util.module_from_spec(spec)
        sys.modules[private] = module
        spec.loader.exec_module(module)
    return sys.modules[private]
