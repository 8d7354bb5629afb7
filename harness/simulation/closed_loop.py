"""The braking quarter vehicle co-simulated three ways, and how well they agree.

1. ``master``: harness.simulation.cosim.run_closed_loop, a fixed-step Jacobi master over fmpy's
   FMU2Slave;
2. ``container``: the SSP turned into one FMU container by fmu-manipulation-toolbox
   (harness.simulation.container.container_from_ssp), run as a single FMU by fmpy.simulate_fmu;
3. ``ssp``: the SSP archive itself (harness.simulation.ssp) run by fmpy.ssp.simulate_ssp;
4. ``libcosim`` (optional): the SSP (variant without system connectors, which libcosim's
   SSP parser cannot read) run by the Open Simulation Platform's libcosim.

All of them use the same communication step and Jacobi scheduling, so they should
agree to rounding. OMSimulator (which runs the same SSP, see docs/system-tools.md) exchanges
Gauss-Seidel: compare it with cosim.run_closed_loop(..., exchange="gauss-seidel"). fmpy.simulate_ssp labels each row with the time at the start of
its step (row k holds t = (k + 1) h) and starts its connectors at 0 instead of
exchanging initial outputs: with the vehicle's default p_start = 0 the brake sees
zero clamp force in the first step either way, so the results still coincide.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from harness import units
from harness.simulation import container, cosim, ssp
from harness.presentation import figures
from harness.analysis import braking, metrics
from harness.analysis.boundary import critical_speed
from discbrake7dof.physics import Parameters
from harness.paths import DEFAULT_VEHICLE_FMU  # noqa: F401  (callers name it from here)

#: common column name -> (master column, column of the container / SSP system outputs)
COLUMNS = {
    "vehicle_speed": "vehicle.vehicle_speed",
    "disc_speed": "vehicle.disc_speed",
    "distance": "vehicle.distance",
    "brake_torque": "brake.brake_torque",
    "a_y1": "brake.a_y1",
    "y1": "brake.y1",
    "v_y1": "brake.v_y1",
}


def csv_header(names) -> str:
    """The header of a closed-loop result CSV: each column with its SI unit, name[unit], from
    the two models' own variable tables (the vehicle's quarter_vehicle.py, the brake's
    interface), as history's result.csv writes them; a dimensionless column bare."""
    from harness.analysis.history import result_units
    from harness.building.description import load_sources
    from harness.paths import FMU_SRC

    vehicle = load_sources(FMU_SRC / "vehicle" / "quarter_vehicle.py").OUTPUTS
    brake = result_units()
    out = []
    for name in names:
        model, _, var = COLUMNS.get(name, f"brake.{name}").partition(".")
        unit = vehicle[var][0] if model == "vehicle" else brake.get(var, "1")
        out.append(name if unit in ("1", "", None) else f"{name}[{unit}]")
    return ",".join(out)


def ensure_vehicle_fmu(path: str | Path = DEFAULT_VEHICLE_FMU, rebuild: bool = False) -> Path:
    """The vehicle FMU at path, built first if it is missing (or rebuild is set)."""
    from harness.building.pythonfmu import ensure_built

    return ensure_built("build_vehicle_fmu.py", path, rebuild)


def _common(res: np.ndarray, names: dict) -> np.ndarray:
    out = np.zeros(len(res), dtype=[("time", float)] + [(k, float) for k in names])
    out["time"] = res["time"]
    for k, src in names.items():
        out[k] = res[src]
    return out


@dataclass
class ClosedLoop:
    step: float
    stop_time: float
    results: dict                      # way -> structured array with 'time' + COLUMNS keys
    agreement: dict                    # "container vs master" -> cosim.Agreement
    files: dict = field(default_factory=dict)
    master: np.ndarray | None = None   # the master's own result (all cosim.RECORDED columns)

    @property
    def worst_rel(self) -> float:
        return max(a.worst_rel for a in self.agreement.values())

    def summary(self) -> str:
        lines = [f"closed loop over {self.stop_time:g} s at a communication step of {self.step:g} s; "
                 f"each run against the {next(iter(self.results), 'first')} (largest difference "
                 "relative to the column's largest value):"]
        for key, a in self.agreement.items():
            lines.append(f"  {key}: {a.summary()}")
        return "\n".join(lines)


def run_three_ways(brake_fmu: str | Path, vehicle_fmu: str | Path, workdir: str | Path,
                   stop_time: float = 3.5, step: float = 1e-4,
                   ways=("master", "container", "ssp"), progress: bool | None = False) -> ClosedLoop:
    """Write the SSP and the container into workdir, run the requested ways, compare them
    (progress: the master loop's bar, see cosim.run_closed_loop)."""
    from fmpy import simulate_fmu

    workdir = Path(workdir)
    workdir.mkdir(parents=True, exist_ok=True)
    n = cosim.n_steps(stop_time, step)
    files = {}
    results = {}
    master = None
    if "master" in ways:
        master = res = cosim.run_closed_loop(brake_fmu, vehicle_fmu, stop_time=stop_time, step=step,
                                             progress=progress)
        results["master"] = _common(res, COLUMNS)
    if "container" in ways or "ssp" in ways:
        files["ssp"] = ssp.write_ssp(brake_fmu, vehicle_fmu, workdir / f"{ssp.SYSTEM_NAME}.ssp",
                                     stop_time=stop_time, step=step)
    if "container" in ways:
        files["container"] = container.container_from_ssp(
            files["ssp"], workdir / f"{ssp.SYSTEM_NAME}_container.fmu", step=step)
        res = simulate_fmu(str(files["container"]), start_time=0.0, stop_time=stop_time,
                           step_size=step, output_interval=step)
        if len(res) != n + 1:
            raise RuntimeError(f"container run returned {len(res)} samples, expected {n + 1}")
        results["container"] = _common(res, {k: k for k in COLUMNS})
    if "ssp" in ways:
        res = ssp.simulate_with_fmpy(files["ssp"], stop_time=stop_time, step=step)
        # row k holds the values at (k + 1) h; fmpy may take one extra step (float time sum)
        shifted = _common(res[:n], {k: k for k in COLUMNS})
        shifted["time"] = (np.arange(n) + 1) * step
        ref = results.get("master", results.get("container"))
        first = np.zeros(1, dtype=shifted.dtype)
        if ref is not None:
            first[0] = ref[0]
        results["ssp"] = np.concatenate([first, shifted])
    if "libcosim" in ways:
        files["ssp_libcosim"] = ssp.write_ssp(brake_fmu, vehicle_fmu,
                                              workdir / f"{ssp.SYSTEM_NAME}_libcosim.ssp",
                                              stop_time=stop_time, step=step, boundary=False)
        results["libcosim"] = run_libcosim_ssp(files["ssp_libcosim"], stop_time, step)
    agreement = {}
    names = list(results)
    base = names[0]
    for other in names[1:]:
        # t = 0 of the SSP run is not reported by fmpy (copied above): compare from t = h
        m = min(len(results[other]), len(results[base]))  # libcosim: samples 0 .. n - 1
        agreement[f"{other} vs {base}"] = cosim.compare(results[other][1:m], results[base][1:m])
    return ClosedLoop(step=step, stop_time=stop_time, results=results, agreement=agreement,
                      files=files, master=master)


def run_libcosim_ssp(ssp_path: str | Path, stop_time: float, step: float) -> np.ndarray:
    """Run the SSP (the variant without system connectors) with libcosim's fixed-step
    algorithm through libcosimpy; time-series observers on the components' variables.

    libcosim counts time in integer nanoseconds and its observer returns the samples of
    steps 0 .. n - 1 (t = 0 .. stop_time - step), taken after the exchange of each step
    like the other three ways.
    """
    from libcosimpy.CosimEnums import CosimVariableType
    from libcosimpy.CosimExecution import CosimExecution
    from libcosimpy.CosimLogging import CosimLogLevel, log_output_level
    from libcosimpy.CosimObserver import CosimObserver

    log_output_level(CosimLogLevel.WARNING)
    n = cosim.n_steps(stop_time, step)
    step_ns = int(round(step * 1e9))
    ex = CosimExecution.from_ssp_file(ssp_path=str(ssp_path), step_size=step_ns)

    def text(x):
        return x.decode() if isinstance(x, bytes) else x

    index = {text(i.name): i.index for i in ex.slave_infos()}
    refs = {name: {text(v.name): v.reference for v in ex.slave_variables(i)}
            for name, i in index.items()}
    obs = CosimObserver.create_time_series(buffer_size=n + 10)
    ex.add_observer(obs)
    watch = {k: tuple(v.split(".", 1)) for k, v in COLUMNS.items()}
    for comp, var in watch.values():
        obs.start_time_series(index[comp], refs[comp][var], CosimVariableType.REAL)
    if not ex.simulate_until(target_time=n * step_ns):
        raise RuntimeError("libcosim simulate_until failed")
    cols, times = {}, None
    for key, (comp, var) in watch.items():
        t_ns, _, values = obs.time_series_real_samples(index[comp], refs[comp][var], from_step=0,
                                                       sample_count=n + 1)
        cols[key] = np.array(values, dtype=float)
        times = np.array(t_ns, dtype=float) * 1e-9
    out = np.zeros(len(times), dtype=[("time", float)] + [(k, float) for k in COLUMNS])
    out["time"] = times
    for k, v in cols.items():
        out[k] = v
    return out


def stopped_at(res: np.ndarray) -> float:
    """Time [s] of the first sample with the disc at rest (disc_speed <= 0), inf if it turns
    to the end."""
    rest = np.flatnonzero(np.asarray(res["disc_speed"], dtype=float) <= 0.0)
    return float(res["time"][rest[0]]) if rest.size else math.inf


def onset(res: np.ndarray, p: Parameters, pressure: float = braking.STOP_PRESSURE,
          skip: float = 0.3):
    """Onset of growth in a closed-loop result of brake p: (time, disc speed [rpm], the
    eigenvalue critical speed [rpm] of p at `pressure` [Pa]). Only while the disc turns: a
    growth measured on data from after the disc stopped (the stuck brake, docs/model.md) is
    not an onset; time and speed are nan when there is none."""
    t = res["time"]
    c, g = metrics.envelope_rate_series(t, res["a_y1"], braking.ENVELOPE_WINDOW,
                                        braking.ENVELOPE_SPAN, braking.ENVELOPE_STEP)
    # the slope at a centre c is fitted to the envelope over c +- span/2, each envelope value
    # to the signal over +- window/2: only slopes whose data all come from the turning disc
    reach = 0.5 * (braking.ENVELOPE_SPAN + braking.ENVELOPE_WINDOW)
    turning = c + reach <= stopped_at(res)
    t_on = braking.first_upward_crossing(c[turning], g[turning], after=skip)
    rpm = units.rpm_from_rad_s(float(np.interp(t_on, t, res["disc_speed"]))) if math.isfinite(t_on) \
        else math.nan
    return t_on, rpm, critical_speed(units.force_from_pressure(pressure, p), p=p)


def onset_words(res: np.ndarray, p: Parameters, pressure: float = braking.STOP_PRESSURE,
                skip: float = 0.3) -> str:
    """onset() as the line `discbrake vehicle` prints: the onset, or what is the case (no
    onset within the run, or none while the disc turned), beside the critical speed in words."""
    t_on, rpm, crit = onset(res, p, pressure, skip)
    t_end = float(res["time"][-1])
    t_stop = stopped_at(res)
    if math.isfinite(t_on):
        head = f"vibration starts to grow at t = {t_on:.3f} s, disc speed {rpm:.1f} rpm"
    elif math.isfinite(t_stop):
        head = (f"no onset while the disc turned (it stopped at t = {t_stop:.3f} s; a growth "
                "after that is not an onset: the linings stick)")
    else:
        head = f"no onset within the run (0 to {t_end:g} s)"
    F = units.force_from_pressure(pressure, p)
    clause = braking.critical_speed_words(crit, F, p, label="eigenvalue critical speed")
    return f"{head}; at {units.mpa_from_pa(pressure):g} MPa: {clause}"


def write_files(loop: ClosedLoop, outdir: Path, stem: str = "closed_loop") -> list[Path]:
    outdir = Path(outdir)
    outdir.mkdir(parents=True, exist_ok=True)
    written = []
    for way, res in loop.results.items():
        path = outdir / f"{stem}_{way}.csv"
        np.savetxt(path, np.column_stack([res[c] for c in res.dtype.names]), delimiter=",",
                   header=csv_header(res.dtype.names), comments="", fmt="%.17g")
        written.append(path)
    plt = figures.pyplot()

    fig, ax = plt.subplots(3, 1, figsize=(9, 8), sharex=True)
    for way, res in loop.results.items():
        ls = {"master": "-", "container": "--", "ssp": ":", "libcosim": "-."}.get(way, "-")
        ax[0].plot(res["time"], res["vehicle_speed"] / units.KMH, ls, label=way)
        ax[1].plot(res["time"], res["brake_torque"], ls, lw=0.6, label=way)
        ax[2].plot(res["time"], res["a_y1"], ls, lw=0.4, label=way)
    ax[0].set_ylabel("vehicle speed [km/h]")
    ax[1].set_ylabel("brake torque [N m]")
    ax[2].set_ylabel("a_y1 [m/s$^2$]")
    ax[2].set_xlabel("time [s]")
    ax[0].legend(fontsize=8)
    gaps = "; ".join(f"{k} {a.worst_rel:.2g}" for k, a in loop.agreement.items())
    ax[0].set_title(f"Quarter vehicle braked by the brake FMU, closed loop, h = {loop.step:g} s\n"
                    f"worst relative difference between the runs: {gaps}", fontsize=9)
    late = res["time"] > 0.5
    lim = 1.2 * float(np.max(np.abs(res["a_y1"][late]))) if late.any() else None
    if lim:
        ax[2].set_ylim(-lim, lim)
    written.append(figures.save(fig, outdir / f"{stem}.png"))
    return written
