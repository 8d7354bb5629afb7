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
import textwrap

from .physics import COORDINATES, Parameters, mass_damping_stiffness, static_mu, stribeck_mu

STICK = 0
"""Mode value of a lining that sticks to the disc; +1 / -1 is the sign of v_rel while sliding."""

EVENT_TIME_TOL = 1e-12
"""Absolute tolerance on the time of a stick/slip event [s]."""

MIN_MAX_STEP = 1e-7
"""Shortest allowed ``max_step`` [s]. RK4 at 1e-6 s is already at rounding level for this
model; shorter substeps buy nothing and would stall the host (1e-12 s: 1e8 substeps per
0.1 ms communication step), so a typo there is refused rather than run."""

MAX_EVENTS_PER_SUBSTEP = 200
"""More mode switches than this within one substep means the switching does not settle."""

OUTPUT_NAMES = (tuple("a_" + q for q in COORDINATES) + COORDINATES
                + tuple("v_" + q for q in COORDINATES) + ("Ff1", "Ff2", "mu1", "mu2"))
"""The order of StickSlipIntegrator.outputs()."""

_INF = math.inf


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


def _affine_rows(A, b, names):
    """Expressions of the rows of A x + b F over the variables `names` of x."""
    rows = []
    for row, g in zip(A, b):
        terms = [f"{a!r} * {names[j]}" for j, a in enumerate(row) if a != 0.0]
        if g != 0.0:
            terms.append(f"{g!r} * F")
        rows.append(" + ".join(terms) or "0.0")
    return rows


def _affine_map(A, b, name: str, then=None):
    """A function (x, F) -> A x + b F (a tuple) with the numbers of A and b compiled in: the
    matrix-vector product unrolled over the unpacked x (the hot path of every communication
    step). With then = (A2, b2) it returns (z, A2 z + b2 F) of z = A x + b F."""
    n = len(A[0])
    names, new = [f"x{j}" for j in range(n)], [f"z{j}" for j in range(len(A))]
    rows = _affine_rows(A, b, names)
    if then is None:
        body = f"    return ({', '.join(rows)},)\n"
    else:
        body = (f"    {', '.join(new)} = {', '.join(rows)}\n"
                f"    return ({', '.join(new)}), ({', '.join(_affine_rows(*then, new))},)\n")
    scope = {}
    exec(compile(f"def affine(x, F):\n    {', '.join(names)}, = x\n" + body, name, "exec"), scope)
    return scope["affine"]


_TRANSITIONS = {}
"""(x-block matrix, step) -> its compiled transition (XBlock.stepper): a pure function of the two,
shared by every integrator of this process (a sweep's runs of one brake: one matrix exponential
instead of one per run)."""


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
        self._key = tuple(tuple(row) for row in A)
        self._cache = {}
        self._acc = None

    def _acceleration_rows(self):
        """(matrix, force column) of the accelerations: rows of the same continuous-time
        matrix the transition is the exponential of."""
        return [row[:8] for row in self._A[4:8]], [row[8] for row in self._A[4:8]]

    def accelerations(self):
        """A function (X, F) -> (x1'', x2'', xc'', xd'') [m/s2] (eq. 1) with the numbers compiled in."""
        if self._acc is None:
            self._acc = _affine_map(*self._acceleration_rows(), "<xacc>")
        return self._acc

    def stepper(self, h: float):
        """A function (X, F) -> (X(t + h), X''(t + h)): Phi(h) X + Gamma(h) F and the
        accelerations there, F held, with the numbers compiled in; cached by h to 12
        significant digits."""
        key = float(f"{h:.12g}")
        fn = self._cache.get(key)
        if fn is None:
            shared = (self._key, key)  # the same x-block and step in another integrator
            fn = _TRANSITIONS.get(shared)
            if fn is None:
                E = _expm([[v * key for v in row] for row in self._A])
                fn = _affine_map([row[:8] for row in E[:8]], [row[8] for row in E[:8]],
                                 "<xblock>", then=self._acceleration_rows())
                if len(_TRANSITIONS) > 64:
                    _TRANSITIONS.clear()
                _TRANSITIONS[shared] = fn
            if len(self._cache) > 16:
                self._cache.clear()
            self._cache[key] = fn
        return fn


# --------------------------------------------------------------------------- generated RK4 steps

CLOSURES = ("step", "holds", "report", "strides", "fuse")
"""What a factory of _rk4_source returns, in this order; the step function carries the others
as attributes (step.holds, ...)."""

_RK4_FACTORIES = {}
"""(mode1, mode2, delta == 1) -> compiled factory of the CLOSURES."""


def _lining_force(i: int, exponential: bool, U: str) -> str:
    """Friction force on sliding lining i at lining velocity U (eq. 7 inside a mode)."""
    if exponential:  # s F mu(s v_rel) = A + B exp(g u + z): the exponent is linear in u
        return f"(A{i} + B{i} * exp(g{i} * {U} + z{i}))"
    return f"(fs{i} * (mu_c + dmu * exp(-(max(q{i} * (Omega - {U} * invR), 0.0) ** dlt))))"


def _rk4_source(s1: int, s2: int, exponential: bool) -> str:
    """Source of a factory whose closures step the y-motion for lining modes s1, s2 (+1/-1
    sliding, 0 stuck), with the numbers of the step (F, Omega and the parameters) bound:

    * ``step(y, h, k=None)``: one classical RK4 step of h [s] from state y;
    * ``holds(y)``: 2 if both modes hold strictly at y, True if they hold, False if not;
    * ``report(y)``: (y1'', y2'', yc'', Ff1, Ff2) at y, the friction forces being the stick
      forces of stuck linings;
    * ``strides(y, h, k, n)``: the common case, a communication step's substeps without
      event, in one call: up to n steps, each from the last one's end, while both modes
      hold strictly at its end (and F > 0); (steps made, end state, report there), the
      state before the first step that would end otherwise;
    * ``fuse(h, xstep)``: one substep, the x-block's transition and the output row in one
      call (advance_outputs' repeated steps).

    Eq. 1's tangential rows are written out for each of the four stages (no function call
    per stage; a stuck lining has no acceleration). The first stage can be passed in (``k``,
    a report of y): the report computes it with the same operations as the stage, so a
    step that reuses the report of its start is bit-identical to one that does not."""
    mode = {1: s1, 2: s2}

    def stage(out, Y, U, pad="        ", force=None):
        """Eq. 1's y-rows at positions Y, velocities U into out1, out2, outc: with r_i the
        force of lining-caliper spring and damper on lining i, m_i y_i'' = Ff_i - r_i and
        m_c y_c'' = r_1 + r_2 - c6 y_c' - k6 y_c (force: also name the Ff_i and r_i)."""
        (Y1, Y2, YC), (U1, U2, UC) = Y, U
        r, f = (("r", "Ff") if force else (out + "r", out + "f"))
        lines = []
        for i, Yi, Ui in ((1, Y1, U1), (2, Y2, U2)):
            lines.append(f"{r}{i} = c2 * ({Ui} - {UC}) + k2 * ({Yi} - {YC})")
            if not mode[i]:  # stuck: no acceleration; the friction force is the stick force
                lines += [f"{f}{i} = {r}{i}"] if force else []
                lines.append(f"{out}{i} = 0.0")
            elif force:
                lines += [f"{f}{i} = {_lining_force(i, exponential, Ui)}",
                          f"{out}{i} = ({f}{i} - {r}{i}) * im{i}"]
            else:
                lines.append(f"{out}{i} = ({_lining_force(i, exponential, Ui)} - {r}{i}) * im{i}")
        lines.append(f"{out}c = ({r}1 + {r}2 - c6 * {UC} - k6 * {YC}) * imc")
        return "".join(f"{pad}{line}\n" for line in lines)

    first = (  # y1 .. uc and the first stage a1, a2, ac: computed, or from k (a report of y)
        "        y1, y2, yc, u1, u2, uc = y\n"
        "        if k is None:\n"
        + stage("a", ("y1", "y2", "yc"), ("u1", "u2", "uc"), pad="            ", force=True)
        + "        else:\n"
        "            a1, a2, ac, _, _ = k\n")
    rk4 = (  # from y1 .. uc and the first stage: the new state as one tuple expression
        "        hh = 0.5 * h\n"
        "        U1 = u1 + hh * a1\n        U2 = u2 + hh * a2\n        UC = uc + hh * ac\n"
        "        P1 = y1 + hh * u1\n        P2 = y2 + hh * u2\n        PC = yc + hh * uc\n"
        + stage("b", ("P1", "P2", "PC"), ("U1", "U2", "UC"))
        + "        W1 = u1 + hh * b1\n        W2 = u2 + hh * b2\n        WC = uc + hh * bc\n"
        "        P1 = y1 + hh * U1\n        P2 = y2 + hh * U2\n        PC = yc + hh * UC\n"
        + stage("d", ("P1", "P2", "PC"), ("W1", "W2", "WC"))
        + "        X1 = u1 + h * d1\n        X2 = u2 + h * d2\n        XC = uc + h * dc\n"
        "        P1 = y1 + h * W1\n        P2 = y2 + h * W2\n        PC = yc + h * WC\n"
        + stage("e", ("P1", "P2", "PC"), ("X1", "X2", "XC"))
        + "        h6 = h / 6.0\n")
    new_state = ("(y1 + h6 * (u1 + 2.0 * (U1 + W1) + X1), y2 + h6 * (u2 + 2.0 * (U2 + W2) + X2),\n"
                 "                yc + h6 * (uc + 2.0 * (UC + WC) + XC), u1 + h6 * (a1 + 2.0 * (b1 + d1) + e1),\n"
                 "                u2 + h6 * (a2 + 2.0 * (b2 + d2) + e2), uc + h6 * (ac + 2.0 * (bc + dc) + ec))")

    def guard(i):  # m_i >= 0 while lining i's mode holds (sliding: the slip speed times the mode)
        if mode[i]:
            slip = f"Omega - u{i} * invR" if mode[i] > 0 else f"u{i} * invR - Omega"
            return f"        m{i} = {slip}\n"
        return f"        m{i} = limit - abs(c2 * (u{i} - uc) + k2 * (y{i} - yc))\n"

    guards = guard(1) + guard(2)
    # strictly: a sliding lining off v_rel = 0 (refresh_modes decides stick or slide there);
    # a stuck lining within the limit (all refresh_modes would check again)
    strict = " and ".join(f"m{i} {'>' if mode[i] else '>='} 0.0" for i in (1, 2))

    report = stage("a", ("y1", "y2", "yc"), ("u1", "u2", "uc"), force=True)
    return (
        "def factory(F, Omega, A1, B1, g1, z1, A2, B2, g2, z2, fs1, fs2, q1, q2, mu_c, dmu, dlt,\n"
        "            invR, k2, c2, k6, c6, im1, im2, imc, limit, exp):\n"
        "    def step(y, h, k=None):\n"
        + first + rk4
        + f"        return {new_state}\n"
        "\n"
        "    def holds(y):\n"
        "        if F <= 0.0:\n"
        "            return True\n"
        "        y1, y2, yc, u1, u2, uc = y\n"
        + guards
        + f"        if {strict}:\n"
        "            return 2\n"
        "        return m1 >= 0.0 and m2 >= 0.0\n"
        "\n"
        "    def report(y):\n"
        "        y1, y2, yc, u1, u2, uc = y\n"
        + report
        + "        return a1, a2, ac, Ff1, Ff2\n"
        "\n"
        "    def strides(y, h, k, n):\n"
        "        # up to n steps from y (k: the report of y, or None) while both modes hold\n"
        "        # strictly at each step's end; stops before the first that ends otherwise (an\n"
        "        # event, a mode only just holding) or at once if F <= 0: (steps, state, report)\n"
        "        if F <= 0.0:\n"
        "            return 0, y, k\n"
        "        y1, y2, yc, u1, u2, uc = y\n"
        "        if k is None:\n"
        + stage("a", ("y1", "y2", "yc"), ("u1", "u2", "uc"), pad="            ", force=True)
        + "        else:\n"
        "            a1, a2, ac, Ff1, Ff2 = k\n"
        "        done = 0\n"
        "        while done < n:\n"
        + textwrap.indent(rk4 + f"        z = {new_state}\n"
                          "        y1, y2, yc, u1, u2, uc = z\n" + guards
                          + f"        if not ({strict}):\n"
                          "            return done, y, (a1, a2, ac, Ff1, Ff2)\n" + report
                          + "        y = z\n        done += 1\n", "    ")
        + "        return done, y, (a1, a2, ac, Ff1, Ff2)\n"
        "\n"
        "    def fuse(h, xstep):\n"
        "        def fused(y, x, k):  # k: the report of y\n"
        + textwrap.indent("        y1, y2, yc, u1, u2, uc = y\n        a1, a2, ac, _, _ = k\n"
                          + rk4 + f"        y1, y2, yc, u1, u2, uc = {new_state}\n" + guards
                          + f"        if not ({strict}):\n            return None\n" + report, "    ")
        + "            X, XA = xstep(x, F)\n"
        "            x1, x2, xc, xd, w1, w2, wc, wd = X\n"
        "            check = ac + x1 + x2 + xc + xd + w1 + w2 + wc + wd\n"
        "            if check - check != 0.0:  # inf or nan\n"
        "                return None\n"
        "            b1, b2, bc, bd = XA\n"
        "            row = [a1, a2, ac, b1, b2, bc, bd, y1, y2, yc, x1, x2, xc, xd,\n"
        "                   u1, u2, uc, w1, w2, wc, wd, Ff1, Ff2, abs(Ff1) / F, abs(Ff2) / F]\n"
        "            return (y1, y2, yc, u1, u2, uc), X, XA, (a1, a2, ac, Ff1, Ff2), row\n"
        "        return fused\n"
        "\n"
        f"    return {', '.join(CLOSURES)}\n")


def _with_speed(y: tuple, i: int, V: float) -> tuple:
    """State y with lining i's (0 or 1) tangential speed set to V [m/s]."""
    return y[:3 + i] + (V,) + y[4 + i:]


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
        y: (y1, y2, yc, y1', y2', yc') tangential states [m, m/s], a tuple: each step makes a
           new one, so what was computed at a state is known to belong to it
        x: (x1, x2, xc, xd, x1', x2', xc', xd') normal states [m, m/s], a tuple
        modes: [mode1, mode2] of the linings: +1/-1 sliding (sign of v_rel), 0 stuck
        t: time [s]
        n_substeps, n_events: work counters
    """

    def __init__(self, p: Parameters, max_step: float = 1e-4):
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
        self.y = (0.0,) * 6
        self.x = (0.0,) * 8
        self.modes = [1, 1]
        self.n_substeps = 0
        self.n_events = 0
        self._step_key = None
        self._step_fn = None
        self._forget_inputs()
        self._plans = {}  # exact dt -> _plan(dt)

    def _forget_inputs(self):
        """Forget the inputs of the last step and what was computed for them."""
        self._last_F = self._last_Omega = self._last_dt = None
        self._settled = None  # (F, Omega, y) after a step that ended strictly inside its modes
        self._report = None  # (y, step function, step.report(y)) computed last
        self._fast = None  # (dt, F, Omega, max_step, fused step, step function) of advance_outputs

    # ----------------------------------------------------------------- state
    def set_initial(self, z14, t: float = 0.0):
        """Set the 14-state vector (q1..q7, q1'..q7') and the time."""
        z = [float(v) for v in z14]
        self.y = (z[0], z[1], z[2], z[7], z[8], z[9])
        self.x = (z[3], z[4], z[5], z[6], z[10], z[11], z[12], z[13])
        self.t = float(t)
        self.modes = [1, 1]
        self._forget_inputs()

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
        self.y = tuple(float(v) for v in s["y"])
        self.x = tuple(float(v) for v in s["x"])
        self.modes = [int(m) for m in s["modes"]]
        self.n_substeps = int(s["n_substeps"])
        self.n_events = int(s["n_events"])
        self._forget_inputs()

    # ----------------------------------------------------------------- modes
    def _stick_force(self, i: int, y) -> float:
        p = self.p
        return p.c2 * (y[3 + i] - y[5]) + p.k2 * (y[i] - y[2])

    def refresh_modes(self, F: float, Omega: float):
        """Make the lining modes consistent with new inputs (called at each step start)."""
        self._settled = None  # whatever a step settled was for the modes before this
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
                    if y[3 + i] != V:
                        self.y = y = _with_speed(y, i, V)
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
        if not 0.0 < dt < _INF:
            raise IntegrationError(f"communication step must be a finite number > 0, got {dt!r}")
        plan = self._plans.get(dt)
        if plan is None or plan[3] != self.max_step:
            plan = self._plan(dt)
        x_step, n, h, _ = plan
        self.x, self._x_acc_now = x_step(self.x, F)
        settled = self._settled
        if settled is None or settled[2] is not self.y or settled[0] != F or settled[1] != Omega:
            self.refresh_modes(F, Omega)
        step = self._rk4_fn(F, Omega)
        settled = False
        left = n
        while left:
            y, known = self.y, self._report  # known: (state, step function, report there)
            # the substeps without event in one call
            done, y, k = step.strides(y, h, known[2] if known is not None and known[0] is y
                                      and known[1] is step else None, left)
            if done:
                self.y, self._report = y, (y, step, k)
                self.n_substeps += done
                settled = True
                left -= done
            if left:  # an event within the next substep, a mode only just holding, or F <= 0
                settled = self._substep(h, F, Omega)
                step = self._rk4_fn(F, Omega)
                left -= 1
        # a step that ended with every mode strictly holding leaves nothing for
        # refresh_modes to change while the inputs stay the same
        self._settled = (F, Omega, self.y) if settled else None
        self.t += dt
        self._last_F, self._last_Omega = F, Omega
        check = sum(self.y) + sum(self.x)
        if check - check != 0.0:  # inf or nan somewhere
            raise IntegrationError(f"the state became non-finite at t = {self.t:.9g} s")

    def advance_outputs(self, dt: float, F: float, Omega: float) -> list:
        """advance(dt, F, Omega), then outputs(F, Omega), in one call: a communication step.

        A step like the last one (the same dt, inputs and max_step, one substep, the last
        step ended with every mode strictly holding) runs as one generated function (the
        ``fuse`` of the RK4 closures, with the x-block's transition), bit-identical to
        advance() and outputs(). Anything else, or a step with an event, takes advance()."""
        fast, known = self._fast, self._report
        if (fast is not None and fast[0] == dt and fast[1] == F and fast[2] == Omega
                and fast[3] == self.max_step and known[0] is self.y and known[1] is fast[5]):
            got = fast[4](self.y, self.x, known[2])
            if got is not None:
                self.y, self.x, self._x_acc_now, report, row = got
                self._report = (self.y, fast[5], report)
                self.t += dt
                self.n_substeps += 1
                return row
        # inputs that change every step (a ramp, a co-simulation) never reach the fused
        # step: it is made only once a step repeats the last one's step and inputs
        repeated = dt == self._last_dt and F == self._last_F and Omega == self._last_Omega
        self.advance(dt, F, Omega)
        row = self.outputs(F, Omega)
        self._last_dt = dt
        x_step, n, h, _ = self._plans[dt]
        if repeated and self._settled is not None and n == 1:  # the next step like this is fused
            step = self._report[1]
            self._fast = (dt, F, Omega, self.max_step, step.fuse(h, x_step), step)
        else:
            self._fast = None
        return row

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
        """The RK4 step of the current modes (see _rk4_source) with this step's numbers bound."""
        p = self.p
        s1, s2 = self.modes
        exponential = p.delta == 1.0
        pattern = (s1, s2, exponential)
        factory = _RK4_FACTORIES.get(pattern)
        if factory is None:
            scope = {}
            exec(compile(_rk4_source(*pattern), f"<rk4 modes {s1} {s2}>", "exec"), scope)
            factory = _RK4_FACTORIES[pattern] = scope["factory"]
        invR, iws = 1.0 / p.R_E, 1.0 / p.omega_s
        fs1, fs2 = s1 * F, s2 * F
        closures = factory(
            F, Omega,
            fs1 * p.mu_c, fs1 * p.delta_mu, s1 * invR * iws, -s1 * Omega * iws,
            fs2 * p.mu_c, fs2 * p.delta_mu, s2 * invR * iws, -s2 * Omega * iws,
            fs1, fs2, s1 * iws, s2 * iws, p.mu_c, p.delta_mu, p.delta,
            invR, p.k2, p.c2, p.k6, p.c6, 1.0 / p.m1, 1.0 / p.m2, 1.0 / p.mc,
            F * self.mu_s, math.exp)
        step = closures[0]
        for name, fn in zip(CLOSURES[1:], closures[1:]):
            setattr(step, name, fn)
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

    def _substep(self, h: float, F: float, Omega: float) -> bool:
        """One substep of h [s] with its stick/slip events located; True if it ended with
        every mode strictly holding (and F > 0). (The common case, no event, is advance's.)"""
        step = self._rk4_fn(F, Omega)
        y = self.y
        known = self._report
        k = known[2] if known is not None and known[0] is y and known[1] is step else None
        remaining = h
        for _ in range(MAX_EVENTS_PER_SUBSTEP):
            y_new = step(y, remaining, k)
            k = None
            ok = step.holds(y_new)
            if ok:
                self.y = y_new
                self.n_substeps += 1
                return ok == 2
            g_new = self._guards(y_new, F, Omega)
            g_old = self._guards(y, F, Omega)
            tau, y_ev = remaining, y_new
            for i in (0, 1):
                if g_new[i] < 0.0:
                    t_i, y_i = self._locate(step, y, remaining, i, max(g_old[i], 0.0), g_new[i],
                                            F, Omega, tau)
                    if t_i < tau or y_ev is y_new:
                        tau, y_ev = t_i, y_i
            remaining -= tau
            self.n_events += 1
            y = self._switch(y_ev, F, Omega)
            if remaining <= EVENT_TIME_TOL:
                self.y = y
                self.n_substeps += 1
                return False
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
        """Apply the mode changes that hold at state y (just past an event); return the state
        with the speed of a lining that sticks now set to the disc surface speed."""
        p = self.p
        V = Omega * p.R_E
        g = self._guards(y, F, Omega)
        for i in (0, 1):
            if g[i] >= 0.0:
                continue
            Freq = self._stick_force(i, y)
            if self.modes[i] != STICK and abs(Freq) <= F * self.mu_s:
                self.modes[i] = STICK
                y = _with_speed(y, i, V)
            else:
                self.modes[i] = 1 if Freq > 0.0 else -1
        return y

    # ----------------------------------------------------------------- outputs
    def outputs(self, F: float, Omega: float) -> list:
        """The output row at the current state, in the order of OUTPUT_NAMES.

        Accelerations [m/s2] (eq. 1), displacements [m], velocities [m/s], friction
        forces Ff1, Ff2 [N] (the stick force for a stuck lining) and mu_i = |Ff_i| / F
        (the Stribeck coefficient at the current slip speed when F = 0), for clamp force
        F [N] and disc speed Omega [rad/s].
        """
        y, x = self.y, self.x
        if F != self._last_F or Omega != self._last_Omega:  # inputs changed since the last step
            self.refresh_modes(F, Omega)
            y, x_acc = self.y, self._x_acc(x, F)
        else:
            x_acc = self._x_acc_now  # computed by the step, F held
        step = self._rk4_fn(F, Omega)
        known = self._report
        if known is not None and known[0] is y and known[1] is step:
            a1, a2, ac, Ff1, Ff2 = known[2]
        else:
            a1, a2, ac, Ff1, Ff2 = report = step.report(y)
            self._report = (y, step, report)  # the next step's first stage
        if F > 0.0:
            mu1, mu2 = abs(Ff1) / F, abs(Ff2) / F
        else:  # no clamp force: the coefficient the linings would mobilize at this slip speed
            p = self.p
            mu1, mu2 = stribeck_mu(Omega - y[3] / p.R_E, p), stribeck_mu(Omega - y[4] / p.R_E, p)
        return [a1, a2, ac, *x_acc,
                y[0], y[1], y[2], x[0], x[1], x[2], x[3], y[3], y[4], y[5], x[4], x[5], x[6], x[7],
                Ff1, Ff2, mu1, mu2]
