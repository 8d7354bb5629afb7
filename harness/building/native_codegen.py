"""Generate the C model of the native twin from the Python model itself (one model, not two).

The twin's C equations are not written by hand: this module runs the functions of
``discbrake7dof.physics`` (and the RK4 closures that ``discbrake7dof.stepper`` generates
for each pair of lining modes) on symbolic numbers (``Sym``) and records every
floating-point operation they do, in the order Python does it, as one C statement each
(single assignment). So the C code does the same IEEE operations as the Python code,
rounding step for rounding step, and a change to physics.py or stepper.py changes the C
twin at its next build (``native_build``); nothing is copied.

* Arithmetic (+ - * / ** unary -, abs) on a Sym emits a statement and returns a new Sym.
* ``math.exp``, ``math.copysign``, ``math.sqrt`` are the C library's (the functions run with
  their module's globals rebound so that ``math`` is this module's ``SymMath``).
* A comparison or truth test on a Sym is a branch: the function is run once per path
  (depth first), and the C function tries the paths in turn, each guarded by the
  outcomes of its comparisons (``if (!(cond)) goto next_path;``).
* ``max``/``abs`` inside the stepper's generated RK4 source are given as selects (no
  branch per stage), with Python's semantics (``max(a, b)`` is ``b if b > a else a``).

The generated functions take the parameters as ``const dbk_params *p`` (the field names of
``physics.Parameters``), and write their results through pointer arguments.
"""
from __future__ import annotations

import itertools
import math
import re
import types
from dataclasses import fields

# ---------------------------------------------------------------------------- the tracer


class _Trace:
    """The statements of one path through a traced function, and its branch decisions."""

    def __init__(self, decisions):
        self.lines: list[str] = []
        self.decisions = list(decisions)  # outcomes to take, in order (then False)
        self.taken: list[bool] = []
        self.counter = itertools.count()
        self.exit_label: str | None = None

    def temp(self, expr: str) -> "Sym":
        name = f"t{next(self.counter)}"
        self.lines.append(f"const double {name} = {expr};")
        return Sym(name, self)

    def branch(self, cond: str) -> bool:
        k = len(self.taken)
        outcome = self.decisions[k] if k < len(self.decisions) else False
        self.taken.append(outcome)
        self.lines.append(f"if ({'!' if outcome else ''}({cond})) goto {self.exit_label};")
        return outcome


def c_literal(value) -> str:
    """A C double literal that reads back as exactly `value`."""
    if isinstance(value, bool):
        raise TypeError("a boolean in arithmetic")
    v = float(value)
    if not math.isfinite(v):
        return "INFINITY" if v > 0 else ("-INFINITY" if v < 0 else "NAN")
    text = repr(v)
    return text if any(c in text for c in ".en") else text + ".0"


class Sym:
    """A double in the generated C code: a name (a temporary, an argument) and its trace."""

    __slots__ = ("name", "trace")

    def __init__(self, name: str, trace: _Trace):
        self.name, self.trace = name, trace

    # arithmetic: one statement each, in Python's evaluation order
    @staticmethod
    def _c(v) -> str:
        return v.name if isinstance(v, Sym) else c_literal(v)

    def _op(self, a, op, b):
        return self.trace.temp(f"{self._c(a)} {op} {self._c(b)}")

    def __add__(self, o): return self._op(self, "+", o)
    def __radd__(self, o): return self._op(o, "+", self)
    def __sub__(self, o): return self._op(self, "-", o)
    def __rsub__(self, o): return self._op(o, "-", self)
    def __mul__(self, o): return self._op(self, "*", o)
    def __rmul__(self, o): return self._op(o, "*", self)
    def __truediv__(self, o): return self._op(self, "/", o)
    def __rtruediv__(self, o): return self._op(o, "/", self)
    def __neg__(self): return self.trace.temp(f"-{self.name}")
    def __pos__(self): return self
    def __abs__(self): return self.trace.temp(f"fabs({self.name})")

    def __pow__(self, o):
        return self.trace.temp(f"pow({self.name}, {self._c(o)})")

    def __rpow__(self, o):
        return self.trace.temp(f"pow({self._c(o)}, {self.name})")

    # comparisons and truth tests: branches
    def _cmp(self, op, o):
        return self.trace.branch(f"{self.name} {op} {self._c(o)}")

    def __eq__(self, o): return self._cmp("==", o)
    def __ne__(self, o): return self._cmp("!=", o)
    def __lt__(self, o): return self._cmp("<", o)
    def __le__(self, o): return self._cmp("<=", o)
    def __gt__(self, o): return self._cmp(">", o)
    def __ge__(self, o): return self._cmp(">=", o)
    def __bool__(self): return self.trace.branch(f"{self.name} != 0.0")
    __hash__ = None

    def __float__(self):
        raise TypeError(f"a symbolic number ({self.name}) cannot become a Python float")


class SymMath:
    """The part of the math module the model uses, for symbolic arguments."""

    pi, inf, e = math.pi, math.inf, math.e

    @staticmethod
    def _call(fn, *args):
        tr = next(a.trace for a in args if isinstance(a, Sym))
        return tr.temp(f"{fn}({', '.join(Sym._c(a) for a in args)})")

    @classmethod
    def _unary(cls, fn, c_fn):
        def f(x):
            return cls._call(c_fn, x) if isinstance(x, Sym) else fn(x)
        return f

    exp = None
    sqrt = None
    log2 = None

    @classmethod
    def copysign(cls, a, b):
        if isinstance(a, Sym) or isinstance(b, Sym):
            return cls._call("copysign", a, b)
        return math.copysign(a, b)

    @staticmethod
    def isfinite(x):
        if isinstance(x, Sym):
            return x.trace.branch(f"isfinite({x.name})")
        return math.isfinite(x)


SymMath.exp = staticmethod(SymMath._unary(math.exp, "exp"))
SymMath.sqrt = staticmethod(SymMath._unary(math.sqrt, "sqrt"))
SymMath.log2 = staticmethod(SymMath._unary(math.log2, "log2"))


def sym_max(a, b):
    """Python's max(a, b) (b if b > a else a) as a C select: no branch in the trace."""
    if not isinstance(a, Sym) and not isinstance(b, Sym):
        return max(a, b)
    tr = a.trace if isinstance(a, Sym) else b.trace
    return tr.temp(f"({Sym._c(b)} > {Sym._c(a)}) ? {Sym._c(b)} : {Sym._c(a)}")


def sym_abs(a):
    return abs(a)


def rebind(module, **overrides) -> types.SimpleNamespace:
    """The functions of `module` with globals where math is SymMath (and `overrides`): every
    call between them stays symbolic."""
    g = dict(vars(module))
    g["math"] = SymMath
    ns = {}
    for name, obj in vars(module).items():
        if isinstance(obj, types.FunctionType) and obj.__module__ == module.__name__:
            ns[name] = types.FunctionType(obj.__code__, g, obj.__name__, obj.__defaults__,
                                          obj.__closure__)
    g.update(ns)
    g.update(overrides)
    return types.SimpleNamespace(globals=g, **ns)


# ---------------------------------------------------------------------------- emitting C

def _flatten(value):
    """The leaves (Sym or numbers) of a nested result, in order."""
    if isinstance(value, (list, tuple)):
        out = []
        for v in value:
            out.extend(_flatten(v))
        return out
    return [value]


def c_function(name: str, args: str, run, n_out: int | None = None, comment: str = "") -> str:
    """C source of `static void name(args, double *out)` from `run(trace)`, which calls the
    traced Python function with Syms of that trace and returns its (nested) result; the
    leaves of the result go to out[0..]. Every branch path is tried in turn."""
    paths = []
    prefix: list[bool] = []
    while True:
        tr = _Trace(prefix)
        tr.exit_label = f"path{len(paths) + 1}"
        result = _flatten(run(tr))
        paths.append((tr, result))
        taken = tr.taken
        # next path: flip the last False decision, drop the rest
        while taken and taken[-1]:
            taken.pop()
        if not taken:
            break
        prefix = taken[:-1] + [True]
        if len(paths) > 64:
            raise RuntimeError(f"{name}: too many branch paths to generate")
    if n_out is not None and any(len(r) != n_out for _, r in paths):
        raise RuntimeError(f"{name}: a path returns {[len(r) for _, r in paths]} values, not {n_out}")
    body = [f"    (void){a.split()[-1].lstrip('*')};" for a in args.split(", ")]
    last_used = False
    for k, (tr, result) in enumerate(paths):
        used = any(line.endswith(f"goto path{k + 1};") for line in tr.lines)
        last_used = used
        lines = _live(tr.lines + [f"out[{i}] = {Sym._c(v)};" for i, v in enumerate(result)]) \
            + ["return;"]
        if k > 0:
            body.append(f"path{k}:;")
        body.append("    {")
        body.extend("        " + line for line in lines)
        body.append("    }")
        if not used and k + 1 < len(paths):
            raise RuntimeError(f"{name}: path {k} has no exit")
    doc = f"/* {comment} */\n" if comment else ""
    # the last path's exits (there are none) and labels only where jumped to
    text = "\n".join(body)
    tail = (f"path{len(paths)}:;\n    out[0] = NAN; /* unreachable: every path returns */\n"
            if last_used else "")
    return f"{doc}DBK_GEN void {name}({args}, double *out) {{\n{text}\n{tail}}}\n"


_DECL = re.compile(r"^const double (t\d+) = ")
_IDENT = re.compile(r"\bt\d+\b")


def _live(lines: list) -> list:
    """lines without the temporaries nothing uses (their operations have no effect)."""
    keep, needed = [], set()
    for line in reversed(lines):
        m = _DECL.match(line)
        if m and m.group(1) not in needed:
            continue
        keep.append(line)
        needed.update(_IDENT.findall(line[m.end():] if m else line))
    return keep[::-1]


def sym_args(trace: _Trace, names) -> list:
    return [Sym(n, trace) for n in names]


def sym_parameters(physics, trace: _Trace):
    """A physics.Parameters whose every field is the Sym ``p->name``."""
    return physics.Parameters(**{f.name: Sym(f"p->{f.name}", trace)
                                 for f in fields(physics.Parameters)})


# ---------------------------------------------------------------------------- the model

def generate(physics, stepper) -> str:
    """The C source of the generated model part (dbk_model_gen.c), from the physics and
    stepper modules given (those of the sources being built)."""
    P = rebind(physics, solve=_sym_solve)
    par_names = [f.name for f in fields(physics.Parameters)]
    out = []
    out.append("/* GENERATED by harness/building/native_codegen.py from discbrake7dof/physics.py\n"
               " * and discbrake7dof/stepper.py: do not edit (rebuild the native FMU). */\n")
    out.append("typedef struct {\n" + "".join(f"    double {n};\n" for n in par_names)
               + "} dbk_params;\n")
    out.append(f"#define DBK_N_PARAMS {len(par_names)}\n")
    out.append(_coordinates_c(physics))
    out.append(_solve_c())
    PA = "const dbk_params *p"

    def fn(name, argnames, call, n_out=None, comment=""):
        def run(tr):
            p = sym_parameters(physics, tr)
            return call(p, *sym_args(tr, argnames))
        args = ", ".join([PA] + [f"double {a}" for a in argnames])
        out.append(c_function(name, args, run, n_out, comment))

    fn("gen_stribeck_mu", ["slip"], lambda p, s: P.stribeck_mu(s, p), 1, "physics.stribeck_mu")
    fn("gen_static_mu", ["unused"], lambda p, _: P.static_mu(p), 1, "physics.static_mu")
    fn("gen_friction_force", ["F", "Omega", "v_y"], lambda p, *a: P.friction_force(*a, p), 1,
       "physics.friction_force")
    fn("gen_clamp_force", ["pressure"], lambda p, x: P.clamp_force(x, p), 1, "physics.clamp_force")
    fn("gen_brake_torque", ["Ff1", "Ff2"], lambda p, a, b: P.brake_torque(a, b, p), 1,
       "physics.brake_torque")
    fn("gen_y_accelerations", ["y1", "y2", "yc", "u1", "u2", "uc", "Ff1", "Ff2"],
       lambda p, *a: P.y_accelerations(*a, p), 3, "physics.y_accelerations")
    fn("gen_x_accelerations", ["x1", "x2", "xc", "xd", "w1", "w2", "wc", "wd", "F"],
       lambda p, *a: P.x_accelerations(*a, p), 4, "physics.x_accelerations")
    fn("gen_stick_force", ["y_i", "yc", "u_i", "uc", "a_i", "m_i"],
       lambda p, *a: P.stick_force(*a, p), 1, "physics.stick_force")
    z = [f"z{i}" for i in range(14)]
    fn("gen_rhs", z + ["F", "Omega"], lambda p, *a: P.rhs(list(a[:14]), a[14], a[15], p), 14,
       "physics.rhs")
    fn("gen_equilibrium", ["F", "Omega"], lambda p, F, W: P.equilibrium(F, W, p), 14,
       "physics.equilibrium")
    fn("gen_negative_damping", ["F", "Omega"], lambda p, F, W: P.negative_damping(F, W, p), 1,
       "physics.negative_damping")
    fn("gen_mass_damping_stiffness", ["F", "Omega"],
       lambda p, F, W: P.mass_damping_stiffness(F, W, p), 7 + 49 + 49,
       "physics.mass_damping_stiffness: M[7], C[7][7], K[7][7]")
    fn("gen_jacobian", ["F", "Omega"], lambda p, F, W: P.jacobian(F, W, p), 196, "physics.jacobian")

    S = rebind(stepper, math=SymMath, mass_damping_stiffness=P.mass_damping_stiffness,
               static_mu=P.static_mu, stribeck_mu=P.stribeck_mu)
    fn("gen_rk4_step_limit", ["unused"], lambda p, _: S.rk4_step_limit(p), 1,
       "stepper.rk4_step_limit")
    out.append(_xblock_c(stepper, S, physics))
    out.append(_rk4_c(stepper, S, physics))
    return "\n".join(out)


def _coordinates_c(physics) -> str:
    """The names of the coordinates (physics.COORDINATES) and of the mass parameter of each
    (the diagonal of physics.mass_damping_stiffness's M), for the C's messages."""
    tr = _Trace([])
    M = rebind(physics).mass_damping_stiffness(Sym("F", tr), Sym("Omega", tr),
                                               sym_parameters(physics, tr))
    masses = [m.name.removeprefix("p->") for m in M[0]]
    if len(masses) != len(physics.COORDINATES) or not all(n.isidentifier() for n in masses):
        raise RuntimeError(f"the masses of the coordinates are not parameters: {masses}")
    return ("static const char *const dbk_coordinates[%d] = {%s};\n"
            "static const char *const dbk_mass_names[%d] = {%s};\n"
            % (len(masses), ", ".join(f'"{c}"' for c in physics.COORDINATES),
               len(masses), ", ".join(f'"{n}"' for n in masses)))


def _sym_solve(A, b):
    """physics.solve for a traced call: C's dbk_solve on the traced matrix (numbers at run
    time; the same elimination with partial pivoting)."""
    leaves = [v for row in A for v in row] + list(b)
    tr = next(v.trace for v in leaves if isinstance(v, Sym))
    n = len(b)
    k = next(tr.counter)
    tr.lines.append(f"double sa{k}[{n * n}] = {{{', '.join(Sym._c(v) for row in A for v in row)}}};")
    tr.lines.append(f"double sb{k}[{n}] = {{{', '.join(Sym._c(v) for v in b)}}};")
    tr.lines.append(f"double sx{k}[{n}];")
    tr.lines.append(f"dbk_solve({n}, sa{k}, sb{k}, sx{k});")
    return [Sym(f"sx{k}[{i}]", tr) for i in range(n)]


def _solve_c() -> str:
    """physics.solve (Gaussian elimination, partial pivoting, first largest pivot) in C; a
    singular matrix gives NaN (the caller refuses a non-finite start)."""
    return """
static void dbk_solve(int n, double *M, double *b, double *x) {
    for (int k = 0; k < n; k++) {
        int piv = k;
        for (int r = k + 1; r < n; r++)
            if (fabs(M[r * n + k]) > fabs(M[piv * n + k])) piv = r;
        if (M[piv * n + k] == 0.0) { for (int i = 0; i < n; i++) x[i] = NAN; return; }
        if (piv != k) {
            for (int c = 0; c < n; c++) { double t = M[k * n + c]; M[k * n + c] = M[piv * n + c]; M[piv * n + c] = t; }
            double t = b[k]; b[k] = b[piv]; b[piv] = t;
        }
        for (int r = k + 1; r < n; r++) {
            double f = M[r * n + k] / M[k * n + k];
            if (f != 0.0) {
                for (int c = k; c < n; c++) M[r * n + c] -= f * M[k * n + c];
                b[r] -= f * b[k];
            }
        }
    }
    for (int k = n - 1; k >= 0; k--) {
        double s = 0.0;
        for (int c = k + 1; c < n; c++) s += M[k * n + c] * x[c];
        x[k] = (b[k] - s) / M[k * n + k];
    }
}
"""


def _xblock_c(stepper, S, physics) -> str:
    """stepper.XBlock's continuous-time 9x9 matrix (x-block with the clamp-force column)."""
    init = types.FunctionType(stepper.XBlock.__init__.__code__, S.globals)

    def run(tr):
        obj = object.__new__(stepper.XBlock)
        init(obj, sym_parameters(physics, tr))
        return obj._A
    return c_function("gen_xblock_matrix", "const dbk_params *p", run, 81,
                      "stepper.XBlock: the 9x9 matrix [[A_x, b], [0, 0]] of the x-motion")


def _rk4_c(stepper, S, physics) -> str:
    """The RK4 step and report of each lining-mode pair, from stepper._rk4_source, and the
    numbers bound for a step (stepper.StickSlipIntegrator._make_rk4)."""
    names = ["F", "Omega", "A1", "B1", "g1", "z1", "A2", "B2", "g2", "z2", "fs1", "fs2", "q1", "q2",
             "mu_c", "dmu", "dlt", "invR", "k2", "c2", "k6", "c6", "im1", "im2", "imc", "limit"]
    n_coef = len(names)
    chunks = [f"#define DBK_N_COEF {n_coef}\n"]
    # the coefficients: _make_rk4 run with a recording factory
    make = S.globals["StickSlipIntegrator"]._make_rk4
    for exponential in (True, False):
        for s1, s2 in itertools.product((-1, 0, 1), repeat=2):
            def run_coef(tr, s1=s1, s2=s2, exponential=exponential):
                got = []

                def factory(*args):
                    got.extend(args[:-1])
                    return tuple(types.SimpleNamespace() for _ in stepper.CLOSURES)
                g = dict(S.globals)
                g["_RK4_FACTORIES"] = {(s1, s2, exponential): factory}
                fake = types.SimpleNamespace(p=sym_parameters(physics, tr), modes=[s1, s2],
                                             mu_s=Sym("mu_s", tr))
                F, W = Sym("F", tr), Sym("Omega", tr)
                # p.delta == 1.0 is decided by the pattern here, at run time by the caller
                g_p = fake.p
                fake.p = physics.Parameters(**{**{f.name: getattr(g_p, f.name)
                                                  for f in fields(physics.Parameters)},
                                               "delta": 1.0 if exponential else _NotOne(tr)})
                types.FunctionType(make.__code__, g)(fake, F, W)
                return [tr.temp("p->delta") if isinstance(v, _NotOne) else v for v in got]
            tag = f"{'e' if exponential else 'p'}{s1 + 1}{s2 + 1}"
            chunks.append(c_function(f"gen_coef_{tag}", "const dbk_params *p, double mu_s, "
                                     "double F, double Omega", run_coef, n_coef,
                                     f"stepper._make_rk4, modes {s1} {s2}, delta "
                                     f"{'== 1' if exponential else '!= 1'}"))
            src = stepper._rk4_source(s1, s2, exponential)

            def closures(tr):
                scope = {"max": sym_max, "abs": sym_abs}
                exec(compile(src, f"<rk4 {tag}>", "exec"), scope)
                return scope["factory"](*sym_args(tr, [f"c[{i}]" for i in range(n_coef)]), SymMath.exp)

            def run_step(tr):
                step = closures(tr)[stepper.CLOSURES.index("step")]
                return step(tuple(sym_args(tr, [f"y[{i}]" for i in range(6)])), Sym("h", tr))

            def run_report(tr):
                report = closures(tr)[stepper.CLOSURES.index("report")]
                return report(tuple(sym_args(tr, [f"y[{i}]" for i in range(6)])))
            chunks.append(c_function(f"gen_rk4_{tag}", "const double *c, const double *y, double h",
                                     run_step, 6, f"RK4 step of stepper._rk4_source({s1}, {s2}, "
                                     f"{exponential})"))
            chunks.append(c_function(f"gen_report_{tag}", "const double *c, const double *y",
                                     run_report, 5, f"report (y1'', y2'', yc'', Ff1, Ff2) of "
                                     f"stepper._rk4_source({s1}, {s2}, {exponential})"))
    table = []
    for kind in ("coef", "rk4", "report"):
        rows = [f"gen_{kind}_{e}{a}{b}" for e in "ep" for a in "012" for b in "012"]
        ctype = {"coef": "void (*const gen_{0}_table[18])(const dbk_params *, double, double, double, double *)",
                 "rk4": "void (*const gen_{0}_table[18])(const double *, const double *, double, double *)",
                 "report": "void (*const gen_{0}_table[18])(const double *, const double *, double *)"}[kind]
        table.append(f"static {ctype.format(kind)} = {{\n    " + ", ".join(rows) + "};\n")
    chunks.append("/* index: 9 * (delta != 1) + 3 * (mode1 + 1) + (mode2 + 1) */\n" + "".join(table))
    return "\n".join(chunks)


class _NotOne:
    """p.delta in a trace where it is not 1 (its comparison with 1.0 is False)."""

    def __init__(self, tr):
        self.tr = tr

    def __eq__(self, other):
        if other == 1.0:
            return False
        raise TypeError("delta compared with something other than 1.0")

    __hash__ = None
