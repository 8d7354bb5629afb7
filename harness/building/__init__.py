"""Building the project's FMUs: a room of its own, beside harness.simulation (which runs them).

Imports go one way: ``description`` (the sources being built, the modelDescription) <-
``pythonfmu`` (the pythonfmu builds, in this process or a fresh one) <- ``native_codegen``
(C generated from physics.py) <- ``native_build`` (the brake twin, FMI 2.0 and 3.0) <-
``native_vehicle`` <- ``cli`` (``python -m harness.building``, build_fmu.py,
build_vehicle_fmu.py). Nothing here imports harness.simulation; the verbs call in through
``pythonfmu.ensure_fmu`` and ``native_build.ensure_native`` for the default builds only.
"""
