"""A hostile host of the native twin's shipped library, for test_native_hostile.py: the FMI 2.0
and 3.0 calls through ctypes (statuses and logged messages kept, nothing raised), each
scenario run in a forked child so that a crash or a hang of the library is a test failure
with its signal, not the end of the test session; and the byte layout of the FMU state, read
from the FMU's own sources/ by a small C program (offsetof), so that a test changes exactly
the field it means to."""
from __future__ import annotations

import ctypes
import json
import multiprocessing
import subprocess
import traceback
import zipfile
from pathlib import Path
from xml.etree import ElementTree as ET

OK, WARNING, DISCARD, ERROR = 0, 1, 2, 3

_LOGGER2 = ctypes.CFUNCTYPE(None, ctypes.c_void_p, ctypes.c_char_p, ctypes.c_int, ctypes.c_char_p,
                            ctypes.c_char_p)
_ALLOC = ctypes.CFUNCTYPE(ctypes.c_void_p, ctypes.c_size_t, ctypes.c_size_t)
_FREE = ctypes.CFUNCTYPE(None, ctypes.c_void_p)
_LOGGER3 = ctypes.CFUNCTYPE(None, ctypes.c_void_p, ctypes.c_int, ctypes.c_char_p, ctypes.c_char_p)


class _Callbacks2(ctypes.Structure):
    _fields_ = [("logger", _LOGGER2), ("allocateMemory", _ALLOC), ("freeMemory", _FREE),
                ("stepFinished", ctypes.c_void_p), ("componentEnvironment", ctypes.c_void_p)]


_libc = ctypes.CDLL(None)
_libc.calloc.restype = ctypes.c_void_p
_libc.calloc.argtypes = [ctypes.c_size_t, ctypes.c_size_t]
_libc.free.argtypes = [ctypes.c_void_p]


def extract(fmu: Path, folder: Path) -> dict:
    """The FMU unpacked into folder: {"so": library, "sources": folder, "token": GUID or
    instantiationToken, "vr": name -> value reference, "version": 2 or 3}."""
    folder = Path(folder)
    with zipfile.ZipFile(fmu) as z:
        z.extractall(folder)
    root = ET.parse(folder / "modelDescription.xml").getroot()
    version = 3 if root.get("fmiVersion", "").startswith("3") else 2
    if version == 2:
        vr = {sv.get("name"): int(sv.get("valueReference")) for sv in root.iter("ScalarVariable")}
    else:
        vr = {v.get("name"): int(v.get("valueReference")) for v in root.find("ModelVariables")}
    so = next(p for p in (folder / "binaries").rglob("*.so"))
    return {"so": str(so), "sources": str(folder / "sources"), "version": version, "vr": vr,
            "token": root.get("guid") if version == 2 else root.get("instantiationToken")}


class Fmi2:
    """One FMI 2.0 instance of the library (every call returns its status)."""

    def __init__(self, fmu: dict, name: str = "hostile"):
        self.lib = ctypes.CDLL(fmu["so"])
        self.vr = fmu["vr"]
        self.messages: list[str] = []
        self._logger = _LOGGER2(lambda env, n, status, cat, msg: self.messages.append(
            f"{status} {msg.decode(errors='replace')}"))
        self._alloc = _ALLOC(lambda n, size: _libc.calloc(n, size))
        self._free = _FREE(lambda p: _libc.free(p))
        self.cb = _Callbacks2(self._logger, self._alloc, self._free, None, None)
        f = self.lib.fmi2Instantiate
        f.restype = ctypes.c_void_p
        f.argtypes = [ctypes.c_char_p, ctypes.c_int, ctypes.c_char_p, ctypes.c_char_p,
                      ctypes.POINTER(_Callbacks2), ctypes.c_int, ctypes.c_int]
        self.c = f(name.encode(), 1, fmu["token"].encode(), b"", ctypes.byref(self.cb), 0, 0)
        assert self.c, "fmi2Instantiate refused"
        for fn in ("fmi2DoStep",):
            getattr(self.lib, fn).argtypes = [ctypes.c_void_p, ctypes.c_double, ctypes.c_double,
                                              ctypes.c_int]
        self.lib.fmi2SetupExperiment.argtypes = [ctypes.c_void_p, ctypes.c_int, ctypes.c_double,
                                                 ctypes.c_double, ctypes.c_int, ctypes.c_double]

    def errors(self) -> str:
        return " ".join(m for m in self.messages if m.startswith(("3 ", "4 ")))

    def call(self, name, *args) -> int:
        return getattr(self.lib, name)(ctypes.c_void_p(self.c), *args)

    def setup(self, t0=0.0):
        return self.call("fmi2SetupExperiment", 0, 0.0, t0, 0, 0.0)

    def start(self, t0=0.0, reals: dict | None = None) -> int:
        """setup, enter, the reals set, exit: the worst status."""
        s = [self.setup(t0), self.call("fmi2EnterInitializationMode")]
        if reals:
            s.append(self.set_real(reals))
        s.append(self.call("fmi2ExitInitializationMode"))
        return max(s)

    def step(self, t, h) -> int:
        return self.call("fmi2DoStep", ctypes.c_double(t), ctypes.c_double(h), 1)

    def _vrs(self, names):
        return (ctypes.c_uint * len(names))(*[self.vr[n] for n in names])

    def get_real(self, names) -> tuple[int, list]:
        out = (ctypes.c_double * len(names))()
        s = self.call("fmi2GetReal", self._vrs(names), ctypes.c_size_t(len(names)), out)
        return s, list(out)

    def set_real(self, values: dict) -> int:
        v = (ctypes.c_double * len(values))(*values.values())
        return self.call("fmi2SetReal", self._vrs(list(values)), ctypes.c_size_t(len(values)), v)

    def get_state(self) -> tuple[int, ctypes.c_void_p]:
        st = ctypes.c_void_p()
        return self.call("fmi2GetFMUstate", ctypes.byref(st)), st

    def set_state(self, st) -> int:
        return self.call("fmi2SetFMUstate", st)

    def serialize(self, st) -> bytes:
        n = ctypes.c_size_t()
        assert self.call("fmi2SerializedFMUstateSize", st, ctypes.byref(n)) == OK
        buf = ctypes.create_string_buffer(n.value)
        assert self.call("fmi2SerializeFMUstate", st, buf, n) == OK
        return buf.raw

    def deserialize(self, blob: bytes) -> tuple[int, ctypes.c_void_p]:
        st = ctypes.c_void_p()
        buf = ctypes.create_string_buffer(blob, len(blob))
        s = self.call("fmi2DeSerializeFMUstate", buf, ctypes.c_size_t(len(blob)), ctypes.byref(st))
        return s, st

    def free(self):
        self.lib.fmi2FreeInstance(ctypes.c_void_p(self.c))


class Fmi3:
    """One FMI 3.0 Co-Simulation instance of the library (every call returns its status)."""

    def __init__(self, fmu: dict, name: str = "hostile3"):
        self.lib = ctypes.CDLL(fmu["so"])
        self.vr = fmu["vr"]
        self.messages: list[str] = []
        self._logger = _LOGGER3(lambda env, status, cat, msg: self.messages.append(
            f"{status} {msg.decode(errors='replace')}"))
        f = self.lib.fmi3InstantiateCoSimulation
        f.restype = ctypes.c_void_p
        f.argtypes = [ctypes.c_char_p, ctypes.c_char_p, ctypes.c_char_p, ctypes.c_int, ctypes.c_int,
                      ctypes.c_int, ctypes.c_int, ctypes.c_void_p, ctypes.c_size_t, ctypes.c_void_p,
                      _LOGGER3, ctypes.c_void_p]
        self.c = f(name.encode(), fmu["token"].encode(), b"", 0, 0, 0, 0, None, 0, None,
                   self._logger, None)
        assert self.c, "fmi3InstantiateCoSimulation refused"
        self.lib.fmi3EnterInitializationMode.argtypes = [ctypes.c_void_p, ctypes.c_int, ctypes.c_double,
                                                         ctypes.c_double, ctypes.c_int, ctypes.c_double]
        self.lib.fmi3DoStep.argtypes = [ctypes.c_void_p, ctypes.c_double, ctypes.c_double, ctypes.c_int,
                                        ctypes.c_void_p, ctypes.c_void_p, ctypes.c_void_p, ctypes.c_void_p]

    def errors(self) -> str:
        return " ".join(m for m in self.messages if m.startswith(("3 ", "4 ")))

    def call(self, name, *args) -> int:
        return getattr(self.lib, name)(ctypes.c_void_p(self.c), *args)

    def start(self, t0=0.0, reals: dict | None = None) -> int:
        s = [self.call("fmi3EnterInitializationMode", 0, 0.0, t0, 0, 0.0)]
        if reals:
            s.append(self.set_float64(reals))
        s.append(self.call("fmi3ExitInitializationMode"))
        return max(s)

    def step(self, t, h) -> tuple[int, float]:
        last = ctypes.c_double(float("nan"))
        flags = [ctypes.c_int(0) for _ in range(3)]
        s = self.call("fmi3DoStep", ctypes.c_double(t), ctypes.c_double(h), 1, *[ctypes.byref(x) for x in flags],
                      ctypes.byref(last))
        return s, last.value

    def _vrs(self, names):
        return (ctypes.c_uint * len(names))(*[self.vr[n] for n in names])

    def get_float64(self, names) -> tuple[int, list]:
        out = (ctypes.c_double * len(names))()
        n = ctypes.c_size_t(len(names))
        return self.call("fmi3GetFloat64", self._vrs(names), n, out, n), list(out)

    def set_float64(self, values: dict) -> int:
        v = (ctypes.c_double * len(values))(*values.values())
        n = ctypes.c_size_t(len(values))
        return self.call("fmi3SetFloat64", self._vrs(list(values)), n, v, n)

    def get_state(self):
        st = ctypes.c_void_p()
        return self.call("fmi3GetFMUState", ctypes.byref(st)), st

    def set_state(self, st) -> int:
        return self.call("fmi3SetFMUState", st)

    def serialize(self, st) -> bytes:
        n = ctypes.c_size_t()
        assert self.call("fmi3SerializedFMUStateSize", st, ctypes.byref(n)) == OK
        buf = ctypes.create_string_buffer(n.value)
        assert self.call("fmi3SerializeFMUState", st, buf, n) == OK
        return buf.raw

    def deserialize(self, blob: bytes):
        st = ctypes.c_void_p()
        buf = ctypes.create_string_buffer(blob, len(blob))
        s = self.call("fmi3DeserializeFMUState", buf, ctypes.c_size_t(len(blob)), ctypes.byref(st))
        return s, st

    def free(self):
        self.lib.fmi3FreeInstance(ctypes.c_void_p(self.c))


# --------------------------------------------------------------------------- isolation

def instance(fmu: dict):
    """An Fmi2 or Fmi3 instance of the extracted FMU, by its FMI version."""
    return Fmi2(fmu) if fmu["version"] == 2 else Fmi3(fmu)


def get(inst, names):
    """(status, values) of the named Reals / Float64s, whichever API inst has."""
    return inst.get_real(names) if isinstance(inst, Fmi2) else inst.get_float64(names)


def put(inst, values):
    """Set {name: value} as Reals / Float64s; the status."""
    return inst.set_real(values) if isinstance(inst, Fmi2) else inst.set_float64(values)


def step(inst, t, h):
    """One step from t of h; the status (FMI 3.0's other results dropped)."""
    s = inst.step(t, h)
    return s if isinstance(inst, Fmi2) else s[0]


def _child(queue, fn, args):
    try:
        queue.put(("ok", fn(*args)))
    except BaseException:  # noqa: BLE001 - everything goes back to the parent
        queue.put(("raised", traceback.format_exc()))


def isolated(fn, *args, timeout: float = 30.0):
    """fn(*args) in a forked child; its result (picklable), or AssertionError with the child's
    traceback, its signal (a crash) or 'hung' (a call that does not return within timeout)."""
    ctx = multiprocessing.get_context("fork")
    queue = ctx.Queue()
    proc = ctx.Process(target=_child, args=(queue, fn, args))
    proc.start()
    try:
        kind, value = queue.get(timeout=timeout)
    except Exception:  # noqa: BLE001 - queue.Empty: nothing came back
        proc.join(0.5)
        if proc.is_alive():
            proc.kill()
            proc.join()
            raise AssertionError(f"the library hung (no return within {timeout} s)") from None
        raise AssertionError(f"the library crashed (exit code {proc.exitcode}: a negative one is "
                             "the signal)") from None
    proc.join(5)
    if kind == "raised":
        raise AssertionError(value)
    return value


# --------------------------------------------------------------------------- the state layout

_OFFSETS_C = r"""
#include <stddef.h>
#include "%(api)s"
#define O(f) printf("\"%%s\": %%zu,\n", #f, sizeof DBK_GUID + offsetof(dbk_saved, f))
int main(void) {
    printf("{\n");
    O(core.phase); O(core.started); O(core.dirty); O(core.stab_pending); O(core.have_stab);
    O(core.stab_F); O(core.reals); O(core.ints);
    O(core.model.p); O(core.model.max_step); O(core.model.mu_s); O(core.model.invR); O(core.model.A9);
    O(core.model.t); O(core.model.y); O(core.model.x); O(core.model.modes); O(core.model.n_substeps);
    O(core.model.have_last); O(core.model.last_F); O(core.model.have_plan); O(core.model.plan_dt);
    O(core.model.plan_max_step); O(core.model.plan_h); O(core.model.plan_n); O(core.model.phi_slot);
    O(core.model.n_memo); O(core.model.n_phi); O(core.model.next_phi); O(core.model.memo);
    O(core.model.phi_key); O(core.model.phi_cache); O(core.model.n_event_log); O(core.model.have_coef);
    O(core.model.coef_mode); O(core.model.coef);
    printf("\"size\": %%zu, \"n_vars\": %%d, \"vr_n_unstable\": %%d, \"vr_stuck1\": %%d\n}\n",
           (size_t)DBK_SERIALIZED_SIZE, DBK_N_VARS, DBK_VR_N_UNSTABLE, DBK_VR_STUCK1);
    return 0;
}
"""


def state_layout(fmu: dict, folder: Path) -> dict:
    """Byte offsets (in the serialized FMU state) of the core's fields, and its size, from a
    program compiled from the FMU's sources/ (offsetof: the compiler's layout, not a guess)."""
    from harness.building import native_build

    folder = Path(folder)
    api = "fmi2_cs.c" if fmu["version"] == 2 else "fmi3_cs.c"
    src = folder / "offsets.c"
    src.write_text(_OFFSETS_C % {"api": api})
    exe = folder / "offsets"
    subprocess.run([native_build.compiler(), "-std=c99", "-I", fmu["sources"], "-I",
                    str(native_build.fmi_headers()), str(src), "-o", str(exe), "-lm"], check=True)
    return json.loads(subprocess.run([str(exe)], capture_output=True, text=True, check=True).stdout)


# --------------------------------------------------------------------------- the fuzz driver

FUZZ_C = Path(__file__).resolve().parent / "native_fuzz.c"
SANITIZERS = ("-fsanitize=address,undefined,float-cast-overflow", "-fno-sanitize-recover=all",
              "-fno-omit-frame-pointer")
FUZZ_ENV = {"ASAN_OPTIONS": "detect_leaks=1:abort_on_error=0", "UBSAN_OPTIONS": "print_stacktrace=1"}


class NoSanitizers(RuntimeError):
    """The C compiler has no AddressSanitizer/UBSan (the fuzz tests skip)."""


def fuzz_driver(fmu: dict, folder: Path) -> Path:
    """tests/native_fuzz.c compiled with the FMU's own sources/ (any native build: brake or
    vehicle, FMI 2.0 or 3.0) under ASan and UBSan; compiled once per extracted FMU."""
    from harness.building import native_build

    if fmu.get("fuzz_exe"):
        return Path(fmu["fuzz_exe"])
    exe = Path(folder) / f"native_fuzz{fmu['version']}"
    # -g1: the line tables a sanitizer's stack trace needs, at half the compile time of -g
    cmd = [native_build.compiler(), "-std=c99", "-O1", "-g1", "-Wall", "-Wextra", "-Werror", *SANITIZERS,
           *(["-DNAT_FMI3"] if fmu["version"] == 3 else []), "-I", fmu["sources"], "-I",
           str(native_build.fmi_headers()), str(FUZZ_C), "-o", str(exe), "-lm"]
    proc = subprocess.run(cmd, capture_output=True, text=True)
    if proc.returncode != 0 and "sanitize" in proc.stderr and "native_fuzz.c" not in proc.stderr:
        raise NoSanitizers(proc.stderr[-300:])
    if proc.returncode != 0:
        raise RuntimeError(f"compiling the fuzz driver failed:\n{' '.join(cmd)}\n{proc.stderr[-3000:]}")
    fmu["fuzz_exe"] = str(exe)
    return exe


def fuzz(exe: Path, seed: int, seconds: float) -> tuple[dict | None, str | None]:
    """Run the fuzz driver: ({"sequences", "calls", "ok"} counts, None), or (None, the failure:
    the driver's report, after a sanitizer report also the C calls of the sequence that made it)."""
    import os

    env = {**os.environ, **FUZZ_ENV}
    proc = subprocess.run([str(exe), str(seed), str(seconds)], capture_output=True, text=True, env=env,
                          timeout=seconds + 120)
    if proc.returncode == 0:
        words = proc.stdout.split()
        return dict(zip(words[0::2], map(int, words[1::2]))), None
    tail = proc.stderr[-4000:]
    seqs = [line for line in proc.stderr.splitlines() if line.startswith("sequence ")]
    if seqs and "FUZZ FAILURE" not in tail:  # a sanitizer report: the sequence's calls again
        n = int(seqs[-1].split()[1])
        again = subprocess.run([str(exe), str(seed), "1e9", str(n + 1), str(n)], capture_output=True,
                               text=True, env=env, timeout=120)
        tail += "\n--- the calls of sequence %d ---\n" % n + "\n".join(
            line for line in again.stderr.splitlines() if not line.startswith("sequence "))[-4000:]
    return None, f"fuzzing found a defect (exit {proc.returncode}):\n{tail}"
