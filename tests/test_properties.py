"""Property-based tests (hypothesis) of the physics core over random valid brakes and states.

Random parameter sets (unequal linings, any Stribeck fit, delta from 0.5 to 2, stiffnesses
and dampers from a third to three times the paper's), operating points (either rotation
direction) and states. The properties:

* the stepper's output row is eq. 1 as the physics module evaluates it;
* the Jacobian equals central finite differences of physics.rhs;
* eq. 9 (physics.equilibrium) is a rest point of physics.rhs;
* swapping the two linings (m1 <-> m2, inner <-> outer, x mirrored) mirrors the motion,
  in physics.rhs and through the stepper, stick/slip events included;
* reverse rotation mirrors the tangential motion and leaves the stability unchanged;
* substeps are never longer than max_step, and there is no superfluous one;
* Parameters.validated() accepts exactly the documented bounds (finite; masses, R_E,
  A_piston, omega_s, delta > 0; stiffnesses, dampers, mu_c, delta_mu >= 0).

Runs are derandomized (the same examples every run: the `core` tier is what mutmut runs,
and a kill must not depend on luck), store no example database, and skip shrinking under
mutmut. Each property was checked against a one-line slip of the code it covers.
"""
from __future__ import annotations

import math
import os
from dataclasses import fields

import numpy as np
import pytest
from hypothesis import Phase, event, given, settings
from hypothesis import strategies as hs

from discbrake7dof import physics, stepper
from discbrake7dof import stability as live
from discbrake7dof.physics import DEFAULT, RPM, Parameters

pytestmark = pytest.mark.core

#: under mutmut (which sets MUTANT_UNDER_TEST) a failure only has to be found, not shrunk
PHASES = ((Phase.explicit, Phase.reuse, Phase.generate) if "MUTANT_UNDER_TEST" in os.environ
          else tuple(Phase))
FAST = settings(max_examples=40, deadline=None, derandomize=True, database=None, phases=PHASES)
SLOW = settings(max_examples=15, deadline=None, derandomize=True, database=None, phases=PHASES)


def factor(lo, hi):
    """A log-uniform factor in [lo, hi]."""
    return hs.floats(math.log(lo), math.log(hi)).map(math.exp)


@hs.composite
def brakes(draw):
    """A valid, physically plausible parameter set (never the symmetric default)."""
    d = DEFAULT
    v = {"m1": draw(hs.floats(0.15, 0.8)), "m2": draw(hs.floats(0.15, 0.8)),
         "mc": draw(hs.floats(2.0, 10.0)), "md": draw(hs.floats(3.0, 12.0))}
    for k in ("k1", "k2", "k3", "k4", "k5", "k6"):
        v[k] = getattr(d, k) * draw(factor(1 / 3, 3))
    for c in ("c1", "c2", "c3", "c4", "c5", "c6"):
        v[c] = getattr(d, c) * draw(hs.floats(0.0, 3.0))
    v["mu_c"] = draw(hs.floats(0.1, 0.5))
    v["delta_mu"] = draw(hs.floats(0.0, 0.3))
    v["omega_s"] = draw(hs.floats(50.0, 500.0)) * RPM
    v["delta"] = draw(hs.one_of(hs.just(1.0), hs.floats(0.5, 2.0)))
    v["R_E"] = draw(hs.floats(0.08, 0.15))
    return d.with_values(**v).validated()


forces = hs.floats(1.0, 3000.0)
speeds = hs.tuples(hs.floats(1.0, 400.0), hs.sampled_from([1.0, -1.0])).map(lambda t: t[0] * t[1] * RPM)


def integrator(p):
    return stepper.StickSlipIntegrator(p, max_step=min(1e-4, 0.5 * stepper.rk4_step_limit(p)))


@hs.composite
def sliding_states(draw, p, Omega):
    """14 states: small displacements, lining velocities around the disc surface speed."""
    small = hs.floats(-1e-4, 1e-4)
    z = [draw(small) for _ in range(7)] + [draw(hs.floats(-0.05, 0.05)) for _ in range(7)]
    V = Omega * p.R_E
    for i in (7, 8):  # slip of either sign, never zero (the linings slide)
        z[i] = V * (1.0 + draw(hs.floats(1e-3, 2.0)) * draw(hs.sampled_from([1.0, -1.0])))
    return z


def swap_linings(z):
    """Inner <-> outer lining: y1 <-> y2; x mirrored (x1, x2, xc, xd) -> (-x2, -x1, -xc, -xd)."""
    y1, y2, yc, x1, x2, xc, xd, u1, u2, uc, w1, w2, wc, wd = z
    return [y2, y1, yc, -x2, -x1, -xc, -xd, u2, u1, uc, -w2, -w1, -wc, -wd]


def reverse(z):
    """Reverse rotation: every tangential coordinate and velocity changes sign."""
    out = list(z)
    for i in (0, 1, 2, 7, 8, 9):
        out[i] = -out[i]
    return out


def swapped(p):
    return p.with_values(m1=p.m2, m2=p.m1)


# --------------------------------------------------------------------------- eq. 1

@FAST
@given(hs.data(), brakes(), forces, speeds)
def test_stepper_output_row_is_eq1(data, p, F, Omega):
    z = data.draw(sliding_states(p, Omega))
    integ = integrator(p)
    integ.set_initial(z)
    row = dict(zip(stepper.OUTPUT_NAMES, integ.outputs(F, Omega)))
    y1, y2, yc, x1, x2, xc, xd, u1, u2, uc, w1, w2, wc, wd = z
    Ff = [physics.friction_force(F, Omega, u, p) for u in (u1, u2)]
    acc = (*physics.y_accelerations(y1, y2, yc, u1, u2, uc, *Ff, p),
           *physics.x_accelerations(x1, x2, xc, xd, w1, w2, wc, wd, F, p))
    scale = F / min(p.m1, p.m2) + max(p.k1, p.k2, p.k3) * 1e-4 / min(p.m1, p.m2)
    for name, a in zip(("a_y1", "a_y2", "a_yc", "a_x1", "a_x2", "a_xc", "a_xd"), acc):
        assert row[name] == pytest.approx(a, rel=1e-11, abs=1e-12 * scale), name
    assert [row["Ff1"], row["Ff2"]] == pytest.approx(Ff, rel=1e-12, abs=1e-12 * F)
    assert [row["mu1"], row["mu2"]] == pytest.approx([abs(f) / F for f in Ff], rel=1e-12)
    assert [row[q] for q in physics.COORDINATES] == z[:7]
    assert [row["v_" + q] for q in physics.COORDINATES] == z[7:]


@FAST
@given(brakes(), forces, speeds)
def test_equilibrium_is_a_rest_point(p, F, Omega):
    z = physics.equilibrium(F, Omega, p)
    assert z[7:] == [0.0] * 7
    dz = physics.rhs(z, F, Omega, p)
    assert max(abs(v) for v in dz) <= 1e-10 * F / min(p.m1, p.m2)
    # the friction load shows in the direction of rotation, the clamp force in the linings
    assert math.copysign(1.0, z[0]) == math.copysign(1.0, Omega) == math.copysign(1.0, z[2])
    assert z[3] < 0 < z[4]


@FAST
@given(brakes(), forces, speeds)
def test_jacobian_equals_finite_differences(p, F, Omega):
    z0 = np.array(physics.equilibrium(F, Omega, p))
    A = np.array(physics.jacobian(F, Omega, p))
    J = np.empty((14, 14))
    for j in range(14):
        h = 1e-7 if j < 7 else 1e-5 * p.R_E * min(abs(Omega), p.omega_s)
        e = np.zeros(14)
        e[j] = h
        J[:, j] = (np.array(physics.rhs(z0 + e, F, Omega, p))
                   - np.array(physics.rhs(z0 - e, F, Omega, p))) / (2 * h)
    # compared block by block (stiffness and damping entries differ by orders of magnitude)
    for rows in (slice(0, 7), slice(7, 14)):
        for cols in (slice(0, 7), slice(7, 14)):
            block = np.abs(A[rows, cols]).max()
            assert np.all(np.abs(J[rows, cols] - A[rows, cols]) <= 1e-6 * block + 1e-9), (rows, cols)


# --------------------------------------------------------------------------- symmetries

@FAST
@given(hs.data(), brakes(), forces, speeds)
def test_swapping_the_linings_mirrors_eq1(data, p, F, Omega):
    z = data.draw(sliding_states(p, Omega))
    a = physics.rhs(z, F, Omega, p)
    b = physics.rhs(swap_linings(z), F, Omega, swapped(p))
    assert b == pytest.approx(swap_linings(a), rel=1e-12, abs=1e-12 * F / min(p.m1, p.m2))
    assert physics.equilibrium(F, Omega, swapped(p)) == pytest.approx(
        swap_linings(physics.equilibrium(F, Omega, p)), rel=1e-12, abs=1e-20)


@FAST
@given(hs.data(), brakes(), forces, speeds)
def test_reverse_rotation_mirrors_eq1_and_keeps_the_stability(data, p, F, Omega):
    z = data.draw(sliding_states(p, Omega))
    a = physics.rhs(z, F, Omega, p)
    b = physics.rhs(reverse(z), F, -Omega, p)
    assert b == pytest.approx(reverse(a), rel=1e-12, abs=1e-12 * F / min(p.m1, p.m2))
    assert physics.equilibrium(F, -Omega, p) == pytest.approx(reverse(physics.equilibrium(F, Omega, p)),
                                                               rel=1e-12, abs=1e-20)
    assert physics.jacobian(F, -Omega, p) == physics.jacobian(F, Omega, p)
    n, g, f = live.live_outputs(F, Omega, p)
    assert live.live_outputs(F, -Omega, p) == pytest.approx((n, g, f), rel=1e-9, abs=1e-9)


def run(p, z0, F, Omega, steps=6, dt=1e-3):
    integ = integrator(p)
    integ.set_initial(z0)
    trace = []
    for _ in range(steps):
        integ.advance(dt, F, Omega)
        trace.append(integ.state() + list(integ.outputs(F, Omega)[:7]))
    return np.array(trace), integ


def events_start(p, Omega, u1, u2):
    """At rest except the linings, launched at u * the disc surface speed: they cross it soon."""
    z = [0.0] * 14
    z[7], z[8] = Omega * p.R_E * u1, Omega * p.R_E * u2
    return z


@SLOW
@given(brakes(), forces, speeds, hs.floats(-1.0, 3.0), hs.floats(-1.0, 3.0))
def test_swapping_the_linings_mirrors_the_stepper(p, F, Omega, u1, u2):
    z0 = events_start(p, Omega, u1, u2)
    a, ia = run(p, z0, F, Omega)
    b, ib = run(swapped(p), swap_linings(z0), F, Omega)
    state_a = np.array([swap_linings(r[:14]) for r in a])
    acc_a = a[:, 14:][:, [1, 0, 2, 4, 3, 5, 6]] * [1, 1, 1, -1, -1, -1, -1]
    scale = np.abs(a).max(axis=0) + 1e-30
    assert np.all(np.abs(b[:, :14] - state_a) <= 1e-9 * scale[:14].reshape(2, 7).max(axis=1).repeat(7))
    assert np.all(np.abs(b[:, 14:] - acc_a) <= 1e-9 * scale[14:].max())
    assert ib.modes == ia.modes[::-1] and ib.n_events == ia.n_events
    event(f"stick/slip events: {ia.n_events > 0}")


@SLOW
@given(brakes(), forces, speeds, hs.floats(-1.0, 3.0), hs.floats(-1.0, 3.0))
def test_reverse_rotation_mirrors_the_stepper(p, F, Omega, u1, u2):
    z0 = events_start(p, Omega, u1, u2)
    a, ia = run(p, z0, F, Omega)
    b, ib = run(p, reverse(z0), F, -Omega)
    flip = np.array([-1, -1, -1, 1, 1, 1, 1] * 3)
    scale = np.abs(a).max(axis=0) + 1e-30
    assert np.all(np.abs(b - a * flip) <= 1e-9 * scale)
    assert [-m for m in ib.modes] == ia.modes and ib.n_events == ia.n_events
    event(f"stick/slip events: {ia.n_events > 0}")


def test_the_stepper_mirror_examples_have_events():
    """The premise of the two stepper properties: such starts do cross the disc speed."""
    p = DEFAULT.with_values(m2=0.5)
    _, integ = run(p, events_start(p, 20 * RPM, 2.5, -0.5), 1500.0, 20 * RPM)
    assert integ.n_events >= 2


# --------------------------------------------------------------------------- substeps

@FAST
@given(hs.floats(1e-6, 2e-4), hs.floats(1.0, 150.0))
def test_substeps_are_never_longer_than_max_step(max_step, ratio):
    dt = max_step * ratio
    integ = stepper.StickSlipIntegrator(DEFAULT, max_step=max_step)
    integ.advance(dt, 0.0, 10 * RPM)  # F = 0: no events, one count per substep
    n = integ.n_substeps
    assert dt / n <= max_step * (1 + 1e-9)
    assert n == 1 or dt / (n - 1) > max_step * (1 - 1e-9)  # none superfluous


# --------------------------------------------------------------------------- validation

STRICTLY_POSITIVE = {"m1", "m2", "mc", "md", "R_E", "A_piston", "omega_s", "delta"}
NON_NEGATIVE = {"k1", "k2", "k3", "k4", "k5", "k6", "c1", "c2", "c3", "c4", "c5", "c6",
                "mu_c", "delta_mu"}

candidate = hs.one_of(hs.sampled_from([0.0, -0.0, 5e-324, -5e-324, math.inf, -math.inf, math.nan]),
                      hs.floats(-10.0, 10.0), hs.floats(allow_nan=True, allow_infinity=True))


def test_every_parameter_has_a_documented_bound():
    assert STRICTLY_POSITIVE | NON_NEGATIVE == {f.name for f in fields(Parameters)}
    assert not STRICTLY_POSITIVE & NON_NEGATIVE


@settings(max_examples=200, deadline=None, derandomize=True, database=None, phases=PHASES)
@given(hs.dictionaries(hs.sampled_from(sorted(STRICTLY_POSITIVE | NON_NEGATIVE)), candidate, max_size=4))
def test_validated_accepts_exactly_the_documented_bounds(changes):
    p = DEFAULT.with_values(**changes)

    def ok(name, v):
        return math.isfinite(v) and (v > 0.0 if name in STRICTLY_POSITIVE else v >= 0.0)

    bad = {name for name, v in changes.items() if not ok(name, v)}
    if bad:
        with pytest.raises(ValueError) as err:
            p.validated()
        assert any(f"parameter {name} " in str(err.value) for name in bad), (changes, str(err.value))
    else:
        assert p.validated() is p


@pytest.mark.parametrize("value", [True, False, "1", None])
def test_validated_refuses_values_that_are_not_numbers(value):
    """bool is an int in Python: True would pass for a mass of 1 kg without this check."""
    with pytest.raises(ValueError, match="parameter m2 must be a finite number"):
        DEFAULT.with_values(m2=value).validated()
