"""The command line as one tool: shared options, one FMU rule, units at the edge, exit codes.

Each test here is one of the defects found when the harness was tried as a new user
would (issue 10): a mistyped --fmu that silently tested a fresh build, options that
differed per verb, every ValueError reported as a user error.
"""
from __future__ import annotations

import argparse
import warnings  # noqa: F401

from harness.errors import UsageError

import numpy as np
import pytest

from harness import options
from harness.cli import build_parser, main

#: every verb that runs the brake FMU, with the arguments that make it reach the FMU
FMU_VERBS = {
    "run": [],
    "history": ["--force", "500", "--rpm", "150", "--stop-time", "0.1"],
    "stability": ["--time-domain", "--forces", "500", "--speeds", "150"],
    "stop": [],
    "drag": ["--speeds", "100"],
    "vehicle": [],
    "uncertainty": ["--samples", "10", "--confirm", "1", "--forces", "500", "--speeds", "150"],
    "validate": [],
    "report": [],
    "countermeasure": ["--free", "c6"],
}


def _verb_parsers():
    parser = build_parser()
    sub = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    return sub.choices


@pytest.fixture
def no_build(monkeypatch):
    """Fail the test if anything tries to build an FMU."""
    from harness.building import pythonfmu as build

    def refuse(*a, **k):
        raise AssertionError("an FMU was built although --fmu was given")

    for name in ("build_fmu", "ensure_fmu", "run_builder", "ensure_built"):
        if hasattr(build, name):
            monkeypatch.setattr(build, name, refuse)


def test_version_names_the_package_and_the_fmi_toolchain(capsys):
    assert main(["--version"]) == 0
    out = capsys.readouterr().out
    assert out.startswith("discbrake 0.") and "fmpy 0." in out and "pythonfmu 0." in out


def test_missing_verb_is_a_usage_error(capsys):
    assert main([]) == 2
    assert "VERB" in capsys.readouterr().err


def test_the_parser_of_one_verb_is_that_verb_of_the_whole_parser():
    """main() builds only the named verb's parser (issue 25): each verb's, built alone, has
    the same options, defaults, usage and help as in the parser of every verb, and nothing
    else; a word that names no verb gets the whole parser, whose error lists every verb."""
    whole = _verb_parsers()
    assert len(whole) > 10
    for verb, full in whole.items():
        alone = next(a for a in build_parser(verb)._actions
                     if isinstance(a, argparse._SubParsersAction)).choices
        assert list(alone) == [verb]
        assert alone[verb].format_help() == full.format_help()
        assert ([(a.option_strings, a.dest, a.default, a.nargs, a.required, a.choices)
                 for a in alone[verb]._actions]
                == [(a.option_strings, a.dest, a.default, a.nargs, a.required, a.choices)
                    for a in full._actions])
    for word in ("histry", "cross_check", "--help", None):
        sub = next(a for a in build_parser(word)._actions
                   if isinstance(a, argparse._SubParsersAction))
        assert set(sub.choices) == set(whole)


def test_a_mistyped_verb_lists_every_verb(capsys):
    assert main(["histry", "--force", "500"]) == 2
    err = capsys.readouterr().err
    assert "invalid choice: 'histry'" in err and "'vehicle'" in err and "'brake'" in err


def test_a_verb_imports_no_other_verb():
    import subprocess
    import sys

    code = ("import sys; from harness import cli; cli.build_parser('fit-friction'); "
            "print(sorted(m for m in sys.modules if m.startswith('harness.commands.')))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True).stdout.strip()
    assert out == "['harness.commands.fit_friction']"


@pytest.mark.parametrize("verb", sorted(FMU_VERBS))
def test_a_mistyped_fmu_path_exits_2_and_builds_or_creates_nothing(verb, tmp_path, capsys,
                                                                   no_build):
    missing = tmp_path / "nope" / "missing.fmu"
    out = tmp_path / "out"
    flags = {s for a in _verb_parsers()[verb]._actions for s in a.option_strings}
    extra = ["--output-dir", str(out)] if "--output-dir" in flags else []
    rc = main([verb, "--fmu", str(missing), *extra, *FMU_VERBS[verb]])
    err = capsys.readouterr().err
    assert rc == 2, err
    assert str(missing) in err and "does not exist" in err
    assert not missing.parent.exists()  # nothing created where the user did not ask
    assert not out.exists() or not any(out.iterdir())


def test_every_verb_shares_the_common_options():
    verbs = _verb_parsers()
    assert set(FMU_VERBS) <= set(verbs)
    for name, p in verbs.items():
        flags = {s for a in p._actions for s in a.option_strings}
        assert {"--debug", "--no-progress"} <= flags, name
        assert not flags & {"--outdir", "--out"}, f"{name}: use --output-dir"
        if name in FMU_VERBS:
            assert "--fmu" in flags, name
            assert "--output-dir" in flags or name == "run", name  # run only prints
        if name in FMU_VERBS and name != "report":
            assert {"--set", "--parameters"} <= flags, name


@pytest.mark.parametrize("text, expected", [
    ("300,500,1000", [300, 500, 1000]),
    ("0:300:4", [0, 100, 200, 300]),
    ("0:100:3, 150", [0, 50, 100, 150]),
    ("-50,50", [-50, 50]),
])
def test_grid_syntax_lists_and_ranges(text, expected):
    assert options.parse_values(text, "speed", "rpm", minimum=None) == pytest.approx(expected)


def test_negative_speeds_reach_the_verb_and_mirror_the_positive_ones(tmp_path, capsys):
    """'--speeds -50,50' used to fail in argparse; reverse rotation mirrors the spectrum."""
    out = tmp_path / "s"
    assert main(["stability", "--forces", "800", "--speeds", "-50,50", "--output-dir",
                 str(out)]) == 0
    rows = (out / "grid.csv").read_text().splitlines()
    header, cells = rows[0].split(","), [r.split(",") for r in rows[1:]]
    n = header.index("n_unstable")
    assert len(cells) == 2 and cells[0][n] == cells[1][n] == "2"


def test_ranges_work_in_stability_as_in_uncertainty(tmp_path):
    out = tmp_path / "s"
    assert main(["stability", "--forces", "700:800:3", "--speeds", "150", "--output-dir",
                 str(out)]) == 0
    assert len((out / "grid.csv").read_text().splitlines()) == 1 + 3


@pytest.mark.parametrize("args, message", [
    (["--pressures", ""], "e.g. --pressures 0.5:4:8"),
    (["--forces", ""], "in N, e.g. --forces 300,500,1000"),
    (["--forces", "300:1000:x"], "whole number"),
    (["--forces", "-300"], "below 0 N"),
    (["--speeds-kmh", "abc"], "not a number"),
    (["--set", "A_piston=0"], "A_piston must be > 0"),
    (["--set", "Apiston=1e-4"], "unknown parameter 'Apiston'"),
])
def test_grid_errors_speak_the_option_s_unit(args, message, tmp_path, capsys):
    assert main(["stability", *args, "--output-dir", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err
    assert message in err, err
    assert "300 MPa" not in err


def test_pressure_and_kmh_grids_convert_at_the_edge(tmp_path):
    """--pressures [MPa] and --speeds-kmh [km/h] are the same cells as N and rpm."""
    from harness import units
    from discbrake7dof.physics import DEFAULT

    a, b = tmp_path / "a", tmp_path / "b"
    F = units.force_from_pressure(units.pa_from_mpa(2.0), DEFAULT)
    rpm = units.rpm_from_kmh(3.0)
    assert main(["stability", "--pressures", "2", "--speeds-kmh", "3", "--output-dir", str(a)]) == 0
    assert main(["stability", "--forces", repr(F), "--speeds", repr(rpm), "--output-dir",
                 str(b)]) == 0
    assert F == pytest.approx(720.0) and rpm == pytest.approx(25.02, abs=0.01)
    assert (a / "grid.csv").read_text() == (b / "grid.csv").read_text()


def test_an_internal_error_exits_3_with_one_line(monkeypatch, tmp_path, capsys):
    from harness.analysis import linear

    def broken(*a, **k):
        raise RuntimeError("boom")

    monkeypatch.setattr(linear, "spectrum", broken)
    argv = ["stability", "--forces", "500", "--speeds", "150", "--output-dir", str(tmp_path / "o")]
    assert main(argv) == 3
    err = capsys.readouterr().err
    assert "internal error: RuntimeError: boom" in err and "Traceback" not in err
    assert len(err.strip().splitlines()) == 1
    assert main(argv + ["--debug"]) == 3
    assert "Traceback" in capsys.readouterr().err


def test_a_bad_value_from_the_library_is_still_exit_2(capsys):
    """Input validation in library code raises UsageError (a ValueError): exit 2, not 3."""
    from harness.errors import UsageError

    assert issubclass(UsageError, ValueError)
    assert main(["history", "--force", "500", "--rpm", "100", "--set", "delta=0"]) == 2
    assert "delta must be > 0" in capsys.readouterr().err


def test_output_dir_whose_parent_is_missing_is_refused(tmp_path, capsys):
    out = tmp_path / "no" / "such" / "dir"
    assert main(["stability", "--forces", "500", "--speeds", "150", "--output-dir", str(out)]) == 2
    assert "does not exist" in capsys.readouterr().err
    assert not (tmp_path / "no").exists()


# --------------------------------------------------------------------------- units in CSVs

def _ramp(path, header, p0, p1, w):
    path.write_text(f"{header}\n0,{p0},{w}\n0.2,{p1},{w}\n")
    return path


def test_csv_units_in_the_header_give_the_same_run(fmu_path, tmp_path):
    """brake_pressure[MPa], disc_speed[rpm] and SI columns are the same inputs."""
    from harness.analysis.history import read_result_csv

    from discbrake7dof.physics import RPM

    si = _ramp(tmp_path / "si.csv", "time,brake_pressure,disc_speed", 1e6, 2e6, 100 * RPM)
    mpa = _ramp(tmp_path / "mpa.csv", "time,brake_pressure[MPa],disc_speed[rpm]", 1, 2, 100)
    for csv in (si, mpa):
        assert main(["history", "--fmu", str(fmu_path), "--inputs", str(csv), "--output-interval",
                     "1e-3", "--output-dir", str(tmp_path / csv.stem)]) == 0
    a = read_result_csv(tmp_path / "si" / "si" / "result.csv")
    b = read_result_csv(tmp_path / "mpa" / "mpa" / "result.csv")
    assert np.array_equal(a["clamp_force"], b["clamp_force"])
    assert np.array_equal(a["a_y1"], b["a_y1"])


def test_a_csv_in_the_wrong_unit_is_refused_naming_the_fix(tmp_path):
    """MPa values under a bare (Pa) header, rpm under a bare (rad/s) one, Pa under [MPa]: each
    refused (UsageError, exit 2 at the CLI) with the header to write; implausible_allowed
    (--allow-implausible) reads them as declared."""
    from harness.units import implausible_allowed, read_signal_csv

    cols = ("time", "brake_pressure", "disc_speed")
    csv = _ramp(tmp_path / "bad.csv", "time,brake_pressure,disc_speed", 1, 2, 10)
    with pytest.raises(UsageError, match=r"brake_pressure\[MPa\]"):
        read_signal_csv(csv, cols)
    with implausible_allowed():
        assert read_signal_csv(csv, cols)["brake_pressure"][-1] == 2.0  # as declared (Pa)
    rpm_as_rad_s = _ramp(tmp_path / "rpm.csv", "time,brake_pressure[MPa],disc_speed", 1, 2, 1500)
    with pytest.raises(UsageError, match=r"disc_speed.*1500 rad/s is not plausible.*did you mean rpm"):
        read_signal_csv(rpm_as_rad_s, cols)
    pa_as_mpa = _ramp(tmp_path / "pa.csv", "time,brake_pressure[MPa],disc_speed[rpm]", 1.5e6, 2e6, 150)
    with pytest.raises(UsageError, match=r"2000000 MPa is not plausible.*did you mean Pa"):
        read_signal_csv(pa_as_mpa, cols)
    good = _ramp(tmp_path / "good.csv", "time,brake_pressure[bar],disc_speed[rpm]", 10, 20, 1500)
    data = read_signal_csv(good, cols)
    assert data["brake_pressure"][-1] == pytest.approx(2e6)


# --------------------------------------------------------------------------- runs that cannot fit

def test_a_run_too_large_to_hold_is_refused_before_it_starts(fmu_path, capsys, tmp_path):
    argv = ["history", "--fmu", str(fmu_path), "--force", "500", "--rpm", "100",
            "--stop-time", "1e6", "--output-interval", "1e-6"]
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert "1e+12 time points" in err and "GiB" in err and "--max-rows" in err
    assert main(argv[:-4] + ["--stop-time", "0.01", "--output-interval", "1e-4", "--max-rows",
                             "50", "--output-dir", str(tmp_path / "x")]) == 2
    assert "101 time points" in capsys.readouterr().err
    assert list(tmp_path.iterdir()) == []  # refused before anything was created


def test_the_python_api_refuses_it_too(fmu_path):
    from harness import simulate
    from harness.errors import UsageError

    with pytest.raises(UsageError, match="time points"):
        simulate(fmu_path, F=500.0, rpm=100.0, stop_time=1e4, output_interval=1e-6)


def test_a_long_single_run_shows_progress(fmu_path, monkeypatch, capsys):
    from harness.simulation import fmu

    monkeypatch.setattr(fmu, "PROGRESS_STEPS", 100)
    fmu.simulate(fmu_path, F=500.0, rpm=100.0, stop_time=0.05, output_interval=1e-4,
                 progress=True)
    assert "FMU run" in capsys.readouterr().err
    fmu.simulate(fmu_path, F=500.0, rpm=100.0, stop_time=0.05, output_interval=1e-4,
                 progress=False)
    assert "FMU run" not in capsys.readouterr().err


# --------------------------------------------------------------------------- extras

@pytest.mark.parametrize("argv, module, extra", [
    (["stability", "--forces", "500", "--speeds", "150", "--time-domain", "--scheduler",
      "dask-local:2"], "distributed", "dask"),
    (["vehicle", "--stop-time", "0.1"], "fmu_manipulation_toolbox", "system"),
])
def test_a_verb_that_needs_a_missing_extra_says_which(argv, module, extra, monkeypatch, tmp_path,
                                                     capsys, fmu_path):
    """Dask and the system tools are extras: without them the verb exits 2 and names the extra."""
    import sys

    for name in [m for m in sys.modules if m == module or m.startswith(module + ".")]:
        monkeypatch.delitem(sys.modules, name)
    monkeypatch.setitem(sys.modules, module, None)  # import of it (or its parts) now fails
    rc = main([argv[0], "--fmu", str(fmu_path), "--output-dir", str(tmp_path / "o"), "--debug",
               *argv[1:]])
    err = capsys.readouterr().err
    assert rc == 2, err
    assert f"pip install 'discbrake7dof[{extra}]'" in err
