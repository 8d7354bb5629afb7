"""The paper's words only where they are true of the brake in force (an outside audit with a
brake of its own): the report's frequency sentence, uncertainty's default spread, the
countermeasure envelope's dynamometer labels."""
from __future__ import annotations

import dataclasses

import pytest

from discbrake7dof.physics import DEFAULT as PAPER
from harness.analysis import linear
from harness.analysis import uncertainty as unc

HEAVY = dataclasses.replace(PAPER, m1=0.6, m2=0.6, mc=7.5, k2=1e6)
OTHER_FRICTION = dataclasses.replace(PAPER, mu_c=0.35, delta_mu=0.12)


def test_the_report_gives_the_frequency_of_the_brakes_own_mode():
    from harness.commands.report import predicts_lines

    assert "in-phase tangential mode near 78 Hz" in predicts_lines(PAPER)[2]
    text = predicts_lines(HEAVY)[2]
    f = linear.spectrum(1000.0, 150.0, HEAVY).frequency
    assert "78 Hz" not in text and f"{f:.1f} Hz (1000 N, 150 rpm)" in text
    assert abs(f - 78.0) > 5.0        # the heavier brake's mode is elsewhere: the test can fail


def test_uncertainty_says_when_its_spread_is_the_papers_fit_for_another_friction_law():
    units: dict = {}
    unc.parse_spread(None, units_out=units)
    assert units == {"mu_c": "se", "delta_mu": "se", "omega_s": "se"}
    assert unc.paper_spread_note(PAPER, units) == ""          # the paper's law, its fit
    assert unc.paper_spread_note(HEAVY, units) == ""          # other masses, the paper's law
    note = unc.paper_spread_note(OTHER_FRICTION, units)
    assert "paper's Table 1 fit standard errors" in note and "mu_c, delta_mu)" in note
    own: dict = {}
    unc.parse_spread(["mu_c=0.004abs", "delta_mu=0.002abs", "omega_s=5rpm"], units_out=own)
    assert own == {"mu_c": "abs", "delta_mu": "abs", "omega_s": "rpm"}
    assert unc.paper_spread_note(OTHER_FRICTION, own) == ""   # a spread of the user's own
    part: dict = {}
    unc.parse_spread(["mu_c=0.004abs"], units_out=part)       # the others stay 1 se
    assert "delta_mu, omega_s is in units" in unc.paper_spread_note(OTHER_FRICTION, part)


def test_the_uncertainty_verb_prints_the_note(tmp_path, capsys):
    from harness.cli import main

    args = ["uncertainty", "--set", "mu_c=0.35", "--pressures", "1.5,2.5", "--speeds", "25,100",
            "--samples", "200", "--no-plot", "--no-progress"]
    assert main([*args, "--output-dir", str(tmp_path / "a")]) == 0
    assert "note: the spread of mu_c, delta_mu, omega_s is in units of the paper's" in \
        capsys.readouterr().out
    assert main(["uncertainty", "--pressures", "1.5", "--speeds", "25", "--samples", "200",
                 "--no-plot", "--no-progress", "--output-dir", str(tmp_path / "b")]) == 0
    assert "note: the spread" not in capsys.readouterr().out   # the paper's brake: no note


@pytest.mark.parametrize("point", range(3))
def test_the_default_envelope_says_whose_dynamometer_heard_what(point):
    from harness.analysis.countermeasure import default_envelope

    label = default_envelope()[point].label
    assert label.startswith("paper's dyno drag ") and label.endswith(" on the paper's brake")
