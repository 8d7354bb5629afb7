"""Issue 23, section 4: edges that gave an internal error, a traceback or the wrong place.

* a start value the FMU refuses (--set max_step=0) is the user's input: exit 2 with the
  FMU's own reason, while a failure the input does not explain stays an internal error;
* an output that cannot be written is exit 2 with the reason, before any work, creating
  nothing (/sys, a path through a file, a folder this user cannot write);
* a build with a baked parameter set never takes a default build's place.
"""
from __future__ import annotations

import os
import subprocess
import sys
import zipfile
from pathlib import Path

import pytest

from harness.cli import main
from harness.errors import UsageError

REPO = Path(__file__).resolve().parents[1]
SSV = {"k2": 9.1e5, "m1": 0.5, "mu_c": 0.38, "A_piston": 4e-4}


def _cmd(*args, cwd, env=None):
    return subprocess.run([sys.executable, *map(str, args)], capture_output=True, text=True,
                          cwd=cwd, env=env)


@pytest.fixture(scope="module")
def twin(tmp_path_factory) -> Path:
    """The native twin, built by the command line."""
    from harness.building import native_build

    if native_build.unavailable_reason():
        pytest.skip(native_build.unavailable_reason())
    out = tmp_path_factory.mktemp("twin") / "DiscBrake7DOF-native.fmu"
    proc = _cmd(REPO / "build_fmu.py", "--native", "--output", out, cwd=REPO)
    assert proc.returncode == 0, proc.stderr
    return out


@pytest.fixture(scope="module")
def ssv(tmp_path_factory) -> Path:
    from harness.parameter_sets import write_ssv

    return write_ssv(SSV, tmp_path_factory.mktemp("ssv") / "own.ssv")


# --------------------------------------------------------------------------- refused start values

@pytest.mark.parametrize("value, reason", [
    ("0", "max_step must be a finite number > 0, got 0.0"),
    ("-1e-4", "max_step must be a finite number > 0, got -0.0001"),
    ("1", "max_step = 1.0 s is beyond the RK4 stability limit")])
@pytest.mark.parametrize("build", ["pythonfmu", "native"])
def test_a_start_value_the_fmu_refuses_is_exit_2_with_its_reason(build, value, reason, request,
                                                                  capsys):
    """The command line refuses such a max_step before any run (harness.brake.check_settings);
    the FMU's own refusal, the safety net behind it, is a StartValuesRefused (exit 2) with the
    FMU's reason when a library caller hands the value in."""
    from harness.operating_point import OperatingPoint
    from harness.simulation.fmu import FMURunner, StartValuesRefused

    fmu = request.getfixturevalue("fmu_path" if build == "pythonfmu" else "twin")
    assert main(["run", "--no-progress", "--fmu", str(fmu), "--set", f"max_step={value}"]) == 2
    err = capsys.readouterr().err
    assert "internal error" not in err and "please report" not in err
    assert "max_step" in err and "outside what the FMU accepts" in err
    sv = OperatingPoint.of(F=500.0, rpm=150.0).start_values()
    sv["max_step"] = float(value)
    with FMURunner(fmu) as runner, pytest.raises(StartValuesRefused) as exc:
        runner.run(sv, stop_time=0.01, output_interval=1e-3)
    assert f"refused the values it was given: {reason}" in str(exc.value)


def test_only_a_refusal_the_fmu_states_is_the_users_input():
    """run_error: the FMU's "invalid parameter"/"must be finite" lines make a UsageError (which
    is still an FMURunError for callers that record failed runs); a fatal error without such a
    line stays an internal error (FMURunError only, exit 3)."""
    from harness.simulation.fmu import FMURunError, StartValuesRefused, run_error

    refused = run_error("FMU run failed: fmi2ExitInitializationMode failed with status 4",
                        ["[ERROR] invalid parameter: max_step must be a finite number > 0, got 0.0",
                         "[FATAL] Fatal py exception encountered: [exitInitializationMode]"], "X.fmu")
    assert isinstance(refused, StartValuesRefused)
    assert isinstance(refused, UsageError) and isinstance(refused, FMURunError)
    assert str(refused) == ("the FMU X.fmu refused the values it was given: max_step must be a "
                            "finite number > 0, got 0.0")
    nan = run_error("failed", ["[ERROR] input brake_pressure must be finite, got nan"], "X.fmu")
    assert isinstance(nan, UsageError) and "brake_pressure must be finite, got nan" in str(nan)
    for log in ([], ["[FATAL] Fatal py exception encountered: [doStep] PyObject_CallMethod"],
                ["[ERROR] step failed: the state is not finite at t = 0.3 s"],
                ["[WARNING] invalid parameter: a warning is no refusal"]):
        internal = run_error("FMU run failed: fmi2DoStep failed with status 4", log, "X.fmu")
        assert type(internal) is FMURunError and not isinstance(internal, UsageError), log


# --------------------------------------------------------------------------- unwritable outputs

def _tree(folder: Path) -> list:
    return sorted(str(p.relative_to(folder)) for p in folder.rglob("*"))


@pytest.mark.skipif(not Path("/sys/kernel").is_dir(), reason="needs Linux sysfs at /sys")
def test_an_output_dir_on_sys_is_exit_2_before_any_work(capsys):
    assert main(["modes", "--no-animation", "--output-dir", "/sys/discbrake_out"]) == 2
    err = capsys.readouterr().err
    assert "--output-dir /sys/discbrake_out: the folder /sys can hold no files" in err
    assert not Path("/sys/discbrake_out").exists()


@pytest.mark.parametrize("below", ["out", "a/b/out"])
def test_an_output_dir_through_a_file_names_the_file(below, tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    Path("my").mkdir()
    Path("my/env.csv").write_text("t,x\n0,1\n")
    before = _tree(tmp_path)
    assert main(["modes", "--no-animation", "--output-dir", f"my/env.csv/{below}"]) == 2
    err = capsys.readouterr().err
    assert f"--output-dir my/env.csv/{below}: my/env.csv is a file, not a folder" in err
    assert "does not exist" not in err
    assert _tree(tmp_path) == before  # nothing created to check


def test_the_writable_check_creates_nothing_and_passes_a_writable_folder(tmp_path):
    from harness.options import unwritable

    assert unwritable(tmp_path / "out") is None
    assert unwritable(tmp_path / "new" / "deeper" / "x.fmu", create_parents=True) is None
    assert "its parent folder" in unwritable(tmp_path / "new" / "out")
    assert _tree(tmp_path) == []


@pytest.mark.skipif(os.name != "posix" or os.geteuid() == 0,
                    reason="root writes into a folder of mode 0555")
def test_a_folder_without_write_permission_is_refused(tmp_path, capsys):
    locked = tmp_path / "locked"
    locked.mkdir(mode=0o555)
    try:
        assert main(["modes", "--no-animation", "--output-dir", str(locked / "out")]) == 2
        assert f"the folder {locked} is not writable" in capsys.readouterr().err
        proc = _cmd(REPO / "build_fmu.py", "--output", locked / "x.fmu", cwd=tmp_path)
        assert proc.returncode == 2 and "not writable" in proc.stderr
    finally:
        locked.chmod(0o755)


@pytest.mark.parametrize("script", ["build_fmu.py", "build_vehicle_fmu.py"])
def test_a_build_output_that_cannot_be_written_is_exit_2_without_a_traceback(script, tmp_path):
    (tmp_path / "env.csv").write_text("x\n")
    outputs = [(tmp_path / "env.csv" / "x.fmu", f"{tmp_path / 'env.csv'} is a file, not a folder"),
               (tmp_path / "env.csv" / "deeper" / "x.fmu", f"{tmp_path / 'env.csv'} is a file")]
    if Path("/sys/kernel").is_dir():
        outputs.append((Path("/sys/x.fmu"), "the folder /sys can hold no files"))
    for output, reason in outputs:
        proc = _cmd(REPO / script, "--output", output, cwd=tmp_path)
        assert proc.returncode == 2, proc.stderr
        assert "Traceback" not in proc.stderr and f"--output {output}: {reason}" in proc.stderr
    assert _tree(tmp_path) == ["env.csv"]


# --------------------------------------------------------------------------- baked builds

@pytest.mark.parametrize("flags, default, suggested", [
    ((), "DiscBrake7DOF.fmu", "DiscBrake7DOF-own.fmu"),
    (("--native",), "DiscBrake7DOF-native.fmu", "DiscBrake7DOF-native-own.fmu"),
    (("--native", "--fmi-version", "3"), "DiscBrake7DOF-fmi3.fmu", "DiscBrake7DOF-fmi3-own.fmu")])
def test_a_build_with_parameters_never_replaces_a_default_build(flags, default, suggested, ssv,
                                                                tmp_path):
    """Without --output, or with a default build's path as --output, a parameterized build is
    refused (exit 2, a name suggested) and the default build is left as it was."""
    artifacts = tmp_path / "artifacts"
    artifacts.mkdir()
    (artifacts / default).write_bytes(b"the default build")
    env = dict(os.environ, DISCBRAKE_ARTIFACTS=str(artifacts))
    proc = _cmd(REPO / "build_fmu.py", *flags, "--parameters", ssv, cwd=tmp_path, env=env)
    assert proc.returncode == 2, proc.stdout + proc.stderr
    assert "needs --output" in proc.stderr and f"--output {artifacts / suggested}" in proc.stderr
    proc = _cmd(REPO / "build_fmu.py", *flags, "--parameters", ssv, "--output", artifacts / default,
                cwd=tmp_path, env=env)
    assert proc.returncode == 2 and "that is where a default build goes" in proc.stderr
    assert (artifacts / default).read_bytes() == b"the default build"
    assert sorted(p.name for p in artifacts.iterdir()) == [default]


def test_a_baked_build_at_a_default_path_is_never_taken_for_the_default(ssv, fmu_path, tmp_path):
    """A baked build left at a default path (by an older version, or copied there) is rebuilt
    as the default build, with a note naming the parameter set; the current default builds
    are not stale."""
    from harness.building import description, native_build, pythonfmu as build

    baked = build.build_fmu(tmp_path / "baked.fmu", parameter_set=ssv)
    assert description.baked_source(baked) == "own.ssv" and description.baked_source(fmu_path) is None
    assert build.stale("brake", fmu_path) is None
    assert "own.ssv baked in, not the default build" in build.stale("brake", baked)
    default = tmp_path / "artifacts" / "DiscBrake7DOF.fmu"
    default.parent.mkdir()
    default.write_bytes(baked.read_bytes())
    build.ensure_fmu(default)
    assert description.baked_source(default) is None and build.stale("brake", default) is None
    if native_build.unavailable_reason():
        return
    twin = tmp_path / "twin.fmu"
    proc = _cmd(REPO / "build_fmu.py", "--native", "--parameters", ssv, "--output", twin, cwd=REPO)
    assert proc.returncode == 0, proc.stderr
    assert "own.ssv baked in" in native_build.stale(twin)
    with zipfile.ZipFile(twin) as z:
        assert description.BAKED in z.namelist()


def test_a_refusal_crosses_a_worker_process_boundary_whole():
    """Sweeps run in worker processes, which send an exception back pickled."""
    import pickle

    from harness.simulation.fmu import StartValuesRefused, run_error

    refused = run_error("failed", ["[ERROR] invalid parameter: max_step must be a finite number > 0,"
                                   " got 0.0\n(second line)"], "X.fmu")
    back = pickle.loads(pickle.dumps(refused))
    assert type(back) is StartValuesRefused and str(back) == str(refused)
    assert back.reasons == ["max_step must be a finite number > 0, got 0.0\n(second line)"]
    assert back.messages == refused.messages
