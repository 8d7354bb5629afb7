"""cross-check without an FMU run (issue 23 s.7): its pure helpers, and the verb with the
FMU's run and fmpy's validation replaced by stand-ins, so that what the verb makes of them
(the layout, the files, the ReadMe's words, the exit code) is checked in a fraction of a
second.

A build here is a zip holding only a modelDescription (tests/design_fake_fmu.py); the FMU's
run is a synthetic a_y1 (a sine of known frequency and growth rate, stick flags as given).
What needs a real FMU (fmpy's validation of a real build, the FMI 3.0 twin, the native
build) is in tests/test_cross_check_brake.py and tests/test_native.py (the `fmu` tests).
"""
from __future__ import annotations

import math
import sys
from pathlib import Path

import numpy as np
import pytest

import discbrake7dof
from discbrake7dof.physics import DEFAULT

from harness.cli import main
from harness.commands import cross_check as cc
from harness.errors import UsageError

sys.path.insert(0, str(Path(__file__).parent))
from design_fake_fmu import fake_fmu  # noqa: E402

RAD_PER_RPM = 2.0 * math.pi / 60.0


def _run(rate=-2.0, freq=80.0, t_end=3.0, dt=1e-3, stuck=None, signals=()):
    t = np.arange(0.0, t_end + dt / 2, dt)
    a = np.exp(rate * t) * np.sin(2 * math.pi * freq * t)
    res = {"time": t, "a_y1": a, "stuck1": np.zeros_like(t) if stuck is None else stuck,
           "stuck2": np.zeros_like(t)}
    for s in signals:
        res.setdefault(s, 0.5 * a)
    return res


def _rec(pressure=2.5e6, speed=150 * RAD_PER_RPM, eq=False, start_time=0.0):
    return {"start_values": {"start_at_equilibrium": eq, "brake_pressure": pressure,
                             "disc_speed": speed}, "start_time": start_time, "stop_time": 3.0,
            "step_size": 1e-3}


# --------------------------------------------------------------------------- helpers

def test_build_of_and_starts(tmp_path):
    py = fake_fmu(tmp_path / "a.fmu", {"k2": 9.1e5}, settings={"max_step": 1e-4,
                                                                "start_at_equilibrium": True})
    native = fake_fmu(tmp_path / "b.fmu", tool="discbrake-native", pythonfmu=False)
    assert cc._build_of(py) == ("discbrake", "2.0")
    assert cc._build_of(native) == ("discbrake-native", "2.0")
    s = cc._starts(py)
    assert s["k2"] == 9.1e5 and s["start_at_equilibrium"] == 1.0 and s["max_step"] == 1e-4
    assert cc._starts(fake_fmu(tmp_path / "c.fmu"))["start_at_equilibrium"] == 0.0
    assert "disc_speed" not in s and "a_y1" not in s  # parameters only


def test_differences():
    assert cc._differences({"a": 1.0, "b": 2.0}, {"a": 1.0, "b": 2.0}) == []
    assert cc._differences({"a": 1.0, "b": 2.0}, {"b": 2.0 * (1 + 1e-9), "a": 1.0}) == ["b"]
    assert cc._differences({"a": 1.0}, {"a": 1.0 * (1 + 1e-13)}) == []
    assert cc._differences({"a": 1.0, "c": 0.0}, {"a": 1.0, "b": 0.0}) == ["b", "c"]
    assert cc._differences({"z": 1.0, "a": 3.0}, {"z": 2.0, "a": 4.0}) == ["a", "z"]
    assert cc._differences({"a": 0.0}, {"a": 1e-300}) == ["a"]


def test_check_same_brake(tmp_path):
    a = fake_fmu(tmp_path / "Own.fmu", {"A_piston": 4e-4})
    b = fake_fmu(tmp_path / "Twin.fmu", {"A_piston": 4e-4}, pythonfmu=False)
    cc.check_same_brake([("discbrake", a), ("discbrake-native", b)])
    cc.check_same_brake([("discbrake", a)])
    c = fake_fmu(tmp_path / "Paper.fmu", pythonfmu=False)
    with pytest.raises(UsageError) as e:
        cc.check_same_brake([("discbrake", a), ("discbrake-native", c)])
    msg = str(e.value)
    assert msg.startswith(f"{a} (discbrake) and {c} (discbrake-native) carry different brakes, so "
                          "they are not builds of one model: A_piston = 0.0004 in Own.fmu but "
                          f"{DEFAULT.A_piston!s} in Paper.fmu")
    assert msg.endswith("give builds of one brake, or use --no-native")
    baked = fake_fmu(tmp_path / "Baked.fmu", {"A_piston": 4e-4}, baked="MY.ssv")
    with pytest.raises(UsageError) as e:
        cc.check_same_brake([("discbrake", baked), ("discbrake-native", c)])
    assert "build_fmu.py --native --parameters MY.ssv --output ...) and give it as --native-fmu" in str(e.value)
    with pytest.raises(UsageError, match="build_fmu.py --native --parameters MY.ssv"):
        cc.check_same_brake([("discbrake-native", c), ("discbrake", baked)])
    # a setting differs too; more than six differences are counted
    many = fake_fmu(tmp_path / "Many.fmu", {n: 2 * getattr(DEFAULT, n) for n in
                                            ("m1", "m2", "mc", "md", "k1", "k2", "k3", "k4")})
    with pytest.raises(UsageError) as e:
        cc.check_same_brake([("discbrake", c), ("discbrake", many)])
    assert " and 2 more; " in str(e.value) and str(e.value).count(" in Paper.fmu but ") == 6
    no_setting = fake_fmu(tmp_path / "NoSet.fmu", settings={"max_step": 1e-4})
    with pytest.raises(UsageError, match=r"start_at_equilibrium = 0.0 in Paper.fmu but absent in NoSet.fmu"):
        cc.check_same_brake([("discbrake", c), ("discbrake", no_setting)])
    with pytest.raises(UsageError, match=r"start_at_equilibrium = absent in NoSet.fmu but 0.0 in Paper.fmu"):
        cc.check_same_brake([("discbrake", no_setting), ("discbrake", c)])
    # only the first build is compared with each of the others
    cc.check_same_brake([("discbrake", c), ("discbrake-native", c), ("x", c)])
    with pytest.raises(UsageError, match="Own.fmu"):
        cc.check_same_brake([("discbrake", c), ("discbrake-native", c), ("x", a)])


def test_brake_words():
    assert cc.brake_words(DEFAULT, None, {}) == "the paper's (Hu & Liu 2017, Table 1)"
    assert cc.brake_words(DEFAULT, "MY.ssv", {"k2": 1}) == "the paper's (Hu & Liu 2017, Table 1)"
    p = DEFAULT.with_values(k2=9.1e5, mu_c=0.38)
    w = cc.brake_words(p, "MY.ssv", {})
    assert w == ("not the paper's: 2 parameter(s) differ, from the parameter set MY.ssv baked into "
                 f"this build: k2 = 910000 N/m (paper: {DEFAULT.k2:.6g} N/m), mu_c = 0.38 (paper: "
                 f"{DEFAULT.mu_c:.6g})")
    w = cc.brake_words(p, "MY.ssv", {"mu_c": 0.38, "k2": 9.1e5})
    assert ("from the parameter set MY.ssv baked into this build and the reference case's start "
            "values (k2, mu_c): ") in w
    w = cc.brake_words(p, None, {"mu_c": 0.38})
    assert "differ, from the reference case's start values (mu_c): k2 = " in w


def test_run_words_from_rest_decays_or_grows():
    p = DEFAULT.with_values(A_piston=4e-4)
    w = cc.run_words(_run(rate=-3.0), p, _rec(pressure=2.5e6, speed=150 * RAD_PER_RPM), None)
    assert w.startswith("clamp force F = 1000 N (brake_pressure 2.5 MPa on A_piston = 0.0004 m2), "
                        "150 rpm, from rest: the vibrations decay; a_y1 envelope rate -")
    assert w.endswith("(measured from this FMU's run)")
    rate = float(w.split("envelope rate ")[1].split(" ")[0])
    assert rate == pytest.approx(-3.0, rel=0.1)
    assert "from t = 0.5 s" in w and "over the last " in w
    late = np.abs(_run(rate=-3.0)["a_y1"][-500:])
    rms = float(w.split("RMS ")[1].split(" ")[0])
    assert rms == pytest.approx(np.sqrt(np.mean(late ** 2)), rel=0.1)
    g = cc.run_words(_run(rate=2.0, freq=120.0), p, _rec(eq=True), None)
    assert ", from the equilibrium: " not in g and "at the equilibrium: the y-vibration grows (near 120 Hz)" in g
    assert float(g.split("envelope rate ")[1].split(" ")[0]) == pytest.approx(2.0, rel=0.1)


def test_run_words_a_limit_cycle_and_a_short_run():
    t = np.arange(0.0, 3.0005, 1e-3)
    stuck = (np.sin(2 * math.pi * 78 * t) > 0.6).astype(float)
    res = _run(rate=0.0, freq=78.0, stuck=stuck)
    res["a_y1"] = np.sin(2 * math.pi * 78 * t) * np.minimum(1.0, np.exp(3 * t) * 0.01)
    w = cc.run_words(res, DEFAULT, _rec(), None)
    assert "the y-vibration grows into a stick-slip limit cycle near 78 Hz (a lining sticks in " in w
    frac = float(w.split("sticks in ")[1].split(" %")[0])
    assert frac == pytest.approx(100 * stuck[t >= t[-1] - 0.5].mean(), rel=0.15)
    short = cc.run_words(_run(t_end=0.6), DEFAULT, _rec(), None)
    assert short.endswith(": too short a run to say whether the vibration grows")
    # the window is counted from the case's start time
    later = cc.run_words(_run(t_end=0.6), DEFAULT, _rec(start_time=-3.0), None)
    assert "too short" not in later


def test_run_words_with_inputs_describes_the_envelope():
    t = np.arange(0.0, 3.0005, 1e-3)
    res = _run(rate=0.0, freq=90.0)
    res["a_y1"] = np.sin(2 * math.pi * 90 * t) * np.exp(-((t - 2.0) / 0.3) ** 2)
    inputs = {"brake_pressure": np.array([1e6, 3e6]), "disc_speed": np.array([83.0, 83.0]) * RAD_PER_RPM}
    p = DEFAULT.with_values(A_piston=4e-4)
    w = cc.run_words(res, p, _rec(), inputs)
    assert w.startswith("clamp force 400 to 1200 N (brake_pressure 1 to 3 MPa on A_piston = 0.0004 m2), "
                        "83 rpm (DiscBrake7DOF_in.csv), from rest: the RMS envelope of a_y1 goes from ")
    when = float(w.split(" at t = ")[1].split(" s")[0])
    assert when == pytest.approx(2.0, abs=0.05)
    assert "near 90 Hz there" in w


def test_readme_says_whose_brake_and_which_case():
    class Case:
        name = "paper_150rpm_1000N"
        record = {"description": "the paper's case", "start_time": 0.0, "stop_time": 3.0,
                  "step_size": 1e-3, "start_values": {"brake_pressure": 2.5e6, "disc_speed": 15.7}}

    r = cc._readme("discbrake", "2.0", Case, ["a_y1", "y1"], "every communication point",
                   "the paper's", "it decays", True)
    assert r.startswith("# DiscBrake7DOF (discbrake)\n\n")
    assert "the pythonfmu 0.7.0 build (needs a Python 3 in the host process" in r
    assert "Brake: the paper's.\n\n" in r and "The run: it decays.\n\n" in r
    assert "on the brake the case is defined for: the paper's case\n" in r
    assert "this FMU's own results (a_y1, y1) from 0 s to 3 s at a communication step of 0.001 s" in r
    assert "start values: brake_pressure = 2500000.0, disc_speed = 15.7.\n" in r
    n = cc._readme("discbrake-native", "3.0", Case, ["a_y1"], "every 2th communication point",
                   "not the paper's", "it grows", False)
    assert "the native C twin (FMI 3.0 CS, no Python needed)" in n
    assert "run on this build's brake (the case's own description is of the paper's brake and does not apply)" in n
    assert "the paper's case" not in n and "recorded at every 2th communication point" in n


# --------------------------------------------------------------------------- the verb, stood in

class FakeRunner:
    """FMURunner's stand-in: the synthetic run of `RUN`, whatever the FMU."""
    RUN = {"rate": -2.0}
    calls: list = []

    def __init__(self, fmu):
        self.fmu = fmu

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        return False

    def run(self, start_values, *, stop_time, output_interval, input_signals, outputs, start_time):
        unknown = set(outputs) - {"a_y1", "a_y2", "a_yc", "a_x1", "a_x2", "y1", "yc", "v_y1",
                                  "stuck1", "stuck2"}
        assert not unknown, f"the FMU has no outputs {unknown}"
        FakeRunner.calls.append(dict(start_values=start_values, stop_time=stop_time,
                                     output_interval=output_interval, outputs=list(outputs)))
        return _run(t_end=stop_time, dt=output_interval, signals=outputs, **FakeRunner.RUN)


SIGNALS = ["a_y1", "a_y2", "y1"]


def _write_case(root, name, start_values, inputs=None, step=1e-3, description="the paper's case"):
    """A reference case folder of the test's own (the layout harness.validation.reference_set
    reads: case.json, the .opt, a reference CSV, the inputs if any)."""
    import json

    folder = root / name
    folder.mkdir(parents=True)
    record = {"name": name, "description": description, "kind": "limit_cycle", "model": "DiscBrake7DOF",
              "parameters": {}, "start_values": start_values, "start_time": 0.0, "stop_time": 3.0,
              "step_size": step, "csv_interval": 1e-3, "signals": SIGNALS,
              "inputs_file": "DiscBrake7DOF_in.csv" if inputs is not None else None}
    (folder / "case.json").write_text(json.dumps(record))
    (folder / "DiscBrake7DOF_ref.opt").write_text(f"StartTime, 0.0\nStopTime, 3.0\nStepSize, {step!r}\n"
                                                  "RelTol, 1e-10\n")
    (folder / "DiscBrake7DOF_ref.csv").write_text('"time","a_y1","a_y2","y1"\n0.0,0,0,0\n3.0,0,0,0\n')
    if inputs is not None:
        (folder / "DiscBrake7DOF_in.csv").write_text(
            '"time","brake_pressure","disc_speed"\n' + "".join(f"{t!r},{p!r},{w!r}\n" for t, p, w in inputs))
    return folder


@pytest.fixture
def cases(tmp_path_factory, monkeypatch):
    """The reference set the verb reads: a paper case from rest and a pressure ramp."""
    from harness import paths

    root = tmp_path_factory.mktemp("reference")
    _write_case(root, "paper_150rpm_1000N", {"start_at_equilibrium": False,
                                             "brake_pressure": 2777777.7777777775,
                                             "disc_speed": 150 * RAD_PER_RPM})
    _write_case(root, "k2_100rpm_800N", {"start_at_equilibrium": False, "k2": 9.1e5,
                                         "brake_pressure": 2e6, "disc_speed": 100 * RAD_PER_RPM},
                description="the case's own brake")
    _write_case(root, "ramp_83rpm_1to3MPa", {"start_at_equilibrium": False},
                inputs=[(0.0, 1e6, 83 * RAD_PER_RPM), (3.0, 3e6, 83 * RAD_PER_RPM)])
    monkeypatch.setattr(paths, "REFERENCE_DIR", root)
    return root


@pytest.fixture
def stood_in(monkeypatch, cases):
    """cross-check with the FMU run and fmpy's validation replaced; returns the validation's
    answers to set (n_fmus, problems) and what it was asked."""
    import fmpy.cross_check.validate_vendor_repo as vvr

    from harness.simulation import fmu as fmu_mod

    FakeRunner.calls = []
    FakeRunner.RUN = {"rate": -2.0}
    state = {"n": None, "problems": [], "asked": [], "own": [], "own_problems": [], "cases": cases}

    def validate_repo(path):
        state["asked"].append(path)
        return (state["n"], None, list(state["problems"]))

    def validate_test_fmu(folder):
        state["own"].append(folder)
        return list(state["own_problems"])

    monkeypatch.setattr(vvr, "validate_repo", validate_repo)
    monkeypatch.setattr(vvr, "validate_test_fmu", validate_test_fmu)
    monkeypatch.setattr(fmu_mod, "FMURunner", FakeRunner)
    return state


def _folder(out, tool="discbrake", version="2.0", platform="linux64"):
    return out / "fmus" / version / "cs" / platform / tool / discbrake7dof.__version__ / "DiscBrake7DOF"


def test_no_problems_is_exit_0_with_the_layout(stood_in, tmp_path, capsys):
    fmu = fake_fmu(tmp_path / "B.fmu")
    out = tmp_path / "cc"
    stood_in["n"] = 1
    assert main(["cross-check", "--no-progress", "--fmu", str(fmu), "--no-native",
                 "--output-dir", str(out)]) == 0
    stdout = capsys.readouterr().out
    assert "fmpy cross-check validation: 1 FMU folder(s), no problems" in stdout
    folder = _folder(out)
    assert (folder / "DiscBrake7DOF.fmu").read_bytes() == fmu.read_bytes()
    assert (folder / "DiscBrake7DOF_ref.opt").is_file() and not (folder / "DiscBrake7DOF_in.csv").exists()
    header = (folder / "DiscBrake7DOF_ref.csv").read_text().splitlines()[0]
    from harness import paths
    from harness.validation import reference_set

    case = reference_set.load_case(paths.REFERENCE_DIR / cc.DEFAULT_CASE)
    assert header == ",".join(f'"{n}"' for n in ["time", *case.record["signals"]])
    rows = (folder / "DiscBrake7DOF_ref.csv").read_text().splitlines()[1:]
    assert len(rows) == round(case.record["stop_time"] / case.record["step_size"]) + 1
    readme = (folder / "ReadMe.md").read_text()
    assert readme.startswith("# DiscBrake7DOF (discbrake)\n\n")
    assert "recorded at every communication point (the rules' 1 MB limit)" in readme
    assert "Brake: the paper's (Hu & Liu 2017, Table 1)." in readme
    assert "the vibrations decay" in readme and "on the brake the case is defined for" in readme
    (call,) = FakeRunner.calls
    assert call["stop_time"] == case.record["stop_time"] and call["output_interval"] == case.record["step_size"]
    assert {"a_y1", "stuck1", "stuck2"} <= set(call["outputs"])
    assert call["start_values"] == case.record["start_values"]
    assert stood_in["own"] == []
    assert f"discbrake         -> {out.absolute() / 'fmus'}" in stdout.replace(str(out), str(out.absolute())) or \
        "discbrake         -> " in stdout
    assert "    brake: the paper's" in stdout and "    ran: clamp force F = " in stdout


def test_problems_found_by_fmpy_are_exit_1_and_printed(stood_in, tmp_path, capsys):
    fmu = fake_fmu(tmp_path / "B.fmu")
    out = tmp_path / "cc"
    stood_in["n"] = 1

    def problems_at(path):
        stood_in["asked"].append(path)
        return (1, None, [f"{path}/fmus/x: the ReadMe is missing"])

    import fmpy.cross_check.validate_vendor_repo as vvr

    vvr.validate_repo = problems_at
    assert main(["cross-check", "--no-progress", "--fmu", str(fmu), "--no-native",
                 "--output-dir", str(out)]) == 1
    stdout = capsys.readouterr().out
    assert "no problems" not in stdout
    assert "fmpy cross-check validation: 1 FMU folder(s), 1 problem(s)" in stdout
    # the problem names the final folder, not the staging one
    assert f"problem: {out.absolute()}/fmus/x: the ReadMe is missing" in stdout


def test_a_folder_fmpy_did_not_count_is_a_problem(stood_in, tmp_path, capsys):
    fmu = fake_fmu(tmp_path / "B.fmu")
    stood_in["n"] = 0
    assert main(["cross-check", "--no-progress", "--fmu", str(fmu), "--no-native",
                 "--output-dir", str(tmp_path / "cc")]) == 1
    assert "0 FMU folder(s), 0 problem(s)" in capsys.readouterr().out


def test_an_fmi3_build_is_filed_under_3_0_and_checked_by_validate_test_fmu(stood_in, tmp_path,
                                                                            capsys, monkeypatch):
    fmu = fake_fmu(tmp_path / "X3.fmu", tool="discbrake-native", pythonfmu=False)
    real = cc._build_of
    monkeypatch.setattr(cc, "_build_of", lambda f: (real(f)[0], "3.0"))
    out = tmp_path / "cc"
    stood_in["n"] = 1
    stood_in["own_problems"] = ["a_q1 has no unit"]
    assert main(["cross-check", "--no-progress", "--fmu", str(fmu), "--no-native",
                 "--output-dir", str(out)]) == 1
    stdout = capsys.readouterr().out
    folder = _folder(out, "discbrake-native", "3.0", "x86_64-linux")
    assert (folder / "DiscBrake7DOF.fmu").is_file() and not (out / "fmus" / "2.0").exists()
    assert len(stood_in["own"]) == 1 and stood_in["own"][0].endswith("DiscBrake7DOF")
    assert "problem: a_q1 has no unit" in stdout
    assert ("1 FMU folder(s) (FMI 3.0 folders with fmpy's validate_test_fmu, which validate_repo "
            "skips), 1 problem(s)") in stdout
    assert "the native C twin (FMI 3.0 CS" in (folder / "ReadMe.md").read_text()
    stood_in["own_problems"] = []
    assert main(["cross-check", "--no-progress", "--fmu", str(fmu), "--no-native",
                 "--output-dir", str(tmp_path / "cc2")]) == 0


def test_a_baked_build_s_readme_names_its_brake_and_its_own_run(stood_in, tmp_path):
    fmu = fake_fmu(tmp_path / "Own.fmu", {"A_piston": 4e-4, "k2": 9.1e5}, baked="MY.ssv")
    out = tmp_path / "cc"
    stood_in["n"] = 1
    FakeRunner.RUN = {"rate": 2.0, "freq": 95.0}
    assert main(["cross-check", "--no-progress", "--fmu", str(fmu), "--no-native",
                 "--output-dir", str(out)]) == 0
    readme = (_folder(out) / "ReadMe.md").read_text()
    assert "Brake: not the paper's: 2 parameter(s) differ, from the parameter set MY.ssv baked" in readme
    assert "run on this build's brake (the case's own description is of the paper's brake" in readme
    from harness import paths
    from harness.validation import reference_set

    sv = reference_set.load_case(paths.REFERENCE_DIR / cc.DEFAULT_CASE).record["start_values"]
    assert f"clamp force F = {sv['brake_pressure'] * 4e-4:.4g} N" in readme
    assert "grows (near 95 Hz)" in readme


def test_a_large_csv_is_thinned_to_every_kth_point(stood_in, tmp_path, monkeypatch):
    fmu = fake_fmu(tmp_path / "B.fmu")
    out = tmp_path / "cc"
    stood_in["n"] = 1
    monkeypatch.setattr(cc, "MAX_CSV_BYTES", 100_000)
    assert main(["cross-check", "--no-progress", "--fmu", str(fmu), "--no-native",
                 "--output-dir", str(out)]) == 0
    folder = _folder(out)
    csv = folder / "DiscBrake7DOF_ref.csv"
    rows = csv.read_text().splitlines()[1:]
    assert csv.stat().st_size <= 100_000
    readme = (folder / "ReadMe.md").read_text()
    k = int(readme.split("recorded at every ")[1].split("th communication point")[0])
    assert k > 1 and len(rows) == math.ceil(3001 / k)
    times = [float(r.split(",")[0]) for r in rows[:3]]
    assert times[1] - times[0] == pytest.approx(k * 1e-3)


def test_a_case_with_inputs_copies_them(stood_in, tmp_path):
    fmu = fake_fmu(tmp_path / "B.fmu")
    out = tmp_path / "cc"
    stood_in["n"] = 1
    assert main(["cross-check", "--no-progress", "--fmu", str(fmu), "--no-native", "--case",
                 "ramp_83rpm_1to3MPa", "--output-dir", str(out)]) == 0
    folder = _folder(out)
    assert (folder / "DiscBrake7DOF_in.csv").read_bytes() == \
        (stood_in["cases"] / "ramp_83rpm_1to3MPa" / "DiscBrake7DOF_in.csv").read_bytes()
    assert "(DiscBrake7DOF_in.csv)" in (folder / "ReadMe.md").read_text()


def test_refusals_before_anything_is_written(stood_in, tmp_path, capsys):
    fmu = fake_fmu(tmp_path / "B.fmu")
    twin = fake_fmu(tmp_path / "B2.fmu")
    out = tmp_path / "cc"
    assert main(["cross-check", "--fmu", str(fmu), "--case", "nope", "--output-dir", str(out)]) == 2
    err = capsys.readouterr().err
    assert "--case nope: no such reference case (one of " in err and cc.DEFAULT_CASE in err
    assert main(["cross-check", "--fmu", str(fmu), "--native-fmu", str(twin), "--output-dir", str(out)]) == 2
    assert "are both discbrake FMI 2.0 builds" in capsys.readouterr().err
    other = fake_fmu(tmp_path / "N.fmu", {"k2": 9.1e5}, pythonfmu=False, tool="discbrake-native")
    assert main(["cross-check", "--fmu", str(fmu), "--native-fmu", str(other), "--output-dir", str(out)]) == 2
    assert "carry different brakes" in capsys.readouterr().err
    assert main(["cross-check", "--fmu", str(fmu), "--native-fmu", str(tmp_path / "none.fmu"),
                 "--output-dir", str(out)]) == 2
    assert f"--native-fmu {tmp_path / 'none.fmu'}: does not exist" in capsys.readouterr().err
    assert not out.exists() and FakeRunner.calls == []


def test_two_builds_of_one_brake_are_both_filed(stood_in, tmp_path, capsys):
    fmu = fake_fmu(tmp_path / "B.fmu")
    twin = fake_fmu(tmp_path / "N.fmu", pythonfmu=False, tool="discbrake-native")
    out = tmp_path / "cc"
    stood_in["n"] = 2
    assert main(["cross-check", "--no-progress", "--fmu", str(fmu), "--native-fmu", str(twin),
                 "--output-dir", str(out)]) == 0
    assert _folder(out).is_dir() and _folder(out, "discbrake-native").is_dir()
    stdout = capsys.readouterr().out
    assert stdout.count("    brake: ") == 1 and stdout.count("    ran: ") == 2
    assert "2 FMU folder(s), no problems" in stdout
    stood_in["n"] = 1  # one of the two not counted
    assert main(["cross-check", "--no-progress", "--fmu", str(fmu), "--native-fmu", str(twin),
                 "--output-dir", str(tmp_path / "cc2")]) == 1


def test_differences_at_the_tolerance():
    """Builds of one brake write the same decimal start values: a relative 1e-10 is another brake."""
    assert cc._differences({"a": 1.0}, {"a": 1.0 + 1e-10}) == ["a"]
    assert cc._differences({"a": 1.0}, {"a": 1.0 + 1e-13}) == []


def test_readme_names_the_build_in_its_first_paragraph():
    class Case:
        name = "c"
        record = {"description": "d", "stop_time": 3.0, "step_size": 1e-3, "start_values": {}}

    r = cc._readme("discbrake", "2.0", Case, ["a_y1"], "every communication point", "b", "r", True)
    assert r.startswith("# DiscBrake7DOF (discbrake)\n\n7-DOF fixed-caliper disc-brake vibration model "
                        "with Stribeck friction and stick-slip (Hu & Liu 2017, doi "
                        "10.1155/2017/6023809), the pythonfmu 0.7.0 build (needs a Python 3 in the "
                        "host process; see docs/hosting.md).\n\n")
    assert "from 0 s to 3 s" in r  # no start_time in the record: 0


def test_run_words_marginal_and_the_inputs_run_s_ending():
    w = cc.run_words(_run(rate=0.0, freq=70.0), DEFAULT, _rec(), None)
    assert ": the vibration neither grows nor decays markedly; a_y1 envelope rate " in w
    t = np.arange(0.0, 3.0005, 1e-3)
    res = _run(rate=0.0, freq=90.0)
    inputs = {"brake_pressure": np.array([2e6, 2e6]), "disc_speed": np.array([83.0, 100.0]) * RAD_PER_RPM}
    w = cc.run_words(res, DEFAULT.with_values(A_piston=4e-4), _rec(), inputs)
    assert w.startswith("clamp force 800 N (brake_pressure 2 MPa on A_piston = 0.0004 m2), 83 to 100 rpm")
    assert w.endswith(", near 90 Hz there (measured from this FMU's run)")


def test_a_case_s_own_start_values_are_its_brake(stood_in, tmp_path):
    fmu = fake_fmu(tmp_path / "B.fmu")
    out = tmp_path / "cc"
    stood_in["n"] = 1
    assert main(["cross-check", "--no-progress", "--fmu", str(fmu), "--no-native", "--case",
                 "k2_100rpm_800N", "--output-dir", str(out)]) == 0
    readme = (_folder(out) / "ReadMe.md").read_text()
    assert ("not the paper's: 1 parameter(s) differ, from the reference case's start values (k2): "
            "k2 = 910000 N/m") in readme
    # the case's brake is the brake it is defined for: its description applies
    assert "on the brake the case is defined for: the case's own brake" in readme
