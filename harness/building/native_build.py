"""Build the native twin of the brake FMU: DiscBrake7DOF-native.fmu (FMI 2.0 CS and ME, C, no Python).

    python build_fmu.py --native [--output X.fmu]
    python build_fmu.py --native --parameters FILE.ssv --output X.fmu

One model, not two:

* the variables (names, value references, causalities, units, display units, bounds, start
  values, descriptions) are those of the reference build: the pythonfmu FMU is built first
  (``build.build_brake``, from ``interface.py``, with the same baked parameter set) and its
  modelDescription.xml is the twin's, with its own GUID, ``needsExecutionTool="false"`` and
  ``<SourceFiles>``; the C variable table (``dbk_interface_gen.h``) is generated from it;
* the equations are generated from ``physics.py`` and the RK4 closures of ``stepper.py``
  (``native_codegen``: ``dbk_model_gen.c``); the C files of ``fmu_src/native/`` hold only
  control flow (the stepping of stepper.py, line for line) and the FMI plumbing.

The generated files are made at build time and shipped in the FMU's ``sources/`` (nothing
generated is committed). The shared library is compiled here with the system C compiler:
C99, ``-Wall -Wextra -Werror``, libc and libm only, with the FMI 2 headers fmpy ships.
No compiler: ``NativeBuildUnavailable`` (build_fmu.py --native exits 2 naming it).

Where Debian's mingw-w64 cross compiler is on PATH (``x86_64-w64-mingw32-gcc``, package
gcc-mingw-w64-x86-64), the same sources with the same flags are also compiled into
``binaries/win64/DiscBrake7DOF.dll`` (FMI 3.0: ``binaries/x86_64-windows/``), which needs only
KERNEL32.dll and msvcrt.dll. Where it is not, the build says so in one line on stderr and the
FMU carries the linux binary alone (its description names the platforms it carries).
"""
from __future__ import annotations

import importlib
import json
import shutil
import subprocess
import sys
import tempfile
import uuid
import zipfile
from pathlib import Path
from xml.etree import ElementTree as ET

from harness.paths import ARTIFACTS, DEFAULT_NATIVE_FMU, FMU_SRC

DEFAULT_FMI3_FMU = ARTIFACTS / "DiscBrake7DOF-fmi3.fmu"
"""Where the FMI 3.0 build of the twin goes by default (build_fmu.py --native --fmi-version 3)."""

NATIVE_SRC = FMU_SRC / "native"
"""The hand-written C sources of the twin: fmi2_cs.c (FMI plumbing), dbk_model.c (stepping),
dbk_stability.c (eigenvalues)."""

SOURCE_FILES = ("fmi2_cs.c", "nat_fmi2.c", "nat_me.c", "nat_fmi.h", "dbk_instance.c", "dbk_me.c", "dbk_model.c",
                "dbk_stability.c")
SOURCE_FILES3 = ("fmi3_cs.c", "nat_fmi3.c", "nat_me.c", "nat_fmi.h", "dbk_instance.c", "dbk_me.c", "dbk_model.c",
                 "dbk_stability.c")
COMPILED3 = "fmi3_cs.c"
GENERATED = ("dbk_model_gen.c", "dbk_interface_gen.h")
#: the one file a host compiles (it includes the others): <SourceFiles>
COMPILED = "fmi2_cs.c"
MINGW = "x86_64-w64-mingw32-gcc"
"""Debian's cross compiler for 64-bit Windows (package gcc-mingw-w64-x86-64)."""
NO_MINGW = (f"note: no {MINGW} on PATH (apt-get install gcc-mingw-w64-x86-64): the native twin "
            "carries no Windows binary, only the linux one")
PLATFORMS = {2: {"linux": "linux64", "windows": "win64"},
             3: {"linux": "x86_64-linux", "windows": "x86_64-windows"}}
"""The binaries/ folder of each platform, by FMI version."""
CFLAGS = ("-std=c99", "-O2", "-fPIC", "-ffp-contract=off", "-fvisibility=default",
          "-Wall", "-Wextra", "-Werror")


class NativeBuildUnavailable(RuntimeError):
    """What the native build needs is missing (a C compiler, fmpy's FMI headers)."""


def compiler() -> str:
    """The system C compiler (gcc, else cc) or NativeBuildUnavailable naming what is missing."""
    cc = shutil.which("gcc") or shutil.which("cc")
    if cc is None:
        raise NativeBuildUnavailable("no C compiler: neither gcc nor cc is on PATH "
                                     "(install gcc, e.g. apt-get install gcc)")
    return cc


def cross_compiler() -> str | None:
    """The mingw-w64 cross compiler for win64 (x86_64-w64-mingw32-gcc), or None."""
    return shutil.which(MINGW)


def fmi_headers() -> Path:
    """The folder of the FMI 2.0 headers fmpy ships (fmpy/c-code)."""
    try:
        import fmpy
    except ImportError as exc:  # pragma: no cover - fmpy is a dependency
        raise NativeBuildUnavailable(f"fmpy is not installed ({exc})") from exc
    folder = Path(fmpy.__file__).parent / "c-code"
    if not (folder / "fmi2Functions.h").is_file():
        raise NativeBuildUnavailable(f"fmpy's FMI 2 headers are missing (no {folder / 'fmi2Functions.h'})")
    return folder


def unavailable_reason() -> str | None:
    """Why the twin cannot be built here (None: it can)."""
    try:
        compiler()
        fmi_headers()
    except NativeBuildUnavailable as exc:
        return str(exc)
    return None


def _modules(src: Path):
    from harness.building.description import load_sources as _load

    core = _load(Path(src) / "discbrake7dof").__name__
    return tuple(importlib.import_module(f"{core}.{m}") for m in ("physics", "stepper", "interface"))


# ---------------------------------------------------------------------------- generated parts

def variables_of(xml_text: bytes) -> list[dict]:
    """The ScalarVariables of a modelDescription: name, vr, type, causality, start."""
    root = ET.fromstring(xml_text)
    out = []
    for sv in root.find("ModelVariables").findall("ScalarVariable"):
        kind = next(iter(sv))
        out.append({"name": sv.get("name"), "vr": int(sv.get("valueReference")), "type": kind.tag,
                    "causality": sv.get("causality"), "start": kind.get("start")})
    return out


def exact_starts(physics, interface, parameters: dict | None) -> dict:
    """The start values the pythonfmu FMU runs with, as doubles (its slave takes them from
    physics.Parameters and interface.SETTINGS with the baked set, not from the modelDescription,
    whose start attributes pythonfmu writes to 16 digits)."""
    baked = dict(parameters or {})
    values = physics.Parameters(**{k: v for k, v in baked.items()
                                   if k in interface.PARAMETERS}).as_dict()
    values.update({n: baked.get(n, s[2]) for n, s in interface.SETTINGS.items()})
    values.update({n: s[2] for n, s in interface.INPUTS.items()})
    return values


def interface_header(xml_text: bytes, guid: str, src: Path = FMU_SRC,
                     parameters: dict | None = None) -> str:
    """dbk_interface_gen.h: the variable table of the FMU (from its modelDescription and
    interface.py; start values as exact doubles, see exact_starts) and the parameter rules
    (from physics.Parameters.validated). parameters: the baked set, if any."""
    physics, stepper, interface = _modules(src)
    exact = exact_starts(physics, interface, parameters)
    variables = variables_of(xml_text)
    by_name = {v["name"]: v for v in variables}
    vrs = [v["vr"] for v in variables]
    if vrs != list(range(len(vrs))):
        raise RuntimeError("the native twin needs value references 0..n-1 in order")
    expected = (list(interface.INPUTS) + list(interface.OUTPUTS) + list(interface.INTEGER_OUTPUTS)
                + list(interface.PARAMETERS) + [n for n, s in interface.SETTINGS.items() if s[0] == "Real"]
                + [n for n, s in interface.SETTINGS.items() if s[0] == "Boolean"])
    if sorted(expected) != sorted(by_name):
        raise RuntimeError("modelDescription variables differ from interface.py's tables")
    row = list(stepper.OUTPUT_NAMES) + ["clamp_force", "brake_torque"]
    row0 = by_name[row[0]]["vr"]
    if [by_name[n]["vr"] for n in row] != list(range(row0, row0 + len(row))):
        raise RuntimeError("the outputs of stepper.OUTPUT_NAMES are not consecutive")
    caus = {"input": "i", "output": "o", "parameter": "p"}
    typ = {"Real": "R", "Integer": "I", "Boolean": "B"}
    lines = ["/* GENERATED by harness/building/native_build.py from modelDescription.xml and",
             " * discbrake7dof/interface.py: do not edit (rebuild the native FMU). */",
             "typedef nat_var dbk_var;  /* nat_fmi.h */",
             f'#define DBK_GUID "{guid}"', f"#define DBK_N_VARS {len(variables)}",
             f"#define DBK_VR_ROW0 {row0}",
             f"#define DBK_MIN_MAX_STEP {stepper.MIN_MAX_STEP!r}"]
    for name in ("brake_pressure", "disc_speed", "clamp_force", "brake_torque", "growth_rate",
                 "unstable_frequency", "stuck1", "stuck2", "n_unstable", "max_step",
                 "start_at_equilibrium"):
        lines.append(f"#define DBK_VR_{name.upper()} {by_name[name]['vr']}")
    rows = []
    for v in variables:
        start = v["start"]
        if v["type"] == "Boolean":
            value = "1.0" if start == "true" else "0.0"
            if bool(exact[v["name"]]) != (start == "true"):
                raise RuntimeError(f"start of {v['name']} differs from the slave's")
        elif start is None:
            value = "0.0"
        else:
            x = float(exact[v["name"]])
            if abs(x - float(start)) > 1e-15 * abs(x):
                raise RuntimeError(f"start of {v['name']}: {start} in the modelDescription, {x!r} "
                                   "in the slave")
            value = repr(x)
        rows.append(f'    {{"{v["name"]}", \'{typ[v["type"]]}\', \'{caus[v["causality"]]}\', {value}}}')
    lines.append("static const dbk_var dbk_vars[DBK_N_VARS] = {\n" + ",\n".join(rows) + "\n};")
    from dataclasses import fields

    names = [f.name for f in fields(physics.Parameters)]
    positive = []
    for n in names:  # the rule validated() applies: refuses 0 (> 0) or accepts it (>= 0)
        try:
            physics.Parameters().with_values(**{n: 0.0}).validated()
            positive.append(0)
        except ValueError:
            positive.append(1)
        try:
            physics.Parameters().with_values(**{n: -1.0}).validated()
            raise RuntimeError(f"parameter {n} accepts negative values: the C checks assume not")
        except ValueError:
            pass
    lines.append("static const char *const dbk_param_names[DBK_N_PARAMS] = {"
                 + ", ".join(f'"{n}"' for n in names) + "};")
    lines.append("static const char dbk_param_positive[DBK_N_PARAMS] = {"
                 + ", ".join(map(str, positive)) + "};")
    lines.append("static const int dbk_param_vr[DBK_N_PARAMS] = {"
                 + ", ".join(str(by_name[n]["vr"]) for n in names) + "};")
    return "\n".join(lines) + "\n"


def stability_rules(src: Path = FMU_SRC) -> str:
    """The C macros of what stability.py reports, read from it: its threshold for an unstable
    eigenvalue (ZERO_TOL), and whether unstable_frequency is that of the least-stable mode
    always or only when a mode is unstable (0.0 otherwise), by asking stability.summary."""
    from harness.building.description import load_sources as _load

    core = _load(Path(src) / "discbrake7dof").__name__
    stability = importlib.import_module(f"{core}.stability")
    f = 5.0  # Hz: a damped mode alone, and with an unstable one
    stable = stability.summary([complex(-1.0, 2.0 * 3.141592653589793 * f)])
    unstable = stability.summary([complex(-1.0, 1.0), complex(2.0, 2.0 * 3.141592653589793 * f)])
    if not (stable[0] == 0 and unstable[0] == 1 and abs(unstable[2] - f) < 1e-9 * f
            and (stable[2] == 0.0 or abs(stable[2] - f) < 1e-9 * f)):
        raise RuntimeError("stability.summary does not report as the native twin can: "
                           f"{stable}, {unstable}")
    only_unstable = 1 if stable[2] == 0.0 else 0
    return (f"#define DBK_ZERO_TOL {stability.ZERO_TOL!r} /* stability.ZERO_TOL */\n"
            f"#define DBK_FREQUENCY_ONLY_IF_UNSTABLE {only_unstable} /* stability.summary */\n")


def model_source(src: Path = FMU_SRC) -> str:
    """dbk_model_gen.c: the equations, generated from physics.py and stepper.py, and the rules
    of the live stability outputs read from stability.py."""
    from harness.building import native_codegen

    physics, stepper, _ = _modules(src)
    return ("#include <math.h>\n" + native_codegen.generate(physics, stepper) + "\n"
            + stability_rules(src))


def write_sources(folder: Path, xml_text: bytes, guid: str, src: Path = FMU_SRC,
                  parameters: dict | None = None, fmi_version: int = 2) -> Path:
    """The twin's complete C sources (hand-written and generated) into folder; xml_text: the
    FMI 2.0 modelDescription (whose variables the FMI 3.0 build keeps)."""
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    for name in (SOURCE_FILES if fmi_version == 2 else SOURCE_FILES3):
        shutil.copy(Path(src) / "native" / name, folder / name)
    (folder / "dbk_model_gen.c").write_text(model_source(src))
    (folder / "dbk_interface_gen.h").write_text(interface_header(xml_text, guid, src, parameters))
    return folder


def compile_command(sources: Path, output: Path, extra: tuple = (), fmi_version: int = 2,
                    cc: str | None = None) -> list:
    """The compiler's command line for sources/fmi2_cs.c (fmi3_cs.c) into the shared library
    output. cc: the compiler (default: the system one; cross_compiler() for the win64 DLL,
    whose FMI functions fmpy's headers mark __declspec(dllexport))."""
    cc = cc or compiler()
    return [cc, *CFLAGS, *extra, "-shared", "-I", str(sources), "-I", str(fmi_headers()),
            str(Path(sources) / (COMPILED if fmi_version == 2 else COMPILED3)), "-o", str(output),
            "-lm"]


def compile_shared(sources: Path, output: Path, extra: tuple = (), fmi_version: int = 2,
                   cc: str | None = None) -> Path:
    """Compile sources/fmi2_cs.c (fmi3_cs.c) into the shared library output (or raise with gcc's
    output); cc as for compile_command."""
    cmd = compile_command(sources, output, extra, fmi_version, cc)
    proc = subprocess.run(cmd, capture_output=True, text=True)
    if proc.returncode != 0:
        raise RuntimeError(f"compiling the native twin failed:\n{' '.join(cmd)}\n{proc.stderr}")
    return Path(output)


class _Compile:
    """One compile of a build, running in a process group of its own (the compiler driver and
    the cc1 / as / ld it starts: kill() ends them all; its messages in a file, its temporary
    files in the build's folder, removed with it)."""

    def __init__(self, cmd: list, log: Path):
        self.cmd, self.log = cmd, log
        self.proc = None

    def start(self) -> None:
        import os

        group = ({"process_group": 0} if sys.version_info >= (3, 11) else
                 {"preexec_fn": os.setpgrp} if hasattr(os, "setpgrp") else {})
        env = {**os.environ, "TMPDIR": str(self.log.parent)}  # gcc's own cc*.s go there too
        with open(self.log, "wb") as fh:
            self.proc = subprocess.Popen(self.cmd, stdout=fh, stderr=subprocess.STDOUT,
                                         stdin=subprocess.DEVNULL, env=env, **group)

    def wait(self) -> None:
        """Until the compile has ended; RuntimeError with the compiler's output if it failed."""
        if self.proc is None:
            self.start()
        if self.proc.wait() != 0:
            text = self.log.read_text(errors="replace")
            raise RuntimeError(f"compiling the native twin failed:\n{' '.join(self.cmd)}\n{text}")

    def kill(self) -> None:
        """End the compile's whole group (killing the driver alone would leave its cc1
        compiling on): SIGTERM (the driver removes its temporary files), then SIGKILL to
        whatever is left after at most a second. The driver is reaped last, so that its group
        id is not free for another process to take while it is signalled."""
        import os
        import signal
        import time

        proc = self.proc
        if proc is None or proc.returncode is not None:
            return
        try:
            os.killpg(proc.pid, signal.SIGTERM)
            deadline = time.monotonic() + 1.0
            while time.monotonic() < deadline and os.waitid(
                    os.P_PID, proc.pid, os.WEXITED | os.WNOHANG | os.WNOWAIT) is None:
                time.sleep(0.02)
            os.killpg(proc.pid, signal.SIGKILL)
        except (AttributeError, OSError):  # no process groups here (not POSIX), or all gone
            proc.kill()
        proc.wait()


def compile_model_library(output: Path, src: Path = FMU_SRC) -> Path:
    """A shared library exporting the generated equations (gen_*) and the stepping, for tests
    (ctypes): the same sources, with DBK_GEN empty so nothing is static."""
    with tempfile.TemporaryDirectory(prefix="dbk_model_") as tmp:
        tmp = Path(tmp)
        for name in ("dbk_model.c", "dbk_stability.c", "nat_fmi.h"):
            shutil.copy(Path(src) / "native" / name, tmp / name)
        (tmp / "dbk_model_gen.c").write_text(model_source(src))
        (tmp / "lib.c").write_text('#include "dbk_model.c"\n'
                                   "size_t dbk_model_size(void) { return sizeof(dbk_model); }\n"
                                   "void dbk_api_init(dbk_model *m, const dbk_params *p, double h) "
                                   "{ dbk_init(m, p, h); }\n"
                                   "void dbk_api_set_initial(dbk_model *m, const double *z) "
                                   "{ dbk_set_initial(m, z, 0.0); }\n"
                                   "int dbk_api_advance(dbk_model *m, double dt, double F, double W) "
                                   "{ char msg[256]; return dbk_advance(m, dt, F, W, msg, sizeof msg); }\n"
                                   "void dbk_api_outputs(dbk_model *m, double F, double W, double *row) "
                                   "{ dbk_outputs(m, F, W, row); }\n"
                                   "int dbk_api_events(const dbk_model *m, double *t) "
                                   "{ for (int i = 0; i < m->n_event_log; i++) t[i] = m->event_t[i]; "
                                   "return m->n_event_log; }\n"
                                   "int dbk_api_modes(const dbk_model *m, int i) { return m->modes[i]; }\n"
                                   "int dbk_api_live(const dbk_params *p, double F, double W, int *n, "
                                   "double *g, double *f) { return dbk_live_outputs(p, F, W, n, g, f); }\n")
        cc = compiler()
        cmd = [cc, *CFLAGS, "-Wno-unused-function", "-DDBK_GEN=", "-shared", "-I", str(tmp),
               str(tmp / "lib.c"), "-o", str(output), "-lm"]
        proc = subprocess.run(cmd, capture_output=True, text=True)
        if proc.returncode != 0:
            raise RuntimeError(f"compiling the model library failed:\n{proc.stderr}")
    return Path(output)


# ---------------------------------------------------------------------------- the FMU

def native_description(xml_text: bytes, guid: str, platforms: tuple = ("linux64",)) -> bytes:
    """The twin's modelDescription: the reference build's, with its own GUID, no execution
    tool, and the C sources listed; its description names the binaries/ platforms."""
    from harness.building.description import parse_bare, pretty as _pretty

    root = parse_bare(xml_text)
    root.set("guid", guid)
    root.set("generationTool", "discbrake native twin (harness/building/native_build.py)")
    root.set("description", root.get("description", "")
             + f" [native C twin: no Python needed; binaries: {', '.join(platforms)}]")
    cs = root.find("CoSimulation")
    cs.set("needsExecutionTool", "false")
    for old in cs.findall("SourceFiles"):
        cs.remove(old)
    files = ET.SubElement(cs, "SourceFiles")
    ET.SubElement(files, "File", name=COMPILED)
    return _pretty(root)


#: the continuous states of the Model Exchange interface (physics: z = (q, q')) and their
#: derivatives, by output name: d/dt q = v_q, d/dt v_q = a_q
def me_states(physics) -> list[tuple[str, str]]:
    q = list(physics.COORDINATES)
    return [(n, "v_" + n) for n in q] + [("v_" + n, "a_" + n) for n in q]


def add_model_exchange(xml_text: bytes, src: Path = FMU_SRC, n_event_indicators: int = 2) -> bytes:
    """The twin's FMI 2.0 modelDescription with a <ModelExchange> beside its <CoSimulation>
    (the same shared library, dbk_me.c): numberOfEventIndicators (one per lining), the 14
    states as the displacement and velocity outputs (derivative attributes on the velocity and
    acceleration outputs) and <Derivatives> in ModelStructure."""
    from harness.building.description import parse_bare, pretty as _pretty

    physics, _, _ = _modules(src)
    root = parse_bare(xml_text)
    root.set("numberOfEventIndicators", str(n_event_indicators))
    cs = root.find("CoSimulation")
    me = ET.Element("ModelExchange", {k: cs.get(k) for k in (
        "modelIdentifier", "needsExecutionTool", "canGetAndSetFMUstate", "canSerializeFMUstate",
        "canNotUseMemoryManagementFunctions") if cs.get(k) is not None})
    me.set("completedIntegratorStepNotNeeded", "true")
    files = ET.SubElement(me, "SourceFiles")
    ET.SubElement(files, "File", name=COMPILED)
    root.insert(list(root).index(cs), me)
    svs = root.find("ModelVariables").findall("ScalarVariable")
    index = {sv.get("name"): k for k, sv in enumerate(svs, start=1)}
    structure = root.find("ModelStructure")
    derivatives = ET.Element("Derivatives")
    for state, derivative in me_states(physics):
        svs[index[derivative] - 1].find("Real").set("derivative", str(index[state]))
        ET.SubElement(derivatives, "Unknown", index=str(index[derivative]))
    outputs = structure.find("Outputs")
    structure.insert(list(structure).index(outputs) + 1 if outputs is not None else 0, derivatives)
    return _pretty(root)


def fmi3_description(xml2: bytes, token: str) -> bytes:
    """The FMI 3.0 modelDescription of the twin from its FMI 2.0 one: the same variables, value
    references, causalities, variabilities, starts, units, display units, bounds and
    descriptions (Real -> Float64, Integer -> Int32), the independent variable time after them,
    outputs and initial unknowns by value reference. If xml2 has a <ModelExchange>
    (add_model_exchange): a <ModelExchange> too, the derivative attributes by value reference,
    <ContinuousStateDerivative>s, and one local Float64 per event indicator after time
    (nat_fmi3.c: NAT_VR_INDICATOR0) named by <EventIndicator>."""
    from harness.building.description import parse_bare, pretty as _pretty

    r2 = parse_bare(xml2)
    root = ET.Element("fmiModelDescription", {"fmiVersion": "3.0", "instantiationToken": token})
    for key in ("modelName", "description", "author", "version", "license", "generationTool",
                "generationDateAndTime", "variableNamingConvention"):
        if r2.get(key) is not None:
            root.set(key, r2.get(key))
    cs2 = r2.find("CoSimulation")
    me2 = r2.find("ModelExchange")
    if me2 is not None:
        ET.SubElement(root, "ModelExchange", {
            "modelIdentifier": me2.get("modelIdentifier"), "needsExecutionTool": "false",
            "canGetAndSetFMUState": "true", "canSerializeFMUState": "true",
            "needsCompletedIntegratorStep": "false"})
    ET.SubElement(root, "CoSimulation", {
        "modelIdentifier": cs2.get("modelIdentifier"), "needsExecutionTool": "false",
        "canHandleVariableCommunicationStepSize": "true", "canGetAndSetFMUState": "true",
        "canSerializeFMUState": "true", "hasEventMode": "false",
        "providesIntermediateUpdate": "false", "canReturnEarlyAfterIntermediateUpdate": "false"})
    for tag in ("UnitDefinitions", "DefaultExperiment"):
        if r2.find(tag) is not None:
            root.append(r2.find(tag))
    variables = ET.SubElement(root, "ModelVariables")
    svs = r2.find("ModelVariables").findall("ScalarVariable")
    kinds = {"Real": "Float64", "Integer": "Int32", "Boolean": "Boolean"}
    vr_of_index = {}
    for k, sv in enumerate(svs, start=1):
        kind = next(iter(sv))
        attrs = {a: sv.get(a) for a in ("name", "valueReference", "description", "causality",
                                        "variability", "initial") if sv.get(a) is not None}
        attrs.update(kind.attrib)
        ET.SubElement(variables, kinds[kind.tag], attrs)
        vr_of_index[str(k)] = sv.get("valueReference")
    for var in variables:  # FMI 2.0's derivative index -> FMI 3.0's value reference
        if var.get("derivative") is not None:
            var.set("derivative", vr_of_index[var.get("derivative")])
    time_vr = str(len(svs))
    if time_vr in vr_of_index.values():
        raise RuntimeError("the FMI 3.0 time variable needs value reference n_variables")
    ET.SubElement(variables, "Float64", {"name": "time", "valueReference": time_vr,
                                         "causality": "independent", "variability": "continuous",
                                         "description": "Simulation time", "unit": "s"})
    n_z = int(r2.get("numberOfEventIndicators", "0")) if me2 is not None else 0
    indicators = [str(len(svs) + 1 + i) for i in range(n_z)]
    for i, vr in enumerate(indicators, start=1):
        ET.SubElement(variables, "Float64", {
            "name": f"event_indicator_{i}", "valueReference": vr, "causality": "local",
            "variability": "continuous",
            "description": f"stick-slip event indicator of lining {i} (sliding: mode v_rel [rad/s], "
                           "stuck: F mu_s - |Ff needed| [N]; with hysteresis)"})
    structure = ET.SubElement(root, "ModelStructure")
    s2 = r2.find("ModelStructure")
    for group, tag in (("Outputs", "Output"), ("Derivatives", "ContinuousStateDerivative"),
                       ("InitialUnknowns", "InitialUnknown")):
        node = s2.find(group)
        for unknown in (node.findall("Unknown") if node is not None else []):
            ET.SubElement(structure, tag, valueReference=vr_of_index[unknown.get("index")])
    for vr in indicators:
        ET.SubElement(structure, "EventIndicator", valueReference=vr)
    return _pretty(root)


def build_description3(model_identifier: str = "DiscBrake7DOF") -> bytes:
    """sources/buildDescription.xml of an FMI 3.0 native build: one C99 file to compile."""
    from harness.building.description import pretty as _pretty

    root = ET.Element("fmiBuildDescription", fmiVersion="3.0")
    config = ET.SubElement(root, "BuildConfiguration", modelIdentifier=model_identifier)
    files = ET.SubElement(config, "SourceFileSet", language="C99")
    ET.SubElement(files, "SourceFile", name=COMPILED3)
    ET.SubElement(files, "IncludeDirectory", name=".")
    return _pretty(root)


def build_native(output: str | Path | None = None, parameters: dict | None = None,
                 source: str | None = None, src: Path = FMU_SRC, do_nothing: bool = False,
                 fmi_version: int = 2, windows: bool | None = None) -> Path:
    """Build the native twin at output; return its path. parameters/source: a baked parameter
    set, as for build.build_brake (its start values become the twin's). do_nothing: the
    benchmark floor instead, the same FMU whose steps and outputs do no model work. fmi_version:
    2 (DiscBrake7DOF-native.fmu) or 3 (DiscBrake7DOF-fmi3.fmu, FMI 3.0 CS). windows: also the
    win64 DLL (None: when the mingw-w64 cross compiler is there, else NO_MINGW on stderr;
    True: NativeBuildUnavailable without it; False: the linux binary only). The linux and the
    win64 compiles run side by side (each is one single-threaded compiler process)."""
    with start_native(output, parameters, source, src, do_nothing, fmi_version, windows) as build:
        return build.result()


def start_native(output: str | Path | None = None, parameters: dict | None = None,
                 source: str | None = None, src: Path = FMU_SRC, do_nothing: bool = False,
                 fmi_version: int = 2, windows: bool | None = None,
                 one_at_a_time: bool = False) -> "PendingNative":
    """build_native begun: the sources written and the compiles started, in processes of their
    own, before it returns; ``result()`` waits for them and writes the FMU. Arguments as for
    build_native; one_at_a_time: the win64 compile starts only in result(), so that until then
    one core is busy with the build (the report times an FMU on the other meanwhile)."""
    from harness.building.pythonfmu import build_brake

    if fmi_version not in (2, 3):
        raise ValueError(f"fmi_version must be 2 or 3, got {fmi_version!r}")
    compiler()
    fmi_headers()
    mingw = cross_compiler() if windows is not False else None
    if windows and mingw is None:
        raise NativeBuildUnavailable(f"no {MINGW} on PATH for the win64 binary "
                                     "(apt-get install gcc-mingw-w64-x86-64)")
    if windows is None and mingw is None:
        print(NO_MINGW, file=sys.stderr)
    folders = PLATFORMS[fmi_version]
    platforms = (folders["linux"],) + ((folders["windows"],) if mingw else ())
    if output is None:
        output = DEFAULT_NATIVE_FMU if fmi_version == 2 else DEFAULT_FMI3_FMU
    build = PendingNative(Path(output).resolve(), folders, parameters, source, fmi_version)
    try:
        tmp = build.tmp
        ref = build_brake(tmp / "DiscBrake7DOF.fmu", parameters, source)
        with zipfile.ZipFile(ref) as z:
            ref_xml = z.read("modelDescription.xml")
        guid = "{" + str(uuid.uuid4()) + "}"
        xml = native_description(ref_xml, guid, platforms)
        build.xml = add_model_exchange(xml, src)  # FMI 3.0: carried over by fmi3_description
        build.guid = guid
        build.identifier = ET.fromstring(build.xml).find("CoSimulation").get("modelIdentifier")
        build.sources = write_sources(tmp / "sources", build.xml, guid, src, parameters, fmi_version)
        extra = ("-DDBK_DO_NOTHING", "-Wno-unused-function") if do_nothing else ()
        build.lib = tmp / f"{build.identifier}.so"
        build.compiles.append(_Compile(compile_command(build.sources, build.lib, extra, fmi_version),
                                       tmp / "linux.log"))
        if mingw:
            build.dll = tmp / f"{build.identifier}.dll"
            build.compiles.append(_Compile(compile_command(build.sources, build.dll, extra,
                                                           fmi_version, cc=mingw),
                                           tmp / "windows.log"))
        for c in build.compiles[:1 if one_at_a_time else None]:
            c.start()
    except BaseException:
        build.close()
        raise
    return build


class PendingNative:
    """A native build under way (start_native): ``result()`` waits for its compiles and writes
    the FMU at its output (whole, through a .part file: a build that failed or was stopped
    leaves none); ``close()``, also on any error or interrupt through ``with``, ends the
    compiles still running and removes the build's temporary folder."""

    def __init__(self, output: Path, folders: dict, parameters, source, fmi_version: int):
        self.output, self.folders = output, folders
        self.parameters, self.source, self.fmi_version = parameters, source, fmi_version
        self._tmp = tempfile.TemporaryDirectory(prefix="native_build_")
        self.tmp = Path(self._tmp.name)
        self.compiles: list = []
        self.lib = self.dll = self.sources = None
        self.xml = self.guid = self.identifier = None

    def result(self) -> Path:
        for c in self.compiles:
            c.wait()
        xml, folders = self.xml, self.folders
        if self.fmi_version == 3:
            xml = fmi3_description(xml, self.guid)
            (self.sources / "buildDescription.xml").write_bytes(build_description3())
        self.output.parent.mkdir(parents=True, exist_ok=True)
        part = Path(str(self.output) + ".part")
        try:
            with zipfile.ZipFile(part, "w", zipfile.ZIP_DEFLATED) as z:
                z.writestr("modelDescription.xml", xml)
                z.write(self.lib, f"binaries/{folders['linux']}/{self.identifier}.so")
                if self.dll is not None:
                    z.write(self.dll, f"binaries/{folders['windows']}/{self.identifier}.dll")
                for f in sorted(self.sources.iterdir()):
                    z.write(f, f"sources/{f.name}")
                if self.parameters:
                    z.writestr("resources/parameter_set.json", json.dumps(
                        {"source": self.source or "parameters given to the build",
                         "values": dict(self.parameters)}, indent=1))
            part.replace(self.output)
        finally:
            part.unlink(missing_ok=True)
        return self.output

    def close(self) -> None:
        """End every compile still running and remove the temporary folder, SIGINT and SIGTERM
        held back meanwhile: a second signal (Ctrl-C reaches the group, then the verb asks the
        build to stop) must not cut the ending short and leave the other compile running."""
        import signal

        held = {signal.SIGINT, signal.SIGTERM}
        mask = signal.pthread_sigmask(signal.SIG_BLOCK, held) if hasattr(signal, "pthread_sigmask") else None
        try:
            for c in self.compiles:
                c.kill()
            self._tmp.cleanup()
        finally:
            if mask is not None:
                signal.pthread_sigmask(signal.SIG_SETMASK, mask)

    def __enter__(self):
        return self

    def __exit__(self, kind, exc, tb):
        self.close()
        return False


def is_native(path: str | Path) -> bool:
    """True for an FMU that needs no execution tool and carries the twin's sources."""
    try:
        with zipfile.ZipFile(path) as z:
            return f"sources/{COMPILED}" in z.namelist() and "resources/DiscBrake7DOF.py" not in z.namelist()
    except (OSError, zipfile.BadZipFile):
        return False


def stale(path: str | Path, src: Path = FMU_SRC) -> str | None:
    """Why the twin at path is not the default twin of the current sources (a C file of its
    sources/ that differs from fmu_src/native/ or from what the generator makes of physics.py
    and stepper.py now, or a baked parameter set), or None if it is."""
    from harness.building.description import baked_source

    baked = baked_source(path)
    if baked is not None:  # never the default twin, whatever else it matches
        return f"it is a build with the parameter set {baked} baked in, not the default build"
    try:
        with zipfile.ZipFile(path) as z:
            names = set(z.namelist())
            for name in SOURCE_FILES:
                if f"sources/{name}" not in names:
                    return f"sources/{name} is not in it"
                if z.read(f"sources/{name}") != (Path(src) / "native" / name).read_bytes():
                    return f"{name} changed since it was built"
            if z.read("sources/dbk_model_gen.c").decode() != model_source(src):
                return "the model it was generated from (physics.py, stepper.py) changed"
    except (zipfile.BadZipFile, KeyError):
        return "it is not a native twin FMU (zip) file"
    return None


def ensure_native(path: str | Path = DEFAULT_NATIVE_FMU, rebuild: bool = False,
                  parameter_set: str | Path | None = None) -> Path:
    """The default twin at path, built first (in a new interpreter, like the pythonfmu build) if
    it is missing, stale (a note on stderr) or rebuild is set; NativeBuildUnavailable if it
    cannot be built here. Never called for an FMU the user named."""
    import sys

    path = Path(path)
    reason = None if rebuild or parameter_set or not path.is_file() else stale(path)
    if reason:
        print(f"note: rebuilding {path}: {reason}", file=sys.stderr)
    if rebuild or parameter_set or reason or not path.is_file():
        why = unavailable_reason()
        if why:
            raise NativeBuildUnavailable(why)
        from harness.building.pythonfmu import run_build

        extra = ["--parameters", str(parameter_set)] if parameter_set is not None else []
        proc = run_build([sys.executable, "-m", "harness.building", "brake", "--native",
                          "--output", str(path), *extra])
        if proc.returncode != 0:
            raise RuntimeError(f"building the native twin failed:\n{proc.stdout}{proc.stderr}")
    return path
