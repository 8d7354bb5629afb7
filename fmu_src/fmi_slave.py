"""The foundation every pythonfmu 0.7.0 slave of this project stands on (stdlib only).

Shipped inside each FMU beside its slave and imported by the slave under a private
module name (``_fmi_slave_fmu_<hash of its path>``), so that two FMUs of different
builds in one host process never share it. The slaves are thin adapters: they
register their variables from their interface tables and delegate to the model.

* ``TableSlave``: the base class. It registers variables from table rows into one
  flat value store per type (a list indexed by value reference, None where the
  variable has another type), reads fmi2GetReal/Integer/Boolean straight from it,
  checks what the host sets (Reals must be finite; the refusal names the variable),
  checks the communication step, and saves/restores the FMU state (the values of
  every input and parameter plus what the adapter adds; pythonfmu serializes it
  as JSON). Adapters implement ``_start``, ``_advance``, ``_update_outputs`` and,
  for their own state, ``_adapter_state``/``_restore_adapter_state``.
* The guard: every method that pythonfmu's C layer calls on a slave instance
  (``ENTRY_POINTS``) of a TableSlave subclass goes through ``fmi_entry`` (applied
  by ``TableSlave.__init_subclass__``). An exception leaving one is logged with
  fmi2Error status and its reason, and the objects that pythonfmu 0.7.0 then
  releases once too often are kept alive: its handle_py_exception decrements the
  slave class, the instance and the log queue without clearing its pointers, and
  releases them again at fmi2FreeInstance/fmi2Reset. Without the compensating
  reference every refused input corrupts the host's heap (segfaults in later,
  unrelated code, aborts at exit).
* ``FMUError``: an input, parameter or step the FMU refuses, raised after its reason
  was logged with fmi2Error status (pythonfmu reports the call as fmi2Fatal, and
  only forwards log messages when the host enabled debug logging).
* ``load_beside(slave_file, name)``: import the module or package ``name`` shipped
  beside the slave under a private name (a host may already hold another copy).
"""
import ctypes
import functools
import hashlib
import importlib.util
import math
import os
import sys

from pythonfmu import Boolean, Fmi2Causality, Fmi2Slave, Fmi2Variability, Integer, Real
from pythonfmu.enums import Fmi2Initial, Fmi2Status

# ---------------------------------------------------------------------------- the guard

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


def entry_failed(slave: Fmi2Slave, name: str, exc: Exception):
    """What the guard does when an exception leaves entry point `name` of `slave` (before
    it is re-raised): log it with fmi2Error status, unless it is an FMUError (already
    logged), and add the references pythonfmu 0.7.0 will release once too often."""
    if not isinstance(exc, FMUError):
        slave.log(f"{name} failed: {exc!r}", Fmi2Status.error)
    for obj in (type(slave), slave, slave.log_queue):
        ctypes.pythonapi.Py_IncRef(ctypes.py_object(obj))


def fmi_entry(method):
    """Guard one FMI entry point (see the module docstring)."""
    if getattr(method, "guarded", False):
        return method

    @functools.wraps(method)
    def entry(self, *args):
        try:
            return method(self, *args)
        except Exception as exc:
            entry_failed(self, method.__name__, exc)
            raise
    entry.guarded = True
    return entry


def guarded(method):
    """Mark an entry point that guards itself (``try: ... except Exception as exc:
    entry_failed(self, name, exc); raise``), so that fmi_entry adds no wrapper: the
    calls of every communication step (do_step, get_real) save a Python call."""
    method.guarded = True
    return method


def guard_entry_points(cls):
    """Class decorator: every method in ENTRY_POINTS of `cls` (own or inherited) goes through
    fmi_entry, unless it guards itself (``guarded``)."""
    for name in ENTRY_POINTS:
        setattr(cls, name, fmi_entry(getattr(cls, name)))
    return cls


def load_beside(slave_file: str, name: str):
    """Import module `name` (name.py) or package `name` (name/) from the folder of
    `slave_file` under the private name ``_<name>_fmu_<hash of the path>``; return it."""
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


# ---------------------------------------------------------------------------- the base slave

_INF = math.inf

_KINDS = {"Real": Real, "Integer": Integer, "Boolean": Boolean}
_CAUSALITY = {  # causality -> keyword arguments of the pythonfmu variable, per type
    "input": {"causality": Fmi2Causality.input},
    "parameter": {"causality": Fmi2Causality.parameter, "variability": Fmi2Variability.fixed,
                  "initial": Fmi2Initial.exact},
    "output": {"causality": Fmi2Causality.output},
}
_OUTPUT_VARIABILITY = {"Real": Fmi2Variability.continuous, "Integer": Fmi2Variability.discrete,
                       "Boolean": Fmi2Variability.discrete}


class TableSlave(Fmi2Slave):
    """Base of the project's slaves: variables from tables, one flat value store, checks,
    FMU state, and the guard on every entry point of each subclass.

    An adapter, in ``__init__`` after ``super().__init__(**kwargs)``, calls ``add_variables``
    per table (the registration order is the value-reference order) and implements:

    * ``_start()``: create the model from the parameters and inputs and place its initial
      state in ``self._model`` (not None once started); refuse bad parameters with
      ``self._fail``. Called at exit_initialization_mode, or on the first read or step.
    * ``_update_outputs()``: write every output into the store from the model and inputs.
    * ``_advance(current_time, step_size)``: one communication step (the step size is
      already checked), then write the outputs.
    * ``_adapter_state()`` / ``_restore_adapter_state(state)``: the adapter's own part of
      the FMU state (JSON-serializable), the model's state included (None if not started).

    Outputs that are costly and often not read can be formed on the first read: set
    ``self._pending = (value references, form)``; every getter calls ``form(self)`` (a plain
    function, not a bound method, so that the slave is in no reference cycle and is freed
    at fmi2FreeInstance; it writes those outputs and sets ``_pending`` back to None) before
    it reads any of them.
    """

    def __init_subclass__(cls, **kwargs):
        super().__init_subclass__(**kwargs)
        guard_entry_points(cls)

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self._reals, self._ints, self._bools = [], [], []
        self._vr = {}  # name -> value reference
        self._settable = []  # (name, store, vr) of the inputs and parameters, for the FMU state
        self._groups = {}  # group -> [names]
        self._model = None
        self._dirty = True  # outputs not up to date with the state and the inputs
        self._vrs_of = {kind: set() for kind in _KINDS}  # value references by type
        self._real_vrs = self._vrs_of["Real"]
        self._pending = None  # (value references, form()) of outputs formed only when read

    # ------------------------------------------------------------------ registration
    def add_variables(self, causality: str, rows, kind: str = "Real", group: str = None,
                      on_set: dict = None):
        """Register one variable per row (name, start, description); start is None for outputs.

        causality: "input", "parameter" or "output"; kind: "Real", "Integer" or "Boolean";
        group: name for ``values(group)`` (default: the causality); on_set: name -> function
        (value) called with each checked value an input or parameter receives, before it is
        stored.
        """
        group = group or causality
        names = self._groups.setdefault(group, [])
        for name, start, description in rows:
            vr = len(self.vars)  # pythonfmu numbers variables in registration order
            for values in (self._reals, self._ints, self._bools):
                values.append(None)
            store = {"Real": self._reals, "Integer": self._ints, "Boolean": self._bools}[kind]
            extra = dict(_CAUSALITY[causality])
            if causality == "output":
                extra["variability"] = _OUTPUT_VARIABILITY[kind]
                getter = self._output_getter(store, vr)
                setter = None
            else:
                store[vr] = start
                if causality == "input":
                    extra["start"] = start
                getter = self._stored_getter(store, vr)
                setter = self._setter(name, kind, causality, store, vr, (on_set or {}).get(name))
                self._settable.append((name, store, vr))
            self.register_variable(_KINDS[kind](name, getter=getter, setter=setter,
                                                description=description, **extra))
            self._vrs_of[kind].add(vr)
            assert self.vars[vr].name == name
            self._vr[name] = vr
            names.append(name)

    @staticmethod
    def _stored_getter(store, vr):
        return lambda: store[vr]

    def _output_getter(self, store, vr):
        def get():
            if self._dirty:
                self._refresh()
            pending = self._pending
            if pending is not None and vr in pending[0]:
                pending[1](self)
            return store[vr]
        return get

    def _setter(self, name, kind, causality, store, vr, on_set):
        is_input = causality == "input"

        def set_value(value):
            if kind == "Real":
                value = float(value)
                if not math.isfinite(value):
                    self._fail(f"{causality} {name} must be finite, got {value!r}")
            else:
                value = bool(value) if kind == "Boolean" else int(value)
            if on_set is not None:
                on_set(value)
            store[vr] = value
            if is_input:
                self._dirty = True
        return set_value

    # ------------------------------------------------------------------ the store
    def value(self, name: str):
        """The stored value of variable `name`."""
        vr = self._vr[name]
        for store in (self._reals, self._ints, self._bools):
            if store[vr] is not None:
                return store[vr]
        return None

    def values(self, group: str) -> dict:
        """{name: stored value} of the variables registered in `group`."""
        return {name: self.value(name) for name in self._groups[group]}

    def _fail(self, message: str):
        """Log the reason with fmi2Error status, then raise (pythonfmu reports fmi2Fatal)."""
        fail(self, message)

    # ------------------------------------------------------------------ FMI calls
    def exit_initialization_mode(self):
        self._begin()

    @guarded
    def do_step(self, current_time, step_size):
        try:
            if not 0.0 < step_size < _INF:
                self._fail(f"communication step size must be finite and > 0, got {step_size!r}")
            if self._model is None:
                self._begin()
            self._advance(current_time, step_size)
            self._dirty = False
            return True
        except Exception as exc:
            entry_failed(self, "do_step", exc)
            raise

    def _begin(self):
        self._start()
        self._update_outputs()
        self._dirty = False

    def _refresh(self):
        """Bring the outputs up to date (starting the model first if needed)."""
        if self._model is None:
            self._begin()
        else:
            self._update_outputs()
            self._dirty = False

    # ------------------------------------------------------------------ fast getters
    @guarded
    def get_real(self, vrs):
        """fmi2GetReal: the host reads every output each step, so this is a hot path.

        Indexes the flat value list (outputs brought up to date once per call) instead
        of one getter call per variable.
        """
        try:
            if self._dirty:
                self._refresh()
            if not self._real_vrs.issuperset(vrs):
                self._wrong_type(vrs, self._real_vrs, "Real")
            pending = self._pending
            if pending is not None and not pending[0].isdisjoint(vrs):
                pending[1](self)
            reals = self._reals
            return [reals[vr] for vr in vrs]
        except Exception as exc:
            entry_failed(self, "get_real", exc)
            raise

    def get_integer(self, vrs):
        return self._get_values(vrs, self._ints, "Integer")

    def get_boolean(self, vrs):
        return self._get_values(vrs, self._bools, "Boolean")

    def _get_values(self, vrs, values, kind):
        if self._dirty:
            self._refresh()
        pending = self._pending
        if pending is not None and not pending[0].isdisjoint(vrs):
            pending[1](self)
        valid = self._vrs_of[kind]
        if not valid.issuperset(vrs):
            self._wrong_type(vrs, valid, kind)
        return [values[vr] for vr in vrs]

    @staticmethod
    def _wrong_type(vrs, valid, kind):
        bad = next(vr for vr in vrs if vr not in valid)
        raise TypeError(f"variable with valueReference={bad} is not of type {kind}")

    # ------------------------------------------------------------------ FMU state
    def _get_fmu_state(self):
        return {"values": {name: store[vr] for name, store, vr in self._settable},
                "adapter": self._adapter_state()}

    def _set_fmu_state(self, state):
        values = state["values"]
        for name, store, vr in self._settable:
            store[vr] = values[name]
        self._restore_adapter_state(state["adapter"])
        self._dirty = True

    # ------------------------------------------------------------------ the adapter's part
    def _start(self):
        raise NotImplementedError

    def _update_outputs(self):
        raise NotImplementedError

    def _advance(self, current_time, step_size):
        raise NotImplementedError

    def _adapter_state(self):
        return None

    def _restore_adapter_state(self, state):
        pass
