"""What `discbrake vehicle` prints: the user's results with units and final paths; the
co-simulation tools' own messages in a log file of the result folder (issue 23, section 5)."""
from __future__ import annotations

import logging
import os
import subprocess
import sys
import warnings
from argparse import Namespace
from pathlib import Path

import pytest

from harness.simulation import tool_log
from harness.paths import REPO

pytestmark = pytest.mark.skipif(REPO is None, reason="needs the checkout (C sources)")

CHATTER = ("[ERROR]", "[WARNING]", "is not connected", "Solver configure", "FMUContainer")


def test_tool_output_sends_c_and_python_chatter_to_the_log(tmp_path, capfd):
    log = tmp_path / "tools.log"
    with tool_log.tool_output(log):
        os.write(1, b"C-level stdout line\n")
        os.write(2, b"C-level stderr line\n")
        print("[ERROR] Solver configure....")
        logging.getLogger("fmu_manipulation_toolbox").error("Input 'Port x' is not connected")
        warnings.warn("a tool's warning")
    print("after the block")
    out, err = capfd.readouterr()
    text = log.read_text()
    for line in ("C-level stdout line", "C-level stderr line", "Solver configure",
                 "Input 'Port x' is not connected", "a tool's warning"):
        assert line in text, line
        assert line not in out + err, line
    assert "after the block" in out and "after the block" not in text
    # the loggers are as they were: no handler left behind
    assert not logging.getLogger("fmu_manipulation_toolbox").handlers


def test_tool_output_restores_the_streams_after_an_error(tmp_path, capfd):
    with pytest.raises(RuntimeError):
        with tool_log.tool_output(tmp_path / "tools.log"):
            raise RuntimeError("boom")
    os.write(1, b"back on fd 1\n")
    print("back on stdout")
    out, _ = capfd.readouterr()
    assert "back on fd 1" in out and "back on stdout" in out


@pytest.fixture(scope="module")
def native_brake(native_fmu) -> Path:
    """The session's native twin (tests/conftest.py)."""
    return native_fmu


def test_a_native_brake_picks_the_native_vehicle_unless_told_otherwise(native_brake, fmu_path):
    from harness.commands.vehicle import _vehicle_build

    def args(vehicle=None, vehicle_fmu=None):
        return Namespace(vehicle=vehicle, vehicle_fmu=vehicle_fmu)

    assert _vehicle_build(args(), native_brake) == "native"
    assert _vehicle_build(args(), fmu_path) == "pythonfmu"
    assert _vehicle_build(args(vehicle="pythonfmu"), native_brake) == "pythonfmu"  # explicit wins
    assert _vehicle_build(args(vehicle="native"), fmu_path) == "native"
    assert _vehicle_build(args(vehicle_fmu="my.fmu"), native_brake) == "file"


def test_vehicle_prints_results_with_units_and_keeps_tool_chatter_in_its_log(tmp_path):
    """--brake native --set: the baked twin is named at its final path (not the staging
    folder), the native vehicle couples by default (no pythonfmu FMU built), no tool chatter
    on stdout/stderr, and the log in the result folder holds it."""
    out = tmp_path / "veh"
    env = dict(os.environ, DISCBRAKE_ARTIFACTS=str(tmp_path / "artifacts"))
    proc = subprocess.run([sys.executable, "-m", "harness", "vehicle", "--brake", "native",
                           "--set", "c6=60", "--stop-time", "0.1", "--no-progress",
                           "--output-dir", str(out)],
                          capture_output=True, text=True, cwd=tmp_path, env=env)
    assert proc.returncode == 0, (proc.stdout + proc.stderr)[-3000:]
    text = proc.stdout + proc.stderr
    assert ".partial-" not in text, text
    for chatter in CHATTER:
        assert chatter not in text, chatter
    assert f"brake: the native twin {out / 'DiscBrake7DOF-native_parameters.fmu'}" in proc.stdout
    assert "vehicle: the native C build" in proc.stdout
    assert not (tmp_path / "artifacts" / "QuarterVehicle.fmu").exists()
    assert "runs under env -i" in proc.stdout
    jump = next(x for x in proc.stdout.splitlines() if "largest jump per step" in x)
    assert " Pa (limit 40 Pa" in jump and " rad/s (limit 0.0015 rad/s)" in jump, jump
    log = out / "tools.log"
    assert log.is_file()
    assert f"{log}" in proc.stdout
    held = log.read_text()
    assert "driver_pressure' is not connected" in held and "Solver configure" in held
    # the manifest lists both FMUs that ran: the twin baked into the result folder (at its
    # final path) and the default native vehicle (with GUID, kind, FMI version)
    import json

    fmus = json.loads((out / ".discbrake-result.json").read_text())["fmus"]
    by_name = {Path(f["path"]).name: f for f in fmus}
    assert set(by_name) == {"DiscBrake7DOF-native_parameters.fmu", "QuarterVehicle-native.fmu"}, fmus
    baked = by_name["DiscBrake7DOF-native_parameters.fmu"]
    assert baked["path"] == str(out / "DiscBrake7DOF-native_parameters.fmu")
    # read from the staging folder it was in when the manifest was made: all of its record
    assert baked["kind"] == "native" and baked["guid"] and not baked["brake"]["is_paper"], baked
    vehicle = by_name["QuarterVehicle-native.fmu"]
    assert Path(vehicle["path"]).parent == tmp_path / "artifacts"
    assert vehicle["kind"] == "native" and vehicle["guid"] and vehicle["fmi_version"] == "2.0"


def test_vehicle_records_an_fmu_brake_and_the_native_vehicle(native_brake, tmp_path):
    """--fmu X --vehicle native: both in the manifest (the native vehicle was left out)."""
    import json

    out = tmp_path / "veh"
    env = dict(os.environ, DISCBRAKE_ARTIFACTS=str(tmp_path / "artifacts"))
    proc = subprocess.run([sys.executable, "-m", "harness", "vehicle", "--fmu", str(native_brake),
                           "--vehicle", "native", "--stop-time", "0.05", "--output-interval", "1e-3",
                           "--no-progress", "--output-dir", str(out)],
                          capture_output=True, text=True, cwd=tmp_path, env=env)
    assert proc.returncode == 0, (proc.stdout + proc.stderr)[-3000:]
    fmus = json.loads((out / ".discbrake-result.json").read_text())["fmus"]
    assert [Path(f["path"]).name for f in fmus] == [native_brake.name, "QuarterVehicle-native.fmu"]
    assert all(f["guid"] and f["kind"] == "native" for f in fmus), fmus


@pytest.mark.parametrize("argv, said", [
    (["--vehicle-fmu", ""], "--vehicle-fmu needs a path, got an empty one"),
    (["--stop-time", "0.2", "--output-interval", "0.5"],
     "--stop-time 0.2 s is not a whole number of --output-interval 0.5 s steps")])
def test_vehicle_refuses_naming_the_option_before_building(argv, said, fmu_path, tmp_path):
    env = dict(os.environ, DISCBRAKE_ARTIFACTS=str(tmp_path / "artifacts"))
    proc = subprocess.run([sys.executable, "-m", "harness", "vehicle", "--fmu", str(fmu_path), *argv,
                           "--no-progress", "--output-dir", "v"],
                          capture_output=True, text=True, cwd=tmp_path, env=env)
    assert proc.returncode == 2, proc.stdout + proc.stderr
    assert said in proc.stderr
    assert not (tmp_path / "artifacts").exists() and not (tmp_path / "v").exists()
