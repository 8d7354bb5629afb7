"""cross-check of a baked build (issue 23, s.1 and s.4): the ReadMe describes the case that
was run, on the build's own brake, measured from the run; two builds of different brakes are
not cross-checked as one model; an FMI 3.0 build goes under fmus/3.0 and is checked there."""
from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from harness.cli import main

REPO = Path(__file__).resolve().parents[1]
#: the issue's brake (heavier linings, stiffer, more friction, a larger piston)
OWN = {"m1": 0.5, "m2": 0.45, "mc": 4.8, "k2": 9.1e5, "c6": 60.0, "mu_c": 0.38,
       "delta_mu": 0.08, "A_piston": 4e-4, "R_E": 0.125}
CASE = "paper_150rpm_1000N"


def _native(*flags, output: Path) -> Path:
    from harness.building import native_build

    if native_build.unavailable_reason():
        pytest.skip(native_build.unavailable_reason())
    proc = subprocess.run([sys.executable, str(REPO / "build_fmu.py"), "--native", *map(str, flags),
                           "--output", str(output)], capture_output=True, text=True, cwd=REPO)
    assert proc.returncode == 0, proc.stderr
    return output


@pytest.fixture(scope="module")
def own_ssv(tmp_path_factory) -> Path:
    from harness.parameter_sets import write_ssv

    return write_ssv(OWN, tmp_path_factory.mktemp("ssv") / "mine.ssv")


@pytest.fixture(scope="module")
def own_fmu(own_ssv, tmp_path_factory) -> Path:
    from harness.building.pythonfmu import build_fmu

    return build_fmu(tmp_path_factory.mktemp("own") / "Own.fmu", parameter_set=own_ssv)


@pytest.fixture(scope="module")
def twin(tmp_path_factory) -> Path:
    return _native(output=tmp_path_factory.mktemp("twin") / "DiscBrake7DOF-native.fmu")


def _folder(out: Path, tool: str, version: str = "2.0") -> Path:
    import discbrake7dof

    platform = {"2.0": "linux64", "3.0": "x86_64-linux"}[version]
    return out / "fmus" / version / "cs" / platform / tool / discbrake7dof.__version__ / "DiscBrake7DOF"


def _decays(csv: Path) -> bool:
    """From the written results alone: does a_y1's RMS fall from [0.5, 1] s to the last 0.5 s?"""
    from fmpy.util import read_csv

    r = read_csv(str(csv))
    t, a = r["time"], r["a_y1"]

    def rms(lo, hi):
        m = (t >= lo) & (t < hi)
        return float(np.sqrt(np.mean(a[m] ** 2)))
    return rms(t[-1] - 0.5, t[-1] + 1) < 0.5 * rms(0.5, 1.0)


def test_the_readme_of_a_baked_build_describes_its_own_brake_and_run(own_fmu, tmp_path, capsys):
    """The issue's brake at the case's pressure: F = 2.778 MPa * 4e-4 m2 = 1111 N, and the run
    decays; the ReadMe says so (not the case's "F = 1000 N ... limit cycle near 78 Hz") and
    names the brake: the parameter set and every parameter that differs from the paper's."""
    out = tmp_path / "xc"
    assert main(["cross-check", "--no-progress", "--fmu", str(own_fmu), "--no-native",
                 "--case", CASE, "--output-dir", str(out)]) == 0
    folder = _folder(out, "discbrake")
    readme = (folder / "ReadMe.md").read_text()
    assert _decays(folder / "DiscBrake7DOF_ref.csv")  # what the run did, from its own CSV
    assert "the vibrations decay" in readme and "limit cycle" not in readme
    F = 1000.0 / 3.6e-4 * 4e-4  # the case's pressure (1000 N on the paper's piston) on this one
    assert f"clamp force F = {F:.4g} N" in readme and "F = 1111 N" in readme
    assert "150 rpm, from rest" in readme
    assert "F = 1000 N" not in readme and "78 Hz" not in readme  # the case's canned description
    assert "the parameter set mine.ssv baked into this build" in readme
    assert f"not the paper's: {len(OWN)} parameter(s) differ" in readme
    for name, value in OWN.items():
        assert f"{name} = {value:.6g}" in readme, name
    assert "brake: not the paper's" in capsys.readouterr().out


def test_the_readme_of_the_papers_build_says_so_and_measures_the_limit_cycle(fmu_path, tmp_path):
    out = tmp_path / "xc"
    assert main(["cross-check", "--no-progress", "--fmu", str(fmu_path), "--no-native",
                 "--case", CASE, "--output-dir", str(out)]) == 0
    folder = _folder(out, "discbrake")
    readme = (folder / "ReadMe.md").read_text()
    assert not _decays(folder / "DiscBrake7DOF_ref.csv")
    assert "Brake: the paper's" in readme and "clamp force F = 1000 N" in readme
    assert "stick-slip limit cycle near 7" in readme  # measured: 77 Hz here, the paper's 78 Hz
    assert "on the brake the case is defined for: Paper Figs. 6-7" in readme


def test_builds_of_two_brakes_are_refused_as_one_model(own_fmu, own_ssv, twin, tmp_path, capsys):
    """After build_fmu.py --native --parameters (the default twin is the paper's), the two
    builds are not one model: exit 2 naming the differing parameters, before anything is
    written; with a twin of the same parameter set they cross-check."""
    out = tmp_path / "xc"
    assert main(["cross-check", "--no-progress", "--fmu", str(own_fmu), "--native-fmu", str(twin),
                 "--case", CASE, "--output-dir", str(out)]) == 2
    err = capsys.readouterr().err
    assert "carry different brakes, so they are not builds of one model" in err
    assert "A_piston = 0.0004 in Own.fmu but 0.00036 in DiscBrake7DOF-native.fmu" in err
    assert f"--parameters {own_ssv.name}" in err
    assert not out.exists() and list(tmp_path.iterdir()) == []
    own_twin = _native("--parameters", own_ssv, output=tmp_path / "OwnTwin.fmu")
    assert main(["cross-check", "--no-progress", "--fmu", str(own_fmu), "--native-fmu", str(own_twin),
                 "--case", CASE, "--output-dir", str(out)]) == 0
    ref = {t: (_folder(out, t) / "DiscBrake7DOF_ref.csv").read_text()
           for t in ("discbrake", "discbrake-native")}
    assert ref["discbrake"] == ref["discbrake-native"]


def test_two_builds_of_one_kind_are_refused(twin, tmp_path, capsys):
    assert main(["cross-check", "--no-progress", "--fmu", str(twin), "--native-fmu", str(twin),
                 "--output-dir", str(tmp_path / "xc")]) == 2
    assert "are both discbrake-native FMI 2.0 builds" in capsys.readouterr().err


def test_an_fmi3_build_goes_under_fmus_3_0_and_is_checked_there(tmp_path, capsys):
    from fmpy.cross_check.validate_vendor_repo import validate_repo, validate_test_fmu

    fmi3 = _native("--fmi-version", "3", output=tmp_path / "X-fmi3.fmu")
    out = tmp_path / "xc"
    assert main(["cross-check", "--no-progress", "--fmu", str(fmi3), "--no-native",
                 "--case", CASE, "--output-dir", str(out)]) == 0
    stdout = capsys.readouterr().out
    assert not (out / "fmus" / "2.0").exists()
    folder = _folder(out, "discbrake-native", "3.0")
    assert (folder / "DiscBrake7DOF.fmu").is_file() and (folder / "DiscBrake7DOF_ref.csv").is_file()
    assert "FMI 3.0 CS" in (folder / "ReadMe.md").read_text()
    assert "1 FMU folder(s) (FMI 3.0 folders with fmpy's validate_test_fmu" in stdout
    assert ".partial-" not in stdout  # messages name the final folder, never the staging one
    # why the verb checks FMI 3.0 folders itself: validate_repo counts them but skips them
    csv = folder / "DiscBrake7DOF_ref.csv"
    csv.write_text(csv.read_text().replace('"a_y1"', '"a_q1"', 1))
    assert validate_repo(str(out))[2] == []
    assert any("a_q1" in problem for problem in validate_test_fmu(str(folder)))


def test_an_output_that_cannot_be_written_is_refused_before_the_twin_is_built(fmu_path, tmp_path):
    import os

    (tmp_path / "env.csv").write_text("x\n")
    artifacts = tmp_path / "artifacts"
    proc = subprocess.run([sys.executable, "-m", "harness", "cross-check", "--no-progress", "--fmu",
                           str(fmu_path), "--output-dir", "env.csv/out"], capture_output=True, text=True,
                          cwd=tmp_path, env=dict(os.environ, DISCBRAKE_ARTIFACTS=str(artifacts)))
    assert proc.returncode == 2, proc.stdout + proc.stderr
    assert "--output-dir env.csv/out: env.csv is a file, not a folder" in proc.stderr
    assert not artifacts.exists()  # the default twin was not built first


def test_the_manifest_records_both_builds_and_their_brake_said_first(fmu_path, twin, tmp_path,
                                                                      capsys):
    """Both builds the run ran are in the manifest (path, GUID, kind, FMI version), with the
    one brake they carry; the console opens with it, as every verb on a brake does."""
    import json

    out = tmp_path / "cc1"
    assert main(["cross-check", "--fmu", str(fmu_path), "--native-fmu", str(twin),
                 "--output-dir", str(out), "--no-progress"]) == 0
    first = capsys.readouterr().out.splitlines()[0]
    assert first.startswith("brake: the paper's"), first
    record = json.loads((out / ".discbrake-result.json").read_text())
    fmus = {Path(f["path"]).name: f for f in record["fmus"]}
    assert set(fmus) == {fmu_path.name, twin.name}
    assert fmus[twin.name]["kind"] == "native" and fmus[fmu_path.name]["kind"] == "pythonfmu"
    assert all(f["guid"] and f["fmi_version"] == "2.0" for f in fmus.values())
    assert record["brake"]["is_paper"] and record["brake"]["headline"] == first
    assert record["brake"]["fmu"]["path"] == str(fmu_path.absolute())


def test_an_empty_native_fmu_is_refused_and_builds_nothing(fmu_path, tmp_path):
    import os

    artifacts = tmp_path / "artifacts"
    proc = subprocess.run([sys.executable, "-m", "harness", "cross-check", "--no-progress", "--fmu",
                           str(fmu_path), "--native-fmu", "", "--output-dir", "cc"],
                          capture_output=True, text=True, cwd=tmp_path,
                          env=dict(os.environ, DISCBRAKE_ARTIFACTS=str(artifacts)))
    assert proc.returncode == 2, proc.stdout + proc.stderr
    assert "--native-fmu needs a path, got an empty one" in proc.stderr
    assert not artifacts.exists() and not (tmp_path / "cc").exists()
