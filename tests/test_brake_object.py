"""The brake as one object (issue 23): resolved once at the edge, named in every output,
recorded in every result folder, compared with the paper's Table 3 only when it is the paper's,
and its FMU settings typed and honoured or refused, never dropped."""
from __future__ import annotations

import csv
import json
from pathlib import Path

import pytest

from discbrake7dof.physics import DEFAULT as PAPER
from harness.brake import Brake, parse_setting, resolve_layers
from harness.cli import main
from harness.errors import UsageError
from harness.parameter_sets import read_ssv, write_ssv
from harness.presentation.staging import MANIFEST

#: the brake of a user's own that issue 23 was tried with
USER = {"m1": 0.5, "m2": 0.45, "mc": 4.8, "k2": 9.1e5, "c6": 60.0, "mu_c": 0.38,
        "delta_mu": 0.08, "A_piston": 4e-4, "R_E": 0.125}


@pytest.fixture()
def user_ssv(tmp_path) -> Path:
    return write_ssv(USER, tmp_path / "MY.ssv")


def _manifest(folder: Path) -> dict:
    return json.loads((folder / MANIFEST).read_text())


# --------------------------------------------------------------------------- the object

def test_layers_later_wins_and_every_value_keeps_its_source():
    b = resolve_layers(PAPER, "paper", [("MY.ssv", {"k2": 8e5, "m1": 0.4}), ("--set", {"k2": 9e5})])
    assert b.parameters.k2 == 9e5 and b.parameters.m1 == 0.4
    assert b.sources["k2"] == "--set" and b.sources["m1"] == "MY.ssv" and b.sources["mc"] == "paper"
    assert not b.is_paper and set(b.differences()) == {"k2", "m1"}
    assert b.headline().startswith("brake: MY.ssv + --set, 2 parameters differ from the paper's")
    assert "k2 = 900000 N/m (paper 750000 N/m)" in b.headline()


def test_the_paper_s_brake_says_so():
    b = Brake.of(PAPER)
    assert b.is_paper and b.headline().startswith("brake: the paper's")
    rec = b.record()
    assert rec["is_paper"] and rec["parameters"]["k2"] == {"value": 7.5e5, "unit": "N/m",
                                                           "source": "paper", "paper": 7.5e5}


@pytest.mark.parametrize("text,value", [("1", True), ("0", False), ("true", True),
                                        ("False", False), ("yes", True), (1.0, True)])
def test_a_boolean_setting_takes_0_1_true_false(text, value):
    assert parse_setting("start_at_equilibrium", text, "--set") is value


@pytest.mark.parametrize("text", ["2", "0.5", "maybe", "-1", 2.0])
def test_a_boolean_setting_refuses_anything_else(text):
    with pytest.raises(UsageError, match="start_at_equilibrium is a Boolean"):
        parse_setting("start_at_equilibrium", text, "--set")


@pytest.mark.parametrize("real, refused", [
    ('<ssv:Real value="2"/>', "start_at_equilibrium is a Boolean"),
    # a Boolean has no unit to convert: value="1" unit="s" is not read as true
    ('<ssv:Real value="1" unit="s"/>', "start_at_equilibrium is a Boolean: it has no unit")])
def test_an_ssv_boolean_is_checked(tmp_path, real, refused):
    path = tmp_path / "b.ssv"
    path.write_text('<?xml version="1.0"?><ssv:ParameterSet version="1.0" name="x" '
                    'xmlns:ssv="http://ssp-standard.org/SSP1/SystemStructureParameterValues">'
                    '<ssv:Parameters><ssv:Parameter name="start_at_equilibrium">'
                    f'{real}</ssv:Parameter></ssv:Parameters></ssv:ParameterSet>')
    with pytest.raises(UsageError, match=refused):
        read_ssv(path)


def test_the_yes_no_columns_and_the_boolean_settings_take_one_vocabulary():
    """calibrate's noise column and --set start_at_equilibrium read the same words (an outside
    audit: y/n were taken by one and refused by the other, on/off the other way round)."""
    from harness import units

    for text in ("1", "0", "1.0", "0.0", "true", "False", "yes", "NO", "on", "off",
                 "y", "n", "t", "f", "2", "0.5", "maybe", ""):
        try:
            setting = parse_setting("start_at_equilibrium", text, "--set")
        except UsageError:
            setting = None
        assert units.parse_boolean(text) is setting, text


def test_an_ssv_round_trips_a_boolean(tmp_path):
    path = write_ssv({"k2": 8e5, "start_at_equilibrium": True}, tmp_path / "b.ssv")
    assert read_ssv(path) == {"k2": 8e5, "start_at_equilibrium": True}


# --------------------------------------------------------------------------- Table 3

def test_stability_of_another_brake_is_not_judged_against_table_3(user_ssv, tmp_path, capsys):
    out = tmp_path / "s"
    assert main(["stability", "--parameters", str(user_ssv), "--output-dir", str(out)]) == 0
    text = capsys.readouterr().out
    assert text.splitlines()[0].startswith(f"brake: {user_ssv}, 9 parameters differ")
    assert "agrees with the paper" not in text and "differs:" not in text
    assert text.count("not compared") == 1
    assert not (out / "table3_differences.csv").exists()
    with open(out / "grid.csv") as f:
        rows = list(csv.DictReader(f))
    paper_cols = [k for k in rows[0] if "paper" in k]
    assert paper_cols and all(r[k] in ("", "-1") for r in rows for k in paper_cols)
    assert _manifest(out)["brake"]["is_paper"] is False


def test_stability_of_the_paper_s_brake_is_judged_against_table_3(tmp_path, capsys):
    out = tmp_path / "s"
    assert main(["stability", "--output-dir", str(out)]) == 0
    text = capsys.readouterr().out
    assert "agrees with the paper in 68 of 72 cells" in text and "not compared" not in text
    assert (out / "table3_differences.csv").exists()
    assert _manifest(out)["brake"]["is_paper"] is True


def test_the_count_map_of_another_brake_shows_no_paper_counts(user_ssv, tmp_path):
    from harness.analysis import boundary
    from harness.paper import PAPER_FORCES, PAPER_SPEEDS
    from harness.presentation import stability_plots

    p = PAPER.with_values(**USER)
    grid = boundary.evaluate_grid(PAPER_FORCES, PAPER_SPEEDS, p=p)
    assert grid.touches_table3 and not grid.has_paper_cells and (grid.paper() == -1).all()
    assert "Table 3" not in stability_plots.count_map_title(grid)
    with pytest.raises(UsageError, match="Table 3 is the paper's brake"):
        boundary.compare_table3(p)


def test_uncertainty_of_another_brake_is_not_judged_against_table_3(user_ssv, tmp_path, capsys):
    out = tmp_path / "u"
    assert main(["uncertainty", "--parameters", str(user_ssv), "--samples", "20",
                 "--scheduler", "serial", "--no-progress", "--no-plot",
                 "--output-dir", str(out)]) == 0
    text = capsys.readouterr().out
    assert "Table 3 cells where the nominal model differs" not in text
    assert text.count("not compared") == 1
    with open(out / "probability.csv") as f:
        rows = list(csv.DictReader(f))
    paper_cols = [k for k in rows[0] if "paper" in k]
    assert paper_cols and all(r[k] == "" for r in rows for k in paper_cols)


# --------------------------------------------------------------------------- settings

def test_start_at_equilibrium_is_honoured_by_history(fmu_path, tmp_path, capsys):
    """--set start_at_equilibrium=1 is the run --from-equilibrium gives (it was dropped)."""
    base = ["history", "--fmu", str(fmu_path), "--force", "1000", "--rpm", "150",
            "--stop-time", "0.05", "--output-interval", "1e-3", "--no-progress"]
    assert main(base + ["--set", "start_at_equilibrium=1", "--output-dir", str(tmp_path / "a")]) == 0
    assert main(base + ["--from-equilibrium", "--output-dir", str(tmp_path / "b")]) == 0
    assert main(base + ["--output-dir", str(tmp_path / "c")]) == 0
    a = (tmp_path / "a" / "F1000N_150rpm_eq" / "result.csv").read_text()
    b = (tmp_path / "b" / "F1000N_150rpm_eq" / "result.csv").read_text()
    c = (tmp_path / "c" / "F1000N_150rpm" / "result.csv").read_text()
    assert a == b and a != c
    summary = json.loads((tmp_path / "a" / "F1000N_150rpm_eq" / "summary.json").read_text())
    assert "equilibrium" in json.dumps(summary)
    rec = _manifest(tmp_path / "a")["brake"]["settings"]
    assert rec["start_at_equilibrium"] == {"value": True, "unit": "1", "source": "--set"}


def test_from_equilibrium_and_a_false_setting_contradict(tmp_path, capsys):
    rc = main(["history", "--force", "1000", "--rpm", "150", "--from-equilibrium",
               "--set", "start_at_equilibrium=0", "--output-dir", str(tmp_path / "x")])
    assert rc == 2 and "contradict" in capsys.readouterr().err
    assert not (tmp_path / "x").exists()


@pytest.mark.parametrize("value", ["2", "0.5"])
def test_start_at_equilibrium_not_a_boolean_is_exit_2(value, tmp_path, capsys):
    rc = main(["history", "--force", "1000", "--rpm", "150", "--set",
               f"start_at_equilibrium={value}", "--output-dir", str(tmp_path / "x")])
    assert rc == 2 and "is a Boolean" in capsys.readouterr().err


@pytest.mark.parametrize("verb", [["modes"], ["sensitivity"], ["stability"],
                                  ["uncertainty", "--samples", "10"]])
def test_a_setting_a_verb_cannot_honour_is_refused_with_the_reason(verb, tmp_path, capsys):
    rc = main(verb + ["--set", "start_at_equilibrium=1", "--output-dir", str(tmp_path / "x")])
    err = capsys.readouterr().err
    assert rc == 2 and "start_at_equilibrium" in err and "does not apply" in err \
        or "only with --time-domain" in err
    assert not (tmp_path / "x").exists()


@pytest.mark.parametrize("value", ["0", "-1e-4", "1"])
def test_a_max_step_the_fmu_refuses_is_exit_2_before_the_run(value, tmp_path, capsys):
    rc = main(["history", "--force", "1000", "--rpm", "150", "--set", f"max_step={value}",
               "--output-dir", str(tmp_path / "x")])
    err = capsys.readouterr().err
    assert rc == 2 and "max_step" in err and "internal error" not in err


# --------------------------------------------------------------------------- --fmu everywhere

@pytest.fixture(scope="module")
def user_fmu(tmp_path_factory) -> Path:
    """A build with the user's brake baked in."""
    from harness.building.pythonfmu import build_fmu

    d = tmp_path_factory.mktemp("user_fmu")
    return build_fmu(d / "Mine.fmu", parameter_set=write_ssv(USER, d / "mine.ssv"))


@pytest.mark.fmu
@pytest.mark.parametrize("verb", [["modes", "--no-animation"], ["sensitivity"], ["brake"]])
def test_every_verb_that_works_on_a_brake_reads_it_from_a_build(verb, user_fmu, tmp_path,
                                                                   capsys):
    out = tmp_path / "o"
    assert main(verb + ["--fmu", str(user_fmu), "--output-dir", str(out)]) == 0
    first = capsys.readouterr().out.splitlines()[0]
    assert first.startswith("brake: FMU Mine.fmu, 9 parameters differ from the paper's")
    rec = _manifest(out)
    assert rec["brake"]["parameters"]["k2"]["value"] == 9.1e5
    assert rec["brake"]["parameters"]["k2"]["source"] == "FMU Mine.fmu"
    assert rec["brake"]["fmu"]["kind"] == "pythonfmu" and rec["brake"]["fmu"]["guid"]


@pytest.mark.fmu
def test_calibrate_takes_fmu(user_fmu, tmp_path, capsys):
    obs = tmp_path / "obs.csv"
    obs.write_text("brake_pressure[MPa],disc_speed[rpm],noise\n2.0,150,1\n0.5,150,0\n")
    rc = main(["calibrate", "--fmu", str(user_fmu), str(obs), "--free",
               "A_piston", "--output-dir", str(tmp_path / "c")])
    assert rc in (0, 1)
    assert capsys.readouterr().out.splitlines()[0].startswith("brake: FMU Mine.fmu")


# --------------------------------------------------------------------------- provenance

def test_the_brake_verb_writes_the_brake_in_force_as_an_ssv_that_round_trips(user_ssv, tmp_path,
                                                                              capsys):
    out = tmp_path / "b"
    assert main(["brake", "--parameters", str(user_ssv), "--set", "c6=70",
                 "--output-dir", str(out)]) == 0
    text = capsys.readouterr().out
    assert "c6" in text and "--set" in text
    again = read_ssv(out / "brake.ssv")
    assert again["c6"] == 70.0 and again["k2"] == 9.1e5 and len(again) == 22
    assert main(["brake", "--parameters", str(out / "brake.ssv"),
                 "--output-dir", str(tmp_path / "b2")]) == 0
    assert json.loads((tmp_path / "b2" / "brake.json").read_text())["parameters"]["c6"]["value"] == 70.0


def test_every_manifest_records_the_command_line_and_versions(tmp_path):
    out = tmp_path / "m"
    argv = ["modes", "--no-animation", "--set", "k2=8e5", "--output-dir", str(out)]
    assert main(argv) == 0
    rec = _manifest(out)
    assert rec["command_line"] == ["discbrake", *argv]
    assert rec["versions"]["fmpy"] and rec["versions"]["numpy"]
    assert rec["brake"]["parameters"]["k2"] == {"value": 8e5, "unit": "N/m", "source": "--set",
                                                "paper": 7.5e5}


def test_a_verb_that_runs_an_fmu_records_the_build(fmu_path, tmp_path):
    out = tmp_path / "h"
    assert main(["history", "--fmu", str(fmu_path), "--force", "500", "--rpm", "150",
                 "--stop-time", "0.01", "--output-interval", "1e-3", "--output-dir", str(out)]) == 0
    rec = _manifest(out)
    assert [f["path"] for f in rec["fmus"]] == [str(Path(fmu_path).absolute())]
    assert rec["fmus"][0]["fmi_version"] == "2.0"
    assert rec["fmus"][0]["brake"] == {"is_paper": True, "differs": {}}


# --------------------------------------------------------------------------- proposed brakes

def _friction_csv(path: Path, header: str, speeds) -> Path:
    import math

    rows = [f"{header},mu"] + [f"{v},{0.2709 + 0.14479 * math.exp(-v / 257.75876):.6f}"
                               for v in speeds]
    path.write_text("\n".join(rows) + "\n")
    return path


def test_a_fitted_friction_law_is_checked_as_a_brake(tmp_path, capsys):
    """fit-friction proposes a brake (its friction.ssv feeds --parameters): speeds in rpm
    written as rad/s fit omega_s = 257.8 rad/s, a 30 m/s Stribeck slip speed: named, exit 1."""
    bad = _friction_csv(tmp_path / "bad.csv", "disc_speed[rad/s]", [5 + 10 * k for k in range(30)])
    assert main(["fit-friction", str(bad), "--fix", "delta=1", "--output-dir", str(tmp_path / "b")]) == 1
    out = capsys.readouterr().out
    assert "the fitted brake is not plausible: omega_s = 257.7" in out and "rpm given as rad/s?" in out
    good = _friction_csv(tmp_path / "good.csv", "rpm", [5 + 10 * k for k in range(30)])
    assert main(["fit-friction", str(good), "--fix", "delta=1", "--output-dir", str(tmp_path / "g")]) == 0
    assert "not plausible" not in capsys.readouterr().out
