"""FMU runs from rest at constant operating points, judged by harness.analysis.verdict.

* ``run_verdict``: one run from rest on an FMURunner and its time-domain verdict; the FMU
  is given what harness.operating_point.OperatingPoint.start_values gives for the point
  and the parameter set (every parameter that differs from the FMU's default, and the
  inputs brake_pressure = F / A_piston, disc_speed);
* ``start_time_domain_sweep``: every cell of a stability grid run through the FMU for 3 s
  from rest (in parallel, harness.simulation.engine), started before the grid is computed
  (the stability verb: the runs go on while it computes its eigenvalue map), and
  ``comparison(grid)``: each cell's verdict beside its eigenvalue verdict;
  ``time_domain_sweep``: the two in one call.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import List, Mapping, Optional, Sequence

import numpy as np

from discbrake7dof.physics import RPM, Parameters

from harness.analysis import verdict as V
from harness.analysis.boundary import StabilityGrid, check_grid, evaluate_grid
from harness.errors import UsageError
from harness.paper import PAPER_FORCES, PAPER_SPEEDS

#: FMU outputs a verdict needs
OUTPUTS = ("a_y1", "stuck1", "stuck2")


def run_verdict(runner, F: float, rpm: float, p: Parameters, stop_time: float = 3.0,
                output_interval: float = 1e-3, fit_start: float = V.FIT_START,
                rate_threshold: float = V.TD_RATE, settings: Mapping | None = None):
    """(Verdict, FMU result) of one run from rest at clamp force F [N], disc speed [rpm]
    with parameter set p, on an FMURunner; settings: FMU settings (max_step; a verdict is
    from rest by definition, so start_at_equilibrium is refused).

    The run goes through FMURunner.run_sampled where it applies (FMI 2.0 Co-Simulation: the
    same numbers as run(), without fmpy's per-step overhead), which reads stuck1/stuck2 only
    in the last LATE_WINDOW s, the only part the verdict looks at: the result's stuck columns
    are nan before it. The FMU result maps "time", "a_y1", "stuck1", "stuck2" to arrays."""
    from harness.operating_point import OperatingPoint

    settings = dict(settings or {})
    if settings.get("start_at_equilibrium"):
        raise UsageError("a time-domain verdict is judged on a run from rest: "
                         "start_at_equilibrium = true does not apply")
    op = OperatingPoint(F, rpm * RPM, p, settings)
    start = op.start_values(from_equilibrium=False)
    sampled = getattr(runner, "run_sampled", None)
    # the stuck flags only where the verdict reads them (its last LATE_WINDOW s)
    res = None if sampled is None else sampled(
        start, stop_time=stop_time, output_interval=output_interval, outputs=list(OUTPUTS),
        last={"stuck1": V.LATE_WINDOW, "stuck2": V.LATE_WINDOW})
    if res is None:
        res = runner.run(start, stop_time=stop_time, output_interval=output_interval,
                         outputs=list(OUTPUTS))
    stuck = np.maximum(res["stuck1"], res["stuck2"])
    t = np.asarray(res["time"], dtype=float)
    if np.isnan(stuck[t >= t[-1] - V.LATE_WINDOW]).any():  # pragma: no cover - run_sampled's contract
        raise RuntimeError("run_verdict: the stuck flags were not read where the verdict needs them")
    return V.time_domain_verdict(res["time"], res["a_y1"], stuck, fit_start, rate_threshold), res


@dataclass(frozen=True)
class TimeDomainTask:
    """One FMU run from rest: clamp force F [N], disc speed [rpm]."""

    fmu_path: str
    F: float
    rpm: float
    stop_time: float = 3.0
    output_interval: float = 1e-3
    parameters: Parameters = field(kw_only=True)
    settings: Mapping = field(default_factory=dict, kw_only=True)  #: FMU settings (max_step)


@dataclass
class TimeDomainResult:
    F: float
    rpm: float
    verdict: str
    td_rate: float
    late_rate: float
    stick_fraction: float
    rms_late: float
    error: str = ""


#: in a worker process of harness.simulation.engine: its one FMURunner per FMU path, kept
#: for every chunk the worker is given (one extraction and one instance per worker, reset
#: between runs by FMURunner.run); the worker's scratch folder holds the extraction and
#: goes with the pool
_WORKER_RUNNERS: dict = {}


def _in_worker() -> bool:
    import multiprocessing

    return multiprocessing.current_process().name == "discbrake-worker"


def _runner(fmu_path: str):
    """(runner, owned): the worker's kept FMURunner for fmu_path (owned False: not closed
    after the chunk), or in any other process a new one the chunk closes."""
    from harness.simulation.fmu import FMURunner

    if not _in_worker():
        return FMURunner(fmu_path), True
    runner = _WORKER_RUNNERS.get(fmu_path)
    if runner is None or runner._failed:
        if runner is not None:
            runner.close()
        runner = _WORKER_RUNNERS[fmu_path] = FMURunner(fmu_path)
    return runner, False


def run_time_domain_chunk(tasks: List[TimeDomainTask]) -> List[TimeDomainResult]:
    """Worker function for harness.simulation.engine.map_chunks: one FMU instance for the
    whole chunk, and in a worker process for every chunk the worker runs (_runner)."""
    from harness.simulation.fmu import FMURunError, StartValuesRefused

    out = []
    if not tasks:
        return out
    runner, owned = _runner(tasks[0].fmu_path)
    try:
        for task in tasks:
            if task.fmu_path != str(runner.path):
                raise UsageError("all tasks of a chunk must use the same FMU")
            try:
                v, res = run_verdict(runner, task.F, task.rpm, task.parameters, task.stop_time,
                                     task.output_interval, settings=task.settings)
            except StartValuesRefused as exc:
                if task.settings:  # the user's settings refused: unusable input (exit 2)
                    raise
                out.append(TimeDomainResult(task.F, task.rpm, "failed", float("nan"),
                                            float("nan"), float("nan"), float("nan"),
                                            str(exc)))
                continue
            except FMURunError as exc:
                out.append(TimeDomainResult(task.F, task.rpm, "failed", float("nan"), float("nan"),
                                            float("nan"), float("nan"), str(exc)))
                continue
            t, a = res["time"], res["a_y1"]
            late = t >= t[-1] - V.LATE_WINDOW
            out.append(TimeDomainResult(task.F, task.rpm, v.verdict, v.rate, v.late_rate,
                                        v.stick_fraction, float(np.sqrt(np.mean(a[late] ** 2)))))
    finally:
        if owned:
            runner.close()
    return out


@dataclass
class TimeDomainCell:
    rpm: float
    F: float
    n_unstable: int
    growth_rate: float
    eigen: str
    td: TimeDomainResult
    status: str


@dataclass
class TimeDomainComparison:
    grid: StabilityGrid
    cells: List[TimeDomainCell]
    output_interval: float
    stop_time: float
    marginal_rate: float = V.MARGINAL_RATE

    def count(self, status: str) -> int:
        return sum(1 for c in self.cells if c.status == status)

    @property
    def disagreements(self) -> List[TimeDomainCell]:
        return [c for c in self.cells if c.status == "disagree"]

    def status_array(self) -> np.ndarray:
        """Per cell [speed, force]: 1 agree, 0 marginal, -1 disagree."""
        code = {"agree": 1, "marginal": 0, "disagree": -1}
        arr = np.zeros(self.grid.n_unstable.shape, dtype=int)
        for k, c in enumerate(self.cells):
            i, j = divmod(k, len(self.grid.forces))
            arr[i, j] = code[c.status]
        return arr


def _tasks(fmu_path, forces, speeds, p, stop_time, output_interval, settings):
    """The sweep's runs in cell order ([speed, force], forces fastest)."""
    return [TimeDomainTask(str(fmu_path), float(f), float(v), stop_time, output_interval,
                           parameters=p, settings=dict(settings or {}))
            for v in speeds for f in forces]


def _compare(grid: StabilityGrid, results, stop_time, output_interval) -> TimeDomainComparison:
    cells = []
    for k, r in enumerate(results):
        i, j = divmod(k, len(grid.forces))
        g = float(grid.growth_rate[i, j])
        ev = V.eigen_verdict(g)
        cells.append(TimeDomainCell(float(grid.speeds[i]), float(grid.forces[j]),
                                    int(grid.n_unstable[i, j]), g, ev, r, V.agreement(ev, r.verdict)))
    return TimeDomainComparison(grid, cells, output_interval, stop_time)


def time_domain_sweep(fmu_path, forces: Sequence[float] = PAPER_FORCES,
                      speeds: Sequence[float] = PAPER_SPEEDS, *, p: Parameters,
                      stop_time: float = 3.0, output_interval: float = 1e-3,
                      workers: Optional[int] = None, chunk_size: Optional[int] = None,
                      progress: bool = True, grid: Optional[StabilityGrid] = None,
                      scheduler=None, settings: Optional[Mapping] = None) -> TimeDomainComparison:
    """Run every cell through the FMU from rest in parallel and compare with the eigenvalues.

    The runs use the grid's parameter set (grid.parameters; p if no grid is given). Without
    a grid, the eigenvalue map of forces, speeds and p is computed while the runs go on: this
    is start_time_domain_sweep and its comparison(grid), in one call.
    scheduler: execution engine of harness.simulation.engine.submit_chunks (None: local
    processes; "serial", "dask-local:N", "tcp://host:port" or a distributed.Client).
    """
    if grid is not None:
        if grid.parameters != p:
            raise ValueError("time_domain_sweep: the grid was evaluated on another brake than p")
        forces, speeds = grid.forces, grid.speeds
    with start_time_domain_sweep(fmu_path, forces, speeds, p=p, stop_time=stop_time,
                                 output_interval=output_interval, workers=workers,
                                 chunk_size=chunk_size, progress=progress, scheduler=scheduler,
                                 settings=settings) as pending:
        if grid is None:
            grid = evaluate_grid(forces, speeds, p=p)
        return pending.comparison(grid)


class PendingSweep:
    """A time-domain sweep under way (start_time_domain_sweep); comparison(grid) waits for it.

    A context manager: however its block is left, the sweep's workers have ended."""

    def __init__(self, submitted, forces, speeds, p, stop_time, output_interval):
        self._submitted = submitted
        self.forces, self.speeds, self.parameters = forces, speeds, p
        self.stop_time, self.output_interval = stop_time, output_interval

    def comparison(self, grid: StabilityGrid) -> TimeDomainComparison:
        """The runs' verdicts beside grid's eigenvalue verdicts (grid: the eigenvalue map of
        the sweep's own forces, speeds and brake)."""
        if (grid.parameters != self.parameters or list(map(float, grid.forces)) != self.forces
                or list(map(float, grid.speeds)) != self.speeds):
            raise ValueError("PendingSweep.comparison: the grid is not the one of the sweep's "
                             "forces, speeds and brake")
        return _compare(grid, self._submitted.results(), self.stop_time, self.output_interval)

    def close(self) -> None:
        self._submitted.close()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()
        return False


def start_time_domain_sweep(fmu_path, forces: Sequence[float] = PAPER_FORCES,
                            speeds: Sequence[float] = PAPER_SPEEDS, *, p: Parameters,
                            stop_time: float = 3.0, output_interval: float = 1e-3,
                            workers: Optional[int] = None, chunk_size: Optional[int] = None,
                            progress: bool = True, scheduler=None,
                            settings: Optional[Mapping] = None) -> PendingSweep:
    """time_domain_sweep begun before its eigenvalue grid: the runs need only the cells and the
    brake, so they start now (harness.simulation.engine.submit_chunks: local workers start
    and take their first chunks at once) while the caller computes the grid of the same
    forces, speeds and p and hands it to .comparison(grid). The same runs, the same results.
    """
    from harness.simulation.engine import submit_chunks

    forces, speeds = [float(f) for f in forces], [float(v) for v in speeds]
    check_grid(forces, speeds)
    tasks = _tasks(fmu_path, forces, speeds, p, stop_time, output_interval, settings)
    # one cell per chunk by default: a worker keeps its FMU instance across chunks and the
    # feeder hands out the next at once, so small chunks cost nothing and balance the load
    # (a pythonfmu cell takes ~0.4 s: a 12-cell chunk left one worker idle for seconds at the end)
    submitted = submit_chunks(run_time_domain_chunk, tasks, workers=workers,
                              chunk_size=1 if chunk_size is None else chunk_size, progress=progress, desc="time domain",
                              scheduler=scheduler)
    return PendingSweep(submitted, forces, speeds, p, stop_time, output_interval)
