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
