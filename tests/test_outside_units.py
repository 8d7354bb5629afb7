"""Units at the edge (harness/units.py) and parameter sets (harness/parameter_sets.py).

The fast tier of the `outside` mutation suite (benchmarks/mutation_score.py --suite outside):
unit conversions, the plausibility table and its refusal messages ('1500000 MPa: did you
mean Pa?'), CSV headers with units (brake_pressure[MPa], disc_speed[rpm], kPa, bar, km/h),
the CSV reader, and .ssv parameter sets (read safely, all or nothing, round trip to 17
significant digits). No FMU, no subprocess: every test is a few milliseconds.

Expected values are worked out by hand from the definitions (1 MPa = 1e6 Pa, 1 rpm =
2 pi / 60 rad/s, 1 km/h = 1 / 3.6 m/s, v = Omega * r), not read back from the code.
"""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from discbrake7dof.physics import Parameters
from harness import units
from harness.errors import UsageError
from harness.parameter_sets import SSC_NS, SSV_NS, _factor, read_ssv, unit_of, write_ssv

TWO_PI_OVER_60 = 2.0 * math.pi / 60.0  # rad/s per rpm, written out independently of RPM
ALLOW = " (--allow-implausible runs it anyway)"


def _csv(tmp_path: Path, text: str, name: str = "s.csv", encoding: str = "utf-8") -> Path:
    path = tmp_path / name
    path.write_bytes(text.encode(encoding))
    return path


# --------------------------------------------------------------------------- conversions

def test_mpa_and_pa_differ_by_exactly_a_million():
    """Guards against a wrong factor (1e3, 1e5) or an inverted conversion of MPa."""
    assert units.pa_from_mpa(1.5) == 1.5e6
    assert units.pa_from_mpa("2") == 2e6
    assert units.mpa_from_pa(2.5e6) == 2.5
    assert units.mpa_from_pa(3) == 3e-6


def test_rpm_is_two_pi_over_sixty_rad_per_second():
    """Guards against rpm read as rev/s or rad/s, or the factor inverted."""
    assert units.rad_s_from_rpm(60.0) == pytest.approx(2.0 * math.pi, rel=1e-15)
    assert units.rad_s_from_rpm(25) == pytest.approx(25 * TWO_PI_OVER_60, rel=1e-15)
    assert units.rpm_from_rad_s(math.pi) == pytest.approx(30.0, rel=1e-15)
    assert units.rpm_from_rad_s(1) == pytest.approx(60 / (2 * math.pi), rel=1e-15)


def test_vehicle_speed_to_disc_speed_uses_the_rolling_radius():
    """3 km/h on the paper's 0.318 m tyre is the paper's 25 rpm; guards against km/h taken as
    m/s, a multiplied instead of divided radius, or the default radius lost."""
    omega = 3.0 / 3.6 / 0.318
    assert units.rad_s_from_kmh(3.0) == pytest.approx(omega, rel=1e-14)
    assert units.rad_s_from_kmh(36, 0.5) == pytest.approx(20.0, rel=1e-14)
    assert units.rpm_from_kmh(3.0) == pytest.approx(omega / TWO_PI_OVER_60, rel=1e-14)
    assert round(units.rpm_from_kmh(3.0)) == 25
    assert units.rpm_from_kmh(36, 0.5) == pytest.approx(20.0 / TWO_PI_OVER_60, rel=1e-14)


def test_disc_speed_to_vehicle_speed_is_the_inverse():
    """Guards against km/h from rad/s with the radius or 3.6 on the wrong side."""
    assert units.kmh_from_rad_s(20.0, 0.5) == pytest.approx(36.0, rel=1e-14)
    assert units.kmh_from_rad_s(10.0) == pytest.approx(10.0 * 0.318 * 3.6, rel=1e-14)
    assert units.kmh_from_rpm(25.0) == pytest.approx(25 * TWO_PI_OVER_60 * 0.318 * 3.6, rel=1e-14)
    assert units.kmh_from_rpm(60.0, 0.5) == pytest.approx(2 * math.pi * 0.5 * 3.6, rel=1e-14)


@pytest.mark.parametrize("radius", [0, 0.0, -0.3, math.inf, math.nan, "0.3", None])
def test_a_rolling_radius_that_is_not_a_positive_finite_number_is_refused(radius):
    """Guards against a zero, negative, infinite or textual radius giving inf/nan speeds."""
    with pytest.raises(UsageError) as exc:
        units.rad_s_from_kmh(10.0, radius)
    assert str(exc.value) == f"the rolling radius must be a finite number > 0 m, got {radius!r}"
    with pytest.raises(UsageError, match="rolling radius"):
        units.kmh_from_rad_s(10.0, radius)


def test_an_integer_rolling_radius_is_accepted():
    """Guards against refusing a radius of int type (1 m is a valid number)."""
    assert units.rad_s_from_kmh(3.6, 1) == pytest.approx(1.0, rel=1e-15)
    assert isinstance(units._radius(1), float)


def test_slip_speed_and_force_conversions_use_r_e_and_the_piston_area():
    """v = Omega * R_E and F = p * A_piston; guards against swapped or inverted factors."""
    p = Parameters(R_E=0.125, A_piston=4e-4)
    assert units.slip_from_rad_s(8.0, p) == 1.0
    assert units.rad_s_from_slip(1.0, p) == 8.0
    assert units.force_from_pressure(2.5e6, p) == pytest.approx(1000.0, rel=1e-15)
    assert units.pressure_from_force(1000.0, p) == pytest.approx(2.5e6, rel=1e-15)
    assert units.slip_from_rad_s("2", p) == 0.25


@pytest.mark.parametrize("value, unit, quantity, si", [
    (1.5, "MPa", "pressure", 1.5e6), (2, "bar", "pressure", 2e5), (3, "kPa", "pressure", 3e3),
    (7, "Pa", "pressure", 7.0), (60, "rpm", "speed", 2 * math.pi), (2, "kN", "force", 2000.0),
    (5, "ms", "time", 5e-3), (36, "km/h", "vehicle_speed", 10.0), (3, "mm/s", "slip_speed", 3e-3),
    (2, "kHz", "frequency", 2000.0), (30, "%", "friction", 0.3),
])
def test_to_si_converts_every_accepted_unit(value, unit, quantity, si):
    """Guards against a wrong factor in the table of accepted units."""
    assert units.to_si(value, unit, quantity) == pytest.approx(si, rel=1e-15)


def test_to_si_refuses_an_unknown_unit_naming_the_accepted_ones():
    """Guards against a psi pressure silently read as Pa."""
    with pytest.raises(UsageError) as exc:
        units.to_si(1.0, "psi", "pressure")
    assert str(exc.value) == "unknown pressure unit 'psi': use one of Pa, kPa, bar, MPa"


# --------------------------------------------------------------------------- plausibility

def test_the_plausibility_table_holds_a_road_vehicle_disc_brake():
    """Guards against the table's limits drifting (25 MPa, 50 kN, 3000 rpm, 400 km/h, mu 1.5)."""
    P = units.PLAUSIBLE
    assert (P["pressure"]["lo"], P["pressure"]["hi"], P["pressure"]["hint_lo"]) == (0, 25e6, 1e5)
    assert (P["force"]["lo"], P["force"]["hi"]) == (0, 5e4)
    assert P["speed"]["hi"] == pytest.approx(3000 * TWO_PI_OVER_60) and P["speed"]["magnitude"]
    assert P["vehicle_speed"]["hi"] == pytest.approx(400 / 3.6) and P["vehicle_speed"]["magnitude"]
    assert (P["friction"]["lo"], P["friction"]["hi"]) == (0, 1.5)
    assert units.PLAUSIBLE_PARAMETERS["k2"] == (0.0, 1e10)
    assert units.PLAUSIBLE_PARAMETERS["m1"] == (1e-3, 1e3)
    assert units.PLAUSIBLE_PARAMETERS["A_piston"] == (1e-6, 5e-2)


def test_megapascal_typed_as_pascal_is_refused_with_did_you_mean_pa():
    """The issue's case: 1500000 MPa (Pa typed where MPa is meant) must be named as a slip."""
    msg = units.implausible("pressure", 1500000, "MPa", "--pressures")
    assert msg == ("--pressures: 1500000 MPa is not plausible for a brake line pressure "
                   "(0 to 25 MPa): did you mean Pa? (1500000 Pa = 1.5 MPa)" + ALLOW)


def test_a_hint_is_appended_after_a_semicolon():
    """Guards against the caller's hint being lost or glued on without its separator."""
    msg = units.implausible("pressure", 3e7, "Pa", "--p", "give it in MPa")
    assert msg == ("--p: 30000000 Pa is not plausible for a brake line pressure (0 to 2.5e+07 Pa)"
                   "; give it in MPa" + ALLOW)


def test_the_did_you_mean_reading_skips_tiny_pressures_below_hint_lo():
    """30 MPa typed: 30 Pa and 30 kPa are below 0.1 MPa, so the slip named is bar (3 MPa)."""
    msg = units.implausible("pressure", 30, "MPa", "--pressure")
    assert msg == ("--pressure: 30 MPa is not plausible for a brake line pressure (0 to 25 MPa)"
                   ": did you mean bar? (30 bar = 3 MPa)" + ALLOW)


def test_the_first_matching_slip_in_table_order_is_named():
    """400 MPa: Pa (400 Pa) is too small, bar (40 MPa) too large, kPa (0.4 MPa) fits."""
    msg = units.implausible("pressure", 400, "MPa", "x")
    assert msg.endswith(": did you mean kPa? (400 kPa = 0.4 MPa)" + ALLOW)


def test_pressures_inside_the_range_pass_including_its_edges():
    """Guards against an exclusive bound refusing 25 MPa or 0 MPa (released brake)."""
    assert units.implausible("pressure", 25, "MPa", "x") is None
    assert units.implausible("pressure", 0, "MPa", "x") is None
    assert units.implausible("pressure", 250, "bar", "x") is None
    assert units.implausible("pressure", 25e6, "Pa", "x") is None
    assert units.implausible("pressure", 25.000001, "MPa", "x") is not None


def test_a_negative_pressure_is_refused_as_below_the_range_without_a_slip():
    """A value below lo is not a unit slip: the message says 'must be >='."""
    assert units.implausible("pressure", -1, "MPa", "--pressure") == \
        "--pressure: -1 MPa must be >= 0 MPa (a brake line pressure)"
    assert units.implausible("force", -5, "kN", "--force") == \
        "--force: -5 kN must be >= 0 kN (a clamp force on one lining)"


def test_speeds_are_held_by_magnitude_in_either_direction():
    """Reverse rotation is plausible; guards against a negative speed being refused as < 0
    or the range printed without its negative side."""
    assert units.implausible("speed", -2999, "rpm", "x") is None
    assert units.implausible("speed", 3000, "rpm", "x") is None
    assert units.implausible("speed", -3000, "rpm", "x") is None
    assert units.implausible("speed", -5000, "rpm", "--rpm") == \
        "--rpm: -5000 rpm is not plausible for a disc speed (-3000 to 3000 rpm)" + ALLOW


def test_a_speed_typed_in_rpm_where_rad_s_is_meant_is_named():
    """2500 rad/s is out of range; 2500 rpm = 261.8 rad/s is the likely meaning."""
    msg = units.implausible("speed", 2500, "rad/s", "disc_speed")
    assert msg == ("disc_speed: 2500 rad/s is not plausible for a disc speed (-314.159 to "
                   "314.159 rad/s): did you mean rpm? (2500 rpm = 261.8 rad/s)" + ALLOW)


def test_a_vehicle_speed_typed_in_km_h_as_m_s_is_named():
    """500 km/h is out of range, 500 m/s too; neither is named as a slip."""
    assert units.implausible("vehicle_speed", 500, "km/h", "--speed-kmh") == \
        "--speed-kmh: 500 km/h is not plausible for a vehicle speed (-400 to 400 km/h)" + ALLOW
    msg = units.implausible("vehicle_speed", 200, "m/s", "v")
    assert msg.endswith(": did you mean km/h? (200 km/h = 55.56 m/s)" + ALLOW)


def test_a_friction_coefficient_in_percent_is_named_without_a_unit():
    """mu = 27 given as a fraction: the message shows no unit '1' and suggests percent."""
    assert units.implausible("friction", 27, "1", "--mu") == \
        ("--mu: 27 is not plausible for a friction coefficient (0 to 1.5): did you mean "
         "percent? (27 percent = 0.27)" + ALLOW)


def test_a_friction_column_in_percent_names_its_range_in_percent():
    """mu[%] = 200 is refused with the range 0 to 150 %, not '0 to 1.5 %' (the SI limit
    printed with the % sign: a unit accepted by QUANTITIES but not a _SLIPS reading)."""
    assert units.implausible("friction", 150, "%", "x") is None
    assert units.implausible("friction", 200, "%", "column mu[%]") == \
        "column mu[%]: 200 % is not plausible for a friction coefficient (0 to 150 %)" + ALLOW
    with pytest.raises(UsageError) as exc:
        units.check_plausible("mu", [0.3, 2.0], "%")
    assert str(exc.value).startswith("column mu[%]: 200 % is not plausible for a friction "
                                     "coefficient (0 to 150 %); write the unit")
    assert units.implausible("friction", -5, "%", "mu") == \
        "mu: -5 % must be >= 0 % (a friction coefficient)"


def test_a_unitless_value_is_read_in_si():
    """An empty unit means SI: 3e7 (Pa) is out of range, 2e7 is not."""
    assert units.implausible("pressure", 2e7, "", "x") is None
    msg = units.implausible("pressure", 3e7, "", "x")
    assert "30000000" in msg and "(0 to 2.5e+07" in msg and "did you mean" not in msg


def test_a_value_is_printed_with_ten_significant_digits():
    """Guards against rounding the offending value away in the message."""
    msg = units.implausible("force", 123456.789, "N", "--force")
    assert msg.startswith("--force: 123456.789 N is not plausible for a clamp force on one lining"
                          " (0 to 50000 N)")


def test_implausible_allowed_lets_values_pass_inside_the_block_only():
    """--allow-implausible: None inside the block, the refusal again after it; a nested
    block with allow=False checks again."""
    assert units.implausible("pressure", 1500000, "MPa", "x") is not None
    with units.implausible_allowed():
        assert units.implausible("pressure", 1500000, "MPa", "x") is None
        units.check_value("pressure", 1500000, "MPa", "x")
        units.check_parameter("k2", 1e12)
        with units.implausible_allowed(False):
            assert units.implausible("pressure", 1500000, "MPa", "x") is not None
        assert units.implausible("pressure", 1500000, "MPa", "x") is None
    assert units.implausible("pressure", 1500000, "MPa", "x") is not None


def test_implausible_allowed_resets_even_when_the_block_raises():
    """Guards against an exception leaving the check switched off for the rest of the run."""
    with pytest.raises(RuntimeError):
        with units.implausible_allowed(1):
            raise RuntimeError("boom")
    assert units.implausible("force", 1e6, "N", "x") is not None


def test_check_value_raises_the_refusal_as_a_usage_error():
    """Guards against check_value passing an implausible value or refusing a plausible one."""
    units.check_value("pressure", 5, "MPa", "--pressure")
    with pytest.raises(UsageError) as exc:
        units.check_value("pressure", 1500000, "MPa", "--pressures", "give it in MPa")
    assert str(exc.value) == ("--pressures: 1500000 MPa is not plausible for a brake line pressure"
                              " (0 to 25 MPa): did you mean Pa? (1500000 Pa = 1.5 MPa); give it "
                              "in MPa" + ALLOW)


def test_a_stiffness_in_n_per_mm_read_as_n_per_m_is_refused():
    """k2 = 1.5e11 N/m is beyond any disc brake: refused, naming the range in SI."""
    with pytest.raises(UsageError) as exc:
        units.check_parameter("k2", 1.5e11, "--set k2")
    assert str(exc.value) == ("--set k2: parameter k2 = 1.5e+11 is not plausible for a disc brake "
                              "(0 to 1e+10 in SI)" + ALLOW)


def test_a_mass_in_grams_is_refused_without_a_label():
    """m1 = 350 (grams typed as kg) is out of range; no label means no 'label: ' prefix."""
    with pytest.raises(UsageError) as exc:
        units.check_parameter("m1", 3500.0)
    assert str(exc.value) == ("parameter m1 = 3500 is not plausible for a disc brake "
                              "(0.001 to 1000 in SI)" + ALLOW)


def test_parameter_range_edges_are_plausible():
    """Guards against exclusive bounds refusing exactly 1 g, 1000 kg or mu = 1.5."""
    for name, value in (("m1", 1e-3), ("m1", 1e3), ("mu_c", 1.5), ("delta", 0.05),
                        ("delta", 10.0), ("k6", 1e10)):
        units.check_parameter(name, value)
    with pytest.raises(UsageError, match="parameter m1 = 0.0009"):
        units.check_parameter("m1", 9e-4)


def test_a_friction_coefficient_in_percent_gets_the_fraction_hint():
    """mu_c = 27 (percent) is refused with 'give mu_c as a fraction (0.27)'."""
    with pytest.raises(UsageError) as exc:
        units.check_parameter("mu_c", 27, "p.ssv")
    assert str(exc.value) == ("p.ssv: parameter mu_c = 27 is not plausible for a disc brake "
                              "(0 to 1.5 in SI): did you mean percent? give mu_c as a fraction "
                              "(0.27)" + ALLOW)
    with pytest.raises(UsageError) as exc:
        units.check_parameter("delta_mu", 15.0)
    assert "give delta_mu as a fraction (0.15)" in str(exc.value)


def test_no_percent_hint_when_the_fraction_is_implausible_too():
    """mu_c = 200 / 100 = 2 is still out of range: no percent suggestion; nor for a
    non-friction parameter (k2 / 100 would fit its range)."""
    with pytest.raises(UsageError) as exc:
        units.check_parameter("mu_c", 200)
    assert "did you mean" not in str(exc.value)
    with pytest.raises(UsageError) as exc:
        units.check_parameter("k2", 2e10)
    assert "did you mean" not in str(exc.value)


@pytest.mark.parametrize("name, value", [
    ("k9", 1e30), ("mu_c", True), ("k2", "1e30"), ("k2", 0.0), ("k2", -1e30), ("m1", -5.0),
    ("m1", math.nan), ("max_step", 5.0), ("m1", 0),
])
def test_check_parameter_leaves_other_refusals_to_physics_validation(name, value):
    """Unknown names, booleans, text, zero, negative and NaN are not a unit slip: no
    UsageError here (physics.Parameters.validated names those)."""
    units.check_parameter(name, value)


def test_an_integer_parameter_value_is_held_to_the_table():
    """Guards against only floats being checked: k2 = 10**11 (int) is refused."""
    with pytest.raises(UsageError, match="parameter k2 = 1e\\+11"):
        units.check_parameter("k2", 10 ** 11)
    with pytest.raises(UsageError, match="parameter k2 = inf"):
        units.check_parameter("k2", math.inf)


# --------------------------------------------------------------------------- CSV headers

@pytest.mark.parametrize("header, parsed", [
    ("brake_pressure[MPa]", ("brake_pressure", "MPa")), ("disc_speed[rpm]", ("disc_speed", "rpm")),
    (" speed [ km/h ] ", ("speed", "km/h")), ("time", ("time", None)), ("x[]", ("x", None)),
    ("_a.b1", ("_a.b1", None)), ("mu[%]", ("mu", "%")),
])
def test_split_header_separates_the_name_and_the_bracketed_unit(header, parsed):
    """Guards against a unit left on the name, or whitespace kept in name or unit."""
    assert units.split_header(header) == parsed


@pytest.mark.parametrize("header", ["1time", "p[MPa", "p MPa", "", "p[MPa]x"])
def test_split_header_refuses_a_malformed_column_name(header):
    """Guards against a header like 'p[MPa' being read as a column named 'p[MPa'."""
    with pytest.raises(UsageError) as exc:
        units.split_header(header)
    assert str(exc.value) == f"bad CSV column name {header!r}: use NAME or NAME[unit]"


def test_column_factor_converts_known_columns_and_keeps_bare_ones_si():
    """Guards against a unit ignored (factor 1) or applied to a bare column."""
    assert units.column_factor("brake_pressure", "MPa") == 1e6
    assert units.column_factor("brake_pressure", "bar") == 1e5
    assert units.column_factor("disc_speed", "rpm") == pytest.approx(TWO_PI_OVER_60, rel=1e-15)
    assert units.column_factor("speed", "km/h") == pytest.approx(1 / 3.6, rel=1e-15)
    assert units.column_factor("brake_pressure", None) == 1.0
    assert units.column_factor("brake_pressure", "") == 1.0
    assert units.column_factor("comment", None) == 1.0
    assert units.column_factor("comment", "") == 1.0


def test_column_factor_refuses_a_unit_on_an_unknown_column():
    """A unit the project cannot convert must not be dropped silently."""
    with pytest.raises(UsageError) as exc:
        units.column_factor("temperature", "degC")
    assert str(exc.value) == "column temperature[degC]: the project knows no unit for 'temperature'"
    with pytest.raises(UsageError, match="unknown pressure unit 'psi'"):
        units.column_factor("pressure", "psi")


def test_header_with_unit_writes_name_and_bracketed_unit():
    """Guards against the header written without its unit (read back as SI)."""
    assert units.header_with_unit("brake_pressure", "MPa") == "brake_pressure[MPa]"
    assert units.header_with_unit("time", None) == "time"
    assert units.header_with_unit("time", "") == "time"


def test_check_plausible_names_the_column_peak_and_the_slip():
    """A column declared [MPa] holding Pa values: the peak is named with 'did you mean Pa?'."""
    with pytest.raises(UsageError) as exc:
        units.check_plausible("brake_pressure", [0.0, 1.5e12, 1e12], "MPa", "in.csv")
    assert str(exc.value) == (
        "in.csv: column brake_pressure[MPa]: 1500000 MPa is not plausible for a brake line "
        "pressure (0 to 25 MPa): did you mean Pa? (1500000 Pa = 1.5 MPa); write the unit in the "
        "header (brake_pressure[unit]) or convert the column" + ALLOW)


def test_check_plausible_finds_a_negative_minimum_that_is_not_the_peak():
    """The minimum is checked as well as the largest magnitude: -0.1 MPa among 5 MPa."""
    with pytest.raises(UsageError) as exc:
        units.check_plausible("pressure", [5e6, -1e5, 2e6], "MPa")
    assert str(exc.value) == ("column pressure[MPa]: -0.1 MPa must be >= 0 MPa (a brake line "
                              "pressure)")


def test_check_plausible_takes_the_peak_by_magnitude():
    """Speeds: -400 rad/s has the largest magnitude though it is the minimum too; here the
    peak is negative and the maximum 10 rad/s is fine."""
    with pytest.raises(UsageError, match=r"^column disc_speed: -400 rad/s is not plausible"):
        units.check_plausible("disc_speed", [10.0, -400.0, 5.0], None)
    units.check_plausible("disc_speed", [10.0, -300.0, 5.0], None)


def test_check_plausible_passes_plausible_columns_and_skips_others():
    """Guards against refusing a good column, an unknown or unchecked one, or an empty one."""
    units.check_plausible("brake_pressure", [0.0, 2e6, 1.5e6], "MPa")
    units.check_plausible("time", [0.0, 1e9], "s")
    units.check_plausible("comment", [1e30], None)
    units.check_plausible("brake_pressure", [], "MPa")
    units.check_plausible("brake_pressure", np.array([]), None)
    with units.implausible_allowed():
        units.check_plausible("brake_pressure", [1e30], None)


def test_a_pressure_column_of_megapascal_written_without_a_unit_is_refused():
    """1.5 and 2 in a bare pressure column are 2 Pa: far below any brake pressure."""
    with pytest.raises(UsageError) as exc:
        units.check_plausible("brake_pressure", [0.0, 1.5, 2.0, 0.5], None, "p.csv")
    assert str(exc.value) == ("p.csv: column brake_pressure peaks at 2 Pa: implausibly small for a "
                              "brake pressure; if the values are MPa, write the header "
                              "brake_pressure[MPa]" + ALLOW)


def test_the_small_pressure_floor_applies_to_pa_only():
    """An explicit [Pa] column is held to the floor too; [kPa], all zeros and 1 kPa pass."""
    with pytest.raises(UsageError, match="column pressure\\[Pa\\] peaks at 999 Pa"):
        units.check_plausible("pressure", [999.0], "Pa")
    units.check_plausible("pressure", [999.0], "kPa")
    units.check_plausible("pressure", [0.0, 0.0], None)
    units.check_plausible("pressure", [1000.0], None)


# --------------------------------------------------------------------------- CSV files

def test_read_signal_csv_converts_unit_headers_to_si(tmp_path):
    """MPa, rpm and ms in the headers: the array is in Pa, rad/s and s, in `required` order."""
    path = _csv(tmp_path, "time[ms],disc_speed[rpm],brake_pressure[MPa]\n"
                          "0,60,0.5\n500,30,1.5\n1000,0,2\n")
    out = units.read_signal_csv(path, ["brake_pressure", "time", "disc_speed"])
    assert out.dtype.names == ("brake_pressure", "time", "disc_speed")
    np.testing.assert_allclose(out["time"], [0.0, 0.5, 1.0], rtol=1e-15)
    np.testing.assert_allclose(out["disc_speed"], [2 * math.pi, math.pi, 0.0], rtol=1e-15)
    np.testing.assert_allclose(out["brake_pressure"], [5e5, 1.5e6, 2e6], rtol=1e-15)


def test_read_signal_csv_refuses_a_decreasing_time(tmp_path):
    """Guards against a time column running backwards being integrated."""
    path = _csv(tmp_path, "time,brake_pressure[bar]\n0,10\n1,20\n0.5,30\n")
    with pytest.raises(UsageError) as exc:
        units.read_signal_csv(path, ["time", "brake_pressure"])
    assert str(exc.value) == f"{path}: time must not decrease"
    ok = units.read_signal_csv(_csv(tmp_path, "time,brake_pressure[bar]\n0,10\n0,20\n1,30\n",
                                    "ok.csv"), ["time", "brake_pressure"])
    np.testing.assert_allclose(ok["brake_pressure"], [1e6, 2e6, 3e6], rtol=1e-15)


def test_read_signal_csv_without_time_is_fine(tmp_path):
    """A table without a time column is not checked for a time order."""
    out = units.read_signal_csv(_csv(tmp_path, "speed[km/h]\n36\n18\n"), ["speed"])
    np.testing.assert_allclose(out["speed"], [10.0, 5.0], rtol=1e-15)


def test_read_columns_returns_si_columns_units_headers_and_line_numbers(tmp_path):
    """Comments and blank lines are skipped but line numbers are those of the file."""
    path = _csv(tmp_path, "# a comment\nbrake_pressure[MPa], speed[km/h] ,mu\n\n1,36,0.3\n"
                          "# another\n2,72,0.4\n")
    t = units.read_columns(path, [("brake_pressure",), ("speed",)], optional=["mu", "rpm"])
    assert t.path == path and len(t) == 2
    assert t.has("mu") and not t.has("rpm")
    np.testing.assert_allclose(t.columns["brake_pressure"], [1e6, 2e6], rtol=1e-15)
    np.testing.assert_allclose(t.columns["speed"], [10.0, 20.0], rtol=1e-15)
    np.testing.assert_allclose(t.columns["mu"], [0.3, 0.4], rtol=1e-15)
    assert t.units == {"brake_pressure": "MPa", "speed": "km/h", "mu": None}
    assert t.headers == {"brake_pressure": "brake_pressure[MPa]", "speed": "speed[km/h]", "mu": "mu"}
    assert t.lines.tolist() == [4, 6]


def test_read_columns_reads_excel_semicolons_decimal_commas_and_a_bom(tmp_path):
    """Excel 'CSV UTF-8' in a German locale: BOM, ';' and '1,5' must read as 1.5 MPa."""
    path = _csv(tmp_path, "\ufeffbrake_pressure[MPa];disc_speed[rpm]\n1,5;60\n2,25;30\n",
                encoding="utf-8")
    t = units.read_columns(path, [("brake_pressure",), ("disc_speed",)])
    np.testing.assert_allclose(t.columns["brake_pressure"], [1.5e6, 2.25e6], rtol=1e-15)
    np.testing.assert_allclose(t.columns["disc_speed"], [2 * math.pi, math.pi], rtol=1e-15)


def test_read_columns_reads_tabs_and_keeps_commas_as_thousands_free_numbers(tmp_path):
    """Tab separated: a decimal comma is read; a cell with both '.' and ',' is not rewritten."""
    path = _csv(tmp_path, "pressure[bar]\tforce\n10,5\t100\n20\t200\n")
    t = units.read_columns(path, [("pressure",), ("force",)])
    np.testing.assert_allclose(t.columns["pressure"], [1.05e6, 2e6], rtol=1e-15)
    bad = _csv(tmp_path, "pressure[bar];force\n1.000,5;100\n2;200\n", "bad.csv")
    with pytest.raises(UsageError, match="line 2: column pressure\\[bar\\] is not a number"):
        units.read_columns(bad, [("pressure",), ("force",)])


def test_a_comma_file_does_not_take_commas_as_decimals(tmp_path):
    """With ',' as the separator, '1,5' is two cells, never 1.5."""
    path = _csv(tmp_path, "time,force\n0,1\n1,5\n")
    t = units.read_columns(path, [("time",), ("force",)])
    np.testing.assert_allclose(t.columns["force"], [1.0, 5.0])


def test_the_dialect_is_sniffed_past_leading_comments(tmp_path):
    """A comment line full of commas must not make a ';' file be read as ','."""
    path = _csv(tmp_path, "# a, b, c, d, e, f, g\n# h, i, j, k\nforce;time\n1;0\n2;1\n")
    t = units.read_columns(path, [("force",), ("time",)])
    np.testing.assert_allclose(t.columns["force"], [1.0, 2.0])


def test_dialect_falls_back_to_commas_when_it_cannot_tell():
    """A single column (no separator to sniff) is read as the tool writes: ','."""
    assert units._dialect("force\n1\n2\n").delimiter == ","
    assert units._dialect("a;b\n1;2\n").delimiter == ";"
    assert units._dialect("a\tb\n1\t2\n").delimiter == "\t"


def test_bare_units_and_aliases(tmp_path):
    """A bare 'rpm' column is in rpm (bare_units); disc_speed aliased to rpm keeps its own SI
    meaning (rad/s), and its declared unit in the header still converts."""
    t = units.read_columns(_csv(tmp_path, "rpm\n60\n"), [("rpm",)], bare_units={"rpm": "rpm"})
    assert t.columns["rpm"][0] == pytest.approx(2 * math.pi, rel=1e-15) and t.units["rpm"] == "rpm"
    t = units.read_columns(_csv(tmp_path, "disc_speed\n60\n", "a.csv"), [("rpm",)],
                           bare_units={"rpm": "rpm"}, aliases={"disc_speed": "rpm"})
    assert t.columns["rpm"][0] == 60.0 and t.units["rpm"] is None
    t = units.read_columns(_csv(tmp_path, "disc_speed[rpm]\n30\n", "b.csv"), [("rpm",)],
                           bare_units={"rpm": "rpm"}, aliases={"disc_speed": "rpm"})
    assert t.columns["rpm"][0] == pytest.approx(math.pi, rel=1e-15)
    assert t.headers == {"rpm": "disc_speed[rpm]"}


def test_alternative_required_columns(tmp_path):
    """One of ('speed', 'rpm') is enough; both at once are refused; neither is missing."""
    t = units.read_columns(_csv(tmp_path, "pressure,rpm\n1e6,3\n"), [("pressure",), ("speed", "rpm")])
    assert list(t.columns) == ["pressure", "rpm"]
    with pytest.raises(UsageError) as exc:
        units.read_columns(_csv(tmp_path, "pressure,speed,rpm\n1e6,3,3\n", "b.csv"),
                           [("pressure",), ("speed", "rpm")])
    assert str(exc.value) == f"{tmp_path / 'b.csv'}: give one of the columns speed or rpm, not both"
    with pytest.raises(UsageError) as exc:
        units.read_columns(_csv(tmp_path, "pressure,force\n1e6,3\n", "c.csv"),
                           [("pressure",), ("speed", "rpm")])
    assert str(exc.value) == (f"{tmp_path / 'c.csv'}: missing column speed or rpm (need pressure "
                              "and speed or rpm; found pressure, force)")


def test_blank_and_boolean_cells(tmp_path):
    """Blank cells of blank_ok columns are NaN; yes/no/true/false/on/off/1/0 of boolean ones 1/0."""
    path = _csv(tmp_path, "time,frequency,stick\n0,,yes\n1,2,No\n2,3,TRUE\n3,4,0\n4,5,off\n5,6,1.0\n")
    t = units.read_columns(path, [("time",), ("frequency",), ("stick",)], blank_ok=["frequency"],
                           boolean=["stick"])
    f = t.columns["frequency"]
    assert math.isnan(f[0]) and f[1:].tolist() == [2, 3, 4, 5, 6]
    assert t.columns["stick"].tolist() == [1.0, 0.0, 1.0, 0.0, 0.0, 1.0]


def test_a_blank_cell_is_refused_where_it_is_not_allowed(tmp_path):
    """Guards against an empty cell read as 0 N; a short row counts as a blank cell."""
    with pytest.raises(UsageError) as exc:
        units.read_columns(_csv(tmp_path, "time,force\n0,1\n1,\n"), [("time",), ("force",)])
    assert str(exc.value) == f"{tmp_path / 's.csv'}, line 3: column force is not a number ('')"
    t = units.read_columns(_csv(tmp_path, "time,frequency\n0,1\n1\n", "short.csv"),
                           [("time",), ("frequency",)], blank_ok=["frequency"])
    assert math.isnan(t.columns["frequency"][1])


@pytest.mark.parametrize("cell", ["maybe", "y", "n", "t", "f", "2", "0.5"])
def test_a_bad_boolean_cell_names_the_forms_a_boolean_takes(tmp_path, cell):
    """A yes/no column takes what a Boolean setting takes and nothing else: 'maybe', the
    abbreviations y/n/t/f and numbers other than 1 and 0 are refused, with the forms."""
    with pytest.raises(UsageError) as exc:
        units.read_columns(_csv(tmp_path, f"stick\nyes\n{cell}\n"), [("stick",)], boolean=["stick"])
    assert str(exc.value) == (f"{tmp_path / 's.csv'}, line 3: column stick is a yes/no column: "
                              f"give 1 or 0 (true/false, yes/no, on/off), got {cell!r}")


@pytest.mark.parametrize("cell", ["inf", "nan", "-inf"])
def test_a_non_finite_cell_is_refused(tmp_path, cell):
    """Guards against inf or nan entering a simulation from a CSV."""
    with pytest.raises(UsageError) as exc:
        units.read_columns(_csv(tmp_path, f"force[kN]\n1\n{cell}\n"), [("force",)])
    assert str(exc.value) == f"{tmp_path / 's.csv'}, line 3: column force[kN] is not finite ({cell})"


def test_unusable_files_are_refused(tmp_path):
    """Missing, non-UTF-8, empty, header-only, duplicated columns: each with its reason."""
    with pytest.raises(UsageError) as exc:
        units.read_columns(tmp_path / "none.csv", [("time",)])
    assert str(exc.value) == f"no input file {tmp_path / 'none.csv'}"
    with pytest.raises(UsageError) as exc:
        units.read_columns(_csv(tmp_path, "time\n\xb5\n", "l1.csv", "latin-1"), [("time",)])
    assert str(exc.value) == (f"{tmp_path / 'l1.csv'}: not a UTF-8 text file (invalid start byte "
                              "at byte 5): save it as CSV UTF-8")
    with pytest.raises(UsageError) as exc:
        units.read_columns(_csv(tmp_path, "# only a comment\n\n", "e.csv"), [("time",), ("force",)])
    assert str(exc.value) == f"{tmp_path / 'e.csv'}: empty file (need a header with the columns time and force)"
    with pytest.raises(UsageError) as exc:
        units.read_columns(_csv(tmp_path, "time\n", "h.csv"), [("time",)])
    assert str(exc.value) == f"{tmp_path / 'h.csv'}: no rows after the header"
    with pytest.raises(UsageError) as exc:
        units.read_columns(_csv(tmp_path, "time,force,time[ms]\n1,2,3\n", "d.csv"), [("time",)])
    assert str(exc.value) == f"{tmp_path / 'd.csv'}: column time is given twice"


def test_read_columns_holds_every_column_to_the_plausibility_table(tmp_path):
    """A bare brake_pressure column of MPa values is refused with the file named."""
    path = _csv(tmp_path, "time,brake_pressure\n0,1.5\n1,2\n")
    with pytest.raises(UsageError) as exc:
        units.read_columns(path, [("time",), ("brake_pressure",)])
    assert str(exc.value).startswith(f"{path}: column brake_pressure peaks at 2 Pa")
    path = _csv(tmp_path, "time,disc_speed[rpm]\n0,60\n1,4000\n", "r.csv")
    with pytest.raises(UsageError) as exc:
        units.read_columns(path, [("time",), ("disc_speed",)])
    assert str(exc.value).startswith(f"{path}: column disc_speed[rpm]: 4000 rpm is not plausible "
                                     "for a disc speed (-3000 to 3000 rpm)")


def test_a_bad_header_in_a_file_is_refused(tmp_path):
    """A header cell that is not NAME[unit] stops the read."""
    with pytest.raises(UsageError, match="bad CSV column name 'p\\[MPa'"):
        units.read_columns(_csv(tmp_path, "time,p[MPa\n0,1\n"), [("time",)])


# --------------------------------------------------------------------------- .ssv parameter sets

def _ssv(path: Path, body: str, head: str = "", root: str = "ssv:ParameterSet") -> Path:
    path.write_text(f'<?xml version="1.0"?>{head}<{root} xmlns:ssv="{SSV_NS}" version="1.0" '
                    f'name="x"><ssv:Parameters>{body}</ssv:Parameters></{root}>')
    return path


def _real(name: str, value: str, unit: str | None = None) -> str:
    u = f' unit="{unit}"' if unit is not None else ""
    return f'<ssv:Parameter name="{name}"><ssv:Real value="{value}"{u}/></ssv:Parameter>'


def test_unit_of_names_the_si_unit_of_parameters_and_settings():
    """Guards against a parameter's unit lost (None: refused as unknown) or a wrong one."""
    assert unit_of("k2") == "N/m" and unit_of("omega_s") == "rad/s" and unit_of("mu_c") == "1"
    assert unit_of("max_step") == "s"
    assert unit_of("start_at_equilibrium") == "1"
    assert unit_of("k9") is None and unit_of("brake_pressure") is None


def test_factor_converts_display_units_to_si():
    """rpm, g, N/mm, mm and cm2 are the FMU's display units: 1 rpm = 2 pi / 60 rad/s,
    1 g = 1e-3 kg, 1 N/mm = 1e3 N/m."""
    assert _factor("omega_s", "rpm") == pytest.approx(TWO_PI_OVER_60, rel=1e-15)
    assert _factor("m1", "g") == pytest.approx(1e-3, rel=1e-15)
    assert _factor("k2", "N/mm") == pytest.approx(1e3, rel=1e-15)
    assert _factor("R_E", "mm") == pytest.approx(1e-3, rel=1e-15)
    assert _factor("A_piston", "cm2") == pytest.approx(1e-4, rel=1e-15)
    assert _factor("max_step", "ms") == pytest.approx(1e-3, rel=1e-15)
    for unit in (None, "", "N/m"):
        assert _factor("k2", unit) == 1.0


def test_factor_refuses_other_units_listing_the_display_units():
    """Guards against a unit the FMU does not declare being ignored (kg read as lb)."""
    with pytest.raises(UsageError) as exc:
        _factor("m2", "lb")
    assert str(exc.value) == "parameter m2: unit 'lb' is not kg or one of its display units (g)"
    with pytest.raises(UsageError) as exc:
        _factor("c1", "kN.s/m")
    assert str(exc.value) == ("parameter c1: unit 'kN.s/m' is not N.s/m or one of its display "
                              "units (none)")
    with pytest.raises(UsageError) as exc:
        _factor("omega_s", "Hz")
    assert str(exc.value).endswith("is not rad/s or one of its display units (rpm)")


def test_write_then_read_round_trips_to_the_last_bit(tmp_path):
    """17 significant digits: 0.1 + 0.2, 1/3 and a subnormal-free tiny value come back
    bit-identical (a '%g' or 15-digit writer would change them)."""
    values = {"m2": 0.1 + 0.2, "k2": 1e6 / 3, "mu_c": 0.27090000000000003,
              "A_piston": 3.6e-4 * (1 + 2 ** -50), "max_step": 1e-4 / 3, "omega_s": 27.0}
    back = read_ssv(write_ssv(values, tmp_path / "b.ssv"))
    assert back == values
    assert all(back[k].hex() == v.hex() for k, v in values.items())


def test_write_ssv_writes_si_units_and_their_base_units(tmp_path):
    """The file says each value's SI unit, leaves '1' unitless and declares every unit used
    once, sorted, with its SI base-unit exponents (N/m = kg s-2)."""
    path = write_ssv({"k2": 8e5, "k3": 7e5, "mu_c": 0.3, "m2": 0.45}, tmp_path / "u.ssv",
                     name="my brake", description="lab 3")
    from xml.etree import ElementTree as ET
    root = ET.parse(path).getroot()
    assert root.tag == f"{{{SSV_NS}}}ParameterSet"
    assert root.get("version") == "1.0" and root.get("name") == "my brake"
    assert root.get("description") == "lab 3"
    reals = {p.get("name"): p.find(f"{{{SSV_NS}}}Real").attrib
             for p in root.iter(f"{{{SSV_NS}}}Parameter")}
    assert reals == {"k2": {"value": "800000.0", "unit": "N/m"},
                     "k3": {"value": "700000.0", "unit": "N/m"},
                     "mu_c": {"value": "0.3"}, "m2": {"value": "0.45", "unit": "kg"}}
    us = root.find(f"{{{SSV_NS}}}Units")
    declared = [(u.get("name"), u.find(f"{{{SSC_NS}}}BaseUnit").attrib) for u in us]
    assert declared == [("N/m", {"kg": "1", "s": "-2"}), ("kg", {"kg": "1"})]
    text = path.read_bytes()
    assert text.startswith(b"<?xml version='1.0' encoding='UTF-8'?>\n<ssv:ParameterSet")
    assert text.endswith(b"</ssv:ParameterSet>\n")
    assert b"\n  <ssv:Parameters>\n    <ssv:Parameter" in text  # indented, readable by people


def test_write_ssv_defaults_and_returns_the_path(tmp_path):
    """Default name DiscBrake7DOF, no description attribute, no Units element when only
    unitless values are written; the path returned is a Path to the file."""
    from xml.etree import ElementTree as ET
    path = write_ssv({"mu_c": 0.3, "delta": 1}, str(tmp_path / "d.ssv"))
    assert isinstance(path, Path) and path == tmp_path / "d.ssv"
    root = ET.parse(path).getroot()
    assert root.attrib == {"version": "1.0", "name": "DiscBrake7DOF"}
    assert root.find(f"{{{SSV_NS}}}Units") is None
    assert [p.find(f"{{{SSV_NS}}}Real").get("value") for p in root.iter(f"{{{SSV_NS}}}Parameter")] \
        == ["0.3", "1.0"]


def test_write_ssv_refuses_an_unknown_parameter(tmp_path):
    """Guards against a typo'd name written into a set that no FMU reads."""
    with pytest.raises(UsageError) as exc:
        write_ssv({"m2": 0.4, "k9": 1.0}, tmp_path / "x.ssv")
    assert str(exc.value) == "unknown parameter 'k9'"


def test_read_ssv_converts_display_units_to_si(tmp_path):
    """omega_s 300 rpm -> 300 * 2 pi / 60 rad/s, m1 400 g -> 0.4 kg, k2 800 N/mm -> 8e5 N/m."""
    path = _ssv(tmp_path / "u.ssv", _real("omega_s", "300", "rpm") + _real("m1", "400", "g")
                + _real(" k2 ", "800", "N/mm") + _real("mu_c", "0.3", ""))
    v = read_ssv(path)
    assert v["omega_s"] == pytest.approx(300 * TWO_PI_OVER_60, rel=1e-15)
    assert v["m1"] == pytest.approx(0.4, rel=1e-15) and v["k2"] == pytest.approx(8e5, rel=1e-15)
    assert v["mu_c"] == 0.3 and list(v) == ["omega_s", "m1", "k2", "mu_c"]


@pytest.mark.parametrize("text, expected", [("true", True), (" True ", True), ("1", True),
                                            ("false", False), ("0", False), ("yes", True)])
def test_read_ssv_reads_the_boolean_setting(tmp_path, text, expected):
    """start_at_equilibrium is an ssv:Boolean: true/1/yes (any case, padded) is True,
    false/0/no False (harness.brake.parse_setting)."""
    path = _ssv(tmp_path / "b.ssv", '<ssv:Parameter name="start_at_equilibrium"><ssv:Boolean '
                                    f'value="{text}"/></ssv:Parameter>')
    assert read_ssv(path) == {"start_at_equilibrium": expected}


@pytest.mark.parametrize("text", ["2", "0.5", "maybe", ""])
def test_read_ssv_refuses_a_boolean_that_is_neither(tmp_path, text):
    """Anything else is refused naming the file and the setting (it was read as false)."""
    path = _ssv(tmp_path / "b.ssv", '<ssv:Parameter name="start_at_equilibrium"><ssv:Boolean '
                                    f'value="{text}"/></ssv:Parameter>')
    with pytest.raises(UsageError, match=f"{path}: parameter: start_at_equilibrium is a Boolean"):
        read_ssv(path)


def test_a_boolean_is_not_accepted_for_a_real_parameter(tmp_path):
    """A Boolean element for m2 (or no value element at all) is refused, not read as 0/1."""
    path = _ssv(tmp_path / "b.ssv", '<ssv:Parameter name="m2"><ssv:Boolean value="true"/>'
                                    '</ssv:Parameter>')
    with pytest.raises(UsageError) as exc:
        read_ssv(path)
    assert str(exc.value) == f"{path}: parameter m2 is a number, not a Boolean: give it as ssv:Real"
    path = _ssv(tmp_path / "n.ssv", '<ssv:Parameter name="start_at_equilibrium"/>')
    with pytest.raises(UsageError, match="parameter start_at_equilibrium has no ssv:Real value"):
        read_ssv(path)


def test_read_ssv_refusals_name_the_file_and_the_parameter(tmp_path):
    """Each unusable entry is refused with its exact reason."""
    cases = [
        (_real("k9", "1"), "unknown parameter 'k9' (the FMU's parameters: m1, m2, mc, md, k1, k2, "
                           "k3, k4, k5, k6, c1, c2, c3, c4, c5, c6, mu_c, delta_mu, omega_s, delta, "
                           "R_E, A_piston, max_step, start_at_equilibrium)"),
        ('<ssv:Parameter><ssv:Real value="1"/></ssv:Parameter>', "unknown parameter '' (the FMU's "
         "parameters: m1, m2, mc, md, k1, k2, k3, k4, k5, k6, c1, c2, c3, c4, c5, c6, mu_c, "
         "delta_mu, omega_s, delta, R_E, A_piston, max_step, start_at_equilibrium)"),
        (_real("m2", "1") + _real("m2", "2"), "parameter m2 is given twice"),
        (_real("m2", "x"), "parameter m2: value 'x' is not a number"),
        ('<ssv:Parameter name="m2"><ssv:Real/></ssv:Parameter>',
         "parameter m2: value None is not a number"),
        (_real("m2", "inf"), "parameter m2: value must be finite"),
        (_real("m2", "nan"), "parameter m2: value must be finite"),
        ("", "the parameter set is empty"),
        (_real("m2", "-1"), "parameter m2 must be > 0, got -1.0 (no value of this set was applied)"),
        # its upper bound is the whole brake's RK4 limit: judged where the brake is resolved
        (_real("max_step", "9e-8"), "parameter max_step must be at least 1e-07 s"),
    ]
    for k, (body, message) in enumerate(cases):
        path = _ssv(tmp_path / f"bad{k}.ssv", body)
        with pytest.raises(UsageError) as exc:
            read_ssv(path)
        assert str(exc.value) == f"{path}: {message}", body


def test_max_step_edges_are_accepted(tmp_path):
    """Guards against exclusive bounds refusing 1e-7 s or 9.7e-4 s; 1 ms given in ms counts."""
    for k, (value, unit) in enumerate((("1e-7", None), ("9.7e-4", None), ("0.5", "ms"))):
        path = _ssv(tmp_path / f"m{k}.ssv", _real("max_step", value, unit))
        assert read_ssv(path)["max_step"] == pytest.approx(float(value) * (1e-3 if unit else 1))


def test_read_ssv_refuses_a_missing_file_and_non_xml(tmp_path):
    """Guards against a traceback (FileNotFoundError, ParseError) instead of a usage error."""
    with pytest.raises(UsageError) as exc:
        read_ssv(tmp_path / "none.ssv")
    assert str(exc.value) == f"--parameters {tmp_path / 'none.ssv'}: no such file"
    bad = tmp_path / "bad.ssv"
    bad.write_text("<ssv:ParameterSet")
    with pytest.raises(UsageError, match=r"bad.ssv: not well-formed XML \(unclosed token"):
        read_ssv(bad)


def test_read_ssv_refuses_another_root_element(tmp_path):
    """An SSD or a ParameterSet without the SSP namespace is not a parameter set."""
    path = tmp_path / "r.ssv"
    path.write_text('<ParameterSet version="1.0"><Parameters/></ParameterSet>')
    with pytest.raises(UsageError) as exc:
        read_ssv(path)
    assert str(exc.value) == f"{path}: not an SSP 1.0 ParameterSet (root element 'ParameterSet')"


def test_doctype_and_entities_are_refused_before_parsing(tmp_path):
    """Nothing is resolved or fetched: a DOCTYPE (any case) or an ENTITY anywhere is refused."""
    secret = tmp_path / "secret.txt"
    secret.write_text("0.5")
    msg = ("DOCTYPE/ENTITY declarations are not accepted in a parameter set (nothing is "
           "resolved or fetched)")
    for k, head in enumerate([f'<!DOCTYPE x [<!ENTITY e SYSTEM "file://{secret}">]>',
                              "<!doctype x>"]):
        path = _ssv(tmp_path / f"x{k}.ssv", _real("m2", "0.4"), head)
        with pytest.raises(UsageError) as exc:
            read_ssv(path)
        assert str(exc.value) == f"{path}: {msg}"
    path = tmp_path / "late.ssv"
    path.write_text(f'<!-- {"x" * 5000} --><!ENTITY e "1">')
    with pytest.raises(UsageError, match="DOCTYPE/ENTITY"):
        read_ssv(path)


# --------------------------------------------------------------------------- written against survivors

def test_factor_lists_every_display_unit_separated_by_commas():
    """R_E's display units are mm and um: both named, comma separated, in the refusal."""
    with pytest.raises(UsageError) as exc:
        _factor("R_E", "in")
    assert str(exc.value) == "parameter R_E: unit 'in' is not m or one of its display units (mm, um)"


def test_a_boolean_setting_without_a_value_is_refused(tmp_path):
    """An ssv:Boolean with no value attribute is refused (exit 2), not a traceback (exit 3) and
    not silently false."""
    path = _ssv(tmp_path / "b.ssv", '<ssv:Parameter name="start_at_equilibrium"><ssv:Boolean/>'
                                    '</ssv:Parameter>')
    with pytest.raises(UsageError, match="start_at_equilibrium is a Boolean"):
        read_ssv(path)


def test_write_ssv_writes_units_with_the_ssc_prefix(tmp_path):
    """The Units elements are in the SSP common namespace under its usual prefix 'ssc' (not
    ns0 or another name), as SSP tools write and read them."""
    text = write_ssv({"k2": 8e5}, tmp_path / "s.ssv").read_bytes()
    assert f'xmlns:ssc="{SSC_NS}"'.encode() in text
    assert f'xmlns:ssv="{SSV_NS}"'.encode() in text
    assert b'<ssc:Unit name="N/m">' in text and b'<ssc:BaseUnit kg="1" s="-2" />' in text


def test_the_percent_hint_edges_follow_the_friction_range():
    """mu_c = 150 (percent) is 1.5, the top of the range: hinted; 151 -> 1.51 is not."""
    with pytest.raises(UsageError) as exc:
        units.check_parameter("mu_c", 150)
    assert str(exc.value).endswith(": did you mean percent? give mu_c as a fraction (1.5)" + ALLOW)
    with pytest.raises(UsageError) as exc:
        units.check_parameter("mu_c", 151)
    assert str(exc.value) == ("parameter mu_c = 151 is not plausible for a disc brake (0 to 1.5 in "
                              "SI)" + ALLOW)


def test_check_plausible_names_the_largest_magnitude_when_both_ends_are_implausible():
    """disc_speed[rpm] from -5000 to 4000: the message names the peak, -5000 rpm."""
    values = [4000 * TWO_PI_OVER_60, 0.0, -5000 * TWO_PI_OVER_60]
    with pytest.raises(UsageError) as exc:
        units.check_plausible("disc_speed", values, "rpm")
    assert str(exc.value).startswith("column disc_speed[rpm]: -5000 rpm is not plausible")


def test_a_bare_pressure_column_peaking_below_one_pa_is_refused():
    """0.25 and 0.5 (MPa written without a unit) peak at 0.5 Pa: refused as well."""
    with pytest.raises(UsageError, match="^column brake_pressure peaks at 0.5 Pa: implausibly"):
        units.check_plausible("brake_pressure", [0.0, 0.25, 0.5], None)


def test_check_value_without_a_hint_adds_no_separator():
    """No hint given: the message has no '; ' part."""
    with pytest.raises(UsageError) as exc:
        units.check_value("force", 6e4, "N", "--force")
    assert str(exc.value) == ("--force: 60000 N is not plausible for a clamp force on one lining "
                              "(0 to 50000 N)" + ALLOW)


def test_a_quoted_comma_in_a_comma_file_is_not_a_decimal_comma(tmp_path):
    """In a ',' file a quoted "1,5" is refused, not read as 1.5 (it may be 1,500)."""
    path = _csv(tmp_path, 'time,force\n0,"1,5"\n1,2\n')
    with pytest.raises(UsageError) as exc:
        units.read_columns(path, [("time",), ("force",)])
    assert str(exc.value) == f"{path}, line 2: column force is not a number ('1,5')"


def test_a_cell_with_a_point_and_a_comma_is_named_as_written(tmp_path):
    """'1.000,5' in a ';' file is refused and quoted unchanged (not rewritten to 1.000.5)."""
    path = _csv(tmp_path, "pressure[bar];force\n1.000,5;100\n2;200\n")
    with pytest.raises(UsageError) as exc:
        units.read_columns(path, [("pressure",), ("force",)])
    assert str(exc.value) == f"{path}, line 2: column pressure[bar] is not a number ('1.000,5')"


def test_indented_comments_are_comments(tmp_path):
    """'  # ...' lines before the header are skipped, and their commas do not make a ';'
    file be read as ','."""
    path = _csv(tmp_path, "  # a, b, c, d, e\n  # f, g, h, i\nforce;time\n1;0\n2;1\n")
    t = units.read_columns(path, [("force",), ("time",)])
    np.testing.assert_allclose(t.columns["force"], [1.0, 2.0])
    assert t.lines.tolist() == [4, 5]


# --------------------------------------------------------------------------- rough edges seen by the mutation work

def test_a_late_doctype_is_refused_too(tmp_path):
    """A DOCTYPE after 4 KiB of comments in the prolog is still a DOCTYPE (it was only looked
    for in the first 4096 bytes)."""
    path = tmp_path / "late_doctype.ssv"
    path.write_text(f'<?xml version="1.0"?><!-- {"x" * 5000} --><!DOCTYPE x>'
                    '<ssv:ParameterSet xmlns:ssv="http://ssp-standard.org/SSP1/SystemStructureParameterValues"'
                    ' version="1.0" name="p"><ssv:Parameters/></ssv:ParameterSet>')
    with pytest.raises(UsageError, match="DOCTYPE/ENTITY"):
        read_ssv(path)


@pytest.mark.parametrize("values", [[math.nan, 2e6], [2e6, math.nan]], ids=["first", "later"])
def test_blank_cells_are_not_judged_wherever_they_stand(values):
    """A blank (NaN) cell of a column that may be blank is skipped by the plausibility check
    whether it is the first cell or a later one (the first was reported as 'nan ... is not
    plausible', a later one skipped); the other values [SI] are still judged."""
    units.check_plausible("pressure", values, "MPa")
    with pytest.raises(UsageError, match="1500000 MPa"):
        units.check_plausible("pressure", [math.nan, 1.5e12], "MPa")  # [Pa]: 1500000 MPa typed
    units.check_plausible("pressure", [math.nan, math.nan], "MPa")  # nothing to judge
