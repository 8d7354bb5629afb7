"""``discbrake countermeasure``: the smallest change that makes an envelope quiet with a margin,
against a brute-force grid on two free parameters, through the FMU, and on a calibrated brake
(issue 17, item 3)."""
from __future__ import annotations

import json
import math

import numpy as np
import pytest

from discbrake7dof.physics import DEFAULT
from harness import units
from harness.analysis import boundary
from harness.analysis import countermeasure as C
from harness.cli import main
from harness.paper import DYNAMOMETER_DRAGS, ROLLING_RADIUS
from harness.parameter_sets import read_ssv

MARGIN = 0.10


def worst_margin_brute(p, envelope):
    """min_i F_crit(rpm_i)/(P_i A_piston) - 1, one critical force per distinct speed."""
    fc = {v: boundary.critical_force(v, level=2, p=p) for v in {pt.rpm for pt in envelope}}
    return min(fc[pt.rpm] / (pt.pressure * p.A_piston) - 1.0 for pt in envelope)


def test_default_envelope_is_the_paper_dyno_drags_and_one_squeals_in_the_model():
    env = C.default_envelope()
    assert [(pt.pressure, pt.rpm) for pt in env] == [
        (d.pressure, units.rpm_from_kmh(d.speed_kmh, ROLLING_RADIUS)) for d in DYNAMOMETER_DRAGS]
    m = C.margins(env, DEFAULT)
    squeal = [d.squeal for d in DYNAMOMETER_DRAGS]
    assert all((mi < 0) == s for mi, s in zip(m, squeal))  # the paper's brake squeals where the dyno did


def test_the_smallest_change_of_two_parameters_against_a_brute_force_grid():
    env = C.default_envelope()
    lim = C.make_limits(("c6", "k2"), DEFAULT, max_change=0.30)
    cm = C.design(env, lim, MARGIN)
    assert cm.feasible and not cm.blocking
    assert worst_margin_brute(cm.parameters, env) >= MARGIN
    assert cm.margin_after.min() == pytest.approx(MARGIN, abs=1e-4)  # the margin binds at the optimum
    n = 41
    axis = np.linspace(-0.30, 0.30, n)
    h = axis[1] - axis[0]
    best = math.inf
    for a in axis:
        for b in axis:
            p = DEFAULT.with_values(c6=DEFAULT.c6 * (1 + a), k2=DEFAULT.k2 * (1 + b))
            if worst_margin_brute(p, env) >= MARGIN:
                best = min(best, math.hypot(a, b))
    assert math.isfinite(best)
    assert cm.norm_value <= best + 1e-9            # no grid change is smaller and works
    assert best <= cm.norm_value + math.sqrt(2) * h  # and the grid finds one about as small
    assert cm.norm_value == pytest.approx(math.hypot(*cm.change.values()))


def test_when_nothing_inside_the_limits_works_the_best_margin_and_the_blockers_are_named(tmp_path,
                                                                                         capsys):
    env = C.default_envelope()
    out = tmp_path / "c"
    rc = main(["countermeasure", "--free", "c6", "--max-change", "5%", "--no-fmu",
               "--output-dir", str(out)])
    text = capsys.readouterr().out
    assert rc == 1
    data = json.loads((out / "countermeasure.json").read_text())
    assert data["feasible"] is False
    grid = [worst_margin_brute(DEFAULT.with_values(c6=DEFAULT.c6 * (1 + r)), env)
            for r in np.linspace(-0.05, 0.05, 101)]
    assert data["worst_margin_after"] == pytest.approx(max(grid), abs=1e-6)
    assert data["worst_margin_after"] < MARGIN
    blocking = [env[i] for i in data["blocking"]]
    assert blocking and all(C.margin(pt, C.make_limits(("c6",), DEFAULT, 0.05).parameters(
        [data["change"]["c6"]])) < MARGIN for pt in blocking)
    assert "blocking: 1.5 MPa, 25.02 rpm" in text and "best reachable worst margin" in text


def test_countermeasure_through_the_fmu_and_its_parameter_set(fmu_path, tmp_path):
    out = tmp_path / "c"
    rc = main(["countermeasure", "--free", "A_piston,c6", "--fmu", str(fmu_path),
               "--output-dir", str(out), "--margin", "10%"])
    assert rc == 0
    data = json.loads((out / "countermeasure.json").read_text())
    assert {"free", "norm", "feasible", "change", "parameters", "envelope"} <= set(data)
    assert data["free"] == ["A_piston", "c6"] and data["feasible"] is True
    assert "L2" in data["norm"]
    for e in data["envelope"]:
        assert {"pressure_mpa", "rpm", "margin_before", "margin_after", "fmu_before",
                "fmu_after"} <= set(e)
        assert e["margin_after"] >= MARGIN
    squeal = data["envelope"][0]
    assert squeal["margin_before"] < 0
    assert squeal["fmu_before"] in ("growing", "limit cycle")   # the FMU squeals before ...
    assert all(e["fmu_after"] == "decaying" for e in data["envelope"])  # ... and not after
    # the parameter set is the changed brake, and it is quiet with the margin
    values = read_ssv(out / "countermeasure.ssv")
    for name, v in data["parameters"].items():
        assert values[name] == pytest.approx(v, rel=1e-12)
        base = getattr(DEFAULT, name)
        assert v == pytest.approx(base * (1 + data["change"][name]), rel=1e-12)
    p = DEFAULT.with_values(**values)
    assert worst_margin_brute(p, C.default_envelope()) >= MARGIN
    assert {f.name for f in out.iterdir() if not f.name.startswith(".")} == {"countermeasure.json", "countermeasure.ssv",
                                              "boundary.png", "maps.png"}
    # baked into an FMU of its own (build_fmu.py --parameters), the squeal point decays in the
    # FMU's time domain with no start values given
    from harness.analysis.verdict import time_domain_verdict
    from harness.building.pythonfmu import run_builder
    from harness.simulation.fmu import FMURunner

    baked = run_builder("build_fmu.py", tmp_path / "Quiet.fmu", out / "countermeasure.ssv")
    with FMURunner(baked) as r:
        res = r.run({"brake_pressure": 1.5e6,
                     "disc_speed": units.rad_s_from_rpm(C.default_envelope()[0].rpm)},
                    stop_time=3.0, output_interval=1e-3, outputs=["a_y1", "stuck1", "stuck2"])
    v = time_domain_verdict(res["time"], res["a_y1"], np.maximum(res["stuck1"], res["stuck2"]))
    assert v.verdict == "decaying"


@pytest.mark.parametrize("argv, message", [
    (["--free", "c6", "--forces", "500", "--speeds", "25"], "line pressures"),
    (["--free", "c6", "--bounds", "c6=60:80"], "does not contain"),
    (["--free", "c6", "--bounds", "k2=1:2"], "not a free parameter"),
    (["--free", "nope"], "not a physics parameter"),
    (["--free", "c6", "--pressures", "1.5", "--speeds", "0"], "outside the model's range"),
])
def test_countermeasure_refuses_unusable_input(argv, message, tmp_path, capsys):
    assert main(["countermeasure", *argv, "--no-fmu", "--output-dir", str(tmp_path / "x")]) == 2
    assert message in capsys.readouterr().err


def test_the_design_verbs_work_on_a_calibrated_brake(tmp_path):
    """calibrate the piston area to the paper's dyno drags, then modes, sensitivity and
    countermeasure on that brake (--parameters calibration.ssv)."""
    obs = tmp_path / "obs.csv"
    obs.write_text("pressure[MPa],speed[km/h],noise\n" + "".join(
        f"{units.mpa_from_pa(d.pressure):g},{d.speed_kmh:g},{int(d.squeal)}\n"
        for d in DYNAMOMETER_DRAGS))
    assert main(["calibrate", str(obs), "--free", "A_piston", "--output-dir",
                 str(tmp_path / "cal")]) == 0
    ssv = str(tmp_path / "cal" / "calibration.ssv")
    p = DEFAULT.with_values(**read_ssv(ssv))
    assert p.A_piston != DEFAULT.A_piston
    assert main(["modes", "--parameters", ssv, "--pressure", "1.5", "--speed-kmh", "3",
                 "--no-animation", "--output-dir", str(tmp_path / "m")]) == 0
    pt = json.loads((tmp_path / "m" / "modes.json").read_text())["points"][0]
    assert pt["force"] == pytest.approx(1.5e6 * p.A_piston)
    assert main(["sensitivity", "--parameters", ssv, "--pressure", "1.5", "--speed-kmh", "3",
                 "--output-dir", str(tmp_path / "s")]) == 0
    s = json.loads((tmp_path / "s" / "sensitivity.json").read_text())
    assert s["critical_force"] == pytest.approx(
        boundary.critical_force(units.rpm_from_kmh(3.0), level=2, p=p), rel=1e-9)
    assert main(["countermeasure", "--parameters", ssv, "--free", "c6", "--no-fmu",
                 "--output-dir", str(tmp_path / "c")]) == 0
    c = json.loads((tmp_path / "c" / "countermeasure.json").read_text())
    assert c["feasible"] and all(e["margin_after"] >= MARGIN for e in c["envelope"])
    assert c["envelope"][0]["margin_before"] == pytest.approx(
        C.margin(C.default_envelope()[0], p), rel=1e-9)


def test_the_robust_option_keeps_the_probability_of_instability_below_p():
    """--probability 5 % with no deterministic margin: the change must leave at most 5 % of the
    Stribeck fit's samples unstable at every point; checked with independent draws and the
    full critical-force root search (not the Monte Carlo's y-block shortcut)."""
    from harness.analysis import uncertainty as unc

    env = C.default_envelope()
    lim = C.make_limits(("c6", "k2"), DEFAULT, max_change=0.30)
    plain = C.design(env, lim, 0.0)
    cm = C.design_robust(env, lim, 0.0, C.Robust(0.05, samples=2000, seed=0))
    assert cm.feasible and np.all(cm.probability_after <= 0.05)
    assert cm.probability_before[0] > 0.5  # the squeal point is unstable for most samples before
    assert cm.norm_value > plain.norm_value + 0.01  # robustness costs a larger change
    assert cm.margin_after.min() > 0.02          # a deterministic margin it did not ask for
    draws = unc.draw_samples(300, 123, dict(unc.FIT_STANDARD_ERROR), base=cm.parameters)
    squeal = env[0]
    F = squeal.force(cm.parameters)
    share = np.mean([boundary.critical_force(squeal.rpm, level=2, p=draws.parameters(i)) < F
                     for i in range(draws.n)])
    assert share <= 0.05 + 3 * math.sqrt(0.05 * 0.95 / draws.n)
    draws0 = unc.draw_samples(300, 123, dict(unc.FIT_STANDARD_ERROR), base=plain.parameters)
    F0 = squeal.force(plain.parameters)
    share0 = np.mean([boundary.critical_force(squeal.rpm, level=2, p=draws0.parameters(i)) < F0
                      for i in range(draws0.n)])
    assert share0 > 0.25  # without the option the margin-0 change is a coin toss


def test_the_robust_option_samples_a_friction_fit_s_covariance(tmp_path, capsys):
    """--covariance: correlated draws centred on the fit, as discbrake uncertainty does."""
    names = ["mu_c", "delta_mu", "omega_s"]
    sd = np.array([0.003, 0.004, 1.5])
    corr = np.array([[1.0, -0.8, 0.2], [-0.8, 1.0, 0.3], [0.2, 0.3, 1.0]])
    fit = tmp_path / "friction_fit.json"
    fit.write_text(json.dumps({"parameters": {"mu_c": 0.28, "delta_mu": 0.15, "omega_s": 26.0},
                               "covariance": {"names": names,
                                              "matrix": (corr * np.outer(sd, sd)).tolist()}}))
    out = tmp_path / "c"
    rc = main(["countermeasure", "--free", "c6", "--max-change", "50%", "--margin", "0",
               "--probability", "10%", "--covariance", str(fit), "--samples", "1000",
               "--no-fmu", "--output-dir", str(out)])
    assert rc == 0, capsys.readouterr().err
    data = json.loads((out / "countermeasure.json").read_text())
    assert data["probability"] == pytest.approx(0.10) and data["samples"] == 1000
    assert data["all_parameters"]["delta_mu"] == 0.15  # centred on the fit
    assert all(e["probability_after"] <= 0.10 for e in data["envelope"])
    assert max(e["probability_before"] for e in data["envelope"]) > 0.10
    assert main(["countermeasure", "--free", "c6", "--covariance", str(fit), "--no-fmu",
                 "--output-dir", str(tmp_path / "d")]) == 2
    assert "give --probability too" in capsys.readouterr().err


def test_an_envelope_from_a_csv_is_the_same_as_the_grid(tmp_path):
    csv_path = tmp_path / "points.csv"
    csv_path.write_text("pressure[MPa],speed[km/h]\n1.2,3\n1.4,5\n")
    runs = {}
    for name, argv in (("csv", ["--envelope", str(csv_path)]),
                       ("grid", ["--pressures", "1.2,1.4", "--speeds-kmh", "3,5"])):
        out = tmp_path / name
        assert main(["countermeasure", "--free", "c6", "--no-fmu", *argv,
                     "--output-dir", str(out)]) == 0
        runs[name] = json.loads((out / "countermeasure.json").read_text())
    csv_pts = {(e["pressure_mpa"], round(e["rpm"], 9)): e for e in runs["csv"]["envelope"]}
    assert len(csv_pts) == 2 and len(runs["grid"]["envelope"]) == 4
    for e in runs["grid"]["envelope"]:
        key = (e["pressure_mpa"], round(e["rpm"], 9))
        if key in csv_pts:
            assert csv_pts[key]["margin_before"] == pytest.approx(e["margin_before"], rel=1e-12)
    assert main(["countermeasure", "--free", "c6", "--no-fmu", "--envelope", str(csv_path),
                 "--pressures", "1", "--speeds", "25", "--output-dir", str(tmp_path / "x")]) == 2


def test_the_design_verbs_work_on_a_brake_from_fit_friction(tmp_path):
    """fit-friction with delta free on a sampled Stribeck curve, then the three verbs on its
    friction.ssv (and countermeasure's robust option on its covariance)."""
    from discbrake7dof.physics import RPM
    from harness.analysis import friction_fit as ff
    from harness.analysis import sensitivity as S

    data = ff.sample_paper_curve(n=300, noise=0.006, seed=9, p=DEFAULT)
    csv_path = tmp_path / "mu.csv"
    csv_path.write_text("rpm,mu\n" + "".join(f"{float(v) / RPM!r},{float(m)!r}\n"
                                              for v, m in zip(data.speed, data.mu)))
    assert main(["fit-friction", str(csv_path), "--output-dir", str(tmp_path / "f")]) == 0
    ssv, fit = str(tmp_path / "f" / "friction.ssv"), str(tmp_path / "f" / "friction_fit.json")
    p = DEFAULT.with_values(**read_ssv(ssv))
    assert p.delta != 1.0 and p.delta_mu != DEFAULT.delta_mu
    assert main(["modes", "--parameters", ssv, "--pressures", "1:2:3", "--speed-kmh", "3",
                 "--no-animation", "--output-dir", str(tmp_path / "m")]) == 0
    assert main(["sensitivity", "--parameters", ssv, "--output-dir", str(tmp_path / "s")]) == 0
    s = json.loads((tmp_path / "s" / "sensitivity.json").read_text())
    ref = S.at_point(1000.0, 150.0, p)
    assert s["derivatives"]["growth_rate"]["c6"] == pytest.approx(ref.derivatives["c6"], rel=1e-12)
    if p.delta != 1.0:  # no critical speed in stability's sense: null, not a number
        assert all(v is None for v in s["elasticities"]["critical_speed"].values())
    assert main(["countermeasure", "--parameters", ssv, "--free", "c6,k2", "--probability", "10%",
                 "--covariance", fit, "--samples", "500", "--no-fmu",
                 "--output-dir", str(tmp_path / "c")]) == 0
    c = json.loads((tmp_path / "c" / "countermeasure.json").read_text())
    assert c["feasible"] and all(e["probability_after"] <= 0.10 for e in c["envelope"])
    assert c["all_parameters"]["delta"] == p.delta


# --------------------------------------------------------------------------- issue 23

@pytest.mark.parametrize("argv, message", [
    (["--margin", "-10%"], "--margin must be >= 0 %, got -10%: a negative margin accepts a brake "
                           "that is unstable"),
    (["--margin=-0.1"], "--margin must be >= 0 %"),
    (["--margin", "200"], "--margin 200 is read as a fraction, 20000 %: did you mean 200 %?"),
    (["--margin", "30"], "did you mean 30 %? write 30% or 0.3"),
    (["--margin", "200%"], "--margin must be <= 100 %"),
    (["--max-change", "30"], "did you mean 30 %? write 30% or 0.3"),
    (["--max-change", "30"], "100 % is the largest change"),
    (["--max-change", "150%"], "100 % is the largest change"),
    (["--max-change", "0"], "--max-change must be > 0 %"),
    (["--probability", "5"], "did you mean 5 %? write 5% or 0.05"),
])
def test_countermeasure_refuses_a_margin_or_change_it_would_misread(argv, message, tmp_path,
                                                                   capsys):
    """--margin -10% ran (an .ssv 'quiet with the margin -10 %' of an unstable brake), --margin
    200 was read as 20000 % and --max-change 30 as 3000 %, all without a word."""
    out = tmp_path / "x"
    assert main(["countermeasure", "--free", "c6", *argv, "--no-fmu", "--output-dir",
                 str(out)]) == 2
    err = capsys.readouterr().err
    assert message in err and "Traceback" not in err
    assert not out.exists()


@pytest.mark.parametrize("text, value", [("10%", 0.10), ("0.1", 0.10), ("0", 0.0), ("100%", 1.0),
                                         ("1", 1.0), (" 15 % ", 0.15)])
def test_the_margin_spellings(text, value):
    from harness.commands.countermeasure import MARGIN_TYPE

    assert MARGIN_TYPE(text) == pytest.approx(value)


def test_holding_the_torque_per_mpa_holds_it_and_costs_norm():
    """A_piston and R_E free: the smallest change shrinks the piston (less clamp force per
    MPa) and so the brake's torque per MPa; --hold-torque keeps 2 mu_c A_piston R_E."""
    env = C.default_envelope()
    lim = C.make_limits(("A_piston", "R_E", "c6"), DEFAULT, max_change=0.30)
    free = C.design(env, lim, MARGIN)
    held = C.design(env, lim, MARGIN, hold_torque=True)
    assert free.feasible and held.feasible and held.hold_torque and not free.hold_torque

    def torque(p):
        return 2 * p.mu_c * p.A_piston * p.R_E * 1e6

    assert free.torque_before == pytest.approx(torque(DEFAULT))
    assert abs(free.torque_change) > 0.01                    # without: the torque moves
    assert free.torque_after == pytest.approx(torque(free.parameters))
    assert torque(held.parameters) == pytest.approx(torque(DEFAULT), rel=1e-12)  # with: it holds
    assert held.change["A_piston"] != 0.0 or held.change["R_E"] != 0.0 or held.change["c6"] != 0.0
    assert worst_margin_brute(held.parameters, env) >= MARGIN
    assert held.norm_value >= free.norm_value - 1e-9       # a constraint can only cost


def test_the_torque_per_mpa_is_reported_beside_the_margin(tmp_path, capsys):
    out = tmp_path / "c"
    assert main(["countermeasure", "--free", "A_piston,c6", "--no-fmu",
                 "--output-dir", str(out)]) == 0
    text = capsys.readouterr().out
    data = json.loads((out / "countermeasure.json").read_text())
    t = data["torque_per_mpa"]
    p = DEFAULT.with_values(**data["parameters"])
    assert t["before"] == pytest.approx(2 * DEFAULT.mu_c * DEFAULT.A_piston * DEFAULT.R_E * 1e6)
    assert t["after"] == pytest.approx(2 * p.mu_c * p.A_piston * p.R_E * 1e6)
    assert t["change"] == pytest.approx(data["change"]["A_piston"])  # T is linear in A_piston
    assert t["held"] is False and t["change"] < -0.01
    assert (f"brake torque per MPa (2 mu_c A_piston R_E): {t['before']:.4g} -> {t['after']:.4g} "
            f"N m/MPa ({100 * t['change']:+.2f} %; --hold-torque keeps it)") in text
    assert main(["countermeasure", "--free", "A_piston,c6", "--no-fmu", "--hold-torque",
                 "--output-dir", str(tmp_path / "h")]) == 0
    data = json.loads((tmp_path / "h" / "countermeasure.json").read_text())
    assert data["torque_per_mpa"]["held"] is True
    assert abs(data["torque_per_mpa"]["change"]) <= 1e-8
    assert "held)" in capsys.readouterr().out


def test_a_proposal_that_is_no_plausible_brake_says_which_and_exits_1(tmp_path, capsys):
    """At 1.8 MPa and 25 rpm the smallest change of k2 alone that reaches the margin softens it
    by 99 %: the lining would deflect 39 mm under its friction force."""
    argv = ["countermeasure", "--free", "k2", "--bounds", "k2=1000:750000", "--pressures", "1.8",
            "--speeds", "25", "--no-fmu"]
    out = tmp_path / "c"
    assert main([*argv, "--output-dir", str(out)]) == 1
    text = capsys.readouterr().out
    data = json.loads((out / "countermeasure.json").read_text())
    assert data["feasible"] is True and data["plausible"] is False
    assert [f["name"] for f in data["plausibility"]] == ["k2"]
    assert "static deflection" in data["plausibility"][0]["quantity"]
    assert "warning: the changed brake is not plausible: k2 = " in text
    assert "not a valid countermeasure" in text
    assert "NOT a plausible brake" in (out / "countermeasure.ssv").read_text()
    # accepted with --allow-implausible, the warning kept
    assert main([*argv, "--allow-implausible", "--output-dir", str(tmp_path / "a")]) == 0
    data = json.loads((tmp_path / "a" / "countermeasure.json").read_text())
    assert data["plausible"] is False and data["plausibility"]
    # the paper's envelope with the default limits gives a plausible brake
    assert main(["countermeasure", "--free", "c6,k2", "--no-fmu", "--output-dir",
                 str(tmp_path / "p")]) == 0
    data = json.loads((tmp_path / "p" / "countermeasure.json").read_text())
    assert data["plausible"] is True and data["plausibility"] == []


def test_holding_the_torque_with_the_piston_alone_free_leaves_nothing_to_change():
    """A_piston is the only free parameter: holding 2 mu_c A_piston R_E pins it, so the paper's
    squealing drag cannot be made quiet (without the hold a smaller piston does it)."""
    env = C.default_envelope()
    lim = C.make_limits(("A_piston",), DEFAULT, max_change=0.30)
    assert C.design(env, lim, MARGIN).feasible
    held = C.design(env, lim, MARGIN, hold_torque=True)
    assert not held.feasible and held.blocking
    assert held.change["A_piston"] == pytest.approx(0.0, abs=1e-12)
    assert held.torque_change == pytest.approx(0.0, abs=1e-12)
    # nothing free acts on the torque: the hold is vacuous, and recorded
    other = C.design(env, C.make_limits(("c6", "k2"), DEFAULT, max_change=0.30), MARGIN,
                     hold_torque=True)
    assert other.feasible and other.hold_torque and other.torque_change == 0.0
