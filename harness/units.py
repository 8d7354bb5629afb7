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
from dataclasses import dataclass
from pathlib import Path
from typing import Dict, Iterable, Mapping, Optional, Sequence, Tuple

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
    decreases (read_columns); warns (warnings.warn) on values implausible for their
    declared unit.
    """
    import numpy as np

    required = tuple(required)
    table = read_columns(path, [(c,) for c in required])
    for c in required:
        check_plausible(c, table.columns[c], table.units[c], str(table.path))
    if "time" in table.columns and np.any(np.diff(table.columns["time"]) < 0):
        raise UsageError(f"{table.path}: time must not decrease")
    out = np.zeros(len(table), dtype=[(c, float) for c in required])
    for c in required:
        out[c] = table.columns[c]
    return out


@dataclass
class Table:
    """SI columns of a CSV with ``name[unit]`` headers (numpy arrays by column name)."""

    path: Path
    columns: Dict[str, "np.ndarray"]
    units: Dict[str, Optional[str]]     #: unit declared in the header (None: bare)
    headers: Dict[str, str]             #: the header as written
    lines: "np.ndarray"                 #: file line number of each row

    def __len__(self) -> int:
        return len(self.lines)

    def has(self, name: str) -> bool:
        return name in self.columns


def read_columns(path, required: Sequence[Tuple[str, ...]], optional: Sequence[str] = (),
                 blank_ok: Sequence[str] = (), bare_units: Mapping[str, str] | None = None) -> Table:
    """A CSV of one row per sample or measurement, its columns converted to SI.

    Read `path`: every group of `required` must be present exactly once (one of its
    alternative names), the `optional` columns may be; cells of `blank_ok` columns may be
    empty (NaN). `bare_units` gives the unit of a column written without one (e.g.
    ``{"rpm": "rpm"}``: a column named rpm is in rpm, not rad/s)."""
    import csv

    import numpy as np

    path = Path(path)
    bare_units = dict(bare_units or {})
    if not path.is_file():
        raise UsageError(f"no input file {path}")
    with path.open(newline="") as fh:
        rows = [(i, r) for i, r in enumerate(csv.reader(fh), start=1)
                if r and any(c.strip() for c in r) and not r[0].lstrip().startswith("#")]
    need = " and ".join(" or ".join(g) for g in required)
    if not rows:
        raise UsageError(f"{path}: empty file (need a header with the columns {need})")
    head_line, header = rows[0]
    parsed = [split_header(h) for h in header]
    names = [n for n, _ in parsed]
    dup = sorted({n for n in names if names.count(n) > 1})
    if dup:
        raise UsageError(f"{path}: column {dup[0]} is given twice")
    wanted = []
    for group in required:
        present = [n for n in group if n in names]
        if not present:
            raise UsageError(f"{path}: missing column {' or '.join(group)} (need {need}; "
                             f"found {', '.join(header)})")
        if len(present) > 1:
            raise UsageError(f"{path}: give one of the columns {' or '.join(present)}, not both")
        wanted.append(present[0])
    wanted += [n for n in optional if n in names]
    if len(rows) < 2:
        raise UsageError(f"{path}: no rows after the header")
    cols, declared, headers = {}, {}, {}
    for name in wanted:
        k = names.index(name)
        unit = parsed[k][1]
        factor = column_factor(name, unit if unit else bare_units.get(name))
        values = []
        for line, r in rows[1:]:
            cell = r[k].strip() if k < len(r) else ""
            if cell == "" and name in blank_ok:
                values.append(math.nan)
                continue
            try:
                v = float(cell)
            except ValueError:
                raise UsageError(f"{path}, line {line}: column {header[k]} is not a number "
                                 f"({cell!r})") from None
            if not math.isfinite(v):
                raise UsageError(f"{path}, line {line}: column {header[k]} is not finite ({cell})")
            values.append(v * factor)
        cols[name] = np.array(values, dtype=float)
        declared[name] = unit if unit else bare_units.get(name)
        headers[name] = header[k].strip()
    return Table(path, cols, declared, headers, np.array([line for line, _ in rows[1:]]))
