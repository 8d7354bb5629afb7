"""One operating point: clamp force, disc speed and the brake's parameters, in SI.

Every verb and library function that runs the FMU or the linear analysis at a
constant point builds an ``OperatingPoint`` and asks it for what it needs, so that
the FMU's start values and the eigen-analysis see the same brake:

    op = OperatingPoint.of(pressure_mpa=2.0, speed_kmh=3.0, overrides={"k2": 8e5})
    op.start_values()      # {'m1': ..., 'k2': 800000.0, ... every parameter,
                           #  'brake_pressure': Pa, 'disc_speed': rad/s}
    op.spectrum()          # harness.analysis.linear.spectrum at (op.F, op.rpm, op.parameters)

Force and pressure are tied by the piston area of the parameter set (F = p A_piston);
km/h and rpm by the tyre rolling radius (default harness.paper.ROLLING_RADIUS).
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field, fields
from typing import Mapping

from discbrake7dof import interface
from discbrake7dof.physics import DEFAULT as PAPER, Parameters

from harness import units
from harness.errors import UsageError
from harness.paper import ROLLING_RADIUS

#: FMU parameters that are not physics (the FMU's settings table: start_at_equilibrium, max_step)
FMU_SETTINGS = tuple(interface.SETTINGS)
PARAMETER_NAMES = tuple(f.name for f in fields(Parameters))


def split_overrides(overrides: Mapping[str, float] | None) -> tuple[dict, dict]:
    """({physics parameter: value}, {FMU setting: typed value}); UsageError for an unknown name
    or a value of the wrong type (a Boolean setting given as 2: harness.brake.split_layer)."""
    from harness.brake import split_layer

    return split_layer(overrides)


def parameters_from(overrides: Mapping[str, float] | None, base: Parameters) -> Parameters:
    """base with the physics overrides applied and validated (UsageError naming a bad value)."""
    physics, _ = split_overrides(overrides)
    try:
        return base.with_values(**physics).validated()
    except ValueError as exc:
        raise UsageError(str(exc)) from None


def parameter_start_values(p: Parameters) -> dict:
    """FMU start values of every physics parameter of p (all of them, always: an FMU built
    with a parameter set of its own then still runs exactly the brake the analysis sees)."""
    return {f.name: float(getattr(p, f.name)) for f in fields(Parameters)}


def parameter_changes(p: Parameters, reference: Parameters) -> dict:
    """{name: value} of the physics parameters of p that differ from `reference` (labels,
    summaries: what makes this brake another one than the reference)."""
    return {f.name: float(getattr(p, f.name)) for f in fields(Parameters)
            if getattr(p, f.name) != getattr(reference, f.name)}


@dataclass(frozen=True)
class OperatingPoint:
    """A constant operating point of the brake.

    F: clamp force on each lining [N] (>= 0)
    Omega: disc speed [rad/s] (the sign is the direction of rotation)
    parameters: the brake's physics parameters (physics.Parameters, SI)
    settings: FMU settings that are not physics (start_at_equilibrium, max_step)
    """

    F: float
    Omega: float
    parameters: Parameters
    settings: Mapping = field(default_factory=dict)

    def __post_init__(self):
        for name in ("F", "Omega"):
            v = getattr(self, name)
            if not isinstance(v, (int, float)) or not math.isfinite(v):
                raise UsageError(f"operating point: {name} must be a finite number, got {v!r}")
        if self.F < 0:
            raise UsageError(f"clamp force must be >= 0 N, got {self.F!r} N "
                             f"({units.mpa_from_pa(self.pressure):.4g} MPa)")

    @classmethod
    def of(cls, *, F: float | None = None, pressure: float | None = None,
           pressure_mpa: float | None = None, rpm: float | None = None,
           Omega: float | None = None, speed_kmh: float | None = None,
           rolling_radius: float = ROLLING_RADIUS, overrides: Mapping[str, float] | None = None,
           parameters: Parameters | None = None,
           parameter_set: str | None = None) -> "OperatingPoint":
        """From exactly one of F [N], pressure [Pa], pressure_mpa [MPa] and exactly one of
        rpm, Omega [rad/s], speed_kmh [km/h] (with rolling_radius [m]); overrides are FMU
        parameter start values by name (physics parameters and FMU settings);
        parameter_set: an SSP .ssv file read first (overrides win over it).

        parameters: the brake the overrides apply to. This is a convenience of the public
        API (README, ``from harness import OperatingPoint``): without `parameters` the base
        is the paper's brake (harness.paper.PARAMETERS). Code of the tool itself always
        passes the brake it resolved at the edge."""
        if parameter_set is not None:
            from harness.parameter_sets import read_ssv

            overrides = {**read_ssv(parameter_set), **dict(overrides or {})}
        given = [k for k, v in (("F", F), ("pressure", pressure), ("pressure_mpa", pressure_mpa))
                 if v is not None]
        if len(given) != 1:
            raise UsageError("give exactly one of clamp force F [N], pressure [Pa] or "
                             f"pressure_mpa [MPa] (got {', '.join(given) or 'none'})")
        speeds = [k for k, v in (("rpm", rpm), ("Omega", Omega), ("speed_kmh", speed_kmh))
                  if v is not None]
        if len(speeds) != 1:
            raise UsageError("give exactly one of rpm, Omega [rad/s] or speed_kmh [km/h] "
                             f"(got {', '.join(speeds) or 'none'})")
        physics, settings = split_overrides(overrides)
        p = parameters_from(physics, PAPER if parameters is None else parameters)
        for label, v in (("F", F), ("pressure", pressure), ("pressure_mpa", pressure_mpa),
                         ("rpm", rpm), ("Omega", Omega), ("speed_kmh", speed_kmh)):
            if v is not None and not (isinstance(v, (int, float)) and math.isfinite(v)):
                raise UsageError(f"{label} must be a finite number, got {v!r}")
        if pressure_mpa is not None:
            pressure = units.pa_from_mpa(pressure_mpa)
        force = F if F is not None else units.force_from_pressure(pressure, p)
        if rpm is not None:
            w = units.rad_s_from_rpm(rpm)
        elif speed_kmh is not None:
            w = units.rad_s_from_kmh(speed_kmh, rolling_radius)
        else:
            w = float(Omega)
        return cls(float(force), float(w), p, dict(settings))

    # ------------------------------------------------------------------ views
    @property
    def pressure(self) -> float:
        """Brake pressure [Pa] that gives F with this parameter set's piston area."""
        return units.pressure_from_force(self.F, self.parameters)

    @property
    def pressure_mpa(self) -> float:
        return units.mpa_from_pa(self.pressure)

    @property
    def rpm(self) -> float:
        return units.rpm_from_rad_s(self.Omega)

    def speed_kmh(self, rolling_radius: float = ROLLING_RADIUS) -> float:
        return units.kmh_from_rad_s(self.Omega, rolling_radius)

    def label(self) -> str:
        """'1000 N (2.78 MPa), 150 rpm' for titles and messages."""
        return f"{self.F:g} N ({self.pressure_mpa:.3g} MPa), {self.rpm:g} rpm"

    # ------------------------------------------------------------------ what consumers need
    def start_values(self, from_equilibrium: bool | None = None) -> dict:
        """FMU start values: inputs, every physics parameter, the settings."""
        sv = parameter_start_values(self.parameters)
        sv.update(self.settings)
        if from_equilibrium is not None:
            sv["start_at_equilibrium"] = bool(from_equilibrium)
        sv["brake_pressure"] = self.pressure
        sv["disc_speed"] = self.Omega
        return sv

    def spectrum(self):
        """Eigenvalue summary of the linearization at this point (harness.analysis.linear)."""
        from harness.analysis import linear

        return linear.spectrum(self.F, self.rpm, self.parameters)

    def equilibrium(self):
        """The sliding equilibrium of eq. 9 at this point (physics.equilibrium)."""
        from discbrake7dof import physics

        return physics.equilibrium(self.F, self.Omega, self.parameters)

    def with_overrides(self, overrides: Mapping[str, float]) -> "OperatingPoint":
        physics, settings = split_overrides(overrides)
        return OperatingPoint(self.F, self.Omega, parameters_from(physics, self.parameters),
                              {**self.settings, **settings})
