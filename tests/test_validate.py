"""The validate verb: the unperturbed FMU passes the whole reference set; perturbed models
(k2 +5 %, c2 -20 %, mu_c +5 %) are rejected; a perturbed *build* is judged as itself even in
a process that already validated another build; unusable input gives exit code 2."""
from __future__ import annotations

import json
import re
import zipfile
from pathlib import Path
from xml.etree import ElementTree as ET

import pytest

from harness.validation import reference_set as refset
from harness.cli import main
from harness.validation.validate import load_tolerances

PAPER = [c.name for c in refset.CASES[:3]]

#: the perturbations of issue 4 as parameter start values
PERTURBATIONS = {"k2 +5 %": ("k2", 7.5e5 * 1.05), "c2 -20 %": ("c2", 30.0 * 0.8),
                 "mu_c +5 %": ("mu_c", 0.27090 * 1.05)}


def _validate(tmp_path, *args) -> tuple[int, dict]:
    out = tmp_path / "val"
    rc = main(["validate", *map(str, args), "--output-dir", str(out)])
    summary = json.loads((out / "validation.json").read_text()) if (out / "validation.json").exists() else {}
    return rc, summary


def test_unperturbed_fmu_passes_full_set(fmu_path, tmp_path):
    rc, summary = _validate(tmp_path, fmu_path)
    assert rc == 0, [c for c in summary.get("checks", []) if not c["passed"]]
    assert summary["passed"] and summary["n_failed"] == 0
    assert sorted(summary["cases"]) == sorted(c.name for c in refset.CASES)
    # every case judged on every signal and metric family
    metrics = {c["metric"] for c in summary["checks"]}
    assert metrics == {"tube", "nrmse", "rms_final", "frequency", "growth_rate"}
    tol = load_tolerances()
    # the FMU sits far inside the tolerances (they are not tuned to just pass)
    worst = {}
    for c in summary["checks"]:
        if c["error"] is not None and c["metric"] != "tube":
            worst[c["metric"]] = max(worst.get(c["metric"], 0.0), c["error"])
    assert worst["nrmse"] < tol["nrmse"]["max"] / 5
    assert worst["rms_final"] < tol["rms_final"]["max_rel"] / 3
    assert worst["frequency"] < tol["frequency"]["max_rel"] / 50
    assert worst["growth_rate"] < tol["growth_rate"]["max_abs"] / 4
    # JUnit XML: one testsuite per case, no failures
    root = ET.parse(tmp_path / "val" / "junit.xml").getroot()
    assert root.get("failures") == "0"
    assert len(root.findall("testsuite")) == len(refset.CASES)
    assert int(root.get("tests")) == summary["n_checks"]


@pytest.mark.parametrize("label", list(PERTURBATIONS))
def test_perturbed_parameters_are_rejected(fmu_path, tmp_path, label):
    name, value = PERTURBATIONS[label]
    rc, summary = _validate(tmp_path, fmu_path, "--cases", *PAPER, "--set", f"{name}={value!r}")
    assert rc == 1, f"{label} passed validation"
    assert summary["overrides"] == {name: value}
    failed = [c for c in summary["checks"] if not c["passed"]]
    # rejected on each of the paper's cases, and by a clear margin (not at the edge)
    assert {c["case"] for c in failed} == set(PAPER)
    for case in PAPER:
        ratio = max(c["error"] / c["tolerance"] for c in failed
                    if c["case"] == case and c["error"] is not None)
        assert ratio > 5, (label, case, ratio)
    root = ET.parse(tmp_path / "val" / "junit.xml").getroot()
    assert int(root.get("failures")) == len(failed)


def _perturbed_build(fmu_path: Path, out: Path, name: str, value: float) -> Path:
    """A copy of the FMU whose default for `name` is changed in the model code itself."""
    with zipfile.ZipFile(fmu_path) as zin, zipfile.ZipFile(out, "w", zipfile.ZIP_DEFLATED) as zout:
        for item in zin.infolist():
            data = zin.read(item.filename)
            if item.filename == "resources/discbrake7dof/physics.py":
                text, n = re.subn(rf"^(    {name}: float = ).*$", rf"\g<1>{value!r}",
                                  data.decode(), flags=re.M)
                assert n == 1
                data = text.encode()
            elif item.filename == "modelDescription.xml":
                text, n = re.subn(rf'(name="{name}".*?<Real start=")[^"]*', rf"\g<1>{value!r}",
                                  data.decode(), count=1, flags=re.S)
                assert n == 1
                data = text.encode()
            zout.writestr(item, data)
    return out


def test_perturbed_build_is_judged_as_itself(fmu_path, tmp_path):
    """Same model identifier, different code: validate runs each build in fresh processes, so
    validating the good build first cannot make the perturbed build pass."""
    case = ["--cases", "paper_150rpm_1000N"]
    bad = _perturbed_build(fmu_path, tmp_path / "DiscBrake7DOF.fmu", "k2", 7.5e5 * 1.05)
    rc_good, _ = _validate(tmp_path / "good", fmu_path, *case)
    rc_bad, summary = _validate(tmp_path / "bad", bad, *case)
    assert rc_good == 0
    assert rc_bad == 1
    assert summary["overrides"] == {}


def test_a_run_that_fails_fails_its_case(fmu_path, tmp_path):
    """An FMU that refuses a case fails validation (exit 1) with the FMU's reason."""
    rc, summary = _validate(tmp_path, fmu_path, "--cases", "paper_150rpm_500N", "--set", "m1=-1")
    assert rc == 1
    (check,) = summary["checks"]
    assert check["metric"] == "run" and not check["passed"]
    assert "m1 must be > 0" in check["note"]


def _rename_variable(fmu_path: Path, out: Path, old: str, new: str) -> Path:
    with zipfile.ZipFile(fmu_path) as zin, zipfile.ZipFile(out, "w") as zout:
        for item in zin.infolist():
            data = zin.read(item.filename)
            if item.filename == "modelDescription.xml":
                data = data.replace(f'name="{old}"'.encode(), f'name="{new}"'.encode())
            zout.writestr(item, data)
    return out


def test_unusable_input_exits_2(fmu_path, tmp_path, capsys):
    not_zip = tmp_path / "text.fmu"
    not_zip.write_text("not an FMU")
    empty_zip = tmp_path / "empty.fmu"
    with zipfile.ZipFile(empty_zip, "w") as z:
        z.writestr("hello.txt", "no modelDescription")
    renamed = _rename_variable(fmu_path, tmp_path / "renamed.fmu", "a_y1", "acc_y1")
    cases = [
        ([str(tmp_path / "missing.fmu")], "no FMU at"),
        ([str(not_zip)], "not an FMU"),
        ([str(empty_zip)], "not a usable FMU"),
        ([str(renamed)], "a_y1"),
        ([str(fmu_path), "--cases", "no_such_case"], "unknown case"),
        ([str(fmu_path), "--set", "k2"], "NAME=VALUE"),
        ([str(fmu_path), "--set", "k2=abc"], "not a number"),
        ([str(fmu_path), "--set", "no_such_parameter=1"], "no_such_parameter"),
        ([str(fmu_path), "--reference-dir", str(tmp_path / "nowhere")], "no reference set"),
    ]
    for args, message in cases:
        rc = main(["validate", *args, "--output-dir", str(tmp_path / "v")])
        err = capsys.readouterr().err
        assert rc == 2, (args, err)
        assert message in err, (args, err)
