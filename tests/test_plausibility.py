"""The brake checked as a whole by its physics (harness.analysis.plausibility): the paper's
brake, a user's brake and any brake within a factor 2 of the paper's pass; a value typed in
the wrong unit that its wide per-parameter range lets through is refused, naming the
parameter, what it means physically and the likely slip. Pure and fast: no FMU."""
from __future__ import annotations

import math
from dataclasses import fields

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from discbrake7dof.physics import DEFAULT, RPM

from harness import units
from harness.analysis import plausibility as P
from harness.errors import UsageError

#: the user's brake of issue 23 (on the paper's other values)
USER = DEFAULT.with_values(m1=0.5, m2=0.45, mc=4.8, k2=9.1e5, c6=60, mu_c=0.38, delta_mu=0.08,
                           A_piston=4e-4, R_E=0.125)
NAMES = [f.name for f in fields(DEFAULT)]


@pytest.mark.parametrize("brake", [DEFAULT, USER], ids=["paper", "user"])
def test_the_papers_and_the_users_brake_pass(brake):
    assert P.findings(brake) == []
    P.check(brake, "brake")  # no error


@settings(max_examples=300, deadline=None)
@given(st.lists(st.floats(0.5, 2.0), min_size=len(NAMES), max_size=len(NAMES)))
def test_a_brake_within_a_factor_2_of_the_papers_passes(factors):
    p = DEFAULT.with_values(**{n: getattr(DEFAULT, n) * f for n, f in zip(NAMES, factors)})
    assert P.findings(p) == [], [f.message() for f in P.findings(p)]


# (base, change, the parameter named, words of the quantity, the slip named)
SLIPS = [
    (DEFAULT, {"omega_s": 257.75876}, "omega_s", "Stribeck slip speed of 30.4 m/s", "rpm given as rad/s"),
    (USER, {"omega_s": 257.75876}, "omega_s", "Stribeck slip speed of 32.2 m/s", "rpm given as rad/s"),
    (DEFAULT, {"m1": 500.0}, "m1", "natural frequency of 6.16 Hz", "g given as kg"),
    (USER, {"m2": 450.0}, "m2", "natural frequency", "g given as kg"),
    (DEFAULT, {"mc": 5560.0}, "mc", "natural frequency of 3.7 Hz of the caliper", "g given as kg"),
    (DEFAULT, {"md": 7040.0}, "md", "of the disc", "g given as kg"),
    (USER, {"k2": 910.0}, "k2", "natural frequency of 6.79 Hz", "N/mm given as N/m"),
    (DEFAULT, {"k1": 150.0}, "k1", "natural frequency of 3.29 Hz of k1 alone", "N/mm given as N/m"),
    (DEFAULT, {"k3": 0.75}, "k3", "natural frequency", "kN/mm given as N/m"),
    (DEFAULT, {"k4": 1000.0}, "k4", "k4 alone on the disc", "N/mm given as N/m"),
    (DEFAULT, {"k5": 1500.0}, "k5", "on the caliper", "N/mm given as N/m"),
    (DEFAULT, {"k6": 1500.0}, "k6", "k6 alone on the caliper", "N/mm given as N/m"),
    (DEFAULT, {"c2": 0.03}, "c2", "damping ratio of 2.93e-05", "N s/mm given as N s/m"),
    (DEFAULT, {"c6": 0.05}, "c6", "damping ratio", "N s/mm given as N s/m"),
    (DEFAULT, {"delta_mu": 8.0}, "delta_mu", "static friction coefficient mu_c + delta_mu of 8.27",
     "percent given as a fraction"),
    (DEFAULT, {"mu_c": 27.09}, "mu_c", "static friction coefficient", "percent given as a fraction"),
    (DEFAULT, {"R_E": 118.0}, "R_E", "brake torque of 2.302e+04 N m per MPa", "mm given as m"),
    (DEFAULT, {"R_E": 11.8}, "R_E", "brake torque", "cm given as m"),
    (DEFAULT, {"A_piston": 3.6}, "A_piston", "brake torque", "cm2 given as m2"),
    (DEFAULT, {"A_piston": 360.0}, "A_piston", "brake torque", "mm2 given as m2"),
    (DEFAULT, {"delta": 100.0}, "delta", "Stribeck exponent of 100", "percent given as a fraction"),
]


@pytest.mark.parametrize("base, change, name, quantity, slip", SLIPS,
                         ids=[f"{next(iter(c))}={next(iter(c.values()))}" for _, c, *_ in SLIPS])
def test_a_unit_slip_is_refused_naming_the_parameter_its_meaning_and_the_slip(
        base, change, name, quantity, slip):
    p = base.with_values(**change)
    found = P.findings(p)
    assert found, "the slip passed"
    first = found[0]
    assert first.name == name
    assert first.value == change[name]
    assert quantity in first.quantity
    assert slip in first.slip
    assert first.band
    with pytest.raises(UsageError) as exc:
        P.check(p, "my.ssv")
    assert str(exc.value).startswith("my.ssv: ")
    assert first.message() in str(exc.value)
    assert "--allow-implausible" in str(exc.value)


def test_the_message_of_a_finding():
    f = P.findings(DEFAULT.with_values(omega_s=257.76))[0]
    msg = f.message()
    assert msg.startswith("omega_s = 257.76 rad/s is a Stribeck slip speed of 30.4 m/s at "
                          "R_E = 0.118 m; ")
    assert msg.endswith(": rpm given as rad/s?")
    assert "0.001-15 m/s" in msg
    assert f.value * DEFAULT.R_E == pytest.approx(30.4, abs=0.05)


def test_the_slip_speed_is_omega_s_times_R_E():
    # the same angular Stribeck speed is plausible on a small radius, not on a large one
    p = DEFAULT.with_values(omega_s=100.0)
    assert P.findings(p.with_values(R_E=0.1)) == []           # 10 m/s
    found = P.findings(p.with_values(R_E=0.2))   # 20 m/s
    assert len(found) == 1 and "Stribeck slip speed of 20 m/s" in found[0].quantity


def test_every_slip_at_once_is_listed_once_per_parameter():
    p = DEFAULT.with_values(omega_s=257.76, m1=500.0, delta_mu=8.0)
    names = [f.name for f in P.findings(p)]
    assert sorted(names) == ["delta_mu", "m1", "omega_s"]
    with pytest.raises(UsageError) as exc:
        P.check(p)
    text = str(exc.value)
    assert "3 findings" in text
    for n in names:
        assert f"\n  {n} = " in text


def test_the_operating_points_decide_the_deflection_and_the_friction_at_speed():
    soft = DEFAULT.with_values(k2=7.5e4)  # 0.415 * 5 kN / 7.5e4 N/m = 27.7 mm
    assert [f.name for f in P.findings(soft)] == ["k2"]
    assert "static deflection of 27.7 mm" in P.findings(soft)[0].quantity
    assert P.findings(soft, forces=[300.0, 1000.0]) == []
    # mu(3000 rpm) = 0.03 + 0.4 exp(-314/27) = 0.03: no braking; at 50 rpm it is 0.36
    fading = DEFAULT.with_values(mu_c=0.03, delta_mu=0.4)
    found = P.findings(fading)
    assert [f.name for f in found] == ["mu_c"]
    assert "at 3000 rpm" in found[0].quantity
    assert P.findings(fading, speeds_rpm=[15.0, 50.0]) == []


def test_implausible_allowed_lets_the_brake_through():
    p = DEFAULT.with_values(delta_mu=8.0)
    with units.implausible_allowed():
        P.check(p, "x")
        assert units.implausible_is_allowed()
    assert not units.implausible_is_allowed()
    with pytest.raises(UsageError):
        P.check(p, "x")
    assert P.findings(p)  # findings() reports whatever is allowed


def test_the_bands_hold_the_papers_brake_with_room():
    """The paper's quantities sit inside each band with at least a factor 2 to spare where a
    factor 2 of the parameters can move them (what the random brakes rely on)."""
    p = DEFAULT
    assert P.STRIBECK_BAND[0] * 4 < p.omega_s * p.R_E < P.STRIBECK_BAND[1] / 4
    assert P.TORQUE_BAND[0] * 8 < P.torque_per_mpa(p) < P.TORQUE_BAND[1] / 8
    assert P.torque_per_mpa(p) == pytest.approx(2 * 0.2709 * 3.6e-4 * 1e6 * 0.118)
    lowest = math.sqrt(p.k4 / p.md) / (2 * math.pi)  # the disc on k4: the paper's lowest, 60 Hz
    assert lowest == pytest.approx(60.0, abs=0.1)
    assert P.FREQUENCY_BAND[0] * 2 < lowest
    # a slip by 1000 in a mass or a stiffness moves a frequency by sqrt(1000) = 31.6: below the band
    highest = math.sqrt((p.k1 + p.k3) / p.m1) / (2 * math.pi)  # 255 Hz
    assert highest / math.sqrt(1000) < P.FREQUENCY_BAND[0]
    assert RPM * 257.75876 == pytest.approx(p.omega_s)


def test_a_brake_validated_refuses_is_left_to_validated():
    assert P.findings(DEFAULT.with_values(m1=math.nan)) == []


@pytest.mark.parametrize("change, name, quantity", [
    ({"mc": 0.3}, "mc", "a ratio of 1.17 of the inner lining to caliper mass"),
    ({"A_piston": 0.03}, "A_piston", "a piston of 195.4 mm diameter, 1.66 times the friction radius"),
    ({"md": 0.2}, "md", "a ratio of 27.8 of the caliper to disc mass"),
    ({"m1": 0.05}, "m1", "a ratio of 0.143 of the inner to outer lining mass"),
])
def test_a_brake_of_parts_that_do_not_fit_together_is_refused_without_a_slip(change, name,
                                                                             quantity):
    """Values no unit slip explains, each inside its wide range, whose parts cannot make one
    brake: a caliper lighter than its lining, a piston wider than the friction radius."""
    found = P.findings(DEFAULT.with_values(**change))
    assert [f.name for f in found][:1] == [name]
    assert found[0].quantity.startswith(quantity)
    assert found[0].slip == ""
    assert found[0].message().endswith(found[0].band)


def test_a_finding_blames_the_value_the_user_gave_not_a_papers_default():
    """--set A_piston=0.036 (100 times the paper's) makes the torque per MPa 100 times too:
    halving R_E (the diameter given as the radius) would also bring it in band, but R_E is the
    paper's value nobody typed (an outside audit: the finding blamed R_E)."""
    import dataclasses

    from discbrake7dof.physics import DEFAULT
    from harness.analysis import plausibility as P

    p = dataclasses.replace(DEFAULT, A_piston=0.036)
    assert [f.name for f in P.findings(p)][0] == "R_E"                     # no one named: the slip rule
    assert [f.name for f in P.findings(p, chosen=["A_piston"])] == ["A_piston"]
    q = dataclasses.replace(DEFAULT, R_E=11.8)                              # cm typed as m
    assert [f.name for f in P.findings(q, chosen=["R_E"])][0] == "R_E"


def test_the_command_line_blames_the_set_value(capsys):
    from harness.cli import main

    assert main(["brake", "--set", "A_piston=0.036"]) == 2
    err = capsys.readouterr().err
    assert "A_piston = 0.036 m2 is a brake torque" in err and "R_E = 0.118 m is" not in err
