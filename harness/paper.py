"""Named operating cases: the paper's time-history cases (Figures 4-9)."""
from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class Case:
    """A constant operating point from rest: clamp force F [N], disc speed [rpm], duration [s]."""

    name: str
    F: float
    rpm: float
    stop_time: float = 3.0
    description: str = ""


PAPER_CASES = (
    Case("paper_150rpm_500N", 500.0, 150.0, 3.0, "stable: vibrations decay (paper Figs. 4-5)"),
    Case("paper_150rpm_1000N", 1000.0, 150.0, 3.0,
         "unstable: y-motions grow into a stick-slip limit cycle (paper Figs. 6-7)"),
    Case("paper_15rpm_500N", 500.0, 15.0, 3.0,
         "unstable at a lower amplitude (paper Figs. 8-9)"),
)

#: tyre rolling radius [m] implied by the paper's dynamometer speeds (25 rpm = 3 km/h,
#: SAE J2521 drag speeds); the default of every km/h <-> rpm conversion
ROLLING_RADIUS = 0.318
