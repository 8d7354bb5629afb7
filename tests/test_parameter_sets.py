"""Parameter sets (.ssv) from other tools and people: read safely, all or nothing, and baked
into an FMU of one's own brake (issue 12, part 3)."""
from __future__ import annotations

import subprocess
import sys
import zipfile
from pathlib import Path

import numpy as np
import pytest
from fmpy import read_model_description

from discbrake7dof.physics import DEFAULT, RPM
from harness import options, simulate
from harness.errors import UsageError
from harness.cli import main
from harness.errors import UsageError
from harness.parameter_sets import read_ssv, write_ssv

REPO = Path(__file__).resolve().parents[1]
MY_BRAKE = {"m2": 0.45, "mu_c": 0.3, "k2": 8.0e5, "omega_s": 30.0}


def _ssv(path: Path, body: str, head: str = "") -> Path:
    path.write_text(f'<?xml version="1.0"?>{head}<ssv:ParameterSet '
                    'xmlns:ssv="http://ssp-standard.org/SSP1/SystemStructureParameterValues" '
                    f'version="1.0" name="x"><ssv:Parameters>{body}</ssv:Parameters>'
                    '</ssv:ParameterSet>')
    return path


def test_write_then_read_gives_the_same_values(tmp_path):
    path = write_ssv(MY_BRAKE, tmp_path / "b.ssv")
    assert read_ssv(path) == MY_BRAKE


def test_display_units_are_converted_to_si(tmp_path):
    path = _ssv(tmp_path / "u.ssv", '<ssv:Parameter name="omega_s"><ssv:Real value="300" '
                                    'unit="rpm"/></ssv:Parameter><ssv:Parameter name="m1">'
                                    '<ssv:Real value="400" unit="g"/></ssv:Parameter>')
    values = read_ssv(path)
    assert values["omega_s"] == pytest.approx(300 * RPM) and values["m1"] == pytest.approx(0.4)


@pytest.mark.parametrize("body, message", [
    ('<ssv:Parameter name="k9"><ssv:Real value="1"/></ssv:Parameter>', "unknown parameter 'k9'"),
    ('<ssv:Parameter name="m2"><ssv:Real value="-1"/></ssv:Parameter>', "m2 must be > 0"),
    ('<ssv:Parameter name="m2"><ssv:Real value="x"/></ssv:Parameter>', "is not a number"),
    ('<ssv:Parameter name="m2"><ssv:Real value="1" unit="lb"/></ssv:Parameter>', "unit 'lb'"),
    ('<ssv:Parameter name="m2"><ssv:Real value="1"/></ssv:Parameter>'
     '<ssv:Parameter name="m2"><ssv:Real value="2"/></ssv:Parameter>', "given twice"),
    ("", "empty"),
])
def test_bad_sets_are_refused_naming_the_parameter(tmp_path, body, message):
    with pytest.raises(UsageError, match=message):
        read_ssv(_ssv(tmp_path / "bad.ssv", body))


def test_a_set_with_one_bad_value_is_not_applied_in_part(tmp_path):
    path = _ssv(tmp_path / "part.ssv", '<ssv:Parameter name="k2"><ssv:Real value="8e5"/>'
                                       '</ssv:Parameter><ssv:Parameter name="delta"><ssv:Real '
                                       'value="0"/></ssv:Parameter>')
    with pytest.raises(UsageError, match="no value of this set was applied"):
        read_ssv(path)


def test_entities_are_never_resolved(tmp_path):
    secret = tmp_path / "secret.txt"
    secret.write_text("0.5")
    head = f'<!DOCTYPE x [<!ENTITY e SYSTEM "file://{secret}">]>'
    path = _ssv(tmp_path / "xxe.ssv", '<ssv:Parameter name="m2"><ssv:Real value="&e;"/>'
                                      '</ssv:Parameter>', head)
    with pytest.raises(UsageError, match="DOCTYPE/ENTITY"):
        read_ssv(path)


def test_every_verb_takes_parameters_and_set_wins(tmp_path, capsys):
    path = write_ssv({"m2": 0.45, "k2": 8e5}, tmp_path / "b.ssv")
    args = argparse_namespace(parameters=str(path), overrides=[("k2", 9e5)])
    assert options.overrides(args) == {"m2": 0.45, "k2": 9e5}
    bad = _ssv(tmp_path / "bad.ssv", '<ssv:Parameter name="m2"><ssv:Real value="0"/></ssv:Parameter>')
    assert main(["stability", "--forces", "500", "--speeds", "150", "--parameters", str(bad),
                 "--output-dir", str(tmp_path / "o")]) == 2
    assert "m2 must be > 0" in capsys.readouterr().err
    assert main(["history", "--force", "500", "--rpm", "100", "--parameters",
                 str(tmp_path / "missing.ssv")]) == 2
    assert "no such file" in capsys.readouterr().err


def argparse_namespace(**kw):
    import argparse

    return argparse.Namespace(**kw)


def test_the_python_api_takes_a_parameter_set(fmu_path, tmp_path):
    path = write_ssv({"m2": 0.45}, tmp_path / "b.ssv")
    a = simulate(fmu_path, F=1000.0, rpm=150.0, stop_time=0.2, parameter_set=path)
    b = simulate(fmu_path, F=1000.0, rpm=150.0, stop_time=0.2, parameters={"m2": 0.45})
    c = simulate(fmu_path, F=1000.0, rpm=150.0, stop_time=0.2)
    assert np.array_equal(a["a_y2"], b["a_y2"]) and not np.array_equal(a["a_y2"], c["a_y2"])


@pytest.fixture(scope="module")
def baked(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("baked")
    ssv = write_ssv(MY_BRAKE, tmp / "my_brake.ssv")
    out = tmp / "MyBrake.fmu"
    proc = subprocess.run([sys.executable, str(REPO / "build_fmu.py"), "--parameters", str(ssv),
                           "--output", str(out)], capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr
    return out


def test_a_baked_fmu_has_the_set_as_start_values(baked, fmu_path):
    md = read_model_description(str(baked))
    start = {v.name: v.start for v in md.modelVariables}
    for name, value in MY_BRAKE.items():
        assert float(start[name]) == pytest.approx(value, rel=1e-12), name
    assert float(start["m1"]) == DEFAULT.m1
    assert md.guid != read_model_description(str(fmu_path)).guid
    assert "my_brake.ssv" in md.description and "m2=0.45" in md.description
    with zipfile.ZipFile(baked) as z:
        assert "resources/parameter_set.json" in z.namelist()


def test_a_baked_fmu_runs_that_brake_without_start_values(baked, fmu_path):
    """The FMU's own initial values are the baked ones (FMI: start = initial value)."""
    a = simulate(baked, F=1000.0, rpm=150.0, stop_time=0.3)
    b = simulate(fmu_path, F=1000.0, rpm=150.0, stop_time=0.3, parameters=MY_BRAKE)
    assert np.array_equal(a["a_y1"], b["a_y1"]) and np.array_equal(a["a_x2"], b["a_x2"])


def test_baking_a_bad_set_exits_2_and_writes_no_fmu(tmp_path):
    bad = _ssv(tmp_path / "bad.ssv", '<ssv:Parameter name="k99"><ssv:Real value="1"/></ssv:Parameter>')
    out = tmp_path / "X.fmu"
    proc = subprocess.run([sys.executable, str(REPO / "build_fmu.py"), "--parameters", str(bad),
                           "--output", str(out)], capture_output=True, text=True)
    assert proc.returncode == 2 and "unknown parameter 'k99'" in proc.stderr
    assert not out.exists()


def test_baking_an_implausible_brake_exits_2_with_the_findings(tmp_path):
    """delta_mu = 8 (percent typed as a fraction) is inside no plausible brake: it was baked
    with exit 0; now refused, naming the parameter, its meaning and the slip."""
    bad = write_ssv({"delta_mu": 8.0, "omega_s": 257.76}, tmp_path / "pct.ssv")
    out = tmp_path / "X.fmu"
    proc = subprocess.run([sys.executable, str(REPO / "build_fmu.py"), "--parameters", str(bad),
                           "--output", str(out)], capture_output=True, text=True)
    assert proc.returncode == 2, proc.stderr
    assert "pct.ssv" in proc.stderr and "not plausible as a whole" in proc.stderr
    assert "delta_mu = 8 is a static friction coefficient" in proc.stderr
    assert "percent given as a fraction?" in proc.stderr
    assert "omega_s = 257.76 rad/s" in proc.stderr and "rpm given as rad/s?" in proc.stderr
    assert "Traceback" not in proc.stderr and not out.exists()
    proc = subprocess.run([sys.executable, str(REPO / "build_fmu.py"), "--parameters", str(bad),
                           "--output", str(out), "--allow-implausible"], capture_output=True,
                          text=True)
    assert proc.returncode == 0, proc.stderr
    start = {v.name: v.start for v in read_model_description(str(out)).modelVariables}
    assert float(start["delta_mu"]) == 8.0


def test_baking_an_implausible_brake_with_allow_implausible_is_checked_no_further():
    from harness.building.cli import check_baked

    check_baked({"delta_mu": 8.0}, "x.ssv", allow_implausible=True)  # no error
    check_baked(MY_BRAKE, "my_brake.ssv")  # the test's own brake is plausible
    with pytest.raises(UsageError, match="delta_mu"):
        check_baked({"delta_mu": 8.0}, "x.ssv")
