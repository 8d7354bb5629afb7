"""The native twin against a hostile or buggy host (issue 24, sections 1 and 2): the shipped
library, called through ctypes (tests/hostile.py), every scenario in a forked child so that a
crash or a hang is a failure with its signal, not the end of the session.

* a deserialized FMU state is checked field by field (phase, lining modes, flags, every double,
  the parameters as at set-up, the store agreeing with the model) and refused with the reason;
  its caches are rebuilt, not trusted; the instance stays usable;
* parameters that cannot give a finite motion are refused at set-up, and a read or a step that
  would hand out a non-finite number is an error;
* the work of one doStep is bounded (docs/limits.md), a huge step refused before any work;
* FMI 3.0 refuses NULL arrays, and its time starts at the start time;
* a step the model failed leaves the instance in the error state: doStep and set refused until
  a reset or an FMU state; a communication point that is not the FMU's time is refused.

DBK_HOSTILE_FMU2 / DBK_HOSTILE_FMU3: test an FMU built elsewhere (an older twin, to see these
tests fail on it) instead of building one.
"""
from __future__ import annotations

import ctypes
import math
import os
import struct
import subprocess
import sys
import time
from dataclasses import fields
from pathlib import Path

import pytest

from discbrake7dof import physics
from harness.paths import REPO
from harness.building import native_build
from hostile import ERROR, OK, Fmi2, Fmi3, NoSanitizers, extract, fuzz, fuzz_driver, isolated, state_layout
from hostile import get as _get, instance as _instance, put as _set, step as _step

REASON = native_build.unavailable_reason()
pytestmark = pytest.mark.skipif(REASON is not None, reason=f"native twin not buildable: {REASON}")

ACC = ["a_" + q for q in physics.COORDINATES]
PAR = [f.name for f in fields(physics.Parameters)]
H = 1e-4  # s: the communication step of the runs
#: stick-slip (F = 500 N, 15 rpm): lining modes and events are in the state
START = {"brake_pressure": 500.0 / physics.DEFAULT.A_piston, "disc_speed": 15.0 * physics.RPM}


def _build(tmp_path_factory, version: int) -> dict:
    given = os.environ.get(f"DBK_HOSTILE_FMU{version}")
    folder = tmp_path_factory.mktemp(f"hostile{version}")
    if given:
        path = Path(given)
    else:
        path = folder / f"twin{version}.fmu"
        proc = subprocess.run([sys.executable, str(REPO / "build_fmu.py"), "--native", "--fmi-version",
                               str(version), "--output", str(path)], capture_output=True, text=True, cwd=REPO)
        assert proc.returncode == 0, proc.stderr
    fmu = extract(path, folder / "x")
    fmu["layout"] = state_layout(fmu, folder)
    fmu["folder"] = str(folder)
    return fmu


@pytest.fixture(scope="module")
def fmu2(tmp_path_factory):
    return _build(tmp_path_factory, 2)


@pytest.fixture(scope="module")
def fmu3(tmp_path_factory):
    return _build(tmp_path_factory, 3)


@pytest.fixture(params=[2, 3], ids=["fmi2", "fmi3"])
def fmu(request):
    return request.getfixturevalue(f"fmu{request.param}")


def _run(inst, n, t0):
    """n steps of H from t0: each step's status and the accelerations and y1 after it."""
    rows = []
    for k in range(n):
        s = _step(inst, t0 + k * H, H)
        g = _get(inst, ACC + ["y1", "v_y1"])
        rows.append((s, g[0], g[1]))
    return rows


# --------------------------------------------------------------------------- 1. the FMU state

def _edits(fmu, *changes):
    """(offset, struct format, value) of changes given as (field, index, format, value)."""
    lay = fmu["layout"]
    size = {"i": 4, "d": 8, "q": 8}
    return [(lay[f] + i * size[fmt], fmt, v) for f, i, fmt, v in changes]


def _vr(fmu, name):
    return fmu["vr"][name]


#: changed fields the state must be refused for: (field, index, format, value)
REFUSED = {
    "lining mode 7": [("core.model.modes", 0, "i", 7)],
    "lining mode -2": [("core.model.modes", 1, "i", -2)],
    "phase 9": [("core.phase", 0, "i", 9)],
    "phase -1": [("core.phase", 0, "i", -1)],
    "started 2": [("core.started", 0, "i", 2)],
    "R_E nan": [("core.model.p", PAR.index("R_E"), "d", math.nan)],
    "md subnormal": [("core.model.p", PAR.index("md"), "d", 4.9e-324)],
    "c2 1e300": [("core.model.p", PAR.index("c2"), "d", 1e300)],
    "m1 negative": [("core.model.p", PAR.index("m1"), "d", -0.35)],
    "max_step 1e-300": [("core.model.max_step", 0, "d", 1e-300)],
    "y1 inf": [("core.model.y", 0, "d", math.inf)],
    "xd' nan": [("core.model.x", 7, "d", math.nan)],
    "time nan": [("core.model.t", 0, "d", math.nan)],
    "work counter -1": [("core.model.n_substeps", 0, "d", -1.0)],
    "last F inf": [("core.model.last_F", 0, "d", math.inf)],
}
#: changed caches: the state may be refused or accepted, but then none of the changed values is
#: kept (the caches are rebuilt) and its run is the clean one, bit for bit. have_plan = 0: the
#: next step looks its plan up in the memo and the transitions
CACHES = {
    "memo count 1000": [("core.model.have_plan", 0, "i", 0), ("core.model.n_memo", 0, "i", 1000)],
    "phi count -7": [("core.model.have_plan", 0, "i", 0), ("core.model.n_phi", 0, "i", -7)],
    "next phi slot 99999": [("core.model.have_plan", 0, "i", 0), ("core.model.n_memo", 0, "i", 0),
                            ("core.model.next_phi", 0, "i", 99999), ("core.model.n_phi", 0, "i", 4)],
    "phi slot 2**30": [("core.model.phi_slot", 0, "i", 2 ** 30)],
    "plan count 2**62": [("core.model.have_plan", 0, "i", 1), ("core.model.plan_dt", 0, "d", H),
                         ("core.model.plan_max_step", 0, "d", 1e-4), ("core.model.plan_n", 0, "q", 2 ** 62)],
    "event log count 10**6": [("core.model.n_event_log", 0, "i", 10 ** 6)],
    "coefficients garbage": [("core.model.coef", i, "d", 1e300) for i in range(26)],
    "x-block matrix 1e300": [("core.model.A9", i, "d", 1e300) for i in range(81)],
    "transition garbage": [("core.model.phi_cache", i, "d", 1e300) for i in range(72)]
                          + [("core.model.have_plan", 0, "i", 1), ("core.model.plan_dt", 0, "d", H)],
}


def _store_edits(fmu):
    """Fields of the variable store (by value reference) the state must be refused for."""
    return {
        "brake_pressure nan": [("core.reals", _vr(fmu, "brake_pressure"), "d", math.nan)],
        "stuck1 = 7": [("core.ints", _vr(fmu, "stuck1"), "i", 7)],
        "n_unstable = -5": [("core.ints", _vr(fmu, "n_unstable"), "i", -5)],
        "k2 in the store is not the model's": [("core.reals", _vr(fmu, "k2"), "d", 2 * physics.DEFAULT.k2)],
    }


def _in_memory(st, blob, edits):
    """Apply edits (offsets in the serialized state) to the FMU state at st in memory."""
    guid = blob.index(b"\0") + 1  # the serialized state: the GUID, then the struct as in memory
    buf = (ctypes.c_char * (len(blob) - guid)).from_address(st.value)
    for offset, fmt, value in edits:
        struct.pack_into("<" + fmt, buf, offset - guid, value)


def _restore_scenario(fmu, edits, how="file"):
    """A state changed as a file (serialized bytes, then deserialized) or in the host's memory
    (then set: fmi2SetFMUstate / fmi3SetFMUState check it as deserialization does), restored in
    a second instance: the status, the reason, what it keeps and the run after it."""
    a = _instance(fmu)
    assert a.start(0.0, START) == OK
    _run(a, 10, 0.0)
    s, st = a.get_state()
    assert s == OK
    blob = a.serialize(st)
    want = _run(a, 200, 10 * H)
    bad = bytearray(blob)
    assert len(bad) == fmu["layout"]["size"]
    for offset, fmt, value in edits:
        struct.pack_into("<" + fmt, bad, offset, value)
    b = _instance(fmu, )
    assert b.start(0.0, START) == OK
    if how == "memory":
        _in_memory(st, blob, edits)
        status, st2 = b.set_state(st), st
    else:
        status, st2 = b.deserialize(bytes(bad))
    got = {"status": status, "errors": b.errors(), "run": None}
    if status == OK:
        got["set"] = b.set_state(st2)
        again = b.serialize(b.get_state()[1])  # what the instance keeps of the changed fields
        got["kept"] = [struct.unpack_from("<" + fmt, again, offset)[0] == value
                       for offset, fmt, value in edits if value != 0]  # 0: what a rebuild writes
        got["run"] = _run(b, 200, 10 * H)
    b.messages.clear()
    s3, st3 = b.deserialize(blob)  # the instance is still usable: the clean state restores
    got["clean"] = (s3, b.set_state(st3), _run(b, 200, 10 * H) == want)
    return got, want


@pytest.mark.parametrize("case", list(REFUSED) + ["store: " + k for k in
                                                   ("brake_pressure nan", "stuck1 = 7", "n_unstable = -5",
                                                    "k2 in the store is not the model's")])
@pytest.mark.parametrize("how", ["file", "memory"])
def test_a_state_with_a_field_out_of_range_is_refused_and_the_instance_stays_usable(fmu, case, how):
    """As bytes from a file or in the host's memory (a lining mode 7 set from memory used to
    index a table of functions out of its bounds)."""
    changes = REFUSED[case] if case in REFUSED else _store_edits(fmu)[case.removeprefix("store: ")]
    got, _ = isolated(_restore_scenario, fmu, _edits(fmu, *changes), how)
    assert got["status"] == ERROR, (case, got["run"] and got["run"][:3])
    assert "the state is refused" in got["errors"], got["errors"]
    assert got["clean"] == (OK, OK, True)


@pytest.mark.parametrize("case", list(CACHES))
@pytest.mark.parametrize("how", ["file", "memory"])
def test_a_state_with_changed_caches_is_rebuilt_never_trusted(fmu, case, how):
    """(in memory, a plan count of 2**62 used to hang the step)"""
    got, want = isolated(_restore_scenario, fmu, _edits(fmu, *CACHES[case]), how)
    if got["status"] != OK:
        assert "the state is refused" in got["errors"], got["errors"]
    else:
        assert got["set"] == OK and not any(got["kept"]), got["kept"]  # rebuilt, not trusted
        assert got["run"] == want  # bit for bit
    assert got["clean"] == (OK, OK, True)


def test_a_state_of_the_right_size_but_random_bytes_is_refused(fmu):
    def scenario():
        import random

        rng = random.Random(24)
        inst = _instance(fmu)
        out = []
        for _ in range(50):
            good = bytearray(inst.serialize(inst.get_state()[1]))
            head = fmu["layout"]["core.phase"]
            good[head:] = bytes(rng.getrandbits(8) for _ in range(len(good) - head))
            out.append(inst.deserialize(bytes(good))[0])
        return out, inst.errors()
    statuses, errors = isolated(scenario)
    assert statuses == [ERROR] * 50 and "the state is refused" in errors


# --------------------------------------------------------------------------- 1b. a state in memory

def _stored_outputs(fmu, how):
    a = _instance(fmu)
    assert a.start(0.0, START) == OK
    _run(a, 10, 0.0)
    want = _get(a, ["y1", "growth_rate"])
    s, st = a.get_state()
    blob = bytearray(a.serialize(st))
    lay = fmu["layout"]
    edits = [(lay["core.reals"] + 8 * _vr(fmu, "y1"), "d", 123.0),
             (lay["core.reals"] + 8 * _vr(fmu, "growth_rate"), "d", 1e300),
             (lay["core.dirty"], "i", 0), (lay["core.stab_pending"], "i", 0)]
    if how == "memory":
        _in_memory(st, bytes(blob), edits)
        status = a.set_state(st)
    else:
        for offset, fmt, value in edits:
            struct.pack_into("<" + fmt, blob, offset, value)
        status, st2 = a.deserialize(bytes(blob))
        status = max(status, a.set_state(st2))
    return status, _get(a, ["y1", "growth_rate"]), want


@pytest.mark.parametrize("how", ["memory", "deserialized"])
def test_a_states_stored_outputs_are_computed_again_not_trusted(fmu, how):
    status, got, want = isolated(_stored_outputs, fmu, how)
    assert status == OK
    assert got == want  # y1 = 123 and growth_rate = 1e300 of the state never come out


def _other_builds_state(fmu2, fmu3):
    a, b = _instance(fmu3), _instance(fmu2)  # two builds: their GUIDs differ, their layouts not
    assert a.start(0.0, START) == OK and b.start(0.0, START) == OK
    s, st = a.get_state()
    assert s == OK
    return b.set_state(st), b.errors(), b.call("fmi2GetFMUstate", ctypes.byref(st)), b.errors()


def test_a_state_of_another_build_is_refused_in_memory_too(fmu2, fmu3):
    set_status, why, reuse_status, why_reuse = isolated(_other_builds_state, fmu2, fmu3)
    assert set_status == ERROR and "not a state of this FMU" in why
    assert reuse_status == ERROR and "not made by this FMU" in why_reuse


def _foreign_memory(fmu):
    a = _instance(fmu)
    assert a.start(0.0, START) == OK
    s, st = a.get_state()
    head = (ctypes.c_uint32 * 4).from_buffer_copy(ctypes.string_at(st.value, 16))
    small = (ctypes.c_uint32 * 4)(head[0], 16, head[2], 0)  # claims to be a state, of 16 bytes
    p = ctypes.c_void_p(ctypes.addressof(small))
    get = "fmi2GetFMUstate" if fmu["version"] == 2 else "fmi3GetFMUState"
    free = "fmi2FreeFMUstate" if fmu["version"] == 2 else "fmi3FreeFMUState"
    zeros = ctypes.create_string_buffer(64)
    q = ctypes.c_void_p(ctypes.addressof(zeros))
    return a.call(get, ctypes.byref(p)), a.call(free, ctypes.byref(q)), q.value, a.errors()


def test_memory_that_is_not_a_state_is_neither_written_nor_freed(fmu):
    get_status, free_status, left, why = isolated(_foreign_memory, fmu)
    assert get_status == ERROR and "not made by this FMU" in why   # not 4 kB into 16 bytes
    assert free_status == ERROR and left is not None and "not freed" in why


def _boolean_byte(fmu3):
    a = _instance(fmu3)
    assert a.call("fmi3EnterInitializationMode", 0, 0.0, 0.0, 0, 0.0) == OK
    vr = (ctypes.c_uint * 1)(_vr(fmu3, "start_at_equilibrium"))
    two = (ctypes.c_uint8 * 1)(2)
    n = ctypes.c_size_t(1)
    return a.call("fmi3SetBoolean", vr, n, two, n), a.errors()


def test_fmi3_refuses_a_boolean_byte_that_is_not_0_or_1(fmu3):
    status, why = isolated(_boolean_byte, fmu3)
    assert status == ERROR and "value 2 (value 0) is not a Boolean" in why


def _instantiate_without_memory(fmu2):
    from hostile import _ALLOC, _FREE, _LOGGER2, _Callbacks2

    lib = ctypes.CDLL(fmu2["so"])
    seen = []
    logger = _LOGGER2(lambda env, n, status, cat, msg: seen.append(msg.decode()))
    cb = _Callbacks2(logger, _ALLOC(), _FREE(), None, None)  # NULL allocateMemory and freeMemory
    f = lib.fmi2Instantiate
    f.restype = ctypes.c_void_p
    f.argtypes = [ctypes.c_char_p, ctypes.c_int, ctypes.c_char_p, ctypes.c_char_p,
                  ctypes.POINTER(_Callbacks2), ctypes.c_int, ctypes.c_int]
    return f(b"x", 1, fmu2["token"].encode(), b"", ctypes.byref(cb), 0, 0), seen


def test_an_instantiation_refused_says_why(fmu2):
    c, seen = isolated(_instantiate_without_memory, fmu2)
    assert c is None and any("allocateMemory" in m for m in seen)


# --------------------------------------------------------------------------- 2. non-finite numbers

@pytest.mark.parametrize("values, reason", [
    ({"md": 4.9e-324}, "invalid parameter: no finite motion of xd"),
    ({"m1": 1e-320}, "invalid parameter: no finite motion of y1"),
    ({"c2": 1e300}, "invalid parameter: no finite motion of y1"),
    ({"k1": 1e308}, "invalid parameter: no finite motion of x1"),
    ({"R_E": 1e-320}, "invalid parameter: no finite motion: 1/R_E overflows"),
    ({"mu_c": 1.7e308, "delta_mu": 1.7e308}, "invalid parameter: no finite motion: the static friction coefficient"),
    ({"mu_c": 1.7e308}, "not all finite"),  # finite mu_s, but no finite friction force at F > 0
], ids=["md", "m1", "c2", "k1", "R_E", "mu_s", "mu_c"])
def test_parameters_that_cannot_give_a_finite_motion_are_refused_at_set_up(fmu, values, reason):
    def scenario():
        inst = _instance(fmu)
        s = inst.start(0.0, {**START, **values})
        read = _get(inst, ACC + ["growth_rate"])
        return s, read, inst.errors()
    status, (read_status, values), errors = isolated(scenario)
    assert status == ERROR and reason in errors, errors
    assert read_status == ERROR or all(map(math.isfinite, values))  # never OK with a non-finite number


def test_a_heavily_damped_brake_that_moves_finitely_is_still_accepted(fmu):
    """The refusal is of what cannot move finitely, not of unusual brakes: c2 = 1e4 N s/m (300 times
    the paper's) runs, with finite outputs."""
    def scenario():
        inst = _instance(fmu)
        s = inst.start(0.0, {**START, "c2": 1e4})
        return s, _run(inst, 100, 0.0)
    status, rows = isolated(scenario)
    assert status == OK
    assert all(s == OK and r == OK and all(map(math.isfinite, v)) for s, r, v in rows)


def test_a_read_or_a_step_that_would_give_a_non_finite_number_is_an_error(fmu):
    """A piston area of 1e300 m^2 is finite and moves nothing by itself; with a line pressure of
    1e10 Pa the clamp force is inf: the read and the step are errors, not OK with inf."""
    def scenario():
        inst = _instance(fmu)
        assert inst.start(0.0, {**START, "A_piston": 1e300}) == OK
        assert _set(inst, {"brake_pressure": 1e10}) == OK
        read = _get(inst, ACC + ["clamp_force", "brake_torque"])
        step = _step(inst, 0.0, H)
        after = _get(inst, ACC + ["clamp_force"])
        return read, step, after, inst.errors()
    (rs, values), step, (as_, after), errors = isolated(scenario)
    assert rs == ERROR or all(map(math.isfinite, values)), values
    assert step == ERROR
    assert as_ == ERROR or all(map(math.isfinite, after)), after
    assert "not all finite" in errors or "non-finite" in errors


# --------------------------------------------------------------------------- 3, 4. huge steps

def test_one_dostep_has_a_bounded_work_and_a_longer_step_is_refused_changing_nothing(fmu):
    """docs/limits.md: at most 10^6 substeps of max_step per doStep (100 s at max_step = 1e-4 s);
    a step of 1000 s or 1e308 s is refused at once (no double to integer conversion of it), and
    the instance steps on as if it had not been called."""
    def scenario():
        inst = _instance(fmu)
        assert inst.start(0.0, START) == OK
        out = {}
        for h in (1e308, 1000.0, 1e6):
            t = time.perf_counter()
            out[h] = (_step(inst, 0.0, h), time.perf_counter() - t)
        out["errors"] = inst.errors()
        out["then"] = _run(inst, 20, 0.0)
        clean = _instance(fmu)
        clean.start(0.0, START)
        out["clean"] = _run(clean, 20, 0.0)
        t = time.perf_counter()
        out["at the bound"] = _step(clean, 20 * H, 100.0)  # exactly 10^6 substeps: allowed
        out["bound time"] = time.perf_counter() - t
        return out
    out = isolated(scenario, timeout=60)
    for h in (1e308, 1000.0, 1e6):
        status, seconds = out[h]
        assert status == ERROR and seconds < 0.05, (h, status, seconds)
    assert "split it into shorter steps" in out["errors"] and "1000000 substeps" in out["errors"]
    assert out["then"] == out["clean"]
    assert out["at the bound"] == OK and out["bound time"] < 30


# --------------------------------------------------------------------------- 5. FMI 3.0

def test_fmi3_refuses_null_arrays_as_the_fmi2_layer_does(fmu2, fmu3):
    import ctypes

    def scenario(fmu):
        inst = _instance(fmu)
        vr = (ctypes.c_uint * 1)(fmu["vr"]["a_y1"])
        v = (ctypes.c_double * 1)(1.0)
        iv = (ctypes.c_int * 1)(0)
        one = ctypes.c_size_t(1)
        if fmu["version"] == 3:
            calls = [("fmi3GetFloat64", None, one, v, one), ("fmi3SetFloat64", None, one, v, one),
                     ("fmi3GetFloat64", vr, one, None, one), ("fmi3GetInt32", None, one, iv, one),
                     ("fmi3GetBoolean", None, one, iv, one), ("fmi3SetBoolean", None, one, iv, one)]
        else:
            calls = [("fmi2GetReal", None, one, v), ("fmi2GetReal", vr, one, None),
                     ("fmi2SetReal", vr, one, None), ("fmi2GetInteger", vr, one, None),
                     ("fmi2GetString", None, one, None)]
        return [inst.call(name, *args) for name, *args in calls], inst.errors()
    for fmu in (fmu3, fmu2):
        statuses, errors = isolated(scenario, fmu)
        assert statuses == [ERROR] * len(statuses), (fmu["version"], statuses)
        assert "no value references" in errors


def test_fmi3_time_starts_at_the_start_time_of_initialization(fmu3):
    def scenario():
        inst = Fmi3(fmu3)
        assert inst.start(5.0, START) == OK
        before = inst.get_float64(["time"])
        status, last = inst.step(5.0, 0.1)
        return before, status, last, inst.get_float64(["time"]), inst.step(0.2, 0.1), inst.errors()
    before, status, last, (ts, t), (wrong, kept), errors = isolated(scenario)
    assert before == (OK, [5.0])
    assert status == OK and last == pytest.approx(5.1, abs=1e-12)
    assert ts == OK and t[0] == pytest.approx(5.1, abs=1e-12)
    assert wrong == ERROR and "is not the FMU's time" in errors
    assert kept == pytest.approx(5.1, abs=1e-12)  # a refused step's lastSuccessfulTime: the FMU's


# --------------------------------------------------------------------------- 6. the state machine

def test_a_communication_point_that_is_not_the_fmus_time_is_refused_changing_nothing(fmu):
    def scenario():
        inst = _instance(fmu)
        assert inst.start(2.0, START) == OK
        out = [_step(inst, 123.0, H), _step(inst, 0.0, H), _step(inst, 2.0 + 1e-6, H)]
        rows = _run(inst, 30, 2.0)
        clean = _instance(fmu)
        clean.start(2.0, START)
        return out, rows == _run(clean, 30, 2.0), inst.errors()
    refused, same, errors = isolated(scenario)
    assert refused == [ERROR] * 3 and same
    assert "currentCommunicationPoint 123.0 s is not the FMU's time 2.0 s" in errors


def test_an_instance_for_another_builds_guid_is_refused(fmu2):
    """fmi2Instantiate with the GUID of another build (another modelDescription) gives no
    instance: its variables may not be this build's."""
    def scenario():
        token = fmu2["token"]
        other = token[0] + ("1" if token[1] == "0" else "0") + token[2:]
        try:
            Fmi2({**fmu2, "token": other})
        except AssertionError:  # Fmi2 asserts that an instance was made
            return "refused"
        return "instantiated"
    assert isolated(scenario) == "refused"
    assert isolated(lambda: _instance(fmu2).start(0.0, START)) == OK


def test_after_a_failed_step_only_reads_reset_and_fmu_states_are_allowed(fmu):
    """A line pressure of 1e308 Pa (finite, accepted) makes the state overflow in the first step:
    an error of the model. Then doStep and set are refused, even with the pressure put back
    (they were OK before); reset, or an FMU state saved before, brings the instance back."""
    def scenario():
        inst = _instance(fmu)
        assert inst.start(0.0, START) == OK
        saved = inst.get_state()[1]
        assert _set(inst, {"brake_pressure": 1e308}) == OK
        failed = _step(inst, 0.0, H)
        after = [_set(inst, {"brake_pressure": START["brake_pressure"]}), _step(inst, 0.0, H)]
        read = _get(inst, ACC)[0]
        errors = inst.errors()
        restored = [inst.set_state(saved)] + [r[0] for r in _run(inst, 5, 0.0)]
        reset = inst.call("fmi2Reset" if fmu["version"] == 2 else "fmi3Reset")
        again = inst.start(0.0, START)
        return failed, after, read, errors, restored, reset, again, _run(inst, 5, 0.0)
    failed, after, read, errors, restored, reset, again, rows = isolated(scenario)
    assert failed == ERROR and "non-finite" in errors
    assert after == [ERROR, ERROR], after
    assert "error state" in errors
    assert read == OK  # reading is allowed (the values before the failed step)
    assert restored == [OK] * 6
    assert reset == OK and again == OK and all(r[0] == OK for r in rows)


# --------------------------------------------------------------------------- fuzzing (section 6)

FUZZ_SECONDS = 5.0  # per build (the vehicle's builds: tests/test_native_vehicle_hostile.py)


def _fuzz_driver(fmu) -> Path:
    """tests/native_fuzz.c compiled with the FMU's sources/ under ASan and UBSan (skip where the
    compiler has no sanitizers); compiled once per build."""
    try:
        return fuzz_driver(fmu, Path(fmu["folder"]))
    except NoSanitizers as exc:
        pytest.skip(f"the C compiler has no AddressSanitizer/UBSan: {exc}")


def test_no_unchecked_double_becomes_an_integer_in_the_models_stepping(fmu2):
    """dbk_expm at matrices with inf, NaN, 1e308 and DBL_MAX entries and dbk_plan / dbk_advance at
    steps of 1e308, DBL_MAX, inf, NaN and 1e12 s (with max_step 1e-7 s), called directly in the
    sources/ compiled with UBSan (-fsanitize=float-cast-overflow): they return, refusing or with
    NaN, and convert no double that does not fit to an integer (before: inf to int in dbk_expm
    and to long in dbk_plan)."""
    exe = _fuzz_driver(fmu2)
    proc = subprocess.run([str(exe), "--conversions"], capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0 and "runtime error" not in proc.stderr, proc.stderr[-3000:]
    assert "advance(inf) = -2" in proc.stdout and "advance(1e+308) = -2" in proc.stdout


def test_random_call_sequences_from_a_fixed_seed_find_no_crash_no_ub_no_ok_with_non_finite(fmu):
    """Random type-correct FMI call sequences (seed 24, FUZZ_SECONDS per build) on the twin compiled
    from its shipped sources/ with ASan and UBSan: no sanitizer report, no hang, no OK with a
    non-finite output (each is a failure with the sequence's C calls to reproduce it)."""
    counts, failure = fuzz(_fuzz_driver(fmu), 24, FUZZ_SECONDS)
    if failure:
        pytest.fail(failure)
    assert counts["sequences"] > 100, counts  # it did run
    assert counts["ok"] > 1000, counts  # and many calls were accepted (not only refusals)
