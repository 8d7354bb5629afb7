"""The FMI adapter (fmu_src/DiscBrake7DOF.py, fmi_slave.py) driven in-process (tests/slave_in_process.py).

Fast tests of what the slave publishes and refuses, for mutmut's `outside` suite
(benchmarks/mutation_score.py); the same behaviour through fmpy is tested in test_fmu.py.
"""
from __future__ import annotations

import math

import pytest

from slave_in_process import Driven, load


def test_the_adapter_runs_on_the_fmi_slave_under_test():
    fmi_slave, adapter = load()
    assert issubclass(adapter.DiscBrake7DOF, fmi_slave.TableSlave)


def test_a_non_positive_step_is_refused_with_a_logged_reason():
    d = Driven().start()
    d.log()
    with pytest.raises(ValueError, match="step size"):
        d.slave.do_step(0.0, 0.0)
    (status, msg), = d.log()
    assert status.name == "error" and "got 0.0" in msg
