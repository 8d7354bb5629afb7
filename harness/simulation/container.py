"""FMU containers built with fmu-manipulation-toolbox's fmucontainer (one FMU holding FMUs).

* ``container_from_ssp``: the closed loop (harness.simulation.ssp) as one FMI 2.0 CS FMU; the
  toolbox reads the SSP's SystemStructure.ssd (connections and system outputs).
* ``brake_container``: the brake FMU alone in a container, its inputs and outputs
  exposed under the same names (for the importer agreement checks).

The container runs its embedded FMUs with a fixed internal step in "parallel"
(Jacobi) mode on one thread, the scheme of harness.simulation.cosim. Embedded pythonfmu FMUs
run inside the host's Python, so the container must be loaded by a host that has
Python (fmpy does); a C host needs libpython preloaded, as for the brake FMU.
Builds run in a private temporary folder (the toolbox writes next to its input).
"""
from __future__ import annotations

import json
import logging
import shutil
import tempfile
from pathlib import Path


def _quiet_toolbox():
    """Import check ('system' extra) and a short log: the toolbox warns about every
    unconnected output of the brake FMU."""
    from harness.errors import require

    require("fmu_manipulation_toolbox.assembly", "system", "an FMU container")
    logging.getLogger("fmu_manipulation_toolbox").setLevel(logging.ERROR)


def container_from_ssp(ssp_path: str | Path, output: str | Path, step: float = 1e-4) -> Path:
    """Build the closed-loop container FMU from the SSP archive; return its path."""
    _quiet_toolbox()
    from fmu_manipulation_toolbox.assembly import Assembly

    ssp_path, output = Path(ssp_path), Path(output)
    output.parent.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory(prefix="container_ssp_") as tmp:
        tmp = Path(tmp)
        shutil.copyfile(ssp_path, tmp / "system.ssp")
        assembly = Assembly("system.ssp", default_step_size=step, fmu_directory=tmp,
                            default_auto_link=False, default_auto_input=False,
                            default_auto_output=False)
        assembly.make_fmu()
        shutil.copyfile(tmp / "system.fmu", output)
    return output


def brake_container(brake_fmu: str | Path, output: str | Path, step: float = 1e-4) -> Path:
    """Build a container holding only the brake FMU (inputs/outputs exposed); return its path."""
    _quiet_toolbox()
    from fmu_manipulation_toolbox.assembly import Assembly

    brake_fmu, output = Path(brake_fmu), Path(output)
    output.parent.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory(prefix="container_brake_") as tmp:
        tmp = Path(tmp)
        shutil.copyfile(brake_fmu, tmp / "DiscBrake7DOF.fmu")
        (tmp / "brake.json").write_text(json.dumps({
            "name": "brake.fmu", "step_size": step, "mt": False, "sequential": False,
            "auto_input": True, "auto_output": True, "auto_link": False,
            "fmu": ["DiscBrake7DOF.fmu"]}))
        Assembly("brake.json", fmu_directory=tmp).make_fmu()
        shutil.copyfile(tmp / "brake.fmu", output)
    return output
