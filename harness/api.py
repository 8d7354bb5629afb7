"""The convenience functions of ``from harness import ...``: the paper's brake by default.

Inside the tool every analysis function takes the brake (``discbrake7dof.physics.Parameters``)
as a required argument, resolved once at the edge, so that a forgotten brake is a TypeError and
never the paper's brake in disguise. A script that explores the paper's model should not have
to spell that out: these wrappers are the one place where the paper's brake
(``harness.paper.PARAMETERS``) is a default. Pass ``p=`` for your own brake.
"""
from __future__ import annotations

from discbrake7dof.physics import Parameters

from harness.paper import PARAMETERS as PAPER


def spectrum(F: float, rpm: float, p: Parameters = PAPER):
    """harness.analysis.linear.spectrum at clamp force F [N], disc speed [rpm] (paper's brake
    unless p)."""
    from harness.analysis import linear

    return linear.spectrum(F, rpm, p)


def critical_force(rpm: float, level: int = 2, p: Parameters = PAPER, **kw) -> float:
    """harness.analysis.boundary.critical_force [N] at a disc speed [rpm] (paper's brake
    unless p)."""
    from harness.analysis import boundary

    return boundary.critical_force(rpm, level, p=p, **kw)


def critical_speed(F: float, level: int = 2, p: Parameters = PAPER, **kw) -> float:
    """harness.analysis.boundary.critical_speed [rpm] at a clamp force F [N] (paper's brake
    unless p)."""
    from harness.analysis import boundary

    return boundary.critical_speed(F, level, p=p, **kw)


def solve_reference(F: float | None = None, rpm: float | None = None, *,
                    p: Parameters = PAPER, **kw) -> dict:
    """harness.analysis.scipy_reference.solve, the independent scipy solution (paper's brake
    unless p)."""
    from harness.analysis import scipy_reference

    return scipy_reference.solve(F, rpm, p=p, **kw)
