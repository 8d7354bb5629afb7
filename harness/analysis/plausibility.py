"""The brake checked as a whole by its physics: a value in the wrong unit that its wide range
(harness.units.PLAUSIBLE_PARAMETERS) lets through still gives a brake that cannot be.

Each check turns some parameters into a physical quantity and holds it to a band derived from
the paper's brake (discbrake7dof.physics.DEFAULT) and from road-vehicle disc brakes (the bands
and their reasons are in docs/cli.md, "The brake checked as a whole"):

* the natural frequency of each body on its springs, and of each spring on the lightest body it
  carries, sqrt(k / m) / 2 pi [Hz]
* the damping ratio of each body on its springs, zeta = c / (2 sqrt(k m)) [-]
* the Stribeck speed as a sliding speed at the friction radius, omega_s R_E [m/s], and the
  Stribeck exponent delta [-]
* the static deflection of the springs under the largest clamp force and its friction force [m]
* the friction law mu(v) = mu_c + delta_mu exp(-(v/omega_s)^delta) over the operating speeds:
  its static value mu_c + delta_mu and its value at the fastest speed [-]
* the brake torque per line pressure 2 mu_c A_piston R_E [N m/MPa] and the piston diameter
  against the friction radius [-]
* the mass ratios lining : lining, lining : caliper and caliper : disc [-]

A quantity outside its band is a Finding naming the parameter most likely at fault and the
likely slip (g typed as kg, N/mm as N/m, rpm as rad/s, percent as a fraction, mm as m, cm2 or
mm2 as m2, ...): the parameter whose value, read in the slipped unit, brings the quantity back
into its band and is closest to the paper's value (within a factor SLIP_NEAR); without such a
reading, the parameter furthest from the paper's, with no slip named.

Pure: no FMU, no files. Units: SI inside, forces [N], speeds [rpm] as the operating points.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, fields
from typing import Callable, List, Optional, Sequence, Tuple

from discbrake7dof.physics import DEFAULT, RPM, Parameters, stribeck_mu

from harness import units
from harness.errors import UsageError

#: the typical envelope when the run's operating points are not known: clamp forces [N] and
#: disc speeds [rpm]
TYPICAL_FORCES = (0.0, 5000.0)
TYPICAL_SPEEDS_RPM = (0.0, 3000.0)

#: the bands [lo, hi] (docs/cli.md, "The brake checked as a whole", gives the reasons)
FREQUENCY_BAND = (15.0, 20e3)           #: Hz, a body on its springs, a spring on its body
DAMPING_BAND = (1e-4, 1.0)              #: damping ratio zeta of a body on its springs
STRIBECK_BAND = (1e-3, 15.0)            #: m/s, omega_s R_E
DELTA_BAND = (0.2, 5.0)                 #: Stribeck exponent
DEFLECTION_MAX = 0.025                  #: m, static deflection of a spring
MU_STATIC_MAX = 1.2                     #: mu_c + delta_mu
MU_MIN = 0.05                           #: mu at the fastest operating speed
TORQUE_BAND = (2.0, 2000.0)             #: N m/MPa, 2 mu_c A_piston R_E
PISTON_BAND = (0.02, 1.0)               #: piston diameter / R_E
RATIO_LINING = (0.2, 5.0)               #: m1 / m2
RATIO_LINING_CALIPER = (0.005, 1.0)     #: lining mass / mc
RATIO_CALIPER_DISC = (0.05, 20.0)       #: mc / md

#: a slip is named only when the value read in the slipped unit is within this factor of the
#: paper's (a unit slip is a factor 10 to 1e6: read right, the value is a disc brake's again)
SLIP_NEAR = 4.0
#: SI unit of each parameter, as a message writes it
UNIT = {**{m: "kg" for m in ("m1", "m2", "mc", "md")},
        **{f"k{i}": "N/m" for i in range(1, 7)}, **{f"c{i}": "N s/m" for i in range(1, 7)},
        "mu_c": "", "delta_mu": "", "omega_s": "rad/s", "delta": "", "R_E": "m",
        "A_piston": "m2"}
#: the unit slips a value of each kind of parameter may carry: (factor that turns the typed
#: number into the SI value meant, what happened)
_MASS = ((1e-3, "g given as kg?"),)
_STIFF = ((1e3, "N/mm given as N/m?"), (1e6, "kN/mm given as N/m?"))
_DAMP = ((1e3, "N s/mm given as N s/m?"),)
_MU = ((1e-2, "percent given as a fraction?"),)
SLIPS = {**{m: _MASS for m in ("m1", "m2", "mc", "md")},
         **{f"k{i}": _STIFF for i in range(1, 7)}, **{f"c{i}": _DAMP for i in range(1, 7)},
         "mu_c": _MU, "delta_mu": _MU,
         "omega_s": ((RPM, "rpm given as rad/s?"), (2 * math.pi, "rev/s given as rad/s?")),
         "delta": ((1e-2, "percent given as a fraction?"),),
         "R_E": ((1e-3, "mm given as m?"), (1e-2, "cm given as m?"), (0.5, "the diameter given "
                                                                         "as the radius?")),
         "A_piston": ((1e-4, "cm2 given as m2?"), (1e-6, "mm2 given as m2?"))}


@dataclass(frozen=True)
class Finding:
    """A quantity of the brake outside its plausible band.

    name: the parameter most likely at fault; value: its value [SI]; quantity: what it means
    physically, with its value and unit; band: the plausible band in words; slip: the likely
    slip in words, or ""."""

    name: str
    value: float
    quantity: str
    band: str
    slip: str = ""

    def message(self) -> str:
        unit = UNIT.get(self.name, "")
        text = f"{self.name} = {self.value:.6g}{' ' + unit if unit else ''} is {self.quantity}; " \
               f"{self.band}"
        return text + (f": {self.slip}" if self.slip else "")


@dataclass(frozen=True)
class _Check:
    """One quantity q(p) of the brake, the parameters it depends on and its band."""

    names: Tuple[str, ...]
    q: Callable[[Parameters], float]
    lo: float
    hi: float
    describe: Callable[[Parameters, float], str]    #: (p, q) -> "a ... of 30.4 m/s at ..."
    band: str
    rank: int = 3       #: findings() tries the friction (0), torque (1), Stribeck (2) checks first


def _hz(k: float, m: float) -> float:
    """sqrt(k / m) / 2 pi [Hz]: 0 Hz for no stiffness at all (k = 0: the body held by no
    spring, below the band like a very soft spring), NaN (not judged) for k < 0 or m <= 0,
    which physics.Parameters.validated refuses."""
    return math.sqrt(k / m) / (2 * math.pi) if k >= 0 and m > 0 else math.nan


def _hz_text(q: float) -> str:
    return f"{q:.3g} Hz" if q > 0 else "0 Hz (no stiffness at all)"


def _zeta(c: float, k: float, m: float) -> float:
    return c / (2 * math.sqrt(k * m)) if c > 0 and k > 0 and m > 0 else math.nan


#: (body, its mass, direction, its springs (name, count), its dampers) of the 7-DOF model
#: (physics.y_accelerations, x_accelerations): each body on the springs that tie it
_BODIES = (
    ("inner lining", "m1", "y", (("k2", 1),), (("c2", 1),)),
    ("outer lining", "m2", "y", (("k2", 1),), (("c2", 1),)),
    ("caliper", "mc", "y", (("k6", 1), ("k2", 2)), (("c6", 1), ("c2", 2))),
    ("inner lining", "m1", "x", (("k1", 1), ("k3", 1)), (("c1", 1), ("c3", 1))),
    ("outer lining", "m2", "x", (("k1", 1), ("k3", 1)), (("c1", 1), ("c3", 1))),
    ("caliper", "mc", "x", (("k5", 1), ("k3", 2)), (("c5", 1), ("c3", 2))),
    ("disc", "md", "x", (("k4", 1), ("k1", 2)), (("c4", 1), ("c1", 2))),
)
#: each spring and the bodies it carries (its frequency on the lightest of them)
_SPRINGS = {"k1": ("m1", "m2", "md"), "k2": ("m1", "m2", "mc"), "k3": ("m1", "m2", "mc"),
            "k4": ("md",), "k5": ("mc",), "k6": ("mc",)}


#: the body of each mass
BODY = {"m1": "inner lining", "m2": "outer lining", "mc": "caliper", "md": "disc"}


def _lightest(p: Parameters, masses) -> Tuple[str, float]:
    name = min(masses, key=lambda m: getattr(p, m))
    return name, float(getattr(p, name))


def _sum(p: Parameters, terms) -> float:
    return sum(n * float(getattr(p, name)) for name, n in terms)


def _springs_text(terms) -> str:
    return " + ".join(f"{n} {name}" if n > 1 else name for name, n in terms)


def _band(lo: float, hi: float, unit: str, what: str) -> str:
    return f"{what} {lo:g}-{hi:g}{' ' + unit if unit else ''}"


def torque_per_mpa(p: Parameters) -> float:
    """Brake torque per line pressure of the two linings at the Coulomb level,
    2 mu_c A_piston R_E [N m/MPa] (the friction at speed: what the driver feels)."""
    return 2.0 * p.mu_c * p.A_piston * p.R_E * units.MPA


def _checks(F_max: float, rpm_max: float) -> List[_Check]:
    out: List[_Check] = []
    f_lo, f_hi = FREQUENCY_BAND
    f_band = ("brake bodies on their springs lie at " + f"{f_lo:g} Hz-{f_hi / 1e3:g} kHz (the "
              "paper's at 60-255 Hz)")
    for body, m, axis, springs, dampers in _BODIES:
        ks = tuple(k for k, _ in springs)
        out.append(_Check(
            (m,) + ks, lambda p, m=m, s=springs: _hz(_sum(p, s), getattr(p, m)), f_lo, f_hi,
            lambda p, q, body=body, axis=axis, m=m, s=springs:
                f"a natural frequency of {_hz_text(q)} of the {body} along {axis} ({m} = "
                f"{getattr(p, m):.4g} kg on {_springs_text(s)} = {_sum(p, s):.4g} N/m)", f_band))
    for k, masses in _SPRINGS.items():
        out.append(_Check(
            (k,) + masses, lambda p, k=k, ms=masses: _hz(getattr(p, k), _lightest(p, ms)[1]),
            f_lo, f_hi,
            lambda p, q, k=k, ms=masses:
                f"a natural frequency of {_hz_text(q)} of {k} alone on the "
                f"{BODY[_lightest(p, ms)[0]]} ({_lightest(p, ms)[0]} = "
                f"{_lightest(p, ms)[1]:.4g} kg)", f_band))
    z_lo, z_hi = DAMPING_BAND
    z_band = (f"structural damping ratios of brake parts lie at {z_lo:g}-{z_hi:g} (the paper's "
              "0.008-0.03)")
    for body, m, axis, springs, dampers in _BODIES:
        names = tuple(c for c, _ in dampers) + (m,) + tuple(k for k, _ in springs)
        out.append(_Check(
            names, lambda p, m=m, s=springs, d=dampers: _zeta(_sum(p, d), _sum(p, s),
                                                               getattr(p, m)), z_lo, z_hi,
            lambda p, q, body=body, axis=axis, d=dampers:
                f"a damping ratio of {q:.3g} of the {body} along {axis} ({_springs_text(d)} = "
                f"{_sum(p, d):.4g} N s/m)", z_band))
    for k, masses in _SPRINGS.items():
        c = "c" + k[1:]
        out.append(_Check(
            (c, k) + masses, lambda p, c=c, k=k, ms=masses: _zeta(getattr(p, c), getattr(p, k),
                                                                   _lightest(p, ms)[1]),
            z_lo, z_hi,
            lambda p, q, c=c, k=k, ms=masses:
                f"a damping ratio of {q:.3g} of {c} with {k} alone on the "
                f"{BODY[_lightest(p, ms)[0]]}", z_band))
    s_lo, s_hi = STRIBECK_BAND
    out.append(_Check(
        ("omega_s", "R_E"), lambda p: p.omega_s * p.R_E, s_lo, s_hi,
        lambda p, q: f"a Stribeck slip speed of {q:.3g} m/s at R_E = {p.R_E:.4g} m",
        f"pad on disc shows its Stribeck drop at {s_lo:g}-{s_hi:g} m/s (the paper's "
        f"{DEFAULT.omega_s * DEFAULT.R_E:.2f} m/s)", rank=2))
    out.append(_Check(
        ("delta",), lambda p: p.delta, *DELTA_BAND,
        lambda p, q: f"a Stribeck exponent of {q:.3g}",
        _band(*DELTA_BAND, "", "fitted pad curves give"), rank=2))
    if F_max > 0:
        def mu_s(p):
            return p.mu_c + p.delta_mu
        for names, q, text in (
                (("k1", "k3"), lambda p: F_max / (p.k1 + p.k3),
                 lambda p, q: f"a static deflection of {1e3 * q:.3g} mm of a lining on k1 + k3 "
                              f"under the clamp force {F_max:g} N"),
                (("k2", "mu_c", "delta_mu"), lambda p: mu_s(p) * F_max / p.k2,
                 lambda p, q: f"a static deflection of {1e3 * q:.3g} mm of a lining on k2 under "
                              f"its stick friction force {mu_s(p) * F_max:.4g} N"),
                (("k6", "mu_c", "delta_mu"), lambda p: 2 * mu_s(p) * F_max / p.k6,
                 lambda p, q: f"a static deflection of {1e3 * q:.3g} mm of the caliper on k6 "
                              f"under both stick friction forces {2 * mu_s(p) * F_max:.4g} N")):
            out.append(_Check(names, lambda p, q=q, names=names: q(p) if min(
                getattr(p, n) for n in names if n.startswith("k")) > 0 else math.nan, 0.0, DEFLECTION_MAX, text,
                              f"a lining is 10-12 mm thick: at most {1e3 * DEFLECTION_MAX:g} mm"))
    out.append(_Check(
        ("delta_mu", "mu_c"), lambda p: p.mu_c + p.delta_mu, 0.0, MU_STATIC_MAX,
        lambda p, q: f"a static friction coefficient mu_c + delta_mu of {q:.3g}",
        f"brake pads reach at most {MU_STATIC_MAX:g}", rank=0))
    out.append(_Check(
        ("mu_c", "delta_mu", "omega_s"), lambda p: stribeck_mu(rpm_max * RPM, p), MU_MIN,
        math.inf, lambda p, q: f"a friction coefficient of {q:.3g} at {rpm_max:g} rpm",
        f"a braking pad keeps at least {MU_MIN:g}", rank=0))
    t_lo, t_hi = TORQUE_BAND
    out.append(_Check(
        ("A_piston", "R_E", "mu_c"), torque_per_mpa, t_lo, t_hi,
        lambda p, q: f"a brake torque of {q:.4g} N m per MPa (2 mu_c A_piston R_E, A_piston = "
                     f"{p.A_piston:.4g} m2, R_E = {p.R_E:.4g} m)",
        f"disc brakes of road vehicles give {t_lo:g}-{t_hi:g} N m/MPa (the paper's "
        f"{torque_per_mpa(DEFAULT):.3g})", rank=1))
    out.append(_Check(
        ("A_piston", "R_E"), lambda p: 2 * math.sqrt(p.A_piston / math.pi) / p.R_E, *PISTON_BAND,
        lambda p, q: f"a piston of {2e3 * math.sqrt(p.A_piston / math.pi):.4g} mm diameter, "
                     f"{q:.3g} times the friction radius R_E = {p.R_E:.4g} m",
        f"a piston sits on the lining inside the disc: {PISTON_BAND[0]:g}-{PISTON_BAND[1]:g} "
        "times R_E", rank=1))
    for names, q, band, text in (
            (("m1", "m2"), lambda p: p.m1 / p.m2, RATIO_LINING, "the inner to outer lining mass"),
            (("m1", "mc"), lambda p: p.m1 / p.mc, RATIO_LINING_CALIPER,
             "the inner lining to caliper mass"),
            (("m2", "mc"), lambda p: p.m2 / p.mc, RATIO_LINING_CALIPER,
             "the outer lining to caliper mass"),
            (("mc", "md"), lambda p: p.mc / p.md, RATIO_CALIPER_DISC,
             "the caliper to disc mass")):
        out.append(_Check(names, q, *band,
                          lambda p, v, text=text: f"a ratio of {v:.3g} of {text}",
                          f"a disc brake's parts give {band[0]:g}-{band[1]:g}"))
    return out


def _inside(q: float, lo: float, hi: float) -> bool:
    return math.isnan(q) or lo <= q <= hi


def _fault(check: _Check, p: Parameters, chosen: Sequence[str] = ()) -> Tuple[str, str]:
    """(the parameter most likely at fault, its likely slip or "") for a check p fails.
    chosen: the parameters the user gave (not the paper's defaults): where the check involves
    one, only those are suspects (a value nobody typed is not the slip)."""
    suspects = [n for n in check.names if n in set(chosen)] or list(check.names)
    best = None
    for name in suspects:
        v = float(getattr(p, name))
        for factor, what in SLIPS.get(name, ()):
            try:
                q = check.q(p.with_values(**{name: v * factor}))
            except (ValueError, ZeroDivisionError, OverflowError):
                continue
            if not math.isnan(q) and check.lo <= q <= check.hi:
                # closest to the paper's value once read in the slipped unit, and near it
                ref = float(getattr(DEFAULT, name))
                score = abs(math.log(v * factor / ref)) if v > 0 and ref > 0 else math.inf
                if score <= math.log(SLIP_NEAR) and (best is None or score < best[0]):
                    best = (score, name, what)
    if best is not None:
        return best[1], best[2]

    low = check.q(p) < check.lo

    def distance(name):
        v, ref = float(getattr(p, name)), float(getattr(DEFAULT, name))
        if v == 0 and ref > 0:  # a quantity too low with a spring left out (k = 0): that one
            return math.inf if low else 0.0
        return abs(math.log(v / ref)) if v > 0 and ref > 0 else 0.0
    return max(suspects, key=distance), ""


def findings(p: Parameters, forces: Optional[Sequence[float]] = None,
             speeds_rpm: Optional[Sequence[float]] = None,
             unknown: Sequence[str] = (), chosen: Sequence[str] = ()) -> List[Finding]:
    """Every quantity of the brake p outside its band, as Findings (one per parameter at
    fault, in the order of the checks). forces [N], speeds_rpm [rpm]: the run's operating
    points if known, else TYPICAL_FORCES and TYPICAL_SPEEDS_RPM. unknown: parameters whose
    values in p are placeholders (the free ones of a fit not made yet): the checks that
    involve one of them are left out. chosen: the parameters the user gave (_fault)."""
    forces = [abs(float(f)) for f in (TYPICAL_FORCES if forces is None else forces)]
    speeds = [abs(float(v)) for v in (TYPICAL_SPEEDS_RPM if speeds_rpm is None else speeds_rpm)]
    F_max = max(forces, default=0.0)
    rpm_max = max(speeds, default=0.0)
    for f in fields(Parameters):  # a value validated() refuses has no physics to check
        v = getattr(p, f.name)
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
            return []
    out: List[Finding] = []
    named = set()
    for check in sorted(_checks(F_max, rpm_max), key=lambda c: c.rank):
        if set(check.names) & set(unknown):
            continue
        try:
            q = check.q(p)
        except (ValueError, ZeroDivisionError, OverflowError):
            continue
        if _inside(q, check.lo, check.hi):
            continue
        name, slip = _fault(check, p, chosen)
        if name in named:
            continue
        named.add(name)
        out.append(Finding(name, float(getattr(p, name)), check.describe(p, q), check.band, slip))
    return out


def messages(p: Parameters, forces=None, speeds_rpm=None) -> List[str]:
    """findings(...) as one line each."""
    return [f.message() for f in findings(p, forces, speeds_rpm)]


def check(p: Parameters, label: str = "", forces=None, speeds_rpm=None,
          unknown: Sequence[str] = (), chosen: Sequence[str] = ()) -> None:
    """UsageError listing every finding of the brake p (label: where it came from), unless
    harness.units.implausible_allowed() is in force (--allow-implausible); unknown and chosen
    as in findings."""
    if units.implausible_is_allowed():
        return
    found = findings(p, forces, speeds_rpm, unknown, chosen)
    if not found:
        return
    where = f"{label}: " if label else ""
    lines = "\n".join(f"  {f.message()}" for f in found)
    raise UsageError(f"{where}the brake is not plausible as a whole ({len(found)} "
                     f"finding{'s' if len(found) > 1 else ''}):\n{lines}\n"
                     "(--allow-implausible runs it anyway)")
