"""The committed reference set: layout, reproducibility and convergence of the integrator."""
from __future__ import annotations

import json
import subprocess

import numpy as np
import pytest
from fmpy.util import read_csv

from harness.analysis import metrics
from harness.validation import reference_set as refset
from harness.cli import main
from harness.paths import REFERENCE_DIR, REPO
from harness.validation.validate import load_tolerances, signal_metrics
from discbrake7dof.physics import DEFAULT  # the paper's brake, passed explicitly


@pytest.mark.parametrize("case", refset.CASES, ids=lambda c: c.name)
def test_committed_case_layout(case):
    folder = REFERENCE_DIR / case.name
    ref_csv = folder / refset.REF_CSV
    assert ref_csv.stat().st_size < 1_000_000
    header = ref_csv.read_text().splitlines()[0]
    assert header.split(",")[0] == '"time"'
    ref = read_csv(ref_csv)
    assert ref.dtype.names == ("time", *refset.SIGNALS) and len(ref.dtype.names) <= 11
    assert ref["time"][0] == 0.0 and ref["time"][-1] == pytest.approx(case.stop_time)
    assert np.all(np.isfinite(ref.view((float, len(ref.dtype.names)))))
    opt = refset.read_opt(folder / refset.OPT)
    assert set(opt) == {"StartTime", "StopTime", "StepSize", "RelTol"}
    assert opt["StopTime"] == case.stop_time and opt["StepSize"] == case.step_size
    # the CSV samples fall on the FMU's communication grid
    ratio = case.csv_interval / case.step_size
    assert abs(ratio - round(ratio)) < 1e-9
    has_inputs = (folder / refset.IN_CSV).exists()
    assert has_inputs == (case.breakpoints is not None)
    if has_inputs:
        inp = read_csv(folder / refset.IN_CSV)
        assert inp.dtype.names == ("time", "brake_pressure", "disc_speed")
        assert [tuple(r) for r in inp] == [tuple(map(float, b)) for b in case.breakpoints]
    record = json.loads((folder / refset.CASE_JSON).read_text())
    assert record["start_values"] == case.start_values()
    assert record["parameters"] == dict(case.parameters)
    readme = (folder / "README.md").read_text()
    assert case.name in readme and "solve_ivp" in readme


def test_reference_set_is_committed_and_small():
    files = subprocess.run(["git", "ls-files", "artifacts/reference"], cwd=REPO,
                           capture_output=True, text=True).stdout.split()
    if not files:
        pytest.skip("not a git checkout")
    for case in refset.CASES:
        for name in (refset.REF_CSV, refset.OPT, refset.CASE_JSON, "README.md"):
            assert f"artifacts/reference/{case.name}/{name}" in files
    total = sum((REPO / f).stat().st_size for f in files)
    assert total < 4_000_000


def test_required_cases_present():
    kinds = {c.name: c for c in refset.CASES}
    assert {"paper_150rpm_500N", "paper_150rpm_1000N", "paper_15rpm_500N"} <= set(kinds)
    ramp = kinds["ramp_83rpm_1to3MPa"].breakpoints
    assert ramp[0][1] < ramp[-1][1] and ramp[0][2] == ramp[-1][2]  # pressure ramp, constant speed
    stop = kinds["decel_stop_2MPa"].breakpoints
    assert stop[0][1] == stop[-1][1] == 2e6
    assert stop[0][2] == pytest.approx(420 * 2 * np.pi / 60) and stop[-1][2] == 0.0
    assert any(c.parameters for c in refset.CASES)
    # the ramp crosses the stability boundary: stable at its start, unstable at its end
    from harness.analysis.linear import spectrum

    F0, F1 = (b[1] * DEFAULT.A_piston for b in (ramp[0], ramp[-1]))
    rpm = ramp[0][2] * 60 / (2 * np.pi)
    assert spectrum(F0, rpm, DEFAULT).n_unstable == 0 and spectrum(F1, rpm, DEFAULT).n_unstable > 0


def test_regenerating_reproduces_committed_files(tmp_path):
    """`discbrake reference` for a decaying and an input-varying case gives the committed traces."""
    names = ["paper_150rpm_500N", "decel_stop_2MPa"]
    assert main(["reference", "--cases", *names, "--output-dir", str(tmp_path)]) == 0
    for name in names:
        new, old = tmp_path / name, REFERENCE_DIR / name
        for f in (refset.OPT, refset.CASE_JSON, "README.md", refset.IN_CSV):
            if (old / f).exists() or (new / f).exists():
                assert (new / f).read_text() == (old / f).read_text(), (name, f)
        a, b = read_csv(new / refset.REF_CSV), read_csv(old / refset.REF_CSV)
        assert a.dtype.names == b.dtype.names and a.size == b.size
        for s in refset.SIGNALS:
            scale = np.max(np.abs(b[s]))
            assert np.max(np.abs(a[s] - b[s])) <= 1e-7 * scale, (name, s)


@pytest.mark.parametrize("name", ["paper_150rpm_1000N", "decel_stop_2MPa"])
def test_reference_integration_is_converged(name):
    """rtol 1e-8 and the committed rtol 1e-10 agree far inside the validation tolerances
    (a stick-slip limit cycle, and a case with time-varying inputs)."""
    case = refset.CASES_BY_NAME[name]
    loose = refset.solve_case(case, rtol=1e-8)
    ref = read_csv(REFERENCE_DIR / name / refset.REF_CSV)
    tol = load_tolerances()
    t = ref["time"]
    windows = {"final": case.final_window, "growth": list(case.growth_window)}
    for s in ("a_y1", "a_yc", "y1", "v_y1"):
        early = t <= case.early_window[1]
        e = metrics.normalized_rms_error(loose[s][early], ref[s][early])
        assert e < tol["nrmse"]["max"] / 30, (s, e)
        m_a = signal_metrics(t, loose[s], windows, case.stop_time)
        m_b = signal_metrics(t, ref[s], windows, case.stop_time)
        assert metrics.relative_difference(m_a["rms_final"], m_b["rms_final"]) < \
            tol["rms_final"]["max_rel"] / 30, s
        assert metrics.relative_difference(m_a["frequency"], m_b["frequency"]) < \
            tol["frequency"]["max_rel"] / 30, s
        assert abs(m_a["growth_rate"] - m_b["growth_rate"]) < tol["growth_rate"]["max_abs"] / 30, s


def test_reference_cli_rejects_bad_input(tmp_path, capsys):
    assert main(["reference", "--cases", "nope", "--output-dir", str(tmp_path)]) == 2
    assert "unknown case" in capsys.readouterr().err
    assert main(["reference", "--rtol", "0.5", "--output-dir", str(tmp_path)]) == 2
    assert main(["reference", "--list"]) == 0


def _fake_solve(case, rtol=refset.REF_RTOL, output_interval=None):
    """A stand-in for the scipy solve (milliseconds): a trace of zeros on the case's grid."""
    t = np.arange(0.0, 0.011, 1e-3)
    return {"time": t, **{s: np.zeros_like(t) for s in refset.SIGNALS}}


def _snapshot(root):
    return {p.relative_to(root): p.read_bytes() for p in sorted(root.rglob("*")) if p.is_file()}


@pytest.fixture
def set_copy(tmp_path, monkeypatch):
    """A copy of the committed set as the folder `discbrake reference` writes by default."""
    import shutil

    from harness.commands import reference

    root = tmp_path / "checkout" / "reference"
    shutil.copytree(REFERENCE_DIR, root)
    monkeypatch.setattr(reference, "reference_output_dir", lambda: root)
    monkeypatch.setattr(refset, "solve_case", _fake_solve)
    return root


def test_interrupted_reference_leaves_the_set_untouched(set_copy, monkeypatch, capsys):
    """Ctrl-C after one case was computed: the set is all old (the computed case was staged
    beside it, not written into it), and nothing of the run is left beside it."""
    before = _snapshot(set_copy)
    real = refset.write_case
    done = []

    def write_then_interrupt(case, root=None, rtol=refset.REF_RTOL):
        if done:
            raise KeyboardInterrupt
        done.append(case.name)
        return real(case, root, rtol)

    monkeypatch.setattr(refset, "write_case", write_then_interrupt)
    assert main(["reference", "--cases", "paper_150rpm_500N", "paper_15rpm_500N"]) == 130
    assert done == ["paper_150rpm_500N"]
    assert _snapshot(set_copy) == before
    assert sorted(p.name for p in set_copy.parent.iterdir()) == ["reference"]


def test_reference_replaces_the_named_cases_only_when_all_are_computed(set_copy, capsys):
    before = _snapshot(set_copy)
    names = ["paper_150rpm_500N", "decel_stop_2MPa"]
    assert main(["reference", "--cases", *names]) == 0
    after = _snapshot(set_copy)
    changed = {p.parts[0] for p in set(before) | set(after) if before.get(p) != after.get(p)}
    assert changed == set(names)  # the other cases as they were
    for n in names:  # the new traces (the stand-in's zeros), whole folders
        assert read_csv(set_copy / n / refset.REF_CSV)["a_y1"].max() == 0.0
        assert {p.name for p in (set_copy / n).iterdir()} == {p.name for p in (REFERENCE_DIR / n).iterdir()}
    assert sorted(p.name for p in set_copy.parent.iterdir()) == ["reference"]  # no stage left
    assert not (set_copy / ".discbrake-result.json").exists()
    out = capsys.readouterr().out
    assert f"-> {set_copy / names[0]} " in out and ".partial-" not in out
    assert out.startswith("brake: each case's own, the paper's with the case's parameters")


def test_reference_output_dir_names_the_final_folder_and_the_real_module(tmp_path, monkeypatch,
                                                                          capsys):
    monkeypatch.setattr(refset, "solve_case", _fake_solve)
    out = tmp_path / "ref1"
    assert main(["reference", "--cases", "paper_150rpm_500N", "--output-dir", str(out)]) == 0
    printed = capsys.readouterr().out
    assert f"-> {out.absolute() / 'paper_150rpm_500N'} " in printed and ".partial-" not in printed
    readme = (out / "paper_150rpm_500N" / "README.md").read_text()
    import re

    module = re.search(r"computed by `([^`]+)`", readme).group(1)
    from harness.paths import PACKAGE

    assert (PACKAGE.parent / module).is_file(), module


def test_reference_refuses_a_case_given_twice(tmp_path, capsys):
    out = tmp_path / "ref"
    assert main(["reference", "--cases", "paper_150rpm_500N", "paper_150rpm_500N",
                 "--output-dir", str(out)]) == 2
    assert "--cases paper_150rpm_500N given twice" in capsys.readouterr().err
    assert not out.exists()
