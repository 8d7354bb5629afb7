"""The validate verb: the unperturbed FMU passes the whole reference set; perturbed models
(k2 +5 %, c2 -20 %, mu_c +5 %) are rejected; a perturbed *build* is judged as itself even in
a process that already validated another build; unusable input gives exit code 2."""
from __future__ import annotations

import json
import re
import zipfile
from pathlib import Path
from xml.etree import ElementTree as ET

import numpy as np
import pytest

from harness.validation import reference_set as refset
from harness.cli import main
from harness.paths import REFERENCE_DIR
from harness.validation import validate as V
from harness.validation.validate import load_tolerances

PAPER = [c.name for c in refset.CASES[:3]]

#: the perturbations of issue 4 as parameter start values
PERTURBATIONS = {"k2 +5 %": ("k2", 7.5e5 * 1.05), "c2 -20 %": ("c2", 30.0 * 0.8),
                 "mu_c +5 %": ("mu_c", 0.27090 * 1.05)}


def _validate(tmp_path, *args) -> tuple[int, dict]:
    tmp_path.mkdir(parents=True, exist_ok=True)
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


def test_a_run_that_fails_fails_its_case(fmu_path):
    """An FMU that refuses a case fails that case (not the run) with the FMU's reason.

    (The command line refuses m1 = -1 before anything runs, exit 2; the library passes
    it on to the FMU.)"""
    report = V.validate(fmu_path, cases=["paper_150rpm_500N", "paper_150rpm_1000N"],
                        overrides={"m1": -1.0}, workers=1)
    assert not report.passed
    runs = [c for c in report.checks if c.metric == "run"]
    assert {c.case for c in runs} == {"paper_150rpm_500N", "paper_150rpm_1000N"}
    assert all(not c.passed and "m1 must be > 0" in c.note for c in runs)


def _crashing_build(fmu_path: Path, out: Path, max_speed: float) -> Path:
    """A copy of the FMU whose process dies (SIGKILL) in its first step when disc_speed < max_speed."""
    crash = f"""

import os as _os, signal as _signal
_do_step = DiscBrake7DOF.do_step
def _do_step_or_die(self, current_time, step_size):
    speed = [v.getter() for v in self.vars.values() if v.name == "disc_speed"][0]
    if speed < {max_speed!r}:
        _os.kill(_os.getpid(), _signal.SIGKILL)
    return _do_step(self, current_time, step_size)
DiscBrake7DOF.do_step = _do_step_or_die
"""
    with zipfile.ZipFile(fmu_path) as zin, zipfile.ZipFile(out, "w", zipfile.ZIP_DEFLATED) as zout:
        for item in zin.infolist():
            data = zin.read(item.filename)
            if item.filename == "resources/DiscBrake7DOF.py":
                data = data + crash.encode()
            zout.writestr(item, data)
    return out


def test_a_crashed_worker_fails_its_cases_not_the_run(fmu_path, tmp_path):
    """A build that kills its worker process on the 15 rpm case: that case fails with the
    reason, the other cases are judged (and pass), the run ends with a verdict."""
    bad = _crashing_build(fmu_path, tmp_path / "DiscBrake7DOF.fmu", max_speed=2.0)  # 15 rpm
    cases = ["paper_15rpm_500N", "paper_150rpm_500N", "paper_150rpm_1000N"]
    rc, summary = _validate(tmp_path, bad, "--cases", *cases, "--workers", "2")
    assert rc == 1
    failed = [c for c in summary["checks"] if not c["passed"]]
    assert [(c["case"], c["metric"]) for c in failed] == [("paper_15rpm_500N", "run")]
    assert "worker process died (killed by SIGKILL)" in failed[0]["note"]
    judged = {c["case"] for c in summary["checks"] if c["metric"] == "nrmse"}
    assert judged == {"paper_150rpm_500N", "paper_150rpm_1000N"}


def _junit_failures(path: Path) -> tuple[set, set]:
    """(testcases with a <failure> child, all testcases) as (case, 'signal.metric') pairs."""
    root = ET.parse(path).getroot()
    failing, every = set(), set()
    for tc in root.iter("testcase"):
        key = (tc.get("classname").removeprefix("validate."), tc.get("name"))
        assert key not in every, f"duplicate testcase {key}"
        every.add(key)
        if tc.find("failure") is not None:
            failing.add(key)
    return failing, every


def _check_keys(checks, passed: bool) -> set:
    return {(c["case"], f'{c["signal"]}.{c["metric"]}') for c in checks if c["passed"] == passed}


def test_junit_failures_sit_on_the_failed_checks(fmu_path, tmp_path):
    """Issue 13: each <failure> is on a check that failed, every failed check has one, and a
    passing check has none (a run of the k2 +5 % model fails some checks and passes others)."""
    rc, summary = _validate(tmp_path, fmu_path, "--cases", "paper_150rpm_1000N",
                            "--set", f"k2={7.5e5 * 1.05!r}")
    assert rc == 1
    failed, passed = _check_keys(summary["checks"], False), _check_keys(summary["checks"], True)
    assert failed and passed  # both kinds present, so a swap or an "all fail" is caught
    failing, every = _junit_failures(tmp_path / "val" / "junit.xml")
    assert every == failed | passed
    assert failing == failed
    root = ET.parse(tmp_path / "val" / "junit.xml").getroot()
    assert int(root.get("failures")) == len(failed)
    for suite in root.findall("testsuite"):
        assert int(suite.get("failures")) == sum(tc.find("failure") is not None
                                                 for tc in suite.iter("testcase"))


def test_died_out_check_reads_the_result():
    """Issue 13: where the reference has died out, a result that keeps ringing must fail.

    The reference itself passes as the result; the same with a sustained oscillation added
    to a_x1 (which dies out in the reference) over the final window fails exactly there."""
    case = refset.load_case(REFERENCE_DIR / "paper_15rpm_500N")
    tol = load_tolerances()
    ref = case.reference
    run = {n: np.asarray(ref[n], dtype=float) for n in ref.dtype.names}
    died = [c for c in V.judge_case(case, run, tol) if c.signal == "a_x1" and c.metric == "rms_final"]
    assert len(died) == 1 and died[0].error is None and died[0].passed  # the "died out" check
    t = run["time"]
    late = t >= case.record["stop_time"] - case.record["windows"]["final"]
    peak = float(np.max(np.abs(run["a_x1"])))
    ringing = dict(run)
    ringing["a_x1"] = run["a_x1"] + np.where(late, 0.05 * peak * np.sin(2 * np.pi * 300 * t), 0.0)
    checks = V.judge_case(case, ringing, tol)
    (rms,) = [c for c in checks if c.signal == "a_x1" and c.metric == "rms_final"]
    assert not rms.passed and rms.result > rms.tolerance
    assert all(c.passed for c in checks if c.signal != "a_x1")


def test_stale_verdict_is_removed_by_an_unusable_run(fmu_path, tmp_path, capsys):
    """A passing junit.xml of a first run must not survive a second run that gives no verdict."""
    rc, _ = _validate(tmp_path, fmu_path, "--cases", "paper_150rpm_500N")
    assert rc == 0 and (tmp_path / "val" / "junit.xml").is_file()
    rc, _ = _validate(tmp_path, fmu_path, "--cases", "paper_150rpm_500N",
                      "--set", "no_such_parameter=1")
    assert rc == 2
    assert "no_such_parameter" in capsys.readouterr().err
    assert sorted(p.name for p in (tmp_path / "val").iterdir()) == []


@pytest.mark.parametrize("bad", [["--set", "k2"], ["--workers", "0"], ["--no-such-option"]])
def test_stale_verdict_is_removed_by_a_usage_error_too(fmu_path, tmp_path, capsys, bad):
    """Errors argparse catches (before the verb runs) remove the old verdict all the same."""
    rc, _ = _validate(tmp_path, fmu_path, "--cases", "paper_150rpm_500N")
    assert rc == 0 and (tmp_path / "val" / "junit.xml").is_file()
    rc, _ = _validate(tmp_path, fmu_path, "--cases", "paper_150rpm_500N", *bad)
    assert rc == 2
    assert not (tmp_path / "val" / "junit.xml").exists()
    assert not (tmp_path / "val" / "validation.json").exists()


def test_verdict_files_are_written_atomically(tmp_path, monkeypatch):
    """A write that fails half-way keeps the old file whole and leaves no temporary file."""
    from harness.presentation import results

    target = tmp_path / "junit.xml"
    results.write_text_atomic(target, "old")
    assert target.read_text() == "old"

    def broken_replace(src, dst):
        raise OSError("disk full")

    monkeypatch.setattr(results.os, "replace", broken_replace)
    with pytest.raises(OSError):
        results.write_text_atomic(target, "new")
    assert target.read_text() == "old"
    assert [p.name for p in tmp_path.iterdir()] == ["junit.xml"]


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
        ([str(tmp_path / "missing.fmu")], "does not exist"),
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


def test_a_build_of_another_brake_fails_and_says_its_brake_differs(fmu_path, tmp_path, capsys):
    """A build with a non-paper brake baked in fails against the paper-brake traces (exit 1,
    the checks kept), and the console, validation.json and junit.xml name the parameters in
    which its brake differs from the references' (a case's own parameters are the
    reference's: asym_delta1.4 sets m1 and mu_c itself, so only k1 differs there)."""
    mine = _perturbed_build(fmu_path, tmp_path / "mine.fmu", "k1", 2.0e5)
    mine = _perturbed_build(mine, tmp_path / "DiscBrake7DOF.fmu", "m1", 0.5)
    cases = ["paper_150rpm_1000N", "asym_delta1.4_100rpm_300N"]
    rc, summary = _validate(tmp_path, mine, "--cases", *cases)
    assert rc == 1 and summary["n_failed"] > 0
    out = " ".join(capsys.readouterr().out.split())
    assert "the FMU's brake differs from the brake the reference traces were made for" in out
    assert "m1 = 0.5 kg (reference 0.35 kg)" in out and "k1 = 200000 N/m (reference 150000 N/m)" in out
    assert summary["brake_differences"] == {
        "paper_150rpm_1000N": {"m1": {"value": 0.5, "reference": 0.35},
                               "k1": {"value": 2.0e5, "reference": 1.5e5}},
        "asym_delta1.4_100rpm_300N": {"k1": {"value": 2.0e5, "reference": 1.5e5}}}
    assert "m1 = 0.5 kg" in summary["brake_note"]
    root = ET.parse(tmp_path / "val" / "junit.xml").getroot()
    props = {s.get("name"): {p.get("name"): p.get("value") for p in s.iter("property")}
             for s in root.findall("testsuite")}
    assert "m1 = 0.5 kg (reference 0.35 kg)" in props["paper_150rpm_1000N"]["brake_differs"]
    assert "m1" not in props["asym_delta1.4_100rpm_300N"]["brake_differs"]


def test_one_brake_runs_the_same_numbers_baked_as_an_ssv_or_as_set(fmu_path, tmp_path, capsys):
    """The brake of a case is one rule on every route: the user's brake with the case's own
    parameters over it. A brake baked into the build, the same values in an .ssv and as --set
    run the same numbers (found: 471, 504 and 203 m/s2 final-window RMS for one brake on the
    three routes: the case's k2 replaced the baked one, the .ssv's replaced the case's); the
    case's k2 that replaced the brake's is named."""
    baked = _perturbed_build(fmu_path, tmp_path / "k2.fmu", "k2", 1.0e6)
    baked = _perturbed_build(baked, tmp_path / "mine.fmu", "m1", 0.5)
    ssv = tmp_path / "mine.ssv"
    assert main(["brake", "--set", "k2=1e6", "--set", "m1=0.5", "--output-dir",
                 str(tmp_path / "b")]) == 0
    (tmp_path / "b" / "brake.ssv").replace(ssv)
    case = ["--cases", "params_k2_mu_c_100rpm_800N"]
    routes = {"baked": [baked], "ssv": [fmu_path, "--parameters", ssv],
              "set": [fmu_path, "--set", "k2=1e6", "--set", "m1=0.5"]}
    seen = {}
    for name, args in routes.items():
        rc, summary = _validate(tmp_path / name, *args, *case)
        assert rc == 1, name                  # m1 = 0.5 kg is not the references' brake
        seen[name] = [(c["signal"], c["metric"], c["result"]) for c in summary["checks"]]
        assert summary["case_parameters_over_the_brake"] == {
            "params_k2_mu_c_100rpm_800N": {"k2": {"case": 6.0e5, "brake": 1.0e6}}}, name
        assert summary["brake_differences"] == {
            "params_k2_mu_c_100rpm_800N": {"m1": {"value": 0.5, "reference": 0.35}}}, name
        assert "params_k2_mu_c_100rpm_800N sets k2 = 600000 N/m (the brake's 1e+06 N/m)" \
            in " ".join(capsys.readouterr().out.split()), name
    assert seen["baked"] == seen["ssv"] == seen["set"]


def test_the_paper_s_build_says_nothing_of_another_brake(fmu_path, tmp_path, capsys):
    rc, summary = _validate(tmp_path, fmu_path, "--cases", "paper_150rpm_1000N",
                            "asym_delta1.4_100rpm_300N")
    assert rc == 0 and summary["brake_differences"] == {} and summary["brake_note"] == ""
    assert "differs from the brake the reference" not in capsys.readouterr().out
    assert not [p for p in ET.parse(tmp_path / "val" / "junit.xml").getroot().iter("property")
                if p.get("name") == "brake_differs"]
