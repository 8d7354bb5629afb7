"""Unit tests of harness.analysis.calibration: the observations (CSV and the paper's
findings), margins and predictions, the search space and its parsing, the verdict search
(one and several free parameters), the frequency step and its relative tolerance, the
report lines and the identifiability analysis.

This is the fast tier of the ``outside`` mutation suite (benchmarks/mutation_score.py
--suite outside): no FMU, no subprocess; every expected number is derived by hand from the
model's structure. The two facts used throughout, each checked by a test of its own:

* F_crit does not depend on A_piston (the piston area only turns pressure into force), so
  with a pressure observation the margin P A / F_crit - 1 is linear in A_piston;
* F_crit is proportional to 1 / delta_mu (the friction slope scales the negative damping),
  so the margin of a pressure observation depends on A_piston * delta_mu only.
"""
from __future__ import annotations

import math

import numpy as np
import pytest

from discbrake7dof.physics import DEFAULT, RPM

from harness import units
from harness.analysis import boundary, linear
from harness.analysis import calibration as C
from harness.errors import UsageError
from harness.paper import DYNAMOMETER_DRAGS, ROLLING_RADIUS

O = C.Observation
R3 = 3.0 / 3.6 / ROLLING_RADIUS * 60.0 / (2.0 * math.pi)     # 3 km/h as disc rpm (25.02)
R10 = 10.0 / 3.6 / ROLLING_RADIUS * 60.0 / (2.0 * math.pi)   # 10 km/h (83.41 rpm)


def _fc(rpm, p=DEFAULT):
    return boundary.critical_force(rpm, 2, p=p)


def _paper():
    """The paper's three drags: squeal at 1.5 MPa / 3 km/h, quiet at 1.0 MPa / 3 km/h and
    at 1.5 MPa / 10 km/h."""
    return [O(1, R3, True, pressure=1.5e6), O(2, R3, False, pressure=1.0e6),
            O(3, R10, False, pressure=1.5e6)]


def _paper_optimum():
    """Largest worst margin over A_piston for the paper's drags, by hand: the squeal margin
    1.5e6 A / Fc3 - 1 rises with A, the quiet ones fall; the binding quiet one is 10 km/h
    (checked below), so 1.5e6 A / Fc3 - 1 = 1 - 1.5e6 A / Fc10."""
    fc3, fc10 = _fc(R3), _fc(R10)
    A = 2.0 / (1.5e6 * (1.0 / fc3 + 1.0 / fc10))
    t = 1.5e6 * A / fc3 - 1.0
    assert 1.0 - 1.0e6 * A / fc3 > t            # the 1.0 MPa quiet drag is not binding
    return A, t


def _write(path, text):
    path.write_text(text)
    return path


# --------------------------------------------------------------------------- premises

def test_critical_force_ignores_A_piston_and_scales_as_one_over_delta_mu():
    """The premises of the hand-derived values below; also guards the cache key dropping
    a parameter that does enter the Jacobian, or using another unstable-count level."""
    fc = C.critical_force(R10, DEFAULT)
    assert fc == pytest.approx(_fc(R10), rel=1e-12)
    assert C.critical_force(R10, DEFAULT.with_values(A_piston=7e-4)) == pytest.approx(fc, rel=1e-12)
    assert C.critical_force(R10, DEFAULT.with_values(delta_mu=2 * DEFAULT.delta_mu)) == \
        pytest.approx(fc / 2, rel=1e-8)
    # another parameter must change the cached value (the key holds every one but A_piston)
    assert C.critical_force(R10, DEFAULT.with_values(k6=3e6)) == pytest.approx(
        _fc(R10, DEFAULT.with_values(k6=3e6)), rel=1e-12)
    assert C.critical_force(R10, DEFAULT.with_values(k6=3e6)) != pytest.approx(fc, rel=1e-3)
    # level 2 (the first complex pair), not the second pair's level 3 (912 N)
    assert fc < 0.8 * boundary.critical_force(R10, 3, p=DEFAULT)


# --------------------------------------------------------------------------- observations

def test_force_comes_from_pressure_times_piston_area_unless_given():
    """A pressure observation must scale with A_piston (1 MPa * 3.6e-4 m^2 = 360 N); a
    given force, even 0 N, is used as it is (not mistaken for 'no force')."""
    assert O(1, 25.0, True, pressure=1.0e6).F(DEFAULT) == pytest.approx(360.0)
    assert O(1, 25.0, True, pressure=1.0e6).F(DEFAULT.with_values(A_piston=5e-4)) == pytest.approx(500.0)
    assert O(1, 25.0, True, force=250.0).F(DEFAULT.with_values(A_piston=5e-4)) == 250.0
    assert O(1, 25.0, True, force=0.0, pressure=1.0e6).F(DEFAULT) == 0.0


def test_sign_is_plus_one_for_noise_and_minus_one_for_quiet():
    """The signed margin s m flips only for quiet observations."""
    assert O(1, 25.0, True, force=1.0).sign == 1
    assert O(1, 25.0, False, force=1.0).sign == -1


def test_only_a_finite_frequency_counts_as_given():
    """nan (blank cell) means no frequency was measured."""
    assert not O(1, 25.0, True, force=1.0).has_frequency
    assert O(1, 25.0, True, force=1.0, frequency=80.0).has_frequency
    assert not O(1, 25.0, True, force=1.0, frequency=math.inf).has_frequency


def test_label_names_line_load_in_its_unit_speed_and_verdict():
    """The report names the observation as the user wrote it: MPa for pressure, N for force."""
    assert O(3, R3, True, pressure=1.5e6).label() == "line 3: 1.5 MPa, 25.02 rpm, noise"
    assert O(7, 83.41, False, force=500.0).label() == "line 7: 500 N, 83.41 rpm, quiet"


def test_read_observations_converts_pressure_and_vehicle_speed_to_si(tmp_path):
    """MPa -> Pa, km/h -> disc rpm through the rolling radius (3 km/h = 25.02 rpm at
    0.318 m), the frequency in Hz (kHz converted), blanks as nan; line numbers count the
    comment line; the inputs keep the values as written."""
    path = _write(tmp_path / "o.csv", "pressure[MPa],speed[km/h],noise,frequency[kHz]\n"
                  "# a comment\n1.5,3,1,11.1\n1.0,3,0,\n1.5,10,0,\n")
    obs = C.read_observations(path)
    assert [o.line for o in obs] == [3, 4, 5]
    assert [o.noise for o in obs] == [True, False, False]
    assert [o.pressure for o in obs] == pytest.approx([1.5e6, 1.0e6, 1.5e6])
    assert all(o.force is None for o in obs)
    assert [o.rpm for o in obs] == pytest.approx([R3, R3, R10], rel=1e-12)
    assert obs[0].frequency == pytest.approx(11100.0)
    assert math.isnan(obs[1].frequency) and math.isnan(obs[2].frequency)
    assert obs[0].inputs == pytest.approx({"pressure[MPa]": 1.5, "speed[km/h]": 3.0, "noise": 1,
                                           "frequency[kHz]": 11.1})
    assert type(obs[0].inputs["noise"]) is int and type(obs[0].inputs["pressure[MPa]"]) is float
    # another rolling radius: the same vehicle speed is a slower disc
    obs2 = C.read_observations(path, rolling_radius=2 * ROLLING_RADIUS)
    assert obs2[0].rpm == pytest.approx(R3 / 2, rel=1e-12)


def test_read_observations_takes_force_and_rpm_columns_as_they_are(tmp_path):
    """A bare 'rpm' column is in rpm (not rad/s) and a force column stays a force."""
    path = _write(tmp_path / "o.csv", "force[N],rpm,noise\n500,83,yes\n0,25,no\n")
    obs = C.read_observations(path)
    assert [o.rpm for o in obs] == pytest.approx([83.0, 25.0], rel=1e-12)
    assert [o.force for o in obs] == [500.0, 0.0]
    assert all(o.pressure is None for o in obs)
    assert [o.noise for o in obs] == [True, False]
    assert all(math.isnan(o.frequency) for o in obs)
    assert obs[0].inputs == {"force[N]": 500.0, "rpm": pytest.approx(83.0), "noise": 1}


def test_read_observations_accepts_the_aliased_column_names(tmp_path):
    """brake_pressure / disc_speed / clamp_force are the signal CSV's names of the columns."""
    path = _write(tmp_path / "o.csv", "brake_pressure[MPa],disc_speed[rpm],noise\n1.5,25,1\n")
    (o,) = C.read_observations(path)
    assert o.pressure == pytest.approx(1.5e6) and o.rpm == pytest.approx(25.0)
    path = _write(tmp_path / "f.csv", "clamp_force[N],disc_speed[rpm],noise\n400,25,0\n")
    (o,) = C.read_observations(path)
    assert o.force == pytest.approx(400.0) and o.pressure is None and not o.noise


@pytest.mark.parametrize("text, message", [
    ("pressure[MPa],rpm,noise\n1.5,25,1\n1.5,25,2\n",
     "o.csv, line 3: column noise is a yes/no column: give 1 or 0 (true/false, yes/no, on/off), got '2'"),
    ("pressure[MPa],rpm,noise\n1.5,25,0.5\n", "line 2: column noise is a yes/no column: give 1 or 0"),
    ("pressure[MPa],rpm,noise,frequency[Hz]\n1.5,25,1,0\n", "line 2: frequency must be > 0 Hz, got 0"),
    ("pressure[MPa],rpm,noise,frequency[Hz]\n1.5,25,1,-80\n", "line 2: frequency must be > 0 Hz, got -80"),
    ("pressure[MPa],rpm,noise,frequency[Hz]\n1.0,25,0,80\n",
     "line 2: a frequency is given for a quiet observation (noise = 0): a frequency belongs to a squeal"),
])
def test_read_observations_refuses_bad_rows_with_their_line(tmp_path, text, message):
    """Each refusal names the file's line and what is wrong."""
    with pytest.raises(UsageError) as exc:
        C.read_observations(_write(tmp_path / "o.csv", text))
    assert message in str(exc.value)


@pytest.mark.parametrize("text, message", [
    ("pressure[MPa],rpm,noise\n1.5,25,1\n-1.5,25,1\n", "line 3: pressure must be >= 0, got -1.5e+06 (SI)"),
    ("force[N],rpm,noise\n-3,25,1\n", "line 2: force must be >= 0, got -3 (SI)"),
])
def test_a_negative_load_is_refused_even_when_implausible_values_are_allowed(tmp_path, text, message):
    """--allow-implausible lifts the plausibility table, not the sign of a load: the
    calibration's own check names the column (pressure or force) and the SI value."""
    with units.implausible_allowed(), pytest.raises(UsageError) as exc:
        C.read_observations(_write(tmp_path / "o.csv", text))
    assert message in str(exc.value)


def test_zero_load_and_a_positive_frequency_on_a_squeal_are_accepted(tmp_path):
    """0 MPa is a valid (released) load; a frequency on a noise row is fine."""
    obs = C.read_observations(_write(tmp_path / "o.csv", "pressure[MPa],rpm,noise,frequency[Hz]\n"
                                                         "0,25,0,\n1.5,25,1,80\n1.5,25,1,0.5\n"))
    assert obs[0].pressure == 0.0 and obs[1].frequency == 80.0
    assert obs[2].frequency == 0.5                   # any positive frequency, not only >= 1 Hz


def test_observations_from_the_paper_s_findings():
    """The paper's drags: lines 1..3, km/h -> rpm, pressure in Pa, squeal only the first."""
    obs = C.observations_from_findings(DYNAMOMETER_DRAGS)
    assert [o.line for o in obs] == [1, 2, 3]
    assert [o.rpm for o in obs] == pytest.approx([R3, R3, R10], rel=1e-12)
    assert [o.pressure for o in obs] == [1.5e6, 1.0e6, 1.5e6]
    assert [o.noise for o in obs] == [True, False, False] and obs[0].force is None
    assert obs[1].inputs == {"pressure[MPa]": pytest.approx(1.0), "speed[km/h]": 3.0, "noise": 0.0}
    assert C.observations_from_findings(DYNAMOMETER_DRAGS, 2 * ROLLING_RADIUS)[2].rpm == \
        pytest.approx(R10 / 2, rel=1e-12)


# --------------------------------------------------------------------------- margins, predictions

@pytest.mark.parametrize("F, F_crit, expected", [
    (110.0, 100.0, 0.1), (90.0, 100.0, -0.1), (300.0, 200.0, 0.5), (0.0, 50.0, -1.0),
    (5.0, math.inf, -1.0), (0.0, math.inf, -1.0), (5.0, 0.0, math.inf), (0.0, 0.0, math.inf),
    (1.0, 0.5, 1.0), (0.3, 0.2, 0.5),    # a critical force below 1 N is still a force
])
def test_relative_margin_is_relative_to_the_critical_force(F, F_crit, expected):
    """(F - F_crit) / F_crit, -1 where nothing is unstable, +inf where everything is."""
    assert C.relative_margin(F, F_crit) == pytest.approx(expected, rel=1e-12)


def test_margins_are_signed_by_the_verdict():
    """Noise 10 % above F_crit and quiet 10 % below both give +0.1; swapped, -0.1."""
    fc = _fc(R10)
    obs = [O(1, R10, True, force=1.1 * fc), O(2, R10, False, force=0.9 * fc),
           O(3, R10, False, force=1.1 * fc), O(4, R10, True, force=0.9 * fc)]
    assert C.margins(DEFAULT, obs) == pytest.approx([0.1, 0.1, -0.1, -0.1], rel=1e-9)


def test_predict_reports_the_spectrum_and_the_margin_at_the_observation():
    """Above F_crit: noise predicted, two unstable eigenvalues, a positive growth rate and
    the spectrum's frequency; below: quiet."""
    fc = _fc(R10)
    p = DEFAULT.with_values(A_piston=1.2 * fc / 1.5e6)          # F = 1.2 F_crit
    pr = C.predict(p, O(1, R10, False, pressure=1.5e6))
    s = linear.spectrum(1.2 * fc, R10, p)
    assert pr.F == pytest.approx(1.2 * fc) and pr.rpm == R10
    assert pr.critical_force == pytest.approx(fc, rel=1e-12)
    assert pr.margin == pytest.approx(0.2, rel=1e-9) and pr.predicted_noise is True
    assert pr.n_unstable == 2 == s.n_unstable and pr.growth_rate == s.growth_rate > 0
    assert pr.frequency == s.frequency and 70 < pr.frequency < 85
    low = C.predict(DEFAULT, O(1, R10, True, force=0.8 * fc))
    assert low.margin == pytest.approx(-0.2, rel=1e-9) and low.predicted_noise is False
    assert low.n_unstable < 2


def test_frequencies_are_those_of_the_least_stable_mode_per_observation():
    """One frequency per observation, each at its own force and speed."""
    obs = [O(1, R3, True, pressure=1.5e6), O(2, 200.0, True, force=2000.0)]
    f = C.frequencies(DEFAULT, obs)
    assert f.shape == (2,)
    assert f[0] == linear.spectrum(540.0, R3, DEFAULT).frequency
    assert f[1] == linear.spectrum(2000.0, 200.0, DEFAULT).frequency


# --------------------------------------------------------------------------- search space

def test_space_maps_the_unit_cube_onto_the_bounds_and_back():
    """x = 0 / 1 are the bounds, x = 0.25 a quarter of the way; x outside [0, 1] is clipped;
    the other parameters keep the base's values; x_of inverts values."""
    sp = C.Space(("k2", "A_piston"), np.array([5e5, 2e-4]), np.array([1e6, 6e-4]), DEFAULT)
    assert sp.values([0.0, 1.0]) == pytest.approx({"k2": 5e5, "A_piston": 6e-4})
    assert sp.values([0.25, 0.5]) == pytest.approx({"k2": 6.25e5, "A_piston": 4e-4})
    assert sp.values([-0.5, 1.5]) == pytest.approx({"k2": 5e5, "A_piston": 6e-4})
    p = sp.params([0.25, 0.5])
    assert p.k6 == DEFAULT.k6 and p.k2 == pytest.approx(6.25e5)
    assert sp.x_of({"k2": 8.75e5, "A_piston": 3e-4}) == pytest.approx([0.75, 0.25])


def test_parse_free_splits_strips_and_refuses_unknown_empty_or_repeated_names():
    """The --free list: comma-separated names of physics parameters, each once."""
    assert C.parse_free(" k2, A_piston ,") == ("k2", "A_piston")
    assert C.parse_free("delta_mu") == ("delta_mu",)
    with pytest.raises(UsageError, match=r"^--free: give at least one parameter name, e.g. --free A_piston$"):
        C.parse_free(" , ")
    with pytest.raises(UsageError) as exc:
        C.parse_free("k2,A_pistn")
    assert str(exc.value).startswith("--free A_pistn: not a physics parameter of the FMU (one of m1, m2, mc")
    with pytest.raises(UsageError, match=r"^--free: k2 is given twice$"):
        C.parse_free("k2,A_piston,k2")
    with pytest.raises(UsageError, match=r"^--free: k2 is given twice$"):   # the first one repeated
        C.parse_free("k2,A_piston,A_piston,k2")


def test_parse_bounds_reads_name_lo_hi_in_si():
    """NAME=LO:HI, names stripped, several at once; none given is no bounds."""
    assert C.parse_bounds(None) == {}
    assert C.parse_bounds([]) == {}
    assert C.parse_bounds([" k2 =5e5:1e6", "A_piston=-1:2e-4"]) == {"k2": (5e5, 1e6),
                                                                    "A_piston": (-1.0, 2e-4)}


@pytest.mark.parametrize("item, message", [
    ("k2:5e5:1e6", "--bounds 'k2:5e5:1e6': expected NAME=LO:HI, e.g. --bounds k2=5e5:1e6"),
    ("k2=5e5", "--bounds 'k2=5e5': expected NAME=LO:HI"),
    ("=1:2", "--bounds '=1:2': expected NAME=LO:HI"),
    ("k2=a:1", "--bounds 'k2=a:1': LO and HI must be numbers (SI)"),
    ("k2=1:b", "LO and HI must be numbers (SI)"),
    ("k2=2:1", "--bounds k2: need finite LO < HI, got 2:1"),
    ("k2=1:1", "need finite LO < HI, got 1:1"),
    ("k2=-inf:1", "need finite LO < HI, got -inf:1"),
    ("k2=1:inf", "need finite LO < HI, got 1:inf"),
    ("k2=nan:1", "need finite LO < HI"),
    ("k2==1:2", "--bounds 'k2==1:2': LO and HI must be numbers (SI)"),   # the first '=' splits
])
def test_parse_bounds_refuses_malformed_items(item, message):
    """Each malformed --bounds item is refused with what was expected."""
    with pytest.raises(UsageError) as exc:
        C.parse_bounds([item])
    assert message in str(exc.value)


def test_parse_bounds_refuses_a_name_given_twice():
    """Two ranges for one parameter is ambiguous."""
    with pytest.raises(UsageError, match=r"^--bounds k2 is given twice$"):
        C.parse_bounds(["k2=1:2", "k2=3:4"])


def test_make_space_defaults_to_half_to_twice_the_base_value():
    """Without --bounds: x0.5 .. x2 of the base value; with them, the given range."""
    base = DEFAULT.with_values(k2=8e5)
    sp = C.make_space(["k2", "A_piston"], {"A_piston": (1e-4, 9e-4)}, base)
    assert sp.names == ("k2", "A_piston") and sp.base is base
    assert list(sp.lower) == [4e5, 1e-4] and list(sp.upper) == [1.6e6, 9e-4]


def test_make_space_refuses_bounds_of_a_fixed_parameter_and_a_zero_base():
    """--bounds for a parameter not in --free, and x0.5..x2 of 0 (no range), are refused."""
    with pytest.raises(UsageError, match=r"^--bounds k2: not a free parameter \(--free A_piston,k6\)$"):
        C.make_space(["A_piston", "k6"], {"k2": (1.0, 2.0)}, DEFAULT)
    with pytest.raises(UsageError, match=r"^--free c1: its value is 0, so x0.5..x2 is no range: "
                                         r"give --bounds c1=LO:HI$"):
        C.make_space(["c1"], {}, DEFAULT.with_values(c1=0.0))
    assert list(C.make_space(["c1"], {"c1": (0.0, 1.0)}, DEFAULT.with_values(c1=0.0)).upper) == [1.0]


def test_make_space_checks_both_ends_of_a_range():
    """An end the model refuses (m1 <= 0, k2 < 0) is named with the range."""
    with pytest.raises(UsageError) as exc:
        C.make_space(["m1"], {"m1": (-1.0, 1.0)}, DEFAULT)
    assert str(exc.value).startswith("--bounds m1=-1:1: parameter m1 must be > 0")
    with pytest.raises(UsageError, match="parameter k2 must be >= 0"):
        C.make_space(["k2"], {"k2": (-1.0, 1.0)}, DEFAULT)
    with pytest.raises(UsageError, match="--bounds m1=0.1:inf"):
        C.make_space(["m1"], {"m1": (0.1, math.inf)}, DEFAULT)


# --------------------------------------------------------------------------- start points

def test_grid_is_a_full_grid_up_to_three_parameters():
    """41 points on a line, 7x7 in the plane, 4x4x4 in space, all in [0, 1] and distinct."""
    g1 = C._grid(1)
    assert g1.shape == (41, 1) and g1[0, 0] == 0.0 and g1[-1, 0] == 1.0
    assert np.allclose(np.diff(g1[:, 0]), 1.0 / 40)
    g2 = C._grid(2)
    assert g2.shape == (49, 2)
    assert sorted(set(g2[:, 0])) == pytest.approx(np.linspace(0, 1, 7).tolist())
    assert len({tuple(r) for r in g2}) == 49
    g3 = C._grid(3)
    assert g3.shape == (64, 3) and len({tuple(r) for r in g3}) == 64
    assert sorted(set(g3[:, 2])) == pytest.approx([0.0, 1 / 3, 2 / 3, 1.0])


def test_grid_of_many_parameters_is_corners_centre_and_seeded_random_points():
    """k = 4: the 16 corners, the centre and 32 random points; k = 7: 64 of the 128
    corners; the same seed gives the same points, another seed others."""
    g4 = C._grid(4)
    assert g4.shape == (16 + 1 + 32, 4)
    assert {tuple(r) for r in g4[:16]} == {tuple(c) for c in np.ndindex(2, 2, 2, 2)}
    assert list(g4[16]) == [0.5] * 4
    rnd = g4[17:]
    assert np.all((rnd >= 0) & (rnd <= 1)) and len({tuple(r) for r in rnd}) == 32
    assert not np.any(np.isin(rnd, [0.0, 0.5, 1.0]))
    g7 = C._grid(7)
    assert g7.shape == (64 + 1 + 32, 7)
    assert np.all(np.isin(g7[:64], [0.0, 1.0])) and len({tuple(r) for r in g7[:64]}) == 64
    assert np.array_equal(C._grid(7), g7) and np.array_equal(C._grid(4, seed=0), g4)
    assert not np.array_equal(C._grid(4, seed=1)[17:], g4[17:])
    assert not np.array_equal(C._grid(7, seed=1)[:64], g7[:64])


# --------------------------------------------------------------------------- one-dimensional helpers

def _area_space():
    return C.make_space(["A_piston"], {}, DEFAULT)        # 1.8e-4 .. 7.2e-4 m^2


def _x_of_area(A):
    return (A - 1.8e-4) / (7.2e-4 - 1.8e-4)


def test_scan_finds_where_each_margin_changes_sign():
    """With A_piston free the margin P A / F_crit - 1 of each pressure observation is zero
    at A = F_crit / P: the breakpoints are those, sorted, found to 1e-12."""
    sp, obs = _area_space(), _paper()
    xs = C._grid(1)[:, 0]
    S = np.array([C.margins(sp.params([x]), obs) for x in xs])
    fc3, fc10 = _fc(R3), _fc(R10)
    expected = sorted(_x_of_area(a) for a in (fc3 / 1.5e6, fc3 / 1.0e6, fc10 / 1.5e6))
    assert C._scan_1d(sp, obs, S, xs) == pytest.approx(expected, abs=1e-10)
    # no sign change (an observation quiet everywhere): no breakpoint
    quiet = [O(1, R10, True, pressure=0.2e6)]
    Sq = np.array([C.margins(sp.params([x]), quiet) for x in xs])
    assert C._scan_1d(sp, quiet, Sq, xs) == []


def test_scan_skips_sign_changes_through_infinite_margins():
    """A margin that jumps from -1 (F_crit = inf) has no root to refine."""
    sp = _area_space()
    xs = np.array([0.0, 0.5, 1.0])
    S = np.array([[-1.0], [math.inf], [2.0]])
    assert C._scan_1d(sp, [O(1, R3, True, pressure=1.5e6)], S, xs) == []


def test_maximin_balances_the_binding_pair():
    """The largest worst margin of the paper's drags is where the squeal and the 10 km/h
    quiet margins are equal (derived by hand)."""
    sp, obs = _area_space(), _paper()
    A, t = _paper_optimum()
    x, tx = C._maximin_1d(sp, obs, [0, 1, 2], 0.0, 1.0)
    assert sp.values([x])["A_piston"] == pytest.approx(A, rel=1e-6)
    assert tx == pytest.approx(t, rel=1e-6)
    # over the squeal and the 1.0 MPa quiet drag only: 1.5e6 A/Fc - 1 = 1 - 1e6 A/Fc
    x2, t2 = C._maximin_1d(sp, obs, [0, 1], 0.0, 1.0)
    assert sp.values([x2])["A_piston"] == pytest.approx(0.8 * _fc(R3) / 1e6, rel=1e-6)
    assert t2 == pytest.approx(0.2, rel=1e-6)


def test_maximin_of_a_monotone_margin_ends_at_the_interval_s_end():
    """One squeal observation: its margin grows with A, so the best is exactly the upper
    end of the interval (the ends are candidates, not only Brent's interior point); an
    empty interval returns its point."""
    sp, obs = _area_space(), [O(1, R3, True, pressure=1.5e6)]
    fc = _fc(R3)
    x, t = C._maximin_1d(sp, obs, [0], 0.2, 0.6)
    assert x == 0.6 and t == pytest.approx(1.5e6 * (1.8e-4 + 0.6 * 5.4e-4) / fc - 1, rel=1e-12)
    x, t = C._maximin_1d(sp, [O(1, R3, False, pressure=1.5e6)], [0], 0.2, 0.6)
    assert x == 0.2 and t == pytest.approx(1 - 1.5e6 * (1.8e-4 + 0.2 * 5.4e-4) / fc, rel=1e-12)
    x, t = C._maximin_1d(sp, obs, [0], 0.3, 0.3)
    assert x == 0.3 and t == pytest.approx(1.5e6 * (1.8e-4 + 0.3 * 5.4e-4) / fc - 1, rel=1e-12)


def test_slsqp_bounds_the_first_k_coordinates_only_and_honours_the_constraint():
    """max t with t <= 0.7 - x and t <= x - 0.2 is t = 0.25 at x = 0.45; x is held to
    [0, 1] (the optimum of (x - 2)^2 is 1) while the extra coordinate is free (-5)."""
    z = C._slsqp(lambda z: -z[1], lambda z: np.array([0.7 - z[0] - z[1], z[0] - 0.2 - z[1]]),
                 np.array([0.9, -1.0]), 1)
    assert z == pytest.approx([0.45, 0.25], abs=1e-6)
    z = C._slsqp(lambda z: (z[0] - 2) ** 2 + (z[1] + 5) ** 2, lambda z: np.array([1.0]),
                 np.array([0.5, 0.0]), 1)
    assert z == pytest.approx([1.0, -5.0], abs=1e-5)
    z = C._slsqp(lambda z: (z[0] + 3) ** 2 + (z[1] - 0.3) ** 2, lambda z: np.array([1.0]),
                 np.array([0.5, 0.5]), 2)
    assert z == pytest.approx([0.0, 0.3], abs=1e-5)


def test_slsqp_keeps_the_start_after_a_degenerate_step():
    """A ValueError (or LinAlgError) inside the optimizer is not an answer: the start is."""
    def bad(z):
        raise ValueError("degenerate")

    def singular(z):
        raise np.linalg.LinAlgError("singular")
    x0 = np.array([0.3, 0.1])
    assert C._slsqp(bad, lambda z: np.array([1.0]), x0, 1) is x0
    assert C._slsqp(lambda z: float(z[0]), singular, x0, 1) is x0


# --------------------------------------------------------------------------- calibrate: one parameter

def test_calibrate_rejects_an_empty_observation_list():
    """Nothing to calibrate to is a usage error, not a crash."""
    with pytest.raises(UsageError, match=r"^no observations$"):
        C.calibrate([], _area_space())


def test_one_parameter_feasible_interval_and_optimum_of_the_paper_s_drags():
    """A_piston: feasible from F_crit(3 km/h) / 1.5 MPa up to the smaller of F_crit(3 km/h)
    / 1.0 MPa and F_crit(10 km/h) / 1.5 MPa; the calibrated value balances the binding
    pair (hand-derived)."""
    sp = _area_space()
    cal = C.calibrate(_paper(), sp)
    assert cal.space is sp and cal.observations == _paper()
    fc3, fc10 = _fc(R3), _fc(R10)
    (lo, hi), = cal.feasible["A_piston"]
    assert lo == pytest.approx(fc3 / 1.5e6, rel=1e-9)
    assert hi == pytest.approx(min(fc3 / 1.0e6, fc10 / 1.5e6), rel=1e-9)
    A, t = _paper_optimum()
    assert cal.values["A_piston"] == pytest.approx(A, rel=1e-6)
    assert cal.parameters.A_piston == cal.values["A_piston"]
    assert cal.parameters.k2 == DEFAULT.k2
    assert cal.worst_margin == pytest.approx(t, rel=1e-6)
    assert cal.verdict_matched == [True, True, True] and cal.matched == [True, True, True]
    assert cal.n_matched == 3 and cal.impossible == [] and cal.conflicting == []
    assert cal.frequency_matched == [None] * 3 and cal.closest_frequency == [None] * 3
    assert [pr.margin * o.sign for pr, o in zip(cal.predictions, cal.observations)] == \
        pytest.approx([t, 1 - 1.0e6 * A / fc3, t], rel=1e-5)
    assert cal.frequency_tolerance == C.FREQUENCY_TOLERANCE == 0.05


def test_one_parameter_names_an_impossible_observation_and_keeps_the_rest():
    """0.2 MPa at 10 km/h is stable for every area up to 7.2e-4 m^2 (144 N < F_crit): it is
    impossible, not conflicting, and the others keep the optimum they have alone."""
    obs = _paper() + [O(4, R10, True, pressure=0.2e6)]
    assert 0.2e6 * 7.2e-4 < _fc(R10)
    cal = C.calibrate(obs, _area_space())
    A, t = _paper_optimum()
    assert cal.impossible == [3] and cal.conflicting == []
    assert cal.verdict_matched == [True, True, True, False] and cal.n_matched == 3
    assert cal.feasible == {"A_piston": []}
    assert cal.values["A_piston"] == pytest.approx(A, rel=1e-6)
    assert cal.worst_margin == pytest.approx(t, rel=1e-6)


def test_one_parameter_conflict_takes_the_segment_with_the_larger_margin():
    """Noise at 1.0 MPa and quiet at 1.5 MPa (same speed) cannot both hold; alone, the
    squeal is best matched at the largest area (720 N: margin 720/Fc - 1 = 0.474), the
    quiet drag at the smallest (270 N: 1 - 270/Fc = 0.447): the squeal wins, the quiet
    drag conflicts (it can be matched alone)."""
    fc = _fc(R3)
    obs = [O(1, R3, True, pressure=1.0e6), O(2, R3, False, pressure=1.5e6)]
    cal = C.calibrate(obs, _area_space())
    assert cal.values["A_piston"] == pytest.approx(7.2e-4, rel=1e-9)
    assert cal.worst_margin == pytest.approx(720.0 / fc - 1, rel=1e-9)
    assert cal.verdict_matched == [True, False]
    assert cal.conflicting == [1] and cal.impossible == []
    assert cal.feasible == {"A_piston": []}
    # the mirror image: now the quiet drag's segment is the better one
    obs = [O(1, R3, True, pressure=0.8e6), O(2, R3, False, pressure=0.8e6 * 1.875)]
    cal = C.calibrate(obs, _area_space())
    assert 0.8e6 * 7.2e-4 > fc                       # the squeal alone can be matched
    assert 1 - 270.0 / fc > 0.8e6 * 7.2e-4 / fc - 1
    assert cal.values["A_piston"] == pytest.approx(1.8e-4, rel=1e-9)
    assert cal.worst_margin == pytest.approx(1 - 270.0 / fc, rel=1e-9)
    assert cal.verdict_matched == [False, True] and cal.conflicting == [0]


def test_one_parameter_with_every_observation_always_matched_is_feasible_everywhere():
    """Force observations do not depend on A_piston: a squeal above F_crit holds at every
    area, so the whole range is one feasible interval and the margin is the same."""
    fc = _fc(R3)
    cal = C.calibrate([O(1, R3, True, force=1.25 * fc)], _area_space())
    assert cal.feasible == {"A_piston": [[pytest.approx(1.8e-4), pytest.approx(7.2e-4)]]}
    assert cal.worst_margin == pytest.approx(0.25, rel=1e-9)
    assert cal.verdict_matched == [True] and cal.impossible == []


def test_one_parameter_all_impossible_reports_the_least_bad_point():
    """A squeal far below F_crit at every area: nothing matches; it is impossible and the
    worst margin is that of the largest area (closest to the boundary)."""
    fc = _fc(R10)
    cal = C.calibrate([O(1, R10, True, pressure=0.1e6)], _area_space())
    assert cal.impossible == [0] and cal.verdict_matched == [False]
    assert cal.feasible == {"A_piston": []}
    assert cal.worst_margin == pytest.approx(0.1e6 * 7.2e-4 / fc - 1, rel=1e-9)


# --------------------------------------------------------------------------- calibrate: several parameters

def _area_dmu_space():
    return C.make_space(["A_piston", "delta_mu"], {}, DEFAULT)


def test_two_parameters_reach_the_one_parameter_optimum_of_the_product():
    """With A_piston and delta_mu free every margin depends on A * delta_mu only, so the
    largest worst margin is the one-parameter optimum and the product is its A times the
    base delta_mu."""
    cal = C.calibrate(_paper(), _area_dmu_space())
    A, t = _paper_optimum()
    assert cal.worst_margin == pytest.approx(t, rel=1e-5)
    assert cal.values["A_piston"] * cal.values["delta_mu"] == pytest.approx(A * DEFAULT.delta_mu, rel=1e-5)
    assert cal.verdict_matched == [True, True, True] and cal.impossible == [] and cal.conflicting == []
    assert cal.feasible is None


def test_two_parameters_conflict_keeps_the_larger_matched_set():
    """Noise at 1.0 MPa, quiet at 1.5 MPa: one of the two at most. The squeal at the
    largest product (A x2, delta_mu x2: F_crit / 2, F = 720 N) has margin 1440/Fc - 1 =
    1.95, more than the quiet drag's best (1 - 270 / (2 Fc)): the squeal is kept."""
    fc = _fc(R3)
    obs = [O(1, R3, True, pressure=1.0e6), O(2, R3, False, pressure=1.5e6)]
    cal = C.calibrate(obs, _area_dmu_space())
    assert cal.verdict_matched == [True, False] and cal.conflicting == [1] and cal.impossible == []
    assert cal.values == pytest.approx({"A_piston": 7.2e-4, "delta_mu": 2 * DEFAULT.delta_mu}, rel=1e-6)
    assert cal.worst_margin == pytest.approx(1440.0 / fc - 1, rel=1e-6)


def test_two_parameters_name_the_impossible_observation():
    """0.2 MPa at 10 km/h stays stable even at A x2 and delta_mu x2 (144 N < F_crit / 2):
    impossible; the others are matched with the one-parameter optimum margin."""
    assert 0.2e6 * 7.2e-4 < _fc(R10) / 2
    obs = _paper() + [O(4, R10, True, pressure=0.2e6)]
    cal = C.calibrate(obs, _area_dmu_space())
    A, t = _paper_optimum()
    assert cal.impossible == [3] and cal.conflicting == []
    assert cal.verdict_matched == [True, True, True, False]
    assert cal.worst_margin == pytest.approx(t, rel=1e-5)


def test_two_parameters_find_an_observation_matchable_only_between_scan_points():
    """F_crit at 150 rpm has a minimum in omega_s between the scan's 0.5 x and 0.75 x
    (the Stribeck slope is steepest where omega_s is near the slip speed): a squeal just
    above that minimum (0.3 %) is matched by no scan point, yet it is not impossible; the
    calibrated omega_s is the minimum's, found here by a separate 1-D search."""
    from scipy.optimize import minimize_scalar
    w0 = DEFAULT.omega_s
    fc = lambda m: _fc(150.0, DEFAULT.with_values(omega_s=m * w0))
    r = minimize_scalar(fc, bounds=(0.5, 0.75), method="bounded", options={"xatol": 1e-5})
    F = 1.003 * r.fun
    assert F < min(fc(0.5), fc(0.75))                  # no scan point matches it
    # A_piston (F_crit's cache is shared across it) at its upper end gives F
    sp = C.make_space(["omega_s", "A_piston"], {}, DEFAULT)
    cal = C.calibrate([O(1, 150.0, True, pressure=F / 7.2e-4)], sp)
    assert cal.impossible == [] and cal.verdict_matched == [True]
    assert cal.worst_margin == pytest.approx(0.003, rel=1e-3)
    assert cal.values["omega_s"] / w0 == pytest.approx(r.x, abs=2e-3)
    assert cal.values["A_piston"] == pytest.approx(7.2e-4, rel=1e-6)


# --------------------------------------------------------------------------- frequencies

def _with_f(o, f):
    return O(o.line, o.rpm, o.noise, force=o.force, pressure=o.pressure, frequency=f)


def test_frequency_tolerance_is_relative_not_in_hz():
    """The model's mode is at 77.38 Hz for every area in the feasible range: 80 Hz is
    3.3 % off (matched at 5 %), 82 Hz is 5.6 % off (not matched), and 80 Hz is not
    matched at 2 % (a tolerance in Hz, 0.05 Hz, would match neither)."""
    f_model = linear.spectrum(540.0, R3, DEFAULT).frequency
    assert f_model == pytest.approx(77.38, abs=0.01)
    obs = _paper()
    cal = C.calibrate([_with_f(obs[0], 80.0)] + obs[1:], _area_space())
    assert cal.predictions[0].frequency == pytest.approx(f_model, abs=0.02)
    assert cal.frequency_matched == [True, None, None] and cal.matched == [True, True, True]
    cal = C.calibrate([_with_f(obs[0], 82.0)] + obs[1:], _area_space())
    assert cal.frequency_matched == [False, None, None]
    assert cal.matched == [False, True, True] and cal.n_matched == 2
    cal = C.calibrate([_with_f(obs[0], 80.0)] + obs[1:], _area_space(), frequency_tolerance=0.02)
    assert cal.frequency_matched[0] is False and cal.frequency_tolerance == 0.02


def test_an_unreachable_frequency_keeps_half_the_verdict_margin():
    """The frequency step may give up margin, but never more than half: A_piston barely
    moves the mode, so chasing 80 Hz pushes it to the half-margin limit; the verdicts
    still hold there."""
    obs = _paper()
    A, t = _paper_optimum()
    cal = C.calibrate([_with_f(obs[0], 80.0)] + obs[1:], _area_space())
    assert cal.worst_margin == pytest.approx(0.5 * t, rel=1e-4)
    assert cal.verdict_matched == [True, True, True]
    # the mode rises with A (77.381 -> 77.384 Hz from 3.6e-4 to 4.2e-4): A grew
    assert cal.values["A_piston"] > A
    signed = [o.sign * pr.margin for o, pr in zip(cal.observations, cal.predictions)]
    assert min(signed) == pytest.approx(0.5 * t, rel=1e-4)


def test_a_reachable_frequency_is_met_by_moving_the_caliper_support():
    """k6 moves the mode from 67 Hz (1e6) to 108.5 Hz (3e6); the squeal's margin is
    largest at 3e6 (0.33), at 90 Hz it is still more than half of that: the calibrated
    set hits 90 Hz."""
    obs = [O(1, R3, True, pressure=1.5e6, frequency=90.0)]
    sp = C.make_space(["k6"], {"k6": (1e6, 3e6)}, DEFAULT)
    cal = C.calibrate(obs, sp)
    p = cal.parameters
    assert linear.spectrum(540.0, R3, p).frequency == pytest.approx(90.0, rel=1e-4)
    assert cal.predictions[0].frequency == pytest.approx(90.0, rel=1e-4)
    t_max = 540.0 / _fc(R3, DEFAULT.with_values(k6=3e6)) - 1
    assert cal.worst_margin == pytest.approx(540.0 / _fc(R3, p) - 1, rel=1e-6)
    assert 0.5 * t_max < cal.worst_margin < t_max
    assert cal.frequency_matched == [True]
    cl = cal.closest_frequency[0]
    assert cl["frequency"] == pytest.approx(90.0, rel=1e-4)
    assert cl["parameters"] == pytest.approx(cal.values)
    assert cl["relative_error"] == pytest.approx(abs(cl["frequency"] - 90.0) / 90.0)
    assert cl["all_verdicts_matched"] is True


def test_a_frequency_below_reach_stops_at_half_the_margin():
    """70 Hz needs k6 near 1.2e6 where the margin is below half the best: the set stops at
    exactly half (the frequency there, 86.8 Hz, is not matched); the closest unstable-mode
    frequency on the scan is the one at k6 = 1.2e6 (69.3 Hz)."""
    obs = [O(1, R3, True, pressure=1.5e6, frequency=70.0)]
    sp = C.make_space(["k6"], {"k6": (1e6, 3e6)}, DEFAULT)
    cal = C.calibrate(obs, sp)
    t_max = 540.0 / _fc(R3, DEFAULT.with_values(k6=3e6)) - 1
    assert cal.worst_margin == pytest.approx(0.5 * t_max, rel=1e-4)
    assert cal.frequency_matched == [False]
    cl = cal.closest_frequency[0]
    p12 = DEFAULT.with_values(k6=1.2e6)
    assert cl["parameters"] == pytest.approx({"k6": 1.2e6})
    assert cl["frequency"] == pytest.approx(linear.spectrum(540.0, R3, p12).frequency, rel=1e-12)
    assert cl["relative_error"] == pytest.approx(abs(cl["frequency"] - 70.0) / 70.0, rel=1e-12)
    assert cl["all_verdicts_matched"] is True


def test_the_closest_frequency_skips_parameter_sets_where_the_point_is_stable():
    """230 Hz: a second mode near 233 Hz is the least stable at the squeal's point only
    for A >= 5.4e-4 (unstable there); the closest is taken there, and at that area the
    quiet drags squeal, so not every verdict holds."""
    obs = _paper()
    cal = C.calibrate([_with_f(obs[0], 230.0)] + obs[1:], _area_space())
    cl = cal.closest_frequency[0]
    assert cl["frequency"] == pytest.approx(233.0, abs=0.1)
    assert cl["parameters"]["A_piston"] >= 5.4e-4
    assert cl["relative_error"] == pytest.approx((cl["frequency"] - 230.0) / 230.0, rel=1e-12)
    assert cl["all_verdicts_matched"] is False
    assert cal.frequency_matched == [False, None, None] and cal.verdict_matched == [True] * 3
    assert cal.closest_frequency[1:] == [None, None]


def test_no_unstable_set_means_no_closest_frequency():
    """A squeal that is stable for every area has no unstable mode to compare: the closest
    frequency says why instead of giving a number."""
    obs = [O(1, R3, True, pressure=1.5e6), O(2, R10, True, pressure=0.2e6, frequency=80.0)]
    cal = C.calibrate(obs, _area_space())
    assert cal.impossible == [1]
    assert cal.closest_frequency[1] == {"frequency": None, "parameters": None, "relative_error": None,
                                        "why": "no parameter set inside the bounds makes it unstable"}
    assert cal.closest_frequency[0] is None


def test_two_parameters_meet_a_reachable_frequency():
    """k6 and c6 free: 90 Hz lies inside the reach with margin to spare, the SLSQP step
    finds it."""
    obs = [O(1, R3, True, pressure=1.5e6, frequency=90.0)]
    sp = C.make_space(["k6", "c6"], {"k6": (1e6, 3e6)}, DEFAULT)
    cal = C.calibrate(obs, sp)
    assert linear.spectrum(540.0, R3, cal.parameters).frequency == pytest.approx(90.0, rel=1e-4)
    assert cal.frequency_matched == [True] and cal.verdict_matched == [True]
    assert cal.worst_margin == pytest.approx(540.0 / _fc(R3, cal.parameters) - 1, rel=1e-6)


# --------------------------------------------------------------------------- the report

def _hand_calibration(obs, preds, vm, fm, closest, impossible=(), conflicting=()):
    sp = _area_space()
    return C.Calibration(sp, obs, {"A_piston": 3.6e-4}, DEFAULT, preds, vm, fm, closest,
                         list(impossible), list(conflicting), 0.1)


def test_describe_writes_one_line_per_observation_then_impossible_and_conflicting():
    """The verdict, F, F_crit, margin, growth rate and frequency of each observation, the
    frequency comparison where one was observed, then the named failures."""
    obs = [O(2, R3, True, pressure=1.5e6, frequency=80.0), O(3, 83.41, False, force=700.0),
           O(4, R3, True, pressure=1.0e6, frequency=80.0)]
    preds = [C.Prediction(540.0, R3, 488.51, 0.105405, True, 0.39517, 77.381, 2),
             C.Prediction(700.0, 83.41, 612.71, 0.14247, True, 0.5, 77.4, 2),
             C.Prediction(360.0, R3, 488.51, -0.263, False, -0.2, 77.3, 0)]
    closest = [{"frequency": 77.3879}, None, {"frequency": None, "why": "no set makes it unstable"}]
    cal = _hand_calibration(obs, preds, [True, False, False], [False, None, True], closest,
                            impossible=[2], conflicting=[1])
    assert C.describe(cal) == [
        "  line 2: 1.5 MPa, 25.02 rpm, noise: predicted noise (F = 540.0 N, F_crit = 488.5 N, "
        "margin +0.1054, growth rate +0.3952 1/s, 77.38 Hz) ok; observed 80 Hz, model 77.38 Hz "
        "(not matched; closest unstable-mode frequency inside the bounds 77.39 Hz)",
        "  line 3: 700 N, 83.41 rpm, quiet: predicted noise (F = 700.0 N, F_crit = 612.7 N, "
        "margin +0.1425, growth rate +0.5 1/s, 77.4 Hz) MISMATCH",
        "  line 4: 1 MPa, 25.02 rpm, noise: predicted quiet (F = 360.0 N, F_crit = 488.5 N, "
        "margin -0.2630, growth rate -0.2 1/s, 77.3 Hz) MISMATCH; observed 80 Hz, model 77.3 Hz "
        "(matched; no set makes it unstable)",
        "  no parameter set inside the bounds matches line 4: 1 MPa, 25.02 rpm, noise",
        "  line 3: 700 N, 83.41 rpm, quiet can be matched alone, but not together with the others",
    ]


def test_matched_needs_both_the_verdict_and_the_frequency():
    """An observation counts as matched only if its verdict holds and its frequency (where
    one was observed) too."""
    cal = _hand_calibration([O(1, 25.0, True, force=1.0)] * 4, [None] * 4,
                            [True, True, False, True], [None, False, True, True], [None] * 4)
    assert cal.matched == [True, False, False, True] and cal.n_matched == 2


# --------------------------------------------------------------------------- identifiability

def _ident_cal(obs, names, values, bounds):
    sp = C.make_space(names, bounds, DEFAULT)
    p = DEFAULT.with_values(**values)
    preds = [C.predict(p, o) for o in obs]
    return C.Calibration(sp, obs, dict(values), p, preds, [True] * len(obs), [None] * len(obs),
                         [None] * len(obs), [], [], 0.1)


def test_identifiability_of_one_parameter_is_trivial_but_flags_a_bound():
    """One free parameter: condition 1, correlation [[1]]; a value within 1e-3 of the range
    of a bound ends there and is warned about, one a little further in is not."""
    obs = _paper()
    # 1.5e-3 of the range: outside 1e-3 of the range (5.4e-4), inside 1e-3 of hi + lo (9e-4)
    for A, at in ((7.2e-4, True), (7.2e-4 - 0.5e-3 * 5.4e-4, True), (7.2e-4 - 2e-3 * 5.4e-4, False),
                  (7.2e-4 - 1.5e-3 * 5.4e-4, False),
                  (1.8e-4 + 0.5e-3 * 5.4e-4, True), (1.8e-4 + 2e-3 * 5.4e-4, False), (3.6e-4, False)):
        out = C.identifiability(_ident_cal(obs, ["A_piston"], {"A_piston": A}, {}))
        assert out["names"] == ["A_piston"] and out["condition_number"] == 1.0
        assert out["correlation"] == [[1.0]] and out["undetermined"] == []
        assert out["at_bounds"] == (["A_piston"] if at else []), A
        if at:
            assert out["warnings"] == [f"A_piston = {A:.6g} ends at a bound of its search range: "
                                       "widen --bounds A_piston=LO:HI, the observations may want a "
                                       "value beyond it"]
        else:
            assert out["warnings"] == []


def test_identifiability_sees_that_only_the_product_of_area_and_friction_slope_counts():
    """Pressure verdicts depend on A_piston * delta_mu only: J has rank one, the condition
    number is (numerically) infinite or huge, and the report says which combination is
    determined and which change is not."""
    obs = _paper()
    A, _ = _paper_optimum()
    out = C.identifiability(_ident_cal(obs, ["A_piston", "delta_mu"],
                                       {"A_piston": A, "delta_mu": DEFAULT.delta_mu}, {}))
    assert out["condition_number"] > 1e6
    assert out["at_bounds"] == []
    (text,) = out["undetermined"]
    assert text.startswith("the observations do not tell apart the changes along ")
    change = text[len("the observations do not tell apart the changes along "):].split(" (")[0]
    assert change in ("A_piston x1.105 and delta_mu x0.905", "A_piston x0.905 and delta_mu x1.105")
    assert text.endswith(" (every margin stays the same): only the combination A_piston * delta_mu "
                         "is determined")
    assert out["warnings"] == [text]


def test_identifiability_condition_and_correlation_of_a_determined_pair():
    """A pressure squeal (m1 = P A dmu / (Fc dmu0) - 1) and a quiet drag given as a force
    (m2 = 1 - F dmu / (Fc dmu0)): per ln p the signed margins' Jacobian is
    J = [[a, a], [0, b]] with a = P A / Fc and b = -F / Fc, so the condition number is
    that of J and the correlation of the two is -a / sqrt(a^2 + b^2) (by hand, J^T J's
    inverse), negative: raising one needs lowering the other."""
    fc3, fc10 = _fc(R3), _fc(R10)
    obs = [O(1, R3, True, pressure=1.5e6), O(2, R10, False, force=0.5 * fc10)]
    out = C.identifiability(_ident_cal(obs, ["A_piston", "delta_mu"],
                                       {"A_piston": 3.6e-4, "delta_mu": DEFAULT.delta_mu}, {}))
    a, b = 540.0 / fc3, -0.5
    sv = np.linalg.svd(np.array([[a, a], [0.0, b]]), compute_uv=False)
    assert out["condition_number"] == pytest.approx(sv[0] / sv[1], rel=1e-5)
    r = -a / math.sqrt(a * a + b * b)
    assert np.array(out["correlation"]) == pytest.approx(np.array([[1.0, r], [r, 1.0]]), rel=1e-5)
    assert out["undetermined"] == [] and out["warnings"] == [] and out["at_bounds"] == []


def test_identifiability_names_a_parameter_no_observation_depends_on():
    """Force observations do not involve A_piston: its direction is undetermined alone
    ('A_piston x1.105'), and only delta_mu is determined."""
    fc = _fc(R10)
    obs = [O(1, R10, True, force=1.2 * fc), O(2, R10, False, force=0.7 * fc)]
    out = C.identifiability(_ident_cal(obs, ["A_piston", "delta_mu"],
                                       {"A_piston": 3.6e-4, "delta_mu": DEFAULT.delta_mu}, {}))
    assert out["condition_number"] == math.inf
    (text,) = out["undetermined"]
    assert text == ("the observations do not tell apart the changes along A_piston x1.105 (every "
                    "margin stays the same): only the combination delta_mu is determined")


def test_identifiability_with_fewer_observations_than_parameters_is_not_well_conditioned():
    """One squeal and two free parameters (A_piston, delta_mu): J is 1 x 2, its second
    singular value is 0, not missing. Guards the report 'condition number 1' and no
    undetermined direction for data that fix only the product A_piston * delta_mu."""
    obs = [O(1, R3, True, pressure=1.5e6)]
    out = C.identifiability(_ident_cal(obs, ["A_piston", "delta_mu"],
                                       {"A_piston": 3.6e-4, "delta_mu": DEFAULT.delta_mu}, {}))
    assert out["condition_number"] == math.inf
    (text,) = out["undetermined"]
    assert text.endswith("(every margin stays the same): only the combination A_piston * delta_mu "
                         "is determined")
    # a third parameter the margin does not depend on (k1): two open directions, each named
    out = C.identifiability(_ident_cal(obs, ["A_piston", "delta_mu", "k1"],
                                       {"A_piston": 3.6e-4, "delta_mu": DEFAULT.delta_mu,
                                        "k1": DEFAULT.k1}, {}))
    assert out["condition_number"] == math.inf and len(out["undetermined"]) == 2
    assert all(t.endswith("only the combination A_piston * delta_mu is determined")
               for t in out["undetermined"])


def test_identifiability_writes_the_exponent_of_the_determined_combination():
    """A_piston and k6 with one squeal: the margin is P A / Fc(k6) - 1, so only
    A_piston * k6^e with e = -d ln Fc / d ln k6 (0.204, by finite differences of the
    boundary here) is determined; the largest exponent is scaled to 1."""
    h = 1e-4
    e = -(math.log(_fc(R3, DEFAULT.with_values(k6=DEFAULT.k6 * (1 + h))))
          - math.log(_fc(R3, DEFAULT.with_values(k6=DEFAULT.k6 * (1 - h))))) / (2 * h)
    assert 0.15 < e < 0.25
    obs = [O(1, R3, True, pressure=1.5e6)]
    out = C.identifiability(_ident_cal(obs, ["A_piston", "k6"],
                                       {"A_piston": 3.6e-4, "k6": DEFAULT.k6}, {}))
    (text,) = out["undetermined"]
    assert text.endswith(f"only the combination A_piston * k6^{e:.3g} is determined")
    # the open direction: k6 up by e^0.1 with A_piston down by e^(-0.1 e) keeps the margin
    assert f"A_piston x{math.exp(-0.1 * e):.3f} and k6 x{math.exp(0.1):.3f}" in text or \
        f"A_piston x{math.exp(0.1 * e):.3f} and k6 x{math.exp(-0.1):.3f}" in text


# --------------------------------------------------------------------------- written against survivors

def test_a_breakpoint_in_the_last_scan_interval_is_found():
    """A squeal whose threshold area lies at x = 0.99 of the range (between the last two
    scan points): the feasible interval starts there, not at the scan point 1.0 or nowhere."""
    A_thr = 1.8e-4 + 0.99 * 5.4e-4
    obs = [O(1, R3, True, pressure=_fc(R3) / A_thr)]
    sp = _area_space()
    xs = C._grid(1)[:, 0]
    S = np.array([C.margins(sp.params([x]), obs) for x in xs])
    assert C._scan_1d(sp, obs, S, xs) == [pytest.approx(0.99, abs=1e-10)]
    cal = C.calibrate(obs, sp)
    assert cal.feasible == {"A_piston": [[pytest.approx(A_thr, rel=1e-9), pytest.approx(7.2e-4)]]}


def test_a_brake_unstable_at_zero_force_matches_every_squeal_with_infinite_margin():
    """No damping at all (c1..c6 = 0): two eigenvalues are unstable already at F = 0
    (F_crit = 0, margin +inf), so a squeal is matched at any area and a quiet drag never."""
    undamped = DEFAULT.with_values(c1=0.0, c2=0.0, c3=0.0, c4=0.0, c5=0.0, c6=0.0)
    assert _fc(25.0, undamped) == 0.0
    obs = [O(1, 25.0, True, pressure=1.0e6), O(2, 83.0, False, force=100.0)]
    cal = C.calibrate(obs, C.make_space(["A_piston"], {}, undamped))
    assert [pr.margin for pr in cal.predictions] == [math.inf, math.inf]
    assert cal.verdict_matched == [True, False] and cal.impossible == [1]
    assert cal.worst_margin == math.inf


def test_two_parameters_with_nothing_matchable_name_every_observation_impossible():
    """Two squeals far below F_crit: even at A x2 and delta_mu x2 (F = 72 N, F_crit / 2)
    both stay stable; both are impossible and the worst margin is that corner's,
    72 / (F_crit(10 km/h) / 2) - 1, the larger of the two worst ones."""
    obs = [O(1, R10, True, pressure=0.1e6), O(2, R3, True, pressure=0.1e6)]
    cal = C.calibrate(obs, _area_dmu_space())
    assert cal.impossible == [0, 1] and cal.conflicting == [] and cal.verdict_matched == [False, False]
    assert cal.worst_margin == pytest.approx(72.0 / (_fc(R10) / 2) - 1, rel=1e-6)
    assert cal.values == pytest.approx({"A_piston": 7.2e-4, "delta_mu": 2 * DEFAULT.delta_mu}, rel=1e-6)


def test_the_frequency_search_starts_from_the_scan_point_nearest_the_frequency():
    """At 3 km/h the least-stable mode jumps from 77 Hz to 233 Hz once F passes about
    768 N (A about 5.12e-4). Squeal at 1.5 MPa with 233 Hz, quiet where F_crit / P = 7e-4:
    the verdicts alone balance at A* = 2 / (1/A1 + 1/7e-4) (77 Hz mode); half their
    margin allows A up to 7e-4 (1 - t*/2), inside the 233 Hz regime, which only the scan
    points reach (the 77 Hz mode's frequency barely moves with A)."""
    fc3 = _fc(R3)
    A1, Aq = fc3 / 1.5e6, 7.0e-4
    obs = [O(1, R3, True, pressure=1.5e6, frequency=233.0), O(2, R3, False, pressure=fc3 / Aq)]
    A_star = 2.0 / (1 / A1 + 1 / Aq)
    t_star = A_star / A1 - 1
    assert linear.spectrum(1.5e6 * A_star, R3, DEFAULT).frequency < 80       # where the verdicts put it
    cal = C.calibrate(obs, _area_space())
    A = cal.values["A_piston"]
    assert 5.12e-4 < A <= Aq * (1 - t_star / 2) * (1 + 1e-6)
    assert cal.predictions[0].frequency == pytest.approx(233.0, abs=0.1)
    assert cal.frequency_matched == [True, None] and cal.verdict_matched == [True, True]
    assert cal.worst_margin == pytest.approx(1 - A / Aq, rel=1e-6)
    assert cal.worst_margin >= 0.5 * t_star * (1 - 1e-6)


def _undetermined_free_pair(a_scale, b_scale):
    """A pressure squeal with P A / Fc = a_scale and a quiet drag given as a force
    F = b_scale Fc: J per ln(A_piston, delta_mu) is [[a, a], [0, -b]] (by hand)."""
    fc3, fc10 = _fc(R3), _fc(R10)
    obs = [O(1, R3, True, pressure=a_scale * fc3 / 3.6e-4), O(2, R10, False, force=b_scale * fc10)]
    return _ident_cal(obs, ["A_piston", "delta_mu"], {"A_piston": 3.6e-4, "delta_mu": DEFAULT.delta_mu}, {})


@pytest.mark.parametrize("a, b", [(0.4, 0.3), (3.0, 5.0)])
def test_identifiability_of_a_determined_pair_at_small_and_large_sensitivities(a, b):
    """The condition number and the correlation -a / sqrt(a^2 + b^2) of J = [[a, a],
    [0, -b]] (hand-derived) hold whether J's entries are below 1 (largest singular value
    < 1: still nothing undetermined) or above it (J^T J's inverse below 1)."""
    out = C.identifiability(_undetermined_free_pair(a, b))
    sv = np.linalg.svd(np.array([[a, a], [0.0, -b]]), compute_uv=False)
    assert out["condition_number"] == pytest.approx(sv[0] / sv[1], rel=1e-5)
    r = -a / math.sqrt(a * a + b * b)
    assert np.array(out["correlation"]) == pytest.approx(np.array([[1.0, r], [r, 1.0]]), rel=1e-5)
    assert out["undetermined"] == []


def test_undetermined_means_small_relative_to_the_largest_singular_value():
    """J = [[3, 3], [0, -0.002]]: singular values 4.24 and 0.0014, i.e. 3.3e-4 of the
    largest (below UNDETERMINED = 1e-3 of it, though above 1e-3 / 4.24 in absolute terms):
    the difference direction is undetermined and the product is named as the one
    determined combination."""
    out = C.identifiability(_undetermined_free_pair(3.0, 0.002))
    sv = np.linalg.svd(np.array([[3.0, 3.0], [0.0, -0.002]]), compute_uv=False)
    assert 1e-3 / sv[0] < sv[1] < 1e-3 * sv[0]
    (text,) = out["undetermined"]
    assert text.endswith("only the combination A_piston * delta_mu is determined")


def test_identifiability_of_a_parameter_whose_value_is_zero_steps_in_absolute_terms():
    """c6 = 0 cannot be stepped relatively (0 * (1 +- h)): it is stepped by 1e-4 in its
    own unit and its column is d m / d c6 (not per ln). The condition number is that of J
    with that column, computed here by finite differences of F_crit with a wider step."""
    base = DEFAULT.with_values(c6=0.0)
    fa, fb = _fc(R3, base), _fc(R10, base)
    obs = [O(1, R3, True, pressure=1.5 * fa / 3.6e-4), O(2, R10, False, force=0.6 * fb)]
    sp = C.make_space(["A_piston", "c6"], {"c6": (0.0, 10.0)}, base)
    preds = [C.predict(base, o) for o in obs]
    cal = C.Calibration(sp, obs, {"A_piston": 3.6e-4, "c6": 0.0}, base, preds, [True, True],
                        [None, None], [None, None], [], [], 0.1)
    out = C.identifiability(cal)
    h = 1e-3
    d = [(_fc(r, base.with_values(c6=h)) - _fc(r, base.with_values(c6=-h))) / (2 * h) for r in (R3, R10)]
    F = [1.5 * fa, 0.6 * fb]
    # m = s (F / Fc - 1): d m / d c6 = -s F / Fc^2 dFc/dc6; d m / d ln A = s F / Fc for the pressure one
    J = np.array([[F[0] / fa, -F[0] / fa ** 2 * d[0]], [0.0, F[1] / fb ** 2 * d[1]]])
    sv = np.linalg.svd(J, compute_uv=False)
    assert out["condition_number"] == pytest.approx(sv[0] / sv[1], rel=2e-3)
    assert out["undetermined"] == []


def test_identifiability_of_three_parameters_divides_by_the_smallest_singular_value():
    """A_piston, delta_mu and omega_s with three observations: per ln p the columns are
    F/Fc (A, pressure observation only), s F / Fc (delta_mu: F_crit ~ 1/delta_mu) and
    -s F / Fc d ln Fc / d ln omega_s (speed-dependent, by finite differences here); the condition number is
    the largest over the smallest of J's three singular values."""
    rpms = (R3, R10, 150.0)
    fcs = [_fc(r) for r in rpms]
    obs = [O(1, R3, True, pressure=1.2 * fcs[0] / 3.6e-4), O(2, R10, False, force=0.8 * fcs[1]),
           O(3, 150.0, True, force=1.1 * fcs[2])]
    out = C.identifiability(_ident_cal(obs, ["A_piston", "delta_mu", "omega_s"],
                                       {"A_piston": 3.6e-4, "delta_mu": DEFAULT.delta_mu,
                                        "omega_s": DEFAULT.omega_s}, {}))
    h = 1e-3
    e = [(math.log(_fc(r, DEFAULT.with_values(omega_s=DEFAULT.omega_s * (1 + h))))
          - math.log(_fc(r, DEFAULT.with_values(omega_s=DEFAULT.omega_s * (1 - h))))) / (2 * h) for r in rpms]
    s, q = [1, -1, 1], [1.2, 0.8, 1.1]
    J = np.array([[q[0] if i == 0 else 0.0, s[i] * q[i], -s[i] * q[i] * e[i]] for i in range(3)])
    sv = np.linalg.svd(J, compute_uv=False)
    assert sv[2] > 1e-3 * sv[0]
    assert out["condition_number"] == pytest.approx(sv[0] / sv[2], rel=2e-3)
    assert out["undetermined"] == []


def test_identifiability_correlation_of_a_parameter_nothing_depends_on_is_zero_not_nan():
    """A_piston with force observations only: its column of J is 0; its correlation with
    delta_mu is reported as 0 (and its own as 0), not as NaN from 0 / 0."""
    fc = _fc(R10)
    obs = [O(1, R10, True, force=1.2 * fc), O(2, R10, False, force=0.7 * fc)]
    out = C.identifiability(_ident_cal(obs, ["A_piston", "delta_mu"],
                                       {"A_piston": 3.6e-4, "delta_mu": DEFAULT.delta_mu}, {}))
    assert np.array(out["correlation"]) == pytest.approx(np.array([[0.0, 0.0], [0.0, 1.0]]), abs=1e-9)


def test_identifiability_of_infinite_margins_leaves_every_parameter_undetermined():
    """Undamped brake (F_crit = 0 at every speed): every margin is +inf whatever the
    parameters, so their differences (inf - inf) carry nothing: J counts as 0, the
    condition number is inf (not nan) and each parameter alone is named undetermined."""
    undamped = DEFAULT.with_values(c1=0.0, c2=0.0, c3=0.0, c4=0.0, c5=0.0, c6=0.0)
    obs = [O(1, 25.0, True, pressure=1.0e6), O(2, 83.0, True, force=100.0)]
    sp = C.make_space(["A_piston", "delta_mu"], {}, undamped)
    preds = [C.predict(undamped, o) for o in obs]
    cal = C.Calibration(sp, obs, {"A_piston": 3.6e-4, "delta_mu": DEFAULT.delta_mu}, undamped, preds,
                        [True, True], [None, None], [None, None], [], [], math.inf)
    with np.errstate(invalid="ignore"):
        out = C.identifiability(cal)
    assert out["condition_number"] == math.inf
    assert out["undetermined"] == [
        "the observations do not tell apart the changes along A_piston x1.105 (every margin stays the same)",
        "the observations do not tell apart the changes along delta_mu x1.105 (every margin stays the same)"]


def test_two_parameter_search_is_at_least_as_good_as_a_known_feasible_set():
    """The paper's drags plus a quiet drag of 705 N at 150 rpm, omega_s and A_piston free:
    at the base omega_s and the paper's optimum area every verdict holds with worst margin
    min(t, 1 - 705 / F_crit(150 rpm)) (computed here), so the search's maximum may not be
    below that (started from the wrong scan points it ends near 0.007)."""
    A, t = _paper_optimum()
    lower = min(t, 1 - 705.0 / _fc(150.0))
    assert lower > 0.1
    obs = _paper() + [O(4, 150.0, False, force=705.0)]
    cal = C.calibrate(obs, C.make_space(["omega_s", "A_piston"], {}, DEFAULT))
    assert cal.verdict_matched == [True] * 4
    assert cal.worst_margin >= lower - 1e-9
    signed = [o.sign * pr.margin for o, pr in zip(cal.observations, cal.predictions)]
    assert min(signed) == pytest.approx(cal.worst_margin, rel=1e-9)


def test_two_free_parameters_on_a_brake_unstable_at_rest_give_an_answer_not_a_linalg_error():
    """No damping (F_crit = 0 at every A_piston and delta_mu): the squeal is matched with an
    infinite margin and the quiet drag is impossible; the searches have no slope to follow
    (L-BFGS-B's finite differences of an infinite margin stepped to NaN parameters and
    calibrate raised LinAlgError), and no RuntimeWarning is printed on the way."""
    import warnings

    undamped = DEFAULT.with_values(c1=0.0, c2=0.0, c3=0.0, c4=0.0, c5=0.0, c6=0.0)
    obs = [O(1, 25.0, True, pressure=1.0e6), O(2, 83.0, False, force=100.0)]
    with warnings.catch_warnings():
        warnings.simplefilter("error", RuntimeWarning)
        cal = C.calibrate(obs, C.make_space(["A_piston", "delta_mu"], {}, undamped))
    assert cal.verdict_matched == [True, False] and cal.impossible == [1]
    assert cal.worst_margin == -math.inf
