"""A brake of a user's own through the FMU: unequal linings and delta != 1 against the
independent scipy reference (the committed asym_delta1.4_* cases), and a slip in the FMU's
delta != 1 friction path rejected (issues 12 and 13)."""
from __future__ import annotations

import json
import zipfile
from pathlib import Path

import pytest

from harness.cli import main
from harness.validation import reference_set

CASES = ["asym_delta1.4_100rpm_300N", "asym_delta1.4_100rpm_500N"]


def _validate(fmu: Path, out: Path) -> tuple[int, dict]:
    rc = main(["validate", "--fmu", str(fmu), "--cases", *CASES, "--output-dir", str(out),
               "--no-progress"])
    return rc, json.loads((out / "validation.json").read_text())


def test_the_cases_are_a_brake_unlike_the_paper_s():
    for name in CASES:
        p = reference_set.CASES_BY_NAME[name].params()
        assert p.m1 != p.m2 and p.delta != 1.0 and p.mu_c != 0.2709


def _exponent_slip(fmu_path: Path, out: Path) -> Path:
    """The FMU with its Stribeck exponent 3 % off on the delta != 1 path (stepper.py)."""
    with zipfile.ZipFile(fmu_path) as zin, zipfile.ZipFile(out, "w", zipfile.ZIP_DEFLATED) as zout:
        for item in zin.infolist():
            data = zin.read(item.filename)
            if item.filename == "resources/discbrake7dof/stepper.py":
                text = data.decode()
                assert text.count("** dlt))") == 1
                data = text.replace("** dlt))", "** (dlt * 1.03)))").encode()
            zout.writestr(item, data)
    return out


def test_the_fmu_matches_the_reference_and_a_slip_of_its_delta_path_fails(fmu_path, tmp_path):
    rc, good = _validate(fmu_path, tmp_path / "good")
    assert rc == 0 and good["passed"] and good["n_checks"] == 72
    bad_fmu = _exponent_slip(fmu_path, tmp_path / "DiscBrake7DOF.fmu")
    rc, bad = _validate(bad_fmu, tmp_path / "bad")
    assert rc == 1
    failed = {(c["case"], c["signal"]) for c in bad["checks"] if not c["passed"]}
    assert ("asym_delta1.4_100rpm_500N", "a_y1") in failed
