"""Physics core and stick-slip integrator of the Hu & Liu (2017) 7-DOF disc-brake model.

physics   -- parameters, friction law, equations of motion, equilibrium, linearization
stepper   -- the stick-slip integrator used inside the FMU's do_step
interface -- the FMU's variable names, units and descriptions

Standard library only: this package runs inside the FMU, in any FMI host.
"""
__version__ = "0.1.0"
