"""Monte Carlo uncertainty of the stability map: what the Stribeck fit's standard errors do.

The paper fits mu_c, Delta mu and v_s with standard errors (0.00278, 0.00230,
10.03653 rpm; physics.FIT_STANDARD_ERROR). This module samples those three from
independent normal distributions (the paper gives no covariance), and per (clamp
force, disc speed) cell counts the samples whose linearization is unstable: a
probability of instability with a Wilson score confidence interval.

How it stays fast and exact
---------------------------
The 14x14 Jacobian is block diagonal after a permutation: the x-motion (rows/cols
3-6, 10-13) does not contain F, Omega or the friction parameters and is stable; the
y-motion (rows/cols 0, 1, 2, 7, 8, 9) contains them only through the negative
damping n = dFf/dy' on the two linings (physics.negative_damping), which is linear
in F. So the y-block is ``A_y(n) = A0 + n * D`` with A0, D taken from
physics.jacobian (never re-derived here) and ``n = F * n1(Omega, p)``. Thousands of
samples x 72 cells are then stacked 6x6 matrices for one batched np.linalg.eigvals.

The same structure gives the critical clamp force of every sample in closed form:
the y-block turns unstable at one critical negative damping n* (found once with
brentq on the growth rate of A_y(n)), so F_crit(Omega, p) = n* / n1(Omega, p). The
deterministic boundary and the local sensitivities use the project's one critical force
(harness.analysis.boundary.critical_force: brentq on the full 14x14 spectrum of
harness.analysis.linear) instead, which cross-checks the shortcut. A sample that never
turns unstable has F_crit = math.inf, the same convention.

Note that mu_c does not enter the linearization at all (only the equilibrium):
its sensitivity is exactly zero and varying it cannot change a verdict.

Work is chunked over samples and mapped through harness.simulation.engine, so it runs in
local processes or on Dask. All random numbers are drawn in the calling process
from one seeded numpy Generator, so the numbers do not depend on the engine, the
number of workers or the chunk size.
"""
from __future__ import annotations

import functools
import math
import re
from dataclasses import dataclass, field
from typing import Mapping, Sequence

import numpy as np
from scipy.optimize import brentq
from scipy.stats import norm

from discbrake7dof import physics
from discbrake7dof.physics import DEFAULT as PAPER, FIT_STANDARD_ERROR, RPM, Parameters

from harness.analysis import linear
from harness.analysis import verdict as V
from harness.analysis.boundary import critical_force
from harness.errors import UsageError
from harness.paper import PAPER_FORCES, PAPER_SPEEDS, comparable, paper_count

#: the parameters of the paper's Stribeck fit, in the fixed order of the random draws
FIT_PARAMETERS = tuple(FIT_STANDARD_ERROR)  # ("mu_c", "delta_mu", "omega_s")

#: state indices of the tangential (y) block: y1, y2, yc, y1', y2', yc'
Y_INDEX = (0, 1, 2, 7, 8, 9)
#: state indices of the normal (x) block
X_INDEX = (3, 4, 5, 6, 10, 11, 12, 13)

#: largest number of stacked 6x6 matrices per np.linalg.eigvals call (memory bound)
_BATCH = 150_000
#: rows of standard normals drawn per call (a signal is acted on between two calls: one
#: call for 2e8 samples ran 10 s in C, past a SIGTERM)
_DRAW_BLOCK = 1_000_000

#: bytes a Monte Carlo holds per sample [B]: the three draws, the standard normals they came
#: from and the chunks' copies of them, with one more array of temporaries (4 x 3 x 8 B)
BYTES_PER_SAMPLE = 96
#: ... and per sample and speed [B]: the critical force in the chunks' results, in the joined
#: array and in one temporary of its statistics (3 x 8 B). Measured: ~220 B per sample on the
#: paper's 8 speeds (maxrss of 5e4 and 2.5e5 samples), against 96 + 8 x 24 = 288 B here
BYTES_PER_SAMPLE_SPEED = 24
#: bytes per (sample, cell) of a chunk being worked on [B]: negative damping, growth rate,
#: counts and masks (5 x 8 B and bytes of masks), one chunk per worker at a time
BYTES_PER_CHUNK_CELL = 48


# --------------------------------------------------------------------------- options

def parse_spread(specs: Sequence[str] | str | None, vary: Sequence[str] = FIT_PARAMETERS,
                 standard_error: Mapping[str, float] = FIT_STANDARD_ERROR,
                 units_out: dict | None = None) -> dict[str, float]:
    """Standard deviations [SI units] of the varied parameters from spread specs.

    Each spec is ``[NAME=]VALUE[UNIT]``; without NAME it applies to every varied
    parameter. UNIT: ``se`` (default, a multiple of the fit's standard error), ``abs``
    (an absolute standard deviation in the parameter's SI unit; omega_s in rad/s) or,
    for omega_s only, ``rpm``. Later specs override earlier ones. Default: 1 se each.
    Raises ValueError for unknown names, negative or non-finite values. units_out, if given,
    receives each varied parameter's unit ("se", "abs" or "rpm"): "se" is a spread of the
    paper's fit, whatever brake is sampled.
    """
    vary = tuple(vary)
    if not vary:
        raise UsageError("nothing to vary: give at least one of " + ", ".join(FIT_PARAMETERS))
    for name in vary:
        if name not in FIT_PARAMETERS:
            raise UsageError(f"cannot vary {name!r}: choose from {', '.join(FIT_PARAMETERS)}")
    if len(set(vary)) != len(vary):
        raise UsageError(f"a parameter is listed twice in vary={','.join(vary)}")
    sd = {name: float(standard_error[name]) for name in vary}
    unit_of = {name: "se" for name in vary}
    if isinstance(specs, str):
        specs = [specs]
    pattern = re.compile(r"^\s*(?:(\w+)\s*=)?\s*([-+0-9.eE]+|inf|nan)\s*(se|abs|rpm)?\s*$")
    for spec in specs or ():
        for part in str(spec).split(","):
            if not part.strip():
                continue
            m = pattern.match(part)
            if not m:
                raise UsageError(f"cannot read spread {part!r}: use [NAME=]VALUE[se|abs|rpm], "
                                 "e.g. 2, omega_s=15rpm, delta_mu=0.004abs")
            name, text, unit = m.group(1), m.group(2), m.group(3) or "se"
            try:
                value = float(text)
            except ValueError:
                raise UsageError(f"cannot read spread value {text!r} in {part!r}") from None
            if not math.isfinite(value) or value < 0:
                raise UsageError(f"spread must be a finite number >= 0, got {part.strip()!r}")
            names = [name] if name else list(vary)
            for n_ in names:
                if n_ not in FIT_PARAMETERS:
                    raise UsageError(f"unknown parameter {n_!r} in spread {part!r}: choose from "
                                     + ", ".join(FIT_PARAMETERS))
                if n_ not in vary:
                    raise UsageError(f"spread given for {n_!r}, which is not varied "
                                     f"(vary={','.join(vary)})")
                unit_of[n_] = unit
                if unit == "se":
                    sd[n_] = value * float(standard_error[n_])
                elif unit == "abs":
                    sd[n_] = value
                else:
                    if n_ != "omega_s":
                        raise UsageError(f"unit rpm only applies to omega_s, not {n_!r}")
                    sd[n_] = value * RPM
    if units_out is not None:
        units_out.update(unit_of)
    return sd


def paper_spread_note(base: Parameters, spread_units: Mapping[str, str]) -> str:
    """The words for a spread taken from the paper's fit while the brake's friction law is not
    the paper's ("" otherwise): its standard errors say how well the paper's friction law
    was determined, not this brake's."""
    from_paper = [n for n, u in spread_units.items() if u == "se"]
    differs = [n for n in FIT_PARAMETERS if getattr(base, n) != getattr(PAPER, n)]
    if not from_paper or not differs:
        return ""
    return (f"the spread of {', '.join(from_paper)} is in units of the paper's Table 1 fit "
            "standard errors (se), which describe how well the paper's friction law was fitted, "
            f"while this brake's friction law differs ({', '.join(differs)}): give --covariance "
            "FIT.json (what discbrake fit-friction writes for your data) or --spread "
            "NAME=VALUEabs for a spread of your own")


def grid_values(values: Sequence[float] | None, default: Sequence[float], what: str) -> np.ndarray:
    """A force [N] or speed [rpm] grid as an array (default if None); UsageError unless
    finite and > 0. Text grids ('a,b,c', 'a:b:n') are the command line's job
    (harness.options.parse_values)."""
    arr = np.asarray(list(default if values is None else values), dtype=float)
    if arr.size == 0:
        raise UsageError(f"the {what} grid is empty")
    if not np.all(np.isfinite(arr)) or np.any(arr <= 0):
        raise UsageError(f"the {what} grid must hold finite values > 0, got {arr.tolist()!r}")
    return arr


def read_covariance(path) -> tuple[dict, np.ndarray, tuple]:
    """(fitted values, covariance of FIT_PARAMETERS [SI], names) from a friction_fit.json.

    The file is what ``discbrake fit-friction`` writes: ``parameters`` and ``covariance``
    (``{"names": [...], "matrix": [[...]]}``). The fitted values are every Stribeck value
    the file's ``parameters`` records (mu_c, delta_mu, omega_s and the exponent delta [-],
    fitted or fixed: the brake is centred on the whole law the fit describes, a fitted
    delta = 1.04 included, never the build's delta beside the fit's other three). The
    covariance keeps only the parameters the Monte Carlo varies (mu_c, delta_mu, omega_s):
    the marginal of a normal distribution is its sub-matrix, so delta stays at its fitted
    value. UsageError for a file that is not such a fit, a ``parameters`` entry that is not a
    Stribeck parameter (it would be dropped) or a matrix that is not a covariance
    (symmetric, positive semi-definite).
    """
    from harness.analysis.friction_fit import NAMES as STRIBECK
    import json
    from pathlib import Path

    path = Path(path)
    if not path.is_file():
        raise UsageError(f"--covariance {path}: no such file")
    try:
        data = json.loads(path.read_text())
        names = list(data["covariance"]["names"])
        matrix = np.asarray(data["covariance"]["matrix"], dtype=float)
        values = {k: float(v) for k, v in data["parameters"].items()}
    except (ValueError, KeyError, TypeError, AttributeError) as exc:
        raise UsageError(f"{path}: not a friction fit (need parameters and covariance.names/"
                         f"matrix as written by discbrake fit-friction): {exc}") from None
    other = [k for k in values if k not in STRIBECK]
    if other:
        raise UsageError(f"{path}: parameters {', '.join(other)} are not Stribeck parameters "
                         f"(a friction fit records {', '.join(STRIBECK)}): not a friction fit")
    if matrix.shape != (len(names), len(names)) or not np.all(np.isfinite(matrix)):
        raise UsageError(f"{path}: the covariance must be a finite {len(names)}x{len(names)} matrix")
    keep = [n for n in FIT_PARAMETERS if n in names]
    if not keep:
        raise UsageError(f"{path}: the covariance holds none of {', '.join(FIT_PARAMETERS)}")
    idx = [names.index(n) for n in keep]
    sub = matrix[np.ix_(idx, idx)]
    if not np.allclose(sub, sub.T, rtol=1e-9, atol=0.0):
        raise UsageError(f"{path}: the covariance matrix is not symmetric")
    if np.min(np.linalg.eigvalsh(sub)) < -1e-12 * max(1.0, float(np.max(np.abs(sub)))):
        raise UsageError(f"{path}: the covariance matrix is not positive semi-definite")
    cov = np.zeros((len(FIT_PARAMETERS), len(FIT_PARAMETERS)))
    for i, a in enumerate(keep):
        for j, b in enumerate(keep):
            cov[FIT_PARAMETERS.index(a), FIT_PARAMETERS.index(b)] = sub[i, j]
    return {n: values[n] for n in STRIBECK if n in values}, cov, tuple(keep)


# --------------------------------------------------------------------------- size

def memory_needed(n_samples: int, n_speeds: int, n_forces: int, chunk_size: int = 2000,
                  workers: int = 1) -> int:
    """Bytes a Monte Carlo of n_samples on n_speeds x n_forces cells holds at its peak [B]:
    BYTES_PER_SAMPLE and BYTES_PER_SAMPLE_SPEED for every sample, BYTES_PER_CHUNK_CELL for
    every (sample, cell) of the chunk each of `workers` works on."""
    n, cells = int(n_samples), int(n_speeds) * int(n_forces)
    per_sample = BYTES_PER_SAMPLE + BYTES_PER_SAMPLE_SPEED * int(n_speeds)
    chunk = min(int(chunk_size), n) * cells * BYTES_PER_CHUNK_CELL * max(1, int(workers))
    return n * per_sample + chunk


def check_memory(n_samples: int, n_speeds: int, n_forces: int, chunk_size: int = 2000,
                 workers: int = 1, max_memory: float | None = None) -> int:
    """memory_needed [B]; UsageError with samples x cells, the GiB and what to change when it
    is above max_memory [GiB] (default harness.limits.DEFAULT_MAX_MEMORY_GIB), before
    anything is drawn: the run would otherwise grow until the machine runs out of memory."""
    from harness.limits import DEFAULT_MAX_MEMORY_GIB

    limit = DEFAULT_MAX_MEMORY_GIB if max_memory is None else float(max_memory)
    if not (math.isfinite(limit) and limit > 0):
        raise UsageError(f"max_memory must be a finite number of GiB > 0, got {max_memory!r}")
    need = memory_needed(n_samples, n_speeds, n_forces, chunk_size, workers)
    if need > limit * 2**30:
        cells = int(n_speeds) * int(n_forces)
        raise UsageError(
            f"the Monte Carlo would hold {int(n_samples):.3g} samples x {cells} cells "
            f"({int(n_speeds)} speeds x {int(n_forces)} forces) = {need / 2**30:.3g} GiB in "
            f"memory (limit: {limit:g} GiB); give fewer --samples or fewer speeds, or raise "
            "the limit (--max-memory GIB, or max_memory= from Python) if this machine can "
            "hold it")
    return need


# --------------------------------------------------------------------------- sampling

@dataclass(frozen=True)
class Samples:
    """Monte Carlo draws of the fit parameters.

    values: name -> array (n,) for every name in FIT_PARAMETERS (constant if not varied)
    sd: standard deviation used per varied name [SI]
    """

    n: int
    seed: int
    sd: dict
    values: dict
    base: Parameters

    def parameters(self, i: int) -> Parameters:
        """The Parameters of sample i."""
        return self.base.with_values(**{k: float(v[i]) for k, v in self.values.items()})


def draw_samples(n: int, seed: int, sd: Mapping[str, float], base: Parameters,
                 covariance: np.ndarray | None = None) -> Samples:
    """n normal draws around base with standard deviations sd (seeded, reproducible).

    One (n, 3) standard-normal array is always drawn in FIT_PARAMETERS order and scaled by
    the sd of each parameter (0 for parameters not varied), so a parameter's draws do not
    change when another parameter is added to or removed from the varied set.
    covariance: a full 3x3 covariance in FIT_PARAMETERS order (read_covariance) instead of
    independent sds: correlated draws z L^T with L its Cholesky factor (rows and columns of
    parameters not varied, i.e. not in sd, are set to 0).
    Raises UsageError for n < 1, a seed that is not a whole number >= 0 or a draw outside
    the parameter's physical range.
    """
    if isinstance(n, bool) or int(n) != n or n < 1:
        raise UsageError(f"the number of samples must be a whole number >= 1, got {n!r}")
    n = int(n)
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise UsageError(f"the seed must be a whole number >= 0, got {seed!r}")
    for name, s in sd.items():
        if name not in FIT_PARAMETERS:
            raise UsageError(f"cannot vary {name!r}: choose from {', '.join(FIT_PARAMETERS)}")
        if not (math.isfinite(s) and s >= 0):
            raise UsageError(f"spread of {name} must be finite and >= 0, got {s!r}")
    rng = np.random.default_rng(seed)
    # in blocks of rows: the same numbers as one (n, 3) draw (the Generator fills row after
    # row), but a Ctrl-C or SIGTERM is acted on between two blocks, not after the whole draw
    z = np.empty((n, len(FIT_PARAMETERS)))
    for a in range(0, n, _DRAW_BLOCK):
        z[a:a + _DRAW_BLOCK] = rng.standard_normal((min(_DRAW_BLOCK, n - a), len(FIT_PARAMETERS)))
    values = {}
    if covariance is not None:
        cov = np.array(covariance, dtype=float)
        on = [j for j, name in enumerate(FIT_PARAMETERS) if name in sd]
        L = np.zeros_like(cov)
        sub = cov[np.ix_(on, on)]
        scale = float(np.max(np.abs(sub))) if on else 0.0
        if scale > 0:  # an all-zero block (no spread for what is varied) leaves L at 0
            # a jitter of 1e-15 of the scale keeps a semi-definite matrix factorizable
            try:
                L[np.ix_(on, on)] = np.linalg.cholesky(sub + np.eye(len(on)) * 1e-15 * scale)
            except np.linalg.LinAlgError:
                # an eigenvalue read_covariance accepts as rounding (down to -1e-12) but below
                # the jitter: set the negative eigenvalues to 0, then factor as above
                w, V = np.linalg.eigh(sub)
                psd = (V * np.clip(w, 0.0, None)) @ V.T
                L[np.ix_(on, on)] = np.linalg.cholesky(psd + np.eye(len(on)) * 1e-15 * scale)
        dz = z @ L.T
        sd = {FIT_PARAMETERS[j]: float(math.sqrt(max(cov[j, j], 0.0))) for j in on}
        for j, name in enumerate(FIT_PARAMETERS):
            values[name] = getattr(base, name) + dz[:, j]
    else:
        for j, name in enumerate(FIT_PARAMETERS):
            values[name] = getattr(base, name) + float(sd.get(name, 0.0)) * z[:, j]
    bad = {"mu_c": values["mu_c"] < 0, "delta_mu": values["delta_mu"] < 0,
           "omega_s": values["omega_s"] <= 0}
    for name, mask in bad.items():
        if mask.any():
            raise UsageError(f"spread too large: {int(mask.sum())} of {n} draws of {name} are "
                             "outside its physical range (mu_c, delta_mu >= 0, omega_s > 0)")
    return Samples(n=n, seed=seed, sd=dict(sd), values=values, base=base)


# --------------------------------------------------------------------------- batched y-block

@dataclass(frozen=True)
class YBlock:
    """A_y(n) = A0 + n * D for the tangential block; x-block eigenvalues for the count."""

    A0: np.ndarray
    D: np.ndarray
    x_unstable: int
    x_growth: float


def y_block(p: Parameters) -> YBlock:
    """Split physics.jacobian into the constant part and the negative-damping direction.

    Raises ValueError if a friction parameter reaches the x-block or the x-block is
    unstable (then the y-block alone would not decide stability).
    """
    Omega = 1.0
    J0 = np.array(physics.jacobian(0.0, Omega, p))
    J1 = np.array(physics.jacobian(1.0, Omega, p))
    n1 = physics.negative_damping(1.0, Omega, p)
    if not n1 > 0:
        # no friction slope (delta_mu = 0): D, where the negative damping enters, is the
        # same for every slope, so it is taken from the same brake with delta_mu = 1
        ref = p.with_values(delta_mu=1.0)
        J1 = np.array(physics.jacobian(1.0, Omega, ref))
        n1 = physics.negative_damping(1.0, Omega, ref)
    y, x = np.array(Y_INDEX), np.array(X_INDEX)
    if np.any(J0[np.ix_(y, x)]) or np.any(J0[np.ix_(x, y)]) or not np.array_equal(
            J0[np.ix_(x, x)], J1[np.ix_(x, x)]):
        raise UsageError("the Jacobian is not block diagonal in x and y: cannot use the y-block")
    A0 = J0[np.ix_(y, y)]
    D = (J1[np.ix_(y, y)] - A0) / n1
    lam_x = np.linalg.eigvals(J0[np.ix_(x, x)])
    return YBlock(A0=A0, D=D, x_unstable=int(np.sum(lam_x.real > linear.ZERO_TOL)),
                  x_growth=float(lam_x.real.max()))


def unit_negative_damping(samples: Samples, speeds_rpm: Sequence[float]) -> np.ndarray:
    """n1 = dFf/dy' per newton of clamp force, shape (n_samples, n_speeds) [s/m].

    Uses physics.negative_damping (linear in F) so the friction law lives in one place.
    """
    speeds = np.asarray(speeds_rpm, dtype=float)
    out = np.empty((samples.n, speeds.size))
    for i in range(samples.n):
        p = samples.parameters(i)
        for j, rpm in enumerate(speeds):
            out[i, j] = physics.negative_damping(1.0, rpm * RPM, p)
    return out


def batched_growth(block: YBlock, n: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Largest real part and count of unstable eigenvalues of A_y(n) for an array of n."""
    n = np.asarray(n, dtype=float)
    flat = n.reshape(-1)
    growth = np.empty(flat.size)
    count = np.empty(flat.size, dtype=np.int64)
    for a in range(0, flat.size, _BATCH):
        b = min(a + _BATCH, flat.size)
        mats = block.A0 + flat[a:b, None, None] * block.D
        re_ = np.linalg.eigvals(mats).real
        growth[a:b] = re_.max(axis=1)
        count[a:b] = np.sum(re_ > linear.ZERO_TOL, axis=1)
    return growth.reshape(n.shape), count.reshape(n.shape)


def critical_negative_damping(block: YBlock) -> float:
    """The negative damping n* [N.s/m] at which the y-block turns unstable (brentq).

    Also checks on a grid that the growth rate stays negative below n* (a single
    crossing: the first instability), raising RuntimeError otherwise.
    """
    def g(n):
        return float(batched_growth(block, np.array([n]))[0][0])

    if g(0.0) >= 0:
        raise RuntimeError("the y-block is unstable without friction slope")
    hi = 1.0
    while g(hi) <= 0:
        hi *= 2.0
        if hi > 1e12:
            raise RuntimeError("no instability found for any negative damping")
    n_star = brentq(g, 0.0, hi, xtol=1e-12, rtol=1e-13)
    below, _ = batched_growth(block, np.linspace(0.0, n_star, 400)[:-1])
    if np.any(below >= 0):
        raise RuntimeError("the growth rate crosses zero more than once below n*")
    return float(n_star)


# --------------------------------------------------------------------------- chunk kernel

@dataclass(frozen=True)
class ChunkTask:
    """Work for one chunk of samples (picklable for process and Dask workers)."""

    values: dict
    base: Parameters
    forces: tuple
    speeds: tuple


def _chunk_kernel(task: ChunkTask) -> dict:
    """Unstable counts per cell and per-sample F_crit for one chunk of samples."""
    n_s = len(next(iter(task.values.values())))
    samples = Samples(n=n_s, seed=-1, sd={}, values=task.values, base=task.base)
    block = y_block(task.base)
    n_star = critical_negative_damping(block)
    n1 = unit_negative_damping(samples, task.speeds)                       # (S, nV)
    forces = np.asarray(task.forces)
    n = n1[:, :, None] * forces[None, None, :]                             # (S, nV, nF)
    growth, count = batched_growth(block, n)
    count = count + block.x_unstable
    unstable = growth > linear.ZERO_TOL
    with np.errstate(divide="ignore"):
        f_crit = np.where(n1 > 0, n_star / n1, np.inf)
    return {"k_unstable": unstable.sum(axis=0), "max_growth": growth.max(axis=0),
            "min_growth": growth.min(axis=0),
            "count_hist": np.stack([(count == c).sum(axis=0) for c in range(7)]),
            "f_crit": f_crit, "n": n_s}


def chunk_kernels(tasks: Sequence[ChunkTask]) -> list[dict]:
    """harness.simulation.engine chunk function: one result dict per ChunkTask."""
    return [_chunk_kernel(t) for t in tasks]


def _chunk_tasks(samples: Samples, forces, speeds, chunk_size: int) -> list[ChunkTask]:
    tasks = []
    for a in range(0, samples.n, chunk_size):
        b = min(a + chunk_size, samples.n)
        tasks.append(ChunkTask(values={k: v[a:b].copy() for k, v in samples.values.items()},
                               base=samples.base, forces=tuple(map(float, forces)),
                               speeds=tuple(map(float, speeds))))
    return tasks


# --------------------------------------------------------------------------- statistics

def wilson_interval(k, n, confidence: float = 0.95):
    """Wilson score interval (lower, upper) for k successes out of n (arrays allowed)."""
    if not 0 < confidence < 1:
        raise UsageError(f"confidence must be between 0 and 1, got {confidence!r}")
    k = np.asarray(k, dtype=float)
    n = np.asarray(n, dtype=float)
    if np.any(n < 1) or np.any(k < 0) or np.any(k > n):
        raise UsageError("wilson_interval needs 0 <= k <= n and n >= 1")
    z = float(norm.ppf(0.5 + confidence / 2))
    p = k / n
    denom = 1 + z * z / n
    centre = (p + z * z / (2 * n)) / denom
    half = z * np.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / denom
    lo = np.where(k == 0, 0.0, np.clip(centre - half, 0.0, 1.0))   # exact ends: rounding
    hi = np.where(k == n, 1.0, np.clip(centre + half, 0.0, 1.0))   # leaves ~1e-19 there
    return lo, hi


# --------------------------------------------------------------------------- deterministic

@dataclass(frozen=True)
class Sensitivity:
    """dF_crit/dp by central differences, per speed, for one parameter."""

    name: str
    step: float
    derivative: np.ndarray          #: [N per SI unit of the parameter], per speed
    per_standard_error: np.ndarray  #: derivative * fit standard error [N], per speed


def sensitivities(speeds_rpm: Sequence[float], p: Parameters,
                  names: Sequence[str] = FIT_PARAMETERS, rel_step: float = 1.0) -> list[Sensitivity]:
    """Local derivatives of the critical force (boundary.critical_force, n >= 2) by
    central differences. The step is rel_step times the fit's standard error of each
    parameter. A speed where the critical force is math.inf has a nan derivative.
    """
    out = []
    for name in names:
        se = FIT_STANDARD_ERROR[name]
        h = rel_step * se
        v0 = getattr(p, name)
        d = []
        for rpm in speeds_rpm:
            fp = critical_force(rpm, 2, p=p.with_values(**{name: v0 + h}))
            fm = critical_force(rpm, 2, p=p.with_values(**{name: v0 - h}))
            d.append((fp - fm) / (2 * h))
        d = np.asarray(d)
        out.append(Sensitivity(name=name, step=h, derivative=d, per_standard_error=d * se))
    return out


# --------------------------------------------------------------------------- Monte Carlo

@dataclass
class MonteCarloResult:
    """Probability of instability per cell and the spread of the critical force."""

    forces: np.ndarray
    speeds: np.ndarray
    samples: Samples
    confidence: float
    k_unstable: np.ndarray     #: (n_speeds, n_forces) unstable sample counts
    probability: np.ndarray    #: (n_speeds, n_forces)
    lower: np.ndarray          #: Wilson interval
    upper: np.ndarray
    count_hist: np.ndarray     #: (7, n_speeds, n_forces): samples with 0..6 unstable eigenvalues
    f_crit: np.ndarray         #: (n_samples, n_speeds) critical force of each sample [N]
    deterministic: np.ndarray  #: (n_speeds,) critical force of the nominal parameters [N]
    nominal_count: np.ndarray  #: (n_speeds, n_forces) unstable eigenvalues at the nominal parameters
    confirmation: list = field(default_factory=list)

    def f_crit_stats(self) -> dict:
        """Per speed: mean, std and 5/50/95 % quantiles of the sampled critical force."""
        f = self.f_crit
        return {"mean": f.mean(axis=0), "std": f.std(axis=0, ddof=1) if f.shape[0] > 1
                else np.zeros(f.shape[1]),
                "q05": np.quantile(f, 0.05, axis=0), "q50": np.quantile(f, 0.5, axis=0),
                "q95": np.quantile(f, 0.95, axis=0)}

    def p_matches_paper(self, i: int, j: int):
        """Share of samples whose unstable-eigenvalue count at cell [speed i, force j] is the
        paper's Table 3 count; None if the cell is not in Table 3."""
        c = paper_count(self.forces[j], self.speeds[i]) if self.paper_comparable else None
        return None if c is None else float(self.count_hist[c, i, j] / self.samples.n)

    @property
    def paper_comparable(self) -> bool:
        """True when the samples are centred on the paper's brake (harness.paper.comparable):
        only then are the nominal counts set beside Table 3."""
        return comparable(self.samples.base)

    def paper_count(self, i: int, j: int):
        """Table 3's count at cell [speed i, force j]; None off the table or for another brake."""
        return paper_count(self.forces[j], self.speeds[i]) if self.paper_comparable else None


def linearized_sd(res: MonteCarloResult, sens: Sequence[Sensitivity]) -> np.ndarray:
    """sqrt(sum (dF_crit/dp * sd_p)^2): the first-order spread of F_crit per speed [N]."""
    var = np.zeros(len(res.speeds))
    for s in sens:
        var += (s.derivative * res.samples.sd.get(s.name, 0.0)) ** 2
    return np.sqrt(var)


def concurrent_workers(scheduler=None, workers: int | None = None) -> int:
    """How many chunks of a Monte Carlo are worked on at once (for check_memory): 1 in this
    process ('serial' or one worker), else the workers asked for (all CPUs by default)."""
    from harness.simulation import engine

    if scheduler == "serial":
        return 1
    return max(1, int(workers)) if workers else engine.default_workers()


def monte_carlo(n_samples: int = 2000, seed: int = 0, vary: Sequence[str] = FIT_PARAMETERS,
                spread=None, forces=PAPER_FORCES, speeds=PAPER_SPEEDS,
                confidence: float = 0.95, *, base: Parameters, scheduler=None,
                workers: int | None = None, chunk_size: int = 2000,
                progress: bool = False, covariance: np.ndarray | None = None,
                max_memory: float | None = None) -> MonteCarloResult:
    """Probability of linear instability per (force, speed) cell under the fit's uncertainty.

    spread: spread specs for parse_spread (or a name -> sd [SI] mapping).
    covariance: a 3x3 covariance of FIT_PARAMETERS (read_covariance: a user's own friction
    fit) for correlated draws; spread is then ignored.
    scheduler/workers: passed to harness.simulation.engine.map_chunks (None: local processes;
    workers=1 or scheduler='serial' runs in this process).
    max_memory: refuse (UsageError, before anything is drawn) a run that would hold more than
    this many GiB (check_memory; default harness.limits.DEFAULT_MAX_MEMORY_GIB).
    """
    from harness.simulation import engine

    sd = dict(spread) if isinstance(spread, Mapping) else parse_spread(spread, vary)
    if isinstance(spread, Mapping):
        for name in vary:
            sd.setdefault(name, FIT_STANDARD_ERROR[name])
    forces = grid_values(forces, PAPER_FORCES, "force")
    speeds = grid_values(speeds, PAPER_SPEEDS, "speed")
    if not 0 < confidence < 1:
        raise UsageError(f"confidence must be between 0 and 1, got {confidence!r}")
    if int(chunk_size) < 1:
        raise UsageError(f"chunk_size must be >= 1, got {chunk_size!r}")
    if isinstance(n_samples, bool) or int(n_samples) != n_samples or n_samples < 1:
        raise UsageError(f"the number of samples must be a whole number >= 1, got {n_samples!r}")
    check_memory(n_samples, len(speeds), len(forces), int(chunk_size),
                 concurrent_workers(scheduler, workers), max_memory)
    samples = draw_samples(n_samples, seed, sd, base, covariance=covariance)
    tasks = _chunk_tasks(samples, forces, speeds, int(chunk_size))
    parts = engine.map_chunks(chunk_kernels, tasks, scheduler=scheduler, workers=workers,
                              chunk_size=1, progress=progress, desc="sample chunks")
    k = sum(np.asarray(r["k_unstable"], dtype=np.int64) for r in parts)
    hist = sum(np.asarray(r["count_hist"], dtype=np.int64) for r in parts)
    # filled chunk by chunk (each chunk's array let go once copied): no second whole copy
    f_crit = np.empty((samples.n, len(speeds)))
    a = 0
    for r in parts:
        b = a + len(r["f_crit"])
        f_crit[a:b] = r["f_crit"]
        r["f_crit"] = None
        a = b
    lo, hi = wilson_interval(k, samples.n, confidence)
    det = np.array([critical_force(v, 2, p=base) for v in speeds])
    nominal = np.array([[linear.spectrum(F, v, base).n_unstable for F in forces] for v in speeds])
    return MonteCarloResult(forces=forces, speeds=speeds, samples=samples, confidence=confidence,
                            k_unstable=k, probability=k / samples.n, lower=lo, upper=hi,
                            count_hist=hist, f_crit=f_crit, deterministic=det,
                            nominal_count=nominal)


# --------------------------------------------------------------------------- time-domain check

@dataclass(frozen=True)
class ConfirmItem:
    """One (sample, cell) pair to run through the FMU in the time domain."""

    sample: int
    F: float
    rpm: float
    params: tuple                 #: ((name, value), ...) the parameters the table shows
    linear_growth: float          #: largest real part of the full linearization [1/s]
    linear_unstable: bool
    p: Parameters = field(kw_only=True)   #: the sample's whole brake, as the FMU runs it


@dataclass(frozen=True)
class ConfirmSettings:
    """How a confirmation run is made and read (picklable, sent with every chunk)."""

    fmu_path: str
    stop_time: float = 2.0
    output_interval: float = V.CONFIRM_OUTPUT_INTERVAL
    fit_start: float = V.FIT_START  #: envelope growth fitted on [fit_start, stop_time] [s]


def confirm_chunk(items: Sequence[ConfirmItem], settings: ConfirmSettings) -> list[dict]:
    """Run a chunk of confirmation items through one FMU instance; one dict per item.

    Each run is judged by harness.analysis.verdict with rate threshold 0 (the sign of the
    fitted envelope rate, or a stick-slip limit cycle) and set beside the sign of the
    linearization's growth rate (marginal band ZERO_TOL).
    """
    from harness.analysis.time_domain import run_verdict
    from harness.simulation.fmu import FMURunner

    out = []
    with FMURunner(settings.fmu_path) as runner:
        for it in items:
            v, _ = run_verdict(runner, it.F, it.rpm, it.p,
                               settings.stop_time,
                               settings.output_interval, settings.fit_start, rate_threshold=0.0)
            status = V.agreement(V.eigen_verdict(it.linear_growth, V.ZERO_TOL), v.verdict)
            out.append({"sample": it.sample, "F": it.F, "rpm": it.rpm, **dict(it.params),
                        "linear_growth": it.linear_growth, "linear_unstable": it.linear_unstable,
                        "td_verdict": v.verdict, "td_growth": v.rate,
                        "td_sticks_late": v.sticks_late, "td_unstable": v.unstable,
                        "agree": status == "agree"})
    return out


def confirmation_pairs(n_samples: int, n_cells: int) -> int:
    """The number of distinct (sample, cell) pairs a confirmation can run: n_samples x n_cells."""
    return int(n_samples) * int(n_cells)


def check_confirmation_count(n: int, n_samples: int, n_forces: int, n_speeds: int) -> None:
    """UsageError (before any work) when n confirmation runs are more than the distinct
    (sample, cell) pairs of a run of n_samples on n_speeds x n_forces cells: every pair is
    run at most once, so more runs could only repeat pairs."""
    cells = n_forces * n_speeds
    pairs = confirmation_pairs(n_samples, cells)
    if n > pairs:
        raise UsageError(f"--confirm {n} asks for more runs than there are (sample, cell) pairs: "
                         f"{n_samples} sample{'s' * (n_samples != 1)} x {cells} "
                         f"cell{'s' * (cells != 1)} = {pairs}; give "
                         f"--confirm {pairs} or fewer (each pair is run once), or more --samples")


def confirmation_items(result: MonteCarloResult, n: int, seed: int | None = None) -> list[ConfirmItem]:
    """n distinct (sample, cell) pairs for a time-domain check, drawn reproducibly.

    Each item carries the sample's whole parameter set for the FMU: the three fit
    parameters and every other parameter of the base that differs from the FMU default.

    Pairs in cells whose probability is strictly between 0 and 1 are preferred (that is
    where a time-domain check says something): n of them without replacement, or all of them
    and the rest drawn, again without replacement, from the other cells. No pair is run
    twice; UsageError (check_confirmation_count) when n exceeds samples x cells. The items
    come in (speed, force, sample) order. The draw uses its own stream, numpy
    SeedSequence([seed, 1]), so it does not disturb the parameter samples.
    """
    if isinstance(n, bool) or int(n) != n or n < 0:
        raise UsageError(f"the confirmation count must be a whole number >= 0, got {n!r}")
    n = int(n)
    if n == 0:
        return []
    check_confirmation_count(n, result.samples.n, len(result.forces), len(result.speeds))
    from harness.operating_point import parameter_changes

    rng = np.random.default_rng(np.random.SeedSequence([result.samples.seed if seed is None
                                                        else seed, 1]))
    P = result.probability
    n_s = result.samples.n
    preferred = (P > 0) & (P < 1)
    chosen = []  # (cell index into P's flat order, sample)
    for cells, want in ((np.flatnonzero(preferred.ravel()), n),
                        (np.flatnonzero(~preferred.ravel()), n - min(n, n_s * preferred.sum()))):
        k = min(int(want), len(cells) * n_s)
        if k <= 0:
            continue
        # Generator.choice without replacement: Floyd's algorithm for a few of many pairs
        picks = rng.choice(len(cells) * n_s, size=k, replace=False)
        chosen.extend((int(cells[q // n_s]), int(q % n_s)) for q in picks)
    # shown: the fit's three, then every other parameter of the base that differs from the
    # paper's brake; the FMU runs the sample's whole brake (ConfirmItem.p)
    names = FIT_PARAMETERS + tuple(k for k in parameter_changes(result.samples.base, PAPER)
                                   if k not in FIT_PARAMETERS)
    items = []
    for flat, i in sorted(chosen):
        iv, iF = np.unravel_index(flat, P.shape)
        p = result.samples.parameters(i)
        F, rpm = float(result.forces[iF]), float(result.speeds[iv])
        s = linear.spectrum(F, rpm, p)
        items.append(ConfirmItem(sample=i, F=F, rpm=rpm,
                                 params=tuple((k, float(getattr(p, k))) for k in names),
                                 linear_growth=s.growth_rate, linear_unstable=s.n_unstable > 0,
                                 p=p))
    return items


def confirm(items: Sequence[ConfirmItem], settings: ConfirmSettings, scheduler=None,
            workers: int | None = None, chunk_size: int | None = None,
            progress: bool = False) -> list[dict]:
    """Run confirmation items through the FMU via harness.simulation.engine (one FMU per chunk)."""
    from harness.simulation import engine

    return engine.map_chunks(functools.partial(confirm_chunk, settings=settings), items,
                             scheduler=scheduler, workers=workers, chunk_size=chunk_size,
                             progress=progress, desc="FMU runs")
