"""The brake of a run: resolved once at the edge, passed whole to everything below.

A verb's brake is built from layers, each later one winning over the earlier:

1. the base: the paper's brake (``discbrake7dof.physics.DEFAULT``, Table 1), or, with an
   explicit ``--fmu``, the start values of that build's modelDescription (a build with a baked
   parameter set carries its own brake, and the FMU settings baked into it: a setting whose
   start value is not the FMU's default is a setting of the brake, from "FMU X.fmu");
2. a fit file's values (``--covariance friction_fit.json`` of ``uncertainty`` and
   ``countermeasure``: the Stribeck fit the spread is centred on);
3. ``--parameters FILE.ssv``;
4. ``--set NAME=VALUE``.

``resolve(args)`` does this once, checks the result as a whole (each value's type and range,
each FMU setting against the verb, the brake's physics: harness.analysis.plausibility) and
returns a ``Brake``: the physics ``Parameters``, the FMU settings given explicitly
(``start_at_equilibrium`` a Boolean, ``max_step`` in s), where every value came from, and the
build it was read from. Every layer below receives that object (or its ``parameters``); nothing
below splits overrides again, and nothing replaces it with the paper's brake.

``Brake.headline()`` is the first line every verb prints ("brake: the paper's ..." or
"brake: MY.ssv, 9 parameters differ from the paper's: ..."); ``Brake.record()`` is what every
result folder's manifest records (harness.presentation.staging).
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field, fields
from pathlib import Path
from typing import Mapping, Sequence

from discbrake7dof import interface
from discbrake7dof.physics import DEFAULT as PAPER, Parameters

from harness.errors import UsageError

PARAMETER_NAMES = tuple(f.name for f in fields(Parameters))
#: FMU settings (not physics): name -> FMI type ("Real", "Boolean")
SETTING_TYPES = {name: spec[0] for name, spec in interface.SETTINGS.items()}

#: the source of a value nobody changed
PAPER_SOURCE = "paper"



def _at(where: str) -> str:
    return f"{where}: " if where else ""


def parse_setting(name: str, value, where: str = "") -> object:
    """The typed value of FMU setting `name` from text or a number (UsageError otherwise).

    Booleans take 0/1, true/false, yes/no, on/off (any case) and nothing else (2 or 0.5 is not
    a Boolean); Reals a finite number."""
    kind = SETTING_TYPES[name]
    if kind == "Boolean":
        from harness.units import BOOLEAN_FORMS, parse_boolean

        verdict = parse_boolean(value)
        if verdict is None:
            raise UsageError(f"{_at(where)}{name} is a Boolean: give {BOOLEAN_FORMS}, "
                             f"got {value!r}")
        return verdict
    return _finite(name, value, interface.SETTINGS[name][1], where)


def _finite(name: str, value, unit: str, where: str) -> float:
    """value as a finite float (UsageError naming name, its unit and where it came from)."""
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise UsageError(f"{_at(where)}{name} must be a number in {unit}, got {value!r}") from None
    if not math.isfinite(v):
        raise UsageError(f"{_at(where)}{name} must be a finite number, got {value!r}")
    return v


def parse_parameter(name: str, value, where: str = "") -> float:
    """A physics parameter's value [SI] from text or a number (UsageError otherwise)."""
    if isinstance(value, bool):
        raise UsageError(f"{_at(where)}{name} is a number in {interface.PARAMETERS[name][0]}, "
                         f"got the Boolean {value!r}")
    return _finite(name, value, interface.PARAMETERS[name][0], where)


def split_layer(values: Mapping[str, object], where: str = "") -> tuple[dict, dict]:
    """({physics parameter: float}, {FMU setting: typed value}) of one layer; UsageError for
    an unknown name or a value of the wrong type."""
    physics, settings = {}, {}
    for name, value in dict(values or {}).items():
        if name in PARAMETER_NAMES:
            physics[name] = parse_parameter(name, value, where)
        elif name in SETTING_TYPES:
            settings[name] = parse_setting(name, value, where)
        else:
            raise UsageError(f"{_at(where)}unknown parameter {name!r}: the FMU's parameters are "
                             f"{', '.join(PARAMETER_NAMES + tuple(SETTING_TYPES))}")
    return physics, settings


# --------------------------------------------------------------------------- the build

@dataclass(frozen=True)
class Build:
    """An FMU build as a result records it: path, GUID, pythonfmu or native, FMI version."""

    path: str
    guid: str
    kind: str           #: "pythonfmu" or "native"
    fmi_version: str    #: "2.0" or "3.0"
    model_name: str

    @classmethod
    def read(cls, path: str | Path) -> "Build":
        from harness.simulation.fmu import description

        md = description(path)
        tool = (md.generationTool or "")
        kind = "native" if "native" in tool.lower() else "pythonfmu"
        guid = getattr(md, "guid", None) or getattr(md, "instantiationToken", None) or ""
        return cls(str(Path(path).absolute()), str(guid), kind, str(md.fmiVersion),
                   str(md.modelName))

    def record(self) -> dict:
        return {"path": self.path, "guid": self.guid, "kind": self.kind,
                "fmi_version": self.fmi_version, "model_name": self.model_name}


# --------------------------------------------------------------------------- the brake

def _unit(name: str) -> str:
    return interface.PARAMETERS[name][0] if name in interface.PARAMETERS \
        else (interface.SETTINGS[name][1] or "1")


def _value_text(name: str, value) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    u = _unit(name)
    return f"{value:.6g}" + ("" if u == "1" else f" {u}")


@dataclass(frozen=True)
class Brake:
    """The brake of a run.

    parameters: the physics parameters (physics.Parameters, SI)
    sources: where each physics parameter's value came from ("paper", "FMU X.fmu",
        "fit X.json", "X.ssv", "--set"), for every parameter
    settings: the FMU settings given explicitly ({"start_at_equilibrium": bool,
        "max_step": s}); those not given take the FMU's own start values
    setting_sources: where each given setting came from
    build: the --fmu build the base was read from (None: the paper's brake as base)
    given: {name: value} the layers above the base gave (physics and settings, typed): what
        a host applies on top of a build's own start values
    build_settings: the FMU settings baked into the build that are not the FMU's defaults
        (all of them, also those the verb does not use: shown and recorded; those the verb
        uses and no layer overrides are in settings too, from "FMU X.fmu")
    base: the build's own physics parameters (None: no build), which the layers above change
    """

    parameters: Parameters
    sources: Mapping[str, str] = field(default_factory=dict)
    settings: Mapping[str, object] = field(default_factory=dict)
    setting_sources: Mapping[str, str] = field(default_factory=dict)
    build: Build | None = None
    given: Mapping[str, object] = field(default_factory=dict)
    build_settings: Mapping[str, object] = field(default_factory=dict)
    base: Parameters | None = None

    @classmethod
    def of(cls, parameters: Parameters, source: str = "") -> "Brake":
        """A brake with every value from one source (the library's callers)."""
        src = source or PAPER_SOURCE
        return cls(parameters, {n: (PAPER_SOURCE if getattr(parameters, n) == getattr(PAPER, n)
                                    and not source else src) for n in PARAMETER_NAMES})

    # ------------------------------------------------------------------ views
    @property
    def is_paper(self) -> bool:
        """True when every physics parameter is the paper's (Table 3 is comparable)."""
        return self.parameters == PAPER

    def differences(self, reference: Parameters | None = None) -> dict:
        """{name: value} of the physics parameters that differ from `reference` (None: the
        paper's brake)."""
        reference = PAPER if reference is None else reference
        return {n: getattr(self.parameters, n) for n in PARAMETER_NAMES
                if getattr(self.parameters, n) != getattr(reference, n)}

    def origin(self) -> str:
        """Where this brake's non-paper values came from, e.g. 'MY.ssv + --set'."""
        seen = []
        for n in PARAMETER_NAMES:
            s = self.sources.get(n, PAPER_SOURCE)
            if s != PAPER_SOURCE and s not in seen and n in self.differences():
                seen.append(s)
        return " + ".join(seen)

    def over_build(self) -> dict:
        """{name: value} of the physics parameters the layers above the build changed."""
        if self.base is None:
            return {}
        return {n: getattr(self.parameters, n) for n in PARAMETER_NAMES
                if getattr(self.parameters, n) != getattr(self.base, n)}

    def headline(self) -> str:
        """One line: whose brake this is and how it differs from the paper's (and from the
        build's own values, where --parameters or --set changed them)."""
        diff = self.differences()
        settings = "".join(f"; {n} = {_value_text(n, v)} ({self.setting_sources.get(n, '')})"
                           for n, v in self.settings.items())
        settings += "".join(f"; the build's {n} = {_value_text(n, v)} (not used here)"
                            for n, v in self.build_settings.items() if n not in self.settings)
        over = self.over_build()
        settings = "".join(f"; {n} = {_value_text(n, v)} from {self.sources.get(n, '')} over "
                           f"the build's {_value_text(n, getattr(self.base, n))}"
                           for n, v in over.items() if n not in diff) + settings
        if not diff:
            base = "the paper's (Hu & Liu 2017, Table 1)"
            if self.build is not None:
                base += (f", as built in {Path(self.build.path).name}" if not over else
                         f", from {Path(self.build.path).name}")
            return f"brake: {base}{settings}"
        listed = ", ".join(f"{n} = {_value_text(n, v)} (paper {_value_text(n, getattr(PAPER, n))}"
                           + (f"; {self.sources.get(n, '')} over the build's "
                              f"{_value_text(n, getattr(self.base, n))})" if n in over else ")")
                           for n, v in diff.items())
        count = f"{len(diff)} parameter{'s' if len(diff) != 1 else ''} differ{'s' if len(diff) == 1 else ''}"
        return f"brake: {self.origin() or 'own'}, {count} from the paper's: {listed}{settings}"

    def values(self, settings: bool = True) -> dict:
        """{name: SI value} of every physics parameter (and the given settings): an .ssv."""
        out = {n: float(getattr(self.parameters, n)) for n in PARAMETER_NAMES}
        if settings:
            out.update(self.settings)
        return out

    def record(self) -> dict:
        """What a result's manifest records of the brake: every value with its unit, its
        source and the paper's value; the settings; the build."""
        return {
            "is_paper": self.is_paper,
            "headline": self.headline(),
            "parameters": {n: {"value": float(getattr(self.parameters, n)), "unit": _unit(n),
                               "source": self.sources.get(n, PAPER_SOURCE),
                               "paper": float(getattr(PAPER, n))} for n in PARAMETER_NAMES},
            "settings": {n: {"value": v, "unit": _unit(n), "source": self.setting_sources.get(n, "")}
                         for n, v in self.settings.items()},
            "build_settings": {n: {"value": v, "unit": _unit(n)}
                               for n, v in self.build_settings.items()},
            "fmu": self.build.record() if self.build is not None else None,
        }

    # ------------------------------------------------------------------ derived
    def with_parameters(self, parameters: Parameters, source: str) -> "Brake":
        """This brake with other physics values (a proposal: countermeasure, calibrate); the
        changed values are credited to `source`."""
        sources = dict(self.sources)
        for n in PARAMETER_NAMES:
            if getattr(parameters, n) != getattr(self.parameters, n):
                sources[n] = source
        return Brake(parameters, sources, dict(self.settings), dict(self.setting_sources),
                     self.build, dict(self.given), dict(self.build_settings), self.base)


# --------------------------------------------------------------------------- checks

def check_settings(settings: Mapping[str, object], p: Parameters, applies: Mapping[str, str],
                   sources: Mapping[str, str], verb: str, why: str = "") -> None:
    """UsageError for a setting the verb cannot honour (applies: {setting: where it applies}
    of the verb; a setting not in it is refused with the reason) or a max_step the FMU would
    refuse (check_max_step: also a build's own, which a stiffer brake can put beyond its
    limit)."""
    for name, value in settings.items():
        where = sources.get(name, "--set")
        if name not in applies:
            raise UsageError(
                f"{where}: {name} does not apply to discbrake {verb}: "
                + (f"{why} (leave it out)" if why else
                   _NOT_APPLICABLE.get(name, "this verb runs no FMU from a start state")
                   + " (leave it out, or use a verb that runs the FMU: history, run, drag, stop)"))
        if name == "max_step":
            check_max_step(value, p, where)


def check_max_step(value: float, p: Parameters, where: str) -> None:
    """UsageError for a max_step [s] the FMU of brake p would refuse: below
    stepper.MIN_MAX_STEP or beyond the RK4 stability limit of this brake."""
    from discbrake7dof import stepper

    limit = stepper.rk4_step_limit(p)
    if not (stepper.MIN_MAX_STEP <= value <= limit):
        raise UsageError(
            f"{where}: max_step = {value:g} s is outside what the FMU accepts for this "
            f"brake: {stepper.MIN_MAX_STEP:g} s (below it RK4 is at rounding level) to "
            f"{limit:.3g} s (the RK4 stability limit of the tangential motion)")


_NOT_APPLICABLE = {
    "start_at_equilibrium": "it chooses the FMU's start state, and this verb linearizes at the "
                            "sliding equilibrium (eq. 9) or judges runs from rest by definition",
    "max_step": "it is the FMU's internal substep, and this verb runs no FMU",
}


def check_physics(p: Parameters, label: str, forces=None, speeds_rpm=None,
                  chosen: Sequence[str] = ()) -> None:
    """The brake as a whole checked by its physics (harness.analysis.plausibility), after the
    wide per-value ranges (harness.units.PLAUSIBLE_PARAMETERS); UsageError naming every
    implausible value and its likely slip, unless --allow-implausible. chosen: the parameters
    the user gave (a finding blames one of them before a paper's default)."""
    from harness import units

    from harness.analysis import plausibility

    for n in PARAMETER_NAMES:
        units.check_parameter(n, getattr(p, n), label)
    plausibility.check(p, label, forces=forces, speeds_rpm=speeds_rpm, chosen=chosen)


def operating_points(args, p: Parameters) -> tuple[list | None, list | None]:
    """(clamp forces [N], disc speeds [rpm]) the arguments name, for the physics check (None
    where the verb's defaults apply: the check then takes a typical envelope)."""
    from harness import units
    from harness.paper import ROLLING_RADIUS

    forces = speeds = None
    if getattr(args, "forces", None):
        forces = list(args.forces)
    elif getattr(args, "pressures", None):
        forces = [units.force_from_pressure(units.pa_from_mpa(v), p) for v in args.pressures]
    elif getattr(args, "force", None) is not None:
        forces = [args.force]
    elif getattr(args, "pressure", None) is not None:
        forces = [units.force_from_pressure(units.pa_from_mpa(args.pressure), p)]
    radius = getattr(args, "rolling_radius", ROLLING_RADIUS) or ROLLING_RADIUS
    if getattr(args, "speeds", None):
        speeds = list(args.speeds)
    elif getattr(args, "speeds_kmh", None):
        speeds = [units.rpm_from_kmh(v, radius) for v in args.speeds_kmh]
    elif getattr(args, "rpm", None) is not None:
        speeds = [args.rpm]
    elif getattr(args, "speed_kmh", None) is not None:
        speeds = [units.rpm_from_kmh(args.speed_kmh, radius)]
    return forces, speeds


# --------------------------------------------------------------------------- resolution

def _layer(base: Parameters, sources: dict, values: Mapping[str, float], source: str) -> Parameters:
    for n in values:
        sources[n] = source
    try:
        return base.with_values(**values).validated()
    except ValueError as exc:
        raise UsageError(f"{source}: {exc}") from None


def resolve_layers(base: Parameters, base_source: str, layers, build: Build | None = None,
                   base_sources: Mapping[str, str] | None = None,
                   build_settings: Mapping[str, object] | None = None,
                   applies: Mapping[str, str] | None = None) -> Brake:
    """A Brake from a base and [(source label, {name: value})] layers, later ones winning;
    build_settings: the base build's own settings that are not the FMU's defaults (those in
    applies, the settings the verb uses, start as settings of the brake; None: all)."""
    sources = dict(base_sources or {n: (PAPER_SOURCE if getattr(base, n) == getattr(PAPER, n)
                                        else base_source) for n in PARAMETER_NAMES})
    built = dict(build_settings or {})
    settings = {n: v for n, v in built.items() if applies is None or n in applies}
    setting_sources, all_given = {n: base_source for n in settings}, {}
    p = base
    for source, values in layers:
        physics, given = split_layer(values, source)
        p = _layer(p, sources, physics, source)
        settings.update(given)
        setting_sources.update({n: source for n in given})
        all_given.update(physics)
        all_given.update(given)
    return Brake(p, sources, settings, setting_sources, build, all_given, built,
                 base if build is not None else None)


def fmu_base(path: str | Path) -> tuple[Parameters, dict, Build]:
    """The brake a build carries in its start values, its settings that are not the FMU's
    defaults (discbrake7dof.interface.SETTINGS), and the build."""
    from harness.simulation.fmu import fmu_start_values

    p, settings = fmu_start_values(path)
    own = {n: v for n, v in settings.items() if v != interface.SETTINGS[n][2]}
    return p, own, Build.read(path)


def of_build(path: str | Path, applies: Mapping[str, str] | None = None) -> Brake:
    """The brake a build carries, as resolve gives it for --fmu PATH and nothing else (its
    settings all settings of the brake unless applies names those a use of it honours)."""
    base, built, build = fmu_base(path)
    return resolve_layers(base, f"FMU {Path(path).name}", [], build, build_settings=built,
                          applies=applies)


def resolve(args, verb: str | None = None) -> Brake:
    """The brake of a verb's arguments, resolved once (cached on args): the --fmu build's
    start values (else the paper's), a --covariance fit's values, --parameters, --set;
    checked as a whole (resolve's module docstring). UsageError on anything unusable."""
    cached = getattr(args, "_brake_object", None)
    if cached is not None:
        return cached
    from harness import options

    verb = verb or getattr(args, "verb", "") or ""
    build, built = None, {}
    base, base_label = PAPER, PAPER_SOURCE
    if getattr(args, "fmu", None):
        path = options.fmu_path(args, build=False)
        base, built, build = fmu_base(path)
        base_label = f"FMU {Path(path).name}"
    layers = []
    if getattr(args, "covariance", None):
        from harness.analysis import uncertainty as unc

        fitted, _, _ = unc.read_covariance(args.covariance)
        layers.append((f"fit {Path(args.covariance).name}", fitted))
    if getattr(args, "parameters", None):
        from harness.parameter_sets import read_ssv

        layers.append((str(args.parameters), read_ssv(Path(args.parameters))))
    given = {}
    for name, value in getattr(args, "overrides", None) or ():
        if name in given:  # as in an .ssv: which of the two was meant is not for us to guess
            raise UsageError(f"--set {name} is given twice ({given[name]} and {value}): give it once")
        given[name] = value
    if given:
        layers.append(("--set", given))
    applies = options.settings_apply(args)
    brake = resolve_layers(base, base_label, layers, build, build_settings=built, applies=applies)
    check_settings(brake.settings, brake.parameters, applies, brake.setting_sources, verb,
                   options.settings_refused_why(args))
    label = brake.origin() or (base_label if build is not None else "brake")
    forces, speeds = operating_points(args, brake.parameters)
    check_physics(brake.parameters, label, forces, speeds,
                  chosen=[n for n, s in brake.sources.items() if s != PAPER_SOURCE])
    try:
        args._brake_object = brake
    except AttributeError:  # not an argparse.Namespace
        pass
    return brake
