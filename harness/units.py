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

import contextlib
import contextvars
import math
import re
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Dict, Iterable, Mapping, Optional, Sequence, Tuple

if TYPE_CHECKING:  # the annotations only: numpy is imported where a CSV is read
    import numpy
    import numpy as np

from discbrake7dof.physics import RPM, Parameters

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
    "friction": ("1", {"1": 1.0, "%": 0.01}),
}
#: quantity of each CSV column the project reads
COLUMNS = {"time": "time", "brake_pressure": "pressure", "disc_speed": "speed",
           "pressure": "pressure", "force": "force", "clamp_force": "force", "rpm": "speed",
           "slip": "slip_speed", "speed": "vehicle_speed", "frequency": "frequency",
           "mu": "friction"}
#: The one plausibility table: the range [lo, hi] in SI that a value of each quantity may take
#: (a disc brake of a road vehicle), what it is, and the units a user may have typed instead.
#: Every argparse type, grid, --set/--parameters value and CSV column is held to it at the
#: edge; outside it the tool refuses the value (exit 2) and names the likely slip, unless
#: --allow-implausible. magnitude: the range applies to |value| (speeds: either direction).
PLAUSIBLE = {
    # hint_lo: the smallest value a "did you mean" reading may land on (0.1 MPa, not 150 Pa)
    "pressure": dict(lo=0.0, hi=25e6, what="a brake line pressure", hint_lo=1e5),
    "force": dict(lo=0.0, hi=5e4, what="a clamp force on one lining"),
    "speed": dict(lo=0.0, hi=3000 * RPM, what="a disc speed", magnitude=True),
    "vehicle_speed": dict(lo=0.0, hi=400 * KMH, what="a vehicle speed", magnitude=True),
    "friction": dict(lo=0.0, hi=1.5, what="a friction coefficient"),
    "rolling_radius": dict(lo=0.1, hi=1.5, what="a tyre's rolling radius"),
}
#: smallest plausible non-zero brake pressure read from a CSV in Pa (a column of MPa values
#: written without a unit reads as a few Pa)
PLAUSIBLE_PRESSURE_FLOOR = 1e3
#: plausible range of each brake parameter [SI]: masses, stiffnesses, dampings, the Stribeck
#: law, the effective radius and the piston area of a passenger-car or truck disc brake
PLAUSIBLE_PARAMETERS = {
    **{m: (1e-3, 1e3) for m in ("m1", "m2", "mc", "md")},            # kg
    **{k: (0.0, 1e10) for k in ("k1", "k2", "k3", "k4", "k5", "k6")},  # N/m
    **{c: (0.0, 1e5) for c in ("c1", "c2", "c3", "c4", "c5", "c6")},   # N s/m
    "mu_c": (0.0, 1.5), "delta_mu": (0.0, 1.5),                       # -
    "omega_s": (1e-3, 1e4),                                           # rad/s
    "delta": (0.05, 10.0),                                            # -
    "R_E": (0.01, 1.0),                                               # m
    "A_piston": (1e-6, 5e-2),                                         # m2
}
#: alternative readings of a value (unit the user may have meant -> factor to SI)
_SLIPS = {
    "pressure": {"Pa": 1.0, "bar": 1e5, "kPa": 1e3, "MPa": MPA},
    "force": {"N": 1.0, "kN": 1e3},
    "speed": {"rpm": RPM, "rad/s": 1.0},
    "vehicle_speed": {"km/h": KMH, "m/s": 1.0},
    "friction": {"1": 1.0, "percent": 0.01},
    "rolling_radius": {"m": 1.0, "mm": 1e-3, "cm": 1e-2},
}
_ALLOW = contextvars.ContextVar("allow_implausible", default=False)


@contextlib.contextmanager
def implausible_allowed(allow: bool = True):
    """Within this block values outside PLAUSIBLE pass (the CLI's --allow-implausible)."""
    token = _ALLOW.set(bool(allow))
    try:
        yield
    finally:
        _ALLOW.reset(token)


def implausible_is_allowed() -> bool:
    """True within implausible_allowed() (the CLI's --allow-implausible): for the checks of the
    brake as a whole (harness.analysis.plausibility)."""
    return _ALLOW.get()


def _in(rng: dict, v: float) -> bool:
    x = abs(v) if rng.get("magnitude") else v
    return rng["lo"] <= x <= rng["hi"]


def implausible(quantity: str, value: float, unit: str, label: str, hint: str = "") -> str | None:
    """The refusal message for `value` given in `unit` (label: where it came from, e.g.
    '--pressures'), or None when it is plausible (or --allow-implausible is in force).

    The message names the value, the range in the unit expected and the likely slip
    ('1500000 MPa: did you mean Pa?')."""
    if _ALLOW.get():
        return None
    rng = PLAUSIBLE[quantity]
    factors = _SLIPS[quantity]
    f = factors[unit] if unit in factors else (to_si(1.0, unit, quantity) if unit else 1.0)  # -> SI
    si = float(value) * f
    if _in(rng, si):
        return None
    u = "" if unit == "1" else f" {unit}"
    if not rng.get("magnitude") and si < rng["lo"]:  # no unit slip: a value below the range
        return f"{label}: {value:.10g}{u} must be >= {rng['lo'] / f:g}{u} ({rng['what']})"
    lo = -rng["hi"] if rng.get("magnitude") else rng["lo"]
    msg = (f"{label}: {value:.10g}{u} is not plausible for {rng['what']} "
           f"({lo / f:g} to {rng['hi'] / f:g}{u})")
    reading = {**rng, "lo": rng.get("hint_lo", rng["lo"])}
    for alt, g in factors.items():
        if alt != unit and _in(reading, float(value) * g):
            msg += (f": did you mean {alt}? ({value:.10g} {alt} = {float(value) * g / f:.4g}{u})")
            break
    return msg + (f"; {hint}" if hint else "") + " (--allow-implausible runs it anyway)"


def check_value(quantity: str, value: float, unit: str, label: str, hint: str = "") -> None:
    """UsageError with implausible()'s message when value is outside the plausible range."""
    msg = implausible(quantity, value, unit, label, hint)
    if msg:
        raise UsageError(msg)


def check_parameter(name: str, value: float, label: str = "") -> None:
    """UsageError when a brake parameter [SI] is outside PLAUSIBLE_PARAMETERS (a typo of a
    unit: k2 in N/mm given as N/m, a mass in g given as kg, mu in percent)."""
    if _ALLOW.get() or name not in PLAUSIBLE_PARAMETERS or isinstance(value, bool) \
            or not (isinstance(value, (int, float)) and float(value) > 0):
        return  # zero, negative, non-finite: physics.Parameters.validated names those
    lo, hi = PLAUSIBLE_PARAMETERS[name]
    if not (lo <= float(value) <= hi):
        where = f"{label}: " if label else ""
        hint = ""
        if name in ("mu_c", "delta_mu") and lo <= float(value) / 100 <= hi:
            hint = f": did you mean percent? give {name} as a fraction ({float(value) / 100:g})"
        raise UsageError(f"{where}parameter {name} = {float(value):g} is not plausible for a disc "
                         f"brake ({lo:g} to {hi:g} in SI){hint} (--allow-implausible runs it "
                         "anyway)")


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


def rad_s_from_slip(v_slip: float, p: Parameters) -> float:
    """Slip speed as a disc angular speed [rad/s] from the sliding speed at R_E [m/s]."""
    return float(v_slip) / p.R_E


def slip_from_rad_s(omega: float, p: Parameters) -> float:
    """Sliding speed at the effective radius [m/s] = R_E * angular slip speed [rad/s]."""
    return float(omega) * p.R_E


def force_from_pressure(pressure: float, p: Parameters) -> float:
    """Clamp force on each lining F = pressure * A_piston [N], pressure in Pa."""
    return float(pressure) * p.A_piston


def pressure_from_force(F: float, p: Parameters) -> float:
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
                    source: str = "") -> None:
    """UsageError when a CSV column's values [SI, after conversion] are implausible for its
    quantity (PLAUSIBLE), naming the column, the peak and the likely unit slip."""
    quantity = COLUMNS.get(name)
    # blank cells of a column that may have them are NaN here: they are not values to judge
    values = [float(v) for v in values if not math.isnan(float(v))]
    if quantity not in PLAUSIBLE or len(values) == 0 or _ALLOW.get():
        return
    declared = unit or QUANTITIES[quantity][0]
    factor = column_factor(name, unit)  # declared unit -> SI
    where = f"{source}: " if source else ""
    header = header_with_unit(name, unit)
    for v in (max(values, key=abs), min(values)):
        msg = implausible(quantity, v / factor, declared or "", f"{where}column {header}",
                          f"write the unit in the header ({name}[unit]) or convert the column")
        if msg:
            raise UsageError(msg)
    if quantity == "pressure" and declared in ("Pa", "") and 0 < max(map(abs, values)) \
            < PLAUSIBLE_PRESSURE_FLOOR:
        peak = max(map(abs, values))
        raise UsageError(f"{where}column {header} peaks at {peak:.4g} Pa: implausibly small for a "
                         f"brake pressure; if the values are MPa, write the header {name}[MPa] "
                         "(--allow-implausible runs it anyway)")


def read_signal_csv(path: str | Path, required: Iterable[str]) -> "numpy.ndarray":  # noqa: F821
    """A CSV of signals with unit headers as a structured array in SI, columns `required`.

    Headers are NAME or NAME[unit] (unit from QUANTITIES; none means SI). Raises
    UsageError for a missing column, an unknown unit, non-finite values, values implausible
    for their declared unit (check_plausible) or a time that decreases (read_columns).
    """
    import numpy as np

    required = tuple(required)
    table = read_columns(path, [(c,) for c in required])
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


#: the words of a Boolean, case-insensitive: a yes/no CSV column (read_columns' `boolean`) and
#: an FMU setting (harness.brake.parse_setting) take these and the numbers 1 and 0, nothing else
BOOLEAN_TRUE = ("1", "true", "yes", "on")
BOOLEAN_FALSE = ("0", "false", "no", "off")
BOOLEAN_FORMS = "1 or 0 (true/false, yes/no, on/off)"


def parse_boolean(value) -> bool | None:
    """value as a Boolean: one of BOOLEAN_TRUE / BOOLEAN_FALSE (any case, spaces stripped) or a
    number equal to 1 or 0 (1.0 from a spreadsheet); None for anything else (2, 0.5, 'y')."""
    if isinstance(value, bool):
        return value
    text = str(value).strip().lower()
    if text in BOOLEAN_TRUE:
        return True
    if text in BOOLEAN_FALSE:
        return False
    try:
        number = float(text)
    except ValueError:
        return None
    return bool(number) if number in (0.0, 1.0) else None


def _dialect(text: str):
    """The CSV dialect of text: ',' as written by this tool, ';' or a tab as spreadsheets in
    many locales write it (csv.Sniffer on the first lines; ',' when it cannot tell)."""
    import csv

    head = "\n".join(line for line in text.splitlines()[:20] if not line.lstrip().startswith("#"))
    try:
        return csv.Sniffer().sniff(head, delimiters=",;\t")
    except csv.Error:
        return csv.excel


def read_columns(path, required: Sequence[Tuple[str, ...]], optional: Sequence[str] = (),
                 blank_ok: Sequence[str] = (), bare_units: Mapping[str, str] | None = None,
                 boolean: Sequence[str] = (), aliases: Mapping[str, str] | None = None) -> Table:
    """A CSV of one row per sample or measurement, its columns converted to SI.

    Read `path`: every group of `required` must be present exactly once (one of its
    alternative names), the `optional` columns may be; cells of `blank_ok` columns may be
    empty (NaN); cells of `boolean` columns may be yes/no/true/false/1/0 (read as 1/0).
    `bare_units` gives the unit of a column written without one (e.g. ``{"rpm": "rpm"}``: a
    column named rpm is in rpm, not rad/s); `aliases` maps another name of a column to the
    one the reader knows (``{"disc_speed": "rpm"}``).

    Files as spreadsheets write them are read too: a UTF-8 byte order mark (Excel's "CSV
    UTF-8"), ';' or tab separators, and with ';' decimal commas (``1,5``)."""
    import csv

    import numpy as np

    path = Path(path)
    bare_units = dict(bare_units or {})
    if not path.is_file():
        raise UsageError(f"no input file {path}")
    try:
        text = path.read_text(encoding="utf-8-sig")
    except UnicodeDecodeError as exc:
        raise UsageError(f"{path}: not a UTF-8 text file ({exc.reason} at byte {exc.start}): "
                         "save it as CSV UTF-8") from None
    dialect = _dialect(text)
    decimal_comma = getattr(dialect, "delimiter", ",") != ","
    rows = [(i, [c.strip() for c in r]) for i, r in
            enumerate(csv.reader(text.splitlines(), dialect), start=1)
            if r and any(c.strip() for c in r) and not r[0].lstrip().startswith("#")]
    need = " and ".join(" or ".join(g) for g in required)
    if not rows:
        raise UsageError(f"{path}: empty file (need a header with the columns {need})")
    head_line, header = rows[0]
    parsed = [split_header(h) for h in header]
    aliased = set()  # their bare unit is the SI one of the name as written, not bare_units'
    for k, (n, u) in enumerate(parsed):
        if aliases and n in aliases:
            parsed[k] = (aliases[n], u)
            aliased.add(aliases[n])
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
        bare = None if name in aliased else bare_units.get(name)
        factor = column_factor(name, unit if unit else bare)
        values = []
        for line, r in rows[1:]:
            cell = r[k].strip() if k < len(r) else ""
            if cell == "" and name in blank_ok:
                values.append(math.nan)
                continue
            if name in boolean:
                verdict = parse_boolean(cell)
                if verdict is None:
                    raise UsageError(f"{path}, line {line}: column {header[k]} is a yes/no "
                                     f"column: give {BOOLEAN_FORMS}, got {cell!r}")
                values.append(1.0 if verdict else 0.0)
                continue
            if decimal_comma and "," in cell and "." not in cell:
                cell = cell.replace(",", ".")
            try:
                v = float(cell)
            except ValueError:
                raise UsageError(f"{path}, line {line}: column {header[k]} is not a number "
                                 f"({cell!r})") from None
            if not math.isfinite(v):
                raise UsageError(f"{path}, line {line}: column {header[k]} is not finite ({cell})")
            values.append(v * factor)
        cols[name] = np.array(values, dtype=float)
        declared[name] = unit if unit else bare
        headers[name] = header[k].strip()
    for name in wanted:  # every known quantity is held to the plausibility table
        check_plausible(name, cols[name], declared[name], str(path))
    return Table(path, cols, declared, headers, np.array([line for line, _ in rows[1:]]))
