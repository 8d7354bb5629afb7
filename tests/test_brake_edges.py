"""The brake at the edge, as an outside audit tried it: a build's own settings, an FMU that lacks
a parameter, a max_step judged against the whole brake, runs too short to judge, a value given
twice, an empty path. Each test is one defect that audit found: the run either uses what the
user's brake says and shows it, or is refused (exit 2) before any work, never a silent other
answer."""
from __future__ import annotations

import json
import re
import zipfile
from pathlib import Path

import pytest

from discbrake7dof import stepper
from discbrake7dof.physics import DEFAULT

from harness.cli import main
from harness.parameter_sets import read_ssv, write_ssv

#: a brake of one's own with both FMU settings baked in (not their defaults)
SETTINGS = {"m1": 0.5, "max_step": 5e-5, "start_at_equilibrium": True}


@pytest.fixture(scope="module")
def settings_fmu(tmp_path_factory):
    from harness.building.pythonfmu import build_fmu

    d = tmp_path_factory.mktemp("settings")
    return build_fmu(d / "Settings.fmu", parameter_set=write_ssv(SETTINGS, d / "settings.ssv"))


def _manifest(folder: Path) -> dict:
    return json.loads((folder / ".discbrake-result.json").read_text())


def test_a_builds_own_settings_are_the_brakes_shown_recorded_and_written(settings_fmu, tmp_path,
                                                                         capsys):
    assert main(["brake", "--fmu", str(settings_fmu), "--output-dir", str(tmp_path / "b")]) == 0
    head = capsys.readouterr().out.splitlines()[0]
    assert "max_step = 5e-05 s (FMU Settings.fmu)" in head
    assert "start_at_equilibrium = true (FMU Settings.fmu)" in head
    rec = _manifest(tmp_path / "b")["brake"]
    assert rec["settings"]["start_at_equilibrium"]["value"] is True
    assert rec["build_settings"]["max_step"]["value"] == 5e-5
    # the .ssv the verb writes is the whole brake: read back, it has the settings too
    assert read_ssv(tmp_path / "b" / "brake.ssv")["start_at_equilibrium"] is True
    assert read_ssv(tmp_path / "b" / "brake.ssv")["max_step"] == 5e-5


def test_history_honours_a_builds_start_at_equilibrium_as_a_file_of_it_does(settings_fmu,
                                                                            fmu_path, tmp_path):
    """The same brake baked in or given as a file runs the same case: from equilibrium."""
    ssv = write_ssv(SETTINGS, tmp_path / "settings.ssv")
    span = ["--force", "1000", "--rpm", "150", "--stop-time", "0.05", "--output-interval", "1e-3"]
    assert main(["history", "--fmu", str(settings_fmu), *span, "--output-dir",
                 str(tmp_path / "baked")]) == 0
    assert main(["history", "--fmu", str(fmu_path), "--parameters", str(ssv), *span,
                 "--output-dir", str(tmp_path / "file")]) == 0
    baked = json.loads((tmp_path / "baked" / "F1000N_150rpm_eq" / "summary.json").read_text())
    given = json.loads((tmp_path / "file" / "F1000N_150rpm_eq" / "summary.json").read_text())
    assert baked["start_values"]["start_at_equilibrium"] is True
    assert baked["signals"] == given["signals"]


def test_a_builds_setting_a_verb_does_not_use_is_shown_not_refused(settings_fmu, tmp_path,
                                                                   capsys):
    assert main(["stability", "--fmu", str(settings_fmu), "--forces", "800", "--speeds", "150",
                 "--output-dir", str(tmp_path / "s")]) == 0
    head = capsys.readouterr().out.splitlines()[0]
    assert "the build's start_at_equilibrium = true (not used here)" in head
    assert "the build's max_step = 5e-05 s (not used here)" in head


def test_a_builds_max_step_beyond_a_stiffer_brakes_limit_is_refused_before_any_run(
        tmp_path, capsys):
    """A build whose max_step suits its own brake, run with a stiffer --set: the FMU would
    refuse every run; the command refuses at the edge, naming the build's value (exit 2)."""
    from harness.building.pythonfmu import build_fmu

    limit = stepper.rk4_step_limit(DEFAULT)
    fmu = build_fmu(tmp_path / "Coarse.fmu", parameter_set=write_ssv({"max_step": 0.9 * limit},
                                                                       tmp_path / "c.ssv"))
    stiff = DEFAULT.with_values(k2=4 * DEFAULT.k2)
    assert stepper.rk4_step_limit(stiff) < 0.9 * limit
    out = tmp_path / "x"
    assert main(["stability", "--fmu", str(fmu), "--set", f"k2={stiff.k2}", "--forces", "800",
                 "--speeds", "50", "--time-domain", "--stop-time", "1", "--output-dir",
                 str(out)]) == 2
    err = capsys.readouterr().err
    assert "FMU Coarse.fmu: max_step" in err and "RK4 stability limit" in err
    assert not out.exists()


def test_an_fmu_without_a_parameters_start_value_is_refused(fmu_path, tmp_path, capsys):
    """Not the paper's value filled in: the brake of such a build is not known."""
    broken = tmp_path / "NoMu.fmu"
    with zipfile.ZipFile(fmu_path) as src, zipfile.ZipFile(broken, "w") as dst:
        for item in src.infolist():
            data = src.read(item)
            if item.filename == "modelDescription.xml":
                data = re.sub(rb'<ScalarVariable name="mu_c".*?</ScalarVariable>', b"", data,
                              flags=re.S)
            dst.writestr(item, data)
    out = tmp_path / "m"
    assert main(["modes", "--fmu", str(broken), "--force", "1000", "--rpm", "150",
                 "--output-dir", str(out)]) == 2
    assert "no parameter start value for mu_c" in capsys.readouterr().err
    assert not out.exists()


def test_a_parameter_set_is_judged_by_its_own_brakes_step_limit(tmp_path, capsys):
    """A softer brake's max_step above the paper's RK4 limit is its own to use: the .ssv the
    brake verb writes for it is read back; a stiffer brake's too long max_step is refused
    by the build with one line (exit 2) and no FMU."""
    from harness.building import cli as build_cli

    soft = DEFAULT.with_values(m1=0.6, m2=0.6, k2=4e5)
    step = 0.95 * stepper.rk4_step_limit(soft)
    assert step > stepper.rk4_step_limit(DEFAULT)
    ssv = write_ssv({"m1": 0.6, "m2": 0.6, "k2": 4e5, "max_step": step}, tmp_path / "soft.ssv")
    assert read_ssv(ssv)["max_step"] == step
    assert main(["brake", "--parameters", str(ssv), "--output-dir", str(tmp_path / "b")]) == 0
    stiff = write_ssv({"k2": 3e6, "max_step": step}, tmp_path / "stiff.ssv")
    capsys.readouterr()
    assert build_cli.main(["--parameters", str(stiff), "--output", str(tmp_path / "S.fmu")],
                          target="brake") == 2
    err = capsys.readouterr().err
    assert "max_step" in err and "RK4 stability limit" in err and "Traceback" not in err
    assert not (tmp_path / "S.fmu").exists()


_VERDICT_VERBS = {
    "stability": ["stability", "--forces", "800", "--speeds", "150", "--time-domain"],
    "countermeasure": ["countermeasure", "--free", "c6", "--pressures", "1.5", "--speeds-kmh", "3"],
    "uncertainty": ["uncertainty", "--samples", "10", "--confirm", "1", "--forces", "500",
                    "--speeds", "150"]}
_SHORT, _COARSE = (["--stop-time", "0.6"], "too short"), (["--output-interval", "0.01"], "too coarse")


@pytest.mark.parametrize("name, span, what", [
    (v, *case) for v in _VERDICT_VERBS for case in (_SHORT, _COARSE)
    if not (v == "uncertainty" and case is _COARSE)])  # its confirmation runs sample at 1 ms
def test_a_run_too_short_or_coarse_to_judge_is_refused(name, span, what, fmu_path, tmp_path,
                                                       capsys):
    verb = _VERDICT_VERBS[name]
    out = tmp_path / "x"
    assert main([*verb, "--fmu", str(fmu_path), *span, "--output-dir", str(out)]) == 2
    assert what in capsys.readouterr().err
    assert not out.exists()


def test_a_setting_is_refused_where_no_fmu_runs(tmp_path, capsys):
    out = tmp_path / "x"
    assert main(["countermeasure", "--free", "c6", "--pressures", "1.5", "--speeds-kmh", "3",
                 "--no-fmu", "--set", "max_step=5e-5", "--output-dir", str(out)]) == 2
    assert "max_step does not apply to discbrake countermeasure" in capsys.readouterr().err
    assert not out.exists()


def test_a_value_set_twice_is_refused(tmp_path, capsys):
    out = tmp_path / "x"
    assert main(["brake", "--set", "m1=0.5", "--set", "m1=0.6", "--output-dir", str(out)]) == 2
    assert "--set m1 is given twice" in capsys.readouterr().err
    assert not out.exists()


@pytest.mark.parametrize("option", ["--output-dir", "--fmu", "--parameters"])
def test_an_empty_path_is_refused_not_read_as_the_default(option, tmp_path, capsys,
                                                          monkeypatch):
    monkeypatch.chdir(tmp_path)
    assert main(["modes", "--force", "1000", "--rpm", "150", option, ""]) == 2
    assert f"{option} needs a path" in capsys.readouterr().err
    assert list(tmp_path.iterdir()) == []


def test_validate_of_a_build_given_by_position_names_that_builds_brake(settings_fmu, tmp_path,
                                                                      capsys):
    """discbrake validate PATH.fmu is --fmu PATH.fmu: the brake printed first is that build's
    (it was the paper's: the path was read after the brake was resolved)."""
    main(["validate", str(settings_fmu), "--cases", "paper_150rpm_1000N", "--output-dir",
          str(tmp_path / "v")])
    head = capsys.readouterr().out.splitlines()[0]
    assert head.startswith("brake: FMU Settings.fmu") and "m1 = 0.5 kg" in head


def test_the_reports_manifest_records_the_brake_it_reports_on(settings_fmu, tmp_path,
                                                               monkeypatch):
    """The main job's folder records the brake of its FMU (it recorded none), with the build's
    settings and the build at its final path (not the staging folder)."""
    from harness.commands import report

    monkeypatch.setattr(report, "make_report", lambda out, **kw: 0)  # the steps: not the point
    out = tmp_path / "rep"
    assert main(["report", "--fmu", str(settings_fmu), "--output-dir", str(out)]) == 0
    rec = _manifest(out)["brake"]
    assert rec["parameters"]["m1"]["value"] == 0.5 and not rec["is_paper"]
    assert rec["build_settings"]["start_at_equilibrium"]["value"] is True
    assert rec["fmu"]["path"] == str(settings_fmu.absolute())


def test_run_names_another_brakes_cases_by_their_point_not_paper(fmu_path, capsys):
    assert main(["run", "--fmu", str(fmu_path), "--set", "m1=0.5", "--output-interval",
                 "1e-3"]) == 0
    lines = capsys.readouterr().out.splitlines()[1:]
    assert [line.split()[0] for line in lines] == ["F500N_150rpm", "F1000N_150rpm", "F500N_15rpm"]


def test_the_headline_names_what_set_changed_over_a_build(tmp_path, capsys):
    """--set over a build's own values is said, also where it restores the paper's value (the
    headline said "the paper's ..., as built in Own.fmu" of a build that is not the paper's)."""
    from harness.building.pythonfmu import build_fmu

    own = build_fmu(tmp_path / "Own.fmu", parameter_set=write_ssv({"m1": 0.5, "k1": 2e5},
                                                                   tmp_path / "own.ssv"))
    grid = ["--forces", "800", "--speeds", "150"]
    assert main(["stability", "--fmu", str(own), "--set", "m1=0.35", "--set", "k1=150000", *grid,
                 "--output-dir", str(tmp_path / "a")]) == 0
    head = capsys.readouterr().out.splitlines()[0]
    assert head.startswith("brake: the paper's (Hu & Liu 2017, Table 1), from Own.fmu;")
    assert "m1 = 0.35 kg from --set over the build's 0.5 kg" in head and "as built in" not in head
    assert main(["stability", "--fmu", str(own), "--set", "m1=0.6", *grid,
                 "--output-dir", str(tmp_path / "b")]) == 0
    head = capsys.readouterr().out.splitlines()[0]
    assert "m1 = 0.6 kg (paper 0.35 kg; --set over the build's 0.5 kg)" in head
    assert "k1 = 200000 N/m (paper 150000 N/m)," in head or head.endswith("(paper 150000 N/m)")


@pytest.mark.parametrize("verb", [["history", "--force", "1000", "--rpm", "150", "--stop-time",
                                   "0.2", "--output-interval", "1e-3"], ["validate"]])
def test_max_step_is_refused_where_model_exchange_takes_the_steps(verb, native_fmu, tmp_path,
                                                                  capsys):
    """Under --interface me fmpy's CVode steps the twin: a max_step was accepted, shown as in
    force and had no effect (the run byte for byte the one without it)."""
    out = tmp_path / "x"
    assert main([*verb, "--interface", "me", "--fmu", str(native_fmu), "--set", "max_step=1e-5",
                 "--output-dir", str(out)]) == 2
    assert "with --interface me the host's integrator" in capsys.readouterr().err
    assert not out.exists()


@pytest.mark.parametrize("how", ["no start value", "broken xml"])
def test_an_fmu_whose_description_fmpy_refuses_is_unusable_input(how, native_fmu, tmp_path,
                                                                 capsys):
    """exit 2 naming --fmu (it was an internal error, exit 3)."""
    broken = tmp_path / "Broken.fmu"
    with zipfile.ZipFile(native_fmu) as src, zipfile.ZipFile(broken, "w") as dst:
        for item in src.infolist():
            data = src.read(item)
            if item.filename == "modelDescription.xml":
                data = (re.sub(rb'(<ScalarVariable name="m1"[^>]*>\s*<Real) start="[^"]*"', rb"\1",
                               data) if how == "no start value" else data[:200])
            dst.writestr(item, data)
    for verb in (["modes", "--force", "1000", "--rpm", "150"],
                 ["history", "--interface", "me", "--stop-time", "0.1"]):
        assert main([*verb, "--fmu", str(broken), "--output-dir", str(tmp_path / "o")]) == 2
        err = capsys.readouterr().err
        assert f"--fmu {broken}: not a usable FMU" in err and "internal error" not in err


def test_a_rolling_radius_in_the_wrong_unit_is_refused(tmp_path, capsys):
    """--rolling-radius 318 (mm typed as m) turned the observations into 0.025 rpm and gave a
    'feasible' answer with exit 0."""
    grid = ["--pressures", "1.5", "--speeds-kmh", "3", "--no-fmu", "--free", "c6"]
    assert main(["countermeasure", *grid, "--rolling-radius", "318",
                 "--output-dir", str(tmp_path / "a")]) == 2
    assert "did you mean mm?" in capsys.readouterr().err
    assert main(["stop", "--speed-kmh", "30", "--rolling-radius", "0.0001",
                 "--output-dir", str(tmp_path / "b")]) == 2
    assert "--rolling-radius: 0.0001 m must be >= 0.1 m" in capsys.readouterr().err
    assert not (tmp_path / "a").exists() and not (tmp_path / "b").exists()


def test_search_bounds_in_the_wrong_unit_are_refused(tmp_path, capsys):
    """--bounds A_piston=3.6:4.0 (cm2 typed as m2) was searched and proposed a 4 m2 piston."""
    obs = tmp_path / "obs.csv"
    obs.write_text("pressure[MPa],speed[km/h],noise\n1.5,3,1\n1.0,3,0\n")
    out = tmp_path / "c"
    assert main(["calibrate", str(obs), "--free", "A_piston", "--bounds", "A_piston=3.6:4.0",
                 "--output-dir", str(out)]) == 2
    assert "--bounds A_piston: parameter A_piston = 3.6 is not plausible" in capsys.readouterr().err
    assert not out.exists()


def test_the_outputs_say_which_fmi_interface_ran(native_fmu, tmp_path):
    """summary.json, validation.json and junit.xml name Co-Simulation or Model Exchange (only
    the manifest's command line did)."""
    for interface, name in (("cs", "Co-Simulation"), ("me", "Model Exchange")):
        h, v = tmp_path / f"h{interface}", tmp_path / f"v{interface}"
        assert main(["history", "--interface", interface, "--fmu", str(native_fmu), "--force", "1000",
                     "--rpm", "150", "--stop-time", "0.05", "--output-interval", "1e-3",
                     "--output-dir", str(h)]) == 0
        summary = json.loads(next(h.glob("*/summary.json")).read_text())
        assert summary["interface"] == name
        assert main(["validate", "--interface", interface, "--fmu", str(native_fmu), "--cases",
                     "paper_150rpm_500N", "--output-dir", str(v)]) == 0
        assert json.loads((v / "validation.json").read_text())["interface"] == name
        assert f'name="interface" value="{name}"' in (v / "junit.xml").read_text()
