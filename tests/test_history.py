"""The history verb: CSVs and paper-style figures, convergence of the stable case to eq. 9,
time-varying inputs from a CSV, and exit code 2 on bad input."""
from __future__ import annotations

import json

import numpy as np
import pytest
from harness.analysis.history import read_result_csv

from discbrake7dof import physics
from discbrake7dof.physics import RPM
from harness.analysis import history as H
from harness.cli import main
from discbrake7dof.physics import DEFAULT  # the paper's brake, passed explicitly

PNG = b"\x89PNG\r\n\x1a\n"


def test_paper_cases_produce_csvs_and_figures(fmu_path, tmp_path):
    rc = main(["history", "--fmu", str(fmu_path), "--output-dir", str(tmp_path),
               "--output-interval", "5e-4"])
    assert rc == 0
    rms = {}
    for name in ("paper_150rpm_500N", "paper_150rpm_1000N", "paper_15rpm_500N"):
        folder = tmp_path / name
        res = read_result_csv(folder / "result.csv")
        assert res["time"][0] == 0.0 and res["time"][-1] == pytest.approx(3.0)
        assert res.size == 6001
        for q in H.PLOTTED:
            for col in (f"a_{q}", q, f"v_{q}"):
                assert np.all(np.isfinite(res[col])), col
        for fig in ("accelerations.png", "phase.png", "spectrum.png"):
            data = (folder / fig).read_bytes()
            assert data[:8] == PNG and len(data) > 20_000, fig
        summary = json.loads((folder / "summary.json").read_text())
        rms[name] = summary["signals"]["y1"]["rms_accel_final"]
        # the spectrum's peak is the dominant frequency, at the y-mode of the linearization
        f, P = H.final_window_psd(res["time"], res["a_y1"], H.final_window_start(res["time"]))
        f_dom = summary["signals"]["y1"]["dominant_frequency_Hz"]
        assert abs(f[np.argmax(P)] - f_dom) <= f[1] - f[0]
        assert summary["linearization"]["frequency_Hz"] == pytest.approx(f_dom, rel=0.01)
        # the x-motion decays after the step in every case (xc, xd stay at zero)
        assert summary["signals"]["x1"]["rms_accel_final"] < 1e-6 * np.max(np.abs(res["a_x1"]))
    # the unstable cases are the ones whose linearization has unstable eigenvalues
    n_unstable = {name: json.loads((tmp_path / name / "summary.json").read_text())
                  ["linearization"]["n_unstable"] for name in rms}
    assert n_unstable == {"paper_150rpm_500N": 0, "paper_150rpm_1000N": 2, "paper_15rpm_500N": 2}
    # paper: the stable case decays; 15 rpm is unstable at a lower amplitude than 150 rpm/1000 N
    assert rms["paper_150rpm_500N"] < 0.1 * rms["paper_15rpm_500N"]
    assert rms["paper_15rpm_500N"] < 0.5 * rms["paper_150rpm_1000N"]


def test_stable_case_phase_trajectory_converges_to_equilibrium(fmu_path, tmp_path):
    """F = 500 N, 150 rpm from rest, run to 8 s: every phase trajectory spirals into eq. 9."""
    rc = main(["history", "--fmu", str(fmu_path), "--force", "500", "--rpm", "150",
               "--stop-time", "8", "--output-interval", "1e-3", "--name", "stable",
               "--output-dir", str(tmp_path)])
    assert rc == 0
    res = read_result_csv(tmp_path / "stable" / "result.csv")
    t = res["time"]
    eq = physics.equilibrium(500.0, 150.0 * RPM, DEFAULT)
    summary = json.loads((tmp_path / "stable" / "summary.json").read_text())
    for q in H.PLOTTED:
        qe = eq[physics.COORDINATES.index(q)]
        assert summary["equilibrium"][q] == pytest.approx(qe)
        omega = 2 * np.pi * 77.4  # the y-mode frequency scales velocity to displacement
        dist = np.hypot(res[q] - qe, res[f"v_{q}"] / omega)
        first = dist[(t > 0) & (t <= 0.5)].max()
        windows = [dist[(t > a) & (t <= a + 0.5)].max() for a in np.arange(0.0, 8.0, 0.5)]
        scale = max(abs(qe), 1e-4)
        # the distance to the focus shrinks window by window (until it reaches rounding) ...
        assert all(b < a or b < 1e-10 * scale for a, b in zip(windows, windows[1:])), (q, windows)
        # ... by orders of magnitude (the slowest mode decays at 1.46 1/s: exp(-1.46 * 7.5))
        assert windows[-1] < 1e-3 * first, q
        # the final state is the equilibrium of eq. 9 (relative to the static deflection)
        assert abs(res[q][-1] - qe) < 1e-3 * scale, q
        assert abs(res[f"v_{q}"][-1]) < 1e-3 * scale * omega, q


def test_from_equilibrium_stays_there(fmu_path, tmp_path):
    rc = main(["history", "--fmu", str(fmu_path), "--pressure", "1.0", "--rpm", "250",
               "--from-equilibrium", "--stop-time", "0.2", "--output-interval", "1e-3",
               "--output-dir", str(tmp_path)])
    assert rc == 0
    folder = next(p for p in tmp_path.iterdir() if not p.name.startswith("."))
    assert folder.name.endswith("_eq")
    res = read_result_csv(folder / "result.csv")
    eq = physics.equilibrium(1.0e6 * physics.DEFAULT.A_piston, 250 * RPM, DEFAULT)
    for i, q in enumerate(physics.COORDINATES[:5]):
        assert np.max(np.abs(res[q] - eq[i])) < 1e-9 * max(abs(eq[i]), 1e-4), q


def test_time_varying_inputs_from_csv(fmu_path, tmp_path):
    csv = tmp_path / "stop.csv"
    csv.write_text('"time","brake_pressure","disc_speed"\n0,1e6,40\n0.4,2e6,10\n')
    rc = main(["history", "--fmu", str(fmu_path), "--inputs", str(csv), "--output-interval",
               "1e-3", "--output-dir", str(tmp_path / "out")])
    assert rc == 0
    res = read_result_csv(tmp_path / "out" / "stop" / "result.csv")
    assert res["time"][-1] == pytest.approx(0.4)  # stop time from the CSV
    A = physics.DEFAULT.A_piston
    expected = np.interp(res["time"], [0, 0.4], [1e6 * A, 2e6 * A])
    # the FMU holds each input over a communication step: within one step of the ramp
    assert np.max(np.abs(res["clamp_force"] - expected)) <= 1e6 * A / 0.4 * 1e-3 * 1.01
    assert (tmp_path / "out" / "stop" / "phase.png").read_bytes()[:8] == PNG


@pytest.mark.parametrize("args, message", [
    (["--rpm", "100"], "--force N or --pressure MPa"),
    (["--force", "500"], "--rpm or --speed-kmh"),
    (["--force", "-5", "--rpm", "100"], ">= 0"),
    (["--force", "500", "--rpm", "100", "--output-interval", "0"], "--output-interval must be > 0"),
    (["--force", "500", "--rpm", "100", "--stop-time", "-1"], "--stop-time must be > 0"),
    (["--force", "500", "--rpm", "100", "--stop-time", "0"], "--stop-time must be > 0"),
    (["--force", "500", "--rpm", "nan"], "finite"),
    (["--force", "500", "--rpm", "100", "--set", "k2"], "NAME=VALUE"),
    (["--force", "500", "--rpm", "100", "--set", "k9=1"], "unknown parameter 'k9'"),
    (["--force", "500", "--rpm", "100", "--set", "m2=-1"], "m2 must be > 0"),
    (["--inputs", "MISSING"], "no input file"),
    (["--inputs", "BADCOLS"], "missing column"),
    (["--inputs", "BADTEXT"], "is not a number"),
    (["--inputs", "BADUNIT"], "unknown pressure unit 'psi'"),
    (["--fmu", "MISSING.fmu", "--force", "500", "--rpm", "100"], "does not exist"),
    (["--stop-time", "1e6", "--output-interval", "1e-6"], "1e+12 time points"),
])
def test_bad_input_exits_2(tmp_path, capsys, args, message):
    (tmp_path / "badcols.csv").write_text('"time","p","w"\n0,1,2\n')
    (tmp_path / "badtext.csv").write_text('"time","brake_pressure","disc_speed"\n0,abc,2\n')
    (tmp_path / "badunit.csv").write_text('time,brake_pressure[psi],disc_speed\n0,1,2\n')
    subst = {"MISSING": str(tmp_path / "missing.csv"), "BADCOLS": str(tmp_path / "badcols.csv"),
             "BADUNIT": str(tmp_path / "badunit.csv"),
             "BADTEXT": str(tmp_path / "badtext.csv"), "MISSING.fmu": str(tmp_path / "no.fmu")}
    args = [subst.get(a, a) for a in args]
    rc = main(["history", *args, "--output-dir", str(tmp_path / "out")])
    err = capsys.readouterr().err
    assert rc == 2, err
    assert message in err
    assert not (tmp_path / "out").exists()  # refused before anything was created


def test_conflicting_operating_point_options_exit_2(capsys):
    assert main(["history", "--force", "500", "--pressure", "1", "--rpm", "100"]) == 2
    assert "not allowed with" in capsys.readouterr().err


def test_summary_reports_no_frequency_for_a_signal_at_rest():
    """summary.json: a dominant frequency only where the final-window RMS acceleration about
    the mean reaches H.FREQUENCY_FLOOR (1e-9 m/s2); below it, null."""
    case = H.operating_point_case(F=500.0, rpm=150.0, stop_time=1.0, output_interval=1e-4, p=DEFAULT)
    t = np.arange(0.0, 1.0 + 5e-5, 1e-4)
    names = ["time", "stuck1"] + [f"a_{q}" for q in H.PLOTTED] + list(H.PLOTTED) \
        + [f"v_{q}" for q in H.PLOTTED]
    res = np.zeros(t.size, dtype=[(n, float) for n in names])
    res["time"] = t
    sine = np.sin(2 * np.pi * 77.0 * t)
    res["a_y1"] = 3.0 * sine               # a vibration
    res["a_x1"] = 1e-12 * sine             # rounding of a signal at rest
    res["a_y2"] = 3e-9 * sine              # just above the floor (RMS 2.1e-9 m/s2)
    res["a_yc"] = 5.0 + 1e-12 * sine       # a constant offset is not a vibration either
    summary = json.loads(json.dumps(H.summarize(case, res)))
    signals = summary["signals"]
    assert signals["y1"]["dominant_frequency_Hz"] == pytest.approx(77.0, abs=0.05)
    assert signals["y2"]["dominant_frequency_Hz"] == pytest.approx(77.0, abs=0.05)
    assert signals["x1"]["dominant_frequency_Hz"] is None
    assert signals["yc"]["dominant_frequency_Hz"] is None
    assert signals["x2"]["dominant_frequency_Hz"] is None      # all zeros
    assert signals["x1"]["rms_accel_final"] == pytest.approx(1e-12 / np.sqrt(2), rel=0.01)


def test_spectrum_of_a_signal_at_rest_warns_nothing_and_says_why(tmp_path):
    """A run from its equilibrium that stays there (25 rpm, 1000 N: a_y1 exactly 0): the
    spectrogram of a zero signal was log10(0) and a RuntimeWarning on stderr; now the figure
    says there is nothing to show, without a warning. A vibration still gets its spectrogram."""
    import warnings

    case = H.operating_point_case(F=1000.0, rpm=25.0, stop_time=1.0, output_interval=1e-4,
                                  p=DEFAULT)
    t = np.arange(0.0, 1.0 + 5e-5, 1e-4)
    names = ["time", "stuck1"] + [f"a_{q}" for q in H.PLOTTED] + list(H.PLOTTED) \
        + [f"v_{q}" for q in H.PLOTTED]
    res = np.zeros(t.size, dtype=[(n, float) for n in names])
    res["time"] = t
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        H.plot_spectrum(case, res, tmp_path / "rest.png")
        res["a_y1"] = np.where(t < 0.5, 0.0, np.sin(2 * np.pi * 77.0 * t))  # silent, then not
        H.plot_spectrum(case, res, tmp_path / "vibration.png")
    for name in ("rest.png", "vibration.png"):
        assert (tmp_path / name).read_bytes()[:8] == PNG
