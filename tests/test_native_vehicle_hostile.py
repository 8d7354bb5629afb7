"""The native quarter vehicle against a hostile or buggy host (issue 24, section 3): its FMI
layer is the brake twin's shared plumbing (fmu_src/native/nat_fmi.h), so it has the brake's
guards. The shipped library is called through ctypes (tests/hostile.py), every scenario in a
forked child so that a crash or a hang is a failure with its signal, not the end of the session.

* NULL arrays are refused (fmi2GetReal, fmi2DeSerializeFMUstate);
* the FMI 2.0 state machine: no doStep before the end of initialization mode or after
  fmi2Terminate, no exit of initialization mode without its enter; a communication point must
  be finite and the FMU's time;
* parameters are fixed: refused after initialization (the value the model uses is the one read);
* a step whose outputs would not be finite is an error (the instance then in the error state);
* a deserialized FMU state is checked field by field and refused with the reason.

DBK_HOSTILE_VEHICLE_FMU: test a vehicle built elsewhere (an older one, to see these tests fail
on it) instead of building one.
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
from hostile import ERROR, OK, Fmi2, extract, isolated

REASON = native_build.unavailable_reason()
pytestmark = pytest.mark.skipif(REASON is not None, reason=f"native vehicle not buildable: {REASON}")

OUTPUTS = ["disc_speed", "brake_pressure", "vehicle_speed", "distance", "deceleration", "tyre_force",
           "adhesion_utilization"]
H = 1e-3  # s


@pytest.fixture(scope="module")
def vehicle(tmp_path_factory) -> dict:
    folder = tmp_path_factory.mktemp("vehicle_hostile")
    given = os.environ.get("DBK_HOSTILE_VEHICLE_FMU")
    path = Path(given) if given else native_vehicle.build_native_vehicle(folder / "QuarterVehicle-native.fmu")
    fmu = extract(path, folder / "x")
    fmu["folder"] = str(folder)
    return fmu


_OFFSETS_C = r"""
#include <stddef.h>
#include "fmi2_cs.c"
#define O(f) printf("\"%s\": %zu,\n", #f, sizeof QV_GUID + offsetof(qv_saved, f))
int main(void) {
    printf("{\n");
    O(core.phase); O(core.started); O(core.t); O(core.reals); O(core.ints);
    O(core.model.mass); O(core.model.omega); O(core.model.pressure); O(core.model.stopped);
    printf("\"size\": %zu\n}\n", (size_t)QV_SERIALIZED_SIZE);
    return 0;
}
"""


@pytest.fixture(scope="module")
def layout(vehicle) -> dict:
    """Byte offsets of the FMU state's fields, from a program compiled from the FMU's sources/."""
    folder = Path(vehicle["folder"])
    (folder / "offsets.c").write_text(_OFFSETS_C)
    exe = folder / "offsets"
    subprocess.run([native_build.compiler(), "-std=c99", "-I", vehicle["sources"], "-I",
                    str(native_build.fmi_headers()), str(folder / "offsets.c"), "-o", str(exe), "-lm"],
                   check=True)
    return json.loads(subprocess.run([str(exe)], capture_output=True, text=True, check=True).stdout)


def _started(fmu, reals=None):
    inst = Fmi2(fmu)
    assert inst.start(0.0, reals) == OK, inst.errors()
    return inst


def _run(inst, n, torque=40.0, t0=0.0):
    rows = []
    for k in range(n):
        assert inst.set_real({"brake_torque": torque}) == OK
        assert inst.step(t0 + k * H, H) == OK, inst.errors()
        rows.append(inst.get_real(OUTPUTS)[1])
    return rows


# --------------------------------------------------------------------------- NULL arrays

def _null_get(fmu):
    inst = _started(fmu)
    out = (ctypes.c_double * 1)()
    s = inst.call("fmi2GetReal", None, ctypes.c_size_t(1), out)
    s_values = inst.call("fmi2GetReal", inst._vrs(["distance"]), ctypes.c_size_t(1), None)
    return s, s_values, inst.errors(), inst.get_real(["distance"])[0]


def test_get_real_with_null_arrays_is_refused(vehicle):
    s, s_values, errors, after = isolated(_null_get, vehicle)
    assert s == ERROR and s_values == ERROR
    assert "no value references" in errors and "no values array" in errors
    assert after == OK  # the instance stays usable


def _null_deserialize(fmu):
    inst = _started(fmu)
    st = ctypes.c_void_p()
    s = inst.call("fmi2DeSerializeFMUstate", None, ctypes.c_size_t(5000), ctypes.byref(st))
    s_place = inst.call("fmi2DeSerializeFMUstate", ctypes.create_string_buffer(8), ctypes.c_size_t(8), None)
    return s, s_place, st.value, inst.errors()


def test_deserialize_with_null_bytes_is_refused(vehicle):
    s, s_place, state, errors = isolated(_null_deserialize, vehicle)
    assert s == ERROR and s_place == ERROR and state is None
    assert "not a state of this FMU build" in errors and "no place for the state" in errors


# --------------------------------------------------------------------------- the state machine

def _step_in(fmu, where):
    inst = Fmi2(fmu)
    if where in ("initialization mode", "terminated", "nan time"):
        inst.setup(0.0)
        inst.call("fmi2EnterInitializationMode")
    if where in ("terminated", "nan time"):
        assert inst.call("fmi2ExitInitializationMode") == OK
    if where == "terminated":
        assert inst.call("fmi2Terminate") == OK
    t = math.nan if where == "nan time" else 0.0
    s = inst.step(t, H)
    return s, inst.errors(), inst.get_real(["distance"])


@pytest.mark.parametrize("where", ["instantiated", "initialization mode", "terminated", "nan time"])
def test_do_step_is_refused_outside_step_mode_and_at_a_nan_time(vehicle, where):
    s, errors, (s_get, distance) = isolated(_step_in, vehicle, where)
    assert s == ERROR
    assert ("communication point must be finite" if where == "nan time" else
            f"fmi2DoStep called in {where}") in errors
    assert s_get == OK and distance == [0.0]  # nothing moved


def _exit_without_enter(fmu):
    inst = Fmi2(fmu)
    inst.setup(0.0)
    s = inst.call("fmi2ExitInitializationMode")
    s_step = inst.step(0.0, H)
    return s, s_step, inst.errors()


def test_exit_of_initialization_mode_needs_its_enter(vehicle):
    s, s_step, errors = isolated(_exit_without_enter, vehicle)
    assert s == ERROR and s_step == ERROR
    assert "fmi2ExitInitializationMode called in instantiated" in errors


def _wrong_time(fmu):
    inst = _started(fmu)
    _run(inst, 3)
    s = inst.step(123.0, H)
    return s, inst.errors(), inst.step(3 * H, H)


def test_a_communication_point_that_is_not_the_fmus_time_is_refused(vehicle):
    s, errors, s_right = isolated(_wrong_time, vehicle)
    assert s == ERROR and "is not the FMU's time" in errors
    assert s_right == OK


# --------------------------------------------------------------------------- fixed parameters

def _mass_after_init(fmu):
    inst = _started(fmu)
    s = inst.set_real({"mass": 3000.0})
    mass = inst.get_real(["mass"])[1][0]
    rows = _run(inst, 20)
    clean = _run(_started(fmu), 20)
    return s, inst.errors(), mass, rows, clean


def test_a_parameter_set_after_initialization_is_refused_and_the_model_keeps_its_value(vehicle):
    s, errors, mass, rows, clean = isolated(_mass_after_init, vehicle)
    assert s == ERROR
    assert "mass is a fixed parameter: it can be set only before fmi2ExitInitializationMode" in errors
    assert mass == 30.0  # the value the model brakes with, as read
    assert rows == clean  # the 30 kg motion, bit for bit (3000 kg would decelerate 70x less)


# --------------------------------------------------------------------------- non-finite results

def _huge_torque(fmu, reals=None):
    inst = _started(fmu, reals)
    before = _run(inst, 5)
    s_set = inst.set_real({"brake_torque": -1e308})
    s = inst.step(5 * H, H)
    s_get, after = inst.get_real(OUTPUTS)
    s_again = inst.step(5 * H, H)
    s_set_again = inst.set_real({"brake_torque": 0.0})
    inst.call("fmi2Reset")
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
    assert "fmi2DoStep called in the error state" in errors
    assert s_restart == OK  # usable after fmi2Reset


def _heavy(fmu):
    inst = Fmi2(fmu)
    inst.setup(0.0)
    inst.call("fmi2EnterInitializationMode")
    inst.set_real({"mass": 1e308, "rolling_radius": 10.0})
    return inst.call("fmi2ExitInitializationMode"), inst.errors()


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
