"""The brake FMU under independent importers, at one constant operating point.

* ``fmpy``: fmpy.simulate_fmu (the harness's own importer);
* ``libcosim``: the Open Simulation Platform's libcosim (C++) through libcosimpy;
* ``container``: the brake FMU inside an fmu-manipulation-toolbox container, run by fmpy;
* ``c_host``: a plain C host (c_host/fmi2_cs_host.c beside this module, package data),
  compiled with the FMI headers FMPy ships, in its own process, with libpython preloaded
  and PYTHONHOME set.

Every importer sets brake_pressure and disc_speed before initialization, steps with
the same fixed communication step and samples the outputs at every communication
point; ``compare`` reports the largest relative difference per output.
"""
from __future__ import annotations

import os
import shutil
import subprocess
import sys
import sysconfig
import tempfile
from pathlib import Path
from typing import Mapping, Sequence

import numpy as np

from harness.errors import UsageError

C_HOST_SOURCE = Path(__file__).resolve().parent / "c_host" / "fmi2_cs_host.c"
OUTPUTS = ("a_y1", "a_y2", "a_yc", "a_x1", "y1", "v_y1", "Ff1", "brake_torque")


def _vrs(fmu_path: Path) -> dict:
    from fmpy import read_model_description

    md = read_model_description(str(fmu_path))
    return {v.name: v.valueReference for v in md.modelVariables}


def _table(time, columns: Mapping[str, Sequence[float]]) -> np.ndarray:
    out = np.zeros(len(time), dtype=[("time", float)] + [(k, float) for k in columns])
    out["time"] = time
    for k, v in columns.items():
        out[k] = v
    return out


def run_fmpy(fmu_path, start: Mapping[str, float], stop_time: float, step: float,
             outputs: Sequence[str] = OUTPUTS) -> np.ndarray:
    from fmpy import simulate_fmu

    res = simulate_fmu(str(fmu_path), start_time=0.0, stop_time=stop_time, step_size=step,
                       output_interval=step, start_values=dict(start), output=list(outputs))
    return _table(res["time"], {k: res[k] for k in outputs})


def libcosim_available() -> tuple[bool, str]:
    """(True, '') if libcosimpy imports and its libcosimc loads, else (False, reason)."""
    try:
        from libcosimpy.CosimExecution import CosimExecution  # noqa: F401
    except Exception as exc:  # ImportError, OSError from the shared library
        return False, f"libcosimpy not usable here: {type(exc).__name__}: {exc}"
    return True, ""


def run_libcosim(fmu_path, start: Mapping[str, float], stop_time: float, step: float,
                 outputs: Sequence[str] = OUTPUTS) -> np.ndarray:
    """Run with libcosim's fixed-step algorithm; samples t = 0 .. stop_time - step.

    libcosim counts time in integer nanoseconds (step must be a whole number of ns)
    and its time-series observer returns the samples of steps 0 .. n - 1.
    """
    from libcosimpy.CosimEnums import CosimVariableType
    from libcosimpy.CosimExecution import CosimExecution
    from libcosimpy.CosimLogging import CosimLogLevel, log_output_level
    from libcosimpy.CosimObserver import CosimObserver
    from libcosimpy.CosimSlave import CosimLocalSlave

    log_output_level(CosimLogLevel.WARNING)
    step_ns = int(round(step * 1e9))
    if abs(step_ns * 1e-9 - step) > 1e-15:
        raise UsageError(f"step {step!r} s is not a whole number of nanoseconds")
    n = int(round(stop_time / step))
    vr = _vrs(Path(fmu_path))
    ex = CosimExecution.from_step_size(step_size=step_ns)
    idx = ex.add_local_slave(local_slave=CosimLocalSlave(fmu_path=str(fmu_path),
                                                         instance_name="brake"))
    for name, value in start.items():
        ex.real_initial_value(idx, vr[name], float(value))
    obs = CosimObserver.create_time_series(buffer_size=n + 10)
    ex.add_observer(obs)
    for name in outputs:
        obs.start_time_series(idx, vr[name], CosimVariableType.REAL)
    if not ex.simulate_until(target_time=n * step_ns):
        raise RuntimeError("libcosim simulate_until failed")
    cols, times = {}, None
    for name in outputs:
        t_ns, _, values = obs.time_series_real_samples(idx, vr[name], from_step=0,
                                                       sample_count=n + 1)
        cols[name] = np.array(values, dtype=float)
        times = np.array(t_ns, dtype=float) * 1e-9
    return _table(times, cols)


def run_container(fmu_path, start: Mapping[str, float], stop_time: float, step: float,
                  outputs: Sequence[str] = OUTPUTS, workdir: str | Path | None = None) -> np.ndarray:
    """The brake FMU inside an fmucontainer (inputs exposed under their names), run by fmpy."""
    from harness.simulation import container

    tmp = Path(workdir) if workdir else Path(tempfile.mkdtemp(prefix="brake_container_"))
    path = container.brake_container(fmu_path, tmp / "brake_container.fmu", step=step)
    return run_fmpy(path, start, stop_time, step, outputs)


def libpython() -> Path:
    """The shared libpython of this interpreter (LIBDIR/INSTSONAME), to preload into C hosts."""
    libdir = sysconfig.get_config_var("LIBDIR")
    name = sysconfig.get_config_var("INSTSONAME") or sysconfig.get_config_var("LDLIBRARY")
    path = Path(libdir or "") / (name or "")
    if not (libdir and name and path.is_file()):
        raise FileNotFoundError(f"no shared libpython found (LIBDIR={libdir!r}, INSTSONAME={name!r}); "
                                "a Python built with --enable-shared is needed for C hosts")
    return path


def compile_c_host(output: str | Path, source: Path = C_HOST_SOURCE, windows: bool = False) -> Path:
    """Compile the C host with the FMI 2.0 headers that FMPy ships; return the executable.
    windows: a win64 .exe instead, with the mingw-w64 cross compiler (x86_64-w64-mingw32-gcc;
    the same source, LoadLibrary under _WIN32), to run under wine (harness.simulation.wine)."""
    import fmpy

    if windows:
        from harness.building.native_build import MINGW, cross_compiler

        cc = cross_compiler()
        if cc is None:
            raise FileNotFoundError(f"no {MINGW} on PATH (apt-get install gcc-mingw-w64-x86-64)")
    else:
        cc = shutil.which("cc") or shutil.which("gcc")
        if cc is None:
            raise FileNotFoundError("no C compiler (cc/gcc) on PATH")
    include = Path(fmpy.__file__).parent / "c-code"
    output = Path(output)
    proc = subprocess.run([cc, "-O2", "-std=c99", "-Wall", "-I", str(include), str(source), "-o",
                           str(output), *(() if windows else ("-ldl",))], capture_output=True, text=True)
    if proc.returncode != 0:
        raise RuntimeError(f"compiling {source} failed:\n{proc.stderr}")
    return output


def c_host_environment() -> dict:
    """Environment for a C host running a pythonfmu FMU.

    LD_PRELOAD: the shared libpython (pythonfmu's binary does not link it itself);
    PYTHONHOME: that Python's prefix, or the embedded interpreter may pick up another
    Python's standard library (seen here: /usr/lib/python3.11 with pyenv's libpython,
    failing in hashlib). Nothing else: pythonfmu's Python package is inside the FMU
    (resources/pythonfmu) and the FMUs' run-time code is standard library only, so no
    PYTHONPATH is set (and any inherited one is removed, to prove the FMU self-contained).
    """
    env = dict(os.environ)
    env["LD_PRELOAD"] = str(libpython())
    env["PYTHONHOME"] = sys.base_prefix
    env.pop("PYTHONPATH", None)
    return env


def windows_path(path: str | Path) -> str:
    """The path wine's Z: drive (the root of the linux file system) gives path."""
    return "Z:" + str(Path(path).resolve()).replace("/", "\\")


def c_host_command(fmu_path, start: Mapping[str, float], stop_time: float, step: float,
                   outputs: Sequence[str] = OUTPUTS, host: str | Path | None = None,
                   workdir: str | Path | None = None, options: Sequence[str] = (),
                   windows: bool = False) -> list[str]:
    """The command line of the C host on the FMU (extracted into workdir; the host compiled
    there if not given). options: the host's own (--time, --cycles N). windows: the win64 host
    on binaries/win64/*.dll, the paths as wine sees them (run it with wine, see
    harness.simulation.wine)."""
    from fmpy import extract, read_model_description

    tmp = Path(workdir) if workdir else Path(tempfile.mkdtemp(prefix="c_host_"))
    tmp.mkdir(parents=True, exist_ok=True)
    host = Path(host) if host else compile_c_host(tmp / ("fmi2_cs_host.exe" if windows else "fmi2_cs_host"),
                                                  windows=windows)
    md = read_model_description(str(fmu_path))
    unzip = Path(extract(str(fmu_path), unzipdir=str(tmp / "fmu")))
    identifier = md.coSimulation.modelIdentifier
    if windows:
        lib = windows_path(unzip / "binaries" / "win64" / f"{identifier}.dll")
        resources = "file:///" + windows_path(unzip / "resources").replace("\\", "/")
    else:
        lib = str(unzip / "binaries" / "linux64" / f"{identifier}.so")
        resources = (unzip / "resources").as_uri()
    vr = {v.name: v.valueReference for v in md.modelVariables}
    args = [str(host), *options, lib, resources, md.guid, repr(stop_time), repr(step), str(len(start))]
    for name, value in start.items():
        args += [str(vr[name]), repr(float(value))]
    args += [str(vr[name]) for name in outputs]
    return args


def run_c_host(fmu_path, start: Mapping[str, float], stop_time: float, step: float,
               outputs: Sequence[str] = OUTPUTS, host: str | Path | None = None,
               workdir: str | Path | None = None, env: Mapping[str, str] | None = None) -> np.ndarray:
    """Run the FMU in the compiled C host (compiled into workdir if host is not given).

    env: the host's environment (default c_host_environment(); `discbrake host-env`
    prints the same two variables as shell export lines). A native FMU (the twin) needs
    none of it: pass env={} to run it in a clean environment."""
    args = c_host_command(fmu_path, start, stop_time, step, outputs, host, workdir)
    proc = subprocess.run(args, capture_output=True, text=True,
                          env=dict(env) if env is not None else c_host_environment())
    if proc.returncode != 0:
        raise RuntimeError(f"C host failed (exit {proc.returncode}):\n{proc.stderr[-2000:]}")
    data = np.loadtxt(proc.stdout.splitlines(), delimiter=",", ndmin=2)
    return _table(data[:, 0], {k: data[:, i + 1] for i, k in enumerate(outputs)})


def compare(a: np.ndarray, ref: np.ndarray) -> dict:
    """Largest |a - ref| / max|ref| per output over the samples both have (aligned on time)."""
    n = min(len(a), len(ref))
    if not np.allclose(a["time"][:n], ref["time"][:n], rtol=0, atol=1e-9):
        raise UsageError("the results are not sampled at the same times")
    out = {}
    for k in a.dtype.names:
        if k == "time" or k not in ref.dtype.names:
            continue
        scale = float(np.max(np.abs(ref[k][:n])))
        d = float(np.max(np.abs(a[k][:n] - ref[k][:n])))
        out[k] = d / scale if scale > 0 else d
    return out


# --------------------------------------------------------------------------- Model Exchange
# The native twin's ME interface in importers that are not fmpy (issue 26): fmi4c (through
# benchmarks/fmi4c_me_driver.c, a thin driver over fmi4c's API) and OMSimulator (a strongly
# coupled system, oms_system_sc, with its own CVODE), each run in a bare environment (env -i),
# and fmpy's ME run of the same case to compare them with. docs/hosting.md, "Model Exchange in
# OMSimulator and fmi4c"; benchmarks/me_importers.py.

#: the reference set's signals (harness.validation.reference_set.SIGNALS)
ME_SIGNALS = ("a_y1", "a_y2", "a_yc", "a_x1", "a_x2", "y1", "yc", "v_y1")
FMI4C_DRIVER_SOURCE = Path(__file__).resolve().parents[2] / "benchmarks" / "fmi4c_me_driver.c"


def fmi_version(fmu_path) -> int:
    """2 or 3: the FMI version of the FMU's modelDescription."""
    from fmpy import read_model_description

    return int(read_model_description(str(fmu_path)).fmiVersion[0])


def on_grid(time: np.ndarray, columns: Mapping[str, np.ndarray], grid: np.ndarray) -> dict:
    """Columns of a result with event rows (an event is two rows at the same time: the left
    and the right limit) at the times of grid: at a grid time the last row at or before it and
    the next row, linearly interpolated (exact at a row's own time; at an event time the right
    limit, as fmpy's "last row at each time"). Raises UsageError if the result does not span the
    grid."""
    time = np.asarray(time, dtype=float)
    if time[0] > grid[0] + 1e-12 or time[-1] < grid[-1] - 1e-9:
        raise UsageError(f"the result spans {time[0]:g} .. {time[-1]:g} s, not the grid "
                         f"{grid[0]:g} .. {grid[-1]:g} s")
    i = np.clip(np.searchsorted(time, grid + 1e-12, side="right") - 1, 0, time.size - 1)
    j = np.minimum(i + 1, time.size - 1)
    span = time[j] - time[i]
    w = np.where(span > 0, (grid - time[i]) / np.where(span > 0, span, 1.0), 0.0)
    w = np.clip(w, 0.0, 1.0)
    return {k: (1.0 - w) * np.asarray(v)[i] + w * np.asarray(v)[j] for k, v in columns.items()}


def repeated_times(time: np.ndarray) -> int:
    """The number of events in a result that records an event as a repeated time."""
    return int(np.sum(np.diff(np.asarray(time, dtype=float)) == 0.0))


def run_fmpy_me(fmu_path, start: Mapping[str, float], stop_time: float, output_interval: float,
                outputs: Sequence[str] = ME_SIGNALS) -> tuple[np.ndarray, int]:
    """fmpy's Model Exchange run (CVode at harness.simulation.fmu.ME_RELATIVE_TOLERANCE, as
    FMURunner(interface="me"), FMI 2.0 or 3.0) on the output grid, and its number of events."""
    from fmpy import simulate_fmu

    from harness.simulation.fmu import ME_RELATIVE_TOLERANCE

    res = simulate_fmu(str(fmu_path), fmi_type="ModelExchange", solver="CVode",
                       relative_tolerance=ME_RELATIVE_TOLERANCE, start_time=0.0,
                       stop_time=stop_time, output_interval=output_interval,
                       start_values=dict(start), output=list(outputs), record_events=True)
    grid = output_interval * np.arange(int(round(stop_time / output_interval)) + 1)
    cols = on_grid(res["time"], {k: res[k] for k in outputs}, grid)
    return _table(grid, cols), repeated_times(res["time"])


def compile_fmi4c_driver(fmi4c: str | Path, output: str | Path) -> Path:
    """Compile benchmarks/fmi4c_me_driver.c against an fmi4c tree (robbr48/fmi4c: include/ and
    3rdparty/fmi headers, the shared libfmi4c.so in build/ or beside the tree's root), with
    an rpath to the library so that it runs in an empty environment."""
    fmi4c = Path(fmi4c)
    libs = [p for p in (fmi4c / "build" / "libfmi4c.so", fmi4c / "libfmi4c.so") if p.is_file()]
    if not (fmi4c / "include" / "fmi4c.h").is_file() or not libs:
        raise UsageError(f"{fmi4c}: not a built fmi4c tree (needs include/fmi4c.h and "
                         "build/libfmi4c.so: docs/hosting.md, 'Model Exchange in OMSimulator and fmi4c')")
    cc = shutil.which("cc") or shutil.which("gcc")
    if cc is None:
        raise FileNotFoundError("no C compiler (cc/gcc) on PATH")
    lib = libs[0].parent
    output = Path(output)
    proc = subprocess.run([cc, "-O2", "-std=c99", "-Wall", "-Wextra", "-Werror",
                           "-I", str(fmi4c / "include"), "-I", str(fmi4c / "3rdparty"),
                           str(FMI4C_DRIVER_SOURCE), "-o", str(output), "-L", str(lib), "-lfmi4c",
                           f"-Wl,-rpath,{lib}", "-lm"], capture_output=True, text=True)
    if proc.returncode != 0:
        raise RuntimeError(f"compiling {FMI4C_DRIVER_SOURCE} failed:\n{proc.stderr}")
    return output


def _start_arguments(start: Mapping[str, float]) -> list[str]:
    return [f"{k}={float(v)!r}" for k, v in start.items()]


def run_fmi4c_me(fmu_path, start: Mapping[str, float], stop_time: float, output_interval: float,
                 driver: str | Path, step: float = 1e-5, outputs: Sequence[str] = ME_SIGNALS,
                 workdir: str | Path | None = None) -> tuple[np.ndarray, dict]:
    """The FMU's ME interface (FMI 2.0 or 3.0) under fmi4c (the compiled fmi4c_me_driver: RK4
    at `step`, located state events) in an empty environment; (table on the output grid,
    {"events", "iterations", "derivatives"})."""
    tmp = Path(workdir) if workdir else Path(tempfile.mkdtemp(prefix="fmi4c_me_"))
    args = [str(driver), str(Path(fmu_path).resolve()), repr(float(stop_time)),
            repr(float(output_interval)), repr(float(step)), *_start_arguments(start), "--",
            *outputs]
    proc = subprocess.run(args, capture_output=True, text=True, env={}, cwd=tmp)
    if proc.returncode != 0:
        raise RuntimeError(f"fmi4c_me_driver failed (exit {proc.returncode}):\n{proc.stderr[-2000:]}")
    words = proc.stderr.strip().splitlines()[-1].split()
    stats = {words[k]: int(words[k + 1]) for k in range(0, len(words) - 1, 2)}
    data = np.loadtxt(proc.stdout.splitlines()[1:], delimiter=",", ndmin=2)
    return _table(data[:, 0], {k: data[:, i + 1] for i, k in enumerate(outputs)}), stats


OMS_SCRIPT = """\
oms_setCommandLineOption("--suppressPath=true")
oms_setTempDirectory({tmp})
oms_setWorkingDirectory({tmp})
oms_newModel("model")
oms_addSystem("model.root", oms_system_sc)
oms_addSubModel("model.root.brake", {fmu})
oms_setSolver("model.root", oms_solver_sc_cvode)
oms_setTolerance("model.root", {atol!r}, {rtol!r})
oms_setVariableStepSize("model.root", {h0!r}, 1e-12, {max_step!r})
oms_setResultFile("model", {result})
oms_setStopTime("model", {stop!r})
{start}
oms_instantiate("model")
oms_initialize("model")
oms_simulate("model")
oms_terminate("model")
oms_delete("model")
"""


def _lua_string(s) -> str:
    return '"' + str(s).replace("\\", "\\\\").replace('"', '\\"') + '"'


def omsimulator_script(fmu_path, start: Mapping[str, float], stop_time: float, result: str | Path,
                       tmp: str | Path, max_step: float = 1e-5, relative_tolerance: float | None = None,
                       outputs: Sequence[str] = ME_SIGNALS) -> str:
    """The Lua script that runs the FMU's FMI 2.0 ME interface in an OMSimulator strongly coupled
    system with CVODE: start values set before instantiation (oms_setReal / oms_setBoolean),
    CVODE's relative tolerance that of fmpy's ME runs (harness.simulation.fmu.ME_RELATIVE_
    TOLERANCE) and its absolute tolerance, as fmpy's, rtol x the states' nominals (OMSimulator
    takes 0.01 x absoluteTolerance x nominal), steps of at most max_step, every step and each
    event (left and right limit) in the result file, only the output signals recorded."""
    from harness.simulation.fmu import ME_RELATIVE_TOLERANCE

    rtol = ME_RELATIVE_TOLERANCE if relative_tolerance is None else relative_tolerance
    lines = []
    for name, value in start.items():
        cref = _lua_string(f"model.root.brake.{name}")
        if isinstance(value, bool):
            lines.append(f"oms_setBoolean({cref}, {'true' if value else 'false'})")
        else:
            lines.append(f"oms_setReal({cref}, {float(value)!r})")
    lines.append('oms_removeSignalsFromResults("model", ".*")')
    lines += [f'oms_addSignalsToResults("model", {_lua_string("model.root.brake." + k)})'
              for k in outputs]
    return OMS_SCRIPT.format(tmp=_lua_string(tmp), fmu=_lua_string(Path(fmu_path).resolve()),
                             atol=100.0 * rtol, rtol=rtol, h0=min(1e-6, max_step), max_step=max_step,
                             result=_lua_string(result), stop=float(stop_time), start="\n".join(lines))


def run_omsimulator_me(fmu_path, start: Mapping[str, float], stop_time: float,
                       output_interval: float, omsimulator: str | Path, max_step: float | None = None,
                       outputs: Sequence[str] = ME_SIGNALS, workdir: str | Path | None = None,
                       relative_tolerance: float | None = None) -> tuple[np.ndarray, dict]:
    """The FMU's FMI 2.0 ME interface in OMSimulator (its own CVODE, see omsimulator_script), the
    OMSimulator binary running the Lua script in an empty environment; (table on the output grid,
    linearly interpolated between OMSimulator's steps of at most max_step; {"events": repeated
    result times, "rows": the result file's rows, "warnings": OMSimulator's warning lines}).

    max_step (default output_interval): OMSimulator's SC system steps from one multiple of it to
    the next (CVODE, its step size controlled by the tolerances, at most max_step, stops there and
    at each event), writing a result row at each, so with max_step = output_interval the rows are
    the output grid and nothing is interpolated."""
    max_step = output_interval if max_step is None else max_step
    if fmi_version(fmu_path) != 2:
        raise UsageError(f"{fmu_path}: OMSimulator imports Model Exchange FMUs of FMI 2.0 only")
    tmp = Path(workdir) if workdir else Path(tempfile.mkdtemp(prefix="omsimulator_me_"))
    tmp = tmp.resolve()
    (tmp / "oms").mkdir(parents=True, exist_ok=True)
    result = tmp / "result.csv"
    script = tmp / "run.lua"
    script.write_text(omsimulator_script(fmu_path, start, stop_time, result, tmp / "oms",
                                         max_step, relative_tolerance, outputs))
    proc = subprocess.run([str(omsimulator), str(script)], capture_output=True, text=True, env={},
                          cwd=tmp)
    log = proc.stdout + proc.stderr
    if proc.returncode != 0 or "error:" in log or not result.is_file():
        raise RuntimeError(f"OMSimulator failed (exit {proc.returncode}):\n{log[-2000:]}")
    with open(result) as f:
        header = [h.strip() for h in f.readline().split(",")]
    data = np.loadtxt(result, delimiter=",", skiprows=1, ndmin=2)
    t = data[:, 0]
    cols = {}
    for k in outputs:
        cols[k] = data[:, header.index(f"model.root.brake.{k}")]
    grid = output_interval * np.arange(int(round(stop_time / output_interval)) + 1)
    events = repeated_times(t[t < t[-1]])  # OMSimulator writes the stop time three times
    # every step is a result row (CVODE's own statistics restart at each event's CVodeReInit)
    stats = {"events": events, "rows": int(t.size),
             # e.g. "could not load the FMI schema file" of a binary run outside its install
             # layout (bin/OMSimulator beside share/OMSimulator/schema): then the FMU's
             # modelDescription is not validated against the FMI 2.0 schema
             "warnings": sum(1 for line in log.splitlines() if line.startswith("warning:"))}
    return _table(grid, on_grid(t, cols, grid)), stats


def me_nrmse(a: np.ndarray, ref: np.ndarray, window: tuple[float, float] | None = None) -> dict:
    """Per output: RMS(a - ref) / RMS(ref) (harness.analysis.metrics.normalized_rms_error, the
    measure of `discbrake validate`) over the samples of both in window [s] (None: all)."""
    from harness.analysis import metrics

    n = min(len(a), len(ref))
    if not np.allclose(a["time"][:n], ref["time"][:n], rtol=0, atol=1e-9):
        raise UsageError("the results are not sampled at the same times")
    t = ref["time"][:n]
    t0, t1 = (t[0], None) if window is None else window
    return {k: float(metrics.normalized_rms_error(metrics.window(t, a[k][:n], t0, t1),
                                                  metrics.window(t, ref[k][:n], t0, t1)))
            for k in a.dtype.names if k != "time" and k in ref.dtype.names}
