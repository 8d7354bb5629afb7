"""Slip score of the modules outside the mutated core: plant one-line slips, run their tests.

    python benchmarks/slip_score.py [--only NAME ...] [--native] [--list]

The physics core is mutation-tested with mutmut (benchmarks/mutation_score.py, docs/mutation.md).
The modules around it (the FMI adapter, validate, calibration, uncertainty, braking, the time-
domain verdict, operating points, parameter sets, units, the result staging) need the FMU
tier, minutes per mutant under mutmut; here a fixed table of hand-made slips, each a wrong
answer a user would get, is planted one at a time in a private copy of the checkout (never in
the working tree), and the tests that guard that code are run against it. A slip is killed
when those tests fail. Prints one line per slip and the score; exit status 0 when every slip
is killed, 1 when one survives (each survivor is a missing test: docs/mutation.md).
"""
from __future__ import annotations

import argparse
import os
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]

#: (name, file, text, slip, tests): text occurs exactly once in file and becomes slip
SLIPS = [
    # the FMI adapter
    ("stuck2 from lining 1", "fmu_src/DiscBrake7DOF.py",
     "ints[self._vr_stuck2] = 1 if mode2 == _STICK", "ints[self._vr_stuck2] = 1 if mode1 == _STICK",
     ["tests/test_user_slips.py::test_each_stuck_flag_is_its_own_lining_s"]),
    ("clamp force not refreshed with the pressure", "fmu_src/DiscBrake7DOF.py",
     "if pressure != last[0] or p is not last[1]:", "if p is not last[1]:",
     ["tests/test_fmu.py::test_live_stability_is_formed_when_read",
      "tests/test_reference.py", "tests/test_validate.py::test_unperturbed_fmu_passes_full_set"]),
    ("a NaN accepted by a setter", "fmu_src/fmi_slave.py",
     "if not math.isfinite(value):", "if False:",
     ["tests/test_fmu.py::test_non_finite_input_is_an_fmi_error_naming_the_input"]),
    # the time-domain verdict
    ("the verdict reads stuck1 only", "harness/analysis/time_domain.py",
     'stuck = np.maximum(res["stuck1"], res["stuck2"])', 'stuck = res["stuck1"]',
     ["tests/test_user_slips.py::test_the_time_domain_verdict_sees_either_lining_stick"]),
    ("a failed run agrees", "harness/analysis/verdict.py",
     '    if td == "failed":\n        return "disagree"', '    if td == "failed":\n        return "agree"',
     ["tests/test_stability.py", "tests/test_engine.py"]),
    # validate
    ("a decaying case judged early only", "harness/validation/validate.py",
     "        pw = (0.0, stop)", '        pw = tuple(windows["early"])',
     ["tests/test_user_slips.py::test_a_decaying_case_is_compared_over_the_whole_run"]),
    ("died out decided from the result", "harness/validation/validate.py",
     'if m_ref["rms_final"] < floor:', 'if m_res["rms_final"] < floor:',
     ["tests/test_user_slips.py::test_died_out_is_decided_by_the_reference"]),
    ("a died-out signal never checked", "harness/validation/validate.py",
     'ok = bool(m_res["rms_final"] < floor)', "ok = True",
     ["tests/test_user_slips.py::test_died_out_is_decided_by_the_reference"]),
    ("growth tolerance relative", "harness/validation/validate.py",
     '("growth_rate", "max_abs", False)', '("growth_rate", "max_abs", True)',
     ["tests/test_user_slips.py::test_the_growth_rate_tolerance_is_in_1_per_s"]),
    # calibration
    ("a frequency matched in Hz", "harness/analysis/calibration.py",
     "<= frequency_tolerance * obs[i].frequency)", "<= frequency_tolerance)",
     ["tests/test_user_slips.py::test_a_frequency_match_is_relative"]),
    ("no force unstable counted as a margin of 0", "harness/analysis/calibration.py",
     "    if math.isinf(F_crit):\n        return -1.0", "    if math.isinf(F_crit):\n        return 0.0",
     ["tests/test_user_slips.py::test_a_quiet_observation_where_nothing_squeals_is_matched"]),
    # uncertainty
    ("covariance read by position", "harness/analysis/uncertainty.py",
     "idx = [names.index(n) for n in keep]", "idx = list(range(len(keep)))",
     ["tests/test_user_slips.py::test_a_covariance_in_another_name_order_is_read_by_name"]),
    # braking
    ("the stop's clamp force from the paper's piston", "harness/analysis/braking.py",
     "    F = units.force_from_pressure(pressure, p)\n    lin", "    F = pressure * 3.6e-4\n    lin",
     ["tests/test_user_slips.py::test_the_stop_s_clamp_force_is_the_user_s_piston"]),
    # operating point and parameters
    ("the parameters= base ignored", "harness/operating_point.py",
     "        p = parameters_from(physics, PAPER if parameters is None else parameters)",
     "        p = parameters_from(physics, PAPER)",
     ["tests/test_user_slips.py::test_the_parameters_base_is_kept"]),
    ("start values only of changed parameters", "harness/operating_point.py",
     "    return {f.name: float(getattr(p, f.name)) for f in fields(Parameters)}\n",
     "    return {f.name: float(getattr(p, f.name)) for f in fields(Parameters)\n"
     "            if getattr(p, f.name) != getattr(PAPER, f.name)}\n",
     ["tests/test_no_silent_wrong_answer.py::test_start_values_carry_the_whole_brake"]),
    ("a .ssv wins over --set", "harness/brake.py",
     "    if given:\n        layers.append((\"--set\", given))",
     "    if given:\n        layers.insert(0, (\"--set\", given))",
     ["tests/test_user_slips.py::test_set_wins_over_the_parameter_set"]),
    ("the --fmu build's brake ignored", "harness/brake.py",
     "    return fmu_brake(path), Build.read(path)",
     "    from harness.paper import PARAMETERS\n    return PARAMETERS, Build.read(path)",
     ["tests/test_no_silent_wrong_answer.py::test_a_baked_fmu_is_analysed_as_the_brake_it_carries"]),
    ("vehicle's critical speed of the paper's brake", "harness/simulation/closed_loop.py",
     "critical_speed(units.force_from_pressure(pressure, p), p=p)",
     "critical_speed(units.force_from_pressure(pressure, p))",
     ["tests/test_no_silent_wrong_answer.py::test_vehicle_critical_speed_is_that_of_the_user_s_brake"]),
    # units at the edge
    ("a pressure grid not held to the plausible range", "harness/options.py",
     '"pressures": ("pressure", "MPa", "--pressures"),', "",
     ["tests/test_no_silent_wrong_answer.py::test_values_in_the_wrong_unit_are_refused"]),
    ("CSV columns not held to the plausible range", "harness/units.py",
     "        check_plausible(name, cols[name], declared[name], str(path))", "        pass",
     ["tests/test_no_silent_wrong_answer.py", "tests/test_cli.py"]),
    ("kPa read as Pa", "harness/units.py", '"kPa": 1e3, "bar": 1e5, "MPa": MPA}),',
     '"kPa": 1.0, "bar": 1e5, "MPa": MPA}),',
     ["tests/test_user_slips.py::test_kpa_and_bar_columns_are_converted"]),
    ("a decimal comma read as a separator", "harness/units.py",
     "            if decimal_comma and \",\" in cell and \".\" not in cell:", "            if False:",
     ["tests/test_no_silent_wrong_answer.py::test_spreadsheet_csvs_are_read"]),
    # whole or absent
    ("an interrupted run committed", "harness/cli.py",
     "        # an error or an interrupt: what this run staged goes, earlier results stay as they were\n"
     "        staging.discard(getattr(args, \"_stages\", ()))",
     "        staging.commit(getattr(args, \"_stages\", ()))",
     ["tests/test_no_silent_wrong_answer.py::test_a_run_that_does_not_finish_leaves_the_folder_as_it_was"]),
    ("an earlier run's files kept beside the new ones", "harness/presentation/staging.py",
     "        if name not in entries:\n            _remove(d / name)",
     "        if False:\n            _remove(d / name)",
     ["tests/test_user_slips.py::test_an_earlier_run_s_files_go_when_the_user_s_files_stay"]),
    ("the manifest of a whole run not written", "harness/presentation/staging.py",
     "    _write_manifest(d, entries, verb, record)\n", "\n",
     ["tests/test_no_silent_wrong_answer.py::test_the_user_s_own_files_in_the_folder_stay"]),
    ("the user's own files removed", "harness/presentation/staging.py",
     "    if old is not None and set(present) <= set(old) or not present:", "    if True:",
     ["tests/test_no_silent_wrong_answer.py::test_the_user_s_own_files_in_the_folder_stay"]),
    ("zero speed judged on the sliding limit", "harness/analysis/linear.py",
     "    if is_stuck(float(F), Omega):\n        n = len(physics.COORDINATES)",
     "    if False:\n        n = len(physics.COORDINATES)",
     ["tests/test_no_silent_wrong_answer.py::test_zero_speed_is_one_answer"]),
]


# --------------------------------------------------------------------------- the native C
# issue 24 s.5: one-line slips in the native twin's C (fmu_src/native/: the model, the instance,
# the live eigenvalues, the shared FMI plumbing nat_fmi.h and FMI 2.0 layer nat_fmi2.c, the
# quarter vehicle) and in what the generator and the build write into it; each run builds the
# twin from the slipped copy. No slip in the FMI 3.0 layer (fmi3_cs.c) yet.
_N = "tests/test_native.py::"
_ASYM = _N + "test_every_output_of_the_twin_is_the_pythonfmu_fmus_on_an_asymmetric_brake"
_RAND = _N + "test_twin_agrees_with_pythonfmu_at_random_operating_points"
_REF = _N + "test_twin_agrees_with_pythonfmu_on_every_reference_case"
_REFUSED = _N + "test_bad_input_is_refused_as_the_pythonfmu_fmu_refuses_it[native]"
_UNCHANGED = _N + "test_twins_refusals_change_nothing"
_ROLLBACK = _N + "test_twin_rollback_and_serialized_state_repeat_a_run_bit_for_bit"
_LIVE = _N + "test_live_stability_agrees_with_stability_py"
_GEN = _N + "test_generated_equations_agree_with_physics_at_random_brakes"
_EVENTS = _N + "test_stick_slip_event_times_agree_with_stepper"
_HOST = "tests/test_native_hostile.py::"
_H2 = "[fmi2]"
_VEH = "tests/test_native_vehicle.py::"
_VEHH = "tests/test_native_vehicle_hostile.py::"
_INST, _MODEL, _STAB = "fmu_src/native/dbk_instance.c", "fmu_src/native/dbk_model.c", "fmu_src/native/dbk_stability.c"
_FMI, _FMI2, _QV = "fmu_src/native/nat_fmi.h", "fmu_src/native/nat_fmi2.c", "fmu_src/native/vehicle/qv_instance.c"
_FMI3 = "fmu_src/native/nat_fmi3.c"
_CODEGEN, _BUILD = "harness/building/native_codegen.py", "harness/building/native_build.py"

NATIVE_SLIPS = [
    # the brake twin's instance: outputs, live eigenvalues, FMU state
    ("C: brake_torque from lining 1's friction twice", _INST,
     "gen_brake_torque(&c->model.p, row[21], row[22], &torque);",
     "gen_brake_torque(&c->model.p, row[21], row[21], &torque);", [_ASYM]),
    ("C: stuck2 from lining 1's mode", _INST,
     "c->ints[DBK_VR_STUCK2] = c->model.modes[1] == DBK_STICK",
     "c->ints[DBK_VR_STUCK2] = c->model.modes[0] == DBK_STICK", [_ASYM, _REF]),
    ("C: live eigenvalues not recomputed when only the disc speed changes", _INST,
     "if (!c->have_stab || c->stab_F != F || c->stab_Omega != Omega) {",
     "if (!c->have_stab || c->stab_F != F) {", [_ASYM]),
    ("C: a non-finite output published with OK", _INST,
     "    if (z0 + z1 + z2 != 0.0) return -1;", "    (void)(z0 + z1 + z2);",
     [_HOST + "test_a_read_or_a_step_that_would_give_a_non_finite_number_is_an_error" + _H2]),
    ("C: an input set between steps leaves the outputs stale", _INST,
     "        if (dbk_vars[vr[i]].causality == 'i') in->core.dirty = 1;", "", [_ASYM, _UNCHANGED]),
    # the brake twin's model
    ("C: mu2 reports lining 1's coefficient", _MODEL,
     "mu2 = fabs(rep[4]) / F;", "mu2 = fabs(rep[3]) / F;", [_ASYM]),
    ("C: xc and xd swapped in the output row", _MODEL,
     "y[0], y[1], y[2], x[0], x[1], x[2], x[3],", "y[0], y[1], y[2], x[0], x[1], x[3], x[2],", [_ASYM]),
    ("C: mu2 of a released brake from lining 1's speed", _MODEL,
     "gen_stribeck_mu(&m->p, Omega - m->y[4] / m->p.R_E, &mu2);",
     "gen_stribeck_mu(&m->p, Omega - m->y[3] / m->p.R_E, &mu2);", [_ASYM, _RAND]),
    ("C: lining modes not refreshed for a read after an input change", _MODEL,
     "if (!m->have_last || F != m->last_F || Omega != m->last_Omega) dbk_refresh_modes(m, F, Omega);",
     "if (!m->have_last) dbk_refresh_modes(m, F, Omega);",
     [_N + "test_a_stuck_lining_read_after_the_disc_sped_up_slides_in_both_builds", _ASYM]),
    ("C: a sticking lining not put at the disc speed", _MODEL,
     "            y[3 + i] = V;", "            (void)V;", [_EVENTS, _REF]),
    ("C: the step bound ten times too high", _MODEL,
     "if (!(n_sub <= DBK_MAX_SUBSTEPS)) return -1;", "if (!(n_sub <= 10.0 * DBK_MAX_SUBSTEPS)) return -1;",
     [_HOST + "test_one_dostep_has_a_bounded_work_and_a_longer_step_is_refused_changing_nothing" + _H2]),
    ("C: a parameter that must be > 0 accepts 0", _MODEL,
     "if (positive[i] ? !(v > 0.0) : !(v >= 0.0)) {", "if (!(v >= 0.0)) {", [_REFUSED]),
    ("C: max_step up to twice the RK4 stability limit accepted", _MODEL,
     "    if (max_step > limit) {", "    if (max_step > 2.0 * limit) {", [_REFUSED]),
    ("C: a non-finite state after a step kept", _MODEL,
     "    if (check - check != 0.0) {", "    if (0 && check - check != 0.0) {",
     [_HOST + "test_after_a_failed_step_only_reads_reset_and_fmu_states_are_allowed" + _H2]),
    # the live eigenvalues
    ("C: growth below ZERO_TOL counted unstable", _STAB,
     "if (wr[i] > DBK_ZERO_TOL) count++;", "if (wr[i] > 0.0) count++;", [_LIVE, _ASYM]),
    ("C: unstable_frequency in rad/s", _STAB,
     "fabs(wi[top]) / (2.0 * 3.141592653589793)", "fabs(wi[top])", [_LIVE]),
    ("C: a stuck brake's eigenvalues with the linings free", _STAB,
     "int stuck = Omega == 0.0 && F > 0.0;", "int stuck = 0;", [_LIVE]),
    # the shared FMI plumbing (nat_fmi.h) and FMI 2.0 layer (nat_fmi2.c)
    ("C: value reference n_vars accepted", _FMI,
     "if (vr[i] >= n_vars) NAT_FAIL(", "if (vr[i] > n_vars) NAT_FAIL(", [_UNCHANGED]),
    ("C: a variable set after terminate", _FMI,
     '    if (phase == NAT_TERMINATED)\n        return nat_is_fmi3(what) ? "cannot be set after fmi3Terminate" : "cannot be set after fmi2Terminate";\n',
     "", [_UNCHANGED]),
    ("C: exit of initialization without its enter", _FMI,
     "    if (phase != NAT_INIT) NAT_FAIL(h, \"%s called in %s\", what, nat_phase_name[phase]);",
     "    if (phase != NAT_INIT && phase != NAT_INSTANTIATED) NAT_FAIL(h, \"%s called in %s\", what, nat_phase_name[phase]);",
     [_VEHH + "test_exit_of_initialization_mode_needs_its_enter"]),
    ("C: a communication point off by 1e-4 relative accepted", _FMI,
     "#define NAT_TIME_TOL 1e-9", "#define NAT_TIME_TOL 1e-4",
     [_HOST + "test_a_communication_point_that_is_not_the_fmus_time_is_refused_changing_nothing" + _H2]),
    ("C: an FMU state restores the model, not the instance", _FMI2,
     "    in->core = ((const NAT_SAVED *)state)->core;",
     "    in->core.model = ((const NAT_SAVED *)state)->core.model;", [_ROLLBACK, _ASYM]),
    ("C: reset keeps the instance", _FMI2,
     "fmi2Status fmi2Reset(fmi2Component c) {\n    NAT_IN(c);\n    nat_model_load_starts(&in->core);",
     "fmi2Status fmi2Reset(fmi2Component c) {\n    NAT_IN(c);\n    (void)in;",
     [_HOST + "test_after_a_failed_step_only_reads_reset_and_fmu_states_are_allowed" + _H2]),
    ("C: the start time ignored", _FMI2,
     "    in->core.t_start = startTime;\n", "",
     [_HOST + "test_a_communication_point_that_is_not_the_fmus_time_is_refused_changing_nothing" + _H2]),
    ("C: another build's GUID instantiated", _FMI2,
     "if (!fmuGUID || strcmp(fmuGUID, NAT_GUID) != 0) {", "if (!fmuGUID) {",
     [_ROLLBACK, _HOST + "test_an_instance_for_another_builds_guid_is_refused"]),
    # FMI 3.0 (nat_fmi3.c, the layer of every native model's FMI 3.0 build)
    ("C FMI 3.0: lastSuccessfulTime the host's point, not the FMU's time", _FMI3,
     "        *lastSuccessfulTime = nat_model_time(in);",
     "        *lastSuccessfulTime = currentCommunicationPoint + communicationStepSize;",
     [_HOST + "test_fmi3_time_starts_at_the_start_time_of_initialization"]),
    ("C FMI 3.0: an FMU state set restores nothing", _FMI3,
     "    in->core = ((const NAT_SAVED *)state)->core;\n    return fmi3OK;", "    return fmi3OK;",
     [_N + "test_fmi3_rollback_and_serialized_state_repeat_a_run_bit_for_bit"]),
    # the quarter vehicle
    ("C vehicle: the stop's last distance counted twice", _QV,
     "m->distance += 0.5 * omega0 * r * t_stop;", "m->distance += omega0 * r * t_stop;",
     [_VEH + "test_c_equations_agree_with_quarter_vehicle_py"]),
    ("C vehicle: the line pressure without lag stale until the next step", _QV,
     "return m->tau_hydraulic == 0.0 ? fmax(driver_pressure, 0.0) : m->pressure;",
     "(void)driver_pressure; return m->pressure;",
     [_VEH + "test_outputs_read_after_an_input_change_are_the_pythonfmu_vehicles",
      _VEH + "test_c_equations_agree_with_quarter_vehicle_py"]),
    ("C vehicle: a non-finite output published with OK", _QV,
     "    if (!nat_all_finite(row, 6)) return -1;\n", "",
     [_VEHH + "test_a_step_to_a_non_finite_tyre_force_is_an_error_and_the_error_state_holds"]),
    ("C vehicle: a zero step accepted", _FMI,
     "if (!(0.0 < step && step < INFINITY))", "if (!(0.0 <= step && step < INFINITY))",
     [_VEH + "test_bad_input_is_refused_as_the_pythonfmu_vehicle_refuses_it[native]"]),
    # what the generator and the build write
    ("gen: a constant minus a number emitted reversed", _CODEGEN,
     'def __rsub__(self, o): return self._op(o, "-", self)', 'def __rsub__(self, o): return self._op(self, "-", o)',
     [_GEN]),
    ("gen: the RK4 table with the linings' modes swapped", _CODEGEN,
     'rows = [f"gen_{kind}_{e}{a}{b}" for e in "ep"', 'rows = [f"gen_{kind}_{e}{b}{a}" for e in "ep"',
     [_EVENTS, _REF]),
    ("build: every parameter may be 0", _BUILD,
     '", ".join(map(str, positive)) + "};")', '", ".join("0" for _ in positive) + "};")', [_REFUSED]),
    ("build: unstable_frequency of a stable brake reported", _BUILD,
     "only_unstable = 1 if stable[2] == 0.0 else 0", "only_unstable = 0",
     [_LIVE, _N + "test_live_stability_rules_are_read_from_stability_py"]),
    ("build: a baked setting ignored", _BUILD,
     "values.update({n: baked.get(n, s[2]) for n, s in interface.SETTINGS.items()})",
     "values.update({n: s[2] for n, s in interface.SETTINGS.items()})",
     [_N + "test_baked_parameter_set_becomes_the_twins_start_values"]),
]
SLIPS += NATIVE_SLIPS


def _copy(dest: Path) -> None:
    ignore = shutil.ignore_patterns(".venv", ".git", "__pycache__", "*.pyc", "build", "mutants",
                                    "artifacts")
    shutil.copytree(ROOT, dest, ignore=ignore)
    shutil.copytree(ROOT / "artifacts" / "reference", dest / "artifacts" / "reference")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--only", nargs="*", default=None, help="run the slips whose name contains one of these")
    ap.add_argument("--list", action="store_true", help="list the slips and exit")
    ap.add_argument("--native", action="store_true", help="only the slips in the native C (issue 24 s.5)")
    args = ap.parse_args(argv)
    slips = [s for s in (NATIVE_SLIPS if args.native else SLIPS)
             if not args.only or any(o in s[0] for o in args.only)]
    if args.list:
        for name, f, *_ in slips:
            print(f"{name:50s} {f}")
        return 0
    killed = stillborn = stale = 0
    with tempfile.TemporaryDirectory(prefix="slip_score_") as tmp:
        copy = Path(tmp) / "tree"
        _copy(copy)
        env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(copy), str(copy / "fmu_src")]),
               "DISCBRAKE_ARTIFACTS": str(Path(tmp) / "artifacts")}
        # the baseline: every named test passes in the copy with no slip planted (else a slip
        # would count as killed by a test that fails anyway)
        named = sorted({t for *_, tests in slips for t in tests})
        r = subprocess.run([sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider", *named],
                           cwd=copy, env=env, capture_output=True, text=True, timeout=3600)
        if r.returncode != 0:
            print(f"the named tests fail with no slip planted (exit {r.returncode}): fix them first\n"
                  f"{r.stdout[-3000:]}{r.stderr[-1000:]}")
            return 3
        print(f"baseline: the {len(named)} named tests pass with no slip planted", flush=True)
        for name, rel, text, slip, tests in slips:
            path = copy / rel
            original = path.read_text()
            if original.count(text) != 1:
                print(f"STALE    {name}: the line is no longer in {rel} (update the table)")
                stale += 1
                continue
            path.write_text(original.replace(text, slip))
            t0 = time.perf_counter()
            try:
                r = subprocess.run([sys.executable, "-m", "pytest", "-q", "-x", "-p", "no:cacheprovider",
                                    *tests], cwd=copy, env=env, capture_output=True, text=True,
                                   timeout=900)
                if r.returncode == 4:  # pytest's usage error (a test id that no longer exists): no verdict
                    print(f"UNUSABLE {name}: pytest could not run {tests} (update the table)\n"
                          f"{r.stdout[-500:]}{r.stderr[-500:]}", flush=True)
                    stale += 1
                    continue
                dead = r.returncode not in (0, 5)
                # a C slip the compiler refuses (-Werror) was killed by no test: not counted
                unborn = dead and "failed:\n" in r.stdout and "-Werror" in r.stdout and "error:" in r.stdout
            except subprocess.TimeoutExpired:
                dead, unborn = True, False
            finally:
                path.write_text(original)
            if unborn:
                stillborn += 1
                print(f"STILLBORN {name} ({rel}): does not compile, fix the slip", flush=True)
                continue
            killed += dead
            print(f"{'killed  ' if dead else 'SURVIVED'} {name} ({rel}, {time.perf_counter() - t0:.0f} s)",
                  flush=True)
    n = len(slips) - stillborn - stale
    print(f"slip score: {killed} of {n} killed ({100.0 * killed / max(1, n):.0f} %)"
          + (f", {stillborn} did not compile" if stillborn else "")
          + (f", {stale} stale or unusable (not counted)" if stale else ""))
    return 0 if killed == n and not stillborn and not stale else 1


if __name__ == "__main__":
    sys.exit(main())
