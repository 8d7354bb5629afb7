"""Slip score of the modules outside the mutated core: plant one-line slips, run their tests.

    python benchmarks/slip_score.py [--only NAME ...] [--list]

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
      "tests/test_reference.py", "tests/test_validate.py::test_every_reference_case_passes"]),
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
    ("a .ssv wins over --set", "harness/options.py",
     "    for name, value in getattr(args, \"overrides\", None) or ():\n        out[name] = value",
     "    for name, value in getattr(args, \"overrides\", None) or ():\n        out.setdefault(name, value)",
     ["tests/test_user_slips.py::test_set_wins_over_the_parameter_set"]),
    ("the --fmu build's brake ignored", "harness/options.py",
     "    return fmu_brake(fmu_path(args, build=False))", "    return PARAMETERS",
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
     "    _write_manifest(d, entries, verb)\n", "\n",
     ["tests/test_no_silent_wrong_answer.py::test_the_user_s_own_files_in_the_folder_stay"]),
    ("the user's own files removed", "harness/presentation/staging.py",
     "    if old is not None and set(present) <= set(old) or not present:", "    if True:",
     ["tests/test_no_silent_wrong_answer.py::test_the_user_s_own_files_in_the_folder_stay"]),
    ("zero speed judged on the sliding limit", "harness/analysis/linear.py",
     "    lam = stuck_eigenvalues(F, p) if is_stuck(F, Omega) else eigenvalues(F, Omega, p)",
     "    lam = eigenvalues(F, Omega, p)",
     ["tests/test_no_silent_wrong_answer.py::test_zero_speed_is_one_answer"]),
]


def _copy(dest: Path) -> None:
    ignore = shutil.ignore_patterns(".venv", ".git", "__pycache__", "*.pyc", "build", "mutants",
                                    "artifacts")
    shutil.copytree(ROOT, dest, ignore=ignore)
    shutil.copytree(ROOT / "artifacts" / "reference", dest / "artifacts" / "reference")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--only", nargs="*", default=None, help="run the slips whose name contains one of these")
    ap.add_argument("--list", action="store_true", help="list the slips and exit")
    args = ap.parse_args(argv)
    slips = [s for s in SLIPS if not args.only or any(o in s[0] for o in args.only)]
    if args.list:
        for name, f, *_ in slips:
            print(f"{name:50s} {f}")
        return 0
    killed = 0
    with tempfile.TemporaryDirectory(prefix="slip_score_") as tmp:
        copy = Path(tmp) / "tree"
        _copy(copy)
        env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(copy), str(copy / "fmu_src")]),
               "DISCBRAKE_ARTIFACTS": str(Path(tmp) / "artifacts")}
        for name, rel, text, slip, tests in slips:
            path = copy / rel
            original = path.read_text()
            if original.count(text) != 1:
                print(f"STALE    {name}: the line is no longer in {rel} (update the table)")
                continue
            path.write_text(original.replace(text, slip))
            t0 = time.perf_counter()
            try:
                r = subprocess.run([sys.executable, "-m", "pytest", "-q", "-x", "-p", "no:cacheprovider",
                                    *tests], cwd=copy, env=env, capture_output=True, text=True,
                                   timeout=900)
                dead = r.returncode not in (0, 5)
            except subprocess.TimeoutExpired:
                dead = True
            finally:
                path.write_text(original)
            killed += dead
            print(f"{'killed  ' if dead else 'SURVIVED'} {name} ({rel}, {time.perf_counter() - t0:.0f} s)",
                  flush=True)
    print(f"slip score: {killed} of {len(slips)} killed ({100.0 * killed / max(1, len(slips)):.0f} %)")
    return 0 if killed == len(slips) else 1


if __name__ == "__main__":
    sys.exit(main())
