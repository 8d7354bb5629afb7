"""The shared options (harness/options.py) against their documented behaviour (issue 23 s.7).

Units at the edge: MPa, km/h with --rolling-radius, rpm; grids as lists and inclusive
ranges; the argparse types' refusals; the output folder checks; the run's brake, settings and
operating point read back once. Every expected number is computed here from the unit
definitions (1 rpm = 2 pi / 60 rad/s, 1 km/h = 1 / 3.6 m/s), not copied from the code.
FMU-free and fast: the design mutation suite runs them once per mutant.
"""
from __future__ import annotations

import argparse
import math
import os
import zipfile
from pathlib import Path

import pytest

from discbrake7dof.physics import DEFAULT

from harness import options, paths
from harness.errors import UsageError

RAD_PER_RPM = 2.0 * math.pi / 60.0


def rpm_of_kmh(v, radius):
    return v / 3.6 / radius / RAD_PER_RPM


def _parser(*parents, settings_apply=None):
    p = argparse.ArgumentParser(parents=list(parents))
    p.set_defaults(settings_apply=settings_apply or {}, verb="test")
    return p


FULL = (options.COMMON, options.OUTPUT, options.BRAKE_FMU, options.PARAMETERS, options.POINT,
        options.GRID, options.RADIUS)


def parse(*argv, settings_apply=None):
    return _parser(*FULL, settings_apply=settings_apply).parse_args(
        options.join_negative_values(list(argv), {"--speeds", "--speeds-kmh", "--forces", "--rpm"}))


# --------------------------------------------------------------------------- types

def test_number_and_its_refusals():
    assert options.number("2.5") == 2.5 and options.number("-3", minimum=None) == -3.0
    assert options.number("0", minimum=0.0) == 0.0
    with pytest.raises(argparse.ArgumentTypeError, match=r"--x must be >= 0 MPa, got -1"):
        options.number("-1", "--x", "MPa", 0.0)
    with pytest.raises(argparse.ArgumentTypeError, match=r"--x must be > 0 m, got 0"):
        options.number("0", "--x", "m", 0.0, strict=True)
    assert options.number("1e-9", "--x", "m", 0.0, strict=True) == 1e-9
    with pytest.raises(argparse.ArgumentTypeError, match=r"'abc' is not a number \(--x in MPa\)"):
        options.number("abc", "--x", "MPa")
    with pytest.raises(argparse.ArgumentTypeError, match=r"'abc' is not a number \(value in SI\)"):
        options.number("abc")
    for text in ("nan", "inf", "-inf"):
        with pytest.raises(argparse.ArgumentTypeError, match=r"is not a finite number \(--y N\)"):
            options.number(text, "--y", "N")


def test_quantity_and_positive_int():
    q = options.quantity("--force", "N", 0.0)
    assert q("12.5") == 12.5 and q.__name__ == "--force"
    with pytest.raises(argparse.ArgumentTypeError, match=">= 0 N"):
        q("-1")
    s = options.quantity("--r", "m", 0.0, strict=True)
    with pytest.raises(argparse.ArgumentTypeError, match="> 0 m"):
        s("0")
    n = options.positive_int("--workers")
    assert n("1") == 1 and n("7") == 7 and n.__name__ == "--workers"
    with pytest.raises(argparse.ArgumentTypeError, match="--workers must be >= 1, got 0"):
        n("0")
    with pytest.raises(argparse.ArgumentTypeError, match=r"--workers must be a whole number, got '1.5'"):
        n("1.5")


def test_parse_values_lists_ranges_and_mixes():
    assert options.parse_values("300,500,1000", "force", "N") == [300.0, 500.0, 1000.0]
    assert options.parse_values(" 1 2\t3 ", "force", "N") == [1.0, 2.0, 3.0]
    assert options.parse_values("0:300:7", "speed", "rpm") == [0.0, 50.0, 100.0, 150.0, 200.0,
                                                                250.0, 300.0]
    assert options.parse_values("0:100:5,150", "speed", "rpm") == [0, 25, 50, 75, 100, 150]
    assert options.parse_values("7:9:1", "speed", "rpm") == [7.0]
    assert options.parse_values("10:0:3", "speed", "rpm") == [10.0, 5.0, 0.0]
    assert options.parse_values("-50,50", "speed", "rpm", None) == [-50.0, 50.0]
    assert options.parse_values("-2:2:3", "speed", "rpm", None) == [-2.0, 0.0, 2.0]


@pytest.mark.parametrize("text, message", [
    ("", "empty list: give at least one force in N, e.g. --forces 1,2"),
    (" , ", "empty list"),
    ("1:2:x", "range '1:2:x': the count 'x' must be a whole number (start:stop:num)"),
    ("1:2:0", "range '1:2:0': num must be >= 1"),
    ("1:2:-3", "num must be >= 1"),
    ("a:2:3", "'a' is not a number (force in N)"),
    ("1:b:3", "'b' is not a number"),
    ("5,-1", "force -1 N is below 0 N"),
    ("-4:4:3", "force -4 N is below 0 N"),
    ("x", "'x' is not a number"),
])
def test_parse_values_refusals(text, message):
    with pytest.raises(argparse.ArgumentTypeError) as e:
        options.parse_values(text, "force", "N", 0.0, "--forces 1,2")
    assert message in str(e.value)


def test_parse_values_empty_without_example_and_a_minimum_of_its_own():
    with pytest.raises(argparse.ArgumentTypeError) as e:
        options.parse_values("", "speed", "rpm")
    assert str(e.value) == "empty list: give at least one speed in rpm"
    assert options.parse_values("0", "x", "u", 0.0) == [0.0]
    with pytest.raises(argparse.ArgumentTypeError, match="x 1 u is below 2 u"):
        options.parse_values("3,1", "x", "u", 2.0)
    t = options.values_type("speed", "rpm", None, "--speeds 1")
    assert t("-5,5") == [-5.0, 5.0] and t.__name__ == "speed list"


def test_setting_parses_name_value():
    assert options._setting("k2=9.1e5") == ("k2", 9.1e5)
    assert options._setting(" k2 = 910000 ") == ("k2", 910000.0)
    assert options._setting("start_at_equilibrium=true") == ("start_at_equilibrium", "true")
    assert options._setting("max_step = 1e-5") == ("max_step", "1e-5")
    for bad in ("k2", "=3", " =3"):
        with pytest.raises(argparse.ArgumentTypeError, match="expected NAME=VALUE"):
            options._setting(bad)
    with pytest.raises(argparse.ArgumentTypeError, match=r"'x' is not a number \(k2"):
        options._setting("k2=x")


def test_join_negative_values():
    j = options.join_negative_values
    vo = {"--speeds", "--rpm"}
    assert j(["--speeds", "-50,50", "--rpm", "-.5"], vo) == ["--speeds=-50,50", "--rpm=-.5"]
    assert j(["--speeds", "50", "--x", "-5"], vo) == ["--speeds", "50", "--x", "-5"]
    assert j(["--speeds", "-a"], vo) == ["--speeds", "-a"]
    assert j(["--speeds"], vo) == ["--speeds"]
    assert j(["a", "--rpm", "-1", "b"], vo) == ["a", "--rpm=-1", "b"]


# --------------------------------------------------------------------------- parsers

def test_parent_parsers_defaults_and_units():
    a = parse()
    assert a.overrides == [] and a.parameters is None and a.fmu is None and a.output_dir is None
    assert a.rolling_radius == options.ROLLING_RADIUS
    assert not a.no_progress and not a.debug and not a.allow_implausible
    for name in ("force", "pressure", "rpm", "speed_kmh", "forces", "pressures", "speeds", "speeds_kmh"):
        assert getattr(a, name) is None
    b = parse("--force", "800", "--rpm", "-30", "--rolling-radius", "0.3", "--set", "k2=9e5",
              "--set", "c6=60", "--allow-implausible", "--no-progress", "--debug")
    assert (b.force, b.rpm, b.rolling_radius) == (800.0, -30.0, 0.3)
    assert b.overrides == [("k2", 9e5), ("c6", 60.0)]
    assert b.allow_implausible and b.no_progress and b.debug
    with pytest.raises(SystemExit):
        parse("--force", "1", "--pressure", "1")
    with pytest.raises(SystemExit):
        parse("--rpm", "1", "--speed-kmh", "1")
    with pytest.raises(SystemExit):
        parse("--forces", "1", "--pressures", "1")
    with pytest.raises(SystemExit):
        parse("--speeds", "1", "--speeds-kmh", "1")
    with pytest.raises(SystemExit):
        parse("--rolling-radius", "0")
    with pytest.raises(SystemExit):
        parse("--force", "-1")
    with pytest.raises(SystemExit):
        parse("--pressures", "-1")
    assert parse("--speeds", "-5,5").speeds == [-5.0, 5.0]
    assert parse("--speeds-kmh", "-5,5").speeds_kmh == [-5.0, 5.0]


def test_workers_brake_pressure_and_span():
    w = _parser(options.WORKERS).parse_args(["--workers", "3", "--scheduler", "serial"])
    assert (w.workers, w.scheduler) == (3, "serial")
    d = _parser(options.WORKERS).parse_args([])
    assert d.workers is None and d.scheduler is None
    with pytest.raises(SystemExit):
        _parser(options.WORKERS).parse_args(["--workers", "0"])
    p = argparse.ArgumentParser()
    options.brake_pressure(p, 2.5e6)
    assert p.parse_args([]).pressure == 2.5
    assert p.parse_args(["--pressure", "1.5"]).pressure == 1.5
    with pytest.raises(SystemExit):
        p.parse_args(["--pressure", "0"])
    s = _parser(options.span(2.0, 5e-4)).parse_args([])
    assert (s.stop_time, s.output_interval, s.max_rows) == (2.0, 5e-4, options.DEFAULT_MAX_ROWS)
    s = _parser(options.span()).parse_args(["--stop-time", "1", "--output-interval", "1e-3",
                                            "--max-rows", "10"])
    assert (s.stop_time, s.output_interval, s.max_rows) == (1.0, 1e-3, 10)
    assert _parser(options.span()).parse_args([]).stop_time == 3.0
    for bad in (["--stop-time", "0"], ["--output-interval", "0"], ["--max-rows", "0"]):
        with pytest.raises(SystemExit):
            _parser(options.span()).parse_args(bad)


def test_span_help_states_the_defaults():
    text = " ".join(_parser(options.span(2.0, 5e-4)).format_help().split())
    assert "(default 2)" in text and "(default 0.0005)" in text
    text = " ".join(_parser(options.span(None)).format_help().split())
    assert "end of each run [s] --output-interval" in text


# --------------------------------------------------------------------------- grid and points

def test_grid_converts_pressures_and_kmh_with_the_rolling_radius():
    p = DEFAULT.with_values(A_piston=4e-4)
    a = parse("--pressures", "1,2.5", "--speeds-kmh", "3,36", "--rolling-radius", "0.25")
    forces, speeds = options.grid(a, [7.0], [8.0], p)
    assert forces == pytest.approx([1e6 * 4e-4, 2.5e6 * 4e-4], rel=1e-14)
    assert speeds == pytest.approx([rpm_of_kmh(3, 0.25), rpm_of_kmh(36, 0.25)], rel=1e-12)
    # another radius gives other speeds (--rolling-radius is not ignored)
    b = parse("--speeds-kmh", "36", "--rolling-radius", "0.5")
    assert options.grid(b, [7.0], [8.0], p)[1] == pytest.approx([rpm_of_kmh(36, 0.5)], rel=1e-12)
    c = parse("--forces", "300,500", "--speeds", "-15,150")
    assert options.grid(c, [7.0], [8.0], p) == ([300.0, 500.0], [-15.0, 150.0])
    d = parse()
    forces, speeds = options.grid(d, [7, 9], [8], p)
    assert (forces, speeds) == ([7.0, 9.0], [8.0]) and all(isinstance(x, float) for x in forces + speeds)


def test_sweep_points_single_values_win_over_the_defaults():
    p = DEFAULT.with_values(A_piston=5e-4)
    a = parse("--pressure", "2", "--speed-kmh", "10", "--rolling-radius", "0.4")
    forces, speeds = options.sweep_points(a, p, 1000.0, 150.0)
    assert forces == pytest.approx([2e6 * 5e-4], rel=1e-14)
    assert speeds == pytest.approx([rpm_of_kmh(10, 0.4)], rel=1e-12)
    b = parse("--force", "700", "--rpm", "40")
    assert options.sweep_points(b, p, 1000.0, 150.0) == ([700.0], [40.0])
    c = parse("--speeds-kmh", "10,20", "--rolling-radius", "0.4")
    forces, speeds = options.sweep_points(c, p, 1000.0, 150.0)
    assert forces == [1000.0] and speeds == pytest.approx([rpm_of_kmh(10, 0.4), rpm_of_kmh(20, 0.4)])
    d = parse()
    assert options.sweep_points(d, p, 1000.0, 150.0) == ([1000.0], [150.0])
    e = parse("--pressures", "1", "--speed-kmh", "5")  # default radius
    assert options.sweep_points(e, p, 1000.0, 150.0)[1] == pytest.approx(
        [rpm_of_kmh(5, options.ROLLING_RADIUS)])


@pytest.mark.parametrize("argv, message", [
    (("--force", "1", "--forces", "1,2"), "give the load as one value"),
    (("--pressure", "1", "--forces", "1,2"), "give the load as one value"),
    (("--force", "1", "--pressures", "1,2"), "give the load as one value"),
    (("--rpm", "1", "--speeds", "1,2"), "give the speed as one value"),
    (("--speed-kmh", "1", "--speeds", "1,2"), "give the speed as one value"),
    (("--rpm", "1", "--speeds-kmh", "1,2"), "give the speed as one value")])
def test_sweep_points_refuses_one_value_and_a_list(argv, message):
    with pytest.raises(UsageError, match=message):
        options.sweep_points(parse(*argv), DEFAULT, 1000.0, 150.0)


def test_operating_point_from_pressure_and_kmh():
    a = parse("--pressure", "3", "--speed-kmh", "20", "--rolling-radius", "0.3",
              "--set", "A_piston=4e-4")
    op = options.operating_point(a)
    assert op.F == pytest.approx(3e6 * 4e-4, rel=1e-14)
    assert op.Omega == pytest.approx(20 / 3.6 / 0.3, rel=1e-12)
    assert op.parameters.A_piston == 4e-4
    b = parse("--force", "900", "--rpm", "60")
    op = options.operating_point(b)
    assert (op.F, op.Omega) == (900.0, pytest.approx(60 * RAD_PER_RPM))
    assert options.operating_point(parse(), required=False) is None
    with pytest.raises(UsageError, match="give the load with --force N or --pressure MPa"):
        options.operating_point(parse("--rpm", "60"))
    with pytest.raises(UsageError, match="give the disc speed with --rpm or --speed-kmh"):
        options.operating_point(parse("--force", "60"))
    with pytest.raises(UsageError, match="give the load"):
        options.operating_point(parse(), required=True)
    with pytest.raises(UsageError, match="give the disc speed"):
        options.operating_point(parse("--pressure", "1"), required=False)
    with pytest.raises(UsageError, match="give the load"):
        options.operating_point(parse("--speed-kmh", "1"), required=False)


def test_operating_point_carries_the_settings():
    a = parse("--force", "900", "--rpm", "60", "--set", "start_at_equilibrium=1",
              settings_apply=options.ALL_SETTINGS)
    op = options.operating_point(a)
    assert op.settings == {"start_at_equilibrium": True}
    assert options.fmu_settings(a) == {"start_at_equilibrium": True}
    assert options.overrides(a) == {"start_at_equilibrium": True}


# --------------------------------------------------------------------------- the brake

def test_brake_parameters_overrides_and_settings():
    a = parse("--set", "k2=9.1e5", "--set", "c6=60")
    assert options.brake_parameters(a) == DEFAULT.with_values(k2=9.1e5, c6=60.0)
    assert options.overrides(a) == {"k2": 9.1e5, "c6": 60.0}
    assert options.fmu_settings(a) == {}
    assert options.brake(a) is options.brake(a)  # resolved once
    assert options.brake_parameters(parse()) == DEFAULT


def test_a_setting_a_verb_cannot_honour_is_refused():
    with pytest.raises(UsageError, match="max_step does not apply"):
        options.brake(parse("--set", "max_step=1e-5"))
    a = parse("--set", "max_step=1e-5", settings_apply=options.MAX_STEP_ONLY)
    assert options.fmu_settings(a) == {"max_step": 1e-5}
    with pytest.raises(UsageError, match="start_at_equilibrium does not apply"):
        options.brake(parse("--set", "start_at_equilibrium=1", settings_apply=options.MAX_STEP_ONLY))
    assert set(options.ALL_SETTINGS) == {"max_step", "start_at_equilibrium"}


def test_check_plausible_names_the_option():
    options.check_plausible(parse("--pressure", "25", "--rpm", "3000"))
    options.check_plausible(parse("--pressures", "1,2", "--speeds", "-3000,3000", "--force", "1"))
    options.check_plausible(parse("--forces", "0,50000", "--speed-kmh", "-400"))
    cases = [(("--pressure", "26"), "--pressure"), (("--pressures", "1,30"), "--pressures"),
             (("--force", "60000"), "--force"), (("--forces", "1,60000"), "--forces"),
             (("--rpm", "3001"), "--rpm"), (("--speeds", "1,-4000"), "--speeds"),
             (("--speed-kmh", "500"), "--speed-kmh"), (("--speeds-kmh", "5,500"), "--speeds-kmh")]
    for argv, option in cases:
        with pytest.raises(UsageError) as e:
            options.check_plausible(parse(*argv))
        assert str(e.value).startswith(option + ":")
        options.check_plausible(parse(*argv, "--allow-implausible"))
    with pytest.raises(UsageError, match=r"--set m1: parameter m1 = 5000 is not plausible"):
        options.check_plausible(parse("--set", "m1=5000"))
    options.check_plausible(parse("--set", "m1=5000", "--allow-implausible"))
    options.check_plausible(parse("--set", "max_step=1"))  # a setting: checked elsewhere
    options.check_plausible(argparse.Namespace())


# --------------------------------------------------------------------------- paths

def test_unwritable(tmp_path):
    assert options.unwritable(tmp_path / "out") is None
    assert options.unwritable(tmp_path / "a" / "b" / "out", create_parents=True) is None
    why = options.unwritable(tmp_path / "a" / "out")
    assert why == f"its parent folder {tmp_path / 'a'} does not exist (nothing was created)"
    assert not (tmp_path / "a").exists()
    (tmp_path / "env.csv").write_text("x")
    assert options.unwritable(tmp_path / "env.csv" / "out") == f"{tmp_path / 'env.csv'} is a file, not a folder"
    assert options.unwritable(tmp_path / "env.csv" / "x" / "out", create_parents=True) == \
        f"{tmp_path / 'env.csv'} is a file, not a folder"
    why = options.unwritable(Path("/sys/out"))
    assert why is not None and "/sys" in why
    why = options.unwritable(Path("/proc/out"))
    assert why is not None and "/proc" in why


def test_result_path_and_output_dir(tmp_path, monkeypatch):
    a = parse("--output-dir", str(tmp_path / "res"))
    assert options.result_path(a, "modes") == tmp_path / "res"
    (tmp_path / "f").write_text("")
    with pytest.raises(UsageError, match=r"--output-dir .*f is a file, not a folder"):
        options.result_path(parse("--output-dir", str(tmp_path / "f")), "modes")
    with pytest.raises(UsageError, match=r"--output-dir .*: its parent folder"):
        options.result_path(parse("--output-dir", str(tmp_path / "no" / "res")), "modes")
    monkeypatch.setattr(paths, "ARTIFACTS", tmp_path / "artifacts")
    assert options.result_path(parse(), "modes") == tmp_path / "artifacts" / "modes"
    # output_dir: a staging folder beside the final one, recorded on args
    from harness.presentation import staging

    s = options.output_dir(a, "modes")
    assert s.parent == tmp_path and s.is_dir() and s != tmp_path / "res"
    assert staging.final_path(s) == (tmp_path / "res").absolute()
    assert a._stages == [s]
    s2 = options.output_dir(a, "modes")
    assert a._stages == [s, s2]
    d = parse()
    s3 = options.output_dir(d, "modes")
    assert (tmp_path / "artifacts").is_dir() and s3.parent == (tmp_path / "artifacts").absolute()
    assert staging.final_path(s3) == (tmp_path / "artifacts" / "modes").absolute()
    staging.discard([s, s2, s3])
    assert not s.exists() and not s3.exists()


def test_the_default_output_folder_that_cannot_be_written(tmp_path, monkeypatch):
    (tmp_path / "file").write_text("")
    monkeypatch.setattr(paths, "ARTIFACTS", tmp_path / "file" / "artifacts")
    with pytest.raises(UsageError, match=r"the default output folder .*is a file.*give --output-dir DIR"):
        options.output_dir(parse(), "modes")


def test_fmu_path(tmp_path):
    default = tmp_path / "default.fmu"
    a = argparse.Namespace(fmu=None)
    assert options.fmu_path(a, build=False, default=default) == default
    assert not hasattr(a, "_fmus_used")  # a path that is no file is not recorded
    built = []

    def ensure(path):
        built.append(path)
        path.write_bytes(b"")
        return path

    assert options.fmu_path(a, default=default, ensure=ensure) == default and built == [default]
    assert a._fmus_used == [str(default)]
    options.fmu_path(a, default=default, ensure=ensure)
    assert a._fmus_used == [str(default)]  # once
    with pytest.raises(UsageError) as e:
        options.fmu_path(argparse.Namespace(fmu=str(tmp_path / "nope.fmu")), default=default)
    assert str(e.value) == (f"--fmu {tmp_path / 'nope.fmu'}: does not exist (an FMU given by name "
                            f"is never built; omit --fmu to use the default build {default})")
    with pytest.raises(UsageError, match=r"--vehicle-fmu .*: is a folder, not an FMU file"):
        options.fmu_path(argparse.Namespace(vehicle_fmu=str(tmp_path)), option="vehicle_fmu",
                         default=default)
    with pytest.raises(UsageError, match="--fmu"):
        options.fmu_path(argparse.Namespace(fmu=str(default)), default=default)  # not a zip
    b = argparse.Namespace(fmu=None)
    other = tmp_path / "other.fmu"
    with zipfile.ZipFile(other, "w") as z:
        z.writestr("x", "y")
    options.fmu_path(b, default=other, ensure=lambda p: p)
    assert b._fmus_used == [str(other)]
    options.fmu_path(object(), default=other, ensure=lambda p: p)  # not a Namespace: no record


# --------------------------------------------------------------------------- against the first run's survivors

def test_messages_name_the_quantity_and_its_unit_exactly():
    """A bad number in a list, or a bad range end, names the quantity and the unit."""
    for text in ("x", "1,x", "1:x:3", "x:1:3"):
        with pytest.raises(argparse.ArgumentTypeError) as e:
            options.parse_values(text, "force", "N")
        assert str(e.value) == "'x' is not a number (force in N)"


def test_a_range_after_a_value_keeps_the_value():
    assert options.parse_values("1,0:2:3", "speed", "rpm") == [1.0, 0.0, 1.0, 2.0]
    assert options.parse_values("5,7:7:1,0:1:2", "speed", "rpm") == [5.0, 7.0, 0.0, 1.0]


def test_usage_messages_are_exact():
    with pytest.raises(UsageError) as e:
        options.operating_point(parse("--rpm", "60"))
    assert str(e.value) == "give the load with --force N or --pressure MPa"
    with pytest.raises(UsageError) as e:
        options.operating_point(parse("--force", "60"))
    assert str(e.value) == "give the disc speed with --rpm or --speed-kmh"
    with pytest.raises(UsageError) as e:
        options.sweep_points(parse("--force", "1", "--forces", "1,2"), DEFAULT, 1.0, 1.0)
    assert str(e.value) == ("give the load as one value (--force/--pressure) or as a sweep "
                            "(--forces/--pressures), not both")
    with pytest.raises(UsageError) as e:
        options.sweep_points(parse("--rpm", "1", "--speeds", "1,2"), DEFAULT, 1.0, 1.0)
    assert str(e.value) == ("give the speed as one value (--rpm/--speed-kmh) or as a sweep "
                            "(--speeds/--speeds-kmh), not both")


def _bare(**kw):
    """A verb's namespace without the km/h options or the radius (a verb with --rpm only)."""
    base = dict(force=None, pressure=None, rpm=None, forces=None, pressures=None, speeds=None,
                speeds_kmh=None, overrides=[], parameters=None, fmu=None, settings_apply={})
    base.update(kw)
    return argparse.Namespace(**base)


def test_a_verb_without_speed_kmh_or_a_radius():
    op = options.operating_point(_bare(force=500.0, rpm=30.0))
    assert (op.F, op.Omega) == (500.0, pytest.approx(30 * RAD_PER_RPM))
    assert options.sweep_points(_bare(force=500.0, rpm=30.0), DEFAULT, 1.0, 2.0) == ([500.0], [30.0])
    assert options.sweep_points(_bare(), DEFAULT, 1.0, 2.0) == ([1.0], [2.0])
    # km/h without a radius option: the default radius
    op = options.operating_point(_bare(force=500.0, speed_kmh=36.0))
    assert op.Omega == pytest.approx(10.0 / options.ROLLING_RADIUS, rel=1e-12)
    f, s = options.sweep_points(_bare(speed_kmh=36.0), DEFAULT, 1.0, 2.0)
    assert s == pytest.approx([rpm_of_kmh(36.0, options.ROLLING_RADIUS)], rel=1e-12)


def test_operating_point_is_required_by_default():
    with pytest.raises(UsageError, match="give the load"):
        options.operating_point(parse())
    # no speed given, and the verb has no --speed-kmh: the disc speed is asked for
    with pytest.raises(UsageError) as e:
        options.operating_point(_bare(force=500.0))
    assert str(e.value) == "give the disc speed with --rpm or --speed-kmh"
    with pytest.raises(UsageError) as e:
        options.operating_point(_bare(rpm=5.0))
    assert str(e.value) == "give the load with --force N or --pressure MPa"
    assert options.operating_point(_bare(), required=False) is None


def test_output_dir_of_a_verb_without_output_options(tmp_path, monkeypatch):
    from harness.presentation import staging

    monkeypatch.setattr(paths, "ARTIFACTS", tmp_path / "artifacts")
    a = argparse.Namespace()
    s = options.output_dir(a, "brake")
    assert staging.final_path(s) == (tmp_path / "artifacts" / "brake").absolute()
    staging.discard([s])
