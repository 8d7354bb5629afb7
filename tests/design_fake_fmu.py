"""A brake FMU's modelDescription in a zip, without binaries: what the FMU-free design tests
(tests/test_design_*.py) give the code that only reads a build (its brake, kind, version,
GUID). Nothing in it can be run."""
from __future__ import annotations

import zipfile
from pathlib import Path

from discbrake7dof.physics import DEFAULT


def _xml(starts: dict, tool: str, version: str, guid: str) -> str:
    rows, vr = [], 0
    for name, value in starts.items():
        vr += 1
        if isinstance(value, bool):
            rows.append(f'<ScalarVariable name="{name}" valueReference="{vr}" causality="parameter" '
                        f'variability="fixed"><Boolean start="{str(value).lower()}"/></ScalarVariable>')
        else:
            rows.append(f'<ScalarVariable name="{name}" valueReference="{vr}" causality="parameter" '
                        f'variability="fixed"><Real start="{value!r}"/></ScalarVariable>')
    vr += 1
    rows.append(f'<ScalarVariable name="disc_speed" valueReference="{vr}" causality="input" '
                f'variability="continuous"><Real start="0.0"/></ScalarVariable>')
    rows.append(f'<ScalarVariable name="a_y1" valueReference="{vr + 1}" causality="output" '
                f'variability="continuous"><Real/></ScalarVariable>')
    return (f'<?xml version="1.0" encoding="UTF-8"?>\n<fmiModelDescription fmiVersion="{version}" '
            f'modelName="DiscBrake7DOF" guid="{guid}" generationTool="{tool}">'
            '<CoSimulation modelIdentifier="DiscBrake7DOF"/><ModelVariables>' + "".join(rows) +
            f'</ModelVariables><ModelStructure><Outputs><Unknown index="{len(rows)}"/></Outputs>'
            '</ModelStructure></fmiModelDescription>')


def fake_fmu(path: Path, changes: dict | None = None, tool: str = "pythonfmu 0.7.0",
             pythonfmu: bool = True, guid: str = "{1234}", baked: str | None = None,
             settings: dict | None = None) -> Path:
    """A zip with the modelDescription of a brake FMU whose parameters start at the paper's
    brake with `changes`, plus the settings (max_step, start_at_equilibrium)."""
    from dataclasses import fields

    starts = {f.name: float(getattr(DEFAULT, f.name)) for f in fields(DEFAULT)}
    starts.update(changes or {})
    starts.update(settings if settings is not None else {"max_step": 1e-4,
                                                         "start_at_equilibrium": False})
    with zipfile.ZipFile(path, "w") as z:
        z.writestr("modelDescription.xml", _xml(starts, tool, "2.0", guid))
        if pythonfmu:
            z.writestr("resources/DiscBrake7DOF.py", "# the slave")
        if baked is not None:
            from harness.building.description import BAKED
            import json

            z.writestr(BAKED, json.dumps({"source": baked}))
    return path
