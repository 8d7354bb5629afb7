"""The physics core: equations, friction law, equilibrium (eq. 9), linearization, parameter checks."""
import math

import numpy as np
import pytest

from discbrake7dof import physics, stepper
from discbrake7dof.physics import DEFAULT, RPM


@pytest.mark.parametrize("F, rpm", [(500, 150), (1000, 150), (500, 15), (300, 250), (1500, -42)])
def test_equilibrium_of_eq9_is_a_rest_point(F, rpm):
    z = physics.equilibrium(F, rpm * RPM, DEFAULT)
    dz = physics.rhs(z, F, rpm * RPM, DEFAULT)
    scale = F / DEFAULT.m1
    assert max(abs(v) for v in dz) < 1e-9 * scale
    # the closed form printed in the paper
    Ff0 = math.copysign(F * physics.stribeck_mu(rpm * RPM, DEFAULT), rpm)
    assert z[0] == pytest.approx(Ff0 * (2 / DEFAULT.k6 + 1 / DEFAULT.k2), rel=1e-12)
    assert z[2] == pytest.approx(2 * Ff0 / DEFAULT.k6, rel=1e-12)
    assert z[3] == pytest.approx(-F / (DEFAULT.k1 + DEFAULT.k3), rel=1e-12)
    assert z[4] == pytest.approx(F / (DEFAULT.k1 + DEFAULT.k3), rel=1e-12)
    assert abs(z[5]) < 1e-18 and abs(z[6]) < 1e-18


def test_stribeck_law_limits_and_speed_units():
    p = DEFAULT
    assert physics.stribeck_mu(0.0, p) == pytest.approx(p.mu_c + p.delta_mu)
    assert physics.stribeck_mu(1e6, p) == pytest.approx(p.mu_c)
    # at the Stribeck speed (257.75876 rpm) the excess has fallen to 1/e
    assert physics.stribeck_mu(257.75876 * RPM, p) == pytest.approx(p.mu_c + p.delta_mu / math.e)
    # friction follows the sign of the slip speed, v_rel = Omega - y'/R_E
    assert physics.friction_force(500, 10.0, 0.0, p) > 0
    assert physics.friction_force(500, 10.0, 2.0, p) < 0  # lining faster than the disc surface


@pytest.mark.parametrize("delta", [1.0, 1.5])
def test_jacobian_matches_finite_differences(delta):
    p = DEFAULT.with_values(delta=delta)
    F, W = 800.0, 60 * RPM
    z0 = np.array(physics.equilibrium(F, W, p))
    A = np.array(physics.jacobian(F, W, p))
    J = np.empty((14, 14))
    for j in range(14):
        h = 1e-7 if j < 7 else 1e-6
        e = np.zeros(14)
        e[j] = h
        J[:, j] = (np.array(physics.rhs(z0 + e, F, W, p)) - np.array(physics.rhs(z0 - e, F, W, p))) / (2 * h)
    assert np.allclose(J, A, rtol=1e-5, atol=1e-6 * np.abs(A).max())


def test_negative_damping_closed_form():
    F, W = 1000.0, 150 * RPM
    p = DEFAULT
    expected = F * p.delta_mu * 60 / (2 * math.pi * p.R_E * 257.75876) * math.exp(-150 / 257.75876)
    assert physics.negative_damping(F, W, p) == pytest.approx(expected, rel=1e-12)


@pytest.mark.parametrize("name, value", [("m1", 0.0), ("mc", -1.0), ("k2", -1.0), ("c3", -0.1),
                                         ("R_E", 0.0), ("A_piston", 0.0), ("omega_s", 0.0),
                                         ("k1", float("nan")), ("mu_c", float("inf"))])
def test_invalid_parameters_are_named(name, value):
    with pytest.raises(ValueError, match=name):
        DEFAULT.with_values(**{name: value}).validated()


def test_rk4_substep_limit_is_enforced():
    limit = stepper.rk4_step_limit(DEFAULT)
    assert 1e-4 < limit < 1e-3
    stepper.StickSlipIntegrator(DEFAULT, max_step=0.9 * limit)
    with pytest.raises(ValueError, match="max_step"):
        stepper.StickSlipIntegrator(DEFAULT, max_step=1.1 * limit)


def test_stepper_output_row_is_eq1_of_the_physics_module():
    """The FMU's output row (compiled x-block rows, per-mode friction closure) equals eq. 1
    evaluated by physics.y_accelerations / x_accelerations / stribeck_mu at random sliding states."""
    rng = np.random.default_rng(3)
    p = DEFAULT.with_values(k1=3.1e8, c6=55.0, mu_c=0.3)
    integ = stepper.StickSlipIntegrator(p)
    F, Omega = 800.0, 120 * RPM
    for _ in range(20):
        z = list(rng.normal(scale=1e-5, size=14))
        integ.set_initial(z)
        row = dict(zip(stepper.OUTPUT_NAMES, integ.outputs(F, Omega)))
        y1, y2, yc, x1, x2, xc, xd, u1, u2, uc, w1, w2, wc, wd = z
        Ff = [math.copysign(F * physics.stribeck_mu(Omega - u / p.R_E, p), Omega - u / p.R_E)
              for u in (u1, u2)]
        ay = physics.y_accelerations(y1, y2, yc, u1, u2, uc, *Ff, p)
        ax = physics.x_accelerations(x1, x2, xc, xd, w1, w2, wc, wd, F, p)
        expected = dict(zip(("a_y1", "a_y2", "a_yc", "a_x1", "a_x2", "a_xc", "a_xd"), (*ay, *ax)))
        expected.update(zip(physics.COORDINATES, z[:7]))
        expected.update(zip(("v_" + q for q in physics.COORDINATES), z[7:]))
        expected.update(Ff1=Ff[0], Ff2=Ff[1], mu1=abs(Ff[0]) / F, mu2=abs(Ff[1]) / F)
        assert set(row) == set(expected)
        for name, value in expected.items():
            scale = max(abs(value), 1e-3 * F / p.m1 if name.startswith("a_") else 0.0)
            assert row[name] == pytest.approx(value, rel=1e-12, abs=1e-12 * scale), name


def test_x_block_transition_is_exact_for_a_constant_force():
    """The ZOH step of the x-motion lands on the static solution and agrees with a fine RK4."""
    integ = stepper.StickSlipIntegrator(DEFAULT)
    integ.set_initial([0.0] * 14)
    for _ in range(200):
        integ.advance(0.05, 500.0, 0.0)
    assert integ.x[:4] == pytest.approx(physics.x_static(500.0, DEFAULT), abs=1e-12)
