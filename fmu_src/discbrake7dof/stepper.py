"""The stick-slip integrator of the 7-DOF disc-brake model: the one place that steps it.

The x-motion (clamping direction) is linear and driven only by the clamp force F,
which is held constant over a communication step. It is advanced with its exact
discrete-time transition (matrix exponential of the 8-state x-block, computed
once per step size), so it has no step-size error at all.

The y-motion carries the Stribeck friction with its sign switch. It is advanced
with classical RK4 substeps (at most ``max_step`` long) inside each mode, and the
mode switches are located as events:

* a sliding lining whose slip speed v_rel = Omega - y_i'/R_E reaches zero either
  sticks to the disc (if the force it needs to move with the disc is within
  F mu_s) or slides on in the other direction;
* a stuck lining moves with the disc surface (y_i' = Omega R_E, y_i'' = 0) until
  the force it needs exceeds F mu_s, and then slides in the direction of that force.

Events are located by regula falsi (Illinois) on re-integrated RK4 steps, to
``EVENT_TIME_TOL`` seconds, and each step stops just past the event, so no step
ever integrates across the discontinuity of sgn(v_rel).

Standard library only (the FMU runs inside C hosts that abort at exit with numpy).
"""
from __future__ import annotations

import math

from .physics import COORDINATES, DEFAULT, Parameters, mass_damping_stiffness, static_mu, stribeck_mu

STICK = 0
"""Mode value of a lining that sticks to the disc; +1 / -1 is the sign of v_rel while sliding."""

EVENT_TIME_TOL = 1e-12
"""Absolute tolerance on the time of a stick/slip event [s]."""

MIN_MAX_STEP = 1e-7
"""Shortest allowed ``max_step`` [s]. RK4 at 1e-6 s is already at rounding level for this
model; shorter substeps buy nothing and would stall the host (1e-12 s: 1e8 substeps per
0.1 ms communication step), so a typo there is refused rather than run."""

MAX_EVENTS_PER_SUBSTEP = 200

OUTPUT_NAMES = (tuple("a_" + q for q in COORDINATES) + COORDINATES
                + tuple("v_" + q for q in COORDINATES) + ("Ff1", "Ff2", "mu1", "mu2"))
"""The order of StickSlipIntegrator.outputs()."""
"""More mode switches than this within one substep means the switching does not settle."""


class IntegrationError(RuntimeError):
    """The integrator cannot continue (non-finite state, switching that does not settle)."""


# --------------------------------------------------------------------------- tiny matrix helpers

def _matmul(A, B):
    Bt = list(zip(*B))
    return [[sum(a * b for a, b in zip(row, col)) for col in Bt] for row in A]


def _expm(A):
    """Matrix exponential by scaling and squaring with a Taylor series (small dense A)."""
    n = len(A)
    norm = max(sum(abs(v) for v in row) for row in A)
    s = max(0, int(math.ceil(math.log2(norm / 0.25))) if norm > 0.25 else 0)
    scale = 2.0 ** -s
    As = [[v * scale for v in row] for row in A]
    E = [[float(i == j) for j in range(n)] for i in range(n)]
    term = [row[:] for row in E]
    for k in range(1, 20):
        term = _matmul(term, As)
        term = [[v / k for v in row] for row in term]
        E = [[e + t for e, t in zip(er, tr)] for er, tr in zip(E, term)]
    for _ in range(s):
        E = _matmul(E, E)
    return E


class XBlock:
    """Exact zero-order-hold discretization of the linear x-motion.

    State X = (x1, x2, xc, xd, x1', x2', xc', xd'); X(t+h) = Phi(h) X(t) + Gamma(h) F.
    """

    def __init__(self, p: Parameters):
        M, C, K = mass_damping_stiffness(0.0, 1.0, p)
        idx = (3, 4, 5, 6)
        A = [[0.0] * 9 for _ in range(9)]
        for a, i in enumerate(idx):
            A[a][a + 4] = 1.0
            for b, j in enumerate(idx):
                A[a + 4][b] = -K[i][j] / M[i]
                A[a + 4][b + 4] = -C[i][j] / M[i]
        A[4][8] = -1.0 / p.m1  # the clamp force pushes the inner lining to -x
        A[5][8] = 1.0 / p.m2   # and the outer lining to +x
        self._A = A
        self._cache = {}
        self._acc = None

    def accelerations(self):
        """A function (X, F) -> [x1'', x2'', xc'', xd''] [m/s2] (eq. 1) with the numbers compiled in.

        The rows of the same continuous-time matrix the transition is the exponential of.
        """
        if self._acc is None:
            rows = []
            for row in self._A[4:8]:
                terms = [f"{a!r} * x[{j}]" for j, a in enumerate(row[:8]) if a != 0.0]
                if row[8] != 0.0:
                    terms.append(f"{row[8]!r} * F")
                rows.append(" + ".join(terms) or "0.0")
            self._acc = eval(compile("lambda x, F: [" + ", ".join(rows) + "]", "<xacc>", "eval"))
        return self._acc

    def stepper(self, h: float):
        """A function (X, F) -> X(t + h): Phi(h) X + Gamma(h) F with the numbers compiled in;
        cached by h to 12 significant digits."""
        key = float(f"{h:.12g}")
        fn = self._cache.get(key)
        if fn is None:
            E = _expm([[v * key for v in row] for row in self._A])
            Phi, Gam = [row[:8] for row in E[:8]], [row[8] for row in E[:8]]
            # unrolled matrix-vector product: the hot path of every communication step
            rows = [" + ".join(f"{a!r} * x[{j}]" for j, a in enumerate(row) if a != 0.0)
                    + f" + {g!r} * F" for row, g in zip(Phi, Gam)]
            fn = eval(compile("lambda x, F: [" + ", ".join(rows) + "]", "<xblock>", "eval"))
            if len(self._cache) > 16:
                self._cache.clear()
            self._cache[key] = fn
        return fn


def rk4_step_limit(p: Parameters) -> float:
    """Largest RK4 substep [s] that is stable for the tangential (y) motion.

    RK4 is stable on the imaginary axis up to |h omega| = 2.83; this uses 2.0 against a
    Gershgorin bound of the y-block's highest natural frequency, so it is conservative.
    """
    M, _, K = mass_damping_stiffness(0.0, 1.0, p)
    w2 = max(sum(abs(v) for v in K[i][:3]) / M[i] for i in range(3))
    return 2.0 / math.sqrt(w2) if w2 > 0 else math.inf


class StickSlipIntegrator:
    """Integrates the 14 states of the model over communication steps.

    Attributes (all SI):
        y: [y1, y2, yc, y1', y2', yc'] tangential states [m, m/s]
        x: [x1, x2, xc, xd, x1', x2', xc', xd'] normal states [m, m/s]
        modes: [mode1, mode2] of the linings: +1/-1 sliding (sign of v_rel), 0 stuck
        t: time [s]
        n_substeps, n_events: work counters
    """

    def __init__(self, p: Parameters = DEFAULT, max_step: float = 1e-4):
        if not (max_step > 0.0 and math.isfinite(max_step)):
            raise ValueError(f"max_step must be a finite number > 0, got {max_step!r}")
        if max_step < MIN_MAX_STEP:
            raise ValueError(f"max_step = {max_step!r} s is below {MIN_MAX_STEP:g} s, where RK4 is "
                             "already at rounding level; it would only stall the host")
        self.p = p.validated()
        limit = rk4_step_limit(self.p)
        if max_step > limit:
            raise ValueError(f"max_step = {max_step!r} s is beyond the RK4 stability limit "
                             f"{limit:.3g} s of the tangential motion (its fastest mode)")
        self.max_step = float(max_step)
        self.xblock = XBlock(p)
        self._x_acc = self.xblock.accelerations()
        self.mu_s = static_mu(p)
        self.t = 0.0
        self.y = [0.0] * 6
        self.x = [0.0] * 8
        self.modes = [1, 1]
        self.n_substeps = 0
        self.n_events = 0
        self._step_key = None
        self._step_fn = None
        self._last_inputs = None
        self._plans = {}  # exact dt -> _plan(dt)

    # ----------------------------------------------------------------- state
    def set_initial(self, z14, t: float = 0.0):
        """Set the 14-state vector (q1..q7, q1'..q7') and the time."""
        z = [float(v) for v in z14]
        self.y = [z[0], z[1], z[2], z[7], z[8], z[9]]
        self.x = [z[3], z[4], z[5], z[6], z[10], z[11], z[12], z[13]]
        self.t = float(t)
        self.modes = [1, 1]
        self._last_inputs = None

    def state(self):
        """The 14-state vector in the paper's order (q, q')."""
        y, x = self.y, self.x
        return [y[0], y[1], y[2], x[0], x[1], x[2], x[3], y[3], y[4], y[5], x[4], x[5], x[6], x[7]]

    def get_state(self) -> dict:
        """Everything needed to replay bit-identically (plain lists, JSON-serializable)."""
        return {"t": self.t, "y": list(self.y), "x": list(self.x), "modes": list(self.modes),
                "n_substeps": self.n_substeps, "n_events": self.n_events}

    def set_state(self, s: dict):
        self.t = float(s["t"])
        self.y = [float(v) for v in s["y"]]
        self.x = [float(v) for v in s["x"]]
        self.modes = [int(m) for m in s["modes"]]
        self.n_substeps = int(s["n_substeps"])
        self.n_events = int(s["n_events"])
        self._last_inputs = None

    # ----------------------------------------------------------------- modes
    def _stick_force(self, i: int, y) -> float:
        p = self.p
        return p.c2 * (y[3 + i] - y[5]) + p.k2 * (y[i] - y[2])

    def refresh_modes(self, F: float, Omega: float):
        """Make the lining modes consistent with new inputs (called at each step start)."""
        p = self.p
        V = Omega * p.R_E
        y = self.y
        for i in (0, 1):
            v_rel = Omega - y[3 + i] / p.R_E
            mode = self.modes[i]
            if F <= 0.0:  # no clamp force: no friction, nothing to switch
                self.modes[i] = 1 if v_rel >= 0.0 else -1
                continue
            if mode == STICK:
                if abs(y[3 + i] - V) <= 1e-12 * (abs(V) + 1e-3):
                    y[3 + i] = V
                    Freq = self._stick_force(i, y)
                    if abs(Freq) > F * self.mu_s:
                        self.modes[i] = 1 if Freq > 0.0 else -1
                else:  # the disc speed changed under a stuck lining: it slides now
                    self.modes[i] = 1 if v_rel > 0.0 else -1
            elif v_rel * mode > 0.0:
                pass
            elif v_rel == 0.0:
                Freq = self._stick_force(i, y)
                if abs(Freq) <= F * self.mu_s:
                    self.modes[i] = STICK
                else:
                    self.modes[i] = 1 if Freq > 0.0 else -1
            else:
                self.modes[i] = 1 if v_rel > 0.0 else -1

    # ----------------------------------------------------------------- stepping
    def advance(self, dt: float, F: float, Omega: float):
        """Advance all states by dt [s] with clamp force F [N] and disc speed Omega [rad/s] held."""
        if not (dt > 0.0 and math.isfinite(dt)):
            raise IntegrationError(f"communication step must be a finite number > 0, got {dt!r}")
        plan = self._plans.get(dt)
        if plan is None or plan[3] != self.max_step:
            plan = self._plan(dt)
        x_step, n, h, _ = plan
        self.x = x_step(self.x, F)
        self.refresh_modes(F, Omega)
        for _ in range(n):
            self._substep(h, F, Omega)
        self.t += dt
        self._last_inputs = (F, Omega)
        check = sum(self.y) + sum(self.x)
        if check - check != 0.0:  # inf or nan somewhere
            raise IntegrationError(f"the state became non-finite at t = {self.t:.9g} s")

    def _plan(self, dt: float):
        """(x-block step function, number of substeps, substep, max_step) for a step dt [s].

        Cached by the exact dt: hosts pass dt as a difference of time points, a few ulp off
        the nominal step and alternating between a few values; such a step must not get an
        extra substep.
        """
        n = max(1, int(math.ceil(dt / self.max_step - 1e-9)))
        if len(self._plans) > 64:
            self._plans.clear()
        plan = self._plans[dt] = (self.xblock.stepper(dt), n, dt / n, self.max_step)
        return plan

    def _rk4_fn(self, F: float, Omega: float):
        """An RK4 step function y -> y(h) for the current inputs and modes (cached closure)."""
        key = (F, Omega, self.modes[0], self.modes[1])
        if key != self._step_key:
            self._step_key, self._step_fn = key, self._make_rk4(F, Omega)
        return self._step_fn

    def _make_rk4(self, F: float, Omega: float):
        p = self.p
        k2, c2, k6, c6 = p.k2, p.c2, p.k6, p.c6
        im1, im2, imc = 1.0 / p.m1, 1.0 / p.m2, 1.0 / p.mc
        invR, iws, mu_c, dmu, dlt = 1.0 / p.R_E, 1.0 / p.omega_s, p.mu_c, p.delta_mu, p.delta
        exp = math.exp
        s1, s2 = self.modes
        fs1, fs2 = s1 * F, s2 * F

        if dlt == 1.0:
            # s F mu(s v_rel) = s F mu_c + s F dmu exp(g u + c): the exponent is linear in u
            A1, B1, g1, c1 = fs1 * mu_c, fs1 * dmu, s1 * invR * iws, -s1 * Omega * iws
            A2, B2, g2, c2_ = fs2 * mu_c, fs2 * dmu, s2 * invR * iws, -s2 * Omega * iws

            def f(y1, y2, yc, u1, u2, uc):
                a1 = (A1 + B1 * exp(g1 * u1 + c1) - c2 * (u1 - uc) - k2 * (y1 - yc)) * im1 if s1 else 0.0
                a2 = (A2 + B2 * exp(g2 * u2 + c2_) - c2 * (u2 - uc) - k2 * (y2 - yc)) * im2 if s2 else 0.0
                ac = (-c6 * uc + c2 * (u1 + u2 - 2.0 * uc) - k6 * yc + k2 * (y1 + y2 - 2.0 * yc)) * imc
                return a1, a2, ac

            def friction1(u1):
                return A1 + B1 * exp(g1 * u1 + c1)

            def friction2(u2):
                return A2 + B2 * exp(g2 * u2 + c2_)
        else:
            def mu(arg):  # arg = |v_rel| / omega_s, continued smoothly past 0 inside a mode
                return mu_c + dmu * exp(-(max(arg, 0.0) ** dlt))

            def f(y1, y2, yc, u1, u2, uc):
                if s1:
                    a1 = (fs1 * mu(s1 * (Omega - u1 * invR) * iws) - c2 * (u1 - uc) - k2 * (y1 - yc)) * im1
                else:
                    a1 = 0.0
                if s2:
                    a2 = (fs2 * mu(s2 * (Omega - u2 * invR) * iws) - c2 * (u2 - uc) - k2 * (y2 - yc)) * im2
                else:
                    a2 = 0.0
                ac = (-c6 * uc + c2 * (u1 + u2 - 2.0 * uc) - k6 * yc + k2 * (y1 + y2 - 2.0 * yc)) * imc
                return a1, a2, ac

            def friction1(u1):
                return fs1 * mu(s1 * (Omega - u1 * invR) * iws)

            def friction2(u2):
                return fs2 * mu(s2 * (Omega - u2 * invR) * iws)

        def step(y, h):
            y1, y2, yc, u1, u2, uc = y
            hh = 0.5 * h
            a1, a2, ac = f(y1, y2, yc, u1, u2, uc)
            b1, b2, bc = f(y1 + hh * u1, y2 + hh * u2, yc + hh * uc,
                           u1 + hh * a1, u2 + hh * a2, uc + hh * ac)
            U1, U2, UC = u1 + hh * a1, u2 + hh * a2, uc + hh * ac
            d1, d2, dc = f(y1 + hh * U1, y2 + hh * U2, yc + hh * UC,
                           u1 + hh * b1, u2 + hh * b2, uc + hh * bc)
            W1, W2, WC = u1 + hh * b1, u2 + hh * b2, uc + hh * bc
            e1, e2, ec = f(y1 + h * W1, y2 + h * W2, yc + h * WC,
                           u1 + h * d1, u2 + h * d2, uc + h * dc)
            X1, X2, XC = u1 + h * d1, u2 + h * d2, uc + h * dc
            h6 = h / 6.0
            return [y1 + h6 * (u1 + 2.0 * (U1 + W1) + X1),
                    y2 + h6 * (u2 + 2.0 * (U2 + W2) + X2),
                    yc + h6 * (uc + 2.0 * (UC + WC) + XC),
                    u1 + h6 * (a1 + 2.0 * (b1 + d1) + e1),
                    u2 + h6 * (a2 + 2.0 * (b2 + d2) + e2),
                    uc + h6 * (ac + 2.0 * (bc + dc) + ec)]

        def report(y):
            """(y1'', y2'', yc'', Ff1, Ff2) at state y: eq. 1 with this step's friction law."""
            y1, y2, yc, u1, u2, uc = y
            r1 = c2 * (u1 - uc) + k2 * (y1 - yc)  # lining-caliper force on lining 1 (stick force)
            r2 = c2 * (u2 - uc) + k2 * (y2 - yc)
            Ff1, Ff2 = (friction1(u1) if s1 else r1), (friction2(u2) if s2 else r2)
            a1 = (Ff1 - r1) * im1 if s1 else 0.0
            a2 = (Ff2 - r2) * im2 if s2 else 0.0
            ac = (-c6 * uc + c2 * (u1 + u2 - 2.0 * uc) - k6 * yc + k2 * (y1 + y2 - 2.0 * yc)) * imc
            return a1, a2, ac, Ff1, Ff2

        limit = F * self.mu_s

        def holds(y):  # both modes still hold at state y (the fast path of _guards)
            if F <= 0.0:
                return True
            y1, y2, yc, u1, u2, uc = y
            ok1 = (s1 * (Omega - u1 * invR) >= 0.0) if s1 else \
                (abs(c2 * (u1 - uc) + k2 * (y1 - yc)) <= limit)
            if not ok1:
                return False
            return (s2 * (Omega - u2 * invR) >= 0.0) if s2 else \
                (abs(c2 * (u2 - uc) + k2 * (y2 - yc)) <= limit)

        step.holds = holds
        step.report = report
        return step

    def _guards(self, y, F: float, Omega: float):
        """Event functions of the two linings: >= 0 while the current mode holds."""
        p = self.p
        g = []
        for i in (0, 1):
            mode = self.modes[i]
            if F <= 0.0:
                g.append(1.0)
            elif mode == STICK:
                g.append(F * self.mu_s - abs(self._stick_force(i, y)))
            else:
                g.append(mode * (Omega - y[3 + i] / p.R_E))
        return g

    def _substep(self, h: float, F: float, Omega: float):
        step = self._rk4_fn(F, Omega)
        y = self.y
        remaining = h
        for _ in range(MAX_EVENTS_PER_SUBSTEP):
            y_new = step(y, remaining)
            if step.holds(y_new):
                self.y = y_new
                self.n_substeps += 1
                return
            g_new = self._guards(y_new, F, Omega)
            g_old = self._guards(y, F, Omega)
            tau, y_ev = remaining, y_new
            for i in (0, 1):
                if g_new[i] < 0.0:
                    t_i, y_i = self._locate(step, y, remaining, i, max(g_old[i], 0.0), g_new[i],
                                            F, Omega, tau)
                    if t_i < tau or y_ev is y_new:
                        tau, y_ev = t_i, y_i
            y = y_ev
            remaining -= tau
            self.n_events += 1
            self._switch(y, F, Omega)
            if remaining <= EVENT_TIME_TOL:
                self.y = y
                self.n_substeps += 1
                return
            step = self._rk4_fn(F, Omega)
        raise IntegrationError(
            f"stick-slip switching did not settle within one substep at t = {self.t:.9g} s")

    def _locate(self, step, y0, h, i, g0, g1, F, Omega, t_limit):
        """Time (<= h) just past the zero of guard i within a step, and the state there."""
        a, b = 0.0, h
        ga, gb = g0, g1
        yb = None
        side = 0
        for _ in range(100):
            if b - a <= EVENT_TIME_TOL or a >= t_limit:
                break
            t = b - gb * (b - a) / (gb - ga) if gb != ga else 0.5 * (a + b)
            if not (a < t < b):
                t = 0.5 * (a + b)
            yt = step(y0, t)
            gt = self._guards(yt, F, Omega)[i]
            if gt < 0.0:
                b, gb, yb = t, gt, yt
                if side == -1:
                    ga *= 0.5
                side = -1
            else:
                a, ga = t, gt
                if side == 1:
                    gb *= 0.5
                side = 1
        if yb is None:
            yb = step(y0, b)
        return b, yb

    def _switch(self, y, F: float, Omega: float):
        """Apply the mode changes that hold at state y (just past an event)."""
        p = self.p
        V = Omega * p.R_E
        g = self._guards(y, F, Omega)
        for i in (0, 1):
            if g[i] >= 0.0:
                continue
            Freq = self._stick_force(i, y)
            if self.modes[i] != STICK and abs(Freq) <= F * self.mu_s:
                self.modes[i] = STICK
                y[3 + i] = V
            else:
                self.modes[i] = 1 if Freq > 0.0 else -1

    # ----------------------------------------------------------------- outputs
    def outputs(self, F: float, Omega: float) -> list:
        """The output row at the current state, in the order of OUTPUT_NAMES.

        Accelerations [m/s2] (eq. 1), displacements [m], velocities [m/s], friction
        forces Ff1, Ff2 [N] (the stick force for a stuck lining) and mu_i = |Ff_i| / F
        (the Stribeck coefficient at the current slip speed when F = 0), for clamp force
        F [N] and disc speed Omega [rad/s].
        """
        if (F, Omega) != self._last_inputs:  # inputs changed since the last step
            self.refresh_modes(F, Omega)
        a1, a2, ac, Ff1, Ff2 = self._rk4_fn(F, Omega).report(self.y)
        y, x = self.y, self.x
        if F > 0.0:
            mu1, mu2 = abs(Ff1) / F, abs(Ff2) / F
        else:  # no clamp force: the coefficient the linings would mobilize at this slip speed
            p = self.p
            mu1, mu2 = stribeck_mu(Omega - y[3] / p.R_E, p), stribeck_mu(Omega - y[4] / p.R_E, p)
        return [a1, a2, ac, *self._x_acc(x, F),
                y[0], y[1], y[2], x[0], x[1], x[2], x[3], y[3], y[4], y[5], x[4], x[5], x[6], x[7],
                Ff1, Ff2, mu1, mu2]
