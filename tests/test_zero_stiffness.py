"""A spring stiffness of 0 (k1..k6) is no disc brake, like a very soft one: the check of the
brake as a whole refuses it (exit 2, naming the spring) unless --allow-implausible. It
escaped: sqrt(k / m) was left unjudged for k = 0, so --set k2=0 ran (exit 0) while
--set k2=1000 (8.5 Hz) was refused. Zero damping (c = 0) stays allowed: docs/cli.md says
undamped is not judged. A zero mass is refused by physics.Parameters.validated (exit 2)."""
from __future__ import annotations

import pytest

from discbrake7dof.physics import DEFAULT

from harness import units
from harness.analysis import plausibility as P
from harness.cli import main

pytestmark = pytest.mark.core


@pytest.mark.parametrize("k", [f"k{i}" for i in range(1, 7)])
def test_a_zero_stiffness_is_a_finding_naming_that_spring(k):
    found = P.findings(DEFAULT.with_values(**{k: 0.0}), chosen=[k])
    assert [f.name for f in found] == [k]
    assert "natural frequency of 0 Hz (no stiffness at all)" in found[0].message()


def test_all_springs_zero_are_each_named():
    p = DEFAULT.with_values(**{f"k{i}": 0.0 for i in range(1, 7)})
    assert sorted(f.name for f in P.findings(p)) == [f"k{i}" for i in range(1, 7)]


def test_a_zero_spring_beside_a_stiff_one_blames_the_stiff_one_for_a_frequency_too_high():
    """k1 + k3 too stiff with k1 = 0: the body's frequency is too high, k3 is at fault there
    (k1's own check still names k1)."""
    found = P.findings(DEFAULT.with_values(k1=0.0, k3=DEFAULT.k3 * 1e6), chosen=["k1", "k3"])
    assert {f.name for f in found} == {"k1", "k3"}
    assert "2.33e+05 Hz" in next(f for f in found if f.name == "k3").message()


def test_a_zero_damper_is_not_judged():
    assert P.findings(DEFAULT.with_values(**{f"c{i}": 0.0 for i in range(1, 7)})) == []
    # a damper too strong beside a zero one: the strong one is at fault
    found = P.findings(DEFAULT.with_values(c1=0.0, c3=1e5), chosen=["c1", "c3"])
    assert [f.name for f in found] == ["c3"]


def test_the_check_refuses_a_zero_stiffness_unless_allowed():
    p = DEFAULT.with_values(k2=0.0)
    with pytest.raises(Exception, match="k2 = 0 N/m is a natural frequency of 0 Hz"):
        P.check(p, "--set", chosen=["k2"])
    with units.implausible_allowed():
        P.check(p, "--set", chosen=["k2"])


@pytest.mark.parametrize("verb", [["modes", "--force", "1000", "--rpm", "150"],
                                  ["stability", "--forces", "1000", "--speeds", "150"]])
def test_set_k2_0_is_refused_at_the_edge(verb, tmp_path, capsys):
    out = tmp_path / "o"
    assert main([*verb, "--set", "k2=0", "--output-dir", str(out)]) == 2
    err = capsys.readouterr().err
    assert "the brake is not plausible as a whole" in err and "k2 = 0 N/m" in err
    assert not out.exists()


def test_set_m1_0_is_refused_and_c2_0_runs(tmp_path, capsys):
    assert main(["modes", "--force", "1000", "--rpm", "150", "--set", "m1=0",
                 "--output-dir", str(tmp_path / "m")]) == 2
    assert "parameter m1 must be > 0" in capsys.readouterr().err
    assert main(["stability", "--forces", "1000", "--speeds", "150", "--set", "c2=0",
                 "--output-dir", str(tmp_path / "c")]) == 0
