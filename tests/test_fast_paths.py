"""The stepper's fast paths compute what its general path computes, bit for bit.

The FMU's communication step runs through StickSlipIntegrator.advance_outputs, whose
common case (a step like the last one, no event) is one generated function; the RK4
closures are generated per lining-mode pattern; the report of a state is reused as the
next step's first RK4 stage; the mode refresh is skipped after a step that ended strictly
inside its modes. Each of these is checked here against the plain path it replaces:

* advance_outputs == advance() then outputs(), rows and states, through stick/slip events,
  input changes, steps a few ulp off and steps of several substeps;
* calling outputs() does not change the trajectory (advance() alone ends in the same state);
* after a step that ended settled, refresh_modes with the same inputs changes nothing;
* for every mode pattern (either sliding direction or stuck, each lining) and both friction
  laws (delta = 1 and delta != 1): the step reusing its first stage equals the step
  computing it, strides and fused equal step + holds + report (+ the x-block and the row),
  the report is eq. 1 (stuck: the stick force, no acceleration), and the generated RK4
  step is fourth order.
"""
from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import event, given
from hypothesis import strategies as hs

from discbrake7dof import physics, stepper
from discbrake7dof.physics import DEFAULT, RPM
from test_properties import SLOW, brakes, events_start, forces, integrator, speeds

pytestmark = pytest.mark.core

PATTERNS = [(s1, s2) for s1 in (1, 0, -1) for s2 in (1, 0, -1)]


def plain(k):
    """Step k of the schedule is a nominal step by advance_outputs after two such steps (the
    second made the fused step, which step k may take)."""
    return all(j % 7 != 3 and j % 50 != 25 and j % 11 != 5 for j in (k - 2, k - 1, k))


def schedule(h, F, Omega, steps=240):
    """(dt, F, Omega) per step: the clamp force changes after a quarter of the run, the disc
    speed after 0.45 of it (each at a step that the fused step of the last one would take);
    dt is now and then a few ulp off the nominal step, and some steps take two substeps."""
    k_F = next(k for k in range(steps // 4, steps) if plain(k))
    k_W = next(k for k in range(int(0.45 * steps), steps) if plain(k))
    out = []
    for k in range(steps):
        dt = h * (1.0 - 4e-16) if k % 7 == 3 else (2.0 * h if k % 50 == 25 else h)
        out.append((dt, F * (0.7 if k >= k_F else 1.0), Omega * (1.1 if k >= k_W else 1.0)))
    return out


def compare_paths(p, z0, F, Omega, steps=240):
    """Run advance_outputs, advance()+outputs() and advance() alone side by side; return
    (fused steps taken, events, settled steps checked)."""
    a, b, c = integrator(p), integrator(p), integrator(p)
    for integ in (a, b, c):
        integ.set_initial(z0)
    fused = settled = 0
    h = a.max_step
    for k, (dt, F_k, W_k) in enumerate(schedule(h, F, Omega, steps)):
        if k == 3 * steps // 4:  # a finer max_step: the same dt now takes two substeps
            for integ in (a, b, c):
                integ.max_step = 0.5 * h
        if k == steps // 8:  # the tangential state set from outside
            for integ in (a, b, c):
                integ.y = tuple(v * (1.0 + 1e-3) for v in integ.y)
        fused += a._fast is not None and a._fast[0] == dt and a._fast[1:3] == (F_k, W_k)
        if k % 11 == 5:  # now and then the plain calls, which leave the fused step stale
            a.advance(dt, F_k, W_k)
            row_a = a.outputs(F_k, W_k)
        else:
            row_a = a.advance_outputs(dt, F_k, W_k)
        b.advance(dt, F_k, W_k)
        row_b = b.outputs(F_k, W_k)
        c.advance(dt, F_k, W_k)
        assert row_a == row_b
        assert a.get_state() == b.get_state()
        if b._settled is not None:  # refresh_modes would change nothing
            y, modes = b.y, list(b.modes)
            b.refresh_modes(F_k, W_k)
            assert b.y is y and b.modes == modes
            settled += 1
    assert c.get_state() == a.get_state()  # outputs() leave the trajectory alone
    assert c.outputs(F_k, W_k) == a.outputs(F_k, W_k)
    return fused, a.n_events, settled


def test_a_stuck_lining_slides_when_the_disc_speed_changes_after_settled_steps():
    """Settled steps skip the mode refresh only while the inputs stay the same: a new disc
    speed under a stuck lining (the clamp force unchanged) makes it slide."""
    p = DEFAULT.with_values(R_E=0.125)
    F, Omega = 500.0, 16 * RPM
    V = Omega * p.R_E
    integ = stepper.StickSlipIntegrator(p)
    load = 0.6 * F * physics.static_mu(p)
    integ.set_initial([load / p.k2, load / p.k2, 0.0, 0, 0, 0, 0, V, V, V, 0, 0, 0, 0])
    for _ in range(5):
        integ.advance_outputs(1e-4, F, Omega)
    assert integ.modes == [stepper.STICK, stepper.STICK] and integ._settled[:2] == (F, Omega)
    integ.advance_outputs(1e-4, F, 1.2 * Omega)  # the disc outruns both linings
    assert integ.modes == [1, 1]


def test_plain_steps_through_an_event_leave_no_stale_fused_step():
    """advance_outputs after plain advance() calls whose event changed the modes: the fused
    step made for the old modes must not run."""
    a, b = integrator(DEFAULT), integrator(DEFAULT)
    for integ in (a, b):
        integ.set_initial([0.0] * 14)
    F, Omega, h = 1500.0, 15 * RPM, a.max_step
    phase, switched = 1, 0
    for _ in range(4000):
        if phase == 1 and a._fast is not None:
            phase, modes = 2, list(a.modes)  # a fused step exists: go on with plain calls
        if phase == 2 and a.modes != modes:
            phase = 3  # an event changed the modes in a plain call
        if phase == 2:
            a.advance(h, F, Omega)
            row_a = a.outputs(F, Omega)
        else:
            row_a = a.advance_outputs(h, F, Omega)
            switched += phase == 3
        b.advance(h, F, Omega)
        assert row_a == b.outputs(F, Omega) and a.get_state() == b.get_state()
        if switched >= 20:
            break
    assert phase == 3 and switched >= 20


def test_outputs_at_other_inputs_between_steps_refresh_the_modes_again():
    """A host reads outputs at inputs it then does not step with (it set a new disc speed and
    took it back): the next step refreshes the modes for its own inputs, as the plain path
    does. Here both linings stick; the probe at a faster disc makes them slide, and back at
    the old speed they stick again."""
    p = DEFAULT.with_values(R_E=0.125)  # V / R_E == Omega exactly
    F, Omega = 500.0, 16 * RPM
    V = Omega * p.R_E
    load = 0.6 * F * physics.static_mu(p) / p.k2
    a, b = stepper.StickSlipIntegrator(p), stepper.StickSlipIntegrator(p)
    for integ in (a, b):
        integ.set_initial([load, load, 0.0, 0, 0, 0, 0, V, V, V, 0, 0, 0, 0])
    for k in range(20):
        if k == 10:
            a.outputs(F, 1.2 * Omega)
            assert a.modes == [1, 1]  # at that speed they would slide
        if k == 9:  # a step other than the fused one (here a shorter one) settles the modes
            row_a = a.advance_outputs(0.5e-4, F, Omega)
            b.advance(0.5e-4, F, Omega)
            assert row_a == b.outputs(F, Omega)
            continue
        row_a = a.advance_outputs(1e-4, F, Omega)
        b.advance(1e-4, F, Omega)
        assert row_a == b.outputs(F, Omega) and a.get_state() == b.get_state(), k
    assert a.modes == [stepper.STICK, stepper.STICK]


def test_the_fast_path_is_the_general_path_through_stick_slip():
    """The paper's brake at 15 rpm, 1500 N from rest sticks and slips; most steps of the first
    half (one substep each) are fused."""
    fused, events, settled = compare_paths(DEFAULT, [0.0] * 14, 1500.0, 15 * RPM, steps=600)
    assert events >= 4 and fused >= 150 and settled >= 300


@SLOW
@given(brakes(), forces, speeds, hs.floats(-1.0, 3.0), hs.floats(-1.0, 3.0))
def test_the_fast_path_is_the_general_path(p, F, Omega, u1, u2):
    fused, events, _ = compare_paths(p, events_start(p, Omega, u1, u2), F, Omega)
    event(f"stick/slip events: {events > 0}")
    event(f"fused steps: {fused > 0}")


# --------------------------------------------------------------------------- generated closures

def mode_state(p, Omega, modes, rng):
    """A tangential state whose lining velocities agree with the modes (stuck: the disc
    surface speed), with small displacements."""
    V = Omega * p.R_E
    y = [rng.uniform(-1e-5, 1e-5) for _ in range(3)]
    u = []
    for s in modes:
        u.append(V if s == 0 else V * (1.0 - s * rng.uniform(0.05, 0.8)))  # v_rel has sign s
    return tuple(y + u + [rng.uniform(-0.01, 0.01)])


def eq1_report(y, modes, F, Omega, p):
    """(y1'', y2'', yc'', Ff1, Ff2) from physics: sliding friction of eq. 7, a stuck lining
    moving with the disc (no acceleration) under the force of its spring and damper."""
    y1, y2, yc, u1, u2, uc = y
    Ff = []
    for s, yi, ui in zip(modes, (y1, y2), (u1, u2)):
        stick = p.c2 * (ui - uc) + p.k2 * (yi - yc)
        Ff.append(stick if s == 0 else physics.friction_force(F, Omega, ui, p))
    a1, a2, ac = physics.y_accelerations(y1, y2, yc, u1, u2, uc, *Ff, p)
    return (0.0 if modes[0] == 0 else a1), (0.0 if modes[1] == 0 else a2), ac, Ff[0], Ff[1]


def rk4_reference(y, modes, F, Omega, p, h, n):
    """n classical RK4 steps of h/n on the mode's equations, written out plainly."""
    def f(z):
        a1, a2, ac, _, _ = eq1_report(z, modes, F, Omega, p)
        return np.array([z[3], z[4], z[5], a1, a2, ac])
    z, dt = np.array(y), h / n
    for _ in range(n):
        k1 = f(z)
        k2 = f(z + 0.5 * dt * k1)
        k3 = f(z + 0.5 * dt * k2)
        k4 = f(z + dt * k3)
        z = z + dt / 6.0 * (k1 + 2 * k2 + 2 * k3 + k4)
    return z


@pytest.mark.parametrize("delta", [1.0, 1.4])
@pytest.mark.parametrize("modes", PATTERNS, ids=[f"{a}{b}" for a, b in PATTERNS])
def test_generated_closures_of_every_mode_pattern(modes, delta):
    p = DEFAULT.with_values(m1=0.3, m2=0.42, delta=delta, mu_c=0.3, delta_mu=0.12)
    F, Omega, h = 900.0, 40 * RPM, 1e-5
    rng = np.random.default_rng(sum(m * 3 ** i for i, m in enumerate(modes)) + 10 * int(delta * 10))
    integ = stepper.StickSlipIntegrator(p, max_step=h)
    integ.modes = list(modes)
    step = integ._make_rk4(F, Omega)
    x_step, n, _, _ = integ._plan(h)
    strict = 0
    for _ in range(20):
        y = mode_state(p, Omega, modes, rng)
        x = tuple(rng.normal(scale=1e-5, size=4)) + tuple(rng.normal(scale=1e-3, size=4))
        report = step.report(y)
        assert report == pytest.approx(eq1_report(y, modes, F, Omega, p), rel=1e-11, abs=1e-9)
        new = step(y, h)
        assert step(y, h, report) == new  # the reused first stage is the computed one
        assert np.allclose(new, rk4_reference(y, modes, F, Omega, p, h, 1), rtol=1e-12, atol=1e-15)
        got, fused = step.strides(y, h, report, 1), step.fuse(h, x_step)(y, x, report)
        if step.holds(new) == 2:
            strict += 1
            assert got == (1, new, step.report(new))
            X, XA = x_step(x, F)
            ref = integ
            ref.set_initial([*new[:3], *X[:4], *new[3:], *X[4:]])
            ref.modes = list(modes)
            ref._last_F, ref._last_Omega = F, Omega  # the modes are already consistent
            ref._x_acc_now = XA
            assert fused == (new, X, XA, step.report(new), ref.outputs(F, Omega))
            assert fused[4][3:7] == list(integ.xblock.accelerations()(X, F))
        else:
            assert got == (0, y, report) and fused is None
    assert strict >= 10


@pytest.mark.parametrize("F, rpm", [(1000.0, 150.0), (1500.0, 15.0), (800.0, -3.0)])
def test_strides_are_steps_one_after_another_up_to_the_first_event(F, rpm):
    """step.strides(y, h, k, n) (advance's substeps without event in one call) makes exactly
    the steps step() makes one after another while holds() is 2 at their ends, bit for bit,
    and stops before the first that ends otherwise (an event); from rest into stick-slip, so
    that some calls stop early."""
    integ = stepper.StickSlipIntegrator(DEFAULT, max_step=1e-4)
    integ.set_initial([0.0] * 14)
    Omega, h, early = rpm * RPM, 1e-4, 0
    for _ in range(400):
        integ.refresh_modes(F, Omega)
        step = integ._rk4_fn(F, Omega)
        y0, k0 = integ.y, step.report(integ.y)
        done, y, k = step.strides(y0, h, k0, 10)
        ref_y, made = y0, 0
        while made < 10:
            new = step(ref_y, h)
            if step.holds(new) != 2:
                break
            ref_y, made = new, made + 1
        assert (done, y, k) == (made, ref_y, step.report(ref_y))
        assert step.strides(y0, h, None, 10) == (done, y, k)  # k computed: the same
        early += done < 10
        integ.advance(10 * h, F, Omega)
    assert step.strides(y0, h, k0, 0) == (0, y0, k0)
    if F > 0 and abs(rpm) < 100:  # stick-slip from rest at low speed: some calls stop early
        assert early > 0


@pytest.mark.parametrize("modes", [(1, 1), (0, -1), (-1, 0)])
def test_generated_rk4_is_fourth_order(modes):
    """Halving the step divides the error of one step by about 2^5 (local error of RK4)."""
    p = DEFAULT.with_values(m1=0.3, m2=0.42, delta=1.4)
    F, Omega = 900.0, 40 * RPM
    integ = stepper.StickSlipIntegrator(p)
    integ.modes = list(modes)
    step = integ._make_rk4(F, Omega)
    y = mode_state(p, Omega, modes, np.random.default_rng(3))
    h = 0.05 * stepper.rk4_step_limit(p)
    errors = [np.abs(np.array(step(y, dt)) - rk4_reference(y, modes, F, Omega, p, dt, 64)).max()
              for dt in (h, h / 2)]
    assert errors[1] > 0.0
    assert 24.0 < errors[0] / errors[1] < 40.0, errors


def test_the_state_is_immutable():
    """y and x are tuples: a report cached for a state cannot be invalidated behind its back."""
    integ = stepper.StickSlipIntegrator(DEFAULT)
    integ.set_initial([0.0] * 14)
    integ.advance_outputs(1e-4, 500.0, 50 * RPM)
    assert isinstance(integ.y, tuple) and isinstance(integ.x, tuple)
    assert not math.isnan(sum(integ.y))
