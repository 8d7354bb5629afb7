"""Run the DiscBrake7DOF FMU through fmpy.

``simulate(...)`` runs one operating point or input profile; ``FMURunner`` keeps one
extracted FMU and one instance alive for many runs (sweeps: one runner per worker
process). Both always pass fmpy an ``output_interval`` (the communication step),
never a ``timeout``, capture the FMU's log messages, and raise ``FMURunError``
with the FMU's logged reason if a call fails or the result stops short of
stop_time, so a failed run can never pass for a short one.

Units at this interface: clamp force in N or pressure in Pa, disc speed in rpm or
rad/s, time in s.
"""
from __future__ import annotations

import functools
import math
import os
import re
import shutil
import tempfile
import weakref
from pathlib import Path
from typing import Mapping, Sequence

import numpy as np

from dataclasses import fields

from discbrake7dof.physics import Parameters

from harness.paths import DEFAULT_FMU
from harness.errors import UsageError


from harness.limits import DEFAULT_MAX_ROWS, PROGRESS_STEPS  # noqa: E402,F401  (re-exported)


def check_size(duration: float, output_interval: float, n_columns: int, max_rows: int) -> int:
    """Rows a run records; UsageError with rows, bytes and what to change if over max_rows."""
    if not (duration > 0 and math.isfinite(duration)):
        raise UsageError(f"the run must be longer than 0 s, got {duration!r} s")
    if not (output_interval > 0 and math.isfinite(output_interval)):
        raise UsageError(f"output_interval must be finite and > 0, got {output_interval!r}")
    rows = math.floor(duration / output_interval + 1e-9) + 1
    if rows > max_rows:
        size = rows * (n_columns + 1) * 8
        raise UsageError(
            f"the run would record {rows:.3g} time points x {n_columns + 1} columns = "
            f"{size / 2**30:.3g} GiB of results (limit: {max_rows:.3g} rows); shorten the stop "
            "time, lengthen the output interval, or raise the limit (--max-rows, or max_rows= "
            "from Python) if this machine can hold it")
    return int(rows)


class _Bar:
    def __init__(self, total: int, duration: float, enabled, desc: str = "FMU run"):
        from tqdm import tqdm

        self.bar = tqdm(total=round(duration, 9), unit="s", desc=desc, disable=None if enabled is None
                        else not enabled, dynamic_ncols=True,
                        bar_format="{desc}: {percentage:3.0f}%|{bar}| {n:.3g}/{total:.3g} s "
                                   "[{elapsed}<{remaining}]")
        self.every = max(1, total // 200)
        self.k = 0
        self.t = 0.0

    def step(self, time, recorder):
        self.k += 1
        if self.k % self.every == 0:
            self.bar.update(time - self.t)
            self.t = time
        return True  # False would make fmpy stop the run (silently)

    def close(self):
        self.bar.close()


def progress_bar(steps: int, progress, duration: float, desc: str = "FMU run"):
    """A tqdm bar over `duration` simulated seconds for a run of `steps` steps, or None for
    runs of at most PROGRESS_STEPS steps or progress False (None: only on a terminal)."""
    if progress is False or steps <= PROGRESS_STEPS:
        return None
    return _Bar(steps, duration, progress, desc)


class FMURunError(RuntimeError):
    """The FMU refused a call or a run ended early; ``messages`` holds the FMU's log."""

    def __init__(self, message: str, messages: Sequence[str] = ()):
        self.messages = list(messages)
        detail = "; ".join(m for m in self.messages if m.startswith(("[ERROR]", "[FATAL]")))
        super().__init__(message + (f" -- FMU says: {detail}" if detail else ""))


class StartValuesRefused(UsageError, FMURunError):
    """The FMU refused the values it was given (a parameter or setting it rejects, e.g.
    max_step = 0, or an input that is not finite): the user's input, not a failure of the
    tool (exit 2, with the FMU's own reason). Still an FMURunError, for callers that record
    a failed run."""

    def __init__(self, reasons: Sequence[str], fmu: str | Path, messages: Sequence[str] = ()):
        self.messages = list(messages)
        self.reasons = list(reasons)
        self.fmu = str(fmu)
        Exception.__init__(self, f"the FMU {fmu} refused the values it was given: "
                           + "; ".join(self.reasons))

    def __reduce__(self):  # whole across a worker process boundary (the engine pickles it)
        return type(self), (self.reasons, self.fmu, self.messages)


#: what the FMUs' (pythonfmu and native) messages say when they refuse a value they were
#: given: the parameter checks ("invalid parameter: ...") and the finite-value checks of
#: fmi_slave.py and fmi2_cs.c/fmi3_cs.c ("parameter m1 must be finite, got nan")
_REFUSAL = re.compile(r"^\[ERROR\] (?:invalid parameter: (?P<why>.+)|(?P<finite>(?:parameter|input) "
                      r"\w+ must be finite, got .+))$", re.S)


def run_error(message: str, messages: Sequence[str], fmu: str | Path) -> FMURunError:
    """The error for a failed FMU call: StartValuesRefused when the FMU's log says it refused a
    value it was given (and why), else FMURunError (a failure the user's input does not
    explain stays an internal error)."""
    reasons = []
    for m in messages:
        hit = _REFUSAL.match(m)
        if hit and (hit["why"] or hit["finite"]) not in reasons:
            reasons.append(hit["why"] or hit["finite"])
    if reasons:
        return StartValuesRefused(reasons, fmu, messages)
    return FMURunError(message, messages)


def operating_point_start_values(p: Parameters, F: float | None = None,
                                 pressure: float | None = None, rpm: float | None = None,
                                 disc_speed: float | None = None) -> dict:
    """FMU input start values from a clamp force [N] or pressure [Pa] (F = pressure *
    p.A_piston) and a speed [rpm or rad/s] on brake p (harness.operating_point.OperatingPoint:
    that one also carries the parameters into the start values)."""
    from harness.operating_point import OperatingPoint

    op = OperatingPoint.of(F=F, pressure=pressure, rpm=rpm, Omega=disc_speed, parameters=p)
    return {"brake_pressure": op.pressure, "disc_speed": op.Omega}


#: the FMI interfaces by their --interface name (FMURunner's interface), as outputs name them
INTERFACE_NAMES = {"cs": "Co-Simulation", "me": "Model Exchange"}


def check_is_fmu(path: str | Path, option: str = "--fmu") -> Path:
    """path, if it is an FMU file (a zip archive with a modelDescription.xml that fmpy reads
    and validates); UsageError naming what it is otherwise (a CSV given as --fmu must not end
    in a zip error, a description without a start value not in an internal error)."""
    import zipfile

    path = Path(path)
    if not path.is_file():
        what = "is a folder, not an FMU file" if path.is_dir() else "does not exist"
        raise UsageError(f"{option} {path}: {what}")
    try:
        with zipfile.ZipFile(path) as z:
            names = set(z.namelist())
    except (zipfile.BadZipFile, OSError) as exc:
        raise UsageError(f"{option} {path}: not an FMU (an FMU is a zip archive with a "
                         f"modelDescription.xml; this file is not a zip archive: {exc})") from None
    if "modelDescription.xml" not in names:
        raise UsageError(f"{option} {path}: not a usable FMU (the archive has no modelDescription.xml)")
    description(path, option)
    return path


def description(path: str | Path, option: str = "--fmu"):
    """fmpy's ModelDescription of the FMU at path, read and validated once per file version
    (path, size, modification time); UsageError naming option when fmpy refuses it."""
    p = Path(path).absolute()
    st = p.stat()
    try:
        return _description(str(p), st.st_size, st.st_mtime_ns)
    except Exception as exc:  # noqa: BLE001 - fmpy's ValidationError, lxml's XMLSyntaxError, ...
        raise UsageError(f"{option} {p}: not a usable FMU: its modelDescription.xml is "
                         f"refused ({type(exc).__name__}: {exc})") from None


@functools.lru_cache(maxsize=16)
def _description(path: str, size: int, mtime_ns: int):
    """read_model_description, once per file version (a refusal is not kept: it raises)."""
    from fmpy import read_model_description

    return read_model_description(path)


def fmu_brake(fmu_path: str | Path) -> Parameters:
    """The brake an FMU was built with: physics.Parameters from the start values of its
    modelDescription (a build with a baked parameter set carries its own brake). UsageError
    for a file that is not one of this project's brake FMUs, or one without a start value for
    every physics parameter (whose brake would be part guesswork: never the paper's values
    filled in)."""
    return fmu_start_values(fmu_path)[0]


def fmu_start_values(fmu_path: str | Path) -> tuple[Parameters, dict]:
    """(fmu_brake's Parameters, {FMU setting: typed start value}) of the FMU at fmu_path: the
    brake and the settings (max_step [s], start_at_equilibrium) the build carries."""
    from discbrake7dof import interface
    from discbrake7dof.physics import DEFAULT as PAPER
    from harness.brake import parse_setting
    from harness.operating_point import parameters_from

    path = check_is_fmu(fmu_path)
    md = description(path)
    names = [f.name for f in fields(Parameters)]
    starts = {v.name: v.start for v in md.modelVariables
              if v.causality == "parameter" and v.start is not None}
    values = {n: float(starts[n]) for n in names if n in starts}
    if "disc_speed" not in {v.name for v in md.modelVariables} or not values:
        raise UsageError(f"--fmu {path}: not a DiscBrake7DOF brake FMU (model "
                         f"{md.modelName!r} has no disc_speed input and no brake parameters)")
    missing = [n for n in names if n not in values]
    if missing:
        raise UsageError(f"--fmu {path}: the FMU has no parameter start value for "
                         f"{', '.join(missing)}: its brake is not known (rebuild it with "
                         "build_fmu.py)")
    settings = {n: parse_setting(n, starts[n], f"--fmu {path}: start value of")
                for n in interface.SETTINGS if n in starts}
    return parameters_from(values, PAPER), settings


#: folders of extracted FMUs not removed yet (this process)
_EXTRACTED: set = set()


def _remove_extracted_folder(path: str) -> None:
    shutil.rmtree(path, ignore_errors=True)
    _EXTRACTED.discard(path)


def remove_extracted() -> None:
    """Remove every extracted-FMU folder of this process still there (for a process that
    ends with os._exit, which runs no finalizer)."""
    for path in list(_EXTRACTED):
        _remove_extracted_folder(path)


def check_model_exchange(path: str | Path, md) -> None:
    """UsageError unless model description md (of the FMU at path) has a Model Exchange interface
    fmpy's CVode can run: FMI 2.0 or FMI 3.0 (the native twin's builds; the pythonfmu FMU is
    Co-Simulation only)."""
    if md.modelExchange is None or not md.fmiVersion.startswith(("2", "3")):
        what = (f"is an FMI {md.fmiVersion} FMU" if md.modelExchange is not None
                else "has no Model Exchange interface (Co-Simulation only)")
        raise UsageError(f"{path} {what}: --interface me needs an FMI 2.0 or 3.0 Model Exchange "
                         "interface, the native twin's (build_fmu.py --native [--fmi-version 3]); "
                         "the pythonfmu FMU is Co-Simulation only")


def _binary_name(md, interface: str) -> str | None:
    """The path inside the FMU of the binary fmpy loads for `interface` on this platform
    (binaries/<platform>/<model identifier><extension>: fmpy's linux64, win64, ... for FMI 1.0
    and 2.0, its platform tuple x86_64-linux, ... for FMI 3.0), or None if md has no such
    interface."""
    from fmpy import platform, platform_tuple, sharedLibraryExtension

    kind = md.modelExchange if interface == "me" else md.coSimulation
    if kind is None:
        return None
    folder = platform_tuple if md.fmiVersion.startswith("3") else platform
    return f"binaries/{folder}/{kind.modelIdentifier}{sharedLibraryExtension}"


def is_pythonfmu(md, names) -> bool:
    """Whether the FMU with model description md and archive members `names` is a pythonfmu
    build: pythonfmu writes generationTool="PythonFMU <version>" and resources/slavemodule.txt
    (the native twin: harness.building.native_build.is_native, generationTool "discbrake
    native twin ...")."""
    return (md.generationTool or "").startswith("PythonFMU") or \
        "resources/slavemodule.txt" in names


def pythonfmu_missing(z) -> str | None:
    """What the pythonfmu build in zip archive z lacks that pythonfmu's wrapper needs to
    instantiate it ("without resources/slavemodule.txt", ...), or None. The wrapper (its binaries/<platform>/ library, in this process)
    reads the first line of resources/slavemodule.txt as the slave's module name, reads
    resources/<name>.py and imports it from resources/; without them it crashes the process
    (SIGSEGV) instead of failing fmi2Instantiate."""
    names = set(z.namelist())
    if "resources/slavemodule.txt" not in names:
        return "without resources/slavemodule.txt" + (
            " (the archive has no resources/ folder)"
            if not any(n.startswith("resources/") for n in names) else "")
    # the wrapper's std::getline: the text up to the first newline, as it is
    module = z.read("resources/slavemodule.txt").decode("utf-8", "replace").split("\n", 1)[0]
    if not module:
        return "whose resources/slavemodule.txt is empty (it names no slave module)"
    if f"resources/{module}.py" not in names:
        return (f"without resources/{module}.py, the slave module its "
                "resources/slavemodule.txt names")
    return None


def check_loadable(path: str | Path, md, interface: str = "cs") -> None:
    """UsageError naming the FMU at path and why, unless it has what loading and instantiating
    it on this platform needs: the interface `interface` ("cs" or "me"), the binary fmpy loads
    for it on this platform, and for a pythonfmu build what pythonfmu's wrapper reads
    (pythonfmu_missing). The user's FMU that lacks them is unusable input (exit 2), not an
    internal error (fmpy's plain Exception) nor a crash (pythonfmu's wrapper)."""
    import zipfile

    from fmpy import supported_platforms

    if interface == "me":
        check_model_exchange(path, md)
    elif md.coSimulation is None:
        raise UsageError(f"the FMU {path} cannot be run here: it has no Co-Simulation interface "
                         "(Model Exchange only: --interface me, where the verb has it)")
    binary = _binary_name(md, interface)
    try:
        with zipfile.ZipFile(path) as z:
            names = set(z.namelist())
            missing = pythonfmu_missing(z) if is_pythonfmu(md, names) else None
    except (zipfile.BadZipFile, OSError) as exc:
        raise UsageError(f"the FMU {path} cannot be run here: it is not a readable zip archive "
                         f"({exc})") from None
    if binary not in names:
        carried = [p for p in supported_platforms(str(path)) if p != "c-code"]
        raise UsageError(f"the FMU {path} cannot be run here: it has no binary for this "
                         f"platform ({binary} is not in it; binaries it carries: "
                         f"{', '.join(carried) or 'none'})")
    if missing:
        raise UsageError(f"the FMU {path} cannot be run: it is a pythonfmu build {missing}: "
                         "pythonfmu cannot instantiate it (rebuild the FMU)")


def _load_failure(exc: BaseException, unzipdir: str) -> str | None:
    """Why fmpy could not load the FMU's binary, from the exception its FMU2Slave/FMU3Slave/...
    constructor raised (the binary's path in the extracted folder given as the FMU's own), or
    None for any other exception (not a load failure: a bug stays an internal error).

    fmpy raises a plain Exception "Cannot find shared library PATH." or "Failed to load shared
    library PATH. REASON", and ctypes an AttributeError naming an FMI function the library
    does not export."""
    text = str(exc)
    inside = text.replace(str(Path(unzipdir).absolute()) + os.sep, "").replace(
        str(unzipdir) + os.sep, "")
    if type(exc) is Exception and text.startswith("Cannot find shared library"):
        return "its binary for this platform is missing (" + inside[len("Cannot find shared "
                                                                       "library "):].rstrip(".") + ")"
    if type(exc) is Exception and text.startswith("Failed to load shared library"):
        binary, _, reason = inside[len("Failed to load shared library "):].partition(". ")
        reason = reason.strip() or "no reason given"
        return ("its binary for this platform will not load ("
                + (reason if reason.startswith(binary) else f"{binary}: {reason}") + ")")
    if isinstance(exc, AttributeError) and re.search(r"undefined symbol|symbol not found|"
                                                     r"function '\w+' not found", text):
        return f"its binary for this platform is not an FMI library of this FMU ({inside})"
    return None


class FMUInstance:
    """An FMU extracted to a temporary folder with one fmpy FMU2Slave instance on it (an
    FMU3Slave for an FMI 3.0 FMU: the native twin's FMI 3.0 build).

    The FMU's log messages are appended to ``messages`` (as "[LEVEL] text", after
    ``log_prefix``); ``close()`` terminates and frees the instance and removes the folder.
    """

    def __init__(self, fmu_path: str | Path, instance_name: str, messages: list | None = None,
                 log_prefix: str = "", missing_hint: str = ""):
        from fmpy import extract
        from fmpy.fmi1 import calloc, free
        from fmpy.fmi2 import (fmi2CallbackAllocateMemoryTYPE, fmi2CallbackFreeMemoryTYPE,
                               fmi2CallbackFunctions, fmi2CallbackLoggerTYPE)

        fmu_path = Path(fmu_path)
        if not fmu_path.is_file():
            raise FileNotFoundError(f"no FMU at {fmu_path}{missing_hint}")
        self.path = fmu_path
        self.instance_name = instance_name
        self.model_description = description(fmu_path)  # read once per file version
        # what only a load would reveal otherwise: a binary missing for this platform (fmpy's
        # plain Exception, an exit 3) or a pythonfmu build without the slave module its
        # wrapper imports (a segfault of the whole process): refused before anything is
        # extracted or loaded
        check_loadable(fmu_path, self.model_description, self.interface)
        self.variables = {v.name: v for v in self.model_description.modelVariables}
        self._tmp = tempfile.mkdtemp(prefix=f"discbrake_{instance_name}_")
        # the extracted FMU goes at close(), or at exit for an instance never closed (also
        # when the process ends with os._exit: harness.cli.exit_process calls remove_extracted)
        _EXTRACTED.add(self._tmp)
        self._remove_tmp = weakref.finalize(self, _remove_extracted_folder, self._tmp)
        self.unzipdir = extract(str(fmu_path), unzipdir=self._tmp)
        self.messages: list[str] = [] if messages is None else messages

        def log(component, instance, status, category, message):
            label = ["OK", "WARNING", "DISCARD", "ERROR", "FATAL", "PENDING"][status]
            self.messages.append(f"{log_prefix}[{label}] {message.decode('utf-8', 'replace')}")

        callbacks = fmi2CallbackFunctions()
        callbacks.logger = fmi2CallbackLoggerTYPE(log)
        callbacks.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
        callbacks.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
        self._callbacks, self._log = callbacks, log  # keep the ctypes callbacks alive

        def log3(env, status, category, message):
            log(None, None, status, category, message)
        self._log3 = log3
        try:
            self._instantiate()
        except BaseException:  # no instance: the extracted FMU goes now, not at exit
            self._remove_tmp()
            raise

    interface = "cs"
    """"cs" (Co-Simulation) or "me" (Model Exchange: the native twin, FMI 2.0 or 3.0; fmpy's CVode
    integrates it)."""

    def _instantiate(self):
        md = self.model_description
        me = self.interface == "me"
        if me:
            check_model_exchange(self.path, md)
        fmi3 = md.fmiVersion.startswith("3")
        if fmi3:
            from fmpy.fmi3 import FMU3Model as Model, FMU3Slave as Slave
        else:
            from fmpy.fmi2 import FMU2Model as Model, FMU2Slave as Slave
        from harness.simulation.interrupts import fmu_call

        kind = md.modelExchange if me else md.coSimulation
        cwd = os.getcwd()
        try:
            self.fmu = (Model if me else Slave)(guid=md.guid, unzipDirectory=self.unzipdir,
                                                modelIdentifier=kind.modelIdentifier,
                                                instanceName=self.instance_name)
        except Exception as exc:
            why = _load_failure(exc, self.unzipdir)
            if why is None:  # not the FMU's binary: a failure of the tool stays one
                raise
            os.chdir(cwd)  # fmpy leaves the process in the binary's folder when a load fails
            raise UsageError(f"the FMU {self.path} cannot be run here: {why}") from None
        # a pythonfmu FMU runs its slave's Python code here: a Ctrl-C or SIGTERM that lands in
        # it comes out as itself, not as fmpy's "Failed to instantiate model" (an exit 3)
        with fmu_call():
            if fmi3:
                self.fmu.instantiate(loggingOn=True, logMessage=self._log3)
            else:
                self.fmu.instantiate(callbacks=self._callbacks, loggingOn=True)

    def _ready(self):
        """The instance ready for a run from its start: a new one after fmi2Error/fmi2Fatal
        (then only fmi2FreeInstance is allowed), else the last run's reset (a fresh instance
        as it is); the last run's messages forgotten."""
        from harness.simulation.interrupts import fmu_call

        if self._failed:
            with fmu_call():
                self.fmu.freeInstance()
            self._instantiate()
        elif not self._fresh:
            with fmu_call():
                self.fmu.reset()
        self._fresh = False
        self.messages.clear()

    def close(self, terminate: bool = True):
        if terminate:
            try:
                self.fmu.terminate()
            except Exception:
                pass
        try:
            self.fmu.freeInstance()
        finally:
            self._remove_tmp()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()


INTERFACES = ("cs", "me")
"""The FMI interfaces a run can use: Co-Simulation (every build) or Model Exchange (the native twin)."""

ME_RELATIVE_TOLERANCE = 1e-9
"""CVode's relative tolerance for Model Exchange runs (its absolute tolerance is this times the
twin's nominals of the states). At 1e-9 ME (FMI 2.0 and FMI 3.0 alike: one dbk_me.c) passes
validate on the whole reference set with CS's tolerances (worst: nrmse 7.2e-5, rms_final 1.4e-3,
frequency 2.4e-6, growth 4.1e-4 1/s); at 1e-8 the decaying cases' final RMS misses by up to 7e-3
(tolerance 3e-3): the small vibration left rides on static displacements 1e5 times larger, which
set the error. docs/hosting.md."""


@functools.lru_cache(maxsize=16)
def _communication_points(start_time: float, stop_time: float, output_interval: float,
                          variable_step: bool):
    """(times, steps) of fmpy's simulateCS without input events: the communication points
    start, start + dt, start + 2 dt, ... (start + k * dt, as fmpy computes them; the last one
    clipped to stop_time if the FMU can take a shorter step, else left out) and per row i > 0
    the arguments (t_{i-1}, t_i - t_{i-1}, fmi2True) of its fmi2DoStep."""
    times, t, k = [start_time], start_time, 0
    while not (t > stop_time or math.isclose(t, stop_time)):
        nxt = start_time + (k + 1) * output_interval
        if nxt > stop_time and not math.isclose(nxt, stop_time):
            if not variable_step:
                break
            nxt = stop_time
        times.append(nxt)
        t, k = nxt, k + 1
    steps = [None] + [(times[i - 1], times[i] - times[i - 1], 1) for i in range(1, len(times))]
    return tuple(times), tuple(steps)


class FMURunner(FMUInstance):
    """One extracted FMU with one instance, reused across runs (reset between them)."""

    def __init__(self, fmu_path: str | Path = DEFAULT_FMU, interface: str = "cs"):
        if interface not in INTERFACES:
            raise UsageError(f"interface must be one of {', '.join(INTERFACES)}, got {interface!r}")
        self.interface = interface
        super().__init__(fmu_path, "discbrake",
                         missing_hint=" (build it with: python build_fmu.py --output PATH, or run a "
                                      "discbrake verb without --fmu)")

    def _instantiate(self):
        super()._instantiate()
        self._fresh = True
        self._failed = False

    def run(self, start_values: Mapping[str, float] | None = None, *, stop_time: float = 3.0,
            output_interval: float = 1e-4, input_signals: np.ndarray | None = None,
            outputs: Sequence[str] | None = None, start_time: float = 0.0,
            max_rows: int | None = None, progress: bool | None = False,
            steps_per_output: int = 1) -> np.ndarray:
        """Simulate from start_time to stop_time; return fmpy's structured result array.

        steps_per_output: communication steps per output interval (the inputs are held over
        each; harness.simulation.held_inputs.steps_per_output picks it for an input table);
        the result keeps every steps_per_output-th sample.

        max_rows: refuse (UsageError, before anything runs) a run that would record more
        time points than this (default DEFAULT_MAX_ROWS); progress: a tqdm bar for a run
        of more than PROGRESS_STEPS steps (None: only on a terminal).
        """
        from fmpy import simulate_fmu

        from harness.simulation.interrupts import fmu_call

        start_values = dict(start_values or {})
        unknown = [n for n in sorted(set(start_values) | set(outputs or ()))
                   if n not in self.variables]
        if unknown:
            raise UsageError(f"the FMU has no variable(s) {', '.join(unknown)}")
        n_cols = len(outputs) if outputs else sum(
            1 for v in self.model_description.modelVariables if v.causality == "output")
        rows = check_size(stop_time - start_time, output_interval, n_cols,
                          DEFAULT_MAX_ROWS if max_rows is None else max_rows)
        k = int(steps_per_output)
        if k < 1 or k != steps_per_output:
            raise UsageError(f"steps_per_output must be a whole number >= 1, got {steps_per_output!r}")
        self._ready()
        bar = progress_bar(rows * k, progress, stop_time - start_time)
        # fmu_call: Ctrl-C/SIGTERM that land in the FMU's Python code come out as themselves,
        # not as the fmi2Fatal pythonfmu makes of them (harness.simulation.interrupts)
        fast = self.interface == "cs" and self.model_description.fmiVersion == "2.0" \
            and _fast_inputs_ok(self.model_description, input_signals)
        with fmu_call():
            try:
                if fast:
                    result = run_cs2(self.fmu, self.model_description, start_values,
                                     start_time=start_time, stop_time=stop_time,
                                     output_interval=output_interval / k,
                                     input_signals=input_signals,
                                     outputs=list(outputs) if outputs else None,
                                     step_finished=bar.step if bar is not None else None,
                                     keep_every=k)
                    k = 1  # run_cs2 kept every k-th sample already
                else:
                    result = simulate_fmu(self.unzipdir, start_time=start_time, stop_time=stop_time,
                                          output_interval=output_interval / k, start_values=start_values,
                                          input=input_signals, output=list(outputs) if outputs else None,
                                          model_description=self.model_description, fmu_instance=self.fmu,
                                          step_finished=bar.step if bar is not None else None,
                                          **self._interface_arguments())
            except Exception as exc:  # fmpy raises FMICallException and plain Exceptions
                self._failed = True
                raise run_error(f"FMU run failed: {exc}", self.messages, self.path) from exc
            except BaseException:  # Ctrl-C / SIGTERM mid-run: the instance is mid-step
                self._failed = True
                raise
            finally:
                if bar is not None:
                    bar.close()
        if k > 1:
            result = result[::k]
        end = float(result["time"][-1])
        if not math.isclose(end, stop_time, rel_tol=0, abs_tol=0.5 * output_interval):
            raise FMURunError(f"FMU run ended at t = {end} s before stop_time = {stop_time} s",
                              self.messages)
        return result

    def _interface_arguments(self) -> dict:
        """simulate_fmu's arguments of the interface: Model Exchange with fmpy's CVode at
        ME_RELATIVE_TOLERANCE, no extra rows at events (the result keeps the output grid)."""
        if self.interface == "me":
            return {"fmi_type": "ModelExchange", "solver": "CVode",
                    "relative_tolerance": ME_RELATIVE_TOLERANCE, "record_events": False}
        return {"fmi_type": "CoSimulation"}

    def close(self):
        super().close(terminate=not self._failed)  # after an error only fmi2FreeInstance is allowed

    def run_sampled(self, start_values: Mapping[str, float] | None = None, *, stop_time: float,
                    output_interval: float, outputs: Sequence[str],
                    last: Mapping[str, float] | None = None) -> dict | None:
        """A run from 0 s to stop_time sampling `outputs` every output_interval, as run() does
        it but without fmpy's per-step bookkeeping (a sweep's many short runs: the native twin
        steps in microseconds, fmpy's loop around it took 4/5 of the time).

        The same FMI calls with the same arguments as run() (fmpy's simulate_fmu: its start
        values, its communication points start + k * output_interval, terminate at the end),
        so the same numbers bit for bit; only the reading differs: one fmi2GetReal /
        fmi2GetInteger / fmi2GetBoolean per type and step. last: {name: seconds}: that output
        is read only in the last `seconds` of the run (the samples with t >= t_end - seconds;
        nan before them), for an output a verdict looks at only late in the run.

        Returns {"time": ..., name: float array, ...}, or None where this path does not
        apply (an FMI 3.0 build, Model Exchange, an output that is not a scalar Real,
        Integer or Boolean): use run(). A call the FMU refuses or a run that stops short is
        run again by run(), which raises its errors (StartValuesRefused, FMURunError) word for
        word, with the FMU's log.
        """
        import bisect

        from fmpy.simulation import (apply_start_values, settable_in_initialization_mode,
                                     settable_in_instantiated)

        from harness.simulation.interrupts import fmu_call

        md = self.model_description
        last = dict(last or {})
        if (self.interface != "cs" or md.fmiVersion != "2.0"
                or any(n not in outputs for n in last)):
            return None
        start_values = dict(start_values or {})
        unknown = [n for n in sorted(set(start_values) | set(outputs)) if n not in self.variables]
        if unknown:
            raise UsageError(f"the FMU has no variable(s) {', '.join(unknown)}")
        kinds = {}
        for n in outputs:
            v = self.variables[n]
            if v.type not in ("Real", "Integer", "Boolean") or getattr(v, "dimensions", None):
                return None
            kinds.setdefault(v.type, []).append(n)
        check_size(stop_time, output_interval, len(outputs), DEFAULT_MAX_ROWS)

        times, steps = _communication_points(0.0, float(stop_time), float(output_interval),
                                             bool(md.coSimulation.canHandleVariableCommunicationStepSize))
        n_rows = len(times)
        first = {n: bisect.bisect_left(times, times[-1] - s) for n, s in last.items()}

        self._ready()
        fmu = self.fmu
        groups = [(kind, [self.variables[n].valueReference for n in names],
                   min(first.get(n, 0) for n in names)) for kind, names in kinds.items()]
        reader = _RowReaders(fmu, groups, n_rows)
        c, do_step = reader.component, _raw_do_step(fmu)
        tol = md.defaultExperiment.tolerance if md.defaultExperiment is not None else None
        refused = False
        with fmu_call():
            try:
                fmu.setupExperiment(tolerance=None if tol is None else float(tol), startTime=0.0,
                                    stopTime=stop_time)
                rest = apply_start_values(fmu, md, start_values, settable=settable_in_instantiated)
                fmu.enterInitializationMode()
                rest = apply_start_values(fmu, md, rest, settable=settable_in_initialization_mode)
                fmu.exitInitializationMode()
                refused = bool(rest)  # fmpy's validate: a start value it could not set
                for i in range(0 if refused else n_rows):
                    # a status above fmi2Warning (Discard, Error, Fatal): run() says what happened
                    if i and do_step(c, *steps[i]) > 1:
                        refused = True
                        break
                    if reader.read(i) is not None:
                        refused = True
                        break
                if not refused:
                    fmu.terminate()
            except Exception:  # a set-up call the FMU refused (fmpy raises): as above
                refused = True
            except BaseException:  # Ctrl-C / SIGTERM mid-run: the instance is mid-step
                self._failed = True
                raise
            # inside the block: fmu_call raises a Ctrl-C that the FMU's Python code turned into
            # fmi2Fatal as the block ends, and the instance is then one to free
            self._failed = refused
        if refused:  # after fmi2Error only fmi2FreeInstance is allowed: run() makes a new instance
            res = self.run(start_values, stop_time=stop_time, output_interval=output_interval,
                           outputs=list(outputs))
            out = {"time": np.asarray(res["time"], dtype=float)}
            out.update({n: np.asarray(res[n], dtype=float) for n in outputs})
        else:
            out = {"time": np.array(times)}
            for (_, _, i0), values, names in zip(groups, reader.arrays, kinds.values()):
                for j, n in enumerate(names):
                    col = np.full(n_rows, np.nan)
                    col[i0:] = values[:, j]
                    out[n] = col
        for n, i in first.items():
            out[n][:i] = np.nan
        return out


def simulate(fmu_path: str | Path = DEFAULT_FMU, *, F: float | None = None,
             pressure: float | None = None, rpm: float | None = None,
             disc_speed: float | None = None, stop_time: float = 3.0,
             output_interval: float = 1e-4, parameters: Mapping[str, float] | None = None,
             input_signals: np.ndarray | None = None,
             outputs: Sequence[str] | None = None, max_rows: int | None = None,
             progress: bool | None = False, parameter_set: str | Path | None = None) -> np.ndarray:
    """Run the FMU once at a constant operating point or with input_signals.

    F [N] or pressure [Pa]; rpm or disc_speed [rad/s] (omit both pairs when
    input_signals, a structured array with 'time', 'brake_pressure' [Pa], 'disc_speed'
    [rad/s], gives the inputs); parameters: FMU parameter start values by name;
    parameter_set: an SSP .ssv file of parameter values (parameters win over it).
    """
    from harness.operating_point import OperatingPoint, split_overrides

    if parameter_set is not None:
        from harness.parameter_sets import read_ssv

        parameters = {**read_ssv(parameter_set), **dict(parameters or {})}
    if input_signals is None:
        # the brake the FMU was built with, then `parameters`: the start values carry every
        # parameter, so a build with a baked parameter set runs its own brake
        start = OperatingPoint.of(F=F, pressure=pressure, rpm=rpm, Omega=disc_speed,
                                  overrides=parameters,
                                  parameters=fmu_brake(fmu_path)).start_values()
    else:
        split_overrides(parameters)  # unknown names are refused before the FMU runs
        start = dict(parameters or {})
    with FMURunner(fmu_path) as runner:
        return runner.run(start, stop_time=stop_time, output_interval=output_interval,
                          input_signals=input_signals, outputs=outputs, max_rows=max_rows,
                          progress=progress)


# --------------------------------------------------------------------------- the CS loop

class _RowReaders:
    """Outputs read straight into preallocated arrays, one row per communication point: per
    FMI type, the FMU's own fmi2Get<Type> called by address with the address of the row it
    fills (no per-call argument conversion, no Python object per value). The one way
    run_cs2 and FMURunner.run_sampled read a run's outputs.

    groups: [(type, value references, first row)], type "Real", "Integer" or "Boolean";
    a group is read from row `first` on (an output a verdict needs only late in the run);
    rows: the rows of the run. ``arrays[g][r - first]`` holds group g's row r."""

    def __init__(self, fmu, groups, rows: int):
        import ctypes

        vp, size = ctypes.c_void_p, ctypes.c_size_t
        getter = ctypes.CFUNCTYPE(ctypes.c_int, vp, vp, size, vp)
        self.component = fmu.component.value if isinstance(fmu.component, vp) else fmu.component
        self.arrays, self._vrs, self._calls = [], [], []
        for typ, vrs, first in groups:
            arr = np.empty((max(rows - first, 0), len(vrs)),
                           dtype=np.float64 if typ == "Real" else np.intc)
            vr_arr = (ctypes.c_uint32 * len(vrs))(*vrs)
            raw = getter(ctypes.cast(fmu._functions[f"fmi2Get{typ}"], vp).value)
            self.arrays.append(arr)
            self._vrs.append(vr_arr)   # kept alive: the calls pass its address
            self._calls.append((raw, ctypes.addressof(vr_arr), len(vrs), arr.ctypes.data,
                                arr.strides[0], first, typ))

    def read(self, row: int):
        """Read each group due at `row` into its array: None, or (fmi2Get<Type>, status) of
        the first call with a status above fmi2Warning."""
        c = self.component
        for raw, vra, cnt, base, stride, first, typ in self._calls:
            if row >= first:
                status = raw(c, vra, cnt, base + (row - first) * stride)
                if status > 1:
                    return f"fmi2Get{typ}", status
        return None


def _raw_do_step(fmu):
    """The FMU's fmi2DoStep called by address: (component as an int, t, h, no set prior)."""
    import ctypes

    vp = ctypes.c_void_p
    return ctypes.CFUNCTYPE(ctypes.c_int, vp, ctypes.c_double, ctypes.c_double, ctypes.c_int)(
        ctypes.cast(fmu._functions["fmi2DoStep"], vp).value)


def _fast_inputs_ok(md, signals) -> bool:
    """Whether run_cs2 reproduces fmpy's handling of these input signals: none, or a table of
    continuous Real inputs over strictly increasing, well separated times (no time events,
    where fmpy's Input would switch between the values left and right of a jump)."""
    if signals is None:
        return True
    from math import isclose

    names = signals.dtype.names
    kinds = {v.name: v for v in md.modelVariables}
    for n in names[1:]:
        v = kinds.get(n)
        if v is None or v.causality != "input" or v.type != "Real" \
                or v.variability in ("discrete", "tunable"):
            return False
    if any(v.causality == "input" and v.name not in names for v in md.modelVariables):
        return False  # fmpy would warn of the missing input: leave that to fmpy
    t = np.asarray(signals[names[0]], dtype=float)
    if t.size < 2:
        return False
    return bool(np.all(np.diff(t) > 0)) and not any(
        isclose(a, b) for a, b in zip(t[:-1].tolist(), t[1:].tolist()))


def _input_values(t: np.ndarray, table: np.ndarray, times: np.ndarray) -> np.ndarray:
    """fmpy.simulation.Input.interpolate (continuous, no time events) at every time of
    `times`, vectorized with the same floating-point operations: the same values to the bit.
    table: one row per input signal over t; returns (len(times), rows)."""
    i0 = np.searchsorted(t, times)                  # the left insert index, as fmpy
    out = np.empty((times.size, table.shape[0]))
    first, last = i0 == 0, i0 == t.size
    mid = ~(first | last)
    out[first] = table[:, 0]
    out[last] = table[:, -1]
    j = i0[mid] - 1
    t0, t1, tm = t[j], t[j + 1], times[mid]
    w0 = (t1 - tm) / (t1 - t0)
    w1 = 1 - w0
    out[mid] = (w0[:, None] * table[:, j].T) + (w1[:, None] * table[:, j + 1].T)
    return out


def run_cs2(fmu, md, start_values: Mapping[str, float], *, start_time: float, stop_time: float,
            output_interval: float, input_signals=None, outputs=None, step_finished=None,
            keep_every: int = 1) -> np.ndarray:
    """fmpy's simulate_fmu(..., fmu_instance=fmu, fmi_type="CoSimulation") of an FMI 2.0
    Co-Simulation instance, the same calls in the same order and the same result array, in a
    lean loop: the FMU's own C functions called directly (no per-call wrappers), the recorded
    outputs read into one preallocated array, the inputs interpolated for every step at once
    (_input_values). keep_every: record every k-th output point only (held inputs,
    FMURunner.run's steps_per_output), as result[::k] of the full run would.

    The same semantics as fmpy 0.3's simulateCS for what this tool runs: fixed output grid
    start_time + n * output_interval, a shorter last step to stop_time when the FMU can handle
    variable steps (else the run ends before it), inputs applied before every step, a Discard
    with the FMU terminated ends the run at its last successful time, any other status above
    Warning raises fmpy's FMICallException; terminate() at the end."""
    from fmpy.fmi1 import FMICallException
    from fmpy.fmi2 import fmi2Discard, fmi2LastSuccessfulTime, fmi2Terminated, fmi2True
    from fmpy.simulation import (Recorder, apply_start_values, settable_in_initialization_mode,
                                 settable_in_instantiated)
    import ctypes

    k = int(keep_every)
    time = float(start_time)
    stop_time = float(stop_time)
    # the communication points, as simulateCS computes them (no input events: see
    # _fast_inputs_ok)
    points, _ = _communication_points(time, stop_time, float(output_interval),
                                      bool(md.coSimulation.canHandleVariableCommunicationStepSize))
    n = len(points) - 1                             # doStep calls

    inputs = None
    if input_signals is not None:
        names = input_signals.dtype.names
        # fmpy's order: the model's variables in the order of the model description
        used = [v for v in md.modelVariables if v.name in names[1:] and v.causality == "input"]
        tt = np.asarray(input_signals[names[0]])
        table = np.asarray(np.stack([input_signals[v.name] for v in used]), dtype=np.float64)
        values = _input_values(tt, table, np.asarray(points[:-1] if n else points[:1]))
        at_start = _input_values(tt, table, np.asarray([time]))[0]
        in_vrs = (ctypes.c_uint32 * len(used))(*[v.valueReference for v in used])
        in_buf = (ctypes.c_double * len(used))()
        in_view = np.frombuffer(in_buf, dtype=np.float64)
        set_real = fmu._functions["fmi2SetReal"]
        inputs = (in_vrs, len(used), in_buf, in_view, values, set_real)

    fmu.setupExperiment(tolerance=None if md.defaultExperiment is None or
                        md.defaultExperiment.tolerance is None
                        else float(md.defaultExperiment.tolerance),
                        startTime=time, stopTime=stop_time)
    rest = apply_start_values(fmu, md, dict(start_values), settable=settable_in_instantiated)
    fmu.enterInitializationMode()
    rest = apply_start_values(fmu, md, rest, settable=settable_in_initialization_mode)
    if inputs is not None:
        in_view[:] = at_start
        fmu.fmi2SetReal(fmu.component, in_vrs, len(used), in_buf)
    fmu.exitInitializationMode()
    if len(rest) > 0:
        raise Exception("The start values for the following variables could not be set: "
                        + ", ".join(rest.keys()))

    recorder = Recorder(fmu=fmu, modelDescription=md, variableNames=outputs,
                        interval=output_interval)
    # each output row is written by the FMU straight into its place in a preallocated array
    rows = n // k + 1
    times = np.empty(rows + 1)                    # the spare last row takes the steps not kept
    for typ in recorder.types:
        if any(recorder.info[typ][2]):
            raise ValueError("run_cs2: array variables are not supported")
    reader = _RowReaders(fmu, [(typ, recorder.info[typ][1], 0) for typ in recorder.types],
                         rows + 1)
    component = reader.component

    def sample(row):
        failed = reader.read(row)
        if failed is not None:
            raise FMICallException(function=failed[0], status=failed[1])

    times[0] = time
    sample(0)
    do_step = _raw_do_step(fmu)
    if inputs is not None:   # fmi2SetReal by address, each step's row of `values` by address
        vp = ctypes.c_void_p
        values = np.ascontiguousarray(values, dtype=np.float64)
        set_real = ctypes.CFUNCTYPE(ctypes.c_int, vp, vp, ctypes.c_size_t, vp)(
            ctypes.cast(set_real, vp).value)
        in_vra, n_in, in_base, in_stride = (ctypes.addressof(in_vrs), len(used),
                                            values.ctypes.data, values.strides[0])
    for i in range(n):
        h = points[i + 1] - points[i]
        if inputs is not None:
            status = set_real(component, in_vra, n_in, in_base + i * in_stride)
            if status > 1:
                raise FMICallException(function="fmi2SetReal", status=status)
        status = do_step(component, points[i], h, fmi2True)
        if status > 1:
            if status == fmi2Discard and fmu.getBooleanStatus(fmi2Terminated):
                # the FMU ended the run: its last successful time, sampled (as fmpy does)
                kept = i // k + 2
                times[kept - 1] = fmu.getRealStatus(fmi2LastSuccessfulTime)
                sample(kept - 1)
                break
            raise FMICallException(function="fmi2DoStep", status=status)
        # every step's outputs are read, as fmpy reads them (reading an FMU's outputs may
        # move its state: the pythonfmu FMU's eigenvalue outputs start from the last ones);
        # every k-th is kept (the spare last row takes the others)
        r = (i + 1) // k if (i + 1) % k == 0 else rows
        times[r] = points[i + 1]
        sample(r)
        if step_finished is not None and not step_finished(points[i + 1], recorder):
            kept = (i + 1) // k + 1
            break
    else:
        kept = n // k + 1
    fmu.terminate()
    out = np.empty(kept, dtype=np.dtype(recorder.cols))
    out["time"] = times[:kept]
    for typ, arr in zip(recorder.types, reader.arrays):
        for j, name in enumerate(recorder.info[typ][0]):
            out[name] = arr[:kept, j]
    return out
