"""Units at the edge: the one place where MPa, bar, rpm and km/h become SI (and back).

Inside the project every quantity is SI: clamp force F [N], brake pressure [Pa],
disc speed Omega [rad/s], time [s]. Users speak MPa and rpm or km/h, so the command
line (argparse types in harness.options), CSV headers (``brake_pressure[MPa]``) and
plot axes convert here, and nowhere else.

CSV columns carry their unit in brackets after the name, ``name[unit]``; a column
without a unit is SI. ``read_signal_csv`` converts every known column to SI and
warns when the values are implausible for the declared unit (a CSV of pressures in
MPa written without a unit would otherwise run at 1e-6 of the intended pressure).
"""
from __future__ import annotations

import math
import re
import warnings
from pathlib import Path
from typing import Iterable, Mapping, Sequence

from discbrake7dof.physics import DEFAULT, RPM, Parameters

from harness.errors import UsageError
from harness.paper import ROLLING_RADIUS

#: Pa per MPa
MPA = 1.0e6
#: m/s per km/h
KMH = 1.0 / 3.6

#: SI unit and accepted units (factor to SI) of each quantity
QUANTITIES = {
    "pressure": ("Pa", {"Pa": 1.0, "kPa": 1e3, "bar": 1e5, "MPa": MPA}),
    "speed": ("rad/s", {"rad/s": 1.0, "rpm": RPM}),
    "force": ("N", {"N": 1.0, "kN": 1e3}),
    "time": ("s", {"s": 1.0, "ms": 1e-3}),
    "slip_speed": ("m/s", {"m/s": 1.0, "mm/s": 1e-3}),
    "vehicle_speed": ("m/s", {"m/s": 1.0, "km/h": KMH}),
    "frequency": ("Hz", {"Hz": 1.0, "kHz": 1e3}),
}
#: quantity of each CSV column the project reads
COLUMNS = {"time": "time", "brake_pressure": "pressure", "disc_speed": "speed",
           "pressure": "pressure", "force": "force", "clamp_force": "force", "rpm": "speed",
           "slip": "slip_speed", "speed": "vehicle_speed", "frequency": "frequency"}
#: plausible range of each quantity in SI, for the warnings of read_signal_csv:
#: brake line pressures up to 25 MPa, disc speeds up to ~2500 rpm
PLAUSIBLE = {"pressure": (1e3, 25e6), "speed": (0.0, 260.0), "force": (0.0, 2e4)}


# --------------------------------------------------------------------------- conversions

def pa_from_mpa(p_mpa: float) -> float:
    """Pressure [Pa] from [MPa]."""
    return float(p_mpa) * MPA


def mpa_from_pa(p_pa: float) -> float:
    """Pressure [MPa] from [Pa]."""
    return float(p_pa) / MPA


def rad_s_from_rpm(rpm: float) -> float:
    """Disc speed [rad/s] from [rpm]."""
    return float(rpm) * RPM


def rpm_from_rad_s(omega: float) -> float:
    """Disc speed [rpm] from [rad/s]."""
    return float(omega) / RPM


def _radius(rolling_radius: float) -> float:
    if not (isinstance(rolling_radius, (int, float)) and math.isfinite(rolling_radius)
            and rolling_radius > 0):
        raise UsageError(f"the rolling radius must be a finite number > 0 m, got {rolling_radius!r}")
    return float(rolling_radius)


def rad_s_from_kmh(v_kmh: float, rolling_radius: float = ROLLING_RADIUS) -> float:
    """Disc (= wheel) speed [rad/s] from the vehicle speed [km/h] for a rolling radius [m]."""
    return float(v_kmh) * KMH / _radius(rolling_radius)


def kmh_from_rad_s(omega: float, rolling_radius: float = ROLLING_RADIUS) -> float:
    """Vehicle speed [km/h] from the disc speed [rad/s] for a rolling radius [m]."""
    return float(omega) * _radius(rolling_radius) / KMH


def rpm_from_kmh(v_kmh: float, rolling_radius: float = ROLLING_RADIUS) -> float:
    """Disc speed [rpm] from the vehicle speed [km/h]."""
    return rpm_from_rad_s(rad_s_from_kmh(v_kmh, rolling_radius))


def kmh_from_rpm(rpm: float, rolling_radius: float = ROLLING_RADIUS) -> float:
    """Vehicle speed [km/h] from the disc speed [rpm]."""
    return kmh_from_rad_s(rad_s_from_rpm(rpm), rolling_radius)


def rad_s_from_slip(v_slip: float, p: Parameters = DEFAULT) -> float:
    """Slip speed as a disc angular speed [rad/s] from the sliding speed at R_E [m/s]."""
    return float(v_slip) / p.R_E


def slip_from_rad_s(omega: float, p: Parameters = DEFAULT) -> float:
    """Sliding speed at the effective radius [m/s] = R_E * angular slip speed [rad/s]."""
    return float(omega) * p.R_E


def force_from_pressure(pressure: float, p: Parameters = DEFAULT) -> float:
    """Clamp force on each lining F = pressure * A_piston [N], pressure in Pa."""
    return float(pressure) * p.A_piston


def pressure_from_force(F: float, p: Parameters = DEFAULT) -> float:
    """Brake pressure [Pa] that gives clamp force F [N]: F / A_piston."""
    return float(F) / p.A_piston


def to_si(value: float, unit: str, quantity: str) -> float:
    """value in `unit` converted to the SI unit of `quantity` (UsageError for an unknown unit)."""
    si, factors = QUANTITIES[quantity]
    if unit not in factors:
        raise UsageError(f"unknown {quantity} unit {unit!r}: use one of {', '.join(factors)}")
    return float(value) * factors[unit]


# --------------------------------------------------------------------------- CSV headers

_HEADER = re.compile(r"^\s*([A-Za-z_][\w.]*)\s*(?:\[\s*([^\]]*?)\s*\])?\s*$")


def split_header(header: str) -> tuple[str, str | None]:
    """('brake_pressure', 'MPa') from 'brake_pressure[MPa]'; (name, None) without a unit."""
    m = _HEADER.match(header)
    if not m:
        raise UsageError(f"bad CSV column name {header!r}: use NAME or NAME[unit]")
    return m.group(1), (m.group(2) or None)


def column_factor(name: str, unit: str | None) -> float:
    """Factor that turns column `name` given in `unit` into SI (1 for SI or no unit)."""
    quantity = COLUMNS.get(name)
    if quantity is None:
        if unit not in (None, ""):
            raise UsageError(f"column {name}[{unit}]: the project knows no unit for {name!r}")
        return 1.0
    if unit in (None, ""):
        return 1.0
    return to_si(1.0, unit, quantity)


def header_with_unit(name: str, unit: str | None) -> str:
    """'brake_pressure[MPa]' (or the bare name without a unit)."""
    return f"{name}[{unit}]" if unit else name


def check_plausible(name: str, values: Sequence[float], unit: str | None,
                    source: str = "") -> list[str]:
    """Warnings (also issued with warnings.warn) for values implausible in SI after conversion."""
    quantity = COLUMNS.get(name)
    if quantity not in PLAUSIBLE or len(values) == 0:
        return []
    lo, hi = PLAUSIBLE[quantity]
    si = QUANTITIES[quantity][0]
    declared = unit or si
    peak = max(abs(float(v)) for v in values)
    where = f"{source}: " if source else ""
    out = []
    if peak > hi:
        out.append(f"{where}{name} peaks at {peak:.4g} {si} (declared unit {declared}): implausibly "
                   f"large; is the unit in the header right (e.g. {name}[rpm] or [MPa])?")
    elif quantity == "pressure" and 0 < peak < lo:
        out.append(f"{where}{name} peaks at {peak:.4g} Pa (declared unit {declared}): implausibly "
                   f"small for a brake pressure; if the values are MPa, write the header "
                   f"{name}[MPa]")
    for message in out:
        warnings.warn(message, UserWarning, stacklevel=2)
    return out


def read_signal_csv(path: str | Path, required: Iterable[str]) -> "numpy.ndarray":  # noqa: F821
    """A CSV of signals with unit headers as a structured array in SI, columns `required`.

    Headers are NAME or NAME[unit] (unit from QUANTITIES; none means SI). Raises
    UsageError for a missing column, an unknown unit, non-finite values or a time that
    decreases; warns (warnings.warn) on values implausible for their declared unit.
    """
    import csv

    import numpy as np

    path = Path(path)
    if not path.is_file():
        raise UsageError(f"no input file {path}")
    required = tuple(required)
    with path.open(newline="") as fh:
        rows = [r for r in csv.reader(fh) if r and not r[0].lstrip().startswith("#")]
    if not rows:
        raise UsageError(f"{path}: empty file (need a header with {', '.join(required)})")
    header = [split_header(h) for h in rows[0]]
    names = [n for n, _ in header]
    missing = [c for c in required if c not in names]
    if missing:
        raise UsageError(f"{path}: missing column(s) {', '.join(missing)} (need "
                         f"{', '.join(required)}, units in brackets, e.g. brake_pressure[MPa], "
                         f"disc_speed[rpm]; found {', '.join(rows[0])})")
    if len(rows) < 2:
        raise UsageError(f"{path}: no rows after the header")
    cols = {}
    for c in required:
        k = names.index(c)
        unit = header[k][1]
        factor = column_factor(c, unit)
        raw = []
        for i, r in enumerate(rows[1:], start=2):
            try:
                raw.append(float(r[k]))
            except (ValueError, IndexError):
                raise UsageError(f"{path}, line {i}: column {rows[0][k]} is not a number "
                                 f"({r[k] if k < len(r) else 'missing'!r})") from None
        if not all(math.isfinite(v) for v in raw):
            raise UsageError(f"{path}: column {rows[0][k]} has non-finite values")
        si = [v * factor for v in raw]
        check_plausible(c, si, unit, str(path))
        cols[c] = si
    if "time" in cols and any(b < a for a, b in zip(cols["time"], cols["time"][1:])):
        raise UsageError(f"{path}: time must not decrease")
    out = np.zeros(len(rows) - 1, dtype=[(c, float) for c in required])
    for c in required:
        out[c] = cols[c]
    return out
