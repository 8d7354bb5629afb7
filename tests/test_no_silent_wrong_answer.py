"""No silent wrong answer (issue 18): the user's brake reaches every number, a result folder is
whole or absent, values in the wrong unit are refused at the edge."""
from __future__ import annotations

import importlib
import inspect
import pkgutil
import re
from pathlib import Path

import numpy as np
import pytest

import harness
from discbrake7dof import physics
from discbrake7dof.physics import DEFAULT, Parameters
from harness.analysis import boundary, linear
from harness.cli import main
from harness.errors import UsageError
from harness.parameter_sets import write_ssv

#: a brake unlike the paper's: stiffer caliper, other linings and Stribeck fit
OWN = {"k2": 9.0e5, "m1": 0.30, "mu_c": 0.30, "A_piston": 4.2e-4}
OWN_BRAKE = DEFAULT.with_values(**OWN)


# --------------------------------------------------------------------------- 1. the user's brake

def _modules():
    for pkg in ("harness", "discbrake7dof"):
        root = importlib.import_module(pkg)
        yield root
        for info in pkgutil.walk_packages(root.__path__, prefix=f"{pkg}."):
            if ".fmu_src" in info.name or ".reference" in info.name or info.name.endswith("__main__"):
                continue
            yield importlib.import_module(info.name)


def test_no_function_below_the_edge_defaults_to_the_paper_s_brake():
    """Only harness.api (the documented convenience names) and OperatingPoint.of's explicit
    `parameters=None` may fall back to the paper; nothing else has a Parameters default."""
    offenders = []
    for mod in _modules():
        if mod.__name__ == "harness.api":
            continue
        for name, obj in vars(mod).items():
            targets = [obj]
            if inspect.isclass(obj) and obj.__module__ == mod.__name__:
                targets += [m for m in vars(obj).values() if inspect.isfunction(m)]
                targets.append(obj)  # dataclass fields: the __init__ signature
            for f in targets:
                if not callable(f) or getattr(f, "__module__", None) != mod.__name__:
                    continue
                try:
                    sig = inspect.signature(f)
                except (TypeError, ValueError):
                    continue
                for par in sig.parameters.values():
                    if isinstance(par.default, Parameters):
                        offenders.append(f"{mod.__name__}.{name}({par.name}=...)")
    assert offenders == []


@pytest.mark.parametrize("call", [
    lambda: linear.spectrum(1000.0, 150.0),
    lambda: boundary.critical_force(150.0),
    lambda: boundary.critical_speed(1000.0),
    lambda: physics.equilibrium(1000.0, 10.0),
    lambda: harness.units.force_from_pressure(2e6),
])
def test_a_forgotten_brake_is_a_type_error(call):
    import harness.units  # noqa: F401

    with pytest.raises(TypeError):
        call()


def test_the_public_convenience_names_keep_the_paper_s_brake():
    assert harness.critical_force(150.0) == boundary.critical_force(150.0, p=DEFAULT)
    assert harness.critical_force(150.0, p=OWN_BRAKE) == boundary.critical_force(150.0, p=OWN_BRAKE)


def test_vehicle_critical_speed_is_that_of_the_user_s_brake():
    """closed_loop.onset printed the paper's brake's critical speed for any --parameters."""
    from harness import units
    from harness.analysis import braking
    from harness.simulation import closed_loop

    t = np.linspace(0.0, 2.0, 2001)
    res = np.zeros(len(t), dtype=[("time", float), ("a_y1", float), ("disc_speed", float)])
    res["time"], res["a_y1"], res["disc_speed"] = t, np.sin(2 * np.pi * 78 * t), 10.0 * (1 - t / 2)
    _, _, crit = closed_loop.onset(res, OWN_BRAKE)
    F = units.force_from_pressure(braking.STOP_PRESSURE, OWN_BRAKE)
    assert crit == boundary.critical_speed(F, p=OWN_BRAKE)
    assert crit != closed_loop.onset(res, DEFAULT)[2]


def _critical_lines(text):
    return {float(m.group(1)): float(m.group(2)) for m in
            re.finditer(r"critical force at +([\d.]+) rpm: n>=2: +([\d.]+) N", text)}


@pytest.mark.parametrize("how", ["set", "parameters"])
def test_stability_reports_the_user_s_brake(tmp_path, capsys, how):
    args = ([a for k, v in OWN.items() for a in ("--set", f"{k}={v}")] if how == "set" else
            ["--parameters", str(write_ssv(OWN, tmp_path / "own.ssv"))])
    assert main(["stability", "--forces", "500,1000", "--speeds", "50,150", *args,
                 "--output-dir", str(tmp_path / "s")]) == 0
    got = _critical_lines(capsys.readouterr().out)
    for rpm in (50.0, 150.0):
        assert got[rpm] == pytest.approx(boundary.critical_force(rpm, 2, p=OWN_BRAKE), abs=0.06)
        assert abs(got[rpm] - boundary.critical_force(rpm, 2, p=DEFAULT)) > 1.0
    # the pressure axis of grid.csv is the brake's own piston area
    text = (tmp_path / "s" / "grid.csv").read_text()
    assert "pressure" in text.splitlines()[0]


@pytest.fixture(scope="module")
def baked_fmu(tmp_path_factory):
    """An FMU with the user's brake baked in (build_fmu.py --parameters)."""
    from harness.building.pythonfmu import build_fmu

    d = tmp_path_factory.mktemp("baked")
    return build_fmu(d / "Own.fmu", parameter_set=write_ssv(OWN, d / "own.ssv"))


def test_a_baked_fmu_is_analysed_as_the_brake_it_carries(baked_fmu, tmp_path, capsys):
    """--fmu Own.fmu (built with a parameter set) without --set: the eigenvalues, the boundary
    and the FMU runs are all that brake, not the paper's."""
    from harness.simulation.fmu import fmu_brake

    assert fmu_brake(baked_fmu) == OWN_BRAKE
    assert main(["stability", "--fmu", str(baked_fmu), "--forces", "1000", "--speeds", "150",
                 "--output-dir", str(tmp_path / "s")]) == 0
    got = _critical_lines(capsys.readouterr().out)
    assert got[150.0] == pytest.approx(boundary.critical_force(150.0, 2, p=OWN_BRAKE), abs=0.06)


def test_start_values_carry_the_whole_brake(baked_fmu):
    """The FMU runs the brake the analysis sees even when it was built with another one: the
    paper's brake through the baked FMU gives the paper's FMU's numbers."""
    from harness import OperatingPoint
    from harness.simulation.fmu import FMURunner

    op = OperatingPoint.of(F=1000.0, rpm=150.0, parameters=DEFAULT)
    assert {k: op.start_values()[k] for k in OWN} == {k: getattr(DEFAULT, k) for k in OWN}
    with FMURunner(baked_fmu) as r:
        res = r.run(op.start_values(), stop_time=0.05, output_interval=1e-3,
                    outputs=["clamp_force"])
    assert res["clamp_force"][-1] == pytest.approx(1000.0)  # the paper's A_piston, not 4.2e-4


def test_history_of_another_brake_is_not_named_paper(tmp_path, fmu_path):
    assert main(["history", "--fmu", str(fmu_path), "--set", "k2=900000", "--stop-time", "0.05",
                 "--output-dir", str(tmp_path / "h")]) == 0
    names = sorted(p.name for p in (tmp_path / "h").iterdir() if not p.name.startswith("."))
    assert names and not any(n.startswith("paper_") for n in names)


# --------------------------------------------------------------------------- 2. whole or absent

def _snapshot(folder: Path) -> dict:
    return {str(p.relative_to(folder)): p.read_bytes() for p in sorted(folder.rglob("*"))
            if p.is_file()}


def _no_staging_left(parent: Path):
    assert [p.name for p in parent.iterdir() if ".partial-" in p.name or ".old-" in p.name] == []


@pytest.mark.parametrize("interrupt", [KeyboardInterrupt, RuntimeError, UsageError])
def test_a_run_that_does_not_finish_leaves_the_folder_as_it_was(tmp_path, monkeypatch, capsys,
                                                                interrupt):
    d = tmp_path / "D"
    base = ["stability", "--forces", "500,1000", "--speeds", "50,150", "--output-dir", str(d)]
    assert main(base) == 0
    before = _snapshot(d)
    assert "grid.csv" in before and "boundary.png" in before
    from harness.presentation import stability_plots

    def broken(*a, **k):  # after grid.csv and the maps were written
        raise interrupt("stop here")

    monkeypatch.setattr(stability_plots, "plot_boundary", broken)
    # drawn in this process, where the exception is raised as it is (a figure that fails in
    # the renderer is exit 3: tests/test_render.py)
    monkeypatch.setenv("DISCBRAKE_SERIAL_FIGURES", "1")
    rc = main(base + ["--set", "k2=900000"])
    assert rc == {KeyboardInterrupt: 130, RuntimeError: 3, UsageError: 2}[interrupt]
    assert _snapshot(d) == before
    _no_staging_left(tmp_path)


def test_a_finished_run_replaces_the_whole_earlier_result(tmp_path, capsys):
    d = tmp_path / "D"
    assert main(["stability", "--forces", "500,1000", "--speeds", "50,150", "--output-dir",
                 str(d)]) == 0
    assert (d / "table3_differences.csv").is_file()  # the paper's cells are on this grid
    first = _snapshot(d)
    # a grid without the paper's cells writes no table3_differences.csv: the old one goes
    assert main(["stability", "--forces", "510", "--speeds", "55", "--set", "k2=900000",
                 "--output-dir", str(d)]) == 0
    assert not (d / "table3_differences.csv").exists()
    assert (d / "grid.csv").read_bytes() != first["grid.csv"]
    _no_staging_left(tmp_path)


def test_the_user_s_own_files_in_the_folder_stay(tmp_path, capsys):
    d = tmp_path / "D"
    d.mkdir()
    (d / "notes.txt").write_text("mine")
    assert main(["stability", "--forces", "500", "--speeds", "50", "--output-dir", str(d)]) == 0
    assert main(["stability", "--forces", "510", "--speeds", "55", "--output-dir", str(d)]) == 0
    assert (d / "notes.txt").read_text() == "mine" and (d / "grid.csv").is_file()
    assert "55" in (d / "grid.csv").read_text()
    # the manifest, written last, lists this run's files and not the user's
    import json

    entries = json.loads((d / ".discbrake-result.json").read_text())["entries"]
    assert "grid.csv" in entries and "notes.txt" not in entries
    assert set(entries) == {p.name for p in d.iterdir()} - {"notes.txt", ".discbrake-result.json"}


def test_a_result_folder_gets_the_usual_mode(tmp_path, capsys):
    import os
    import stat

    umask = os.umask(0o022)
    try:
        assert main(["stability", "--forces", "500", "--speeds", "50", "--output-dir",
                     str(tmp_path / "D")]) == 0
    finally:
        os.umask(umask)
    assert stat.S_IMODE((tmp_path / "D").stat().st_mode) == 0o755


def test_wrote_lines_name_the_final_paths(tmp_path, capsys):
    d = tmp_path / "D"
    assert main(["stability", "--forces", "500", "--speeds", "50", "--output-dir", str(d)]) == 0
    wrote = [line.split(" ", 1)[1] for line in capsys.readouterr().out.splitlines()
             if line.startswith("wrote ")]
    assert wrote and all(Path(w).parent == d and Path(w).is_file() for w in wrote)


def test_a_failed_calibration_leaves_no_parameter_set(tmp_path, monkeypatch, capsys):
    """A calibrate that fails after its files were written must not leave a calibration.ssv
    that a later --parameters would read as good."""
    from harness.presentation import calibration_plots

    obs = tmp_path / "obs.csv"
    obs.write_text("pressure[MPa],speed[km/h],noise\n2.0,3,1\n0.5,30,0\n")

    def broken(*a, **k):
        raise RuntimeError("plot failed")

    monkeypatch.setattr(calibration_plots, "plot_calibration", broken)
    out = tmp_path / "cal"
    assert main(["calibrate", str(obs), "--free", "A_piston", "--output-dir", str(out)]) == 3
    assert not out.exists()
    _no_staging_left(tmp_path)


# --------------------------------------------------------------------------- 3. units at the edge

@pytest.mark.parametrize("argv, needle", [
    (["stability", "--pressures", "1500000,2000000"], "1500000 MPa is not plausible.*did you mean Pa"),
    (["stability", "--forces", "5e8"], "500000000 N is not plausible"),
    (["history", "--force", "1e12", "--rpm", "150"], "1e\\+12 N is not plausible"),
    (["history", "--pressure", "1.5e6", "--rpm", "150"], "did you mean Pa"),
    (["history", "--pressure", "150", "--rpm", "150"], "did you mean bar"),
    (["stability", "--speeds", "150000"], "150000 rpm is not plausible"),
    (["stability", "--set", "k2=7.5e12"], "k2 = 7.5e\\+12 is not plausible"),
    (["stability", "--set", "mu_c=27"], "did you mean percent"),
])
def test_values_in_the_wrong_unit_are_refused(tmp_path, capsys, argv, needle):
    out = tmp_path / "o"
    assert main(argv + ["--output-dir", str(out)]) == 2
    err = capsys.readouterr().err
    assert re.search(needle, err), err
    assert "--allow-implausible" in err
    assert not out.exists()


def test_allow_implausible_runs_it_anyway(tmp_path, capsys):
    assert main(["stability", "--forces", "6e4", "--speeds", "150", "--allow-implausible",
                 "--output-dir", str(tmp_path / "o")]) == 0
    assert (tmp_path / "o" / "grid.csv").is_file()


def test_history_inputs_in_pa_under_an_mpa_header_are_refused(tmp_path, fmu_path, capsys):
    csv = tmp_path / "in.csv"
    csv.write_text("time,brake_pressure[MPa],disc_speed[rpm]\n0,1500000,150\n1,2000000,150\n")
    assert main(["history", "--fmu", str(fmu_path), "--inputs", str(csv), "--output-dir",
                 str(tmp_path / "h")]) == 2
    assert "did you mean Pa" in capsys.readouterr().err
    assert not (tmp_path / "h").exists()


def test_friction_in_percent_is_refused(tmp_path, capsys):
    csv = tmp_path / "mu.csv"
    rows = "\n".join(f"{v},{100 * physics.stribeck_mu(v * physics.RPM, DEFAULT):.3f}"
                     for v in np.linspace(1, 300, 40))
    csv.write_text("rpm,mu\n" + rows + "\n")
    assert main(["fit-friction", str(csv), "--fix", "delta=1", "--output-dir",
                 str(tmp_path / "f")]) == 2
    assert "did you mean percent" in capsys.readouterr().err
    assert not (tmp_path / "f").exists()


def test_an_fmu_option_that_is_not_an_fmu_is_exit_2(tmp_path, capsys):
    data = tmp_path / "data.csv"
    data.write_text("rpm,mu\n1,0.4\n")
    assert main(["history", "--fmu", str(data), "--force", "500", "--rpm", "50"]) == 2
    assert "not an FMU" in capsys.readouterr().err


# --------------------------------------------------------------------------- 4. edges users meet

def test_a_fitted_delta_below_1_is_an_answer_not_an_internal_error(tmp_path, capsys):
    """delta < 1 (infinite slope of mu at zero slip): stability runs with its boundary to 0 rpm."""
    assert main(["stability", "--set", "delta=0.8", "--forces", "500,1000", "--speeds", "15,150",
                 "--output-dir", str(tmp_path / "s")]) == 0
    fb = boundary.force_boundary([0.0, 15.0], p=DEFAULT.with_values(delta=0.8))
    assert np.all(np.isfinite(fb.critical[2])) and fb.critical[2][0] < fb.critical[2][1]


def test_zero_speed_is_one_answer(fmu_path):
    """At 0 rpm with a clamp force the linings stick: the grid, the FMU's live outputs and the
    time domain all call it stable (the grid called it unstable before)."""
    from harness.simulation.fmu import simulate

    s = linear.spectrum(1000.0, 0.0, DEFAULT)
    res = simulate(fmu_path, F=1000.0, rpm=0.0, stop_time=0.2, output_interval=1e-3,
                   outputs=["n_unstable", "growth_rate", "unstable_frequency", "stuck1"])
    assert s.n_unstable == 0 == res["n_unstable"][-1]
    assert s.growth_rate == pytest.approx(res["growth_rate"][-1], rel=1e-8)
    assert res["unstable_frequency"][-1] == 0.0 and res["stuck1"][-1] == 1
    # the boundary curve's end at 0 rpm is the sliding limit: finite, below the 15 rpm one
    assert 0 < boundary.critical_force(0.0, p=DEFAULT) < boundary.critical_force(15.0, p=DEFAULT)


def test_spreadsheet_csvs_are_read(tmp_path, capsys):
    """A UTF-8 BOM, ';' separators with decimal commas, yes/no noise verdicts, disc_speed[rpm]
    in fit-friction: read as the plain CSV they stand for."""
    from harness.analysis import friction_fit as ff
    from harness.analysis.calibration import read_observations

    rows = [(float(v), physics.stribeck_mu(float(v) * physics.RPM, DEFAULT))
            for v in np.linspace(5, 350, 30)]
    plain = tmp_path / "plain.csv"
    plain.write_text("rpm,mu\n" + "".join(f"{v!r},{m!r}\n" for v, m in rows))
    excel = tmp_path / "excel.csv"
    excel.write_bytes("\ufeffdisc_speed[rpm];mu\n".encode("utf-8") + "".join(
        f"{v!r};{m!r}\n".replace(".", ",") for v, m in rows).encode())
    a, b = ff.read_friction_csv(plain, DEFAULT), ff.read_friction_csv(excel, DEFAULT)
    np.testing.assert_array_equal(a.speed, b.speed)
    np.testing.assert_array_equal(a.mu, b.mu)
    obs = tmp_path / "obs.csv"
    obs.write_text("pressure[MPa];speed[km/h];noise\n1,5;3;yes\n0,5;30;No\n0,5;10;false\n")
    o = read_observations(obs)
    assert [x.noise for x in o] == [True, False, False] and o[0].pressure == 1.5e6
    bad = tmp_path / "bad.csv"
    bad.write_text("pressure[MPa],speed[km/h],noise\n1.5,3,maybe\n")
    with pytest.raises(UsageError, match="yes/no"):
        read_observations(bad)


def test_a_closed_pipe_ends_quietly(tmp_path):
    """discbrake stability | head -1: no traceback, no 'internal error', exit 141 (SIGPIPE)."""
    import os
    import subprocess
    import sys

    proc = subprocess.Popen([sys.executable, "-m", "harness", "stability", "--forces", "500",
                             "--speeds", "15:300:40", "--output-dir", str(tmp_path / "s")],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, cwd=tmp_path,
                            env={**os.environ, "PYTHONUNBUFFERED": "1"})
    proc.stdout.readline()
    proc.stdout.close()  # the reader goes away
    err = proc.stderr.read().decode()
    assert proc.wait(timeout=120) == 141, err
    assert "Traceback" not in err and "internal error" not in err
    assert not (tmp_path / "s").exists()


def test_validate_of_a_missing_fmu_creates_nothing(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    import harness.paths

    monkeypatch.setattr(harness.paths, "ARTIFACTS", tmp_path / "artifacts")
    assert main(["validate", "nosuch.fmu"]) == 2
    assert "does not exist" in capsys.readouterr().err
    assert list(tmp_path.iterdir()) == []


def test_help_texts_name_no_literal_verb_and_list_csv_columns(capsys):
    from harness.cli import build_parser

    sub = next(a for a in build_parser()._actions if a.__class__.__name__ == "_SubParsersAction")
    for verb, parser in sub.choices.items():
        assert not (parser.description or "").startswith("``"), verb
    for verb, column in (("calibrate", "noise (1/0, yes/no"), ("fit-friction", "disc_speed[rpm]"),
                         ("history", "brake_pressure[MPa]")):
        text = " ".join(sub.choices[verb].format_help().split())
        assert column in text, verb


# --------------------------------------------------------------------------- what the data cannot tell

def test_calibrate_names_the_combination_noise_verdicts_determine(tmp_path, capsys):
    """From noise verdicts alone only A_piston * delta_mu is determined (issue 17 item 4)."""
    import json

    obs = tmp_path / "obs.csv"
    obs.write_text("pressure[MPa],speed[km/h],noise\n1.5,3,1\n0.5,30,0\n1.0,10,0\n")
    out = tmp_path / "cal"
    assert main(["calibrate", str(obs), "--free", "A_piston,delta_mu", "--output-dir",
                 str(out)]) == 0
    text = capsys.readouterr().out
    assert "only the combination A_piston * delta_mu is determined" in text
    ident = json.loads((out / "calibration.json").read_text())["identifiability"]
    assert ident["condition_number"] > 1e6 and ident["undetermined"]
    # one free parameter: determined, nothing to warn about unless it ends at a bound
    assert main(["calibrate", str(obs), "--free", "A_piston", "--output-dir",
                 str(tmp_path / "one")]) == 0
    assert "do not tell apart" not in capsys.readouterr().out


def test_fit_friction_reports_correlation_and_what_the_data_cannot_tell(tmp_path, capsys):
    import json

    from harness.analysis import friction_fit as ff

    # speeds only well above the Stribeck speed: mu_c and delta_mu hardly separate
    v = np.linspace(250, 400, 25)
    rng = np.random.default_rng(1)
    mu = [physics.stribeck_mu(x * physics.RPM, DEFAULT) + rng.normal(0, 0.002) for x in v]
    csv = tmp_path / "mu.csv"
    csv.write_text("rpm,mu\n" + "".join(f"{a!r},{b!r}\n" for a, b in zip(v.tolist(), mu)))
    fit = ff.fit_stribeck(ff.read_friction_csv(csv, DEFAULT), {"delta": 1.0})
    C = fit.covariance
    np.testing.assert_allclose(fit.correlation, C / np.sqrt(np.outer(np.diag(C), np.diag(C))))
    assert any("correlated" in w for w in fit.warnings())
    assert main(["fit-friction", str(csv), "--fix", "delta=1", "--output-dir",
                 str(tmp_path / "f")]) == 0
    assert "warning:" in capsys.readouterr().out
    rec = json.loads((tmp_path / "f" / "friction_fit.json").read_text())
    assert rec["condition_number"] == pytest.approx(fit.condition_number)
    assert rec["warnings"] == fit.warnings()


def test_a_fitted_delta_below_1_is_said(tmp_path):
    from harness.analysis import friction_fit as ff

    p = DEFAULT.with_values(delta=0.7)
    v = np.linspace(2, 400, 60)
    csv = tmp_path / "mu.csv"
    csv.write_text("rpm,mu\n" + "".join(f"{a!r},{physics.stribeck_mu(a * physics.RPM, p)!r}\n"
                                        for a in v.tolist()))
    fit = ff.fit_stribeck(ff.read_friction_csv(csv, DEFAULT))
    assert fit.parameters["delta"] == pytest.approx(0.7, rel=1e-4)
    assert any("< 1" in w and "--fix delta=1" in w for w in fit.warnings())
