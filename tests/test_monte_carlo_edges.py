"""The Monte Carlo of ``uncertainty`` and ``countermeasure --probability`` at its edges (an
outside audit): the seed, a friction fit's fitted delta, the confirmation count, the size
of a run and the units of the CSV headers."""
from __future__ import annotations

import numpy as np
import pytest

from discbrake7dof.physics import DEFAULT
from harness.analysis import uncertainty as unc
from harness.cli import main
from harness.errors import UsageError


# --------------------------------------------------------------------------- --seed

@pytest.mark.parametrize("verb", [
    ["uncertainty", "--forces", "800", "--speeds", "150", "--samples", "5"],
    ["countermeasure", "--free", "c6", "--probability", "5%", "--samples", "5", "--no-fmu"],
])
def test_a_negative_seed_is_refused_at_the_edge(verb, tmp_path, capsys):
    """--seed -1 is exit 2 naming the option (it was exit 3, numpy's ValueError)."""
    rc = main(verb + ["--seed", "-1", "--output-dir", str(tmp_path / "o")])
    err = capsys.readouterr().err
    assert rc == 2, err
    assert "--seed must be >= 0, got -1" in err and "internal error" not in err
    assert not (tmp_path / "o").exists()


@pytest.mark.parametrize("seed", [-1, 1.5, True])
def test_draw_samples_refuses_a_seed_that_is_not_a_whole_number_from_0(seed):
    with pytest.raises(UsageError, match="the seed must be a whole number >= 0"):
        unc.draw_samples(3, seed, unc.parse_spread(None), DEFAULT)
