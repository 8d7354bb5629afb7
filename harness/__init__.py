"""The DiscBrake7DOF harness: run, analyse and validate the brake FMU from Python or the CLI.

Layers (each a sub-package; the physics itself is ``discbrake7dof``, shipped in the FMU):

* ``harness.analysis``     linearization, stability boundary, time-domain verdict, metrics,
                           uncertainty, the independent scipy reference, stop/drag analysis
* ``harness.simulation``   running FMUs: fmpy runner, parallel engine, build, co-simulation,
                           SSP, FMU container, other importers
* ``harness.validation``   the committed reference set and the validation against it
* ``harness.presentation`` figures, CSV tables, result files
* ``harness.commands``     one thin CLI verb each (``discbrake VERB``)

and, shared by all: ``harness.paper`` (the paper's data), ``harness.units`` (unit
conversions at the edge), ``harness.operating_point`` (one operating point type),
``harness.options`` (the CLI's shared options), ``harness.errors`` (exit codes).

The names most scripts need are importable from here::

    from harness import OperatingPoint, simulate, spectrum, critical_force

These convenience names default to the paper's brake (``harness.api``; ``simulate`` to the
brake the FMU was built with); everything below them takes the brake as a required argument.
"""
from __future__ import annotations

import importlib

#: public name -> (module, attribute); imported on first use so that ``import harness``
#: stays cheap (the CLI imports only what its verb needs)
_EXPORTS = {
    "OperatingPoint": ("harness.operating_point", "OperatingPoint"),
    "simulate": ("harness.simulation.fmu", "simulate"),
    "FMURunner": ("harness.simulation.fmu", "FMURunner"),
    "FMURunError": ("harness.simulation.fmu", "FMURunError"),
    # the paper's brake by default in these four (harness.api); p= for your own
    "spectrum": ("harness.api", "spectrum"),
    "critical_force": ("harness.api", "critical_force"),
    "critical_speed": ("harness.api", "critical_speed"),
    "solve_reference": ("harness.api", "solve_reference"),
    "validate": ("harness.validation.validate", "validate"),
    "UsageError": ("harness.errors", "UsageError"),
}

__all__ = sorted(_EXPORTS)


def __getattr__(name: str):
    try:
        module, attr = _EXPORTS[name]
    except KeyError:
        raise AttributeError(f"module 'harness' has no attribute {name!r}") from None
    value = getattr(importlib.import_module(module), attr)
    globals()[name] = value
    return value


def __dir__():
    return sorted(list(globals()) + __all__)
