"""Parameter sets as SSP 1.0 ParameterValues files (.ssv): read safely, write plainly.

A .ssv comes from other tools and other people, so ``read_ssv``:

* never resolves external entities or fetches anything (a file with a DOCTYPE or an
  ENTITY declaration is refused before it is parsed);
* refuses unknown parameter names and values outside a parameter's bounds, naming the
  parameter, and never applies a partial set (all or nothing: it returns the whole set
  or raises);
* converts a value whose ``unit`` attribute is a display unit the FMU declares
  (e.g. ``omega_s`` in rpm) to SI; refuses any other unit.
"""
from __future__ import annotations

import math
from pathlib import Path
from typing import Mapping
from xml.etree import ElementTree as ET

from discbrake7dof import interface, stepper
from discbrake7dof.physics import DEFAULT as PAPER

from harness.errors import UsageError

SSV_NS = "http://ssp-standard.org/SSP1/SystemStructureParameterValues"
SSC_NS = "http://ssp-standard.org/SSP1/SystemStructureCommon"


def unit_of(name: str) -> str | None:
    """SI unit of an FMU parameter or setting (None if the FMU has no such parameter)."""
    if name in interface.PARAMETERS:
        return interface.PARAMETERS[name][0]
    if name in interface.SETTINGS:
        return interface.SETTINGS[name][1] or "1"
    return None


def _factor(name: str, unit: str | None) -> float:
    si = unit_of(name)
    if unit in (None, "", si):
        return 1.0
    displays = interface.UNITS.get(si, ({}, {}))[1]
    if unit in displays:
        return 1.0 / displays[unit]
    raise UsageError(f"parameter {name}: unit {unit!r} is not {si} or one of its display units "
                     f"({', '.join(displays) or 'none'})")


def read_ssv(path: str | Path) -> dict:
    """{name: SI value} of every parameter in the .ssv (UsageError on anything unusable)."""
    from harness.operating_point import parameters_from, split_overrides

    path = Path(path)
    if not path.is_file():
        raise UsageError(f"--parameters {path}: no such file")
    raw = path.read_bytes()
    upper = raw.upper()  # the whole file: a prolog may hold kilobytes of comments first
    if b"<!DOCTYPE" in upper or b"<!ENTITY" in upper:
        raise UsageError(f"{path}: DOCTYPE/ENTITY declarations are not accepted in a parameter "
                         "set (nothing is resolved or fetched)")
    try:
        root = ET.fromstring(raw)
    except ET.ParseError as exc:
        raise UsageError(f"{path}: not well-formed XML ({exc})") from None
    if root.tag != f"{{{SSV_NS}}}ParameterSet":
        raise UsageError(f"{path}: not an SSP 1.0 ParameterSet (root element {root.tag!r})")
    values: dict = {}
    for par in root.iter(f"{{{SSV_NS}}}Parameter"):
        name = par.get("name", "").strip()
        if unit_of(name) is None:
            raise UsageError(f"{path}: unknown parameter {name!r} (the FMU's parameters: "
                             f"{', '.join(list(interface.PARAMETERS) + list(interface.SETTINGS))})")
        if name in values:
            raise UsageError(f"{path}: parameter {name} is given twice")
        real = par.find(f"{{{SSV_NS}}}Real")
        if real is None:
            real = par.find(f"{{{SSV_NS}}}Integer")
        boolean = par.find(f"{{{SSV_NS}}}Boolean")
        if boolean is not None and name in interface.SETTINGS \
                and interface.SETTINGS[name][0] == "Boolean":
            from harness.brake import parse_setting

            values[name] = parse_setting(name, boolean.get("value", ""), f"{path}: parameter")
        elif boolean is not None:
            raise UsageError(f"{path}: parameter {name} is a number, not a Boolean: give it as "
                             "ssv:Real")
        elif real is not None:
            try:
                v = float(real.get("value", ""))
            except ValueError:
                raise UsageError(f"{path}: parameter {name}: value {real.get('value')!r} is not "
                                 "a number") from None
            if not math.isfinite(v):
                raise UsageError(f"{path}: parameter {name}: value must be finite")
            if name in interface.SETTINGS and interface.SETTINGS[name][0] == "Boolean":
                from harness.brake import parse_setting

                if real.get("unit") not in (None, "", "1"):  # a Boolean has no unit to convert
                    raise UsageError(f"{path}: parameter {name} is a Boolean: it has no unit "
                                     f"(unit={real.get('unit')!r}); give it as ssv:Boolean")
                values[name] = parse_setting(name, v, f"{path}: parameter")
            else:
                values[name] = v * _factor(name, real.get("unit"))
        else:
            raise UsageError(f"{path}: parameter {name} has no ssv:Real value")
    if not values:
        raise UsageError(f"{path}: the parameter set is empty")
    physics, settings = split_overrides(values)
    try:
        parameters_from(physics, PAPER)  # each value checked (the base fills the rest)
    except UsageError as exc:
        raise UsageError(f"{path}: {exc} (no value of this set was applied)") from None
    if "max_step" in settings and not settings["max_step"] >= stepper.MIN_MAX_STEP:
        # its upper bound, the RK4 stability limit, is the whole brake's: checked where the
        # brake is resolved (harness.brake.check_max_step), not against the paper's here
        raise UsageError(f"{path}: parameter max_step must be at least {stepper.MIN_MAX_STEP:g} s")
    return values


def write_ssv(values: Mapping[str, float], path: str | Path, name: str = "DiscBrake7DOF",
              description: str = "") -> Path:
    """Write {parameter: SI value} as an SSP 1.0 ParameterValues file with SI units."""
    ET.register_namespace("ssv", SSV_NS)
    ET.register_namespace("ssc", SSC_NS)
    root = ET.Element(f"{{{SSV_NS}}}ParameterSet", {"version": "1.0", "name": name})
    if description:
        root.set("description", description)
    pars = ET.SubElement(root, f"{{{SSV_NS}}}Parameters")
    used = []
    for n, v in values.items():
        unit = unit_of(n)
        if unit is None:
            raise UsageError(f"unknown parameter {n!r}")
        p = ET.SubElement(pars, f"{{{SSV_NS}}}Parameter", {"name": n})
        if isinstance(v, bool):
            ET.SubElement(p, f"{{{SSV_NS}}}Boolean", {"value": "true" if v else "false"})
            continue
        attrs = {"value": repr(float(v))}
        if unit != "1":
            attrs["unit"] = unit
            used.append(unit)
        ET.SubElement(p, f"{{{SSV_NS}}}Real", attrs)
    if used:
        units_el = ET.SubElement(root, f"{{{SSV_NS}}}Units")
        for u in sorted(set(used)):
            exps = interface.UNITS[u][0]
            ue = ET.SubElement(units_el, f"{{{SSC_NS}}}Unit", {"name": u})
            ET.SubElement(ue, f"{{{SSC_NS}}}BaseUnit", {k: str(e) for k, e in exps.items()})
    ET.indent(root)
    path = Path(path)
    path.write_bytes(ET.tostring(root, xml_declaration=True, encoding="UTF-8") + b"\n")
    return path

