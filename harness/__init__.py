"""Harness for the DiscBrake7DOF FMU: stability maps, time histories, reference traces, validation.

Every CLI verb (``discbrake VERB`` or ``python -m harness VERB``) is a thin layer over
library functions in these modules, which can also be called from Python:

paths       -- where the FMU, the reference set and the artifacts live
fmu         -- run the FMU through fmpy (operating points, input signals, error capture)
metrics     -- RMS, dominant frequency, growth rate of vibration signals
linear      -- eigenvalue analysis of the linearized model (numpy)
reference   -- independent scipy integrator with event-located stick-slip
"""
