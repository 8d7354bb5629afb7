"""calibrate: free parameters from where squeal was and was not observed (issue 12, part 2).

Observations generated from a known parameter set are all matched and the truth lies in
the feasible interval with the calibrated value; the paper's three dynamometer drags give
the A_piston interval the documentation reports; an impossible observation is named and
exits 1; a frequency the parameters can reach is matched, the paper's 11.1 kHz is not;
bad files exit 2.
"""
from __future__ import annotations

import csv
import json

import pytest

from discbrake7dof.physics import DEFAULT

from harness import units
from harness.analysis import boundary, calibration as C
from harness.cli import main
from harness.parameter_sets import read_ssv
from harness.paper import DYNAMOMETER_DRAGS


def _write(path, header, rows):
    with open(path, "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(header)
        w.writerows(rows)
    return path


def _run(tmp_path, csv_path, *args):
    out = tmp_path / "out"
    rc = main(["calibrate", str(csv_path), "--output-dir", str(out), *args])
    js = json.loads((out / "calibration.json").read_text()) if rc in (0, 1) else None
    return rc, js, out


def _around_boundary(p, speeds, rel=0.08):
    """(force [N], rpm, noise) just above (noise) and below (quiet) p's boundary."""
    rows = []
    for v in speeds:
        fc = boundary.critical_force(v, 2, p=p)
        rows += [(fc * (1 + rel), v, 1), (fc * (1 - rel), v, 0)]
    return rows


def test_delta_mu_is_recovered_from_verdicts_around_its_boundary(tmp_path, capsys):
    truth = DEFAULT.with_values(delta_mu=0.12)
    rows = _around_boundary(truth, (15.0, 42.0, 83.0, 150.0))
    path = _write(tmp_path / "obs.csv", ["force[N]", "rpm", "noise"], rows)
    rc, js, out = _run(tmp_path, path, "--free", "delta_mu")
    assert rc == 0, capsys.readouterr().out
    assert js["matched"] == js["total"] == 8
    (lo, hi), = js["feasible"]["delta_mu"]
    # F_crit is proportional to 1/delta_mu: noise at 1.08 F_crit and quiet at 0.92 F_crit
    # of the truth allow exactly truth/1.08 .. truth/0.92, and the largest worst margin
    # (1.08 d/t - 1 = 1 - 0.92 d/t) is at the truth itself
    assert lo == pytest.approx(0.12 / 1.08, rel=1e-6)
    assert hi == pytest.approx(0.12 / 0.92, rel=1e-6)
    assert js["parameters"]["delta_mu"] == pytest.approx(0.12, rel=1e-5)
    assert js["worst_margin"] == pytest.approx(0.08, rel=1e-4)
    for o in js["observations"]:
        assert o["predicted_noise"] == bool(o["noise"])
        assert (o["margin"] > 0) == o["predicted_noise"] == (o["growth_rate"] > 0)
        assert 70 < o["frequency"] < 85 and o["matched"]
        for key in ("force[N]", "rpm", "noise"):
            assert key in o
    # the .ssv is the whole calibrated brake: the fitted value, every other one the base's
    ssv = read_ssv(out / "calibration.ssv")
    assert ssv == pytest.approx({**DEFAULT.as_dict(), "delta_mu": js["parameters"]["delta_mu"]})
    assert (out / "calibration.png").stat().st_size > 10_000
    assert "feasible delta_mu: [0.111111" in capsys.readouterr().out


def test_k2_is_recovered_inside_its_feasible_interval(tmp_path, capsys):
    truth = DEFAULT.with_values(k2=1.0e6)
    rows = [(units.mpa_from_pa(units.pressure_from_force(F, DEFAULT)),
             units.kmh_from_rpm(v), n) for F, v, n in _around_boundary(truth, (25.0, 83.0, 200.0), 0.02)]
    path = _write(tmp_path / "obs.csv", ["pressure[MPa]", "speed[km/h]", "noise"], rows)
    rc, js, _ = _run(tmp_path, path, "--free", "k2")
    assert rc == 0, capsys.readouterr().out
    assert js["matched"] == js["total"] == 6
    k2 = js["parameters"]["k2"]
    inside = [iv for iv in js["feasible"]["k2"] if iv[0] <= 1.0e6 <= iv[1]]
    assert len(inside) == 1 and inside[0][0] <= k2 <= inside[0][1]
    assert inside[0][1] - inside[0][0] < 0.5e6          # the verdicts do pin it down
    assert abs(k2 - 1.0e6) / 1.0e6 < 0.15


def test_two_free_parameters_match_every_observation(tmp_path):
    truth = DEFAULT.with_values(delta_mu=0.13, omega_s=22.0)
    path = _write(tmp_path / "obs.csv", ["force[N]", "rpm", "noise"],
                  _around_boundary(truth, (15.0, 83.0, 200.0), 0.05))
    rc, js, _ = _run(tmp_path, path, "--free", "delta_mu,omega_s")
    assert rc == 0 and js["matched"] == 6 and "feasible" not in js
    assert js["worst_margin"] > 0.03
    p = DEFAULT.with_values(**js["parameters"])
    for o in js["observations"]:   # the verdicts hold for the reported set, recomputed here
        fc = boundary.critical_force(o["rpm"], 2, p=p)
        assert (o["force[N]"] > fc) == bool(o["noise"])


def _paper_csv(path):
    return _write(path, ["pressure[MPa]", "speed[km/h]", "noise"],
                  [(units.mpa_from_pa(f.pressure), f.speed_kmh, int(f.squeal)) for f in DYNAMOMETER_DRAGS])


def test_the_paper_s_dynamometer_findings_give_the_documented_A_piston_interval(tmp_path, capsys):
    rc, js, _ = _run(tmp_path, _paper_csv(tmp_path / "dyno.csv"), "--free", "A_piston")
    assert rc == 0 and js["matched"] == js["total"] == 3
    (lo, hi), = js["feasible"]["A_piston"]
    fc3 = boundary.critical_force(units.rpm_from_kmh(3.0), 2, p=DEFAULT)
    fc10 = boundary.critical_force(units.rpm_from_kmh(10.0), 2, p=DEFAULT)
    # squeal at 1.5 MPa and 3 km/h: A > F_crit(3 km/h)/1.5 MPa; quiet at 1.0 MPa: A <
    # F_crit/1.0 MPa; quiet at 10 km/h and 1.5 MPa: A < F_crit(10 km/h)/1.5 MPa
    assert lo == pytest.approx(fc3 / 1.5e6, rel=1e-7)
    assert hi == pytest.approx(min(fc3 / 1.0e6, fc10 / 1.5e6), rel=1e-7)
    # docs/model.md: "every area from about 3.3e-4 to 4.0e-4 m^2"; the default 3.6e-4 inside
    assert lo == pytest.approx(3.3e-4, rel=0.02) and hi == pytest.approx(4.0e-4, rel=0.03)
    assert lo < DEFAULT.A_piston < hi and lo < js["parameters"]["A_piston"] < hi
    assert "feasible A_piston: [0.00032567" in capsys.readouterr().out


def test_an_impossible_observation_is_named_and_exits_1(tmp_path, capsys):
    rows = [(1.5, 3.0, 1), (1.0, 3.0, 0),
            (0.2, 10.0, 1)]   # 0.2 MPa * 7.2e-4 m2 = 144 N: stable at 10 km/h for every area
    path = _write(tmp_path / "obs.csv", ["pressure[MPa]", "speed[km/h]", "noise"], rows)
    rc, js, _ = _run(tmp_path, path, "--free", "A_piston")
    out = capsys.readouterr().out
    assert rc == 1
    assert js["matched"] == 2 and js["total"] == 3 and js["impossible"] == [4]
    assert js["feasible"]["A_piston"] == []
    assert "no parameter set inside the bounds matches line 4: 0.2 MPa" in out
    assert [o["matched"] for o in js["observations"]] == [True, True, False]


def test_observations_that_conflict_are_named_apart_from_impossible_ones(tmp_path, capsys):
    rows = [(1.0, 3.0, 1), (1.5, 3.0, 0)]   # noise at the lower pressure, quiet at the higher
    path = _write(tmp_path / "obs.csv", ["pressure[MPa]", "speed[km/h]", "noise"], rows)
    rc, js, _ = _run(tmp_path, path, "--free", "A_piston")
    assert rc == 1 and js["matched"] == 1 and js["impossible"] == []
    assert len(js["conflicting"]) == 1
    assert "can be matched alone, but not together" in capsys.readouterr().out


def test_a_reachable_frequency_is_matched(tmp_path, capsys):
    truth = DEFAULT.with_values(k6=2.0e6)
    rows = []
    for F, v, n in _around_boundary(truth, (25.0, 83.0), 0.15):
        f = C.linear.spectrum(F, v, truth).frequency if n else ""
        rows.append((F, v, n, f))
    path = _write(tmp_path / "obs.csv", ["force[N]", "rpm", "noise", "frequency[Hz]"], rows)
    rc, js, _ = _run(tmp_path, path, "--free", "k6")
    assert rc == 0, capsys.readouterr().out
    assert js["parameters"]["k6"] == pytest.approx(2.0e6, rel=0.01)
    noisy = [o for o in js["observations"] if o["noise"]]
    assert all(o["frequency_matched"] for o in noisy)
    assert all(abs(o["frequency"] - o["frequency[Hz]"]) < 0.01 * o["frequency[Hz]"] for o in noisy)


def test_the_paper_s_kHz_squeal_cannot_be_matched_and_the_note_says_why(tmp_path, capsys):
    path = _write(tmp_path / "obs.csv", ["pressure[MPa]", "speed[km/h]", "noise", "frequency[kHz]"],
                  [(1.5, 3.0, 1, 11.1), (1.0, 3.0, 0, ""), (1.5, 10.0, 0, "")])
    rc, js, _ = _run(tmp_path, path, "--free", "k6")
    out = capsys.readouterr().out
    assert rc == 1 and "78 Hz" in js["note"] and "11.1 kHz" in js["note"] and "note:" in out
    squeal = js["observations"][0]
    assert squeal["verdict_matched"] and squeal["frequency_matched"] is False
    reach = squeal["closest_frequency"]
    # k6 x0.5..x2 moves the unstable mode from about 55 to 100 Hz: the closest to 11.1 kHz is
    # at the stiff end, still two orders of magnitude short
    assert 90 < reach["frequency"] < 200
    assert reach["parameters"]["k6"] == pytest.approx(3.0e6)
    assert js["matched"] == 2


@pytest.mark.parametrize("header, rows, args, message", [
    (["pressure[MPa]", "speed[km/h]"], [(1.5, 3)], ["--free", "A_piston"], "missing column noise"),
    (["pressure[MPa]", "force[N]", "rpm", "noise"], [(1.5, 500, 25, 1)], ["--free", "A_piston"],
     "not both"),
    (["pressure[MPa]", "rpm", "noise"], [(1.5, 25, 2)], ["--free", "A_piston"], "column noise is a yes/no column: give 1 or 0"),
    (["pressure[MPa]", "rpm", "noise"], [(-1.5, 25, 1)], ["--free", "A_piston"], "must be >= 0"),
    (["pressure[MPa]", "rpm", "noise"], [("x", 25, 1)], ["--free", "A_piston"], "not a number"),
    (["pressure[MPa]", "rpm", "noise", "frequency[Hz]"], [(1.0, 25, 0, 80)], ["--free", "A_piston"],
     "quiet observation"),
    (["pressure[MPa]", "rpm", "noise"], [(1.5, 25, 1)], ["--free", "A_pistn"], "not a physics parameter"),
    (["pressure[MPa]", "rpm", "noise"], [(1.5, 25, 1)], ["--free", "A_piston", "--bounds", "k2=1:2"],
     "not a free parameter"),
    (["pressure[MPa]", "rpm", "noise"], [(1.5, 25, 1)], ["--free", "k2", "--bounds", "k2=2e6:1e6"],
     "LO < HI"),
    (["pressure[MPa]", "rpm", "noise"], [(1.5, 25, 1)], ["--free", "m1", "--bounds", "m1=-1:1"],
     "must be > 0"),
    (["pressure[MPa]", "speed[mph]", "noise"], [(1.5, 3, 1)], ["--free", "A_piston"], "unknown"),
])
def test_bad_input_exits_2_with_its_message(tmp_path, capsys, header, rows, args, message):
    path = _write(tmp_path / "obs.csv", header, rows)
    rc = main(["calibrate", str(path), "--output-dir", str(tmp_path / "o"), *args])
    err = capsys.readouterr().err
    assert rc == 2 and message in err, err
    assert not (tmp_path / "o" / "calibration.json").exists()


def test_an_empty_or_missing_file_exits_2(tmp_path, capsys):
    (tmp_path / "e.csv").write_text("pressure[MPa],rpm,noise\n")
    assert main(["calibrate", str(tmp_path / "e.csv"), "--free", "A_piston"]) == 2
    assert "no rows after the header" in capsys.readouterr().err
    assert main(["calibrate", str(tmp_path / "missing.csv"), "--free", "A_piston"]) == 2
    assert "no input file" in capsys.readouterr().err


def test_the_closest_frequency_is_that_of_an_unstable_mode(tmp_path):
    """Softer caliper support (k6) lowers the mode's frequency but raises F_crit: at
    k6 = 0.75e6 the 1.5 MPa / 3 km/h point is stable (F_crit 542.7 N > 540 N), so the
    closest unstable-mode frequency to 40 Hz lies inside the bounds, not at their end."""
    path = _write(tmp_path / "obs.csv", ["pressure[MPa]", "speed[km/h]", "noise", "frequency[Hz]"],
                  [(1.5, 3.0, 1, 40.0)])
    rc, js, _ = _run(tmp_path, path, "--free", "k6")
    assert rc == 1
    reach = js["observations"][0]["closest_frequency"]
    p = DEFAULT.with_values(**reach["parameters"])
    assert 1.5e6 * p.A_piston > boundary.critical_force(units.rpm_from_kmh(3.0), 2, p=p)
    assert reach["parameters"]["k6"] > 0.75e6 and 55.0 < reach["frequency"] < 70.0


def test_a_calibration_that_lands_on_an_implausible_brake_says_which_and_exits_1(tmp_path, capsys):
    """Observations of a brake whose Stribeck speed is 257.76 rad/s (the paper's rpm value read
    as rad/s: a slip speed of 30 m/s) are matched by omega_s near 258 rad/s: every verdict
    matches, but the calibrated brake is no plausible brake, and the report says so."""
    truth = DEFAULT.with_values(omega_s=257.76)
    rows = [(F, v, n) for F, v, n in _around_boundary(truth, (25.0, 83.0, 200.0), 0.05)]
    path = _write(tmp_path / "obs.csv", ["force[N]", "rpm", "noise"], rows)
    rc, js, out = _run(tmp_path, path, "--free", "omega_s", "--bounds", "omega_s=10:400")
    text = capsys.readouterr().out
    assert js["matched"] == js["total"] == 6
    assert rc == 1, text
    assert js["plausible"] is False
    assert [f["name"] for f in js["plausibility"]] == ["omega_s"]
    assert "Stribeck slip speed" in js["plausibility"][0]["quantity"]
    assert "warning: the calibrated brake is not plausible: omega_s = " in text
    assert "not a valid calibration" in text
    assert "NOT a plausible brake" in (out / "calibration.ssv").read_text()
    rc, js, _ = _run(tmp_path, path, "--free", "omega_s", "--bounds", "omega_s=10:400",
                     "--allow-implausible")
    assert rc == 0 and js["plausible"] is False


def test_a_plausible_calibration_says_so(tmp_path):
    truth = DEFAULT.with_values(k2=1.0e6)
    rows = [(F, v, n) for F, v, n in _around_boundary(truth, (25.0, 83.0), 0.05)]
    path = _write(tmp_path / "obs.csv", ["force[N]", "rpm", "noise"], rows)
    rc, js, _ = _run(tmp_path, path, "--free", "k2")
    assert rc == 0 and js["plausible"] is True and js["plausibility"] == []
