"""The paper's data, in one place: what Hu & Liu (2017) report and the project reproduces.

* ``PAPER_CASES``: the three time-history cases of Figures 4-9;
* ``PAPER_FORCES``, ``PAPER_SPEEDS``, ``PAPER_TABLE3`` and ``paper_count``: Table 3
  (eigenvalues with positive real part) and its look-up; ``comparable(p)``: whether a brake
  may be judged against it at all (only the paper's own), ``NOT_COMPARED`` what is said instead;
* ``table3_boundary``: per Table 3 speed, the force midway between the last stable and
  the first unstable column (the paper's boundary as far as its grid shows it);
* ``ROLLING_RADIUS``: the tyre rolling radius implied by the paper's 25 rpm = 3 km/h;
* ``DYNAMOMETER_DRAGS`` and ``DYNAMOMETER_STOP``: the dynamometer findings of section 4.

Table 1 (the model parameters) and the Stribeck fit's standard errors stay in
``discbrake7dof.physics`` (the FMU needs them at run time and runs without the harness);
they are re-exported here as ``PARAMETERS`` (= physics.DEFAULT) and ``FIT_STANDARD_ERROR``.

Units: clamp force F [N], disc speed [rpm], vehicle speed [km/h], line pressure [Pa].
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Optional

from discbrake7dof.physics import DEFAULT as PARAMETERS  # noqa: F401  (re-export: Table 1)
from discbrake7dof.physics import FIT_STANDARD_ERROR  # noqa: F401  (re-export: the fit's errors)


# --------------------------------------------------------------------------- Figures 4-9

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


# --------------------------------------------------------------------------- Table 3

#: clamp forces F [N] of the paper's Table 3 (columns)
PAPER_FORCES = (300.0, 400.0, 500.0, 600.0, 700.0, 800.0, 1000.0, 1200.0, 1500.0)
#: disc speeds v0 [rpm] of the paper's Table 3 (rows)
PAPER_SPEEDS = (15.0, 25.0, 42.0, 83.0, 100.0, 150.0, 200.0, 250.0)
#: Table 3 of Hu & Liu (2017): eigenvalues with positive real part, rows PAPER_SPEEDS,
#: columns PAPER_FORCES (transcribed from the paper)
PAPER_TABLE3 = (
    (0, 0, 2, 2, 4, 4, 6, 6, 6),   # 15 rpm
    (0, 0, 2, 2, 2, 4, 6, 6, 6),   # 25 rpm
    (0, 0, 0, 2, 4, 4, 6, 6, 6),   # 42 rpm
    (0, 0, 0, 0, 2, 2, 4, 4, 6),   # 83 rpm
    (0, 0, 0, 0, 0, 2, 4, 4, 6),   # 100 rpm
    (0, 0, 0, 0, 0, 0, 2, 4, 4),   # 150 rpm
    (0, 0, 0, 0, 0, 0, 2, 2, 4),   # 200 rpm
    (0, 0, 0, 0, 0, 0, 0, 2, 2),   # 250 rpm
)


#: what a verb says once, instead of a comparison, for a brake that is not the paper's
NOT_COMPARED = ("Table 3 is the paper's brake (Table 1's parameters); this brake differs, so its "
                "counts are not compared with it")


def comparable(p) -> bool:
    """True when brake p (physics.Parameters) is the paper's: only then are its counts judged
    against Table 3 (a count of another brake beside the paper's is no agreement or
    disagreement, it is another brake)."""
    return p == PARAMETERS


def paper_count(F: float, rpm: float) -> Optional[int]:
    """The paper's Table 3 entry at (F [N], rpm), or None if the cell is not in the table."""
    for i, v in enumerate(PAPER_SPEEDS):
        if math.isclose(v, rpm, rel_tol=0, abs_tol=1e-9):
            for j, f in enumerate(PAPER_FORCES):
                if math.isclose(f, F, rel_tol=0, abs_tol=1e-9):
                    return PAPER_TABLE3[i][j]
    return None


def table3_boundary() -> list:
    """Per Table 3 speed: (rpm, force [N] midway between the last stable and the first
    unstable column); nan where the row has no stable or no unstable column."""
    out = []
    for v, row in zip(PAPER_SPEEDS, PAPER_TABLE3):
        j = next((j for j, c in enumerate(row) if c > 0), None)
        if j is None or j == 0:
            out.append((v, math.nan))
        else:
            out.append((v, 0.5 * (PAPER_FORCES[j - 1] + PAPER_FORCES[j])))
    return out


# --------------------------------------------------------------------------- dynamometer

#: tyre rolling radius [m] implied by the paper's dynamometer speeds (25 rpm = 3 km/h,
#: SAE J2521 drag speeds); the default of every km/h <-> rpm conversion
ROLLING_RADIUS = 0.318


@dataclass(frozen=True)
class DragFinding:
    """A constant-speed drag on the LINK 3900 dynamometer (SAE J2521) and what it showed."""

    speed_kmh: float
    pressure: float        #: line pressure [Pa]
    squeal: bool


#: the paper's section 4: squeal (11.1 kHz, 83 dB) at 3 km/h and 1.5 MPa; none (57 dB at
#: most) at 1.0 MPa, or at 10 km/h and 1.5 MPa
DYNAMOMETER_DRAGS = (
    DragFinding(3.0, 1.5e6, True),
    DragFinding(3.0, 1.0e6, False),
    DragFinding(10.0, 1.5e6, False),
)


@dataclass(frozen=True)
class StopFinding:
    """A deceleration stop on the dynamometer: line pressure [Pa], initial speed [km/h]."""

    pressure: float
    speed_kmh: float
    finding: str


#: the paper's section 4: in a stop from 50 km/h to rest at 2 MPa, squeal (about 11 kHz)
#: appears only in the final, low-speed stage
DYNAMOMETER_STOP = StopFinding(2.0e6, 50.0, "squeal only in the final, low-speed stage")
