"""Tests aimed at one-line slips of the core that the rest of the suite let through (issue 13).

Each test names the slip it is meant to catch; each was tried (the line edited in a copy of
the core, the test run and seen to fail, the line restored). docs/mutation.md lists what
mutmut still finds.
"""
from __future__ import annotations

import math

import numpy as np
import pytest

from discbrake7dof import physics, stepper
from discbrake7dof import stability as live
from discbrake7dof.physics import DEFAULT, RPM
from harness.analysis import linear
from harness.analysis import scipy_reference as reference
from harness.analysis import boundary

pytestmark = pytest.mark.core

ASYM = DEFAULT.with_values(m1=0.30, m2=0.42, mu_c=0.31, delta_mu=0.18, omega_s=200 * RPM, delta=1.4)


# --------------------------------------------------------------------------- substeps

def substeps_of(dt, max_step, p=DEFAULT):
    """Substeps the integrator takes for one communication step dt (no events: F = 0)."""
    integ = stepper.StickSlipIntegrator(p, max_step=max_step)
    integ.set_initial([0.0] * 14)
    integ.advance(dt, 0.0, 50 * RPM)
    assert integ.n_events == 0
    return integ.n_substeps


@pytest.mark.parametrize("dt, max_step, n", [
    (2.5e-4, 1e-4, 3),      # not a multiple: 3 substeps of 8.3e-5 s, not 2 of 1.25e-4 s
    (1.5e-4, 1e-4, 2),
    (1.0001e-4, 1e-4, 2),
    (9.99e-4, 1e-4, 10),
    (3.3e-3, 4e-4, 9),
    (5e-5, 1e-4, 1),        # shorter than max_step: one substep
])
def test_substeps_never_exceed_max_step(dt, max_step, n):
    """Slip: substep count int() instead of ceil() (substeps longer than max_step)."""
    got = substeps_of(dt, max_step)
    assert got == n
    assert dt / got <= max_step


@pytest.mark.parametrize("dt, n", [
    (1e-3, 10), (1e-4, 1), (2e-4, 2),
    ((0.3 + 1e-3) - 0.3, 10),   # a host's dt: a difference of time points, a few ulp off
    ((7.0 + 2e-4) - 7.0, 2),
])
def test_a_multiple_of_max_step_gets_no_extra_substep(dt, n):
    """Slip: the 1e-9 guard of the ceil dropped or its sign flipped (an extra substep)."""
    assert abs(dt - n * 1e-4) < 1e-12 * n  # the premise: dt is n max_steps up to rounding
    assert substeps_of(dt, 1e-4) == n


# --------------------------------------------------------------------------- linear.spectrum

def top_eigenvalue(F, rpm, p):
    lam = np.linalg.eigvals(np.array(physics.jacobian(F, rpm * RPM, p)))
    return lam[np.argmax(lam.real)], lam


@pytest.mark.parametrize("p", [DEFAULT, ASYM], ids=["default", "asymmetric"])
@pytest.mark.parametrize("rpm", [25.0, 150.0])
def test_damping_ratio_sign_on_both_sides_of_the_boundary(p, rpm):
    """Slip: damping ratio sign flipped (+Re/|lambda|). Positive on the stable side, negative
    on the unstable side, and equal to -Re/|lambda| of the least-stable eigenvalue."""
    fc = boundary.critical_force(rpm, 2, p)
    for F, side in ((fc * (1 - 1e-4), +1), (fc * (1 + 1e-4), -1), (0.5 * fc, +1), (2.0 * fc, -1)):
        s = linear.spectrum(F, rpm, p)
        top, lam = top_eigenvalue(F, rpm, p)
        assert math.copysign(1.0, s.damping_ratio) == side, (F, s)
        assert s.damping_ratio == pytest.approx(-top.real / abs(top), rel=1e-6)
        assert s.growth_rate == pytest.approx(top.real, rel=1e-6, abs=1e-9 * abs(top))
        assert s.growth_rate == pytest.approx(linear.growth_rate(F, rpm, p), rel=1e-9, abs=1e-12)
        assert s.frequency == pytest.approx(abs(top.imag) / (2 * math.pi), rel=1e-9)
        assert s.n_unstable == int(np.sum(lam.real > 1e-9))
        assert (s.n_unstable > 0) == (side < 0)
        assert (s.F, s.rpm) == (F, rpm)


def test_spectrum_of_a_well_damped_point():
    s = linear.spectrum(300.0, 250.0)
    top, _ = top_eigenvalue(300.0, 250.0, DEFAULT)
    assert s.n_unstable == 0 and s.growth_rate < 0 < s.damping_ratio < 1
    assert s.damping_ratio == pytest.approx(-top.real / abs(top), rel=1e-9)
    # the in-phase lining/caliper mode near 78 Hz is the least stable one
    assert 60.0 < s.frequency < 100.0


# --------------------------------------------------------------------------- live threshold

@pytest.mark.parametrize("rpm", [15.0, 83.0, 200.0])
def test_live_n_unstable_just_above_and_below_the_boundary(rpm):
    """Slip: live-stability zero threshold 1e-9 -> 1e-3 (0 instead of 2 just above F_crit)."""
    fc = boundary.critical_force(rpm, 2)
    for F, n in ((fc * (1 - 1e-4), 0), (fc * (1 + 1e-4), 2)):
        got = live.live_outputs(F, rpm * RPM)
        assert got[0] == n == linear.spectrum(F, rpm).n_unstable, (F, got)
        assert abs(got[1]) < 1e-3  # the case only means something this close to the boundary


# --------------------------------------------------------------------------- stick-slip

@pytest.mark.parametrize("p", [DEFAULT, ASYM], ids=["default", "asymmetric"])
@pytest.mark.parametrize("F, rpm", [(1500.0, 15.0), (800.0, -3.0)])
def test_stick_slip_from_rest_equals_the_scipy_reference(p, F, rpm):
    """From rest at low speed the linings catch up with the disc within 0.1 ms, stick, and
    break loose again when the springs exceed F mu_s: the stepper's stick/slip events (mode
    logic, event location, stick force) against the independent scipy reference."""
    ref = reference.solve(F, rpm, stop_time=0.06, output_interval=1e-3, p=p)
    integ = stepper.StickSlipIntegrator(p, max_step=1e-5)
    integ.set_initial([0.0] * 14)
    names = list(physics.COORDINATES) + ["v_" + q for q in physics.COORDINATES]
    Z = np.array([ref[q] for q in names]).T
    scale = np.abs(Z).max(axis=0)
    scale = np.where(scale > 0, scale, 1.0)
    stuck = [0, 0]
    for k in range(1, Z.shape[0]):
        integ.advance(1e-3, F, rpm * RPM)
        err = np.abs(np.array(integ.state()) - Z[k]) / scale
        assert err.max() < 1e-6, (k, names[int(err.argmax())], err.max())
        assert [m == stepper.STICK for m in integ.modes] == [bool(ref["stuck1"][k]), bool(ref["stuck2"][k])]
        for i in (0, 1):
            if integ.modes[i] == stepper.STICK:  # a stuck lining moves with the disc surface, exactly
                stuck[i] += 1
                assert integ.state()[7 + i] == rpm * RPM * p.R_E
        row = dict(zip(stepper.OUTPUT_NAMES, integ.outputs(F, rpm * RPM)))
        for name in ("Ff1", "Ff2", "a_y1", "a_y2", "a_yc"):
            assert row[name] == pytest.approx(ref[name][k], rel=1e-5, abs=1e-5 * F), (k, name)
    assert integ.n_events >= 2 and min(stuck) > 0  # both linings stuck at some point
