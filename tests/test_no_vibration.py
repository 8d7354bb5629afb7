"""No number where there is none: run and drag on a signal with no vibration to measure.

A run started at its equilibrium (start_at_equilibrium) holds round-off in a_y1, 1e-15 of
the accelerations friction gives a lining; its "dominant frequency" and "growth" are read
from that round-off. harness.analysis.metrics.no_vibration is the one test of it; run and
drag print "n/a" there, and drag.csv writes nan, its word for a missing value. A real
vibration, however small, keeps its numbers.
"""
from __future__ import annotations

import math

import numpy as np
import pytest

from discbrake7dof.physics import DEFAULT, static_mu

from harness.analysis import braking, metrics
from harness.cli import main
from harness.commands import drag as drag_cmd
from harness.commands.run import summary_line
from harness.paper import PAPER_CASES
from harness.presentation.stop_and_drag import write_drag_files
from harness.simulation.fmu import FMURunner

f0 = 77.4  # the in-phase y-mode [Hz]


def test_friction_acceleration_is_the_friction_force_over_the_lining_mass():
    a = metrics.friction_acceleration(1000.0, DEFAULT)
    assert a == pytest.approx(static_mu(DEFAULT) * 1000.0 / DEFAULT.m1)
    assert 1000.0 < a < 1300.0  # m/s2: the size of a_y1 at the start from rest (1078 at 800 N)
    assert metrics.friction_acceleration(500.0, DEFAULT) == pytest.approx(a / 2)
    assert metrics.friction_acceleration(0.0, DEFAULT) == 0.0


def test_round_off_is_no_vibration_and_a_small_real_one_is():
    t = np.arange(0.0, 1.0, 1e-4)
    scale = metrics.friction_acceleration(1000.0, DEFAULT)
    rng = np.random.default_rng(0)
    assert metrics.no_vibration(np.zeros_like(t), scale)
    assert metrics.no_vibration(4e-12 * rng.standard_normal(t.size), scale)  # round-off
    assert metrics.no_vibration(5.0 + 1e-12 * np.sin(2 * np.pi * f0 * t), scale)  # an offset is none
    # the smallest vibration the paper's runs from rest leave (0.0044 m/s2 after 3 s)
    assert not metrics.no_vibration(4e-3 * np.sin(2 * np.pi * f0 * t), scale)
    assert not metrics.no_vibration(np.array([np.nan, 1.0]), scale)  # not finite: not "none"


def _res(a, t, stuck_end=0.0):
    stuck = np.zeros_like(t)
    stuck[-1] = stuck_end
    return {"time": t, "a_y1": a, "stuck1": stuck}


def test_run_line_says_n_a_for_round_off_and_gives_numbers_for_a_vibration():
    case = PAPER_CASES[0]
    t = np.arange(0.0, case.stop_time + 5e-5, 1e-4)
    rng = np.random.default_rng(2)
    for a in (np.zeros_like(t), 5e-13 * rng.standard_normal(t.size)):
        line = summary_line(case, _res(a, t), p=DEFAULT)
        assert "f=   n/a" in line and "growth=     n/a" in line and "no vibration" in line
        assert "Hz" not in line and "1/s" not in line
    decaying = 10.0 * np.exp(-1.5 * t) * np.sin(2 * np.pi * f0 * t)
    line = summary_line(case, _res(decaying, t), p=DEFAULT)
    assert "n/a" not in line
    f = float(line.split("f=")[1].split("Hz")[0])
    g = float(line.split("growth=")[1].split("1/s")[0])
    assert f == pytest.approx(f0, abs=0.1) and g == pytest.approx(-1.5, abs=0.05)


def test_run_from_equilibrium_prints_no_frequency_or_growth(native_fmu, capsys):
    assert main(["run", "--fmu", str(native_fmu), "--set", "start_at_equilibrium=1"]) == 0
    lines = [ln for ln in capsys.readouterr().out.splitlines() if " F=" in ln]
    assert len(lines) == len(PAPER_CASES)
    for ln in lines:
        assert "no vibration to measure" in ln and "Hz" not in ln, ln


def test_drag_from_equilibrium_has_nan_not_zero_hz_in_its_csv(native_fmu, tmp_path):
    pressure = braking.STOP_PRESSURE
    with FMURunner(native_fmu) as runner:
        eq = braking.run_drag_sweep(runner, pressure=pressure, rpms=[25.0], duration=1.0,
                                    p=DEFAULT, settings={"start_at_equilibrium": 1.0})
        rest = braking.run_drag_sweep(runner, pressure=pressure, rpms=[150.0], duration=1.0,
                                      p=DEFAULT)
    (pt,) = drag_cmd.measured(eq).points
    assert math.isnan(pt.frequency) and math.isnan(pt.growth)
    assert pt.linear_growth > 0  # unstable: a run from rest would vibrate; this one has nothing yet
    write_drag_files(drag_cmd.measured(eq), tmp_path)
    header, row = (tmp_path / "drag.csv").read_text().splitlines()
    cells = dict(zip(header.split(","), row.split(",")))
    assert cells["frequency_Hz"] == "nan" and cells["envelope_growth_1_per_s"] == "nan"
    # a drag from rest vibrates: measured() leaves it as it is
    assert drag_cmd.measured(rest) is rest
    assert rest.points[0].frequency == pytest.approx(f0, abs=0.5)
