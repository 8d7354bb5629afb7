"""Validation of FMU results against reference traces (harness/validation/validate.py) and the
time-domain confirmation of the stability map (harness/analysis/time_domain.py).

The fast tier of the `outside` mutation suite (benchmarks/mutation_score.py --suite outside):
no FMU is built or run. The judging functions get synthetic signals (sines of whole periods,
exponentially growing/decaying sines of known rate, a reference and a perturbed copy) whose
metrics follow by hand; the FMU runs are replaced by stub runners returning synthetic arrays
(the modules take the runner as a parameter; FMURunner and engine.map_chunks are replaced
only where a function builds them itself).
"""
from __future__ import annotations

import io
import json
import math
import re
import xml.etree.ElementTree as ET
import zipfile
from pathlib import Path

import fmpy.util  # noqa: F401  (imported here, at collection: the first judge_case call
import numpy as np  # would otherwise pay fmpy's and scipy's import time inside a test)
import pytest
import rich.console  # noqa: F401
import scipy.interpolate  # noqa: F401
import scipy.ndimage  # noqa: F401

from discbrake7dof.physics import DEFAULT, RPM
from harness import paths
from harness.analysis import time_domain as TD
from harness.analysis import verdict as V
from harness.analysis.boundary import StabilityGrid
from harness.errors import UsageError
from harness.simulation import engine
from harness.simulation import fmu as fmu_module
from harness.validation import validate
from harness.validation.reference_set import LoadedCase

F_HZ = 80.0  # 80 Hz: whole periods in every 0.05/0.1/0.25/0.5 s window at 1 kHz
TOL = {"tube": {"max_outlier_fraction": 0.02}, "nrmse": {"max": 0.003},
       "rms_final": {"max_rel": 0.003}, "frequency": {"max_rel": 2e-5},
       "growth_rate": {"max_abs": 0.002}, "negligible": {"fraction_of_peak": 0.001}}


def sine(t, amp=100.0, rate=0.0, f=F_HZ):
    return amp * np.exp(rate * t) * np.sin(2 * np.pi * f * t)


def grid(stop=3.0, dt=1e-3):
    return np.arange(round(stop / dt) + 1) * dt


def make_case(kind, y_ref, t, signals=("a_y1",), name="synthetic", growth=(0.5, None)):
    ref = np.zeros(len(t), dtype=[("time", float)] + [(s, float) for s in signals])
    ref["time"] = t
    for s in signals:
        ref[s] = y_ref
    record = {"name": name, "kind": kind, "stop_time": float(t[-1]), "signals": list(signals),
              "windows": {"early": [0.0, 0.5], "final": 0.5, "growth": list(growth)}}
    return LoadedCase(folder=None, record=record, reference=ref, inputs=None)


def judge(case, t, y, tol=TOL, signal="a_y1"):
    checks = validate.judge_case(case, {"time": t, signal: y}, tol)
    return {c.metric: c for c in checks}, checks


def tol_with(**changes):
    out = json.loads(json.dumps(TOL))
    for group, value in changes.items():
        key = validate._TOLERANCE_KEYS[group]
        out[group][key] = value
    return out


# =========================================================================== tolerances

def _write_tol(tmp_path, data):
    p = tmp_path / "tol.json"
    p.write_text(json.dumps(data))
    return p


def test_the_committed_tolerances_are_read_without_the_doc_keys():
    """The table's values (the numbers its _doc text argues for) come back, '_doc' dropped."""
    tol = validate.load_tolerances()
    assert tol == TOL


def test_tolerance_keys_starting_with_underscore_are_dropped(tmp_path):
    """Comment entries ('_doc', '_x') must not reach the table; a real group must stay."""
    data = {**TOL, "_doc": ["x"], "_x": 1, "extra": {"a": 1}}
    tol = validate.load_tolerances(_write_tol(tmp_path, data))
    assert "_doc" not in tol and "_x" not in tol and tol["extra"] == {"a": 1}
    assert tol["growth_rate"]["max_abs"] == 0.002


@pytest.mark.parametrize("group", list(validate._TOLERANCE_KEYS))
def test_a_missing_tolerance_is_refused_naming_it(tmp_path, group):
    """Each of the six entries is required; the message names group.key and the file."""
    data = json.loads(json.dumps(TOL))
    del data[group]
    p = _write_tol(tmp_path, data)
    key = validate._TOLERANCE_KEYS[group]
    with pytest.raises(UsageError, match=re.escape(f"tolerance file {p}: needs {group}.{key} "
                                                   "as a number >= 0")):
        validate.load_tolerances(p)


@pytest.mark.parametrize("bad", [-1e-9, "0.1", None, float("nan"), [0.1]])
def test_a_negative_nan_or_non_number_tolerance_is_refused(tmp_path, bad):
    """A tolerance must be a number >= 0 (nan compares false and must not slip through)."""
    data = json.loads(json.dumps(TOL))
    data["growth_rate"]["max_abs"] = bad
    p = tmp_path / "tol.json"
    p.write_text(json.dumps(data))  # nan is written as NaN, which json reads back
    with pytest.raises(UsageError, match="growth_rate.max_abs"):
        validate.load_tolerances(p)


def test_a_tolerance_group_that_is_not_a_table_is_refused(tmp_path):
    """'nrmse': 0.003 (a bare number instead of {'max': ...}) is an error, not a crash."""
    data = json.loads(json.dumps(TOL))
    data["nrmse"] = 0.003
    with pytest.raises(UsageError, match="nrmse.max"):
        validate.load_tolerances(_write_tol(tmp_path, data))


def test_a_zero_tolerance_and_an_integer_one_are_accepted(tmp_path):
    """0 is a valid (strictest) tolerance and an int counts as a number."""
    data = json.loads(json.dumps(TOL))
    data["nrmse"]["max"] = 0
    data["tube"]["max_outlier_fraction"] = 1
    tol = validate.load_tolerances(_write_tol(tmp_path, data))
    assert tol["nrmse"]["max"] == 0 and tol["tube"]["max_outlier_fraction"] == 1


def test_unusable_input_is_a_usage_error():
    """Unusable input exits like a usage error (code 2), so it must be a UsageError."""
    assert issubclass(validate.UnusableInput, UsageError)


# =========================================================================== check_fmu

def _fake_fmu(path, cosim=True, names=("a_y1", "disc_speed")):
    vars_ = "".join(f'<ScalarVariable name="{n}" valueReference="{i}" causality="output" '
                    f'variability="continuous"><Real/></ScalarVariable>'
                    for i, n in enumerate(names))
    outs = "".join(f'<Unknown index="{i + 1}"/>' for i in range(len(names)))
    iface = '<CoSimulation modelIdentifier="Fake"/>' if cosim else '<ModelExchange modelIdentifier="Fake"/>'
    xml = ('<?xml version="1.0" encoding="UTF-8"?><fmiModelDescription fmiVersion="2.0" '
           f'modelName="Fake" guid="{{0}}">{iface}<ModelVariables>{vars_}</ModelVariables>'
           f'<ModelStructure><Outputs>{outs}</Outputs></ModelStructure></fmiModelDescription>')
    with zipfile.ZipFile(path, "w") as z:
        z.writestr("modelDescription.xml", xml)
    return path


def test_a_missing_fmu_file_is_file_not_found_with_the_build_hint(tmp_path):
    """No file: FileNotFoundError (not UnusableInput) naming the path and how to build one."""
    p = tmp_path / "none.fmu"
    with pytest.raises(FileNotFoundError) as e:
        validate.check_fmu(p, ["a_y1"])
    assert str(e.value) == (f"no FMU at {p} (build one with: python build_fmu.py --output PATH "
                            f"--output {p})")


def test_a_folder_is_not_an_fmu_file(tmp_path):
    """A directory at the path is 'no FMU', not a crash in zipfile."""
    with pytest.raises(FileNotFoundError):
        validate.check_fmu(tmp_path, ["a_y1"])


def test_a_file_that_is_not_a_zip_is_unusable(tmp_path):
    """A file that is not a zip archive is refused as 'not an FMU' (not passed on to fmpy)."""
    p = tmp_path / "x.fmu"
    p.write_text("not a zip")
    with pytest.raises(validate.UnusableInput) as e:
        validate.check_fmu(p, ["a_y1"])
    assert str(e.value) == f"{p} is not an FMU (not a zip archive)"


def test_a_zip_without_a_model_description_is_unusable_with_fmpy_s_reason(tmp_path):
    """fmpy's failure to read the model description becomes UnusableInput with fmpy's reason chained."""
    p = tmp_path / "x.fmu"
    with zipfile.ZipFile(p, "w") as z:
        z.writestr("readme.txt", "hi")
    with pytest.raises(validate.UnusableInput, match=re.escape(f"{p} is not a usable FMU: ")) as e:
        validate.check_fmu(p, ["a_y1"])
    assert isinstance(e.value.__cause__, Exception)
    assert len(str(e.value)) > len(f"{p} is not a usable FMU: ")


def test_an_fmu_without_co_simulation_is_unusable(tmp_path):
    """A Model-Exchange-only FMU is refused: validate runs Co-Simulation."""
    p = _fake_fmu(tmp_path / "me.fmu", cosim=False)
    with pytest.raises(validate.UnusableInput) as e:
        validate.check_fmu(p, ["a_y1"])
    assert str(e.value) == f"{p} has no Co-Simulation interface"


def test_an_fmu_lacking_variables_names_every_missing_one_in_order(tmp_path):
    """Every missing variable is named, in the order asked, and present ones are not."""
    p = _fake_fmu(tmp_path / "cs.fmu", names=("a_y1", "disc_speed"))
    with pytest.raises(validate.UnusableInput) as e:
        validate.check_fmu(str(p), ["zeta", "a_y1", "brake_pressure", "disc_speed"])
    assert str(e.value) == (f"{p} lacks the expected variable(s) zeta, brake_pressure "
                            "(is it a DiscBrake7DOF FMU?)")


def test_an_fmu_with_every_variable_passes(tmp_path):
    """An FMU that has every needed variable (in any order) is accepted."""
    p = _fake_fmu(tmp_path / "cs.fmu", names=("a_y1", "disc_speed"))
    assert validate.check_fmu(p, ["disc_speed", "a_y1"]) is None


# =========================================================================== --set

def test_overrides_are_parsed_to_floats_with_names_stripped():
    """' k2 = 8e5' sets k2 to 800000.0 (name and value trimmed); later items win."""
    assert validate.parse_overrides([" k2 =8e5", "mu_c= 0.3", "k2=7e5"]) == {"k2": 7e5,
                                                                            "mu_c": 0.3}


def test_no_overrides_give_an_empty_table():
    """No --set (None or an empty list) means no overrides, not an error."""
    assert validate.parse_overrides(None) == {} and validate.parse_overrides([]) == {}


@pytest.mark.parametrize("item", ["k2", "=5", "  =5"])
def test_an_override_without_name_or_equals_is_refused(item):
    """'k2' (no '=') and '=5' (no name) are usage errors quoting the item."""
    with pytest.raises(validate.UnusableInput) as e:
        validate.parse_overrides(["c2=1", item])
    assert str(e.value) == f"--set expects NAME=VALUE, got {item!r}"


def test_an_override_that_is_not_a_number_is_refused_without_a_chained_traceback():
    """'k2=stiff' is a usage error quoting item and value, raised 'from None'."""
    with pytest.raises(validate.UnusableInput) as e:
        validate.parse_overrides(["k2=stiff"])
    assert str(e.value) == "--set 'k2=stiff': 'stiff' is not a number"
    assert e.value.__suppress_context__ and e.value.__cause__ is None


@pytest.mark.parametrize("value", ["inf", "-inf", "nan"])
def test_an_override_that_is_not_finite_is_refused(value):
    """inf and nan parse as floats but must not reach the FMU."""
    with pytest.raises(validate.UnusableInput) as e:
        validate.parse_overrides([f"k2={value}"])
    assert str(e.value) == f"--set 'k2={value}': value must be finite"


# =========================================================================== FMU runs (stubbed)

class StubRunner:
    """Records the call; returns a structured array (time, and each requested output)."""

    def __init__(self, error=None):
        self.calls = []
        self.error = error
        self.entered = 0

    def run(self, start_values, **kw):
        self.calls.append((dict(start_values), kw))
        if self.error is not None:
            raise self.error
        t = grid(kw["stop_time"], kw["output_interval"])
        res = np.zeros(len(t), dtype=[("time", float)] + [(n, float) for n in kw["outputs"]])
        res["time"] = t
        for k, n in enumerate(kw["outputs"]):
            res[n] = (k + 1) * t
        return res

    def __enter__(self):
        self.entered += 1
        return self

    def __exit__(self, *exc):
        self.entered -= 1
        return False


def _task(overrides=None, **rec):
    record = {"name": "c1", "start_values": {"k2": 7e5, "disc_speed": 10.0}, "stop_time": 0.01,
              "step_size": 1e-3, "signals": ["a_y1", "y1"]}
    record.update(rec)
    return validate.CaseRun("some.fmu", record, "INPUTS", dict(overrides or {}))


def test_a_case_run_passes_the_record_and_overrides_to_the_runner():
    """The user's physics values go under the case's own start values (a case defines its
    parameters, on every route: a baked brake is under them too), the user's FMU settings
    over them; step_size is the output interval; the record is not modified; start_time
    defaults to 0."""
    r = StubRunner()
    task = _task({"k2": 8e5, "c2": 20.0, "max_step": 5e-5})
    out = validate._run_one(r, task)
    (sv, kw), = r.calls
    assert sv == {"k2": 7e5, "disc_speed": 10.0, "c2": 20.0, "max_step": 5e-5}
    assert kw == {"stop_time": 0.01, "output_interval": 1e-3, "input_signals": "INPUTS",
                  "outputs": ["a_y1", "y1"], "start_time": 0.0}
    assert task.record["start_values"] == {"k2": 7e5, "disc_speed": 10.0}
    t = grid(0.01)
    assert np.array_equal(out["time"], t) and np.array_equal(out["y1"], 2 * t)
    assert out["a_y1"].dtype == float and set(out) == {"time", "a_y1", "y1", "seconds"}
    assert 0 <= out["seconds"] < 5


def test_a_case_run_uses_the_case_s_start_time():
    """A case that starts at 0.25 s is run from 0.25 s, not from 0."""
    r = StubRunner()
    validate._run_one(r, _task(start_time=0.25))
    assert r.calls[0][1]["start_time"] == 0.25


def test_a_failed_fmu_run_fails_the_case_with_its_message_only():
    """An FMURunError's message is shown as it is (it already says what failed)."""
    out = validate._run_one(StubRunner(fmu_module.FMURunError("solver diverged")), _task())
    assert out["error"] == "solver diverged" and set(out) == {"error", "seconds"}
    assert 0 <= out["seconds"] < 5


def test_another_exception_fails_the_case_with_its_type():
    """A non-FMU exception keeps its type name in the reason (a bare 'a_q' would say nothing)."""
    out = validate._run_one(StubRunner(KeyError("a_q")), _task())
    assert out["error"] == "KeyError: 'a_q'"


def _patch_runner(monkeypatch, factory):
    monkeypatch.setattr(fmu_module, "FMURunner", factory)


def test_a_chunk_uses_one_runner_for_its_cases_in_order(monkeypatch):
    """One FMU instance per chunk, the chunk's FMU, results in task order."""
    made = []

    def factory(path):
        made.append(path)
        return StubRunner()
    _patch_runner(monkeypatch, factory)
    tasks = [_task(stop_time=0.002), _task(stop_time=0.004)]
    out = validate.run_case_chunk(tasks)
    assert made == ["some.fmu"]
    assert [len(o["time"]) for o in out] == [3, 5]


def test_a_chunk_runs_its_cases_inside_the_runner_s_context(monkeypatch):
    """The FMU instance is freed (context exit) after the chunk, and runs happen inside it."""
    runner = StubRunner()
    seen = []
    orig = runner.run

    def run(sv, **kw):
        seen.append(runner.entered)
        return orig(sv, **kw)
    runner.run = run
    _patch_runner(monkeypatch, lambda path: runner)
    validate.run_case_chunk([_task(), _task()])
    assert seen == [1, 1] and runner.entered == 0


def test_an_empty_chunk_loads_no_fmu(monkeypatch):
    """An empty chunk returns no results and does not load an FMU."""
    def factory(path):
        raise AssertionError("loaded an FMU for no cases")
    _patch_runner(monkeypatch, factory)
    assert validate.run_case_chunk([]) == []


def test_an_fmu_that_cannot_load_fails_every_case_of_the_chunk(monkeypatch):
    """A load failure fails each case of the chunk with the reason, instead of raising."""
    def factory(path):
        raise OSError("bad dll")
    _patch_runner(monkeypatch, factory)
    out = validate.run_case_chunk([_task(), _task(), _task()])
    assert out == [{"error": "cannot load the FMU: OSError: bad dll"}] * 3


def test_a_crashed_worker_fails_the_cases_of_its_chunk_by_name():
    """A dead worker's chunk becomes one failed result per case, each naming its case."""
    tasks = [_task(name="a"), _task(name="b")]
    assert validate._failed_chunk(tasks, "exit code -11") == [
        {"error": "worker process failed on a: exit code -11"},
        {"error": "worker process failed on b: exit code -11"}]


def _loaded(name, signals=("a_y1",), start=None):
    rec = {"name": name, "signals": list(signals), "start_values": dict(start or {})}
    return LoadedCase(folder=None, record=rec, reference=None, inputs=f"in-{name}")


@pytest.mark.parametrize("workers, n, expected", [(2, 3, 2), (4, 3, 3), (0, 2, 1), (1, 1, 1)])
def test_cases_run_isolated_in_at_most_one_worker_per_case(monkeypatch, workers, n, expected):
    """Always fresh processes (isolated, 'processes'), no more workers than cases, at least 1,
    worker crashes mapped to failed cases; tasks carry the FMU path as a string."""
    seen = {}

    def fake_map(func, items, **kw):
        seen.update(kw, func=func, items=list(items))
        return ["r"] * len(seen["items"])
    monkeypatch.setattr(engine, "map_chunks", fake_map)
    loaded = [_loaded(f"c{k}") for k in range(n)]
    ov = {"k2": 1.0}
    out = validate.run_cases(Path("/x/a.fmu"), loaded, ov, workers=workers, chunk_size=5)
    assert out == ["r"] * n
    assert seen["func"] is validate.run_case_chunk and seen["on_error"] is validate._failed_chunk
    assert seen["workers"] == expected and seen["chunk_size"] == 5
    assert seen["isolated"] is True and seen["scheduler"] == "processes"
    assert seen["progress"] is False and seen["desc"] == "cases"
    items = seen["items"]
    assert [t.record["name"] for t in items] == [f"c{k}" for k in range(n)]
    assert all(t.fmu_path == "/x/a.fmu" and t.overrides == ov for t in items)
    assert [t.inputs for t in items] == [f"in-c{k}" for k in range(n)]
    assert items[0].overrides is not ov  # a copy per task


def test_cases_run_with_two_workers_by_default(monkeypatch):
    """The default is two worker processes (capped by the case count) and the engine's chunking."""
    seen = {}
    monkeypatch.setattr(engine, "map_chunks", lambda f, items, **kw: seen.update(kw) or [])
    validate.run_cases("a.fmu", [_loaded("a"), _loaded("b"), _loaded("c")], {})
    assert seen["workers"] == 2 and seen["chunk_size"] is None


def test_the_required_variables_are_the_inputs_signals_start_values_and_overrides():
    """The FMU must have the two inputs, every case's signals and start values and the overrides, sorted."""
    loaded = [_loaded("a", ("a_y1", "y1"), {"k2": 1.0}), _loaded("b", ("v_y1",), {"c2": 2.0})]
    assert validate.required_variables(loaded, {"mu_c": 0.3}) == sorted(
        ["brake_pressure", "disc_speed", "a_y1", "y1", "k2", "v_y1", "c2", "mu_c"])
    assert validate.required_variables([], {}) == ["brake_pressure", "disc_speed"]


# =========================================================================== at_reference_times

def test_results_on_the_reference_grid_are_taken_sample_by_sample():
    """A 0.5 ms result judged at 1 ms reference times gives every second sample exactly,
    also when the reference times carry rounding noise well below the step."""
    rng = np.random.default_rng(1)
    t_res = grid(0.1, 5e-4)
    y = rng.normal(size=t_res.size)
    t_ref = grid(0.1, 1e-3) + 2e-7 * rng.uniform(-1, 1, size=101)  # |jitter| < 1e-3 dt
    t_ref[0] = 1e-7
    out = validate.at_reference_times(t_res, y, t_ref)
    assert np.array_equal(out, y[::2])


def test_results_off_the_reference_grid_are_interpolated():
    """Reference times halfway between result samples give the mean of the two neighbours."""
    t_res = grid(0.01, 1e-3)
    y = t_res ** 2
    t_ref = t_res[:-1] + 5e-4
    out = validate.at_reference_times(t_res, y, t_ref)
    assert np.allclose(out, 0.5 * (y[:-1] + y[1:]), rtol=0, atol=1e-15)


def test_a_time_offset_beyond_the_snap_tolerance_is_interpolated():
    """2e-3 steps off the grid (above the 1e-3-step snap tolerance): linear interpolation."""
    t_res = grid(0.01, 1e-3)
    y = t_res ** 2
    t_ref = t_res[1:-1] + 2e-6
    out = validate.at_reference_times(t_res, y, t_ref)
    assert np.allclose(out, np.interp(t_ref, t_res, y), rtol=0, atol=1e-18)
    assert not np.array_equal(out, y[1:-1])


def test_reference_times_beyond_the_result_are_held_at_its_ends():
    """A reference longer than the result (or starting before it) must not index past the
    arrays (nor wrap to the other end): the end values are held."""
    t_res = 0.005 + grid(0.01, 1e-3)
    y = 1.0 + t_res
    t_ref = np.array([0.004, 0.005, 0.015, 0.016])
    out = validate.at_reference_times(t_res, y, t_ref)
    assert np.allclose(out, [y[0], y[0], y[-1], y[-1]], rtol=0, atol=1e-15)
    out = validate.at_reference_times(t_res, y, np.array([0.010, 0.015, 0.016]))
    assert np.allclose(out, [y[5], y[-1], y[-1]], rtol=0, atol=1e-15)


# =========================================================================== signal_metrics

WINDOWS = {"early": [0.0, 0.5], "final": 0.5, "growth": [0.5, None]}


def test_signal_metrics_of_a_steady_sine():
    """Final RMS over [2.5, 3] s (501 samples, 40 periods: sum sin^2 = 250), frequency 80 Hz,
    no growth, peak = max |y|."""
    t = grid()
    y = sine(t, 100.0)
    y[10] = -250.0
    m = validate.signal_metrics(t, y, WINDOWS, 3.0)
    assert m["rms_final"] == pytest.approx(100.0 * math.sqrt(250 / 501), rel=1e-12)
    assert m["frequency"] == pytest.approx(80.0, rel=1e-5)
    assert abs(m["growth_rate"]) < 1e-9
    assert m["peak"] == 250.0


def test_signal_metrics_final_window_is_measured_back_from_the_stop_time():
    """final = 0.25 s before a stop of 2 s: [1.75, 2] s, 251 samples, 20 periods (sum 125)."""
    t = grid(2.0)
    y = sine(t, 10.0) * np.where(t < 1.75 - 1e-9, 3.0, 1.0)
    m = validate.signal_metrics(t, y, {"final": 0.25, "growth": [0.5, None]}, 2.0)
    assert m["rms_final"] == pytest.approx(10.0 * math.sqrt(125 / 251), rel=1e-12)


def test_signal_metrics_growth_is_fitted_over_the_growth_window():
    """Growing at 2/s up to 1.5 s, then at -1/s: the fit over [0.5, 1.5] gives 2/s, the default
    window [0.5, stop] does not."""
    t = grid()
    rate = np.where(t <= 1.5, 2.0 * t, 3.0 - (t - 1.5))
    y = 10.0 * np.exp(rate) * np.sin(2 * np.pi * F_HZ * t)
    m = validate.signal_metrics(t, y, {"final": 0.5, "growth": [0.5, 1.5]}, 3.0)
    assert m["growth_rate"] == pytest.approx(2.0, rel=1e-6)
    m = validate.signal_metrics(t, y, {"final": 0.5, "growth": [1.5, None]}, 3.0)
    assert m["growth_rate"] == pytest.approx(-1.0, rel=1e-6)
    m = validate.signal_metrics(t, y, {"final": 0.5, "growth": [1.5, None]}, 2.5)
    assert m["growth_rate"] == pytest.approx(-1.0, rel=1e-6)


def test_signal_metrics_growth_stops_at_the_stop_time_when_open():
    """An open growth window ends at the stop time, not at the last sample."""
    t = grid()
    rate = np.where(t <= 2.0, 2.0 * t, 4.0 - (t - 2.0))
    y = np.exp(rate) * np.sin(2 * np.pi * F_HZ * t)
    m = validate.signal_metrics(t, y, {"final": 0.5, "growth": [1.0, None]}, 2.0)
    assert m["growth_rate"] == pytest.approx(2.0, rel=1e-6)


# =========================================================================== judge_case

def test_a_result_equal_to_the_reference_passes_every_check_with_zero_error():
    """An identical result passes all five checks with error 0, final RMS 100 sqrt(250/501), 80 Hz."""
    t = grid()
    case = make_case("limit_cycle", sine(t), t)
    by, checks = judge(case, t, sine(t))
    assert [c.metric for c in checks] == ["tube", "nrmse", "rms_final", "frequency", "growth_rate"]
    assert all(c.passed and c.case == "synthetic" and c.signal == "a_y1" for c in checks)
    assert by["tube"].result == 0.0 and by["tube"].error == 0.0 and by["tube"].reference is None
    assert by["tube"].note == "fraction of samples outside fmpy's band; cross-check label pass"
    assert by["nrmse"].error == 0.0 and by["nrmse"].note == "window 0-0.5 s"
    assert by["rms_final"].result == by["rms_final"].reference == pytest.approx(
        100 * math.sqrt(250 / 501), rel=1e-12)
    assert by["rms_final"].error == 0.0 and by["rms_final"].note == "relative"
    assert by["frequency"].reference == pytest.approx(80.0, rel=1e-5)
    assert by["growth_rate"].note == "absolute [1/s]"
    assert [c.tolerance for c in checks] == [0.02, 0.003, 0.003, 2e-5, 0.002]


def test_a_run_that_failed_is_one_failed_check_with_the_reason():
    """A failed run is one failed 'run' check carrying the reason (no metrics of missing arrays)."""
    t = grid()
    case = make_case("decaying", sine(t), t)
    checks = validate.judge_case(case, {"error": "solver diverged"}, TOL)
    assert checks == [validate.Check("synthetic", "*", "run", None, None, None, 0.0, False,
                                     "solver diverged")]


def test_a_signal_missing_from_the_result_fails_and_the_others_are_still_judged():
    """A missing signal fails with 'signal missing' and does not stop the next signal's checks."""
    t = grid()
    case = make_case("limit_cycle", sine(t), t, signals=("a_q", "a_y1"))
    checks = validate.judge_case(case, {"time": t, "a_y1": sine(t)}, TOL)
    assert checks[0] == validate.Check("synthetic", "a_q", "run", None, None, None, 0.0, False,
                                       "signal missing")
    assert [c.metric for c in checks[1:]] == ["tube", "nrmse", "rms_final", "frequency",
                                              "growth_rate"]
    assert all(c.passed for c in checks[1:])


@pytest.mark.parametrize("n_out, label, passed", [(30, "warning", True), (150, "warning", False),
                                                  (700, "fail", False)])
def test_the_tube_fraction_counts_result_samples_outside_the_band(n_out, label, passed):
    """n samples of a 2 kHz result (6001 samples) pushed far outside fmpy's band: fraction
    n / 6001, judged against 0.02; the label follows fmpy's 0 / 0.1 limits."""
    t = grid()
    tf = grid(3.0, 5e-4)
    y = sine(tf)
    y[1000:1000 + n_out] = 1e6
    case = make_case("limit_cycle", sine(t), t)
    by, _ = judge(case, tf, y)
    assert by["tube"].result == by["tube"].error == pytest.approx(n_out / 6001, rel=1e-12)
    assert by["tube"].passed is passed
    assert by["tube"].note.endswith(f"label {label}")


def test_the_tube_limit_is_read_from_the_tolerances():
    """The tube limit is the table's max_outlier_fraction: 30/3001 = 0.01 fails a limit of 0.005."""
    t = grid()
    y = sine(t)
    y[500:530] = 1e6
    case = make_case("limit_cycle", sine(t), t)
    by, _ = judge(case, t, y, tol_with(tube=0.005))
    assert not by["tube"].passed and by["tube"].tolerance == 0.005


@pytest.mark.parametrize("scale, passed", [(1.002, True), (1.004, False)])
def test_nrmse_is_the_relative_rms_error_against_its_limit(scale, passed):
    """A result k times the reference has nrmse |k - 1|, judged against 0.003."""
    t = grid()
    case = make_case("limit_cycle", sine(t), t)
    by, _ = judge(case, t, scale * sine(t))
    assert by["nrmse"].error == pytest.approx(scale - 1, rel=1e-9)
    assert by["nrmse"].result == by["nrmse"].error and by["nrmse"].passed is passed
    assert by["nrmse"].tolerance == 0.003 and by["nrmse"].reference is None


def test_a_decaying_case_is_compared_pointwise_over_the_whole_run():
    """A result 1.3 x the reference after 1 s: fails nrmse in a decaying case (whole run; the
    early window alone saw no error), passes it in a limit-cycle case (early window only)."""
    t = grid()
    ref = sine(t, 100.0, -0.5)
    off = ref * np.where(t > 1.0, 1.3, 1.0)
    expected = math.sqrt(np.sum((0.3 * ref[t > 1.0]) ** 2) / np.sum(ref ** 2))
    by, _ = judge(make_case("decaying", ref, t), t, off)
    assert by["nrmse"].error == pytest.approx(expected, rel=1e-9) and not by["nrmse"].passed
    assert by["nrmse"].note == "window 0-3 s"
    by, _ = judge(make_case("limit_cycle", ref, t), t, off)
    assert by["nrmse"].error == 0.0 and by["nrmse"].passed and by["nrmse"].note == "window 0-0.5 s"
    by, _ = judge(make_case("transient", ref, t), t, off)
    assert by["nrmse"].error == 0.0


def test_the_early_window_is_the_case_s():
    """The nrmse window is the record's 'early' window, not a fixed one."""
    t = grid()
    ref = sine(t)
    case = make_case("transient", ref, t)
    case.record["windows"]["early"] = [0.25, 1.0]
    off = ref * np.where(t < 0.2, 2.0, 1.0)
    by, _ = judge(case, t, off)
    assert by["nrmse"].error == 0.0 and by["nrmse"].note == "window 0.25-1 s"


@pytest.mark.parametrize("scale, passed", [(1.001, True), (1.005, False)])
def test_the_final_rms_is_compared_relatively(scale, passed):
    """k x the reference: final-RMS error |k - 1| (relative), not the RMS difference."""
    t = grid()
    case = make_case("limit_cycle", sine(t), t)
    by, _ = judge(case, t, scale * sine(t), tol_with(nrmse=1.0))
    c = by["rms_final"]
    r = 100 * math.sqrt(250 / 501)
    assert c.result == pytest.approx(scale * r, rel=1e-12) and c.reference == pytest.approx(r, rel=1e-12)
    assert c.error == pytest.approx(scale - 1, rel=1e-9) and c.passed is passed
    assert c.tolerance == 0.003


def test_a_frequency_tolerance_is_relative_not_in_hz():
    """80 Hz against 80.008 Hz: 1e-4 relative, 0.008 Hz. With max_rel 5e-4 it passes (read in
    Hz it would fail); with 2e-5 it fails."""
    t = grid()
    case = make_case("limit_cycle", sine(t), t)
    y = sine(t, f=F_HZ * (1 + 1e-4))
    by, _ = judge(case, t, y, tol_with(frequency=5e-4))
    c = by["frequency"]
    assert c.error == pytest.approx(1e-4, rel=0.02) and c.passed
    assert c.result / c.reference == pytest.approx(1 + 1e-4, rel=1e-6)
    by, _ = judge(case, t, y)
    assert not by["frequency"].passed and by["frequency"].tolerance == 2e-5


def test_the_growth_rate_tolerance_is_in_1_per_s():
    """0.1015 against 0.1 1/s: 0.0015 1/s apart (inside the absolute 2e-3 1/s) but 1.5 %
    relative: passes; 0.103 (0.003 1/s off) fails, and passes within max_abs 0.005."""
    t = grid()
    case = make_case("transient", sine(t, 1.0, 0.1), t)
    by, _ = judge(case, t, sine(t, 1.0, 0.1015), tol_with(nrmse=1.0, rms_final=1.0))
    g = by["growth_rate"]
    assert g.reference == pytest.approx(0.1, rel=1e-7) and g.result == pytest.approx(0.1015, rel=1e-7)
    assert g.error == pytest.approx(0.0015, rel=1e-5) and g.passed and g.tolerance == 0.002
    by, _ = judge(case, t, sine(t, 1.0, 0.103))
    assert by["growth_rate"].error == pytest.approx(0.003, rel=1e-5) and not by["growth_rate"].passed
    by, _ = judge(case, t, sine(t, 1.0, 0.103), tol_with(growth_rate=0.005))
    assert by["growth_rate"].passed


def test_a_slower_growth_counts_as_far_off_as_a_faster_one():
    """|a - b|: 0.097 against 0.1 is 0.003 1/s off too (a signed difference would pass it)."""
    t = grid()
    case = make_case("transient", sine(t, 1.0, 0.1), t)
    by, _ = judge(case, t, sine(t, 1.0, 0.097))
    assert by["growth_rate"].error == pytest.approx(0.003, rel=1e-5)
    assert not by["growth_rate"].passed


def test_died_out_is_decided_by_the_reference():
    """The reference rings on; a result that dies out fails on final RMS (relative error 1)
    and the frequency and growth are still compared."""
    t = grid()
    case = make_case("limit_cycle", sine(t), t)
    dies = sine(t) * np.where(t > 2.0, 0.0, 1.0)
    by, checks = judge(case, t, dies)
    assert [c.metric for c in checks][2:] == ["rms_final", "frequency", "growth_rate"]
    assert by["rms_final"].error == 1.0 and not by["rms_final"].passed


def _died(t):
    """100 cos(2 pi 80 t) until 2 s, then 0: peak exactly 100 (at t = 0), final RMS 0."""
    return 100.0 * np.cos(2 * np.pi * F_HZ * t) * np.where(t > 2.0, 0.0, 1.0)


def test_a_died_out_reference_needs_a_result_that_died_out_too():
    """Reference zero after 2 s (final RMS 0 < 1e-3 x peak 100): the only late check is that
    the result's final RMS stays below 0.1; frequency and growth are not compared."""
    t = grid()
    case = make_case("limit_cycle", _died(t), t)
    by, checks = judge(case, t, _died(t))
    assert [c.metric for c in checks] == ["tube", "nrmse", "rms_final"]
    c = by["rms_final"]
    assert c.passed and c.result == 0.0 and c.reference == 0.0 and c.error is None
    assert c.tolerance == pytest.approx(0.1, rel=1e-12)
    assert c.note == "died out: final RMS must stay below 0.1 (0.001 x peak)"
    by, _ = judge(case, t, sine(t))
    assert not by["rms_final"].passed
    assert by["rms_final"].result == pytest.approx(100 * math.sqrt(250 / 501), rel=1e-12)


@pytest.mark.parametrize("amp, passed", [(0.12, True), (0.16, False)])
def test_a_died_out_result_may_keep_a_residue_below_the_negligible_level(amp, passed):
    """A residual sine of amplitude a after 2 s has final RMS a sqrt(250/501) (0.085 for 0.12,
    0.113 for 0.16), judged against 1e-3 x the reference's peak 100 = 0.1."""
    t = grid()
    case = make_case("limit_cycle", _died(t), t)
    y = _died(t) + np.where(t > 2.0, sine(t, amp), 0.0)
    by, _ = judge(case, t, y)
    assert by["rms_final"].result == pytest.approx(amp * math.sqrt(250 / 501), rel=1e-9)
    assert by["rms_final"].passed is passed


def test_the_negligible_level_is_a_fraction_of_the_reference_s_peak_not_the_result_s():
    """A result with a large early spike (peak 1e5) and a late residue of RMS 0.5: the level is
    1e-3 x the reference's peak 100 = 0.1, so it fails (the result's peak would allow 100)."""
    t = grid()
    case = make_case("limit_cycle", _died(t), t)
    y = _died(t) + np.where(t > 2.0, sine(t, 0.5 / math.sqrt(250 / 501)), 0.0)
    y[100] = 1e5
    by, _ = judge(case, t, y)
    assert by["rms_final"].result == pytest.approx(0.5, rel=1e-9)
    assert by["rms_final"].tolerance == pytest.approx(0.1, rel=1e-12) and not by["rms_final"].passed


def test_the_negligible_fraction_is_read_from_the_tolerances():
    """fraction_of_peak 0.01: level 1.0 for a peak of 100, shown in the note."""
    t = grid()
    case = make_case("limit_cycle", _died(t), t)
    y = _died(t) + np.where(t > 2.0, sine(t, 0.8), 0.0)  # final RMS 0.8 sqrt(250/501) = 0.565
    by, _ = judge(case, t, y, tol_with(negligible=0.01))
    assert by["rms_final"].passed and by["rms_final"].tolerance == pytest.approx(1.0, rel=1e-12)
    assert by["rms_final"].note == "died out: final RMS must stay below 1 (0.01 x peak)"
    by, _ = judge(case, t, y)
    assert not by["rms_final"].passed


def test_every_signal_of_a_case_is_judged():
    """Each signal gets its own five checks; a 1 % high signal fails nrmse and rms_final only."""
    t = grid()
    case = make_case("limit_cycle", sine(t), t, signals=("a_y1", "y1"))
    checks = validate.judge_case(case, {"time": t, "a_y1": sine(t), "y1": 1.01 * sine(t)}, TOL)
    assert [c.signal for c in checks] == ["a_y1"] * 5 + ["y1"] * 5
    assert [c.passed for c in checks] == [True] * 5 + [True, False, False, True, True]


# =========================================================================== Report, validate()

def _check(case="c", signal="a_y1", metric="nrmse", passed=True, **kw):
    base = dict(result=0.001, reference=None, error=0.001, tolerance=0.003, note="")
    base.update(kw)
    return validate.Check(case, signal, metric, passed=passed, **base)


def test_a_report_without_checks_has_not_passed():
    """No checks run is not a pass (an empty reference selection must not look green)."""
    r = validate.Report("f.fmu", "ref", {}, [])
    assert r.passed is False and r.failed() == []
    assert r.checks == [] and r.run_seconds == {} and r.seconds == 0.0 and r.tolerances == {}


def test_a_report_passes_only_when_every_check_passed():
    """One failed check fails the report; failed() lists exactly the failed ones."""
    a, b, c = _check(), _check(metric="tube", passed=False), _check(metric="frequency")
    r = validate.Report("f.fmu", "ref", {}, ["c"], checks=[a, c])
    assert r.passed is True and r.failed() == []
    r.checks.insert(1, b)
    assert r.passed is False and r.failed() == [b]


def test_reports_do_not_share_their_lists():
    """Checks and run seconds of one report must not appear in another (shared defaults)."""
    r1, r2 = validate.Report("a", "r", {}, []), validate.Report("b", "r", {}, [])
    r1.checks.append(_check())
    r1.run_seconds["x"] = 1.0
    assert r2.checks == [] and r2.run_seconds == {}


def _write_case_folder(root, name, y):
    folder = root / name
    folder.mkdir(parents=True)
    t = grid()
    rec = {"name": name, "kind": "limit_cycle", "stop_time": 3.0, "start_time": 0.0,
           "step_size": 1e-3, "signals": ["a_y1"], "start_values": {"k2": 7.5e5},
           "windows": {"early": [0.0, 0.5], "final": 0.5, "growth": [0.5, None]}}
    (folder / "case.json").write_text(json.dumps(rec))
    (folder / "DiscBrake7DOF_ref.opt").write_text("StartTime, 0.0\nStopTime, 3.0\nStepSize, 0.001\n")
    lines = ['"time","a_y1"'] + [f"{float(a)!r},{float(b)!r}" for a, b in zip(t, y)]
    (folder / "DiscBrake7DOF_ref.csv").write_text("\n".join(lines) + "\n")
    return t


def test_validate_judges_every_selected_case_with_the_given_build(tmp_path, monkeypatch):
    """Two cases, one run equal to its reference, one 1 % high: the checks of both in order,
    run seconds rounded to 0.01 s, the FMU checked for the needed variables first."""
    t = _write_case_folder(tmp_path, "a_case", sine(grid()))
    _write_case_folder(tmp_path, "b_case", sine(grid()))
    calls = []

    def fake_check(path, needed):
        calls.append(("check", path, list(needed)))

    def fake_run(path, loaded, overrides, workers):
        calls.append(("run", path, [c.name for c in loaded], dict(overrides), workers))
        return [{"time": t, "a_y1": sine(t), "seconds": 1.234},
                {"time": t, "a_y1": 1.01 * sine(t)}]
    monkeypatch.setattr(validate, "check_fmu", fake_check)
    monkeypatch.setattr(validate, "run_cases", fake_run)
    rep = validate.validate("b.fmu", tmp_path, overrides={"c2": 20.0}, tolerances=TOL, workers=3)
    assert calls == [("check", Path("b.fmu"), ["a_y1", "brake_pressure", "c2", "disc_speed", "k2"]),
                     ("run", Path("b.fmu"), ["a_case", "b_case"], {"c2": 20.0}, 3)]
    assert rep.fmu == "b.fmu" and rep.reference_dir == str(tmp_path) and rep.overrides == {"c2": 20.0}
    assert rep.cases == ["a_case", "b_case"] and rep.tolerances == TOL
    assert [c.case for c in rep.checks] == ["a_case"] * 5 + ["b_case"] * 5
    assert [c.metric for c in rep.failed()] == ["nrmse", "rms_final"]
    assert rep.run_seconds["a_case"] == 1.23 and math.isnan(rep.run_seconds["b_case"])
    assert 0 < rep.seconds < 60


def test_validate_runs_only_the_chosen_cases_with_the_committed_tolerances(tmp_path, monkeypatch):
    """cases=[...] runs only those; no tolerances given means the committed table; 2 workers by default."""
    t = _write_case_folder(tmp_path, "a_case", sine(grid()))
    _write_case_folder(tmp_path, "b_case", sine(grid()))
    seen = {}
    monkeypatch.setattr(validate, "check_fmu", lambda p, n: None)

    def fake_run(path, loaded, overrides, workers):
        seen["names"], seen["workers"], seen["ov"] = [c.name for c in loaded], workers, overrides
        return [{"time": t, "a_y1": sine(t), "seconds": 0.5}]
    monkeypatch.setattr(validate, "run_cases", fake_run)
    rep = validate.validate("b.fmu", tmp_path, cases=["b_case"])
    assert seen == {"names": ["b_case"], "workers": 2, "ov": {}}
    assert rep.tolerances == validate.load_tolerances() and rep.passed and rep.overrides == {}


def test_validate_without_cases_is_file_not_found(tmp_path):
    """An empty reference folder is an error, not an empty (or passed) report."""
    with pytest.raises(FileNotFoundError, match=re.escape(f"no reference cases in {tmp_path}")):
        validate.validate("b.fmu", tmp_path, tolerances=TOL)


# =========================================================================== output

def test_numbers_are_shown_with_three_significant_digits():
    """None shows '-', nan 'n/a', numbers 3 significant digits."""
    assert [validate._num(x) for x in (None, float("nan"), 0.00123456, 12345.0, 5, 0.0)] == [
        "-", "n/a", "0.00123", "1.23e+04", "5", "0"]


def _report():
    checks = [_check("c1", "a_y1", "tube", True, result=0.0, error=0.0, tolerance=0.02),
              _check("c1", "a_y1", "nrmse", False, result=0.0123, error=0.0123),
              _check("c1", "a_y1", "rms_final", True, result=0.0, reference=0.0, error=None,
                     tolerance=0.1, note="died out"),
              _check("c1", "y1", "nrmse", True, error=0.002),
              _check("c2", "*", "run", False, result=None, error=None, tolerance=0.0,
                     note="solver [bold]diverged[/bold]")]
    return validate.Report("f.fmu", "ref", {"k2": 8e5}, ["c1", "c2"], checks=checks,
                           run_seconds={"c1": 1.5}, seconds=2.25, tolerances=TOL)


def _print(report, tolerances=None):
    from rich.console import Console

    buf = io.StringIO()
    console = Console(file=buf, width=250, force_terminal=True, color_system="standard")
    validate.print_report(report, console=console, tolerances=tolerances)
    return buf.getvalue()


def _plain(text):
    return re.sub(r"\x1b\[[0-9;]*m", "", text)


def test_the_report_table_shows_each_error_coloured_by_its_verdict():
    """The title, tolerance heads, error cells (green pass, bold red fail, 'died out', n/a) and the verdict line."""
    raw = _print(_report())
    out = _plain(raw)
    assert "validate f.fmu  (overrides: {'k2': 800000.0})" in out
    for head in ("tube", "<= 0.02", "nrmse", "<= 0.003", "rms_final", "frequency", "<= 2e-05",
                 "growth [1/s]", "<= 0.002"):
        assert head in out
    row = next(l for l in out.splitlines() if " a_y1 " in l)
    assert re.search(r"c1 .*a_y1 .* 0 .* 0\.0123 .* died out .* n/a .* n/a", row)
    row_y1 = next(l for l in out.splitlines() if " y1 " in l and "a_y1" not in l)
    assert "c1" not in row_y1 and "0.002" in row_y1  # the case named once per group
    assert "\x1b[32m0\x1b[0m" in raw and "\x1b[1;31m0.0123\x1b[0m" in raw  # green pass, bold red fail
    assert "\x1b[32mdied out\x1b[0m" in raw
    assert "RUN FAILED: solver [bold]diverged[/bold]" in out  # the run's reason, literally
    assert "FAILED (2 checks): 5 checks in 2 cases, 2.2 s" in out  # 2.25 s to 0.1 s


def test_the_report_lists_the_failed_checks_with_their_numbers():
    """Each failed check is listed with result, reference, error and tolerance; a run failure with its reason."""
    out = _plain(_print(_report()))
    assert "  fail c1 a_y1 nrmse: result 0.0123, reference -, error 0.0123 > 0.003\n" in out
    assert "  fail c2: solver [bold]diverged[/bold]\n" in out  # a run's reason shown literally
    assert "errors: tube = fraction outside fmpy's band" in out
    assert "and" not in out.split("fail c2")[1]


def test_a_run_s_reason_with_bracketed_text_is_shown_not_parsed_as_markup():
    """A reason holding '[/x]' (a path, a KeyError) crashed the table with rich's MarkupError;
    '[bold]' vanished from it. The table must show the reason as it is, like the fail list."""
    note = "KeyError: '[/x]' in [bold]y"
    rep = validate.Report("f.fmu", "r", {}, ["c"], tolerances=TOL,
                          checks=[_check(signal="*", metric="run", passed=False, note=note)])
    out = _plain(_print(rep))
    assert f"RUN FAILED: {note}" in out and f"  fail c: {note}" in out


def test_a_failed_check_s_note_is_shown_in_brackets():
    """A failed check's note (its window) follows the numbers in brackets."""
    rep = validate.Report("f.fmu", "r", {}, ["c"], tolerances=TOL,
                          checks=[_check(passed=False, note="window 0-3 s")])
    out = _plain(_print(rep))
    assert "fail c a_y1 nrmse: result 0.001, reference -, error 0.001 > 0.003 (window 0-3 s)" in out


def test_a_passed_report_says_passed_and_has_no_overrides_in_the_title():
    """A passing report says PASSED with the counts and lists no failures."""
    rep = validate.Report("f.fmu", "r", {}, ["c"], checks=[_check()], seconds=0.04, tolerances=TOL)
    out = _plain(_print(rep))
    assert "PASSED: 1 checks in 1 cases, 0.0 s" in out and "overrides" not in out
    assert "validate f.fmu" in out and "fail" not in out.split("PASSED")[1]


def test_only_twenty_failures_are_listed_and_the_rest_counted():
    """23 failures: the first 20 listed, '... and 3 more'; exactly 20: no such line."""
    checks = [_check(signal=f"s{k:02d}", passed=False) for k in range(23)]
    rep = validate.Report("f.fmu", "r", {}, ["c"], checks=checks, tolerances=TOL)
    out = _plain(_print(rep))
    assert out.count("  fail c ") == 20 and "fail c s19 " in out and "fail c s20 " not in out
    assert "  ... and 3 more (see the JSON summary)" in out
    rep.checks = checks[:20]
    assert "more (see" not in _plain(_print(rep))


def test_the_table_heads_show_the_tolerances_given():
    """Explicit tolerances win over the report's own."""
    tol = tol_with(nrmse=0.5, growth_rate=7.0, tube=0.25, rms_final=0.125, frequency=0.375)
    out = _plain(_print(_report(), tolerances=tol))
    for s in ("<= 0.5", "<= 7", "<= 0.25", "<= 0.125", "<= 0.375"):
        assert s in out
    assert "<= 0.003" not in out


def test_the_table_falls_back_to_the_committed_tolerances():
    """A report without tolerances shows the committed table's limits in the heads."""
    rep = _report()
    rep.tolerances = {}
    out = _plain(_print(rep))
    assert "<= 2e-05" in out and "<= 0.02" in out


def test_the_report_goes_to_stdout_140_columns_wide_without_a_console(capsys, monkeypatch):
    """Without a console and not on a terminal, the report is 140 columns wide on stdout."""
    for name in ("FORCE_COLOR", "TTY_COMPATIBLE", "TTY_INTERACTIVE", "COLUMNS"):
        monkeypatch.delenv(name, raising=False)
    checks = [_check(signal="s" * 200, passed=False)]
    rep = validate.Report("f.fmu", "r", {}, ["c"], checks=checks, tolerances=TOL)
    validate.print_report(rep)
    out = capsys.readouterr().out
    assert "fail c " in out
    assert max(len(l) for l in out.splitlines()) == 140


def test_the_json_summary_holds_the_verdict_and_every_check(tmp_path):
    """The JSON has the verdict, counts, tolerances and each check; inf and nan become null."""
    rep = _report()
    rep.checks.append(_check("c1", "v_y1", "frequency", True, result=float("inf"),
                             reference=float("nan"), error=float("-inf")))
    p = tmp_path / "validation.json"
    validate.write_json(rep, p)
    text = p.read_text()
    assert text.endswith("}\n") and "\n \"fmu\"" in text  # indent 1
    data = json.loads(text)
    assert data["fmu"] == "f.fmu" and data["reference_dir"] == "ref"
    assert data["overrides"] == {"k2": 8e5} and data["passed"] is False
    assert data["cases"] == ["c1", "c2"] and data["seconds"] == 2.25
    assert data["run_seconds"] == {"c1": 1.5} and data["n_checks"] == 6 and data["n_failed"] == 2
    assert data["tolerances"] == TOL
    assert data["checks"][1] == {"case": "c1", "signal": "a_y1", "metric": "nrmse",
                                 "result": 0.0123, "reference": None, "error": 0.0123,
                                 "tolerance": 0.003, "passed": False, "note": ""}
    assert data["checks"][5]["result"] is None and data["checks"][5]["reference"] is None
    assert data["checks"][5]["error"] is None and data["checks"][5]["case"] == "c1"


def test_the_json_summary_rounds_the_seconds(tmp_path):
    """The run time is rounded to 0.01 s."""
    rep = validate.Report("f", "r", {}, [], seconds=1.23456)
    validate.write_json(rep, tmp_path / "v.json")
    assert json.loads((tmp_path / "v.json").read_text())["seconds"] == 1.23


def test_the_junit_file_has_a_suite_per_case_and_a_testcase_per_check(tmp_path):
    """One testsuite per case with its counts and run time, one testcase per check, failures with the message."""
    rep = _report()
    rep.cases.append("c3 \"q\"")
    p = tmp_path / "junit.xml"
    validate.write_junit(rep, p)
    text = p.read_text()
    assert text.startswith('<?xml version="1.0" encoding="UTF-8"?>\n') and text.endswith("</testsuites>\n")
    root = ET.fromstring(text.split("\n", 1)[1])
    assert root.tag == "testsuites" and root.attrib == {"name": "discbrake validate", "tests": "5",
                                                        "failures": "2", "time": "2.25"}
    s1, s2, s3 = root
    assert s1.attrib == {"name": "c1", "tests": "4", "failures": "1", "time": "1.5"}
    assert s2.attrib == {"name": "c2", "tests": "1", "failures": "1", "time": "0.0"}
    assert s3.attrib == {"name": "c3 \"q\"", "tests": "0", "failures": "0", "time": "0.0"}
    # each suite's <properties> first (the interface that ran), then a testcase per check
    assert [(p.get("name"), p.get("value")) for p in s1.find("properties")] == [
        ("interface", "Co-Simulation")]
    cases = s1.findall("testcase")
    assert [(c.get("classname"), c.get("name")) for c in cases] == [
        ("validate.c1", "a_y1.tube"), ("validate.c1", "a_y1.nrmse"),
        ("validate.c1", "a_y1.rms_final"), ("validate.c1", "y1.nrmse")]
    assert [child.tag for c in cases for child in c] == ["system-out", "failure", "system-out",
                                                         "system-out"]
    fail = cases[1][0]
    msg = "nrmse of a_y1: result 0.0123, reference -, error 0.0123, tolerance 0.003"
    assert fail.get("message") == msg and fail.text == msg
    assert cases[2][0].text == ("rms_final of a_y1: result 0, reference 0, error -, tolerance 0.1 "
                                "(died out)")
    run_fail = s2.find("testcase")[0]
    assert run_fail.tag == "failure" and run_fail.text == (
        "run of *: result -, reference -, error -, tolerance 0 (solver [bold]diverged[/bold])")


def test_the_junit_file_escapes_markup_characters(tmp_path):
    """'<' and '&' in a note are escaped, so the XML stays well-formed."""
    rep = validate.Report("f", "r", {}, ["c"], checks=[_check(passed=False, note="a<b & c")])
    validate.write_junit(rep, tmp_path / "j.xml")
    text = (tmp_path / "j.xml").read_text()
    assert "a&lt;b &amp; c" in text
    root = ET.fromstring(text.split("\n", 1)[1])
    assert root[0].find("testcase")[0].text.endswith("(a<b & c)")


def test_the_verdict_files_and_their_folder():
    """The verdict files a run writes and their default folder artifacts/validation."""
    assert validate.VERDICT_FILES == ("validation.json", "junit.xml")
    assert validate.default_output_dir() == paths.ARTIFACTS / "validation"


# =========================================================================== time_domain

class TDRunner:
    """A stub FMURunner: a_y1 = 10 exp(g t) sin(2 pi 80 t) with g = rate(start values);
    stuck1/stuck2 from stuck(t, start values)."""

    def __init__(self, path="td.fmu", rate=lambda sv: 1.0, stuck=None, fail=None):
        self.path = Path(path)
        self.rate, self.stuck, self.fail = rate, stuck, fail
        self.calls = []

    def run(self, sv, *, stop_time, output_interval, outputs):
        self.calls.append((dict(sv), stop_time, output_interval, list(outputs)))
        if self.fail is not None and self.fail(sv):
            raise fmu_module.FMURunError("step failed at t = 1.2 s")
        t = grid(stop_time, output_interval)
        res = np.zeros(t.size, dtype=[("time", float), ("a_y1", float), ("stuck1", float),
                                      ("stuck2", float)])
        res["time"] = t
        res["a_y1"] = sine(t, 10.0, self.rate(sv))
        if self.stuck is not None:
            res["stuck1"], res["stuck2"] = self.stuck(t, sv)
        return res

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        return False

    _failed = False  #: a worker's kept runner is replaced after a failed instance

    def close(self):
        self.closed = True


def test_a_run_from_rest_gets_the_operating_point_s_start_values():
    """F = 1000 N at 150 rpm: brake_pressure F / A_piston, disc_speed 150 x 2 pi / 60 rad/s,
    the parameters; a 3 s run at 1 ms with the verdict's outputs."""
    r = TDRunner()
    v, res = TD.run_verdict(r, 1000.0, 150.0, DEFAULT)
    (sv, stop, dt, outs), = r.calls
    assert sv["brake_pressure"] == pytest.approx(1000.0 / DEFAULT.A_piston, rel=1e-12)
    assert sv["disc_speed"] == pytest.approx(150.0 * 2 * math.pi / 60, rel=1e-12)
    assert sv["k2"] == DEFAULT.k2
    assert (stop, dt, outs) == (3.0, 1e-3, ["a_y1", "stuck1", "stuck2"])
    assert res["time"][-1] == pytest.approx(3.0)
    assert v.verdict == "growing" and v.rate == pytest.approx(1.0, rel=1e-6)
    assert v.stick_fraction == 0.0


def test_a_run_passes_its_length_and_output_interval():
    """stop_time and output_interval reach the runner."""
    r = TDRunner()
    TD.run_verdict(r, 500.0, 15.0, DEFAULT, stop_time=2.0, output_interval=5e-4)
    assert r.calls[0][1:3] == (2.0, 5e-4)


def test_either_lining_sticking_late_makes_a_limit_cycle():
    """stuck2 alone set late (stuck1 never): the run is a limit cycle, stick fraction 1/2 of
    the last 0.5 s (the stuck flags are combined with max, not min)."""
    def stuck(t, sv):
        return np.zeros_like(t), (np.arange(t.size) % 2 == 0).astype(float)
    v, _ = TD.run_verdict(TDRunner(rate=lambda sv: 0.0, stuck=stuck), 1000.0, 150.0, DEFAULT)
    assert v.verdict == "limit cycle" and v.stick_fraction == pytest.approx(251 / 501)
    def stuck1(t, sv):
        return (t > 2.6).astype(float), np.zeros_like(t)
    v, _ = TD.run_verdict(TDRunner(rate=lambda sv: 0.0, stuck=stuck1), 1000.0, 150.0, DEFAULT)
    assert v.verdict == "limit cycle"


def test_the_default_rate_threshold_is_the_sweep_s():
    """0.2 1/s is 'growing' against TD_RATE = ln 2 / 5 = 0.139 1/s but 'marginal' for a
    threshold of 0.3 1/s."""
    r = TDRunner(rate=lambda sv: 0.2)
    assert TD.run_verdict(r, 1000.0, 150.0, DEFAULT)[0].verdict == "growing"
    assert TD.run_verdict(r, 1000.0, 150.0, DEFAULT, rate_threshold=0.3)[0].verdict == "marginal"


def test_the_fit_starts_where_asked():
    """Decaying at -2/s until 1 s, then growing at +1/s: fitted from 1 s the run grows at 1/s;
    from the default 0.5 s it does not."""
    class Runner(TDRunner):
        def run(self, sv, **kw):
            res = super().run(sv, **kw)
            t = res["time"]
            res["a_y1"] = 10 * np.exp(np.where(t <= 1.0, -2 * t, -2 + (t - 1))) * np.sin(
                2 * np.pi * F_HZ * t)
            return res
    v, _ = TD.run_verdict(Runner(), 1000.0, 150.0, DEFAULT, fit_start=1.0)
    assert v.rate == pytest.approx(1.0, rel=1e-6)
    v0, _ = TD.run_verdict(Runner(), 1000.0, 150.0, DEFAULT)
    assert v0.rate < 0.9


def test_a_task_is_the_paper_s_3_s_run_at_1_ms_by_default():
    """A task is the paper's 3 s run at 1 ms unless told otherwise."""
    task = TD.TimeDomainTask("a.fmu", 1.0, 2.0, parameters=DEFAULT)
    assert (task.stop_time, task.output_interval) == (3.0, 1e-3)


def _patch_td(monkeypatch, **kw):
    made = []

    def factory(path):
        r = TDRunner(path, **kw)
        made.append(r)
        return r
    monkeypatch.setattr(fmu_module, "FMURunner", factory)
    return made


def test_a_chunk_gives_each_run_s_verdict_rates_and_late_rms(monkeypatch):
    """Late RMS over t >= 2.5 s: 501 samples of a sine of amplitude 10 e^{g t}; for g = 0 it is
    10 sqrt(250 / 501)."""
    made = _patch_td(monkeypatch, rate=lambda sv: 0.0 if sv["disc_speed"] < 10 else -1.0)
    tasks = [TD.TimeDomainTask("td.fmu", 500.0, 15.0, parameters=DEFAULT),
             TD.TimeDomainTask("td.fmu", 800.0, 150.0, 2.0, 5e-4, parameters=DEFAULT)]
    out = TD.run_time_domain_chunk(tasks)
    assert len(made) == 1 and [c[1:3] for c in made[0].calls] == [(3.0, 1e-3), (2.0, 5e-4)]
    a, b = out
    assert (a.F, a.rpm, a.verdict, a.error) == (500.0, 15.0, "marginal", "")
    assert a.rms_late == pytest.approx(10 * math.sqrt(250 / 501), rel=1e-12)
    assert abs(a.td_rate) < 1e-9 and abs(a.late_rate) < 1e-9 and a.stick_fraction == 0.0
    assert (b.F, b.rpm, b.verdict) == (800.0, 150.0, "decaying")
    assert b.td_rate == pytest.approx(-1.0, rel=1e-6) and b.late_rate == pytest.approx(-1.0, rel=1e-6)
    tb = grid(2.0, 5e-4)
    late = sine(tb, 10.0, -1.0)[tb >= 1.5 - 1e-12]
    assert late.size == 1001 and b.rms_late == pytest.approx(math.sqrt(np.mean(late ** 2)), rel=1e-12)


def test_a_chunk_reports_a_late_stick_fraction(monkeypatch):
    """Sticking in the last 0.25 of the final 0.5 s: stick fraction 251/501, a limit cycle."""
    _patch_td(monkeypatch, rate=lambda sv: 0.0,
              stuck=lambda t, sv: ((t >= 2.75).astype(float), np.zeros_like(t)))
    r, = TD.run_time_domain_chunk([TD.TimeDomainTask("td.fmu", 500.0, 15.0, parameters=DEFAULT)])
    assert r.verdict == "limit cycle" and r.stick_fraction == pytest.approx(251 / 501)


def test_a_failed_run_is_a_failed_cell_and_the_chunk_goes_on(monkeypatch):
    """An FMURunError fails that cell (verdict 'failed', nan rates, the message) and the next cell still runs."""
    _patch_td(monkeypatch, fail=lambda sv: sv["disc_speed"] < 10)
    tasks = [TD.TimeDomainTask("td.fmu", 500.0, 15.0, parameters=DEFAULT),
             TD.TimeDomainTask("td.fmu", 500.0, 150.0, parameters=DEFAULT)]
    a, b = TD.run_time_domain_chunk(tasks)
    assert (a.F, a.rpm, a.verdict, a.error) == (500.0, 15.0, "failed", "step failed at t = 1.2 s")
    assert all(math.isnan(x) for x in (a.td_rate, a.late_rate, a.stick_fraction, a.rms_late))
    assert b.verdict == "growing"


def test_a_chunk_refuses_tasks_for_another_fmu(monkeypatch):
    """Tasks of a chunk that name another FMU are refused, not run on the chunk's FMU."""
    _patch_td(monkeypatch)
    tasks = [TD.TimeDomainTask("td.fmu", 500.0, 15.0, parameters=DEFAULT),
             TD.TimeDomainTask("other.fmu", 500.0, 15.0, parameters=DEFAULT)]
    with pytest.raises(UsageError, match="all tasks of a chunk must use the same FMU"):
        TD.run_time_domain_chunk(tasks)


def test_an_empty_chunk_opens_no_fmu(monkeypatch):
    """An empty chunk returns nothing and opens no FMU."""
    made = _patch_td(monkeypatch)
    assert TD.run_time_domain_chunk([]) == [] and made == []


def _grid(p=DEFAULT):
    g = np.array([[-1.0, 0.1], [1.0, 2.0]])
    return StabilityGrid(forces=np.array([300.0, 1000.0]), speeds=np.array([15.0, 150.0]),
                         n_unstable=np.array([[0, 0], [1, 2]]), growth_rate=g,
                         frequency=np.zeros((2, 2)), damping_ratio=np.zeros((2, 2)), parameters=p)


def _rate_by_cell(sv):
    """Growth of the fake runs per (force, speed): cell (15 rpm, 300 N) decays, (150, 300)
    grows, (150, 1000) decays; (15, 1000) grows."""
    F = sv["brake_pressure"] * DEFAULT.A_piston
    rpm = sv["disc_speed"] / RPM
    return {(300, 15): -1.0, (1000, 15): 1.0, (300, 150): 1.0, (1000, 150): -1.0}[
        (round(F), round(rpm))]


def test_the_sweep_compares_every_cell_with_its_eigenvalue_verdict(monkeypatch):
    """Eigen g = -1 (stable), 0.1 (marginal: < ln 2 / 2.5), 1, 2 (unstable) against runs that
    decay, grow, grow, decay: agree, marginal, agree, disagree, in [speed, force] order."""
    made = _patch_td(monkeypatch, rate=_rate_by_cell)
    cmp = TD.time_domain_sweep("td.fmu", p=DEFAULT, grid=_grid(), scheduler="serial",
                               progress=False, stop_time=2.0, output_interval=2e-3)
    assert [(c.rpm, c.F) for c in cmp.cells] == [(15.0, 300.0), (15.0, 1000.0), (150.0, 300.0),
                                                  (150.0, 1000.0)]
    assert [c.eigen for c in cmp.cells] == ["stable", "marginal", "unstable", "unstable"]
    assert [c.td.verdict for c in cmp.cells] == ["decaying", "growing", "growing", "decaying"]
    assert [c.status for c in cmp.cells] == ["agree", "marginal", "agree", "disagree"]
    assert [c.growth_rate for c in cmp.cells] == [-1.0, 0.1, 1.0, 2.0]
    assert [c.n_unstable for c in cmp.cells] == [0, 0, 1, 2]
    assert all(type(c.n_unstable) is int and type(c.rpm) is float for c in cmp.cells)
    assert cmp.stop_time == 2.0 and cmp.output_interval == 2e-3 and cmp.marginal_rate == V.MARGINAL_RATE
    assert {c[1:3] for r in made for c in r.calls} == {(2.0, 2e-3)}
    assert cmp.count("agree") == 2 and cmp.count("marginal") == 1 and cmp.count("disagree") == 1
    assert cmp.disagreements == [cmp.cells[3]]
    assert np.array_equal(cmp.status_array(), [[1, 0], [1, -1]])
    assert cmp.grid is not None and np.array_equal(cmp.grid.growth_rate, _grid().growth_rate)


def test_the_sweep_runs_3_s_at_1_ms_by_default(monkeypatch):
    """The sweep's runs are the paper's 3 s at 1 ms by default."""
    made = _patch_td(monkeypatch, rate=_rate_by_cell)
    cmp = TD.time_domain_sweep("td.fmu", p=DEFAULT, grid=_grid(), scheduler="serial", progress=False)
    assert {c[1:3] for r in made for c in r.calls} == {(3.0, 1e-3)}
    assert (cmp.stop_time, cmp.output_interval) == (3.0, 1e-3)


def test_a_failed_cell_of_the_sweep_disagrees(monkeypatch):
    """A failed run disagrees with its eigenvalue verdict, even in the marginal band."""
    _patch_td(monkeypatch, rate=_rate_by_cell, fail=lambda sv: sv["disc_speed"] < 10)
    cmp = TD.time_domain_sweep(Path("td.fmu"), p=DEFAULT, grid=_grid(), scheduler="serial",
                               progress=False)
    assert [c.status for c in cmp.cells] == ["disagree", "disagree", "agree", "disagree"]


def test_the_sweep_refuses_a_grid_of_another_brake(monkeypatch):
    """A grid evaluated on another parameter set is refused (its eigenvalues are not p's)."""
    _patch_td(monkeypatch)
    with pytest.raises(ValueError, match="the grid was evaluated on another brake than p"):
        TD.time_domain_sweep("td.fmu", p=DEFAULT.with_values(k2=8e5), grid=_grid(),
                             scheduler="serial", progress=False)


def test_the_sweep_runs_the_given_brake_s_parameters(monkeypatch):
    """With a grid of p, the FMU runs get p's parameters (k2 = 8e5), not the defaults."""
    p = DEFAULT.with_values(k2=8e5)
    made = _patch_td(monkeypatch, rate=_rate_by_cell)
    TD.time_domain_sweep("td.fmu", p=p, grid=_grid(p), scheduler="serial", progress=False)
    assert {c[0]["k2"] for r in made for c in r.calls} == {8e5}


def test_the_sweep_evaluates_the_eigenvalues_when_no_grid_is_given(monkeypatch):
    """Without a grid the eigenvalue grid of forces x speeds is computed on p."""
    from harness.analysis import linear

    made = _patch_td(monkeypatch, rate=lambda sv: 1.0)
    cmp = TD.time_domain_sweep("td.fmu", forces=[1000.0], speeds=[150.0, 15.0], p=DEFAULT,
                               scheduler="serial", progress=False)
    assert [(c.rpm, c.F) for c in cmp.cells] == [(150.0, 1000.0), (15.0, 1000.0)]
    expected = [linear.spectrum(1000.0, v, DEFAULT).growth_rate for v in (150.0, 15.0)]
    assert [c.growth_rate for c in cmp.cells] == pytest.approx(expected, rel=1e-12)
    assert cmp.grid.parameters == DEFAULT and sum(len(r.calls) for r in made) == 2


# =========================================================================== written against survivors

def test_a_chunk_refuses_tasks_for_another_fmu_with_the_exact_message(monkeypatch):
    """The refusal says what is wrong, word for word."""
    _patch_td(monkeypatch)
    tasks = [TD.TimeDomainTask("td.fmu", 500.0, 15.0, parameters=DEFAULT),
             TD.TimeDomainTask("other.fmu", 500.0, 15.0, parameters=DEFAULT)]
    with pytest.raises(UsageError) as e:
        TD.run_time_domain_chunk(tasks)
    assert str(e.value) == "all tasks of a chunk must use the same FMU"


def test_the_sweep_s_refusal_of_another_brake_names_the_function():
    """The refusal names time_domain_sweep and the reason, word for word."""
    with pytest.raises(ValueError) as e:
        TD.time_domain_sweep("td.fmu", p=DEFAULT.with_values(k2=8e5), grid=_grid(),
                             scheduler="serial", progress=False)
    assert str(e.value) == "time_domain_sweep: the grid was evaluated on another brake than p"


def test_the_sweep_hands_its_engine_options_to_submit_chunks(monkeypatch):
    """workers, chunk_size, progress and scheduler reach the engine (time_domain_sweep is
    start_time_domain_sweep and its comparison: submit_chunks, one cell a chunk by default);
    the bar says 'time domain'; every task runs the given FMU (as a string path); progress
    is on by default."""
    made = _patch_td(monkeypatch, rate=_rate_by_cell)
    seen = []
    real = engine.submit_chunks

    def spy(func, items, **kw):
        seen.append(dict(kw, func=func, items=list(items)))
        return real(func, items, **dict(kw, scheduler="serial", progress=False))
    monkeypatch.setattr(engine, "submit_chunks", spy)
    TD.time_domain_sweep(Path("/x/td.fmu"), p=DEFAULT, grid=_grid(), workers=3, chunk_size=2,
                         scheduler="dask-local:2", progress=False)
    TD.time_domain_sweep("/x/td.fmu", p=DEFAULT, grid=_grid())
    a, b = seen
    assert a["func"] is TD.run_time_domain_chunk
    assert (a["workers"], a["chunk_size"], a["progress"], a["desc"], a["scheduler"]) == (
        3, 2, False, "time domain", "dask-local:2")
    assert (b["workers"], b["chunk_size"], b["progress"], b["scheduler"]) == (None, 1, True, None)
    assert {t.fmu_path for t in a["items"]} == {"/x/td.fmu"}
    assert {str(r.path) for r in made} == {"/x/td.fmu"}


def test_the_status_array_is_integer_codes(monkeypatch):
    """The status array holds integer codes 1/0/-1 (not floats)."""
    _patch_td(monkeypatch, rate=_rate_by_cell)
    cmp = TD.time_domain_sweep("td.fmu", p=DEFAULT, grid=_grid(), scheduler="serial", progress=False)
    arr = cmp.status_array()
    assert arr.dtype.kind == "i" and arr.shape == (2, 2)


def test_case_run_results_are_float_arrays_even_for_integer_outputs():
    """An FMU integer output (a flag) comes back as float64, so the metrics see floats."""
    class IntRunner(StubRunner):
        def run(self, sv, **kw):
            res = super().run(sv, **kw)
            out = np.zeros(res.size, dtype=[("time", float), ("flag", np.int32)])
            out["time"], out["flag"] = res["time"], 3
            return out
    out = validate._run_one(IntRunner(), _task())
    assert out["flag"].dtype == np.float64 and np.all(out["flag"] == 3.0)


def test_a_single_case_chunk_loads_its_own_fmu(monkeypatch):
    """A one-case chunk loads its FMU from that case (not from a second task)."""
    made = []

    def factory(path):
        made.append(path)
        return StubRunner()
    _patch_runner(monkeypatch, factory)
    out = validate.run_case_chunk([_task()])
    assert made == ["some.fmu"] and "error" not in out[0]


def test_a_result_starting_later_is_still_taken_sample_by_sample():
    """A result from 0.5 s (start_time) with reference times carrying rounding noise: each
    reference time snaps to the sample it is on, not an interpolated neighbour."""
    rng = np.random.default_rng(2)
    t_res = 0.5 + grid(0.2, 5e-4)
    y = rng.normal(size=t_res.size)
    t_ref = t_res[::2] + 2e-7 * rng.uniform(-1, 1, size=t_res[::2].size)
    assert np.array_equal(validate.at_reference_times(t_res, y, t_ref), y[::2])


def test_the_snap_tolerance_is_absolute_in_steps_not_relative_to_the_time():
    """At t near 3 s a 2e-6 s offset (2e-3 steps of 1 ms) is interpolated; a relative time
    tolerance (1e-5 x 3 s = 3e-5 s) would snap it."""
    t_res = grid()
    y = t_res ** 2
    t_ref = t_res[2000:2990] + 2e-6
    out = validate.at_reference_times(t_res, y, t_ref)
    assert np.allclose(out, t_ref ** 2, rtol=1e-9, atol=0)  # y = t^2, interpolated: ~t_ref^2
    assert not np.array_equal(out, y[2000:2990])


@pytest.mark.parametrize("n_out, label, passed", [(60, "warning", True), (300, "warning", False),
                                                  (301, "fail", False)])
def test_the_tube_limits_are_inclusive(n_out, label, passed):
    """On 3000 samples, 60 outside is exactly 0.02 (passes: <= the limit) and 300 exactly 0.1
    (fmpy's 'warning' up to and including 0.1); 301 is a 'fail'."""
    t = grid(2.999)
    assert t.size == 3000
    y = sine(t)
    y[1000:1000 + n_out] = 1e6
    by, _ = judge(make_case("limit_cycle", sine(t), t), t, y)
    assert by["tube"].result == n_out / 3000 and by["tube"].passed is passed
    assert by["tube"].note.endswith(f"label {label}")


def test_a_died_out_check_names_its_case_and_signal_and_the_next_signal_is_judged():
    """First signal died out in the reference, second rings: both judged, the died-out check
    carries the case and signal names."""
    t = grid()
    ref = np.zeros(len(t), dtype=[("time", float), ("a_x1", float), ("a_y1", float)])
    ref["time"], ref["a_x1"], ref["a_y1"] = t, _died(t), sine(t)
    record = {"name": "two", "kind": "limit_cycle", "stop_time": 3.0, "signals": ["a_x1", "a_y1"],
              "windows": WINDOWS}
    case = LoadedCase(folder=None, record=record, reference=ref, inputs=None)
    checks = validate.judge_case(case, {"time": t, "a_x1": _died(t), "a_y1": sine(t)}, TOL)
    assert [(c.case, c.signal, c.metric) for c in checks] == [
        ("two", "a_x1", "tube"), ("two", "a_x1", "nrmse"), ("two", "a_x1", "rms_final"),
        ("two", "a_y1", "tube"), ("two", "a_y1", "nrmse"), ("two", "a_y1", "rms_final"),
        ("two", "a_y1", "frequency"), ("two", "a_y1", "growth_rate")]
    assert all(c.passed for c in checks)


def test_an_override_value_holding_an_equals_sign_is_refused():
    """'k2=1=2': the name is up to the first '=', so the value '1=2' is not a number (it must
    not set a variable named 'k2=1')."""
    with pytest.raises(validate.UnusableInput) as e:
        validate.parse_overrides(["k2=1=2"])
    assert str(e.value) == "--set 'k2=1=2': '1=2' is not a number"


def _rows(out):
    return [l for l in out.splitlines() if l.startswith("│")]


def test_the_table_has_case_and_signal_columns_with_right_aligned_numbers():
    """Columns case and signal, numbers right-aligned, the case shown once per group, a run row spanning the metrics."""
    out = _plain(_print(_report()))
    head = next(l for l in out.splitlines() if "case" in l and "signal" in l)
    assert re.match(r"┃ case\s+┃ signal\s+┃", head)
    rows = _rows(out)
    assert re.match(r"│ c1\s+│ a_y1\s+│\s+0 │\s+0\.0123 │\s+died out │\s+n/a │\s+n/a │$", rows[0])
    assert re.match(r"│\s+│ y1\s+│\s+n/a │\s+0\.002 │", rows[1])  # case shown once, blank after
    assert re.match(r"│ c2\s+│ \*\s+│ RUN FAILED: solver \[bold\]diverged\[/bold\]", rows[2])
    assert len(rows) == 3


def test_the_table_goes_on_after_a_failed_run():
    """A failed run's row does not end the table: the next case's rows follow."""
    rep = _report()
    rep.checks = rep.checks[4:] + rep.checks[:4]  # the run failure first
    rows = _rows(_plain(_print(rep)))
    assert rows[0].startswith("│ c2 ") and rows[1].startswith("│ c1 ") and len(rows) == 3


def test_names_and_numbers_are_not_wrapped_in_a_narrow_table():
    """A long case name at 90 columns is cut to one line, not wrapped over several."""
    checks = [_check("paper_150rpm_1000N_long_case_name", "a_y1_long_signal", "nrmse", False,
                     result=0.0123, error=0.0123),
              _check("paper_150rpm_1000N_long_case_name", "a_y1_long_signal", "tube", True,
                     result=0.0123, error=0.0123)]
    rep = validate.Report("f.fmu", "r", {}, ["x"], checks=checks, tolerances=TOL)
    from rich.console import Console

    buf = io.StringIO()
    validate.print_report(rep, console=Console(file=buf, width=90))
    rows = _rows(buf.getvalue())
    assert len(rows) == 1 and "paper_150rpm" in rows[0]


def test_the_title_is_the_fmu_alone_without_overrides():
    """Without overrides the title is 'validate <fmu>' and nothing more."""
    rep = validate.Report("f.fmu", "r", {}, ["c"], checks=[_check()], tolerances=TOL)
    title = _plain(_print(rep)).splitlines()[0]
    assert title.strip() == "validate f.fmu"


def test_the_report_explains_its_errors():
    """The footnote says what each error cell means (wrapped as the console's width wants)."""
    out = " ".join(_plain(_print(_report())).split())
    assert ("errors: tube = fraction outside fmpy's band; nrmse, rms_final, frequency relative; "
            "growth rate absolute. 'died out': the reference signal has decayed below the "
            "negligible level and so has the result; 'at rest': the reference signal is 0 "
            "throughout and so is the result; n/a: not compared then.") in out


def test_a_run_failure_line_is_not_highlighted_and_the_list_goes_on():
    """The run's reason is printed plain (no number/quote highlighting), then the next failure."""
    rep = validate.Report("f.fmu", "r", {}, ["c2", "c"], tolerances=TOL, checks=[
        _check("c2", "*", "run", False, result=None, error=None, note="exit code -11 'x'"),
        _check("c", "a_y1", "nrmse", False, reference=0.5)])
    raw = _print(rep)
    line = next(l for l in raw.splitlines() if "exit code" in l and "RUN FAILED" not in l)
    assert line.endswith(": exit code -11 'x'") and "\x1b" not in line.split("fail\x1b[0m")[1]
    assert "fail c a_y1 nrmse: result 0.001, reference 0.5, error 0.001 > 0.003" in _plain(raw)


def test_twenty_one_failures_show_twenty_and_one_more():
    """21 failures: 20 listed and '... and 1 more' (the cut is at 20)."""
    checks = [_check(signal=f"s{k:02d}", passed=False) for k in range(21)]
    rep = validate.Report("f.fmu", "r", {}, ["c"], checks=checks, tolerances=TOL)
    assert "  ... and 1 more (see the JSON summary)" in _plain(_print(rep))


def test_on_a_terminal_the_report_uses_the_terminal_width(monkeypatch, capsys):
    """On a terminal of 100 columns the report is 100 wide, not the 140 used for files."""
    from rich import console as rc

    monkeypatch.setattr(rc.Console, "is_terminal", property(lambda self: True))
    monkeypatch.setenv("COLUMNS", "100")
    rep = validate.Report("f.fmu", "r", {}, ["c"], checks=[_check(signal="s" * 200, passed=False)],
                          tolerances=TOL)
    validate.print_report(rep)
    out = _plain(capsys.readouterr().out)
    assert max(len(l) for l in out.splitlines()) == 100


def test_the_junit_file_closes_each_testcase_and_suite_on_its_own_line(tmp_path):
    """Each testcase and testsuite is closed on its own line."""
    rep = _report()
    validate.write_junit(rep, tmp_path / "j.xml")
    lines = (tmp_path / "j.xml").read_text().splitlines()
    assert lines.count("    </testcase>") == 5 and lines.count("  </testsuite>") == 2
    assert lines[-1] == "</testsuites>"


def test_a_zero_tolerance_passes_an_identical_result():
    """Tolerance 0 (accepted by the table) means 'exactly equal': an identical result passes
    every check (error 0 <= 0), a result 1e-12 off fails nrmse and rms_final."""
    t = grid()
    case = make_case("transient", sine(t, 1.0, 0.1), t)
    zero = tol_with(tube=0, nrmse=0, rms_final=0, frequency=0, growth_rate=0)
    by, checks = judge(case, t, sine(t, 1.0, 0.1), zero)
    assert all(c.passed and c.error == 0.0 for c in checks) and len(checks) == 5
    by, _ = judge(case, t, (1 + 1e-12) * sine(t, 1.0, 0.1), zero)
    assert not by["nrmse"].passed and not by["rms_final"].passed and by["tube"].passed


def test_a_reference_at_rest_needs_a_result_at_rest_and_is_not_fitted():
    """A signal that is 0 throughout in the reference (xc = xd = 0 of a symmetric brake): an
    identical result passes (it failed growth_rate on the nan fit of zeros) with one late check;
    a result that is not 0 somewhere fails it, however small."""
    t = grid()
    zeros = np.zeros_like(t)
    case = make_case("limit_cycle", zeros, t)
    by, checks = judge(case, t, zeros.copy())
    assert [c.metric for c in checks] == ["tube", "nrmse", "rms_final"]
    c = by["rms_final"]
    assert c.passed and c.result == 0.0 and c.tolerance == 0.0 and c.error is None
    assert c.note == "at rest: the reference is 0 throughout; so must the result be"
    tiny = zeros.copy()
    tiny[10] = 1e-12  # early: the final RMS stays 0, but the result is not at rest
    by, _ = judge(case, t, tiny)
    assert not by["rms_final"].passed


def test_an_at_rest_check_names_its_case_signal_and_reference_and_the_next_signal_is_judged():
    """Two signals: a_y1 at rest (0 throughout in the reference), then x1 ringing. The at-rest
    check carries the case, the signal and the reference's final RMS (0), and x1 still gets its
    own checks (the at-rest branch must go on to the next signal, not end the case)."""
    t = grid()
    case = make_case("limit_cycle", np.zeros_like(t), t, signals=("a_y1", "x1"), name="rest")
    case.reference["x1"] = sine(t)
    run = {"time": t, "a_y1": np.zeros_like(t), "x1": sine(t)}
    checks = validate.judge_case(case, run, TOL)
    rest = [c for c in checks if c.signal == "a_y1" and c.metric == "rms_final"]
    assert len(rest) == 1 and rest[0].case == "rest" and rest[0].reference == 0.0
    assert [c.metric for c in checks if c.signal == "x1"] == [
        "tube", "nrmse", "rms_final", "frequency", "growth_rate"]
    assert all(c.case == "rest" for c in checks) and all(c.passed for c in checks)


def test_the_table_says_at_rest_for_an_at_rest_check_and_died_out_for_a_died_out_one():
    """The error cell of a late check without an error reads 'at rest' where the reference is
    0 throughout and 'died out' where it decayed (the two rules are told apart)."""
    checks = [_check("c1", "a_y1", "rms_final", True, result=0.0, reference=0.0, error=None,
                     tolerance=0.0, note="at rest: the reference is 0 throughout; so must the result be"),
              _check("c1", "x1", "rms_final", True, result=0.0, reference=0.0, error=None,
                     tolerance=0.1, note="died out: final RMS must stay below 0.1 (0.001 x peak)")]
    rep = validate.Report("f.fmu", "ref", {}, ["c1"], checks=checks, tolerances=TOL)
    rows = {}
    for line in _plain(_print(rep)).splitlines():
        cells = [c.strip() for c in line.split("│")[1:-1]]
        if len(cells) == 7 and cells[1] in ("a_y1", "x1"):
            rows[cells[1]] = cells
    assert rows["a_y1"][0] == "c1" and rows["a_y1"][4] == "at rest" and rows["x1"][4] == "died out"
