"""The native quarter vehicle against a hostile or buggy host (issue 24, sections 3 and 6), FMI
2.0 and 3.0: its FMI layers are the brake twin's, written once for every native model
(fmu_src/native/nat_fmi2.c, nat_fmi3.c over nat_fmi.h), so it has the brake's guards in both.
The shipped library is called through ctypes (tests/hostile.py), every scenario in a forked
child so that a crash or a hang is a failure with its signal, not the end of the session.

* NULL arrays are refused (get, deserialize);
* the FMI state machine: no doStep before the end of initialization mode or after terminate,
  no exit of initialization mode without its enter; a communication point must be finite and
  the FMU's time, and the step's end time finite; FMI 3.0's time starts at the start time;
* parameters are fixed: refused after initialization (the value the model uses is the one read);
* a step whose outputs would not be finite is an error (the instance then in the error state);
* a deserialized FMU state is checked field by field and refused with the reason;
* random call sequences (tests/native_fuzz.c over the vehicle's own variable table, under ASan
  and UBSan) find no crash, hang, sanitizer report or OK with a non-finite output.

DBK_HOSTILE_VEHICLE_FMU / DBK_HOSTILE_VEHICLE_FMU3: test a vehicle built elsewhere (an older
one, to see these tests fail on it) instead of building one.
"""
from __future__ import annotations

import ctypes
import json
import math
import os
import struct
import subprocess
from pathlib import Path

import pytest

from harness.building import native_build, native_vehicle
from hostile import ERROR, OK, Fmi2, NoSanitizers, extract, fuzz, fuzz_driver, isolated
from hostile import get as _get, instance as _inst, put as _set, step as _step

REASON = native_build.unavailable_reason()
pytestmark = pytest.mark.skipif(REASON is not None, reason=f"native vehicle not buildable: {REASON}")

OUTPUTS = ["disc_speed", "brake_pressure", "vehicle_speed", "distance", "deceleration", "tyre_force",
           "adhesion_utilization"]
H = 1e-3  # s


def _build(tmp_path_factory, version: int) -> dict:
    folder = tmp_path_factory.mktemp(f"vehicle_hostile{version}")
    given = os.environ.get("DBK_HOSTILE_VEHICLE_FMU" + ("3" if version == 3 else ""))
    path = Path(given) if given else native_vehicle.build_native_vehicle(folder / f"QuarterVehicle{version}.fmu",
                                                                         fmi_version=version)
    fmu = extract(path, folder / "x")
    fmu["folder"] = str(folder)
    return fmu


@pytest.fixture(scope="module")
def vehicle2(tmp_path_factory) -> dict:
    return _build(tmp_path_factory, 2)


@pytest.fixture(scope="module")
def vehicle3(tmp_path_factory) -> dict:
    return _build(tmp_path_factory, 3)


@pytest.fixture(params=[2, 3], ids=["fmi2", "fmi3"])
def vehicle(request) -> dict:
    return request.getfixturevalue(f"vehicle{request.param}")


# --------------------------------------------------------------------------- either API

def _api(fmu) -> str:
    return f"fmi{fmu['version']}"


def _enter(inst, t0=0.0):
    if isinstance(inst, Fmi2):
        inst.setup(t0)
        return inst.call("fmi2EnterInitializationMode")
    return inst.call("fmi3EnterInitializationMode", 0, 0.0, t0, 0, 0.0)


def _exit(inst):
    return inst.call("fmi2ExitInitializationMode" if isinstance(inst, Fmi2) else "fmi3ExitInitializationMode")


_OFFSETS_C = r"""
#include <stddef.h>
#include "%(api)s"
#define O(f) printf("\"%%s\": %%zu,\n", #f, sizeof QV_GUID + offsetof(qv_saved, f))
int main(void) {
    printf("{\n");
    O(core.phase); O(core.started); O(core.dirty); O(core.t); O(core.reals); O(core.ints);
    O(core.model.mass); O(core.model.omega); O(core.model.pressure); O(core.model.stopped);
    printf("\"size\": %%zu\n}\n", (size_t)QV_SERIALIZED_SIZE);
    return 0;
}
"""


@pytest.fixture
def layout(vehicle) -> dict:
    """Byte offsets of the FMU state's fields, from a program compiled from the FMU's sources/
    (once per build)."""
    if "layout" in vehicle:
        return vehicle["layout"]
    folder = Path(vehicle["folder"])
    (folder / "offsets.c").write_text(_OFFSETS_C % {"api": f"fmi{vehicle['version']}_cs.c"})
    exe = folder / "offsets"
    subprocess.run([native_build.compiler(), "-std=c99", "-I", vehicle["sources"], "-I",
                    str(native_build.fmi_headers()), str(folder / "offsets.c"), "-o", str(exe), "-lm"],
                   check=True)
    vehicle["layout"] = json.loads(subprocess.run([str(exe)], capture_output=True, text=True,
                                                  check=True).stdout)
    return vehicle["layout"]


def _started(fmu, reals=None):
    inst = _inst(fmu)
    assert inst.start(0.0, reals) == OK, inst.errors()
    return inst


def _run(inst, n, torque=40.0, t0=0.0):
    rows = []
    for k in range(n):
        assert _set(inst, {"brake_torque": torque}) == OK
        assert _step(inst, t0 + k * H, H) == OK, inst.errors()
        rows.append(_get(inst, OUTPUTS)[1])
    return rows


# --------------------------------------------------------------------------- NULL arrays

def _null_get(fmu):
    inst = _started(fmu)
    out = (ctypes.c_double * 1)()
    one = ctypes.c_size_t(1)
    counts = (one,) if fmu["version"] == 3 else ()
    get = _api(fmu) + ("GetReal" if fmu["version"] == 2 else "GetFloat64")
    s = inst.call(get, None, one, out, *counts)
    s_values = inst.call(get, inst._vrs(["distance"]), one, None, *counts)
    return s, s_values, inst.errors(), _get(inst, ["distance"])[0]


def test_get_real_with_null_arrays_is_refused(vehicle):
    s, s_values, errors, after = isolated(_null_get, vehicle)
    assert s == ERROR and s_values == ERROR
    assert "no value references" in errors and "no values array" in errors
    assert after == OK  # the instance stays usable


def _null_deserialize(fmu):
    inst = _started(fmu)
    st = ctypes.c_void_p()
    name = "fmi2DeSerializeFMUstate" if fmu["version"] == 2 else "fmi3DeserializeFMUState"
    s = inst.call(name, None, ctypes.c_size_t(5000), ctypes.byref(st))
    s_place = inst.call(name, ctypes.create_string_buffer(8), ctypes.c_size_t(8), None)
    return s, s_place, st.value, inst.errors()


def test_deserialize_with_null_bytes_is_refused(vehicle):
    s, s_place, state, errors = isolated(_null_deserialize, vehicle)
    assert s == ERROR and s_place == ERROR and state is None
    assert "not a state of this FMU build" in errors and "no place for the state" in errors


# --------------------------------------------------------------------------- the state machine

def _step_in(fmu, where):
    inst = _inst(fmu)
    if where in ("initialization mode", "terminated", "nan time"):
        _enter(inst, 0.0)
    if where in ("terminated", "nan time"):
        assert _exit(inst) == OK
    if where == "terminated":
        assert inst.call(_api(fmu) + "Terminate") == OK
    t = math.nan if where == "nan time" else 0.0
    s = _step(inst, t, H)
    return s, inst.errors(), _get(inst, ["distance"])


@pytest.mark.parametrize("where", ["instantiated", "initialization mode", "terminated", "nan time"])
def test_do_step_is_refused_outside_step_mode_and_at_a_nan_time(vehicle, where):
    s, errors, (s_get, distance) = isolated(_step_in, vehicle, where)
    assert s == ERROR
    assert ("communication point must be finite" if where == "nan time" else
            f"{_api(vehicle)}DoStep called in {where}") in errors
    assert s_get == OK and distance == [0.0]  # nothing moved


def _exit_without_enter(fmu):
    inst = _inst(fmu)
    if fmu["version"] == 2:
        inst.setup(0.0)
    s = _exit(inst)
    s_step = _step(inst, 0.0, H)
    return s, s_step, inst.errors()


def test_exit_of_initialization_mode_needs_its_enter(vehicle):
    s, s_step, errors = isolated(_exit_without_enter, vehicle)
    assert s == ERROR and s_step == ERROR
    assert f"{_api(vehicle)}ExitInitializationMode called in instantiated" in errors


def _wrong_time(fmu):
    inst = _started(fmu)
    _run(inst, 3)
    s = _step(inst, 123.0, H)
    return s, inst.errors(), _step(inst, 3 * H, H)


def test_a_communication_point_that_is_not_the_fmus_time_is_refused(vehicle):
    s, errors, s_right = isolated(_wrong_time, vehicle)
    assert s == ERROR and "is not the FMU's time" in errors
    assert s_right == OK


# --------------------------------------------------------------------------- fixed parameters

def _mass_after_init(fmu):
    inst = _started(fmu)
    s = _set(inst, {"mass": 3000.0})
    mass = _get(inst, ["mass"])[1][0]
    rows = _run(inst, 20)
    clean = _run(_started(fmu), 20)
    return s, inst.errors(), mass, rows, clean


def test_a_parameter_set_after_initialization_is_refused_and_the_model_keeps_its_value(vehicle):
    s, errors, mass, rows, clean = isolated(_mass_after_init, vehicle)
    assert s == ERROR
    assert f"mass is a fixed parameter: it can be set only before {_api(vehicle)}ExitInitializationMode" in errors
    assert mass == 30.0  # the value the model brakes with, as read
    assert rows == clean  # the 30 kg motion, bit for bit (3000 kg would decelerate 70x less)


# --------------------------------------------------------------------------- non-finite results

def _huge_torque(fmu, reals=None):
    inst = _started(fmu, reals)
    before = _run(inst, 5)
    s_set = _set(inst, {"brake_torque": -1e308})
    s = _step(inst, 5 * H, H)
    s_get, after = _get(inst, OUTPUTS)
    s_again = _step(inst, 5 * H, H)
    s_set_again = _set(inst, {"brake_torque": 0.0})
    inst.call(_api(fmu) + "Reset")
    return s_set, s, inst.errors(), before[-1], s_get, after, s_again, s_set_again, inst.start()


@pytest.mark.parametrize("reals", [None, {"mu_road": 0.0}], ids=["road", "no adhesion"])
def test_a_step_to_a_non_finite_tyre_force_is_an_error_and_the_error_state_holds(vehicle, reals):
    """Also on a road without adhesion (mu_road = 0), where adhesion_utilization is inf by
    definition and only the tyre force itself shows the overflow (issue 24 s.5)."""
    s_set, s, errors, last, s_get, after, s_again, s_set_again, s_restart = isolated(_huge_torque, vehicle,
                                                                                     reals)
    assert s_set == OK  # a finite input
    assert s == ERROR and "not all finite" in errors
    finite = [x for n, x in zip(OUTPUTS, after) if reals is None or n != "adhesion_utilization"]
    assert s_get == OK and all(map(math.isfinite, finite)) and after == last  # the values before
    assert s_again == ERROR and s_set_again == ERROR  # the error state: reset or an FMU state first
    assert f"{_api(vehicle)}DoStep called in the error state" in errors
    assert s_restart == OK  # usable after Reset


def _heavy(fmu):
    inst = _inst(fmu)
    _enter(inst, 0.0)
    _set(inst, {"mass": 1e308, "rolling_radius": 10.0})
    return _exit(inst), inst.errors()


def test_parameters_without_a_finite_motion_are_refused_at_set_up(vehicle):
    s, errors = isolated(_heavy, vehicle)
    assert s == ERROR and "wheel_inertia + mass * rolling_radius^2 is not finite" in errors


# --------------------------------------------------------------------------- the FMU state

def _state_roundtrip(fmu, edits):
    inst = _started(fmu)
    _run(inst, 50)
    s, st = inst.get_state()
    blob = bytearray(inst.serialize(st))
    for offset, fmt, value in edits:
        struct.pack_into(fmt, blob, offset, value)
    first = _run(inst, 50, t0=50 * H)
    s_de, st2 = inst.deserialize(bytes(blob))
    if s_de != OK:
        return s_de, inst.errors(), None, None
    assert inst.set_state(st2) == OK
    return s_de, inst.errors(), first, _run(inst, 50, t0=50 * H)


def test_a_serialized_state_restores_the_run_bit_for_bit(vehicle):
    s, errors, first, again = isolated(_state_roundtrip, vehicle, [])
    assert s == OK, errors
    assert again == first


REFUSED = {
    "phase 9": ("core.phase", 0, "i", 9),
    "started 2": ("core.started", 0, "i", 2),
    "time nan": ("core.t", 0, "d", math.nan),
    "mass negative": ("core.model.mass", 0, "d", -1.0),
    "mass in the model not the store's": ("core.model.mass", 0, "d", 3000.0),
    "omega inf": ("core.model.omega", 0, "d", math.inf),
    "pressure nan": ("core.model.pressure", 0, "d", math.nan),
    "stopped 5": ("core.model.stopped", 0, "i", 5),
    "a stored value nan": ("core.reals", 0, "d", math.nan),
}


@pytest.mark.parametrize("case", sorted(REFUSED))
def test_a_deserialized_state_with_a_bad_field_is_refused(vehicle, layout, case):
    field, index, fmt, value = REFUSED[case]
    offset = layout[field] + index * struct.calcsize(fmt)
    s, errors, _, _ = isolated(_state_roundtrip, vehicle, [(offset, fmt, value)])
    assert s == ERROR and "the state is refused" in errors, (case, errors)


def _set_in_memory(fmu, edits):
    """A state got, changed in the host's memory, set again: the status and the reason."""
    inst = _started(fmu)
    _run(inst, 50)
    s, st = inst.get_state()
    blob = inst.serialize(st)
    guid = blob.index(b"\0") + 1
    buf = (ctypes.c_char * (len(blob) - guid)).from_address(st.value)
    for offset, fmt, value in edits:
        struct.pack_into(fmt, buf, offset - guid, value)
    return inst.set_state(st), inst.errors()


@pytest.mark.parametrize("case", sorted(REFUSED))
def test_a_state_changed_in_memory_is_refused_as_a_changed_file_is(vehicle, layout, case):
    """fmi2SetFMUstate / fmi3SetFMUState check every field (a phase of 100000 used to read a
    table of names out of its bounds)."""
    field, index, fmt, value = REFUSED[case]
    s, errors = isolated(_set_in_memory, vehicle, [(layout[field] + index * struct.calcsize(fmt), fmt,
                                                    value)])
    assert s == ERROR and "SetFMU" in errors and "the state is refused" in errors, (case, errors)


@pytest.mark.parametrize("value", [math.nan, -math.inf], ids=["nan", "-inf"])
def test_a_states_adhesion_utilization_may_be_inf_on_a_road_without_adhesion_only(vehicle, layout,
                                                                                  value):
    offset = layout["core.reals"] + 8 * vehicle["vr"]["adhesion_utilization"]
    s, errors, _, _ = isolated(_state_roundtrip, vehicle, [(offset, "d", value)])
    assert s == ERROR and "adhesion_utilization" in errors, errors


def _stored_output(fmu, layout):
    inst = _started(fmu)
    _run(inst, 50)
    want = _get(inst, ["distance"])
    s, st = inst.get_state()
    blob = bytearray(inst.serialize(st))
    struct.pack_into("d", blob, layout["core.reals"] + 8 * fmu["vr"]["distance"], 1e300)
    struct.pack_into("i", blob, layout["core.dirty"], 0)
    s_de, st2 = inst.deserialize(bytes(blob))
    return s_de, inst.set_state(st2), _get(inst, ["distance"]), want


def test_a_states_stored_outputs_are_computed_again_not_trusted(vehicle, layout):
    s_de, s_set, got, want = isolated(_stored_output, vehicle, layout)
    assert (s_de, s_set) == (OK, OK) and got == want  # never the 1e300 of the state


# --------------------------------------------------------------------------- time (FMI 3.0 too)

def _huge_end(fmu):
    inst = _started(fmu)
    s = _step(inst, 0.0, 1.7e308)
    late = _inst(fmu)
    assert late.start(1e308) == OK
    s_end = _step(late, 1e308, 1e308)
    return s, s_end, inst.errors() + late.errors(), _step(late, 1e308, H)


def test_a_step_whose_end_time_is_not_finite_is_refused(vehicle):
    s, s_end, errors, s_then = isolated(_huge_end, vehicle)
    assert s == OK  # 1.7e308 s from 0 ends at a finite time: the vehicle stops, nothing overflows
    assert s_end == ERROR and "ends at a time that is not finite" in errors
    assert s_then == OK  # refused, changing nothing: the FMU is still at 1e308 s


def _time3(fmu):
    inst = _inst(fmu)
    assert inst.start(5.0) == OK
    before = inst.get_float64(["time"])
    status, last = inst.step(5.0, 0.1)
    after = inst.get_float64(["time"])
    refused, kept = inst.step(0.2, 0.1)
    s_set = inst.set_float64({"time": 1.0})
    others = [inst.call("fmi3GetFloat32", None, ctypes.c_size_t(0), None, ctypes.c_size_t(0)),
              inst.call("fmi3EnterEventMode")]
    return before, status, last, after, refused, kept, s_set, others, inst.errors()


def test_fmi3_time_starts_at_the_start_time_and_cannot_be_set(vehicle3):
    before, status, last, after, refused, kept, s_set, others, errors = isolated(_time3, vehicle3)
    assert before == (OK, [5.0])
    assert status == OK and last == pytest.approx(5.1, abs=1e-12)
    assert after[0] == OK and after[1][0] == pytest.approx(5.1, abs=1e-12)
    assert refused == ERROR and kept == last and "is not the FMU's time" in errors
    assert s_set == ERROR and "time is the independent variable" in errors
    assert others == [ERROR, ERROR] and "fmi3EnterEventMode is not supported" in errors


def _no_model_exchange3(fmu):
    inst = _inst(fmu)
    f = inst.lib.fmi3InstantiateModelExchange
    f.restype = ctypes.c_void_p
    f.argtypes = [ctypes.c_char_p, ctypes.c_char_p, ctypes.c_char_p, ctypes.c_int, ctypes.c_int,
                  ctypes.c_void_p, type(inst._logger)]
    me = f(b"me", fmu["token"].encode(), b"", 0, 0, None, inst._logger)
    n = ctypes.c_size_t(99)
    counts = [inst.call("fmi3GetNumberOfContinuousStates", ctypes.byref(n)),
              inst.call("fmi3GetNumberOfEventIndicators", ctypes.byref(n))]
    return me, counts, n.value, inst.errors()


def test_fmi3_vehicle_claims_and_gives_no_model_exchange(vehicle3):
    """The quarter vehicle's FMI 3.0 build shares nat_fmi3.c with the brake's, which has ME now:
    the vehicle's description has no <ModelExchange> and its library refuses every ME call."""
    from fmpy import read_model_description

    md = read_model_description(str(Path(vehicle3["folder"]) / "x"))
    assert md.modelExchange is None and md.coSimulation is not None
    me, counts, n, errors = isolated(_no_model_exchange3, vehicle3)
    assert me is None and "this FMU supports Co-Simulation only" in errors
    assert counts == [ERROR, ERROR] and n == 99 and "fmi3GetNumberOfContinuousStates is not supported" in errors


# --------------------------------------------------------------------------- fuzzing (section 6)

FUZZ_SECONDS = 3.0  # per build (the brake's: tests/test_native_hostile.py)


def test_random_call_sequences_find_no_crash_no_ub_no_ok_with_non_finite(vehicle):
    """tests/native_fuzz.c over the vehicle's own variable table (seed 24, FUZZ_SECONDS per build),
    compiled with the FMU's shipped sources/ under ASan and UBSan: no sanitizer report, no hang,
    no OK with a non-finite output (but the adhesion utilization on a road without adhesion,
    +inf as in quarter_vehicle.py); a failure prints the C calls that reproduce it."""
    try:
        exe = fuzz_driver(vehicle, Path(vehicle["folder"]))
    except NoSanitizers as exc:
        pytest.skip(f"the C compiler has no AddressSanitizer/UBSan: {exc}")
    counts, failure = fuzz(exe, 24, FUZZ_SECONDS)
    if failure:
        pytest.fail(failure)
    assert counts["sequences"] > 100 and counts["ok"] > 1000, counts
