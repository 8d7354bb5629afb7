"""The brake object (harness/brake.py): its layers, types, sources, views, checks and the
operating points it checks the physics at (issue 23 s.7).

FMU-free: a build is a zip holding only a modelDescription (tests/design_fake_fmu.py), which
is all the brake reads of it. Fast: the design mutation suite runs these once per mutant.
"""
from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path

import pytest

from discbrake7dof.physics import DEFAULT
from discbrake7dof import stepper

from harness import brake as B
from harness import options
from harness.errors import UsageError

sys.path.insert(0, str(Path(__file__).parent))
from design_fake_fmu import fake_fmu  # noqa: E402

RAD_PER_RPM = 2.0 * math.pi / 60.0


def ns(**kw):
    base = dict(fmu=None, parameters=None, overrides=[], covariance=None, settings_apply={},
                verb="modes", force=None, pressure=None, rpm=None, speed_kmh=None, forces=None,
                pressures=None, speeds=None, speeds_kmh=None, rolling_radius=0.318)
    base.update(kw)
    return argparse.Namespace(**base)


# --------------------------------------------------------------------------- values

@pytest.mark.parametrize("value, expect", [
    (True, True), (False, False), (1, True), (0, False), (1.0, True), (0.0, False),
    ("1", True), ("0", False), ("true", True), ("FALSE", False), (" Yes ", True), ("no", False),
    ("on", True), ("Off", False), ("1.0", True), ("0.0", False)])
def test_a_boolean_setting_takes_the_documented_spellings(value, expect):
    assert B.parse_setting("start_at_equilibrium", value) is expect


@pytest.mark.parametrize("value", [2, 0.5, "2", "0.5", "maybe", "", -1, "y", "n", "t", "f"])
def test_a_boolean_setting_refuses_other_values(value):
    with pytest.raises(UsageError) as e:
        B.parse_setting("start_at_equilibrium", value, "MY.ssv")
    assert str(e.value) == (f"MY.ssv: start_at_equilibrium is a Boolean: give 1 or 0 (true/false, "
                            f"yes/no, on/off), got {value!r}")


def test_a_real_setting():
    assert B.parse_setting("max_step", "1e-5") == 1e-5
    assert B.parse_setting("max_step", 2e-5) == 2e-5
    with pytest.raises(UsageError, match=r"^max_step must be a number in s, got 'x'$"):
        B.parse_setting("max_step", "x")
    with pytest.raises(UsageError, match=r"^--set: max_step must be a number in s, got None$"):
        B.parse_setting("max_step", None, "--set")
    with pytest.raises(UsageError, match=r"^max_step must be a finite number, got 'inf'$"):
        B.parse_setting("max_step", "inf")
    with pytest.raises(UsageError, match=r"^MY\.ssv: max_step must be a finite number, got 'nan'$"):
        B.parse_setting("max_step", "nan", "MY.ssv")


def test_parse_parameter():
    assert B.parse_parameter("k2", "9.1e5") == 9.1e5 and B.parse_parameter("k2", 3) == 3.0
    with pytest.raises(UsageError, match=r"^x.ssv: k2 is a number in N/m, got the Boolean True$"):
        B.parse_parameter("k2", True, "x.ssv")
    with pytest.raises(UsageError, match=r"^k2 must be a number in N/m, got 'stiff'$"):
        B.parse_parameter("k2", "stiff")
    with pytest.raises(UsageError, match=r"^--set: m1 must be a finite number, got nan$"):
        B.parse_parameter("m1", math.nan, "--set")


def test_split_layer():
    physics, settings = B.split_layer({"k2": "9e5", "max_step": "1e-5", "start_at_equilibrium": "1",
                                       "mu_c": 0.3}, "L")
    assert physics == {"k2": 9e5, "mu_c": 0.3}
    assert settings == {"max_step": 1e-5, "start_at_equilibrium": True}
    assert B.split_layer(None) == ({}, {})
    with pytest.raises(UsageError) as e:
        B.split_layer({"k7": 1.0}, "L")
    assert str(e.value).startswith("L: unknown parameter 'k7': the FMU's parameters are m1, ")
    assert "start_at_equilibrium" in str(e.value) and "max_step" in str(e.value)


# --------------------------------------------------------------------------- the Brake

def test_brake_of_and_its_views():
    paper = B.Brake.of(DEFAULT)
    assert paper.is_paper and paper.differences() == {} and paper.origin() == ""
    assert set(paper.sources.values()) == {"paper"} and set(paper.sources) == set(B.PARAMETER_NAMES)
    assert paper.headline() == "brake: the paper's (Hu & Liu 2017, Table 1)"
    own = DEFAULT.with_values(k2=9.1e5, c6=60.0)
    b = B.Brake.of(own, "MY.ssv")
    assert not b.is_paper
    assert set(b.sources.values()) == {"MY.ssv"}
    assert b.differences() == {"k2": 9.1e5, "c6": 60.0}
    assert b.differences(own) == {} and b.differences(DEFAULT.with_values(k2=9.1e5)) == {"c6": 60.0}
    assert b.origin() == "MY.ssv"
    h = b.headline()
    assert h.startswith("brake: MY.ssv, 2 parameters differ from the paper's: ")
    assert f"k2 = 910000 N/m (paper {DEFAULT.k2:.6g} N/m)" in h and "c6 = 60 N.s/m" in h
    mixed = B.Brake.of(DEFAULT.with_values(k2=9.1e5), "MY.ssv")
    assert mixed.sources["k2"] == "MY.ssv" and mixed.sources["m1"] == "MY.ssv"  # one source: all
    one = B.Brake.of(DEFAULT.with_values(mu_c=0.38))
    assert one.sources["mu_c"] == "paper"  # no source given: the library's caller
    assert one.headline().startswith("brake: own, 1 parameter differs from the paper's: mu_c = 0.38 (paper ")


def test_values_and_record():
    b = B.resolve_layers(DEFAULT, "paper", [("MY.ssv", {"k2": 9.1e5}),
                                            ("--set", {"start_at_equilibrium": "true"})])
    v = b.values()
    assert v["k2"] == 9.1e5 and v["start_at_equilibrium"] is True and len(v) == len(B.PARAMETER_NAMES) + 1
    assert "start_at_equilibrium" not in b.values(settings=False)
    assert all(isinstance(x, float) for x in b.values(settings=False).values())
    r = b.record()
    json.dumps(r)
    assert r["is_paper"] is False and r["fmu"] is None and r["headline"] == b.headline()
    assert r["parameters"]["k2"] == {"value": 9.1e5, "unit": "N/m", "source": "MY.ssv",
                                     "paper": DEFAULT.k2}
    assert r["parameters"]["m1"]["source"] == "paper" and r["parameters"]["mu_c"]["unit"] == "1"
    assert r["settings"] == {"start_at_equilibrium": {"value": True, "unit": "1", "source": "--set"}}
    assert b.headline().endswith("; start_at_equilibrium = true (--set)")
    s = B.resolve_layers(DEFAULT, "paper", [("--set", {"max_step": 5e-5})])
    assert s.headline() == "brake: the paper's (Hu & Liu 2017, Table 1); max_step = 5e-05 s (--set)"


def test_layers_later_ones_win_and_are_credited():
    b = B.resolve_layers(DEFAULT, "paper", [("fit f.json", {"mu_c": 0.4, "delta_mu": 0.1}),
                                            ("MY.ssv", {"mu_c": 0.38, "k2": 9e5}),
                                            ("--set", {"k2": 9.1e5})])
    assert b.parameters == DEFAULT.with_values(mu_c=0.38, delta_mu=0.1, k2=9.1e5)
    assert b.sources["mu_c"] == "MY.ssv" and b.sources["delta_mu"] == "fit f.json"
    assert b.sources["k2"] == "--set" and b.sources["m1"] == "paper"
    # in the order of the parameters, each source once
    expect = []
    for n in B.PARAMETER_NAMES:
        if n in ("mu_c", "delta_mu", "k2") and b.sources[n] not in expect:
            expect.append(b.sources[n])
    assert b.origin() == " + ".join(expect) and len(expect) == 3
    assert b.given == {"mu_c": 0.38, "delta_mu": 0.1, "k2": 9.1e5}
    # a base that is not the paper's: its values are credited to it
    base = DEFAULT.with_values(c6=60.0)
    c = B.resolve_layers(base, "FMU X.fmu", [])
    assert c.sources["c6"] == "FMU X.fmu" and c.sources["k2"] == "paper" and c.origin() == "FMU X.fmu"
    d = B.resolve_layers(base, "FMU X.fmu", [], base_sources={n: "given" for n in B.PARAMETER_NAMES})
    assert set(d.sources.values()) == {"given"}
    with pytest.raises(UsageError, match=r"^MY\.ssv: "):
        B.resolve_layers(DEFAULT, "paper", [("MY.ssv", {"m1": -1.0})])


def test_an_origin_lists_only_sources_of_values_that_differ():
    b = B.resolve_layers(DEFAULT, "paper", [("a.ssv", {"k2": DEFAULT.k2}), ("--set", {"c6": 60.0})])
    assert b.origin() == "--set"


def test_with_parameters_credits_the_changes(tmp_path):
    build = B.Build.read(fake_fmu(tmp_path / "X.fmu"))
    b = B.resolve_layers(DEFAULT, "paper", [("MY.ssv", {"k2": 9e5}),
                                            ("--set", {"start_at_equilibrium": 1})], build)
    c = b.with_parameters(b.parameters.with_values(c6=61.0, k2=9e5), "proposal")
    assert c.sources["c6"] == "proposal" and c.sources["k2"] == "MY.ssv"
    assert c.parameters.c6 == 61.0 and c.settings == b.settings and c.given == b.given
    assert c.setting_sources == b.setting_sources and c.build == build
    assert b.sources["c6"] == "paper"  # the original is not changed


# --------------------------------------------------------------------------- checks

def test_check_settings():
    applies = dict(options.ALL_SETTINGS)
    limit = stepper.rk4_step_limit(DEFAULT)
    B.check_settings({"max_step": stepper.MIN_MAX_STEP}, DEFAULT, applies, {}, "history")
    B.check_settings({"max_step": limit}, DEFAULT, applies, {}, "history")
    for bad in (stepper.MIN_MAX_STEP * 0.99, limit * 1.01, 0.0, -1e-4):
        with pytest.raises(UsageError) as e:
            B.check_settings({"max_step": bad}, DEFAULT, applies, {"max_step": "MY.ssv"}, "history")
        assert str(e.value).startswith(f"MY.ssv: max_step = {bad:g} s is outside what the FMU accepts")
        assert f"{limit:.3g} s" in str(e.value)
    with pytest.raises(UsageError) as e:
        B.check_settings({"start_at_equilibrium": True}, DEFAULT, options.MAX_STEP_ONLY, {}, "drag")
    assert str(e.value).startswith("--set: start_at_equilibrium does not apply to discbrake drag: "
                                   "it chooses the FMU's start state")
    with pytest.raises(UsageError, match="max_step does not apply to discbrake modes: it is the FMU's internal"):
        B.check_settings({"max_step": 1e-5}, DEFAULT, {}, {}, "modes")
    B.check_settings({}, DEFAULT, {}, {}, "modes")


def test_operating_points_convert_with_the_rolling_radius():
    p = DEFAULT.with_values(A_piston=4e-4)
    assert B.operating_points(ns(), p) == (None, None)
    f, s = B.operating_points(ns(pressures=[1.0, 2.0], speeds_kmh=[36.0], rolling_radius=0.25), p)
    assert f == pytest.approx([400.0, 800.0]) and s == pytest.approx([10 / 0.25 / RAD_PER_RPM])
    f, s = B.operating_points(ns(pressure=3.0, speed_kmh=18.0, rolling_radius=0.5), p)
    assert f == pytest.approx([1200.0]) and s == pytest.approx([5 / 0.5 / RAD_PER_RPM])
    f, s = B.operating_points(ns(forces=[5.0, 6.0], speeds=[-10.0, 3.0]), p)
    assert (f, s) == ([5.0, 6.0], [-10.0, 3.0])
    f, s = B.operating_points(ns(force=0.0, rpm=0.0), p)
    assert (f, s) == ([0.0], [0.0])
    # a namespace without a radius: the default one
    bare = argparse.Namespace(speed_kmh=36.0)
    assert B.operating_points(bare, p)[1] == pytest.approx([10 / 0.318 / RAD_PER_RPM])
    # lists win over single values as the verbs read them
    f, s = B.operating_points(ns(forces=[5.0], force=7.0, speeds=[1.0], rpm=2.0), p)
    assert (f, s) == ([5.0], [1.0])


def test_check_physics_refuses_a_unit_slip_and_passes_the_paper():
    B.check_physics(DEFAULT, "x")
    with pytest.raises(UsageError, match=r"^MY\.ssv: parameter m1 = 5000 is not plausible"):
        B.check_physics(DEFAULT.with_values(m1=5000.0), "MY.ssv")
    with pytest.raises(UsageError, match=r"^MY\.ssv: the brake is not plausible as a whole"):
        B.check_physics(DEFAULT.with_values(omega_s=257.76), "MY.ssv")
    # the operating points reach the check: 40 kN on the paper's springs deflects too far
    with pytest.raises(UsageError, match="static deflection"):
        B.check_physics(DEFAULT, "x", forces=[40000.0], speeds_rpm=[10.0])


# --------------------------------------------------------------------------- resolve

def test_resolve_layers_an_ssv_and_set(tmp_path):
    from harness.parameter_sets import write_ssv

    ssv = tmp_path / "MY.ssv"
    write_ssv({"k2": 9.1e5, "c6": 60.0}, ssv)
    a = ns(parameters=str(ssv), overrides=[("c6", 61.0), ("start_at_equilibrium", "1")],
           settings_apply=options.ALL_SETTINGS, verb="history")
    b = B.resolve(a)
    assert b.parameters == DEFAULT.with_values(k2=9.1e5, c6=61.0)
    assert b.sources["k2"] == str(ssv) and b.sources["c6"] == "--set"
    assert b.settings == {"start_at_equilibrium": True}
    assert b.given == {"k2": 9.1e5, "c6": 61.0, "start_at_equilibrium": True}
    assert b.build is None and a._brake_object is b and B.resolve(a) is b
    assert B.resolve(ns()).is_paper
    # not a Namespace: resolved, not cached
    class Plain:
        __slots__ = ("fmu", "overrides")

        def __init__(self):
            self.fmu, self.overrides = None, [("k2", 9e5)]
    assert B.resolve(Plain()).parameters.k2 == 9e5


def test_resolve_names_the_layer_of_an_implausible_brake(tmp_path):
    from harness.parameter_sets import write_ssv

    ssv = tmp_path / "MY.ssv"
    write_ssv({"omega_s": 257.76}, ssv)
    with pytest.raises(UsageError) as e:
        B.resolve(ns(parameters=str(ssv)))
    assert str(e.value).startswith(f"{ssv}: the brake is not plausible as a whole")
    assert "rpm given as rad/s?" in str(e.value)
    with pytest.raises(UsageError, match=r"^--set: the brake is not plausible"):
        B.resolve(ns(overrides=[("omega_s", 257.76)]))
    # the run's operating points: 40 kN is refused on the paper's brake
    with pytest.raises(UsageError, match="static deflection"):
        B.resolve(ns(forces=[40000.0]))
    with pytest.raises(UsageError, match="does not apply to discbrake sensitivity"):
        B.resolve(ns(overrides=[("max_step", "1e-5")], verb=""), verb="sensitivity")


def test_resolve_reads_the_build_s_brake(tmp_path):
    fmu = fake_fmu(tmp_path / "Own.fmu", {"k2": 9.1e5}, guid="{abc}")
    a = ns(fmu=str(fmu), overrides=[("c6", 60.0)])
    b = B.resolve(a)
    assert b.parameters == DEFAULT.with_values(k2=9.1e5, c6=60.0)
    assert b.sources["k2"] == "FMU Own.fmu" and b.sources["c6"] == "--set" and b.sources["m1"] == "paper"
    assert b.build == B.Build(str(fmu.absolute()), "{abc}", "pythonfmu", "2.0", "DiscBrake7DOF")
    assert b.record()["fmu"] == {"path": str(fmu.absolute()), "guid": "{abc}", "kind": "pythonfmu",
                                 "fmi_version": "2.0", "model_name": "DiscBrake7DOF"}
    assert b.given == {"c6": 60.0}
    paper_build = fake_fmu(tmp_path / "Paper.fmu", tool="discbrake-native 1.0", pythonfmu=False)
    c = B.resolve(ns(fmu=str(paper_build)))
    assert c.is_paper and c.build.kind == "native"
    assert c.headline() == "brake: the paper's (Hu & Liu 2017, Table 1), as built in Paper.fmu"
    bad = fake_fmu(tmp_path / "Bad.fmu", {"omega_s": 257.76})
    with pytest.raises(UsageError, match=r"^FMU Bad\.fmu: the brake is not plausible"):
        B.resolve(ns(fmu=str(bad)))
    with pytest.raises(UsageError, match="does not exist"):
        B.resolve(ns(fmu=str(tmp_path / "nope.fmu")))


def test_resolve_with_a_covariance_fit(tmp_path):
    path = tmp_path / "friction_fit.json"
    path.write_text(json.dumps({"parameters": {"mu_c": 0.36, "delta_mu": 0.1, "omega_s": 27.0,
                                               "delta": 1.0},
                                "covariance": {"names": ["mu_c", "delta_mu", "omega_s"],
                                               "matrix": [[1e-6, 0, 0], [0, 1e-6, 0], [0, 0, 1e-2]]}}))
    b = B.resolve(ns(covariance=str(path), overrides=[("delta_mu", 0.09)]))
    assert b.sources["mu_c"] == "fit friction_fit.json" and b.sources["delta_mu"] == "--set"
    assert b.parameters.mu_c == 0.36 and b.parameters.omega_s == 27.0 and b.parameters.delta_mu == 0.09


def test_a_brake_made_by_hand_records_its_settings_without_a_source():
    b = B.Brake(DEFAULT, settings={"max_step": 1e-5})
    rec = b.record()
    assert rec["settings"] == {"max_step": {"value": 1e-5, "unit": "s", "source": ""}}
    assert rec["parameters"]["k2"]["source"] == "paper"
    assert b.headline() == "brake: the paper's (Hu & Liu 2017, Table 1); max_step = 1e-05 s ()"


def test_the_headline_lists_every_setting_with_its_value_and_source():
    b = B.resolve_layers(DEFAULT, "paper", [("MY.ssv", {"start_at_equilibrium": "false"}),
                                            ("--set", {"max_step": 5e-5})])
    assert b.headline() == ("brake: the paper's (Hu & Liu 2017, Table 1); start_at_equilibrium = "
                            "false (MY.ssv); max_step = 5e-05 s (--set)")


def test_the_operating_speeds_reach_the_physics_check():
    fading = DEFAULT.with_values(mu_c=0.03, delta_mu=0.4)  # mu(3000 rpm) = 0.03
    B.check_physics(fading, "x", speeds_rpm=[15.0, 50.0])
    with pytest.raises(UsageError, match="at 3000 rpm"):
        B.check_physics(fading, "x")


def test_a_layer_s_errors_name_the_layer():
    with pytest.raises(UsageError, match=r"^MY\.ssv: unknown parameter 'k7'"):
        B.resolve_layers(DEFAULT, "paper", [("MY.ssv", {"k7": 1.0})])
    with pytest.raises(UsageError, match=r"^--set: start_at_equilibrium is a Boolean"):
        B.resolve_layers(DEFAULT, "paper", [("--set", {"start_at_equilibrium": 2})])


def test_the_verb_of_the_arguments_names_the_refusal():
    with pytest.raises(UsageError, match="max_step does not apply to discbrake drag: "):
        B.resolve(ns(overrides=[("max_step", "1e-5")], verb="drag"))


def test_the_plausibility_check_s_message():
    from harness.analysis import plausibility as P

    with pytest.raises(UsageError) as e:
        P.check(DEFAULT.with_values(omega_s=257.76))
    text = str(e.value)
    assert text.startswith("the brake is not plausible as a whole (1 finding):\n  omega_s = ")
    assert text.endswith("\n(--allow-implausible runs it anyway)")
    with pytest.raises(UsageError) as e:
        P.check(DEFAULT.with_values(omega_s=257.76, m1=500.0), "L")
    assert str(e.value).startswith("L: the brake is not plausible as a whole (2 findings):\n")
    fading = DEFAULT.with_values(mu_c=0.03, delta_mu=0.4)
    P.check(fading, speeds_rpm=[15.0, 50.0])
    # a parameter at zero is never read in a slipped unit (log of zero)
    found = P.findings(DEFAULT.with_values(mu_c=0.0, delta_mu=0.2))
    assert found and all(isinstance(f.slip, str) for f in found)
