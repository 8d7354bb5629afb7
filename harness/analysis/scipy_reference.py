"""Independent high-accuracy solution of the model with scipy (for tests and reference traces).

This integrator shares the equations (discbrake7dof.physics) with the FMU but none
of its stepping: it integrates all 14 states with ``scipy.integrate.solve_ivp``
(DOP853, tight tolerances), locates every stick/slip switch with solve_ivp's
terminal events and restarts in the new mode. While a lining sticks, its velocity
is the disc surface velocity R_E Omega(t); it leaves the stick phase when the
force needed to keep it there exceeds F mu_s.

Inputs may vary in time: they are linear between the breakpoints of an
``InputProfile`` (the integration restarts at every breakpoint, so kinks in the
inputs never fall inside a step). The FMU holds inputs over each communication
step instead; the difference is of the order of the communication step.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.integrate import solve_ivp

from discbrake7dof import physics
from discbrake7dof.physics import COORDINATES, RPM, Parameters
from harness.errors import UsageError

STICK = 0
SIGNALS = (tuple(f"a_{q}" for q in COORDINATES) + COORDINATES + tuple(f"v_{q}" for q in COORDINATES)
           + ("Ff1", "Ff2", "mu1", "mu2", "clamp_force", "brake_torque", "stuck1", "stuck2"))


@dataclass(frozen=True)
class InputProfile:
    """Brake pressure [Pa] and disc speed [rad/s], linear between breakpoints time [s]."""

    time: np.ndarray
    brake_pressure: np.ndarray
    disc_speed: np.ndarray

    @staticmethod
    def constant(pressure: float, disc_speed: float) -> "InputProfile":
        return InputProfile(np.array([0.0]), np.array([float(pressure)]), np.array([float(disc_speed)]))

    def at(self, t: float):
        """(pressure [Pa], disc speed [rad/s]) at time t."""
        if self.time.size == 1:
            return float(self.brake_pressure[0]), float(self.disc_speed[0])
        return (float(np.interp(t, self.time, self.brake_pressure)),
                float(np.interp(t, self.time, self.disc_speed)))

    def slopes(self, t0: float, t1: float):
        """d(pressure)/dt and d(disc speed)/dt on the piece [t0, t1] (constant there)."""
        if t1 <= t0 or self.time.size == 1:
            return 0.0, 0.0
        p0, w0 = self.at(t0)
        p1, w1 = self.at(t1)
        return (p1 - p0) / (t1 - t0), (w1 - w0) / (t1 - t0)


class _Model:
    """Right-hand side, event functions and switching logic for one input piece."""

    def __init__(self, p: Parameters, inputs: InputProfile, t0: float, t1: float):
        self.p = p
        self.inputs = inputs
        self.mu_s = physics.static_mu(p)
        self.t0 = t0
        self.P0, self.W0 = inputs.at(t0)
        self.dP, self.dW = inputs.slopes(t0, t1)

    def F(self, t):
        return max(self.P0 + self.dP * (t - self.t0), 0.0) * self.p.A_piston

    def Omega(self, t):
        return self.W0 + self.dW * (t - self.t0)

    def stick_force(self, i, z):
        p = self.p
        m_i = p.m1 if i == 0 else p.m2
        return physics.stick_force(z[i], z[2], z[7 + i], z[9], p.R_E * self.dW, m_i, p)

    def friction(self, t, z, modes):
        F, W = self.F(t), self.Omega(t)
        out = []
        for i in (0, 1):
            if F <= 0.0:
                out.append(0.0)
            elif modes[i] == STICK:
                out.append(self.stick_force(i, z))
            else:
                v_rel = physics.relative_speed(W, z[7 + i], self.p)
                slip = modes[i] * v_rel  # >= 0 inside the mode; continued smoothly past 0
                mu = self.p.mu_c + self.p.delta_mu * math.exp(-(max(slip, 0.0) / self.p.omega_s) ** self.p.delta) \
                    if self.p.delta != 1.0 else self.p.mu_c + self.p.delta_mu * math.exp(-slip / self.p.omega_s)
                out.append(modes[i] * F * mu)
        return out

    def rhs(self, t, z, modes):
        p = self.p
        Ff1, Ff2 = self.friction(t, z, modes)
        ay = list(physics.y_accelerations(z[0], z[1], z[2], z[7], z[8], z[9], Ff1, Ff2, p))
        for i in (0, 1):
            if modes[i] == STICK and self.F(t) > 0.0:
                ay[i] = p.R_E * self.dW
        ax = physics.x_accelerations(*z[3:7], *z[10:14], self.F(t), p)
        return [*z[7:14], *ay, *ax]

    def guard(self, i, t, z, modes):
        """>= 0 while lining i's mode holds."""
        F = self.F(t)
        if F <= 0.0:
            return 1.0
        if modes[i] == STICK:
            return F * self.mu_s - abs(self.stick_force(i, z))
        return modes[i] * physics.relative_speed(self.Omega(t), z[7 + i], self.p)

    def initial_modes(self, t, z, modes=None):
        """Modes consistent with state z at time t (stuck linings keep sticking if they can)."""
        F, W = self.F(t), self.Omega(t)
        V = W * self.p.R_E
        new = []
        for i in (0, 1):
            v_rel = physics.relative_speed(W, z[7 + i], self.p)
            if F <= 0.0:
                new.append(1 if v_rel >= 0 else -1)
            elif abs(z[7 + i] - V) <= 1e-12 * (abs(V) + 1e-3) and (modes is None or modes[i] == STICK
                                                                   or v_rel == 0.0):
                Freq = self.stick_force(i, z)
                if abs(Freq) <= F * self.mu_s:
                    z[7 + i] = V
                    new.append(STICK)
                else:
                    new.append(1 if Freq > 0 else -1)
            else:
                new.append(1 if v_rel > 0 else -1)
        return new


def solve(F: float | None = None, rpm: float | None = None, *, pressure: float | None = None,
          inputs: InputProfile | None = None, stop_time: float = 3.0,
          output_interval: float = 1e-4, p: Parameters, start: str = "rest",
          rtol: float = 1e-10, max_events: int = 200000) -> dict:
    """Solve from t = 0 to stop_time; return {signal name: array} sampled every output_interval.

    Constant inputs from clamp force F [N] (or pressure [Pa]) and disc speed rpm, or
    a time-varying InputProfile. start: 'rest' (z = 0) or 'equilibrium' (eq. 9 at the
    inputs at t = 0). The signals have the FMU's output names (plus 'time').
    """
    p = p.validated()
    if inputs is None:
        if (F is None) == (pressure is None) or rpm is None:
            raise UsageError("give F or pressure, and rpm (or an InputProfile)")
        inputs = InputProfile.constant(pressure if pressure is not None else F / p.A_piston, rpm * RPM)
    n_out = int(round(stop_time / output_interval))
    t_out = np.arange(n_out + 1) * output_interval
    breaks = sorted({0.0, stop_time, *[float(t) for t in inputs.time if 0.0 < t < stop_time]})

    P0, W0 = inputs.at(0.0)
    F0 = max(P0, 0.0) * p.A_piston
    if start == "rest":
        z = [0.0] * 14
    elif start == "equilibrium":
        z = list(physics.equilibrium(F0, W0, p))
    else:
        raise UsageError(f"start must be 'rest' or 'equilibrium', got {start!r}")
    atol = np.array([1e-13] * 7 + [1e-10] * 7)

    samples = np.empty((t_out.size, 14))
    modes_at = np.empty((t_out.size, 2), dtype=int)
    piece_of = np.empty(t_out.size, dtype=int)
    pieces = []
    modes = None
    n_events = 0
    for k, (ta, tb) in enumerate(zip(breaks[:-1], breaks[1:])):
        model = _Model(p, inputs, ta, tb)
        pieces.append(model)
        modes = model.initial_modes(ta, z, modes)
        t = ta
        while t < tb:
            events = []
            for i in (0, 1):
                def ev(tt, zz, i=i, m=tuple(modes)):
                    return model.guard(i, tt, zz, m)
                ev.terminal, ev.direction = True, -1
                events.append(ev)
            m_now = tuple(modes)
            sel = (t_out >= t - 1e-15) & (t_out <= tb + 1e-15)
            sol = solve_ivp(lambda tt, zz: model.rhs(tt, zz, m_now), (t, tb), z, method="DOP853",
                            rtol=rtol, atol=atol, events=events, dense_output=True)
            if sol.status == -1:
                raise RuntimeError(f"reference integration failed at t = {t}: {sol.message}")
            t_end = float(sol.t[-1])
            sel &= t_out <= t_end + 1e-15
            if sel.any():
                samples[sel] = sol.sol(t_out[sel]).T
                modes_at[sel] = m_now
                piece_of[sel] = k
            z = list(sol.y[:, -1])
            if sol.status == 1:  # an event: switch the lining(s) whose guard crossed
                n_events += 1
                if n_events > max_events:
                    raise RuntimeError("too many stick/slip events in the reference integration")
                new = list(modes)
                for i in (0, 1):
                    # the located lining, and any lining whose guard reached zero at the same time
                    # (symmetric linings cross together; solve_ivp reports only the first event)
                    g = model.guard(i, t_end, z, m_now)
                    scale = model.F(t_end) if modes[i] == STICK else abs(model.Omega(t_end)) + 1.0
                    if len(sol.t_events[i]) or g <= 1e-9 * scale:
                        Freq = model.stick_force(i, z)
                        Fc = model.F(t_end)
                        if modes[i] != STICK and abs(Freq) <= Fc * model.mu_s:
                            new[i] = STICK
                            z[7 + i] = model.Omega(t_end) * p.R_E
                        else:
                            new[i] = 1 if Freq > 0 else -1
                modes = new
            t = t_end
    return _signals(t_out, samples, modes_at, piece_of, pieces, p)


def _signals(t_out, Z, modes_at, piece_of, pieces, p) -> dict:
    out = {name: np.empty(t_out.size) for name in SIGNALS}
    out["time"] = t_out
    for j in range(t_out.size):
        model, z, m = pieces[piece_of[j]], list(Z[j]), tuple(modes_at[j])
        d = model.rhs(t_out[j], z, m)
        Ff = model.friction(t_out[j], z, m)
        F = model.F(t_out[j])
        for k, q in enumerate(COORDINATES):
            out["a_" + q][j] = d[7 + k]
            out[q][j] = z[k]
            out["v_" + q][j] = z[7 + k]
        out["Ff1"][j], out["Ff2"][j] = Ff
        for i in (0, 1):
            W = model.Omega(t_out[j])
            out[f"mu{i + 1}"][j] = abs(Ff[i]) / F if F > 0 else physics.stribeck_mu(
                physics.relative_speed(W, z[7 + i], p), p)
            out[f"stuck{i + 1}"][j] = float(m[i] == STICK and F > 0)
        out["clamp_force"][j] = F
        out["brake_torque"][j] = (Ff[0] + Ff[1]) * p.R_E
    return out
