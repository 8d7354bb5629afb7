"""The ten one-line slips that passed every test before (issue 18, item 7), each a wrong answer
for a user: every test here fails on the slip it is named after."""
from __future__ import annotations

import json
import math

import numpy as np
import pytest

from discbrake7dof.physics import DEFAULT, RPM
from harness.analysis import boundary, linear
from harness.validation import validate
from harness.validation.reference_set import LoadedCase

#: an asymmetric brake (heavier outer lining): its linings stick at different times
ASYM = DEFAULT.with_values(m1=0.30, m2=0.42, mu_c=0.31, delta_mu=0.18, omega_s=200 * RPM,
                           delta=1.4)


# --------------------------------------------------------------------------- FMI adapter

def test_each_stuck_flag_is_its_own_lining_s(runner):
    """stuck_i is 1 exactly while lining i moves with the disc (slip zero); with m1 != m2 the
    two flags differ in some steps (stuck2 published from lining 1's mode passed before)."""
    from harness import OperatingPoint

    op = OperatingPoint.of(F=1000.0, rpm=150.0, parameters=ASYM)
    res = runner.run(op.start_values(), stop_time=1.5, output_interval=1e-4,
                     outputs=["v_y1", "v_y2", "stuck1", "stuck2"])
    Omega = op.Omega
    for i in (1, 2):
        stuck = res[f"stuck{i}"] > 0
        slip = np.abs(Omega - res[f"v_y{i}"] / ASYM.R_E)
        assert stuck.any(), i
        assert np.all(slip[stuck] <= 1e-6 * Omega), i
        assert np.all(slip[~stuck] > 0.0), i
    assert np.sum(res["stuck1"] != res["stuck2"]) > 50


def test_the_time_domain_verdict_sees_either_lining_stick():
    """run_verdict judges a limit cycle in which only lining 2 sticks (it read stuck1 only)."""
    from harness.analysis.time_domain import run_verdict

    t = np.arange(0.0, 3.0 + 1e-12, 1e-3)

    class Runner:
        def run(self, start, **kw):
            out = np.zeros(len(t), dtype=[(n, float) for n in ("time", "a_y1", "stuck1", "stuck2")])
            out["time"], out["a_y1"] = t, 50.0 * np.sin(2 * np.pi * 78.0 * t)
            out["stuck2"] = (np.sin(2 * np.pi * 78.0 * t) > 0.9).astype(float)
            return out

    v, _ = run_verdict(Runner(), 1000.0, 150.0, DEFAULT)
    assert v.verdict == "limit cycle" and v.sticks_late


# --------------------------------------------------------------------------- validate

_TOL = validate.load_tolerances()


def _case(kind, ref_signal, stop=3.0, dt=1e-3):
    t = np.arange(0.0, stop + dt / 2, dt)
    ref = np.zeros(len(t), dtype=[("time", float), ("a_y1", float)])
    ref["time"], ref["a_y1"] = t, ref_signal(t)
    record = {"name": "synthetic", "kind": kind, "stop_time": stop, "signals": ["a_y1"],
              "windows": {"early": [0.0, 0.5], "final": 0.5, "growth": [0.5, None]}}
    return LoadedCase(folder=None, record=record, reference=ref, inputs=None), t


def _judge(case, t, result):
    checks = validate.judge_case(case, {"time": t, "a_y1": result}, _TOL)
    return {c.metric: c for c in checks}


def test_a_decaying_case_is_compared_over_the_whole_run():
    """A result that leaves the reference after the early window fails nrmse (it was judged
    on the early window only)."""
    ref = lambda t: 100.0 * np.exp(-0.5 * t) * np.sin(2 * np.pi * 78 * t)
    case, t = _case("decaying", ref)
    off = ref(t) * np.where(t > 1.0, 1.3, 1.0)
    assert _judge(case, t, ref(t))["nrmse"].passed
    assert not _judge(case, t, off)["nrmse"].passed


def test_died_out_is_decided_by_the_reference():
    """The reference rings on; a result that dies out fails (deciding 'died out' from the
    result let it pass)."""
    ring = lambda t: 100.0 * np.sin(2 * np.pi * 78 * t)
    case, t = _case("limit_cycle", ring)
    dies = ring(t) * np.where(t > 2.0, 0.0, 1.0)
    checks = _judge(case, t, dies)
    assert not checks["rms_final"].passed
    # and the other way round: the reference died out, a result that rings on fails
    died = lambda t: 100.0 * np.sin(2 * np.pi * 78 * t) * np.where(t > 2.0, 0.0, 1.0)
    case, t = _case("limit_cycle", died)
    assert not _judge(case, t, ring(t))["rms_final"].passed
    assert _judge(case, t, died(t))["rms_final"].passed


def test_the_growth_rate_tolerance_is_in_1_per_s():
    """10.00 against 10.01 1/s: 1e-3 relative (inside 2e-3) but 0.01 1/s apart (outside the
    absolute 2e-3 1/s): fails."""
    ref = lambda t: np.exp(10.0 * t / 3.0) * np.sin(2 * np.pi * 78 * t)
    res = lambda t: np.exp(10.01 * t / 3.0) * np.sin(2 * np.pi * 78 * t)
    case, t = _case("transient", ref)
    g = _judge(case, t, res(t))["growth_rate"]
    assert g.error == pytest.approx(0.01 / 3.0, rel=0.05) and not g.passed
    assert _judge(case, t, ref(t))["growth_rate"].passed


# --------------------------------------------------------------------------- calibrate

def test_a_frequency_match_is_relative():
    """An observed 78 Hz squeal 3 % above the model's is matched with the 5 % tolerance (a
    tolerance read in Hz, 0.05 Hz, refused it)."""
    from harness.analysis import calibration as C, linear

    f_model = linear.spectrum(1000.0, 150.0, DEFAULT).frequency
    obs = [C.Observation(line=2, rpm=150.0, noise=True, force=1000.0, frequency=1.03 * f_model),
           C.Observation(line=3, rpm=150.0, noise=False, force=300.0)]
    space = C.make_space(["k6"], {"k6": (1.49e6, 1.51e6)}, DEFAULT)
    cal = C.calibrate(obs, space, frequency_tolerance=0.05)
    assert cal.frequency_matched[0] is True
    cal = C.calibrate(obs, space, frequency_tolerance=0.02)
    assert cal.frequency_matched[0] is False


# --------------------------------------------------------------------------- uncertainty

def test_a_covariance_in_another_name_order_is_read_by_name(tmp_path):
    from harness.analysis import uncertainty as unc

    names = ["omega_s", "delta", "mu_c", "delta_mu"]   # not the FIT_PARAMETERS order
    sd = {"omega_s": 3.0, "delta": 0.1, "mu_c": 0.002, "delta_mu": 0.004}
    corr = {frozenset(("mu_c", "delta_mu")): -0.5, frozenset(("mu_c", "omega_s")): 0.3,
            frozenset(("delta_mu", "omega_s")): 0.2}
    M = [[sd[a] * sd[b] * (1.0 if a == b else corr.get(frozenset((a, b)), 0.0)) for b in names]
         for a in names]
    path = tmp_path / "friction_fit.json"
    path.write_text(json.dumps({"parameters": {"mu_c": 0.3, "delta_mu": 0.1, "omega_s": 25.0,
                                               "delta": 1.0},
                                "covariance": {"names": names, "matrix": M}}))
    _, cov, _ = unc.read_covariance(path)
    for i, a in enumerate(unc.FIT_PARAMETERS):
        for j, b in enumerate(unc.FIT_PARAMETERS):
            assert cov[i, j] == pytest.approx(M[names.index(a)][names.index(b)]), (a, b)


# --------------------------------------------------------------------------- braking

def test_the_stop_s_clamp_force_is_the_user_s_piston(runner):
    """A stop at 2 MPa on a brake with a larger piston: the clamp force the FMU applies, the one
    reported and the critical speed are that brake's (the paper's A_piston was used)."""
    from harness.analysis import braking

    own = DEFAULT.with_values(A_piston=4.5e-4)
    stop = braking.run_stop(runner, pressure=2e6, v0_kmh=20.0, duration=0.8, p=own)
    assert stop.clamp_force == pytest.approx(2e6 * 4.5e-4)
    assert stop.result["clamp_force"][-1] == pytest.approx(2e6 * 4.5e-4)
    # through boundary.SlopeFamily: the root brentq finds, to its tolerance
    assert stop.critical_rpm == pytest.approx(boundary.critical_speed(2e6 * 4.5e-4, p=own),
                                              rel=1e-10, abs=1e-8)
    assert abs(stop.critical_rpm - boundary.critical_speed(2e6 * 3e-4, p=own)) > 1.0


# --------------------------------------------------------------------------- operating point

def test_set_wins_over_the_parameter_set(tmp_path):
    """--set k2=... beside a .ssv that sets k2 too: --set wins (the .ssv won before)."""
    from harness import options
    from harness.cli import build_parser
    from harness.parameter_sets import write_ssv

    ssv = write_ssv({"k2": 8.0e5, "c2": 40.0}, tmp_path / "b.ssv")
    args = build_parser().parse_args(["stability", "--parameters", str(ssv), "--set", "k2=9e5"])
    p = options.brake_parameters(args)
    assert (p.k2, p.c2) == (9.0e5, 40.0)


def test_the_parameters_base_is_kept():
    """OperatingPoint.of(parameters=brake, overrides=...) is that brake with the overrides (the
    base was ignored: the paper's brake with the overrides)."""
    from harness import OperatingPoint

    op = OperatingPoint.of(F=800.0, rpm=100.0, parameters=ASYM, overrides={"k2": 9e5})
    assert op.parameters == ASYM.with_values(k2=9e5)
    assert op.start_values()["m2"] == ASYM.m2
    assert op.spectrum() == linear.spectrum(800.0, 100.0, ASYM.with_values(k2=9e5))


# --------------------------------------------------------------------------- found by benchmarks/slip_score.py

def test_a_quiet_observation_where_nothing_squeals_is_matched():
    """At a speed where no force makes the brake unstable (F_crit = inf) the margin is -1, so a
    quiet observation there is matched (a margin of 0 there left it unmatched)."""
    from harness.analysis import calibration as C

    flat = DEFAULT.with_values(delta_mu=0.0)  # no Stribeck slope: no negative damping
    assert boundary.critical_force(150.0, 2, p=flat) == math.inf
    quiet = C.Observation(line=2, rpm=150.0, noise=False, force=1000.0)
    assert C.relative_margin(1000.0, math.inf) == -1.0
    assert C.margins(flat, [quiet])[0] == 1.0


def test_kpa_and_bar_columns_are_converted(tmp_path):
    from harness.units import read_signal_csv

    cols = ("time", "brake_pressure", "disc_speed")
    for unit, value in (("kPa", 2000.0), ("bar", 20.0), ("MPa", 2.0), ("Pa", 2e6)):
        path = tmp_path / f"{unit}.csv"
        path.write_text(f"time,brake_pressure[{unit}],disc_speed[rpm]\n0,{value},150\n1,{value},150\n")
        assert read_signal_csv(path, cols)["brake_pressure"][-1] == pytest.approx(2e6), unit


def test_an_earlier_run_s_files_go_when_the_user_s_files_stay(tmp_path, capsys):
    """A folder with a file of the user's: committed file by file, the earlier run's files
    this run did not write are removed (table3_differences.csv of a grid with paper cells)."""
    from harness.cli import main

    d = tmp_path / "D"
    d.mkdir()
    (d / "notes.txt").write_text("mine")
    assert main(["stability", "--forces", "500,1000", "--speeds", "50,150", "--output-dir",
                 str(d)]) == 0
    assert (d / "table3_differences.csv").is_file()
    assert main(["stability", "--forces", "510", "--speeds", "55", "--output-dir", str(d)]) == 0
    assert not (d / "table3_differences.csv").exists()
    assert (d / "notes.txt").read_text() == "mine"
